"""LQR baseline (foilsim.lqr): the Riccati design against closed forms and scipy, the law, state.

Tolerances: the doubling iteration stops at a relative change of 1e-14 of P and works in double
precision on matrices with condition numbers of about 1e6 (Q spans 1/0.076^2 to
1/(0.076 * 3.3)^2 and 0 on the rates), so P agrees with LAPACK's Schur-based solver to a few
1e-12 relative; 1e-9 leaves room for other machines' rounding of scipy's own result.
"""

import math

import numpy as np
import pytest
import scipy.linalg

from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.controllers import make_controller
from foilsim.estimator import linear_model
from foilsim.lqr import Lqr, LqrGains, design, solve_dare
from foilsim.reference import ReferenceParameters

H = 0.005
REL = 1e-9  # see the module docstring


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
