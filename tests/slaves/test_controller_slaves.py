"""Controller FMU classes in-process: the variant parameters reach the core, units of S and K."""

import importlib

import numpy as np
import pytest
from slave_factory import initialized, state_round_trip

from foilsim.controllers import (
    Afontsmc,
    AntiWindupGains,
    Fotsmc,
    FotsmcGains,
    Lqr,
    LqrGains,
    Tsmc,
    TsmcGains,
)

H = 0.005


def make(module, cls, **params):
    return initialized(getattr(importlib.import_module(module), cls), "c", **params)


def units(cls):
    root = cls(instance_name="x").to_xml()
    return {sv.get("name"): sv.find("*").get("unit") for sv in root.find("ModelVariables")}


def test_sliding_variables_and_gain_have_units():
    from afontsmc_controller import AfontsmcController
    from fotsmc_controller import FotsmcController
    from tsmc_controller import TsmcController

    u = units(TsmcController)
    assert (u["s_z"], u["s_theta"]) == ("m/s2", "rad/s2")
    assert (u["rate_bound_z"], u["rate_bound_theta"]) == ("m/s3", "rad/s3")
    for cls in (FotsmcController, AfontsmcController):
        u = units(cls)
        assert (u["s_z"], u["s_theta"], u["gain_hat"]) == (
            "m/s^alpha", "rad/s^alpha", "m/s^(1+alpha)")


@pytest.mark.parametrize(
    "module, cls, params, core",
    [
        ("tsmc_controller", "TsmcController", {}, lambda: Tsmc(step=H)),
        ("tsmc_controller", "TsmcController", {"variant": 1},
         lambda: Tsmc(tsmc=TsmcGains(variant=1), step=H)),
        ("fotsmc_controller", "FotsmcController", {}, lambda: Fotsmc(step=H)),
        ("fotsmc_controller", "FotsmcController", {"variant": 1},
         lambda: Afontsmc(antiwindup=AntiWindupGains(enabled=False), step=H)),
        ("fotsmc_controller", "FotsmcController", {"variant": 1},
         lambda: Fotsmc(fotsmc=FotsmcGains(variant=1), step=H)),
    ],
    ids=["tsmc-full", "tsmc-first", "fotsmc-fixed", "fotsmc-v1-vs-afontsmc", "fotsmc-v1"],
)
def test_the_fmu_runs_the_core_variant_bit_for_bit(module, cls, params, core):
    slave, ref = make(module, cls, **params), core()
    rng = np.random.default_rng(5)
    for k in range(30):
        x = rng.normal(0, 0.02, 8)
        slave.z, slave.theta, slave.z_dot, slave.theta_dot = x[:4]
        slave.dhat_z, slave.dhat_theta = x[4:6]
        slave.excess_fore, slave.excess_aft = x[6:8] * 0.1
        assert slave.do_step(k * H, H)
        out = ref.step(x[:2], x[2:4], (0, 0), (0, 0), (0, 0), x[4:6], x[6:8] * 0.1)
        assert [slave.cmd_fore, slave.cmd_aft] == out.cmd.tolist()
        assert [slave.s_z, slave.s_theta] == out.s.tolist()


def test_bad_variant_is_refused_with_its_name():
    slave = make("tsmc_controller", "TsmcController", variant=2)
    msgs = [m.msg for m in slave.log_queue if int(m.status) >= 3]
    assert any("variant" in m for m in msgs)
    assert not slave.do_step(0.0, H)


GAIN_CLASSES = ("ControllerGains", "TsmcGains", "FotsmcGains", "FractionalGains",
                "AdaptiveGains", "AntiWindupGains", "LqrGains")


@pytest.mark.parametrize("name", GAIN_CLASSES)
def test_every_gain_field_is_declared_once_and_the_fmu_reads_the_declaration(name):
    # default, unit, range and description come from the field declaration only
    import dataclasses

    import controller_slave

    import foilsim.controllers as ctl
    from foilsim.declarations import parameter_info

    cls = getattr(ctl, name)
    variables = {v.name: v for v in controller_slave.gain_variables(cls)}
    for f in dataclasses.fields(cls):
        info = parameter_info(f)  # raises for a field declared without parameter()
        assert info.description, f.name
        fmu = info.name or f.name
        if info.choices is not None:
            v = variables[fmu]
            assert (v.start, v.low, v.high) == (info.choices.index(f.default), 0,
                                                len(info.choices) - 1)
            continue
        pairs = ((f"{fmu}_z", f.default[0], info.channel_units()[0]),
                 (f"{fmu}_theta", f.default[1], info.channel_units()[1])) if isinstance(
            f.default, tuple) else ((fmu, f.default, info.unit),)
        for var_name, default, unit in pairs:
            v = variables[var_name]
            assert (v.start, v.unit) == (default, unit), var_name
            assert info.description in v.description
            if info.range is not None:
                assert (v.low, v.high) == info.range
                assert info.range[0] <= default <= info.range[1], var_name  # default allowed


def test_a_field_without_a_declaration_is_refused():
    import dataclasses

    from fmu_base import declared_variables

    @dataclasses.dataclass(frozen=True)
    class Bare:
        x: float = 1.0

    with pytest.raises(ValueError, match="'x' is not declared"):
        declared_variables(Bare, "test")


@pytest.mark.parametrize("index, excess", [(0, "servo"), (1, "position")])
def test_afontsmc_fmu_reads_the_excess_its_parameter_names(index, excess):
    """antiwindup_excess = 0 (servo) reads excess_*, = 1 (position) limit_excess_*; the other
    pair is ignored (the core gets exactly the selected one)."""
    slave = make("afontsmc_controller", "AfontsmcController", antiwindup_excess=index)
    ref = Afontsmc(antiwindup=AntiWindupGains(excess=excess), step=H)
    rng = np.random.default_rng(7)
    for k in range(30):
        x = rng.normal(0, 0.02, 10)
        slave.z, slave.theta, slave.z_dot, slave.theta_dot = x[:4]
        slave.dhat_z, slave.dhat_theta = x[4:6]
        slave.excess_fore, slave.excess_aft = x[6:8]
        slave.limit_excess_fore, slave.limit_excess_aft = x[8:10]
        assert slave.do_step(k * H, H)
        chosen = x[6:8] if excess == "servo" else x[8:10]
        out = ref.step(x[:2], x[2:4], (0, 0), (0, 0), (0, 0), x[4:6], chosen)
        assert [slave.cmd_fore, slave.cmd_aft] == out.cmd.tolist()
    assert slave.core.excess_source == excess


def test_fidelity_options_reach_the_fmu_cores():
    slave = make("afontsmc_controller", "AfontsmcController", zone_rule=2,
                 pitch_zone_scale=0.1, dhat_rate_term=False)
    assert slave.do_step(0.0, H)
    assert slave.core.common.zone_rule == "all"
    assert slave.core.common.eps_pair == (0.05, 0.05 * 0.1)
    assert slave.core.adaptive.dhat_rate is False
    tsmc = make("tsmc_controller", "TsmcController", zone_rule=1)
    assert tsmc.do_step(0.0, H)
    assert tsmc.core.constants["zone_e"] == (1e-3, 1e-3 / 13.24)


def test_bad_zone_rule_is_refused_with_its_name():
    slave = make("fotsmc_controller", "FotsmcController", zone_rule=3)
    msgs = [m.msg for m in slave.log_queue if int(m.status) >= 3]
    assert any("zone_rule" in m for m in msgs)
    assert not slave.do_step(0.0, H)


SERVO = {"servo_time_constant": 0.05, "servo_rate_limit": 0.5236}  # the physical servo


def _feed_lqr(slave, k):
    slave.z, slave.theta = 0.05 * np.sin(0.05 * k), 0.01 * np.cos(0.07 * k)
    slave.z_dot, slave.theta_dot = 0.1 * np.cos(0.05 * k), -0.02 * np.sin(0.07 * k)


def test_lqr_fmu_told_the_servo_runs_the_core_with_its_replica_bit_for_bit():
    slave = make("lqr_controller", "LqrController", **SERVO)
    ref = Lqr(LqrGains(**SERVO), step=H)
    for k in range(40):
        _feed_lqr(slave, k)
        assert slave.do_step(k * H, H)
        out = ref.step_values((slave.z, slave.theta), (slave.z_dot, slave.theta_dot),
                              (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
        assert (slave.cmd_fore, slave.cmd_aft, slave.s_z) == out[:3]
    assert slave.core.servo_flap == ref.servo_flap != (0.0, 0.0)


def test_lqr_fmu_state_with_the_replica_round_trips():
    slave = make("lqr_controller", "LqrController", **SERVO)
    ref, again, fresh = state_round_trip(slave, _feed_lqr, lambda s: (s.cmd_fore, s.cmd_aft),
                                         split=25, end=40)
    assert again == ref
    assert fresh.core.get_state() == slave.core.get_state()


@pytest.mark.parametrize("params, name", [
    ({"servo_time_constant": -0.05}, "servo_time_constant"),
    ({"servo_rate_limit": -1.0, "servo_time_constant": 0.05}, "servo_rate_limit"),
    ({"servo_rate_limit": 0.5}, "servo_rate_limit"),  # a rate weight without the lag
])
def test_lqr_fmu_refuses_a_bad_servo_with_its_name(params, name):
    slave = make("lqr_controller", "LqrController", **params)
    msgs = [m.msg for m in slave.log_queue if int(m.status) >= 3]
    assert any(name in m and "allowed" in m for m in msgs), msgs
    assert not slave.do_step(0.0, H)
