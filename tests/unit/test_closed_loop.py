"""In-process closed loop: sequence, stabilisation, waves, tracking, saturation, adaptive bound.

Short horizons keep the file within seconds on a loaded 2-core machine (each 10 s run at 5 ms is
about 0.7 s). The paper's Table 3-6 values serve as loose upper bounds (its worst case: TSMC heave
RMSE 0.076 m, pitch RMSE 0.935 deg); this loop has an ideal servo and the exact nominal structure,
so it is far below them.
"""

import math

import numpy as np
import pytest

from foilsim.closed_loop import (
    RESULT_KEYS,
    LoopOptions,
    compare,
    convergence_time,
    metrics,
    run_closed_loop,
)
from foilsim.controllers import AdaptiveGains, AntiWindupGains, FractionalGains, TsmcGains
from foilsim.plant import PlantDiverged
from foilsim.reference import ReferenceParameters

KINDS = ("tsmc", "fotsmc", "afontsmc")
DEG = math.pi / 180.0


# -- metrics on synthetic signals ---------------------------------------------------------------
def test_metrics_match_closed_forms_on_synthetic_signals():
    h = 5e-3
    t = np.arange(0, 40001) * h  # 200 s: an integer number (35) of periods of the sine below
    a, w = 0.03, 2 * math.pi / (200.0 / 35)
    z = a * np.sin(w * t)
    ramp = np.radians(2.0) * t  # applied flap rate exactly 2 deg/s
    res = {k: np.zeros_like(t) for k in RESULT_KEYS}
    res.update(time=t, z=z, theta=np.radians(0.5) * np.ones_like(t), flap_fore=ramp,
               flap_aft=-ramp, cmd_fore=ramp, cmd_aft=-ramp)
    m = metrics(res, t_start=0.0)
    # N = 40000 samples over whole periods have sum sin^2 = N/2 exactly, plus the end sample
    # sin = 0: RMSE = A sqrt(N / (2 (N + 1))) to round-off (1e-12)
    n = len(t) - 1
    assert m["heave_rmse"] == pytest.approx(a * math.sqrt(n / (2 * (n + 1))), rel=1e-12)
    # mean |A sin| = (2A/pi) N/(N + 1) up to the Riemann-sum error at the kinks of |sin|
    # (O((w h)^2) = 1e-8 relative; 1e-6)
    assert m["heave_mean_abs"] == pytest.approx(2 * a / math.pi * n / (n + 1), rel=1e-6)
    assert m["pitch_rmse"] == pytest.approx(0.5, rel=1e-12)
    assert m["flap_rate_rms"] == pytest.approx(2.0, rel=1e-9)  # exact differences of a ramp
    assert m["limited_fraction"] == 0.0
    with pytest.raises(ValueError, match="t_start"):
        metrics(res, t_start=500.0)


def test_convergence_time_of_a_first_order_step_response():
    h, tau = 1e-3, 0.5
    t = np.arange(0, 10001) * h
    y = np.where(t < 2.0, 0.0, 0.2 * (1 - np.exp(-(t - 2.0) / tau)))
    # 5 % band: exp(-tc/tau) = 0.05 -> tc = tau ln 20, to one sample
    assert convergence_time(t, y, 0.2, 2.0, 0.2) == pytest.approx(tau * math.log(20), abs=h)
    assert convergence_time(t, y + (t > 9.0), 0.2, 2.0, 0.2) == math.inf
    with pytest.raises(ValueError, match="band"):
        convergence_time(t, y, 0.2, 2.0, 0.2, band=1.5)


# -- loop semantics -----------------------------------------------------------------------------
def test_time_grid_is_integer_and_ideal_flaps_are_the_saturated_command():
    opt = LoopOptions(controller="afontsmc", stop_time=1.0, flap_limit=2 * DEG, z0=0.2,
                      significant_wave_height=0.0)
    r = run_closed_loop(opt)
    assert set(r) == set(RESULT_KEYS)
    assert all(len(v) == opt.n_steps + 1 for v in r.values())
    np.testing.assert_array_equal(r["time"], np.arange(opt.n_steps + 1) * opt.step)
    for name in ("fore", "aft"):  # ideal servo: delta_k = sat(cmd_k) at the same instant
        np.testing.assert_array_equal(
            r[f"flap_{name}"], np.clip(r[f"cmd_{name}"], -2 * DEG, 2 * DEG)
        )
    assert np.any(np.abs(r["cmd_aft"]) > 2 * DEG)  # the limit was hit in this run
    assert r["dhat_z"][0] == 0.0 and r["z"][0] == 0.2


def test_loop_options_are_validated():
    with pytest.raises(ValueError, match="controller"):
        LoopOptions(controller="pid")
    with pytest.raises(ValueError, match="internal_step"):
        LoopOptions(step=5e-3, internal_step=2e-3)
    with pytest.raises(ValueError, match="stop_time"):
        LoopOptions(stop_time=-1.0)


def test_compare_returns_metrics_and_reports_divergence():
    # the bench tables' function, on a short horizon; a 0.01 deg flap limit cannot hold a 2 m
    # offset of the unstable plant (divergence rate 0.825 1/s): it must be reported, not raised
    res = compare({
        "dob": LoopOptions(controller="fotsmc", observer_fractional=False, stop_time=1.0),
        "lost": LoopOptions(controller="tsmc", significant_wave_height=0.0, z0=2.0,
                            flap_limit=0.01 * DEG, stop_time=5.0),
    }, t_start=0.5)
    assert res["dob"]["heave_rmse"] < 0.01
    assert "heave" in res["lost"]["diverged"]


# -- stabilisation, waves, tracking --------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_each_controller_stabilises_the_unstable_plant_from_an_offset(kind):
    # calm water, perturbed plant (+-10 %), z0 = 0.2 m: the open-loop plant diverges (+0.825 1/s)
    r = run_closed_loop(LoopOptions(controller=kind, significant_wave_height=0.0, z0=0.2,
                                    theta0=2 * DEG, stop_time=10.0))
    t_c = convergence_time(r["time"], r["z"], 0.0, 0.0, 0.2)
    # paper: 2.6-3.3 s; the fractional surfaces need 2.8-3 s to 5 %, TSMC about 0.9 s
    assert t_c < 4.0
    assert np.max(np.abs(r["z"][r["time"] >= 8.0])) < 5e-3
    assert np.max(np.abs(r["theta"][r["time"] >= 8.0])) < 0.05 * DEG


def test_open_loop_plant_diverges_from_the_same_offset():
    # the stabilisation test above is not vacuous: with flaps forced to 0 the craft diverges
    from foilsim.plant import NOMINAL, PlantModel

    plant = PlantModel(NOMINAL, x0=(0.2, 0.0, 0.0, 0.0))
    with pytest.raises(PlantDiverged):
        for _ in range(4000):
            plant.advance((0.0, 0.0), 5)


@pytest.fixture(scope="module")
def waves_runs():
    """10 s runs, Hs = 1.5 m, perturbation 0.1, seed 0, every controller and encounter angle."""
    out = {}
    for angle in (30, 60, 90, 120, 150):
        for kind in KINDS:
            out[angle, kind] = run_closed_loop(
                LoopOptions(controller=kind, encounter_angle=angle * DEG, stop_time=10.0)
            )
    return out


@pytest.mark.parametrize("angle", (30, 60, 90, 120, 150))
@pytest.mark.parametrize("kind", KINDS)
def test_each_controller_holds_the_craft_in_waves(waves_runs, angle, kind):
    r = waves_runs[angle, kind]
    assert all(np.all(np.isfinite(v)) for v in r.values())
    m = metrics(r, t_start=3.0)
    # bounded errors: well inside the paper's worst case (0.076 m, 0.935 deg)
    assert m["heave_rmse"] < 0.02 and m["pitch_rmse"] < 0.1
    assert m["flap_max"] < 20.0  # deg, inside the 45 deg limit
    # the disturbance is real: dZ of 1-2 m/s^2 RMS (docs/model.md section 4)
    assert np.sqrt(np.mean(r["dist_z"] ** 2)) > 0.5


def test_chattering_sign_law_against_tanh_laws(waves_runs):
    rate = {k: metrics(waves_runs[60, k], t_start=3.0)["flap_rate_rms"] for k in KINDS}
    sign_law = run_closed_loop(LoopOptions(controller="tsmc", tsmc=TsmcGains(variant=1),
                                           encounter_angle=60 * DEG, stop_time=10.0))
    rate_sign = metrics(sign_law, t_start=3.0)["flap_rate_rms"]
    # first-order TSMC's sign(S) with K_sw = W switches every step (measured about 1000x the
    # tanh laws); the full-order default integrates its sign (measured 21 deg/s, 1/70 of it)
    assert rate_sign > 100 * max(rate["fotsmc"], rate["afontsmc"])
    assert rate["tsmc"] < 0.05 * rate_sign
    assert max(rate["fotsmc"], rate["afontsmc"]) < 10.0  # deg/s: smooth flaps


@pytest.mark.parametrize("kind", KINDS)
def test_tracking_step_converges(kind):
    # paper case 1 shape (0.1 tanh((t - t0)/0.1)) with t0 = 2 s to keep the run short
    ref = ReferenceParameters(mode="tanh_step", z_step_time=2.0)
    r = run_closed_loop(LoopOptions(controller=kind, significant_wave_height=0.0,
                                    reference=ref, stop_time=8.0))
    t_c = convergence_time(r["time"], r["z"], 0.1, 2.0, 0.2)
    assert t_c < 3.3  # the paper's slowest (TSMC, case 2)
    assert np.max(np.abs(r["z"] - r["z_ref"])[r["time"] >= 4.0]) < 0.01


# -- saturation: anti-windup measured ------------------------------------------------------------
@pytest.fixture(scope="module")
def tight_limit_runs():
    """5 deg flap limit, Hs = 1.5 m at 60 deg, the 0.2 m tanh step at t = 4 s (it needs about
    6 deg of flap, so the limit bites during the step), 12 s, AFONTSMC variants."""
    base = dict(controller="afontsmc", flap_limit=5 * DEG, stop_time=12.0,
                reference=ReferenceParameters(mode="tanh_step", z_step_time=4.0))
    variants = {
        "aw": AntiWindupGains(),
        "none": AntiWindupGains(enabled=False),
        "paper-normalised": AntiWindupGains(normalisation=True),
    }
    return {k: run_closed_loop(LoopOptions(antiwindup=v, **base)) for k, v in variants.items()}


def test_tight_flap_limit_antiwindup_against_none(tight_limit_runs):
    m = {k: metrics(r, t_start=4.0) for k, r in tight_limit_runs.items()}
    for k, r in tight_limit_runs.items():
        assert all(np.all(np.isfinite(v)) for v in r.values()), k
        assert np.all(np.abs(r["flap_aft"]) <= 5 * DEG + 1e-15)
        # bounded and converging (measured about 0.15 s to the 5 % band, RMSE about 1 mm)
        assert m[k]["heave_rmse"] < 0.01, k
        assert convergence_time(r["time"], r["z"], 0.1, 4.0, 0.2) < 3.3, k
    assert m["none"]["limited_fraction"] > 0.003  # the limit really bites (about 1 %)
    # the compensator acts: the response differs from the run without it (measured 4 mm)
    runs = tight_limit_runs
    effect = np.max(np.abs(runs["aw"]["z"] - runs["none"]["z"]))
    assert effect > 1e-4
    # eq 18 with its normalisation term keeps phi ~ 0 (Young's inequality): the response is that
    # of no compensator up to the regularisation eps_phi (measured 3e-6 m, below 1e-3 x effect)
    assert np.max(np.abs(runs["paper-normalised"]["z"] - runs["none"]["z"])) < 1e-3 * effect


# -- adaptive gain over a long run ----------------------------------------------------------------
def test_adaptive_gain_stays_bounded_over_a_long_run():
    # 200 s at a 20 ms macro step with 30 wave components (the law is step-independent: exact
    # exponential update; 20 ms keeps the run to about 4 s).
    fr, ad = FractionalGains(), AdaptiveGains()
    opt = LoopOptions(controller="afontsmc", stop_time=200.0, step=0.02, n_waves=30)
    r = run_closed_loop(opt)
    k = r["gain_hat"][1:]  # t0: the controller has not sampled yet (output start value 0)
    assert np.all(k >= fr.k_tanh) and np.all(k <= ad.k_max)
    t = r["time"][1:]
    late, mid = k[t >= 150.0], k[(t >= 100.0) & (t < 150.0)]
    assert abs(late.mean() - mid.mean()) < 0.1  # no drift: it follows the sea state
    # the paper's eq 34, K_dot = 2|P||W| + (mu + lambda |g|)|S| > 0, would have grown without
    # bound along the same S (at least 0.67 per second)
    s_norm = np.hypot(r["s_z"], r["s_theta"])
    k34 = fr.k_tanh + np.sum(2 / 18 * np.hypot(6.0, 0.3) + (0.2785 + 0.024) * s_norm) * opt.step
    assert k34 > 100.0 and k.max() < 0.1 * k34
