"""LQR baseline (foilsim.lqr): the Riccati design against closed forms and scipy, the law, state.

Tolerances: the doubling iteration stops at a relative change of 1e-14 of P and works in double
precision on matrices with condition numbers of about 1e6 (Q spans 1/0.076^2 to
1/(0.076 * 3.3)^2 and 0 on the rates), so P agrees with LAPACK's Schur-based solver to a few
1e-12 relative; 1e-9 leaves room for other machines' rounding of scipy's own result. The same
holds with the servo states and the rate weight (7 states, R about 1.3e3, measured agreement
about 2e-13 relative).
"""

import json
import math

import numpy as np
import pytest
import scipy.linalg

from foilcosim.scenarios import SERVO, loop_options
from foilsim.actuator import ActuatorParameters, FlapServo
from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.controllers import make_controller
from foilsim.estimator import linear_model
from foilsim.lqr import Lqr, LqrGains, design, solve_dare
from foilsim.reference import ReferenceParameters

H = 0.005
REL = 1e-9  # see the module docstring
TAU, RATE = 0.05, math.radians(30.0)  # the physical scenarios' servo
SERVO_GAINS = LqrGains(servo_time_constant=TAU, servo_rate_limit=RATE)


def arrays(d):
    return (np.array(x) for x in (d.f, d.g, d.q, d.r, d.p, d.k))


def test_bryson_weights_are_the_documented_numbers():
    q, r = LqrGains().weights()
    ez, eth = 0.076, math.radians(0.935)
    assert q == pytest.approx((1 / ez**2, 1 / eth**2, 0.0, 0.0, 1 / (ez * 3.3) ** 2), rel=1e-15)
    assert r == pytest.approx((1 / math.radians(45) ** 2,) * 2, rel=1e-15)
    assert len(LqrGains(integral=False).weights()[0]) == 4


@pytest.mark.parametrize("integral", [True, False])
def test_riccati_solution_matches_scipy_and_its_residual_vanishes(integral):
    f, g, q, r, p, k = arrays(design(LqrGains(integral=integral), H))
    ref = scipy.linalg.solve_discrete_are(f, g, q, r)
    assert np.abs(p - ref).max() <= REL * np.abs(ref).max()
    gpg = r + g.T @ p @ g
    residual = f.T @ p @ f - f.T @ p @ g @ np.linalg.solve(gpg, g.T @ p @ f) + q - p
    assert np.abs(residual).max() <= REL * np.abs(p).max()
    assert np.allclose(k, np.linalg.solve(gpg, g.T @ p @ f), rtol=REL, atol=0.0)
    assert np.all(np.abs(np.linalg.eigvals(f - g @ k)) < 1.0)  # the sampled loop is stable


def test_one_state_riccati_equals_the_closed_form():
    # x+ = a x + b u, cost q x^2 + r u^2: b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0
    for a, b, q, r in ((1.2, 0.5, 2.0, 0.3), (0.9, 1.0, 1.0, 1.0), (3.0, 0.01, 5.0, 1e-4)):
        c = r * (1 - a * a) - q * b * b
        p = (-c + math.sqrt(c * c + 4 * b * b * q * r)) / (2 * b * b)
        got = solve_dare([[a]], [[b]], [[q]], [[r]])[0][0]
        assert got == pytest.approx(p, rel=1e-12)  # a scalar: only rounding


def test_sampled_model_is_the_zero_order_hold_of_the_linear_model():
    a, b = linear_model()
    f, g, *_ = arrays(design(LqrGains(integral=False), H))
    m = np.zeros((6, 6))
    m[:4, :4], m[:4, 4:] = a, b
    e = scipy.linalg.expm(m * H)
    assert np.allclose(f, e[:4, :4], rtol=1e-12, atol=1e-15)  # two expm: rounding only
    assert np.allclose(g, e[:4, 4:], rtol=1e-12, atol=1e-15)


def test_feedforward_holds_the_linear_model_on_the_reference():
    a, b = linear_model()
    ff = np.array(design(LqrGains(), H).feedforward)
    ref = np.array([0.2, 0.01, 0.05, -0.02, 0.3, 0.1])
    u = ff @ ref
    assert np.allclose(a[2:] @ ref[:4] + b[2:] @ u, ref[4:], rtol=1e-12, atol=1e-14)


def test_law_on_the_reference_is_the_feedforward_and_integrates_the_heave_error():
    c = Lqr(step=H)
    ff = design(LqrGains(), H).feedforward
    ref = ((0.2, 0.01), (0.05, -0.02), (0.3, 0.1))
    u0, u1, xi, s1, gain = c.step_values(ref[0], ref[1], *ref)
    assert (u0, u1) == pytest.approx(tuple(np.array(ff) @ np.array([*sum(ref, ())])), rel=1e-14)
    assert (xi, s1, gain) == (0.0, 0.0, 0.0)
    c.step_values((0.21, 0.01), ref[1], *ref)
    assert c.integral_state == pytest.approx(0.01 * H, rel=1e-12)


def test_integral_action_removes_the_steady_heave_error_of_the_perturbed_plant():
    step = ReferenceParameters(mode="tanh_step", z_amplitude=0.1, z_step_time=1.0)
    opts = LoopOptions(controller="lqr", significant_wave_height=0.0, stop_time=25.0,
                       reference=step, seed=3)
    with_i = run_closed_loop(opts)
    without = run_closed_loop(LoopOptions(**{**opts.__dict__, "lqr": LqrGains(integral=False)}))
    e_i = abs(with_i["z"][-1] - with_i["z_ref"][-1])
    e_p = abs(without["z"][-1] - without["z_ref"][-1])
    # without: about 1e-5 m left by the 10 % coefficient error of the feed-forward; with: it
    # decays with the integrator's pole (-1/T = -0.30 1/s), 7 time constants after the step
    assert e_p > 5e-6
    assert e_i < 0.1 * e_p


def test_runs_are_deterministic_and_state_round_trips():
    a, b = run_closed_loop(LoopOptions(controller="lqr", stop_time=2.0)), run_closed_loop(
        LoopOptions(controller="lqr", stop_time=2.0))
    assert all(np.array_equal(a[k], b[k]) for k in a)
    c = make_controller("lqr", H)
    x = ((0.01, 0.002), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    for _ in range(5):
        c.step_values(*x)
    saved = c.get_state()
    after = c.step_values(*x)
    c2 = Lqr(step=H)
    c2.set_state(saved)
    assert c2.step_values(*x) == after


def test_command_is_limited_to_the_design_flap_bound():
    c = Lqr(LqrGains(max_flap=0.1), step=H)
    u0, u1, *_ = c.step_values((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert (u0, u1) == (0.1, 0.1)  # 1 m too deep: both flaps full lift


@pytest.mark.parametrize("kwargs, match", [
    ({"max_error": (0.0, 0.01)}, "max_error_z"),
    ({"max_flap": 2.0}, "max_flap"),
    ({"settle_time": math.nan}, "settle_time"),
    ({"integral": 1}, "integral"),
])
def test_bad_gains_are_refused_with_the_name_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LqrGains(**kwargs)


def test_bad_inputs_and_state_are_refused():
    c = Lqr(step=H)
    with pytest.raises(ValueError, match="Lqr.step.*x1"):
        c.step_values((math.nan, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError, match="x_int"):
        c.set_state({**c.get_state(), "x_int": math.inf})
    with pytest.raises(ValueError, match="step"):
        Lqr(step=0.0)


# -------------------------------------------------------------------------------------------
# the design told the servo it commands (lag states, Bryson rate weight)
# -------------------------------------------------------------------------------------------
def test_paper_design_is_the_documented_five_state_design():
    # docs/decisions.md, "LQR baseline": K printed to 3 significant digits; each entry within
    # half a unit of its last printed digit (the printing's rounding)
    doc = [[-6.61, 36.1, -0.240, 2.19, -1.97], [-6.85, -26.4, -0.325, -1.78, -2.04]]
    half = [[0.005, 0.05, 0.0005, 0.005, 0.005], [0.005, 0.05, 0.0005, 0.005, 0.005]]
    told_nothing = LqrGains(servo_time_constant=0.0, servo_rate_limit=0.0)
    assert told_nothing == LqrGains()
    d = design(told_nothing, H)
    assert np.all(np.abs(np.array(d.k) - doc) <= half)
    assert np.array(d.cross).shape == (5, 2) and not np.any(d.cross)
    c = Lqr(step=H)
    assert c.servo_flap is None and c.get_state()["servo"] is None


def _servo_blocks(gains):
    """F, G, Q, R, N of the module docstring built with numpy from the 5-state design."""
    base = design(LqrGains(), H)
    f5, g5, q5, r = (np.array(x) for x in (base.f, base.g, base.q, base.r))
    a = math.exp(-H / gains.servo_time_constant)
    f = np.zeros((7, 7))
    f[:5, :5], f[:5, 5:], f[5:, 5:] = f5, a * g5, a * np.eye(2)
    g = np.vstack([(1 - a) * g5, (1 - a) * np.eye(2)])
    q = np.zeros((7, 7))
    q[:5, :5] = q5
    n = np.zeros((7, 2))
    if gains.servo_rate_limit > 0:  # y = C s + D u = c (u - delta), W = 1/r_max^2
        c = (1 - a) / H
        cm, dm = np.hstack([np.zeros((2, 5)), -c * np.eye(2)]), c * np.eye(2)
        w = np.eye(2) / gains.servo_rate_limit ** 2
        q, r, n = q + cm.T @ w @ cm, r + dm.T @ w @ dm, cm.T @ w @ dm
    return f, g, q, r, n


@pytest.mark.parametrize("gains", [SERVO_GAINS, LqrGains(servo_time_constant=TAU)],
                         ids=["lag and rate", "lag only"])
def test_servo_design_matches_scipy_with_the_cross_weight(gains):
    d = design(gains, H)
    f, g, q, r, n = _servo_blocks(gains)
    # the same blocks: different operation order only (products of 2-3 factors, rounding)
    for got, want in ((d.f, f), (d.g, g), (d.q, q), (d.r, r), (d.cross, n)):
        assert np.allclose(got, want, rtol=1e-14, atol=1e-300)
    p, k = np.array(d.p), np.array(d.k)
    ref = scipy.linalg.solve_discrete_are(f, g, q, r, s=n)
    assert np.abs(p - ref).max() <= REL * np.abs(ref).max()
    k_ref = np.linalg.solve(r + g.T @ ref @ g, g.T @ ref @ f + n.T)
    assert np.abs(k - k_ref).max() <= REL * np.abs(k_ref).max()
    assert k.shape == (2, 7)
    assert np.all(np.abs(np.linalg.eigvals(f - g @ k)) < 1.0)  # the sampled loop is stable


def test_replica_servo_is_the_actuator_servo_driven_by_the_commands():
    c = Lqr(SERVO_GAINS, step=H)
    servo = FlapServo(ActuatorParameters(rate_limit=RATE, time_constant=TAU))
    ref = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    limited = 0
    for n in range(200):  # a 0.3 m heave offset then a pitch swing: the rate limit binds
        x1 = (0.3, 0.0) if n < 100 else (0.0, 0.05 * math.sin(0.2 * n))
        u0, u1, *_ = c.step_values(x1, (0.0, 0.0), *ref)
        servo.step_values((u0, u1), H)
        limited += any(servo.get_state()["rate_limited"])
        assert c.servo_flap == servo.flap_values  # the same function, bit for bit
        assert c.get_state()["servo"] == servo.get_state()
    assert limited > 10


def test_law_with_the_servo_feeds_back_the_replica_deviation_from_the_feedforward():
    c = Lqr(SERVO_GAINS, step=H)
    d = design(SERVO_GAINS, H)
    ff, k = np.array(d.feedforward), np.array(d.k)
    ref = ((0.2, 0.01), (0.05, -0.02), (0.3, 0.1))
    r6 = np.array([*sum(ref, ())])
    x1, x2 = (0.21, 0.012), (0.04, -0.01)
    c.step_values(x1, x2, *ref)  # moves the replica and x_I
    delta, xi = np.array(c.servo_flap), c.integral_state
    u = c.step_values(x1, x2, *ref)[:2]
    uff = ff @ r6
    s = np.array([x1[0] - 0.2, x1[1] - 0.01, x2[0] - 0.05, x2[1] + 0.02, xi,
                  *(delta - uff)])
    assert u == pytest.approx(tuple(uff - k @ s), rel=1e-12, abs=1e-15)  # operation order


def test_state_with_the_replica_round_trips_through_json_bit_exactly():
    c = Lqr(SERVO_GAINS, step=H)
    x = ((0.05, 0.004), (0.01, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    for _ in range(7):
        c.step_values(*x)
    saved = json.loads(json.dumps(c.get_state()))
    assert saved["version"] == 2 and saved["servo"]["flap"] == list(c.servo_flap)
    after = [c.step_values(*x) for _ in range(3)]
    c2 = Lqr(SERVO_GAINS, step=H)
    c2.set_state(saved)
    assert c2.get_state() == saved
    assert [c2.step_values(*x) for _ in range(3)] == after
    c2.reset()
    assert c2.servo_flap == (0.0, 0.0) and c2.integral_state == 0.0


@pytest.mark.parametrize("kwargs, match", [
    ({"servo_time_constant": -0.05}, r"LqrGains\.servo_time_constant = -0\.05: allowed range "
                                     r"is \[0, 10\]"),
    ({"servo_time_constant": TAU, "servo_rate_limit": -1.0},
     r"LqrGains\.servo_rate_limit = -1\.0: allowed range is \[0, 100\]"),
    ({"servo_time_constant": math.inf}, "servo_time_constant"),
    ({"servo_rate_limit": RATE}, r"servo_rate_limit .* with servo_time_constant = 0"),
])
def test_bad_servo_is_refused_with_the_name_and_range(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LqrGains(**kwargs)


@pytest.mark.parametrize("servo, match", [
    (None, "servo = None"),
    ({"flap": [0.0, 2.0], "position_limited": [False, False], "rate_limited": [False, False]},
     "flap must be 2 floats within"),
    ({"flap": [0.0, 0.0], "position_limited": [0, False], "rate_limited": [False, False]},
     "position_limited must be 2 booleans"),
])
def test_bad_replica_state_is_refused_and_nothing_changes(servo, match):
    c = Lqr(SERVO_GAINS, step=H)
    c.step_values((0.05, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    before = c.get_state()
    with pytest.raises(ValueError, match=match):
        c.set_state({**before, "n": 0, "x_int": 1.0, "servo": servo})
    assert c.get_state() == before
    with pytest.raises(ValueError, match="must be null"):
        Lqr(step=H).set_state({**Lqr(step=H).get_state(), "servo": before["servo"]})


def test_physical_scenarios_tell_the_lqr_the_servo_and_it_keeps_control():
    opt = loop_options("physical", LoopOptions(controller="lqr", stop_time=8.0, seed=0))
    assert opt.lqr.servo_time_constant == SERVO["time_constant"].value == opt.time_constant
    assert opt.lqr.servo_rate_limit == SERVO["rate_limit"].value == opt.rate_limit
    assert loop_options("paper", LoopOptions()).lqr == LqrGains()
    r = run_closed_loop(opt)  # the design without the servo left the envelope within 2-5 s
    assert np.abs(r["z"]).max() < 0.5
