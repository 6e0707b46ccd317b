"""Core motion sensor (foilsim.sensor): pass-through, noise, bias, hold, delay, quantization."""

import json
import math
import struct

import numpy as np
import pytest

from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.sensor import (
    ACC_Z_ACCURACY,
    ACC_Z_BIAS,
    ACC_Z_NOISE,
    CHANNELS,
    MotionSensor,
    SensorParameters,
)

H = 0.005


def bits(values):
    return struct.pack("<4d", *values)


def run(sensor, rows):
    return np.array([sensor.step(tuple(r)) for r in rows])


def ramp(n):
    """Distinct values per tick and channel: row k = (k, 10 k, 100 k, 1000 k) * 1e-3."""
    k = np.arange(n, dtype=float)[:, None]
    return k * np.array([1e-3, 1e-2, 1e-1, 1.0])


# -- pass-through ------------------------------------------------------------------------------
@pytest.mark.parametrize("params", [
    SensorParameters(),
    SensorParameters(sample_period=(H, H, H, H)),  # a period of one host step is no hold
])
def test_ideal_sensor_passes_values_through_bit_for_bit(params):
    sensor = MotionSensor(params, H)
    assert sensor.ideal
    rng = np.random.default_rng(3)
    specials = [(-0.0, 0.0, 5e-324, -1e300), (1e-310, -5e-324, 0.1 + 0.2, math.pi)]
    for row in specials + [tuple(rng.standard_normal(4) * 10.0 ** rng.integers(-300, 300, 4))
                           for _ in range(200)]:
        out = sensor.step(row)
        assert bits(out) == bits(row)


def test_a_stage_set_to_zero_is_skipped_not_applied():
    # bias on z only: the other channels keep -0.0 (y + 0.0 would give +0.0)
    sensor = MotionSensor(SensorParameters(bias=(0.01, 0.0, 0.0, 0.0)), H)
    out = sensor.step((1.0, -0.0, -0.0, -0.0))
    assert out[0] == 1.01
    assert all(math.copysign(1.0, v) == -1.0 for v in out[1:])


# -- noise and bias ----------------------------------------------------------------------------
def test_noise_std_and_bias_match_over_many_samples():
    n = 200_000
    std = (0.01, 2e-4, 0.02, 1e-3)
    bias = (0.005, -1e-4, 0.0, 3e-4)
    sensor = MotionSensor(SensorParameters(noise_std=std, bias=bias, seed=11), H)
    y = np.array([0.3, -0.02, 0.1, 0.05])
    err = run(sensor, np.tile(y, (n, 1))) - y
    for i, c in enumerate(CHANNELS):
        # 5 standard errors: of the mean std/sqrt(n), of the std std/sqrt(2 n) (Gaussian)
        assert abs(err[:, i].mean() - bias[i]) < 5 * std[i] / math.sqrt(n), c
        assert abs(err[:, i].std() / std[i] - 1.0) < 5 / math.sqrt(2 * n), c
    # white and independent: lag-1 and cross-channel correlations within 5/sqrt(n)
    e = (err - err.mean(axis=0)) / err.std(axis=0)
    for i in range(4):
        assert abs(np.mean(e[1:, i] * e[:-1, i])) < 5 / math.sqrt(n)
        for j in range(i):
            assert abs(np.mean(e[:, i] * e[:, j])) < 5 / math.sqrt(n)


def test_noise_of_a_channel_does_not_depend_on_the_others():
    a = MotionSensor(SensorParameters(noise_std=(0.01, 0, 0, 0), seed=5), H)
    b = MotionSensor(SensorParameters(noise_std=(0.01, 1e-3, 0.1, 0.2), seed=5), H)
    rows = ramp(50)
    np.testing.assert_array_equal(run(a, rows)[:, 0], run(b, rows)[:, 0])


def test_same_seed_same_noise_other_seed_other_noise():
    rows = ramp(100)

    def noise(seed):
        return run(MotionSensor(SensorParameters(noise_std=(0.01,) * 4, seed=seed), H), rows)

    np.testing.assert_array_equal(noise(4), noise(4))
    assert not np.any(noise(4) == noise(5))


# -- sample-and-hold and delay ----------------------------------------------------------------
def test_delay_is_an_exact_shift_by_whole_samples():
    n, delay = 60, (0, 1, 3, 7)
    rows = ramp(n)
    out = run(MotionSensor(SensorParameters(delay=delay), H), rows)
    for i, d in enumerate(delay):
        expected = np.concatenate([np.full(d, rows[0, i]), rows[: n - d, i]])
        np.testing.assert_array_equal(out[:, i], expected)


def test_sample_and_hold_at_whole_multiples_of_the_host_step():
    n, ticks = 41, (1, 2, 5, 10)
    rows = ramp(n)
    sensor = MotionSensor(SensorParameters(sample_period=tuple(m * H for m in ticks)), H)
    assert sensor.sample_ticks == ticks
    out = run(sensor, rows)
    k = np.arange(n)
    for i, m in enumerate(ticks):
        np.testing.assert_array_equal(out[:, i], rows[(k // m) * m, i])


def test_hold_then_delay_in_samples_of_the_channel():
    n, m, d = 40, 4, 2
    rows = ramp(n)
    out = run(MotionSensor(SensorParameters(sample_period=(m * H,) * 4, delay=(d,) * 4), H), rows)
    j = np.maximum(np.arange(n) // m - d, 0)  # latest sample index minus the delay
    np.testing.assert_array_equal(out[:, 2], rows[j * m, 2])


def test_noise_is_drawn_only_at_samples_and_held_between():
    sensor = MotionSensor(SensorParameters(noise_std=(0.01,) * 4, sample_period=(3 * H,) * 4,
                                           seed=2), H)
    out = run(sensor, np.zeros((9, 4)))
    for start in (0, 3, 6):
        assert np.all(out[start:start + 3] == out[start])
    assert not np.array_equal(out[0], out[3])


# -- quantization ------------------------------------------------------------------------------
def test_quantization_rounds_to_the_nearest_step():
    q = (0.01, 1e-4, 0.0, 0.5)
    sensor = MotionSensor(SensorParameters(quantization=q), H)
    rng = np.random.default_rng(0)
    for row in rng.uniform(-3, 3, (500, 4)):
        out = sensor.step(tuple(row))
        for i in (0, 1, 3):
            assert out[i] == round(row[i] / q[i]) * q[i]
            assert abs(out[i] - row[i]) <= q[i] / 2 * (1 + 1e-12)  # half a step (+ rounding)
        assert out[2] == row[2]  # Q = 0: none
    assert sensor.step((0.005, 0.0, 0.0, 0.25))[0::3] == (0.0, 0.0)  # ties to even
    assert sensor.step((0.015, 0.0, 0.0, 0.75))[0::3] == (0.02, 1.0)


# -- state ------------------------------------------------------------------------------------
@pytest.mark.parametrize("k0", [0, 1, 13, 20])
def test_state_round_trip_is_bit_exact(k0):
    params = SensorParameters(noise_std=(0.01, 1e-4, 0.02, 1e-3), bias=(1e-3, 0, 0, 1e-5),
                              quantization=(1e-3, 0, 1e-4, 0), sample_period=(4 * H, H, 0, 2 * H),
                              delay=(2, 0, 1, 3), seed=9)
    rows = ramp(60) + 0.123
    sensor = MotionSensor(params, H)
    run(sensor, rows[:k0])
    state = json.loads(json.dumps(sensor.get_state()))
    reference = run(sensor, rows[k0:])
    fresh = MotionSensor(params, H)
    fresh.set_state(state)
    np.testing.assert_array_equal(run(fresh, rows[k0:]), reference)
    fresh.reset()
    np.testing.assert_array_equal(run(fresh, rows), run(MotionSensor(params, H), rows))


def test_flat_names_round_trip():
    params = SensorParameters(noise_std=(1, 2, 3, 4), bias=(5, 6, 7, 8), delay=(1, 2, 3, 4),
                              quantization=(0.1, 0.2, 0.3, 0.4), sample_period=(0, 0.01, 0, 0),
                              seed=3)
    flat = params.flat()
    assert flat["noise_theta_dot"] == 4.0 and flat["delay_z"] == 1 and flat["period_theta"] == 0.01
    assert SensorParameters.from_flat(flat) == params
    assert SensorParameters.from_flat({}) == SensorParameters()


# -- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, pattern", [
    ({"noise_std": (0, -0.1, 0, 0)}, r"MotionSensor: noise_std_theta = -0.1 rad: allowed range "
                                     r"is \[0, inf\)"),
    ({"quantization": (-1, 0, 0, 0)}, r"quantization_z = -1.0 m: allowed range is \[0, inf\)"),
    ({"sample_period": (0, 0, -0.01, 0)}, r"sample_period_z_dot = -0.01 s: allowed range"),
    ({"bias": (0, 0, 0, math.nan)}, r"bias_theta_dot = nan rad/s: must be finite"),
    ({"bias": (0, 0, "x", 0)}, r"bias_z_dot = 'x': must be a real number"),
    ({"delay": (0, 10_001, 0, 0)}, r"delay_theta = 10001 samples: allowed range is \[0, 10000\]"),
    ({"delay": (0, 0, 1.5, 0)}, r"delay_z_dot = 1.5: must be a whole number"),
    ({"noise_std": (0, 0, 0)}, r"noise_std = \(0, 0, 0\): needs 4 values"),
    ({"noise_std": 0.1}, r"noise_std = 0.1: needs 4 values"),
    ({"seed": -1}, r"seed = -1: allowed range is \[0, 2\*\*63 - 1\]"),
    ({"seed": 1.5}, r"seed = 1.5: allowed range"),
])
def test_bad_parameters_name_component_variable_and_range(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        SensorParameters(**kwargs)


@pytest.mark.parametrize("period, step, pattern", [
    (0.012, 0.005, r"period_z = 0.012 s: must be 0 .* or a whole multiple >= 1 of the host "
                   r"step 0.005 s"),
    (0.002, 0.005, r"period_z = 0.002 s: must be 0"),
])
def test_sampling_period_must_be_a_whole_multiple_of_the_host_step(period, step, pattern):
    with pytest.raises(ValueError, match=pattern):
        MotionSensor(SensorParameters(sample_period=(period, 0, 0, 0)), step)


def test_other_bad_calls_are_value_errors():
    with pytest.raises(ValueError, match=r"host step h = 0 s: must be finite and > 0"):
        MotionSensor(SensorParameters(), 0)
    with pytest.raises(ValueError, match=r"params must be SensorParameters"):
        MotionSensor({"noise_z": 1}, H)
    with pytest.raises(ValueError, match=r"unknown parameters \['noise_x'\]"):
        SensorParameters.from_flat({"noise_x": 1.0})
    sensor = MotionSensor(SensorParameters(bias=(0.1, 0, 0, 0)), H)
    with pytest.raises(ValueError, match=r"y must hold 4 values"):
        sensor.step((1.0, 2.0))
    with pytest.raises(ValueError, match=r"input z = inf m: must be finite"):
        sensor.step((math.inf, 0.0, 0.0, 0.0))
    tiny = MotionSensor(SensorParameters(quantization=(5e-324, 0, 0, 0)), H)
    with pytest.raises(ValueError, match=r"quant_z = 5e-324 is not finite"):
        tiny.step((1.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"set_state: malformed state"):
        sensor.set_state({"tick": 1})
    good = sensor.get_state()
    with pytest.raises(ValueError, match=r"buffer of z holds 0 samples"):
        sensor.set_state({**good, "tick": 3, "buffers": [[], [], [], []]})
    with pytest.raises(ValueError, match=r"buffers must hold 4 channels"):
        sensor.set_state({**good, "buffers": [[1.0]]})


# -- in the closed loop --------------------------------------------------------------------------
def test_the_loop_sees_the_measurement_and_the_metrics_see_the_truth():
    # calm water, a +1 cm height bias: the controller regulates the MEASURED z to 0, so the TRUE
    # z settles at -1 cm (craft 1 cm higher), and the recorded z is the true one.
    bias = 0.01
    opt = LoopOptions(controller="afontsmc", significant_wave_height=0.0, stop_time=10.0,
                      sensor=SensorParameters(bias=(bias, 0.0, 0.0, 0.0)))
    res = run_closed_loop(opt)
    late = res["time"] >= 8.0
    # tolerance 5 % of the bias: the terminal-mode convergence of the 1 cm offset is still
    # going on at 8-10 s (measured 2.4e-5 m left), a sign error would miss by 2 cm
    assert abs(res["z"][late].mean() + bias) < 0.05 * bias
    np.testing.assert_array_equal(res["z_meas"][1:], res["z"][1:] + bias)
    assert res["z_meas"][0] == 0.0  # the sensor's start value before its first sample


def test_ideal_sensor_in_the_loop_measures_the_true_states():
    res = run_closed_loop(LoopOptions(stop_time=1.0))
    for c in CHANNELS:
        np.testing.assert_array_equal(res[f"{c}_meas"][1:], res[c][1:])


# -- the optional vertical-acceleration channel acc_z ------------------------------------------
def acc(**kwargs):
    """Parameters with the acc_z channel on and the data-sheet defaults unless given."""
    return SensorParameters(acc_z_enabled=True, **kwargs)


def run_acc(sensor, values):
    return np.array([sensor.step_acc_z(float(v)) for v in values])


def test_acc_z_is_off_by_default_with_data_sheet_noise_and_bias():
    p = SensorParameters()
    assert not p.acc_z_enabled and p.ideal
    # Kongsberg MRU acceleration accuracy 0.01 m/s^2 split into equal white and constant parts
    assert math.hypot(p.acc_z_noise_std, p.acc_z_bias) == pytest.approx(ACC_Z_ACCURACY, rel=1e-15)
    sensor = MotionSensor(p, H)
    assert [sensor.step_acc_z(1.5) for _ in range(5)] == [0.0] * 5
    assert "acc_z" not in sensor.get_state()


def test_acc_z_noise_std_and_bias_match_over_many_samples():
    n = 200_000
    sensor = MotionSensor(acc(seed=11), H)
    p = sensor.params
    err = run_acc(sensor, np.full(n, -0.7)) + 0.7
    # 5 standard errors: of the mean std/sqrt(n), of the std std/sqrt(2 n) (Gaussian); the
    # subtraction of 0.7 adds at most 1e-16 m/s^2, far inside both
    assert abs(err.mean() - p.acc_z_bias) < 5 * p.acc_z_noise_std / math.sqrt(n)
    assert abs(err.std() / p.acc_z_noise_std - 1.0) < 5 / math.sqrt(2 * n)
    e = (err - err.mean()) / err.std()
    assert abs(np.mean(e[1:] * e[:-1])) < 5 / math.sqrt(n)  # white: lag-1 correlation


def test_acc_z_sample_hold_delay_and_quantization_like_the_other_channels():
    n, m, d, q = 60, 4, 2, 0.05
    values = np.arange(n) * 0.013 - 0.2
    p = acc(acc_z_noise_std=0.0, acc_z_bias=0.0, acc_z_quantization=q,
            acc_z_sample_period=m * H, acc_z_delay=d)
    out = run_acc(MotionSensor(p, H), values)
    j = np.maximum(np.arange(n) // m - d, 0)
    np.testing.assert_array_equal(out, np.round(values[j * m] / q) * q)
    # the same stages on a four-channel sensor give the same numbers (one implementation)
    four = MotionSensor(SensorParameters(quantization=(q,) * 4, sample_period=(m * H,) * 4,
                                         delay=(d,) * 4), H)
    np.testing.assert_array_equal(out, run(four, np.repeat(values[:, None], 4, 1))[:, 0])


def test_acc_z_leaves_the_four_channels_bit_identical():
    kw = dict(noise_std=(0.01, 1e-3, 0.02, 2e-3), bias=(0.0, 1e-4, 0.0, 0.0),
              quantization=(0.01, 0.0, 0.0, 1e-4), sample_period=(10 * H, 2 * H, 2 * H, 2 * H),
              delay=(1, 0, 0, 2), seed=9)
    off = MotionSensor(SensorParameters(**kw), H)
    on = MotionSensor(SensorParameters(acc_z_enabled=True, acc_z_sample_period=3 * H, **kw), H)
    rows = ramp(200)
    a = np.array([off.step(tuple(r)) for r in rows])
    b = []
    for k, r in enumerate(rows):
        b.append(on.step(tuple(r)))
        on.step_acc_z(0.1 * k)
    assert np.array(b).tobytes() == a.tobytes()


def test_acc_z_noise_is_seeded_and_independent_of_the_four_channels():
    def noise(seed, std4):
        s = MotionSensor(acc(noise_std=std4, seed=seed), H)
        out = []
        for _ in range(100):
            s.step((0.0,) * 4)
            out.append(s.step_acc_z(0.0))
        return np.array(out)

    np.testing.assert_array_equal(noise(4, (0.0,) * 4), noise(4, (0.01,) * 4))
    assert not np.any(noise(4, (0.0,) * 4) == noise(5, (0.0,) * 4))


def test_acc_z_state_round_trip_is_bit_exact():
    sensor = MotionSensor(acc(acc_z_delay=2, acc_z_sample_period=2 * H, seed=3), H)
    values = np.sin(np.arange(80) * 0.1)
    run_acc(sensor, values[:17])
    state = json.loads(json.dumps(sensor.get_state()))
    ref = run_acc(sensor, values[17:])
    fresh = MotionSensor(sensor.params, H)
    fresh.set_state(state)
    np.testing.assert_array_equal(run_acc(fresh, values[17:]), ref)
    with pytest.raises(ValueError, match="MotionSensor.set_state: malformed acc_z"):
        fresh.set_state({**state, "acc_z": {}})


def test_acc_z_flat_names_and_bad_parameters():
    flat = acc(acc_z_delay=3).flat()
    assert flat["enable_acc_z"] is True and flat["delay_acc_z"] == 3
    assert flat["noise_acc_z"] == ACC_Z_NOISE and flat["bias_acc_z"] == ACC_Z_BIAS
    assert SensorParameters.from_flat(flat) == acc(acc_z_delay=3)
    for kwargs, pattern in [({"acc_z_noise_std": -1.0}, r"noise_acc_z = -1.0 m/s\^2: allowed"),
                            ({"acc_z_bias": math.nan}, r"bias_acc_z = nan"),
                            ({"acc_z_delay": -1}, r"delay_acc_z = -1 samples: allowed"),
                            ({"acc_z_enabled": "yes"}, r"enable_acc_z = 'yes'")]:
        with pytest.raises(ValueError, match="MotionSensor: " + pattern):
            SensorParameters(**kwargs)
    with pytest.raises(ValueError, match="period_acc_z = 0.012 s: must be 0"):
        MotionSensor(acc(acc_z_sample_period=0.012), H)
    with pytest.raises(ValueError, match="input acc_z = inf m/s\\^2: must be finite"):
        MotionSensor(acc(), H).step_acc_z(math.inf)
