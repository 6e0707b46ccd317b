"""The controller variants: full-order TSMC (default) against first-order, the two FOTSMC readings.

Closed forms of the full-order surface and control, the pole-matching rule of its gains, the
continuity of its control and its stability in quick in-process runs; FOTSMC variant 1 equals
AFONTSMC with the compensator removed, bit for bit.
"""

import math

import numpy as np
import pytest

from foilsim.closed_loop import LoopOptions, metrics, run_closed_loop
from foilsim.controllers import (
    Afontsmc,
    AntiWindupGains,
    ControllerGains,
    Fotsmc,
    FotsmcGains,
    Tsmc,
    TsmcGains,
    full_order_constants,
    make_controller,
    regularised_sig,
)
from foilsim.plant import nominal_model

H = 5e-3
ZERO = (0.0, 0.0)
DEG = math.pi / 180.0


# -- full-order TSMC: gains ----------------------------------------------------------------------
def test_full_order_gains_follow_the_feng_condition_and_match_the_first_order_poles():
    g = ControllerGains()
    fo = full_order_constants(g)
    assert fo["a2"] == g.ratio and fo["a1"] == pytest.approx(fo["a2"] / (2 - fo["a2"]), rel=1e-15)
    # first-order design inside its zones: S = e_dot + lambda_s e, S_dot = -lambda_r S
    lam_s = g.chi[0] + g.beta * 1.2 * g.terminal_eps ** (g.ratio - 1)
    lam_r = g.k1[0] * 1.25 * g.eps ** (g.m - 1)
    assert fo["lambda_s"][0] == pytest.approx(lam_s, rel=1e-14)
    assert fo["lambda_r"][0] == pytest.approx(lam_r, rel=1e-14)
    # the linearised full-order surface p^2 + c2 sigma2'(0) p + c1 sigma1'(0) has the same roots
    for i in range(2):
        _, d1 = regularised_sig(np.array([0.0]), fo["a1"], fo["zone_e"][i])
        _, d2 = regularised_sig(np.array([0.0]), fo["a2"], fo["zone_edot"][i])
        roots = np.sort(np.roots([1.0, fo["c2"][i] * d2[0], fo["c1"][i] * d1[0]]).real)
        np.testing.assert_allclose(roots, np.sort([-lam_s, -lam_r]), rtol=1e-12)  # np.roots


# -- full-order TSMC: closed forms of surface and control ----------------------------------------
def test_full_order_surface_and_control_closed_form_over_two_steps():
    g, tg = ControllerGains(), TsmcGains()
    fo = full_order_constants(g)
    ctrl = Tsmc(g, tg, H)
    xd, xd_dot, xd_ddot = np.array([0.01, 0.0]), np.array([0.02, 0.001]), np.array([0.3, -0.01])
    x1a, x2a = np.array([0.05, 0.004]), np.array([-0.03, 0.002])
    x1b, x2b = np.array([0.049, 0.0041]), np.array([-0.02, 0.0015])

    def terms(x1, x2):
        e, ed = x1 - xd, x2 - xd_dot
        s1 = np.array([regularised_sig(np.array([e[i]]), fo["a1"], fo["zone_e"][i])[0][0]
                       for i in range(2)])
        s2 = np.array([regularised_sig(np.array([ed[i]]), fo["a2"], fo["zone_edot"][i])[0][0]
                       for i in range(2)])
        return ed, np.array(fo["c2"]) * s2 + np.array(fo["c1"]) * s1

    # first call: no previous velocity sample, e1_ddot = 0, v = 0
    out_a = ctrl.step(x1a, x2a, xd, xd_dot, xd_ddot)
    ed_a, g_a = terms(x1a, x2a)
    np.testing.assert_allclose(out_a.s, g_a, rtol=1e-14)
    f, b = nominal_model(x1a, x2a)
    np.testing.assert_allclose(f + b @ out_a.cmd, xd_ddot - g_a, atol=1e-12)  # 2x2 solve
    # second call: e1_ddot = backward difference, v = -h K_v sign(s)
    out_b = ctrl.step(x1b, x2b, xd, xd_dot, xd_ddot)
    ed_b, g_b = terms(x1b, x2b)
    s_b = (ed_b - ed_a) / H + g_b
    np.testing.assert_allclose(out_b.s, s_b, rtol=1e-12)  # difference quotient: 1e-12
    v = -H * np.array(tg.rate_bound) * np.sign(s_b)
    np.testing.assert_array_equal(ctrl.v, v)
    f, b = nominal_model(x1b, x2b)
    np.testing.assert_allclose(f + b @ out_b.cmd, xd_ddot - g_b + v, atol=1e-12)
    assert out_b.gain_hat == 0.0


def test_full_order_ignores_the_disturbance_estimate_and_the_excess():
    a, b = Tsmc(step=H), Tsmc(step=H)
    for k in range(5):
        x1, x2 = (0.01 * k, 0.001), (0.02, -0.001 * k)
        oa = a.step(x1, x2, ZERO, ZERO, ZERO, (3.0, 0.1), (0.01, -0.02))
        ob = b.step(x1, x2, ZERO, ZERO, ZERO, ZERO, ZERO)
        assert np.array_equal(oa.cmd, ob.cmd)


# -- in-process runs: continuity, stability ------------------------------------------------------
def _run(kind, hs, stop, **kw):
    return run_closed_loop(LoopOptions(controller=kind, significant_wave_height=hs,
                                       stop_time=stop, **kw))


@pytest.fixture(scope="module")
def calm_runs():
    """Calm water, perturbed plant, z0 = 0.2 m, 8 s: both TSMC variants."""
    return {v: _run("tsmc", 0.0, 8.0, z0=0.2, tsmc=TsmcGains(variant=v)) for v in (0, 1)}


def test_full_order_control_is_continuous_in_calm_water(calm_runs):
    rate = {v: metrics(r, t_start=4.0)["flap_rate_rms"] for v, r in calm_runs.items()}
    # the first-order sign law switches the flaps every step (measured 1100 deg/s RMS); the
    # integrated sign moves them by h K_v |B^-1| per step (measured 12 deg/s)
    assert rate[1] > 500.0
    assert rate[0] < 30.0
    # per-step flap change bounded by the integrated sign (h K_v |B^-1| row sums, 0.12 deg) plus
    # the change of the smooth terms (they barely move at rest): 2x margin
    r = calm_runs[0]
    sel = r["time"] >= 4.0
    binv = np.abs(np.linalg.inv(nominal_model(ZERO, ZERO)[1]))
    bound = binv @ (H * np.array(TsmcGains().rate_bound))
    for i, name in enumerate(("flap_fore", "flap_aft")):
        assert np.max(np.abs(np.diff(r[name][sel]))) < 2.0 * bound[i]


def test_full_order_stabilises_the_craft_from_an_offset_in_calm_water(calm_runs):
    r = calm_runs[0]
    late = r["time"] >= 6.0
    # rest offset of the sampled sign law: below h K_v / (2 lambda_s lambda_r) = 0.65 mm, 2x
    lam = full_order_constants()
    bound = H * 25.0 / (2 * lam["lambda_s"][0] * lam["lambda_r"][0])
    assert np.max(np.abs(r["z"][late])) < 2 * bound
    assert np.max(np.abs(r["theta"][late])) < 2 * H * 1.5 / (2 * 11.51 * 8.385)


@pytest.mark.parametrize("variant", (0, 1))
def test_both_tsmc_variants_hold_the_craft_in_waves(variant):
    r = _run("tsmc", 1.5, 6.0, tsmc=TsmcGains(variant=variant))
    m = metrics(r, t_start=2.0)
    # bounded errors well inside the paper's (0.076 m, 0.935 deg); the sea is real (dZ > 0.5)
    assert m["heave_rmse"] < 0.01 and m["pitch_rmse"] < 0.05
    assert np.sqrt(np.mean(r["dist_z"] ** 2)) > 0.5
    if variant == 0:
        assert m["flap_rate_rms"] < 60.0  # deg/s (measured 21 over 30 s)


# -- FOTSMC variants -----------------------------------------------------------------------------
def test_fotsmc_variant_1_is_afontsmc_without_compensator_bit_for_bit():
    rng = np.random.default_rng(3)
    a = Fotsmc(fotsmc=FotsmcGains(variant=1), step=H)
    b = Afontsmc(antiwindup=AntiWindupGains(enabled=False), step=H)
    c = Fotsmc(step=H)
    differs = False
    for _ in range(80):
        args = (rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2), ZERO, ZERO, ZERO,
                rng.normal(0, 0.5, 2), rng.normal(0, 0.01, 2))
        oa, ob, oc = a.step(*args), b.step(*args), c.step(*args)
        assert np.array_equal(oa.cmd, ob.cmd) and np.array_equal(oa.s, ob.s)
        assert oa.gain_hat == ob.gain_hat == a.k_hat
        differs |= not np.array_equal(oa.cmd, oc.cmd)
    assert differs  # and it is not the fixed-gain law


def test_fotsmc_variant_reaches_make_controller_and_the_loop():
    ctrl = make_controller("fotsmc", H, fotsmc=FotsmcGains(variant=1))
    assert ctrl.variant == 1
    r0 = _run("fotsmc", 1.5, 2.0)
    r1 = _run("fotsmc", 1.5, 2.0, fotsmc=FotsmcGains(variant=1))
    ra = _run("afontsmc", 1.5, 2.0, antiwindup=AntiWindupGains(enabled=False))
    np.testing.assert_array_equal(r1["cmd_fore"], ra["cmd_fore"])
    assert not np.array_equal(r0["cmd_fore"], r1["cmd_fore"])
