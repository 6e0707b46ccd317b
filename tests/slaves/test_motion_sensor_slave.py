"""MotionSensor FMU class in-process: equals the core, state with the noise generator, errors."""

import json
import math
import struct

import pytest
from motion_sensor import MotionSensor
from slave_factory import initialized, state_round_trip

from foilsim.sensor import CHANNELS, SensorParameters
from foilsim.sensor import MotionSensor as CoreSensor

H = 0.005
NOISY = {
    "noise_z": 0.01, "noise_theta": 1e-3, "noise_z_dot": 0.02, "noise_theta_dot": 2e-3,
    "bias_z": 0.003, "bias_theta_dot": 1e-4, "quant_z": 0.01, "quant_theta": 1e-4,
    "period_z": 0.05, "period_theta": 0.01, "delay_z": 1, "delay_theta_dot": 2, "seed": 42,
}


def make(**params):
    return initialized(MotionSensor, "sensor", **params)


def feed(slave, k):
    values = (0.01 * math.sin(0.3 * k), 0.002 * math.cos(0.2 * k), 0.05 * math.sin(0.1 * k),
              -0.01 * k)
    for c, v in zip(CHANNELS, values, strict=True):
        setattr(slave, c, v)
    return values


def outputs(slave):
    return tuple(getattr(slave, f"{c}_meas") for c in CHANNELS)


def errors(slave):
    return [m.msg for m in slave.log_queue if int(m.status) >= 3]


def test_no_direct_feedthrough_declared_and_outputs_start_at_zero():
    root = MotionSensor(instance_name="x").to_xml()
    outs = root.find("ModelStructure").find("Outputs")
    assert len(outs) == 5 and all(u.get("dependencies") == "" for u in outs)
    slave = make()
    assert outputs(slave) == (0.0, 0.0, 0.0, 0.0) and slave.acc_z_meas == 0.0


def test_default_sensor_passes_the_inputs_through_bit_for_bit():
    slave = make()
    for k in range(30):
        values = feed(slave, k)
        assert slave.do_step(k * H, H)
        assert struct.pack("<4d", *outputs(slave)) == struct.pack("<4d", *values)


def test_noisy_slave_equals_the_core_sample_for_sample():
    slave = make(**NOISY)
    core = CoreSensor(SensorParameters.from_flat(NOISY), H)
    for k in range(100):
        values = feed(slave, k)
        assert slave.do_step(k * H, H), errors(slave)
        assert outputs(slave) == core.step(values)


def test_a_longer_communication_step_samples_once_per_first_step_with_inputs_held():
    slave = make(**NOISY)
    core = CoreSensor(SensorParameters.from_flat(NOISY), H)
    values = feed(slave, 0)
    assert slave.do_step(0.0, H)
    assert outputs(slave) == core.step(values)
    values = feed(slave, 1)
    assert slave.do_step(H, 3 * H)  # three samples of the held inputs
    core.step(values), core.step(values)
    assert outputs(slave) == core.step(values)


def test_json_state_round_trip_restores_the_noise_generator():
    # saved mid sampling period of z (10 host steps)
    reference, again, _ = state_round_trip(make(**NOISY), feed, outputs, 37, 80, H)
    assert again == reference


def test_period_not_a_multiple_of_the_step_is_refused_with_a_message():
    slave = make(period_z=0.012)
    feed(slave, 0)
    assert slave.do_step(0.0, H) is False
    text = errors(slave)[-1]
    assert "MotionSensor" in text and "period_z = 0.012" in text and "whole multiple" in text


@pytest.mark.parametrize("name, value", [("noise_z", -1.0), ("delay_theta", 20_000),
                                         ("period_z_dot", 11.0), ("bias_theta", 2.0)])
def test_out_of_range_parameter_is_reported_at_initialization(name, value):
    slave = make(**{name: value})
    text = errors(slave)[-1]
    assert name in text and "allowed range" in text
    assert slave.do_step(0.0, H) is False


ACC = {"enable_acc_z": True, "noise_acc_z": 0.02, "bias_acc_z": 0.005, "quant_acc_z": 1e-3,
       "period_acc_z": 0.01, "delay_acc_z": 1}


def feed_acc(slave, k):
    slave.z_ddot = 0.3 * math.sin(0.05 * k)
    return slave.z_ddot


def test_acc_z_channel_equals_the_core_and_leaves_the_four_channels_unchanged():
    on, off = make(**NOISY, **ACC), make(**NOISY)
    core = CoreSensor(SensorParameters.from_flat({**NOISY, **ACC}), H)
    for k in range(100):
        values = feed(on, k)
        feed(off, k)
        a = feed_acc(on, k)
        feed_acc(off, k)
        assert on.do_step(k * H, H) and off.do_step(k * H, H), errors(on)
        assert outputs(on) == outputs(off) == core.step(values)
        assert on.acc_z_meas == core.step_acc_z(a)
        assert off.acc_z_meas == 0.0


def test_acc_z_state_round_trip():
    slave = make(**NOISY, **ACC)
    for k in range(23):
        feed(slave, k), feed_acc(slave, k)
        slave.do_step(k * H, H)
    state = json.loads(json.dumps(slave._get_fmu_state()))
    reference = []
    for k in range(23, 60):
        feed(slave, k), feed_acc(slave, k)
        slave.do_step(k * H, H)
        reference.append((*outputs(slave), slave.acc_z_meas))
    fresh = MotionSensor(instance_name="y")
    fresh._set_fmu_state(state)
    again = []
    for k in range(23, 60):
        feed(fresh, k), feed_acc(fresh, k)
        assert fresh.do_step(k * H, H)
        again.append((*outputs(fresh), fresh.acc_z_meas))
    assert again == reference


@pytest.mark.parametrize("name, value", [("noise_acc_z", -1.0), ("delay_acc_z", 20_000),
                                         ("bias_acc_z", 200.0)])
def test_out_of_range_acc_z_parameter_is_reported_at_initialization(name, value):
    slave = make(**{name: value, "enable_acc_z": True})
    text = errors(slave)[-1]
    assert name in text and "allowed range" in text
    assert slave.do_step(0.0, H) is False
