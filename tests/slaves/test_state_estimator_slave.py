"""StateEstimator FMU class in-process: equals the core, pass-through, longer steps, errors."""

import math
import struct

import pytest
from slave_factory import initialized, state_round_trip
from state_estimator import StateEstimator

from foilsim.estimator import EstimatorParameters
from foilsim.estimator import StateEstimator as CoreEstimator

H = 0.005
INPUTS = ("z_meas", "theta_meas", "z_dot_meas", "theta_dot_meas")
OUTPUTS = ("z", "theta", "z_dot", "theta_dot", "d_z", "d_theta", "b_acc_z", "innovation_z",
           "innovation_theta", "innovation_z_dot", "innovation_theta_dot", "innovation_acc_z",
           "covariance_trace")


def make(**params):
    """An initialized slave, the filter on unless ``enabled`` says otherwise."""
    return initialized(StateEstimator, "estimator", **{"enabled": True, **params})


def feed(slave, k):
    meas = (0.01 * math.sin(0.3 * k), 0.002 * math.cos(0.2 * k), 0.05 * math.sin(0.1 * k),
            -0.001 * k)
    flaps = (0.02 * math.sin(0.05 * k), -0.01)
    acc = 0.1 * math.cos(0.07 * k)
    for name, v in zip(INPUTS, meas, strict=True):
        setattr(slave, name, v)
    slave.flap_fore, slave.flap_aft = flaps
    slave.acc_z_meas = acc
    return meas, flaps, acc


def outputs(slave):
    return tuple(getattr(slave, n) for n in OUTPUTS)


def core_outputs(core, meas, flaps, acc):
    x = core.step(meas, flaps, acc)
    return (*x, core.acc_bias, *core.innovations, core.covariance_trace)


def errors(slave):
    return [m.msg for m in slave.log_queue if int(m.status) >= 3]


def test_no_direct_feedthrough_and_outputs_start_at_zero():
    outs = StateEstimator(instance_name="x").to_xml().find("ModelStructure").find("Outputs")
    assert len(outs) == len(OUTPUTS) and all(u.get("dependencies") == "" for u in outs)
    assert outputs(make()) == (0.0,) * len(OUTPUTS)


def test_slave_equals_the_core_sample_for_sample_with_the_accelerometer():
    slave = make(use_acc_z=True, noise_acc_z=0.05)
    core = CoreEstimator(EstimatorParameters(enabled=True, use_acc_z=True, noise_acc_z=0.05), H)
    for k in range(100):
        args = feed(slave, k)
        assert slave.do_step(k * H, H), errors(slave)
        assert outputs(slave) == core_outputs(core, *args)
    assert slave.b_acc_z != 0.0  # the bias estimate is an output


def test_disabled_passes_the_measurements_through_bit_for_bit():
    slave = make(enabled=False)
    for k in range(30):
        meas, _, _ = feed(slave, k)
        assert slave.do_step(k * H, H)
        assert struct.pack("<4d", *outputs(slave)[:4]) == struct.pack("<4d", *meas)


def test_a_longer_communication_step_is_several_ticks_with_the_inputs_held():
    slave = make()
    core = CoreEstimator(EstimatorParameters(enabled=True), H)
    args = feed(slave, 0)
    assert slave.do_step(0.0, H)
    core_outputs(core, *args)
    args = feed(slave, 1)
    assert slave.do_step(H, 3 * H)
    core_outputs(core, *args), core_outputs(core, *args)
    assert outputs(slave) == core_outputs(core, *args)


@pytest.mark.parametrize("use_acc_z", [False, True])
def test_fmu_state_round_trip_through_json_is_bit_exact(use_acc_z):
    ref, again, other = state_round_trip(make(use_acc_z=use_acc_z), feed, outputs, 23, 60, H)
    assert other.use_acc_z == use_acc_z
    assert again == ref


def test_zero_measurement_variance_refuses_the_first_step_with_a_named_message():
    slave = make(noise_theta=0.0, quant_theta=0.0)
    feed(slave, 0)
    assert not slave.do_step(0.0, H)
    assert any("noise_theta and quant_theta are both 0" in m for m in errors(slave))


def test_a_period_that_is_not_a_multiple_of_the_step_is_a_named_error():
    slave = make(period_z=0.012)
    feed(slave, 0)
    assert not slave.do_step(0.0, H)
    assert any(m.startswith("StateEstimator") and "period_z = 0.012 s" in m for m in errors(slave))


def test_a_bias_walk_out_of_range_refuses_the_first_step_with_a_named_message():
    slave = make(use_acc_z=True, bias_walk_acc_z=2.0)
    feed(slave, 0)
    assert not slave.do_step(0.0, H)
    assert any(m.startswith("StateEstimator") and "bias_walk_acc_z = 2.0 is outside the "
               "allowed range [1e-09, 1]" in m for m in errors(slave))
