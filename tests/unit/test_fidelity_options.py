"""The fidelity options: each changes exactly what it says, and its default is today's law.

- ``AntiWindupGains.excess``: 'servo' (applied - commanded) or 'position' (sat(cmd) - cmd, paper
  eqs 17-18). With the ideal servo the two excesses are the same numbers, so the runs are
  identical; with a rate-limited servo they differ.
- ``ControllerGains.zone_rule`` / ``pitch_zone_scale``: per-channel boundary layer and terminal
  zone; with a scale of 1 every rule is the shared (scalar) form bit for bit; 'terminal' moves the
  pitch terminal zone only (heave S untouched), 'all' also the pitch boundary layer (S untouched).
- ``AdaptiveGains.dhat_rate``: the lambda (d_hat_n - d_hat_{n-1})/h term of AFONTSMC's demand.
"""

import math

import numpy as np
import pytest

from foilsim.actuator import ActuatorParameters, FlapServo
from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.controllers import (
    AdaptiveGains,
    Afontsmc,
    AntiWindupGains,
    ControllerGains,
    Fotsmc,
    Tsmc,
    TsmcGains,
    full_order_constants,
)

H = 5e-3
DEG = math.pi / 180.0
ZERO = (0.0, 0.0)


# -- actuator: the position-saturation excess -----------------------------------------------------
def test_limit_excess_is_the_clip_of_the_command():
    servo = FlapServo(ActuatorParameters(limit_fore=0.3, limit_aft=0.2))
    for cmd, want in (((0.1, -0.1), (0.0, 0.0)), ((0.5, -0.5), (0.3 - 0.5, -0.2 + 0.5)),
                      ((-0.4, 0.25), (-0.3 + 0.4, 0.2 - 0.25))):
        assert servo.limit_excess_values(cmd) == want
        assert servo.evaluate(cmd).limit_excess.tolist() == list(want)
    with pytest.raises(ValueError, match="cmd_aft"):
        servo.limit_excess_values((0.0, math.nan))


def test_ideal_servo_excess_equals_the_position_excess_bit_for_bit():
    servo = FlapServo(ActuatorParameters(limit_fore=0.3, limit_aft=0.2))
    rng = np.random.default_rng(1)
    for cmd in rng.normal(0.0, 0.4, (200, 2)).tolist():
        f0, f1, e0, e1 = servo.step_values(cmd, H)
        assert (e0, e1) == servo.limit_excess_values(cmd)
        out = servo.step(cmd, H)
        np.testing.assert_array_equal(out.excess, out.limit_excess)


def test_rate_limited_servo_excess_differs_from_the_position_excess():
    servo = FlapServo(ActuatorParameters(rate_limit=30 * DEG, time_constant=0.05))
    out = servo.step((0.2, -0.1), H)  # inside the limits: no position saturation
    assert out.limit_excess.tolist() == [0.0, 0.0]
    assert np.all(np.abs(out.excess) > 0.09)  # lag + rate limit


# -- closed loop: which excess the compensator gets -----------------------------------------------
def _loop(excess, **kw):
    base = dict(controller="afontsmc", significant_wave_height=3.0, flap_limit=1 * DEG, z0=0.2,
                stop_time=3.0, n_waves=20, antiwindup=AntiWindupGains(excess=excess))
    base.update(kw)
    return run_closed_loop(LoopOptions(**base))


def test_position_excess_with_the_ideal_servo_gives_the_same_run():
    a, b = _loop("servo"), _loop("position")
    at_stop = np.abs(a["flap_fore"]) >= 1 * DEG * (1 - 1e-12)
    assert at_stop.mean() > 0.02  # the limit acts (3 % of the samples): the compensator is active
    c = _loop("servo", antiwindup=AntiWindupGains(enabled=False))
    assert not np.array_equal(a["cmd_fore"], c["cmd_fore"])
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_position_excess_with_a_rate_limited_servo_changes_the_run():
    kw = dict(rate_limit=30 * DEG, time_constant=0.05, flap_limit=45 * DEG, z0=0.0)
    a, b = _loop("servo", **kw), _loop("position", **kw)
    assert not np.array_equal(a["cmd_fore"], b["cmd_fore"])
    # no command reaches the 45 deg stop here: the position excess is 0, i.e. the same run as
    # without the compensator's input (phi stays 0)
    c = _loop("servo", antiwindup=AntiWindupGains(enabled=False), **kw)
    np.testing.assert_array_equal(b["cmd_fore"], c["cmd_fore"])


def test_excess_option_is_validated_and_exposed():
    with pytest.raises(ValueError, match=r"AntiWindupGains.excess = 'stop'.*servo.*position"):
        AntiWindupGains(excess="stop")
    assert Afontsmc(antiwindup=AntiWindupGains(excess="position"), step=H).excess_source == \
        "position"
    # the default is the paper's eqs 17-18; the controllers without a compensator read the servo's
    assert Afontsmc(step=H).excess_source == "position"
    assert Tsmc(step=H).excess_source == "servo"


# -- per-channel zones ----------------------------------------------------------------------------
def _controllers(common):
    return (Tsmc(common, step=H), Tsmc(common, TsmcGains(variant=1), step=H),
            Fotsmc(common, step=H), Afontsmc(common, step=H))


def _drive(ctrl, n=60, seed=4):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        args = (rng.normal(0, 0.01, 2), rng.normal(0, 0.05, 2), ZERO, ZERO, ZERO,
                rng.normal(0, 0.5, 2), rng.normal(0, 0.01, 2))
        out.append(ctrl.step_values(*args))
    return np.array(out)  # columns cmd_fore, cmd_aft, s_z, s_theta, gain


@pytest.mark.parametrize("rule", ["terminal", "all"])
def test_per_channel_zones_with_equal_values_are_the_scalar_form_bit_for_bit(rule):
    shared = ControllerGains()
    equal = ControllerGains(zone_rule=rule, pitch_zone_scale=1.0)
    assert equal.eps_pair == (shared.eps, shared.eps)
    assert equal.terminal_eps_pair == (shared.terminal_eps, shared.terminal_eps)
    for a, b in zip(_controllers(shared), _controllers(equal), strict=True):
        ra, rb = _drive(a), _drive(b)
        assert ra.tobytes() == rb.tobytes(), type(a).__name__


def test_default_rule_is_shared_and_the_pairs_follow_the_rule():
    g = ControllerGains()
    assert g.zone_rule == "shared"
    assert g.eps_pair == (0.05, 0.05) and g.terminal_eps_pair == (1e-3, 1e-3)
    c = g.pitch_zone_scale
    assert c == 1.0 / 13.24
    t = ControllerGains(zone_rule="terminal")
    assert t.eps_pair == (0.05, 0.05) and t.terminal_eps_pair == (1e-3, 1e-3 * c)
    a = ControllerGains(zone_rule="all")
    assert a.eps_pair == (0.05, 0.05 * c) and a.terminal_eps_pair == (1e-3, 1e-3 * c)


def test_terminal_rule_moves_the_pitch_terminal_zone_only():
    """'terminal' changes the pitch sliding variable and leaves the heave one untouched (S_z
    depends on heave quantities only); the commands differ (B^-1 mixes the channels)."""
    scaled = ControllerGains(zone_rule="terminal", pitch_zone_scale=0.1)
    for a, b in zip(_controllers(ControllerGains()), _controllers(scaled), strict=True):
        ra, rb = _drive(a), _drive(b)
        name = type(a).__name__
        np.testing.assert_array_equal(ra[:, 2], rb[:, 2], err_msg=name)
        assert not np.array_equal(ra[:, 3], rb[:, 3]), name


def test_all_rule_also_moves_the_pitch_boundary_layer():
    """'all' against 'terminal' (same terminal zones): the fractional controllers' S is the same
    (the boundary layer is not in S), the commands differ; for full-order TSMC the pitch gains
    c1, c2 (from lambda_r = 1.25 K1 eps^(m-1)) change and the heave ones do not."""
    term = ControllerGains(zone_rule="terminal", pitch_zone_scale=0.1)
    both = ControllerGains(zone_rule="all", pitch_zone_scale=0.1)
    for a, b in zip(_controllers(term)[2:], _controllers(both)[2:], strict=True):
        ra, rb = _drive(a), _drive(b)
        np.testing.assert_array_equal(ra[:, 2:4], rb[:, 2:4])
        assert not np.array_equal(ra[:, :2], rb[:, :2])
    ft, fb = full_order_constants(term), full_order_constants(both)
    assert ft["c1"][0] == fb["c1"][0] and ft["c2"][0] == fb["c2"][0]
    assert ft["c1"][1] != fb["c1"][1] and ft["c2"][1] != fb["c2"][1]


def test_zone_options_are_validated():
    with pytest.raises(ValueError, match=r"ControllerGains.zone_rule = 'pitch'.*shared"):
        ControllerGains(zone_rule="pitch")
    with pytest.raises(ValueError, match=r"ControllerGains.pitch_zone_scale = 0.0 rad/m"):
        ControllerGains(zone_rule="terminal", pitch_zone_scale=0.0)
    with pytest.raises(ValueError, match=r"pitch_zone_scale = 1000.0 rad/m.*100"):
        ControllerGains(pitch_zone_scale=1000.0)
    with pytest.raises(ValueError, match="positive normal float"):
        ControllerGains(zone_rule="all", eps=1e-305, terminal_eps=1e-9, pitch_zone_scale=1e-6)


# -- the d_hat rate term --------------------------------------------------------------------------
def _afontsmc_run(dhat_rate, dhats):
    ctrl = Afontsmc(adaptive=AdaptiveGains(dhat_rate=dhat_rate), step=H)
    x1, x2 = (0.01, 0.001), (0.02, -0.003)
    return np.array([ctrl.step_values(x1, x2, ZERO, ZERO, ZERO, d, ZERO) for d in dhats])


def test_dhat_rate_term_is_lambda_times_the_difference_of_d_hat():
    const = [(0.7, -0.05)] * 20
    # a constant d_hat has no difference: both forms give the same commands
    np.testing.assert_array_equal(_afontsmc_run(True, const), _afontsmc_run(False, const))
    rng = np.random.default_rng(2)
    varying = [tuple(v) for v in rng.normal(0.0, 0.5, (20, 2)).tolist()]
    a, b = _afontsmc_run(True, varying), _afontsmc_run(False, varying)
    np.testing.assert_array_equal(a[0], b[0])  # first call: no previous d_hat, the term is 0
    np.testing.assert_array_equal(a[:, 2:4], b[:, 2:4])  # S does not hold the term
    assert not np.array_equal(a[1:, :2], b[1:, :2])


def test_dhat_rate_with_zero_lambda_changes_nothing():
    rng = np.random.default_rng(6)
    dh = [tuple(v) for v in rng.normal(0.0, 0.5, (20, 2)).tolist()]
    runs = []
    for flag in (True, False):
        ctrl = Afontsmc(adaptive=AdaptiveGains(lam=0.0, dhat_rate=flag), step=H)
        runs.append([ctrl.step_values((0.01, 0.0), (0.0, 0.0), ZERO, ZERO, ZERO, d, ZERO)
                     for d in dh])
    np.testing.assert_array_equal(np.array(runs[0]), np.array(runs[1]))


def test_dhat_rate_must_be_a_bool():
    with pytest.raises(ValueError, match=r"AdaptiveGains.dhat_rate = 1: must be True or False"):
        AdaptiveGains(dhat_rate=1)
