"""Tests of foilsim.observer (FNDOB / DOB, paper eqs 13-15) in-process on the core plant.

The unstable plant is held by an LQR state feedback computed here from foilsim.plant.linearize
(the observer is not in that loop, so FNDOB and DOB see the same trajectory). Disturbances are
injected through PlantModel's ``forcing`` with the nominal coefficients (no perturbation), so the
true lumped disturbance is the injected (dZ, dM) mapped through the mass matrix; the truth used is
PlantModel.outputs(u).dist_z / dist_theta.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg as sla

from foilsim.fractional import gl_weights
from foilsim.observer import DisturbanceObserver, ObserverParameters, sig
from foilsim.plant import PlantModel, linearize
from foilsim.reference import HeightReference, ReferenceParameters

G = np.array([10.0, 12.0])  # paper Table 2 default gains g_z, g_theta [1/s]
ZERO = (0.0, 0.0)


def _lqr_gain() -> np.ndarray:
    a, b = linearize()
    q = np.diag([100.0, 100.0, 1.0, 1.0])
    r = np.eye(2)
    p = sla.solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)


K_LQR = _lqr_gain()


def run_loop(forcing, h, duration, x0=(0.0, 0.0, 0.0, 0.0), **obs_kwargs):
    """Plant + LQR; FNDOB and DOB fed the same measurements. Returns t, truth, {name: d_hat}."""
    plant = PlantModel(forcing=forcing, x0=x0)
    n_sub = round(h / plant.h)
    observers = {
        "FNDOB": DisturbanceObserver(ObserverParameters(fractional=True, **obs_kwargs), h),
        "DOB": DisturbanceObserver(ObserverParameters(fractional=False, **obs_kwargs), h),
    }
    n = round(duration / h)
    t = np.arange(n + 1) * h
    truth = np.empty((n + 1, 2))
    est = {name: np.empty((n + 1, 2)) for name in observers}
    u_held = np.zeros(2)  # flaps held over the step that just ended
    for k in range(n + 1):
        y = plant.outputs(u_held)
        truth[k] = (y.dist_z, y.dist_theta)
        for name, obs in observers.items():
            est[name][k] = obs.step(
                (y.z, y.theta), (y.z_dot, y.theta_dot), u_held, ZERO, ZERO, ZERO
            )
        u = -K_LQR @ np.array(plant.x)
        if k < n:
            plant.advance(u, n_sub)
        u_held = u
    return t, truth, est


def step_forcing(t_on, dz, dm):
    def forcing(times):
        on = (times >= t_on).astype(float)
        return dz * on, dm * on

    return forcing


T_STEP = 0.5
W_SIN = 2.0  # rad/s, wave-like frequency (ITTC peak about 1 rad/s, docs/model.md section 4)


def sin_forcing(times):
    return 1.5 * np.sin(W_SIN * times), 0.1 * np.sin(W_SIN * times + 0.7)


@pytest.fixture(scope="module", params=[1e-3, 5e-3], ids=["h=1ms", "h=5ms"])
def step_run(request):
    h = request.param
    return (h, *run_loop(step_forcing(T_STEP, 1.0, 0.1), h, 2.0))


@pytest.fixture(scope="module", params=[1e-3, 5e-3], ids=["h=1ms", "h=5ms"])
def sin_run(request):
    h = request.param
    return (h, *run_loop(sin_forcing, h, 10.0))


def rms(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


# -- convergence ---------------------------------------------------------------------------------
def test_step_error_decays_at_rate_g(step_run):
    h, t, truth, est = step_run
    sel = (t >= T_STEP + 0.05) & (t <= T_STEP + 0.6)
    for name, d_hat in est.items():
        err = truth - d_hat
        rates = [float(-np.polyfit(t[sel], np.log(np.abs(err[sel, ch])), 1)[0]) for ch in range(2)]
        print(f"h={h * 1e3:.0f} ms {name}: fitted decay rates {rates} vs g {G.tolist()}")
        # The discrete error is exactly a^k = exp(-g t_k) for a step (exponential integrator of
        # the step-mean disturbance); the residual is the O(g h^2 dm/dt) trapezoid error on the
        # model terms while the plant moves (measured <= 0.11 % at 5 ms): 1 % band.
        np.testing.assert_allclose(rates, G, rtol=0.01)
        # Constant disturbance: unit DC gain, the error vanishes (exp(-15) * 0.44 ~ 1e-7).
        assert np.all(np.abs(err[-1]) < 1e-6)


def test_step_fndob_vs_dob_from_rest(step_run):
    h, t, truth, est = step_run
    e_f, e_d = truth - est["FNDOB"], truth - est["DOB"]
    print(f"h={h * 1e3:.0f} ms step: RMS error FNDOB {rms(e_f)}, DOB {rms(e_d)}")
    # From rest e1(0) = 0, so the Caputo initial-condition term (the only difference, docs/model.md
    # section 6) is zero; what is left is rounding and the bounded-memory error of the GL
    # operators (~1e-12 relative, amplified by 1/h in (I_{n+1} - I_n)/h; measured 2e-13 m/s^2
    # over 2e4 steps): 1e-9.
    np.testing.assert_allclose(est["FNDOB"], est["DOB"], rtol=0, atol=1e-9)


def test_sinusoid_error_amplitude_matches_first_order_filter(sin_run):
    h, t, truth, est = sin_run
    sel = t >= 5.0  # transients gone: slowest observer pole 10 1/s, closed loop 7 1/s
    basis = np.column_stack([np.sin(W_SIN * t[sel]), np.cos(W_SIN * t[sel]), np.ones(sel.sum())])

    def amplitude(x):
        coef = np.linalg.lstsq(basis, x, rcond=None)[0]
        return np.hypot(coef[0], coef[1])

    for name, d_hat in est.items():
        err = truth - d_hat
        for ch in range(2):
            a_d = amplitude(truth[sel, ch])
            a_e = amplitude(err[sel, ch])
            bound = a_d * W_SIN / G[ch]  # |d_dot| / g
            exact = a_d * W_SIN / math.hypot(G[ch], W_SIN)  # |s/(s+g)| at s = j w
            print(
                f"h={h * 1e3:.0f} ms {name} ch{ch}: |d|={a_d:.4g} |err|={a_e:.4g} "
                f"closed form {exact:.4g} bound A w/g {bound:.4g}; RMS {rms(err[sel, ch]):.4g}"
            )
            assert a_e <= bound
            # Discretisation changes the gain by O(w h) (<= 1e-2 at 5 ms) and the injected
            # sinusoid's harmonics from the nonlinear kinematics are < 1e-3: 1 % band.
            assert a_e == pytest.approx(exact, rel=0.01)


def test_sinusoid_fndob_vs_dob(sin_run):
    h, t, truth, est = sin_run
    e_f, e_d = truth - est["FNDOB"], truth - est["DOB"]
    print(f"h={h * 1e3:.0f} ms sinusoid: RMS error FNDOB {rms(e_f)}, DOB {rms(e_d)}")
    np.testing.assert_allclose(est["FNDOB"], est["DOB"], rtol=0, atol=1e-9)  # as from rest above


@pytest.mark.parametrize("memory", ["full", "bounded"])
def test_fndob_minus_dob_is_the_caputo_initial_term(memory):
    """From an initial offset the two differ by the discrete RL initial-condition term.

    With GL, (I_{n+1} - I_n)/h - D_{n+1} = s0 h^-alpha sum_{j<=n+1} w^(alpha)_j, so the difference
    obeys Delta_{n+1} = a Delta_n + (1 - a) lambda1 s0 c_{n+1}, Delta_0 = 0 (docs/model.md
    section 6).
    """
    h, x0 = 5e-3, (0.1, 0.02, 0.0, 0.0)
    t, truth, est = run_loop(step_forcing(T_STEP, 1.0, 0.1), h, 2.0, x0=x0, memory=memory)
    p = ObserverParameters()
    s0 = sig(np.array(x0[:2]), p.lambda2)
    c = h ** (-p.alpha) * np.cumsum(gl_weights(p.alpha, len(t)))
    a = np.exp(-G * h)
    pred = np.zeros((len(t), 2))
    for n in range(1, len(t)):
        pred[n] = a * pred[n - 1] + (1 - a) * p.lambda1 * s0 * c[n]
    diff = est["FNDOB"] - est["DOB"]
    e_f, e_d = truth - est["FNDOB"], truth - est["DOB"]
    late = t >= 1.0
    print(
        f"offset start ({memory}): max |FNDOB - DOB| {np.max(np.abs(diff), axis=0)}; RMS error "
        f"FNDOB {rms(e_f)} DOB {rms(e_d)}; t >= 1 s: FNDOB {rms(e_f[late])} DOB {rms(e_d[late])}"
    )
    assert np.max(np.abs(pred)) > 0.05  # the term is not negligible (0.1 m offset)
    # full: rounding only (measured 1e-15); bounded: plus the operators' approximation error
    # (see test_step_fndob_vs_dob_from_rest): 1e-9.
    np.testing.assert_allclose(diff, pred, rtol=0, atol=1e-12 if memory == "full" else 1e-9)


def test_internal_substeps_change_little():
    h = 5e-3
    _, truth, est1 = run_loop(step_forcing(T_STEP, 1.0, 0.1), h, 1.0)
    _, _, est5 = run_loop(step_forcing(T_STEP, 1.0, 0.1), h, 1.0, internal_step=1e-3)
    peak = np.max(np.abs(truth), axis=0)
    # One sub-step uses the step mean of the model terms, five use their linear interpolation:
    # the difference is O(g h^2 dm/dt) (measured 7e-5 of the peak disturbance); 1e-3 band.
    for name in est1:
        assert np.all(np.max(np.abs(est5[name] - est1[name]), axis=0) < 1e-3 * peak)


# -- tracking: the x_d_ddot term -------------------------------------------------------------------
def test_reference_acceleration_is_not_taken_for_a_disturbance():
    """Plant at rest in calm water, a tanh reference step (paper case 1 shape, t0 = 1 s): the true
    disturbance is 0, e1 = -x_d; with the x_d_ddot term the DOB estimate stays ~0."""
    h = 5e-3
    ref = HeightReference(ReferenceParameters(mode="tanh_step", z_step_time=1.0))
    with_term = DisturbanceObserver(ObserverParameters(fractional=False), h)
    without = DisturbanceObserver(ObserverParameters(fractional=False), h)
    peak_with = peak_without = peak_xdd = 0.0
    for k in range(400):
        xd, xd_dot, xd_ddot = ref.evaluate(k * h)
        a = with_term.step(ZERO, ZERO, ZERO, xd, xd_dot, xd_ddot)
        b = without.step(ZERO, ZERO, ZERO, xd, xd_dot, ZERO)
        peak_with = max(peak_with, np.max(np.abs(a)))
        peak_without = max(peak_without, np.max(np.abs(b)))
        peak_xdd = max(peak_xdd, np.max(np.abs(xd_ddot)))
    print(
        f"peak |d_hat| with x_d_ddot {peak_with:.3g}, without {peak_without:.3g}, "
        f"peak |x_d_ddot| {peak_xdd:.3g}"
    )
    # Residual = mean vs trapezoid of x_d_ddot over a step: h^2/12 |x_d''''| ~ 2e-3 of the peak
    # acceleration for width 0.1 s at 5 ms; bound 1e-2.
    assert peak_with < 1e-2 * peak_xdd
    assert peak_without > 0.3 * peak_xdd  # the term matters (control for the test above)


# -- initialisation and state ----------------------------------------------------------------------
def test_first_call_returns_zero_estimate():
    obs = DisturbanceObserver(ObserverParameters(), 5e-3)
    d0 = obs.step((0.2, 0.05), (0.5, -0.1), (0.1, 0.1), ZERO, ZERO, ZERO)
    assert d0.tolist() == [0.0, 0.0]
    assert obs.steps_taken == 1
    assert obs.estimate.tolist() == [0.0, 0.0]


def _synthetic_inputs(n, seed):
    rng = np.random.default_rng(seed)
    k = np.arange(n)[:, None]
    x1 = 0.05 * np.sin(0.03 * k + rng.uniform(0, 6, 2)) + 1e-3 * rng.standard_normal((n, 2))
    x2 = 0.3 * np.cos(0.03 * k + rng.uniform(0, 6, 2))
    delta = 0.02 * rng.standard_normal((n, 2))
    return x1, x2, delta


@pytest.mark.parametrize("fractional", [True, False], ids=["FNDOB", "DOB"])
def test_state_round_trip_bit_exact(fractional):
    h = 5e-3
    params = ObserverParameters(fractional=fractional, internal_step=1e-3)
    x1, x2, delta = _synthetic_inputs(300, seed=7)
    xd = (0.01, 0.0)
    a = DisturbanceObserver(params, h)
    for k in range(200):
        a.step(x1[k], x2[k], delta[k], xd, ZERO, ZERO)
    b = DisturbanceObserver(params, h)
    b.set_state(json.loads(json.dumps(a.get_state())))
    assert b.get_state() == a.get_state()
    for k in range(200, 300):
        da = a.step(x1[k], x2[k], delta[k], xd, ZERO, ZERO)
        db = b.step(x1[k], x2[k], delta[k], xd, ZERO, ZERO)
        assert da.tolist() == db.tolist()
    # reset() gives the same run as a fresh object
    a.reset()
    fresh = DisturbanceObserver(params, h)
    for k in range(50):
        assert (
            a.step(x1[k], x2[k], delta[k], xd, ZERO, ZERO).tolist()
            == fresh.step(x1[k], x2[k], delta[k], xd, ZERO, ZERO).tolist()
        )


def test_set_state_rejects_other_kind():
    fn = DisturbanceObserver(ObserverParameters(fractional=True), 5e-3)
    dob = DisturbanceObserver(ObserverParameters(fractional=False), 5e-3)
    with pytest.raises(ValueError, match="DOB"):
        fn.set_state(dob.get_state())
    with pytest.raises(ValueError, match="format"):
        fn.set_state({"format": "x", "version": 1})


# -- errors ----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"g_z": 0.0}, "g_z"),
        ({"g_theta": -1.0}, "g_theta"),
        ({"g_z": math.nan}, "g_z"),
        ({"lambda1": -0.1}, "lambda1"),
        ({"lambda2": 0.0}, "lambda2"),
        ({"lambda2": 1.5}, "lambda2"),
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.0}, "alpha"),
        ({"fractional": "yes"}, "fractional"),
        ({"internal_step": -1e-3}, "internal_step"),
        ({"memory": "short"}, "memory"),
        ({"coefficients": None}, "coefficients"),
    ],
)
def test_bad_parameters_name_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ObserverParameters(**kwargs)


def test_bad_macro_step_and_internal_step():
    with pytest.raises(ValueError, match="step"):
        DisturbanceObserver(ObserverParameters(), 0.0)
    with pytest.raises(ValueError, match="internal_step"):
        DisturbanceObserver(ObserverParameters(internal_step=3e-3), 5e-3)
    with pytest.raises(ValueError, match="internal_step"):
        DisturbanceObserver(ObserverParameters(internal_step=1e-2), 5e-3)


@pytest.mark.parametrize(
    "arg,index,label",
    [
        (0, 0, "x1\\[0\\] \\(z\\)"),
        (0, 1, "x1\\[1\\] \\(theta\\)"),
        (1, 0, "x2\\[0\\] \\(z_dot\\)"),
        (1, 1, "theta_dot"),
        (2, 0, "flap_fore"),
        (2, 1, "flap_aft"),
        (3, 0, "xd\\[0\\]"),
        (4, 1, "theta_ref_dot"),
        (5, 0, "z_ref_ddot"),
    ],
)
def test_non_finite_input_names_it_and_keeps_state(arg, index, label):
    good = [[0.01, 0.002], [0.1, 0.0], [0.01, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    obs = DisturbanceObserver(ObserverParameters(), 5e-3)
    twin = DisturbanceObserver(ObserverParameters(), 5e-3)
    obs.step(*good)
    twin.step(*good)
    bad = [list(v) for v in good]
    bad[arg][index] = math.nan
    with pytest.raises(ValueError, match=label):
        obs.step(*bad)
    assert obs.step(*good).tolist() == twin.step(*good).tolist()  # state untouched


def test_pitch_at_ninety_degrees_rejected():
    obs = DisturbanceObserver(ObserverParameters(), 5e-3)
    with pytest.raises(ValueError, match="theta"):
        obs.step((0.0, math.pi / 2), ZERO, ZERO, ZERO, ZERO, ZERO)


def _vector_form_oracle(params, h, samples):
    """The module docstring's update written with numpy arrays (@, np.exp, numpy powers), the
    fractional sums by the direct full-memory GL definition: an independent oracle."""
    from foilsim.plant import nominal_model

    g = np.array([params.g_z, params.g_theta])
    a = np.exp(-g * h)
    s_hist, out = [], []
    L = d = None
    h_prev = m_prev = None
    for k, (x1, x2, delta, xd, xd_dot, xd_ddot) in enumerate(samples):
        x1, x2, delta = np.array(x1), np.array(x2), np.array(delta)
        e1, e1_dot = x1 - np.array(xd), x2 - np.array(xd_dot)
        s_hist.append(np.sign(e1) * np.abs(e1) ** params.lambda2)
        xs = np.array(s_hist)
        n = len(xs)
        w_i = gl_weights(params.alpha - 1.0, n)[::-1]
        w_d = gl_weights(params.alpha, n)[::-1]
        integral = h ** (1.0 - params.alpha) * (w_i @ xs)
        derivative = h ** (-params.alpha) * (w_d @ (xs - xs[0]))
        H = e1_dot + params.lambda1 * integral
        f, B = nominal_model(x1, x2)
        if k == 0:
            L = -g * H
            m_prev_b = B
        else:
            m_new = f + B @ delta - np.array(xd_ddot)
            m_old = m_prev + m_prev_b @ delta
            d = L + g * h_prev
            d = a * d + (1 - a) * ((H - h_prev) / h - 0.5 * (m_old + m_new)
                                   - params.lambda1 * derivative)
            L = d - g * H
            m_prev_b = B
        m_prev = f - np.array(xd_ddot)
        h_prev = H
        out.append(L + g * H)
    return np.array(out)


@pytest.mark.parametrize("fractional", [True, False])
def test_step_matches_the_numpy_vector_form(fractional):
    # the per-channel float code against the numpy oracle above: the same formula in another
    # order (BLAS products, numpy's pow/exp, a direct GL sum): rounding only, measured 4e-16 of
    # the largest estimate; 1e-11 leaves room for the full-memory sums' rounding.
    rng = np.random.default_rng(3)
    p = ObserverParameters(fractional=fractional, memory="full",
                           lambda1=0.1 if fractional else 0.0)
    samples = [(tuple(rng.normal(scale=[0.1, 0.02]).tolist()),
                tuple(rng.normal(scale=[0.5, 0.05]).tolist()),
                tuple(rng.normal(scale=0.1, size=2).tolist()),
                (0.01, 0.0), (0.0, 0.0), (0.02, 0.0)) for _ in range(200)]
    obs = DisturbanceObserver(p, 5e-3)
    got = np.array([obs.step_values(*smp) for smp in samples])
    want = _vector_form_oracle(p, 5e-3, samples)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * np.max(np.abs(want)))


def test_sig_matches_numpy():
    # copysign(|x|^r, x) with the C library's pow against numpy's power: 1 ulp apart at most
    x = np.array([-2.5, -1e-7, 0.0, 3e-12, 0.4, 7.0])
    np.testing.assert_allclose(sig(x, 0.2), np.sign(x) * np.abs(x) ** 0.2, rtol=4e-16, atol=0)
    assert sig(x, 0.2)[2] == 0.0 and sig(x.reshape(2, 3), 0.2).shape == (2, 3)
