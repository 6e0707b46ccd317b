"""Core controllers: closed forms of single steps, reaching law, adaptive law, anti-windup."""

import dataclasses
import json
import math

import numpy as np
import pytest

from foilsim.controllers import (
    AdaptiveGains,
    Afontsmc,
    AntiWindupGains,
    ControllerGains,
    Fotsmc,
    FotsmcGains,
    FractionalGains,
    Tsmc,
    TsmcGains,
    make_controller,
    regularised_sig,
)
from foilsim.fractional import GrunwaldLetnikov
from foilsim.plant import NOMINAL, PlantModel, nominal_model

H = 5e-3
ZERO = (0.0, 0.0)
KINDS = ("tsmc", "fotsmc", "afontsmc")


def _drive(ctrl, x1, x2, xd=ZERO, xd_dot=ZERO, xd_ddot=ZERO, d_hat=ZERO, excess=ZERO):
    return ctrl.step(x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)


# -- regularised sig ---------------------------------------------------------------------------
def test_regularised_sig_matches_sig_outside_and_is_c1_at_the_edge():
    r, ec = 0.6, 1e-3
    e = np.array([-0.3, -2e-3, 1.5e-3, 0.7])
    s, ds = regularised_sig(e, r, ec)
    # outside the zone it is sig^r exactly (same floating-point expression): 1e-15 relative
    np.testing.assert_allclose(s, np.sign(e) * np.abs(e) ** r, rtol=1e-15)
    np.testing.assert_allclose(ds, r * np.abs(e) ** (r - 1), rtol=1e-15)
    # value and slope continuous at |e| = e_c: one ulp-level mismatch of a cubic, 1e-12
    lo, dlo = regularised_sig(np.array([ec * (1 - 1e-12), -ec * (1 - 1e-12)]), r, ec)
    hi, dhi = regularised_sig(np.array([ec, -ec]), r, ec)
    np.testing.assert_allclose(lo, hi, rtol=1e-9)
    np.testing.assert_allclose(dlo, dhi, rtol=1e-9)
    # bounded slope (3 - r)/2 e_c^(r-1) at 0, odd, finite
    s0, ds0 = regularised_sig(np.array([0.0]), r, ec)
    assert s0[0] == 0.0
    assert ds0[0] == pytest.approx(0.5 * (3 - r) * ec ** (r - 1), rel=1e-14)
    s1, _ = regularised_sig(np.array([3e-4, -3e-4]), r, ec)
    assert s1[0] == -s1[1] and s1[0] > 0


# -- validation --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make, word",
    [
        (lambda: ControllerGains(chi=(2.0, -1.0)), "chi"),
        (lambda: ControllerGains(p=4), "ControllerGains.p"),
        (lambda: ControllerGains(p=5, q=3), "p = 5"),
        (lambda: ControllerGains(m=1.0), "ControllerGains.m"),
        (lambda: ControllerGains(eps=0.0), "eps"),
        (lambda: TsmcGains(switching_margin=0.5), "switching_margin"),
        (lambda: TsmcGains(variant=2), "TsmcGains.variant"),
        (lambda: TsmcGains(rate_bound=(25.0, 0.0)), "rate_bound"),
        (lambda: FotsmcGains(variant=True), "FotsmcGains.variant"),
        (lambda: FractionalGains(alpha=1.0), "alpha"),
        (lambda: AdaptiveGains(sigma=-1.0), "sigma"),
        (lambda: AdaptiveGains(eps_s=1e-200), r"eps_s = 1e-200 : allowed range is \[1e-150"),
        (lambda: AntiWindupGains(eps_phi=0.0), "eps_phi"),
        (lambda: AntiWindupGains(k3=1.0), "k3"),
        (lambda: AntiWindupGains(unsaturated="freeze"), "unsaturated"),
        (lambda: Afontsmc(adaptive=AdaptiveGains(k_max=0.1)), "k_max"),
        (lambda: Fotsmc(step=0.0), "step"),
        (lambda: make_controller("pid"), "pid"),
    ],
)
def test_bad_gains_raise_value_error_naming_the_field(make, word):
    with pytest.raises(ValueError, match=word):
        make()


@pytest.mark.parametrize("kind", KINDS)
def test_bad_inputs_raise_value_error_naming_the_argument(kind):
    ctrl = make_controller(kind, H)
    with pytest.raises(ValueError, match=r"x2\[1\]"):
        _drive(ctrl, ZERO, (0.0, math.nan))
    with pytest.raises(ValueError, match="theta"):
        _drive(ctrl, (0.0, 1.6), ZERO)
    with pytest.raises(ValueError, match="d_hat"):
        _drive(ctrl, ZERO, ZERO, d_hat=(1.0,))


# -- single steps against closed forms ---------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_on_the_reference_the_command_realises_the_reference_acceleration(kind):
    # e1 = e1_dot = 0 and d_hat = 0: S = 0, every reaching term vanishes, so f + B u = x_d_ddot.
    # This is the sign fix of eq 24 (+B^-1 x_d_ddot). Tolerance: 2x2 solve, 1e-12 absolute.
    ctrl = make_controller(kind, H)
    xd, xd_dot, xd_ddot = (0.05, 0.01), (0.2, -0.03), (1.5, -0.4)
    out = ctrl.step(xd, xd_dot, xd, xd_dot, xd_ddot, ZERO, ZERO)
    f, b = nominal_model(xd, xd_dot)
    np.testing.assert_allclose(f + b @ out.cmd, xd_ddot, atol=1e-12)
    np.testing.assert_array_equal(out.s, [0.0, 0.0])


def test_disturbance_estimate_is_fed_forward_with_minus_sign_but_not_by_tsmc():
    d_hat = (0.8, -0.05)
    x1, x2 = (0.0, 0.0), (0.0, 0.0)
    f, b = nominal_model(x1, x2)
    for kind, expected in (("tsmc", (0.0, 0.0)), ("fotsmc", (-0.8, 0.05))):
        out = _drive(make_controller(kind, H), x1, x2, d_hat=d_hat)
        np.testing.assert_allclose(f + b @ out.cmd, expected, atol=1e-12)  # 2x2 solve


def test_tsmc_first_order_variant_first_step_closed_form():
    g = ControllerGains()
    ctrl = Tsmc(g, TsmcGains(variant=1), H)
    x1, x2 = np.array([0.2, 0.01]), np.array([-0.1, 0.02])
    out = _drive(ctrl, x1, x2)
    sig_r, dsig = regularised_sig(x1, 0.6, g.terminal_eps)
    s = x2 + np.array(g.chi) * x1 + g.beta * sig_r
    k1s, _ = regularised_sig(s, g.m, g.eps)
    rate = (-np.array(g.k1) * k1s - np.array(g.k2) * np.sign(s) * np.abs(s) ** g.n
            - np.array(g.disturbance_bound) * np.sign(s))
    a = rate - np.array(g.chi) * x2 - g.beta * dsig * x2
    f, b = nominal_model(x1, x2)
    np.testing.assert_allclose(out.s, s, rtol=1e-14)
    np.testing.assert_allclose(f + b @ out.cmd, a, atol=1e-12)  # 2x2 solve


def test_fotsmc_first_demand_is_the_riemann_liouville_gl_sample():
    # n = 0: S = h^(1-alpha) e1_dot + chi e1 + beta sigma(e1), a_0 = h^(alpha-1) V_0 (GL at n = 0,
    # RL form). A Caputo demand would give a_0 = 0. Tolerance: 2x2 solve, 1e-12 relative.
    g, fr = ControllerGains(), FractionalGains()
    ctrl = Fotsmc(g, fr, H, memory="full")
    x1, x2 = np.array([0.2, 0.0]), np.array([0.05, 0.0])
    out = _drive(ctrl, x1, x2)
    sig_r, dsig = regularised_sig(x1, 0.6, g.terminal_eps)
    s = H ** (1 - fr.alpha) * x2 + np.array(g.chi) * x1 + g.beta * sig_r
    k1s, _ = regularised_sig(s, g.m, g.eps)
    v = (-np.array(g.k1) * k1s - np.array(g.k2) * np.sign(s) * np.abs(s) ** g.n
         - fr.k_tanh * np.tanh(s / g.eps) - np.array(g.chi) * x2 - g.beta * dsig * x2)
    f, b = nominal_model(x1, x2)
    np.testing.assert_allclose(out.s, s, rtol=1e-14)
    np.testing.assert_allclose(f + b @ out.cmd, H ** (fr.alpha - 1) * v, rtol=1e-12, atol=1e-12)


# -- reaching law in the loop (calm water, exact model) ----------------------------------------
def _calm_exact_run(ctrl, seconds=8.0, z0=0.2):
    plant = PlantModel(NOMINAL, x0=(z0, 0.0, 0.0, 0.0))
    s_hist, rate_hist, z_hist = [], [], []
    for _ in range(int(round(seconds / H))):
        y = plant.outputs(ZERO)
        out = _drive(ctrl, (y.z, y.theta), (y.z_dot, y.theta_dot))
        s_hist.append(out.s)
        rate_hist.append(ctrl.target_rate.copy())
        z_hist.append(y.z)
        plant.advance(out.cmd, 5)
    return np.array(s_hist), np.array(rate_hist), np.array(z_hist)


@pytest.mark.parametrize("kind", KINDS)
def test_sliding_variable_follows_the_reaching_law_and_the_error_converges(kind):
    # TSMC: its first-order variant (a reaching law on S); the full-order law is tested in
    # test_tsmc_full_order.py
    s, rate, z = _calm_exact_run(make_controller(kind, H, tsmc=TsmcGains(variant=1)))
    ds = np.diff(s, axis=0) / H
    # S_{n+1} - S_n = h R_n up to the zero-order hold of u over a step while f(x) moves: measured
    # 4 % (FO) and 1.5 % (TSMC) of max |R| on the first steps; 6 % is the bound.
    assert np.max(np.abs(ds[:, 0] - rate[:-1, 0])) <= 0.06 * np.max(np.abs(rate[:, 0]))
    # reaching phase: S_z decreases monotonically until it enters the boundary layer
    reach = np.argmax(s[:, 0] < 0.01)
    assert reach > 0 and np.all(np.diff(s[: reach + 1, 0]) < 0)
    # e1 converges: TSMC's integer surface to 1e-5 m within 8 s; the fractional surface's
    # Mittag-Leffler tail reaches 5 mm (2.5 % of the offset) by then (measured 4.2 mm).
    tol = 1e-5 if kind == "tsmc" else 5e-3
    assert abs(z[-1]) < tol
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(z))


def test_caputo_form_of_the_demand_would_not_regulate():
    # Decision check (docs/decisions.md): GL^(1-alpha) of (V - V_0) drops the
    # constant part of the demand, S_dot = R - V_0, so S stays at S(0) and z at its offset.
    ctrl = Fotsmc(step=H)
    ctrl._demand_op = GrunwaldLetnikov(0.4, H, channels=2, caputo=True)  # the rejected variant
    s, _, z = _calm_exact_run(ctrl, seconds=3.0)
    assert np.max(np.abs(s[:, 0] - s[0, 0])) < 1e-6 * s[0, 0]  # 1e-6: plant RK4 round-off
    assert abs(z[-1] - 0.2) < 1e-6


# -- adaptive gain ------------------------------------------------------------------------------
def test_adaptive_gain_decays_to_k_min_in_closed_form_when_s_is_zero():
    fr, ad = FractionalGains(), AdaptiveGains()
    ctrl = Afontsmc(fractional=fr, adaptive=ad, step=H)
    _drive(ctrl, ZERO, ZERO)  # n = 0: no update
    state = ctrl.get_state()
    state["k_hat"] = 2.5
    ctrl.set_state(state)
    n = 300
    for _ in range(n):
        out = _drive(ctrl, ZERO, ZERO)  # e1 = e1_dot = d_hat = 0 -> S = 0
    expected = fr.k_tanh + (2.5 - fr.k_tanh) * math.exp(-ad.gamma * ad.sigma * n * H)
    assert out.gain_hat == pytest.approx(expected, rel=1e-12)  # n products of exp: 1e-12


def test_adaptive_gain_is_projected_on_its_bounds():
    fr, ad = FractionalGains(), AdaptiveGains()
    ctrl = Afontsmc(fractional=fr, adaptive=ad, step=H)
    gains = [_drive(ctrl, (3.0, 0.2), (1.0, 0.1)).gain_hat for _ in range(400)]  # |S| >> eps
    assert max(gains) == ad.k_max and min(gains) >= fr.k_tanh
    assert gains[-1] == ad.k_max


# -- anti-windup -------------------------------------------------------------------------------
def test_antiwindup_state_closed_form_active_then_decaying():
    aw = AntiWindupGains()
    ctrl = Afontsmc(antiwindup=aw, step=H)
    du = np.array([-0.02, 0.01])
    _drive(ctrl, ZERO, ZERO, excess=du)  # first call: excess carries no information
    assert np.all(ctrl.phi == 0.0)
    n = 200
    for _ in range(n):
        _drive(ctrl, ZERO, ZERO, excess=du)
    # exact solution of phi_dot = -k3 phi + rho du from 0: (rho/k3)(1 - exp(-k3 t)) du, 1e-12
    expected = aw.rho / aw.k3 * (1 - math.exp(-aw.k3 * n * H)) * du
    np.testing.assert_allclose(ctrl.phi, expected, rtol=1e-12)
    phi_sat = ctrl.phi
    for _ in range(50):
        _drive(ctrl, ZERO, ZERO)  # unsaturated: decay with exp(-k3 t)
    np.testing.assert_allclose(ctrl.phi, phi_sat * math.exp(-aw.k3 * 50 * H), rtol=1e-12)
    # 'hold' keeps it; a disabled compensator never leaves 0
    hold = Afontsmc(antiwindup=AntiWindupGains(unsaturated="hold"), step=H)
    off = Afontsmc(antiwindup=AntiWindupGains(enabled=False), step=H)
    for c in (hold, off):
        for _ in range(20):
            _drive(c, ZERO, ZERO, excess=du)
    phi_hold = hold.phi
    for c in (hold, off):
        for _ in range(20):
            _drive(c, ZERO, ZERO)
    np.testing.assert_array_equal(hold.phi, phi_hold)
    np.testing.assert_array_equal(off.phi, [0.0, 0.0])


def test_paper_normalisation_term_makes_the_compensator_inert():
    # With eq 18's -(... + rho^2/2 du^T du)/|phi|^2 phi term, Young's inequality gives
    # d|phi|^2/dt <= (1 - 2 k3)|phi|^2: from phi = 0 it stays at the regularisation scale.
    du = np.array([-0.02, 0.01])
    lin = Afontsmc(antiwindup=AntiWindupGains(), step=H)
    nrm = Afontsmc(antiwindup=AntiWindupGains(normalisation=True), step=H)
    for _ in range(400):
        for c in (lin, nrm):
            _drive(c, (0.1, 0.0), ZERO, excess=du)
    assert np.linalg.norm(lin.phi) > 0.05  # (rho/k3)|du| = 0.075 rad
    assert np.linalg.norm(nrm.phi) < 1e-3 * np.linalg.norm(lin.phi)


# -- state --------------------------------------------------------------------------------------
def _inputs(rng, n):
    return [
        (
            rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2), rng.normal(0, 0.01, 2),
            rng.normal(0, 0.01, 2), rng.normal(0, 0.1, 2), rng.normal(0, 0.5, 2),
            rng.normal(0, 0.01, 2) * (rng.random() < 0.5),
        )
        for _ in range(n)
    ]


@pytest.mark.parametrize(
    "make",
    [
        lambda: Tsmc(step=H),
        lambda: Tsmc(tsmc=TsmcGains(variant=1), step=H),
        lambda: Fotsmc(step=H),
        lambda: Fotsmc(fotsmc=FotsmcGains(variant=1), step=H),
        lambda: Afontsmc(step=H),
        lambda: Afontsmc(antiwindup=AntiWindupGains(normalisation=True), step=H, memory="full"),
    ],
    ids=["tsmc", "tsmc-first-order", "fotsmc", "fotsmc-afontsmc-without-compensator",
         "afontsmc", "afontsmc-normalised-full"],
)
def test_state_round_trip_through_json_is_bit_exact(make):
    rng = np.random.default_rng(7)
    seq = _inputs(rng, 120)
    a, b = make(), make()
    for args in seq[:60]:
        a.step(*args)
    b.set_state(json.loads(json.dumps(a.get_state())))
    assert json.dumps(b.get_state()) == json.dumps(a.get_state())
    for args in seq[60:]:
        oa, ob = a.step(*args), b.step(*args)
        assert np.array_equal(oa.cmd, ob.cmd) and np.array_equal(oa.s, ob.s)
        assert oa.gain_hat == ob.gain_hat
    # reset returns to a fresh controller
    a.reset()
    fresh = make()
    for args in seq[:10]:
        assert np.array_equal(a.step(*args).cmd, fresh.step(*args).cmd)


def test_set_state_rejects_a_foreign_state():
    with pytest.raises(ValueError, match="format"):
        Fotsmc(step=H).set_state(Tsmc(step=H).get_state())
    with pytest.raises(ValueError, match="variant"):
        Tsmc(step=H).set_state(Tsmc(tsmc=TsmcGains(variant=1), step=H).get_state())
    with pytest.raises(ValueError, match="variant"):
        Fotsmc(step=H).set_state(Fotsmc(fotsmc=FotsmcGains(variant=1), step=H).get_state())
    with pytest.raises(ValueError, match="normalisation"):
        Afontsmc(step=H).set_state(
            Afontsmc(antiwindup=AntiWindupGains(normalisation=True), step=H).get_state()
        )


@pytest.mark.parametrize("kind", KINDS)
def test_outputs_stay_finite_at_singular_points_and_large_errors(kind):
    ctrl = make_controller(kind, H)
    for x1, x2 in [(ZERO, ZERO), ((1e-300, -1e-300), ZERO), ((5.0, 0.5), (-3.0, 1.0)),
                   ((-5.0, -0.5), (3.0, -1.0)), (ZERO, ZERO)]:
        out = _drive(ctrl, x1, x2, d_hat=(10.0, -1.0), excess=(0.1, -0.1))
        assert np.all(np.isfinite(out.cmd)) and np.all(np.isfinite(out.s))
        assert math.isfinite(out.gain_hat)


# -- the 2x2 solve and the zero denominators ----------------------------------------------------
def test_solve2_matches_numpy_and_rejects_a_singular_matrix():
    from foilsim.pairs import solve2

    # Cramer's rule against LAPACK's LU: both backward stable for 2x2, so they agree to about
    # cond(B) eps; 1e-13 cond(B) relative to |x| (cond <= 1e3 here)
    rng = np.random.default_rng(4)
    for _ in range(500):
        b = rng.normal(size=(2, 2))
        cond = np.linalg.cond(b)
        if cond > 1e3:
            continue
        r = rng.normal(size=2) * 10.0 ** rng.uniform(-3, 3)
        x = np.array(solve2("test", *b.ravel().tolist(), *r.tolist()))
        want = np.linalg.solve(b, r)
        assert np.max(np.abs(x - want)) <= 1e-13 * cond * np.max(np.abs(want))
    for bad in ((1.0, 2.0, 2.0, 4.0), (0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0 + 1e-15),
                (math.nan, 0.0, 0.0, 1.0)):
        with pytest.raises(ValueError, match=r"Tsmc.step: the nominal flap matrix B .* singular"):
            solve2("Tsmc.step", *bad, 1.0, 1.0)


@pytest.mark.parametrize("kind", KINDS)
def test_a_singular_nominal_flap_matrix_is_a_clear_error(kind):
    # b6/a6 = b7/a7 makes both flaps act alike: B is singular, the command cannot be solved
    coeffs = dataclasses.replace(NOMINAL, b6=NOMINAL.a6, b7=NOMINAL.a7)
    ctrl = make_controller(kind, H, coefficients=coeffs)
    with pytest.raises(ValueError, match=r"\.step: the nominal flap matrix B = .* singular"):
        _drive(ctrl, (0.05, 0.0), ZERO)


def test_afontsmc_robust_term_at_s_zero_is_finite_and_zero():
    # S = 0 exactly (on the reference, d_hat = 0): S^+ = S/(S^T S + eps_s^2) = 0, no 0/0;
    # with the smallest allowed eps_s the denominator is eps_s^2 = 1e-300 > 0
    for eps_s in (0.2, 1e-150):
        ctrl = Afontsmc(adaptive=AdaptiveGains(eps_s=eps_s), step=H)
        out = _drive(ctrl, ZERO, ZERO)
        assert out.s.tolist() == [0.0, 0.0] and ctrl.target_rate.tolist() == [0.0, 0.0]
        assert np.all(np.isfinite(out.cmd))
