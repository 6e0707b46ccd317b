"""Core state estimator (foilsim.estimator): model, expm, Riccati, schedule, pass-through, state."""

import json
import math
import struct
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from foilsim import estimator as est_mod
from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.estimator import (
    EstimatorParameters,
    StateEstimator,
    discretize,
    expm,
    linear_model,
    matmul,
)
from foilsim.plant import NOMINAL, linearize
from foilsim.sensor import ACC_Z_BIAS, MotionSensor, SensorParameters

H = 0.005
DEG = math.pi / 180.0
# the physical scenario's sampling (foilcosim.scenarios), without noise
SCHEDULE = {"period_z": 0.05, "delay_z": 1, "period_theta": 0.01, "period_z_dot": 0.01,
            "period_theta_dot": 0.01}
SINGLE_RATE = {"period_z": 0.0, "delay_z": 0, "period_theta": 0.0, "period_z_dot": 0.0,
               "period_theta_dot": 0.0}


def sensor_params(**kw):
    return SensorParameters(
        sample_period=(kw.get("period_z", 0.0), kw.get("period_theta", 0.0),
                       kw.get("period_z_dot", 0.0), kw.get("period_theta_dot", 0.0)),
        delay=(kw.get("delay_z", 0), kw.get("delay_theta", 0), kw.get("delay_z_dot", 0),
               kw.get("delay_theta_dot", 0)))


# -- model and discretization ------------------------------------------------------------------
def test_linear_model_is_the_plant_linearization_in_measured_coordinates():
    a_x, b_x = linearize(NOMINAL)
    t = np.eye(4)
    t[2, 1] = -NOMINAL.speed  # z_dot = w - U theta
    a, b = linear_model(NOMINAL)
    # tolerance: the same products in another rounding order (a few ulps of the largest entry)
    assert np.allclose(a, t @ a_x @ np.linalg.inv(t), rtol=1e-13, atol=1e-12)
    assert np.allclose(b, t @ b_x, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("scale", [1e-3, 0.3, 1.0, 20.0])
def test_expm_matches_scipy(scale):
    m = np.random.default_rng(3).normal(size=(8, 8)) * scale
    ref = scipy.linalg.expm(m)
    # tolerance: Taylor truncation is below double rounding; squaring s times amplifies the
    # rounding of the scaled series by about 2^s ||m||, so 1e-12 of the largest entry
    assert np.abs(expm(m) - ref).max() <= 1e-12 * np.abs(ref).max() * max(1.0, scale)


def test_discretization_matches_scipy_zero_order_hold():
    a, b = linear_model()
    f, g = discretize(a, b, H)
    m = np.zeros((8, 8))
    m[:4, :4], m[2, 4], m[3, 5], m[:4, 6:] = a, 1.0, 1.0, b
    ref = scipy.linalg.expm(m * H)
    assert np.allclose(f, ref[:6, :6], rtol=0, atol=1e-14)  # entries O(1): rounding level
    assert np.allclose(g, ref[:6, 6:], rtol=0, atol=1e-14)
    assert np.array_equal(f[4:], np.eye(6)[4:])  # the disturbances walk: rows exactly identity


def test_matmul_is_the_matrix_product():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 7)), rng.normal(size=(7, 3))
    assert np.allclose(matmul(a, b), a @ b, rtol=1e-14, atol=1e-14)


# -- Riccati ------------------------------------------------------------------------------------
def test_single_rate_gains_equal_the_discrete_riccati_solution():
    p = EstimatorParameters(enabled=True, **SINGLE_RATE)
    est = StateEstimator(p, H)
    assert est.schedule.period == 1 and est.n == 6
    hm = np.zeros((4, 6))
    hm[range(4), range(4)] = 1.0
    r = np.diag([p.variance(c) for c in ("z", "theta", "z_dot", "theta_dot")])
    q = np.diag([0, 0, 0, 0, p.disturbance_walk[0] ** 2 * H, p.disturbance_walk[1] ** 2 * H])
    prior = scipy.linalg.solve_discrete_are(est.f.T, hm.T, q, r)
    post = prior - prior @ hm.T @ np.linalg.solve(hm @ prior @ hm.T + r, hm @ prior)
    phase = est.phases[0]
    # tolerance: the recursion stops when P changes by <= 1e-12 relative per step; its distance
    # to the fixed point is that over (1 - contraction), and the sequential scalar updates equal
    # the batch update up to rounding: 1e-7 relative covers both with margin
    assert np.abs(phase.prior - prior).max() <= 1e-7 * np.abs(prior).max()
    assert np.abs(phase.posterior - post).max() <= 1e-7 * np.abs(post).max()
    assert est.covariance_trace == 0.0  # before the first tick


def test_single_rate_gains_with_the_accelerometer_bias_equal_the_riccati_solution():
    p = EstimatorParameters(enabled=True, use_acc_z=True, period_acc_z=0.0, **SINGLE_RATE)
    est = StateEstimator(p, H)
    assert est.schedule.period == 1 and est.n == 7
    f = np.eye(7)
    f[:6, :6] = est.f
    hm = np.zeros((5, 7))
    hm[range(4), range(4)] = 1.0
    hm[4, :4], hm[4, 4], hm[4, 6] = est.a[2], 1.0, 1.0  # y_acc = A_xi[2] xi + d_z + b
    r = np.diag([p.variance(c) for c in est_mod.CHANNELS])
    q = np.diag([0, 0, 0, 0, p.disturbance_walk[0] ** 2 * H, p.disturbance_walk[1] ** 2 * H,
                 p.bias_walk_acc_z ** 2 * H])
    prior = scipy.linalg.solve_discrete_are(f.T, hm.T, q, r)
    phase = est.phases[0]
    # tolerance: as above (1e-7 of the largest entry); the bias's own entries, about 1e-5 of the
    # largest, are checked relative to themselves: the recursion also stops on b's variance
    # changing by <= 1e-12 of itself, and scipy's solver is accurate to about 1e-10 there
    assert np.abs(phase.prior - prior).max() <= 1e-7 * np.abs(prior).max()
    assert abs(phase.prior[6, 6] - prior[6, 6]) <= 1e-6 * prior[6, 6]


def test_riccati_not_converging_is_a_named_error(monkeypatch):
    monkeypatch.setattr(est_mod, "MAX_RICCATI_STEPS", 20)
    with pytest.raises(ValueError, match="StateEstimator: the Riccati recursion did not converge"):
        StateEstimator(EstimatorParameters(enabled=True), H)


# -- tracking on the linear model ------------------------------------------------------------------
def stabilizing_gain(est):
    """An LQR state feedback of the (open-loop unstable) linear model, so the test plant stays
    bounded; the estimator only sees the resulting flaps as known input."""
    f, g = est.f[:4, :4], est.g[:4]
    p = scipy.linalg.solve_discrete_are(f, g, np.diag([100.0, 100.0, 1.0, 1.0]), np.eye(2))
    return np.linalg.solve(g.T @ p @ g + np.eye(2), g.T @ p @ f).tolist()


def simulate(est, n, sensor, d=(0.3, -0.05), acc=None):
    """The estimator's own linear model as the plant (constant disturbance, flaps from a state
    feedback plus tones), measured by the real MotionSensor; the estimation errors per tick."""
    f, g, kc = est.f.tolist(), est.g.tolist(), stabilizing_gain(est)
    s = [0.02, -0.004, 0.05, 0.01, d[0], d[1]]
    errs = []
    u = (0.0, 0.0)
    for k in range(n):
        if k:  # u: the flaps held over the step into tick k
            u = tuple(-sum(kc[i][j] * s[j] for j in range(4)) + 0.03 * math.sin(0.013 * k + i)
                      for i in range(2))
            s = [sum(f[r][j] * s[j] for j in range(6)) + g[r][0] * u[0] + g[r][1] * u[1]
                 for r in range(6)]
        m = sensor.step(tuple(s[:4]))
        a_z = acc(s, u) if acc else 0.0
        x = est.step(m, u, a_z)
        errs.append([x[i] - s[i] for i in range(6)])
    return np.array(errs)


def test_noise_free_linear_plant_is_tracked_exactly_with_the_sensor_schedule():
    est = StateEstimator(EstimatorParameters(enabled=True, **SCHEDULE), H)
    err = simulate(est, 6000, MotionSensor(sensor_params(**SCHEDULE), H))
    # after 30 s the initial error (d starts at 0) has decayed through the filter's poles: what
    # remains is rounding (the states are O(0.1))
    assert np.abs(err[-200:]).max() < 1e-9
    assert np.abs(err[:10]).max() > 1e-4  # it did start wrong


def test_ignoring_the_height_latency_leaves_an_error():
    wrong = StateEstimator(EstimatorParameters(enabled=True, **{**SCHEDULE, "delay_z": 0}), H)
    err = simulate(wrong, 6000, MotionSensor(sensor_params(**SCHEDULE), H))
    assert np.abs(err[-200:, 0]).max() > 1e-5


def test_held_values_between_samples_are_not_used():
    p = EstimatorParameters(enabled=True)
    sensor = MotionSensor(sensor_params(**SCHEDULE), H)
    a, b = StateEstimator(p, H), StateEstimator(p, H)
    periods = a.schedule.ticks
    for k in range(400):
        y = (0.01 * math.sin(0.05 * k), 0.002 * math.cos(0.03 * k), 0.01, -0.001)
        m = sensor.step(y)
        junk = tuple(v if k % periods[i] == 0 else v + 1.0 for i, v in enumerate(m))
        u = (0.01, -0.01)
        assert a.step(m, u) == b.step(junk, u)


def error_decay_ticks(est, factor):
    """Host ticks after which the slowest mode of the filter's error dynamics (the spectral
    radius of prod_p (I - K_p H_p) F_p over one schedule period) has decayed by ``factor``."""
    sched, phi = est.schedule, np.eye(est.n)
    obs = [est_mod._observation(sched, est.a, i) for i in range(5)]
    for k in range(1, sched.period + 1):
        m = est_mod._transition(est.f, sched, k % sched.period)
        for i, g in zip(est.phases[k % sched.period].channels,
                        est.phases[k % sched.period].gains, strict=True):
            m = (np.eye(est.n) - np.outer(g, obs[i])) @ m
        phi = m @ phi
    rho = max(abs(np.linalg.eigvals(phi)))
    return int(math.ceil(-math.log(factor) / math.log(rho))) * sched.period


def test_accelerometer_channel_tracks_a_synthetic_signal_and_its_sign_matters():
    kw = {**SCHEDULE, "use_acc_z": True}
    est = StateEstimator(EstimatorParameters(enabled=True, **kw), H)
    a, b = est.a[2].tolist(), est.b[2].tolist()

    def acc(s, u):  # z_ddot, down positive: the z_ddot row of the model
        return sum(a[j] * s[j] for j in range(4)) + s[4] + b[0] * u[0] + b[1] * u[1]

    err = simulate(est, 8000, MotionSensor(sensor_params(**SCHEDULE), H), acc=acc)
    assert np.abs(err[-200:]).max() < 1e-9  # 40 s: the slowest error mode has decayed
    assert abs(est.innovations[4]) < 1e-9 and abs(est.acc_bias) < 1e-9
    flipped = StateEstimator(EstimatorParameters(enabled=True, **kw), H)
    err = simulate(flipped, 6000, MotionSensor(sensor_params(**SCHEDULE), H),
                   acc=lambda s, u: -acc(s, u))
    assert np.abs(err[-200:, 0]).max() > 1e-4


def test_a_constant_accelerometer_bias_is_estimated_exactly_on_the_linear_model():
    bias = ACC_Z_BIAS  # the sensor's default bias (Kongsberg MRU figure), positive
    kw = {**SCHEDULE, "use_acc_z": True}
    est = StateEstimator(EstimatorParameters(enabled=True, **kw), H)
    a, b = est.a[2].tolist(), est.b[2].tolist()

    def acc(s, u):  # z_ddot read with the constant bias
        return sum(a[j] * s[j] for j in range(4)) + s[4] + b[0] * u[0] + b[1] * u[1] + bias

    # noise free, the filter's model is exact: the error (initially the bias itself and the
    # disturbances, O(0.3)) decays through the filter's slowest mode; run until that mode has
    # decayed by 1e12, so what remains is rounding (states O(0.1): 1e-9 is many ulps above it)
    n = error_decay_ticks(est, 1e12)
    assert 200 < n < 20000  # the bias is learnt in seconds, not instantly
    err = simulate(est, n + 200, MotionSensor(sensor_params(**SCHEDULE), H), acc=acc)
    assert abs(est.acc_bias - bias) < 1e-9
    assert np.abs(err[-200:]).max() < 1e-9  # z..theta_dot and d: the bias is not lumped into d_z


# -- pass-through, errors, state -------------------------------------------------------------
def test_disabled_is_exact_pass_through():
    est = StateEstimator(EstimatorParameters(enabled=False), H)
    for m in [(-0.0, 1e-300, 0.1 + 0.2, -7.5), (3.0, -2.0, 0.0, 1.0 / 3.0)]:
        out = est.step(m, (0.1, 0.2), 5.0)
        assert struct.pack("<4d", *out[:4]) == struct.pack("<4d", *m)
        assert out[4:] == (0.0, 0.0)
    assert est.covariance_trace == 0.0 and est.innovations == (0.0,) * 5


@pytest.mark.parametrize("kwargs, match", [
    ({"noise_z": -1.0}, "StateEstimator: noise_z = -1.0: must be a finite number >= 0"),
    ({"noise_theta": math.nan}, "noise_theta = nan"),
    ({"delay_z": 1.5}, "delay_z = 1.5: must be a whole number of samples in \\[0, 10\\]"),
    ({"delay_theta": 11}, "delay_theta = 11"),
    ({"noise_z_dot": 0.0, "quant_z_dot": 0.0}, "noise_z_dot and quant_z_dot are both 0"),
    ({"use_acc_z": True, "noise_acc_z": 0.0}, "noise_acc_z and quant_acc_z are both 0"),
    ({"disturbance_walk": (0.0, 1.0)}, "disturbance_walk = \\(0.0, 1.0\\)"),
    ({"riccati_tolerance": 0.1}, "riccati_tolerance = 0.1: allowed range"),
    ({"bias_walk_acc_z": 0.0}, "bias_walk_acc_z = 0.0 m/s2: allowed range is \\[1e-9, 1\\]"),
    ({"bias_walk_acc_z": math.inf}, "bias_walk_acc_z = inf m/s2"),
    ({"enabled": 1}, "enabled = 1: must be true or false"),
])
def test_bad_parameters_are_named_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EstimatorParameters(**kwargs)


def test_bad_schedule_and_step_are_named_errors():
    with pytest.raises(ValueError, match="StateEstimator: period_z = 0.012 s: must be 0"):
        StateEstimator(EstimatorParameters(enabled=True, period_z=0.012), H)
    with pytest.raises(ValueError, match="StateEstimator: host step h = 0.0 s"):
        StateEstimator(EstimatorParameters(enabled=True), 0.0)
    with pytest.raises(ValueError, match="repeat every"):
        StateEstimator(EstimatorParameters(enabled=True, period_z=9.995, period_theta=9.99), H)


def test_non_finite_input_is_a_named_error():
    est = StateEstimator(EstimatorParameters(enabled=True), H)
    with pytest.raises(ValueError, match="StateEstimator.step: input theta_dot_meas = inf"):
        est.step((0.0, 0.0, 0.0, math.inf), (0.0, 0.0))
    with pytest.raises(ValueError, match="input flap_aft = nan"):
        est.step((0.0, 0.0, 0.0, 0.0), (0.0, math.nan))


def drive(est, k0, n):
    out = []
    for k in range(k0, k0 + n):
        m = (0.01 * math.sin(0.05 * k), 0.002 * math.cos(0.03 * k), 0.01 * math.sin(0.2 * k),
             -0.001 * k)
        x = est.step(m, (0.01 * math.sin(0.1 * k), 0.0), 0.2 * math.cos(0.07 * k))
        out.append((*x, *est.innovations, est.covariance_trace, est.acc_bias))
    return out


@pytest.mark.parametrize("use_acc_z", [False, True])
def test_state_round_trip_is_bit_exact_through_json(use_acc_z):
    p = EstimatorParameters(enabled=True, use_acc_z=use_acc_z)
    est = StateEstimator(p, H)
    drive(est, 0, 37)
    state = json.loads(json.dumps(est.get_state()))
    assert len(state["x"]) == (8 if use_acc_z else 7)  # xi, d, (b), the height register
    ref = drive(est, 37, 50)
    assert (ref[-1][-1] != 0.0) == use_acc_z  # the bias estimate moves only with the channel
    other = StateEstimator(p, H)
    other.set_state(state)
    assert struct.pack(f"<{13 * 50}d", *sum(drive(other, 37, 50), ())) == struct.pack(
        f"<{13 * 50}d", *sum(ref, ()))


@pytest.mark.parametrize("state, match", [
    ({"tick": 1}, "malformed state"),
    ({"tick": -1, "x": [0.0] * 7, "innovations": [0.0] * 5}, "tick = -1"),
    ({"tick": 2, "x": [0.0] * 6, "innovations": [0.0] * 5}, "x = .*needs 7 finite floats"),
    ({"tick": 2, "x": [0.0] * 7, "innovations": [math.nan] * 5}, "innovations = "),
    ({"tick": 2, "x": [0.0] * 7, "innovations": [0.0] * 5, "acc": True},
     "x = .*needs 8 finite floats"),
])
def test_bad_state_is_a_named_error_and_changes_nothing(state, match):
    acc = state.pop("acc", False)
    est = StateEstimator(EstimatorParameters(enabled=True, use_acc_z=acc), H)
    drive(est, 0, 5)
    before = est.get_state()
    with pytest.raises(ValueError, match="StateEstimator.set_state: " + match):
        est.set_state(state)
    assert est.get_state() == before


ACC_SCRIPT = r"""
import hashlib, math
from foilsim.estimator import EstimatorParameters, StateEstimator
est = StateEstimator(EstimatorParameters(enabled=True, use_acc_z=True), 0.005)
out = [g for ph in est.phases for gains in ph.gains for g in gains]
for k in range(400):  # inputs from a logistic map: IEEE products only, no libm
    v = 0.3 if k == 0 else 3.9 * v * (1.0 - v)
    out.extend(est.step((0.01 * v, 0.001 * v, 0.02 * v, -0.002 * v), (0.01 * v, -0.01 * v),
                        0.5 * v - 0.2))
    out.append(est.acc_bias)
print(hashlib.sha256(" ".join(float(x).hex() for x in out).encode()).hexdigest())
"""


def test_accelerometer_gains_and_estimates_are_the_same_bits_under_other_cpu_kernels():
    # the bias state's Riccati recursion and updates, under the numpy / OpenBLAS settings of
    # tests/cpu_kernels.py (the four-channel filter: tests/unit/test_core_reproducible.py)
    from cpu_kernels import other_environments, run_under

    reference = run_under(ACC_SCRIPT, {}).strip()
    for name, env in other_environments().items():
        assert run_under(ACC_SCRIPT, env).strip() == reference, name


def test_two_runs_give_identical_bytes():
    runs = [drive(StateEstimator(EstimatorParameters(enabled=True), H), 0, 300) for _ in range(2)]
    assert runs[0] == runs[1]


# -- closed loop in-process: TSMC on exact states, physical servo and sensor ---------------------
KEYS = ("z", "theta", "z_dot", "theta_dot")


def estimation_run(seed, scenario="physical", stop=20.0, skip=1.0, **changes):
    """The tuning set-up of docs/decisions.md, "State estimator": TSMC on EXACT states with the
    scenario's servo (the filter does not act on the loop); the scenario's sensor (noise seed
    ``seed``) and estimator (``changes`` replace its parameters) run beside it on the recorded
    true states, z_ddot and applied flaps. Returns the RMS error (estimate - true) and
    (measurement - true) per channel over t >= skip, and the bias estimate per tick."""
    from foilcosim.scenarios import loop_options  # the scenario's values

    opt = loop_options(scenario)
    exact = SensorParameters(acc_z_enabled=True, acc_z_noise_std=0.0, acc_z_bias=0.0)
    res = run_closed_loop(LoopOptions(controller="tsmc", seed=seed, stop_time=stop,
                                      rate_limit=opt.rate_limit,
                                      time_constant=opt.time_constant, sensor=exact))
    sensor = MotionSensor(replace(opt.sensor, seed=seed), H)
    est = StateEstimator(replace(opt.estimator, **changes), H)
    err, raw, bias = [], [], []
    for k in range(1, res["time"].size):  # tick k - 1 at t_k; flaps applied over [t_k-1, t_k]
        y = tuple(float(res[c][k]) for c in KEYS)
        m = sensor.step(y)
        a = sensor.step_acc_z(float(res["acc_z_meas"][k]))  # the exact channel: z_ddot itself
        x = est.step(m, (float(res["flap_fore"][k - 1]), float(res["flap_aft"][k - 1])), a)
        err.append([x[i] - y[i] for i in range(4)])
        raw.append([m[i] - y[i] for i in range(4)])
        bias.append(est.acc_bias)
    w = res["time"][1:] >= skip
    return (np.sqrt((np.array(err)[w] ** 2).mean(axis=0)),
            np.sqrt((np.array(raw)[w] ** 2).mean(axis=0)), np.array(bias))


def test_closed_loop_estimation_error_is_below_the_sensor_noise():
    err, raw, _ = estimation_run(seed=12)  # outside the evaluation set 0-9 and the tuning 11
    assert (err < raw).all()
    # bounds about 1.5x the values measured on seed 12 (2.29 mm, 0.0052 deg, 4.79 mm/s,
    # 0.028 deg/s; docs/decisions.md, "State estimator"): a regression guard, not a claim
    assert err[0] < 3.5e-3 and err[1] < 0.008 * DEG
    assert err[2] < 7e-3 and err[3] < 0.042 * DEG


def test_with_the_accelerometer_the_bias_is_learnt_and_z_dot_improves():
    # seed 12: outside the evaluation seeds 0-9 and the tuning seed 11
    plain, raw, _ = estimation_run(seed=12)
    acc, _, bias = estimation_run(seed=12, scenario="physical-accel")
    # measured on seed 12 (docs/decisions.md, "State estimator"): z_dot 1.78 against 4.79 mm/s
    # without the accelerometer, z 2.23 against 2.29 mm, the bias's RMS error over t >= 10 s
    # 0.0018 m/s2 (true 0.0071); bounds about 1.5x those: a regression guard, not a claim
    assert acc[2] < 2.7e-3 < plain[2]
    assert acc[0] < 1.1 * plain[0] and (acc < raw).all()
    late = bias[int(10.0 / H):]
    assert np.sqrt(np.mean((late - ACC_Z_BIAS) ** 2)) < 2.7e-3
