"""Tests of foilsim.waves: ITTC spectrum, component sampling, orbital velocity, dZ and dM.

References are closed forms (spectrum peak and moments, Airy kinematics, the formulas of
docs/model.md section 4 written out term by term) and the sizes it states for Hs = 1.5 m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from foilsim.plant import NOMINAL
from foilsim.waves import SeaState, WaveField, ittc_peak_frequency, ittc_spectrum

ANGLES_DEG = (30, 60, 90, 120, 150)  # paper Tables 3-6
A_ITTC = 8.1e-3 * 9.81**2
B_ITTC = 3.11


def field(**kw) -> WaveField:
    return WaveField(SeaState(**kw), NOMINAL)


# -- spectrum -----------------------------------------------------------------------------------


def test_spectrum_formula_at_a_point():
    # Written out by hand: S = 8.1e-3 g^2 / w^5 exp(-3.11/(hs^2 w^4)); rtol: float64 rounding.
    w, hs = 0.8, 2.0
    expected = 8.1e-3 * 9.81**2 / w**5 * math.exp(-3.11 / (hs**2 * w**4))
    assert ittc_spectrum(w, hs) == pytest.approx(expected, rel=1e-14)
    assert isinstance(ittc_spectrum(w, hs), float)
    assert ittc_spectrum(np.array([w, w]), hs).shape == (2,)


@pytest.mark.parametrize("hs", [0.5, 1.5, 4.0])
def test_spectrum_peak_matches_closed_form(hs):
    # dS/dw = 0  <=>  w^4 = 4 * 3.11 / (5 hs^2); the numerical maximiser is converged to 1e-10.
    closed = (4 * 3.11 / (5 * hs**2)) ** 0.25
    assert ittc_peak_frequency(hs) == pytest.approx(closed, rel=1e-14)
    res = optimize.minimize_scalar(
        lambda w: -ittc_spectrum(w, hs), bounds=(0.2, 5.0), method="bounded",
        options={"xatol": 1e-10},
    )
    # At a flat maximum Brent's search resolves x only to ~sqrt(machine eps) = 1.5e-8 relative.
    assert res.x == pytest.approx(closed, rel=1e-7)


def test_spectrum_peak_at_hs_1p5_is_1p025():
    # docs/model.md section 4 quotes the peak to 3 decimals; (12.44 / 11.25)^(1/4) = 1.02547.
    assert ittc_peak_frequency(1.5) == pytest.approx(1.025, abs=5e-4)


@pytest.mark.parametrize("hs", [0.5, 1.5, 3.0])
def test_spectrum_zeroth_moment(hs):
    # Closed form integral_0^inf A w^-5 exp(-B w^-4) dw = A / (4 B), B = 3.11/hs^2 (quad to 1e-10).
    m0, _ = integrate.quad(lambda w: ittc_spectrum(w, hs), 0.0, np.inf, epsabs=0, epsrel=1e-11)
    assert m0 == pytest.approx(A_ITTC * hs**2 / (4 * B_ITTC), rel=1e-8)
    # 8.1e-3 g^2/(4*3.11) = 0.062663 vs 1/16 = 0.0625: the ITTC constants are rounded (+0.26 %).
    assert m0 == pytest.approx(hs**2 / 16, rel=3e-3)


def test_spectrum_small_omega_and_calm():
    with np.errstate(all="raise"):  # no overflow / inf*0 / underflow warnings escape
        s = ittc_spectrum(np.array([0.0, 1e-300, 1e-3, 0.1, 1e3]), 1.5)
    assert np.all(np.isfinite(s))
    assert s[0] == 0.0 and s[1] == 0.0 and s[2] == 0.0  # exp(-B/w^4) underflows: exact 0
    assert np.array_equal(ittc_spectrum(np.linspace(0.0, 5.0, 11), 0.0), np.zeros(11))


# -- component sampling -------------------------------------------------------------------------


def test_components_follow_documented_draws():
    # The draw order is a contract (documented): N uniforms for the jitter, then N phases.
    sea = SeaState(seed=7, n_waves=40, omega_min=0.4, omega_max=2.0, significant_wave_height=2.0)
    wf = WaveField(sea, NOMINAL)
    rng = np.random.default_rng(7)
    dw = (2.0 - 0.4) / 40
    omega = 0.4 + (np.arange(40) + rng.random(40)) * dw
    phase = rng.uniform(0.0, 2 * np.pi, 40)
    assert np.array_equal(wf.omega, omega) and np.array_equal(wf.phase, phase)
    assert wf.d_omega == dw
    lo = 0.4 + np.arange(40) * dw
    assert np.all((wf.omega >= lo) & (wf.omega < lo + dw))  # one frequency inside each bin
    assert np.allclose(wf.amplitude, np.sqrt(2 * ittc_spectrum(omega, 2.0) * dw), rtol=1e-15)
    assert np.allclose(wf.wave_number, omega**2 / 9.81, rtol=1e-15)
    assert not wf.omega.flags.writeable


def band_fraction(hs, lo=0.3, hi=3.0):
    """Share of m0 inside [lo, hi]: the CDF of S is exp(-B/w^4) (closed form)."""
    b = B_ITTC / hs**2
    return math.exp(-b / hi**4) - math.exp(-b / lo**4)


def test_band_fraction_closed_form():
    # Check the closed form used below against quad (1e-9: quad accuracy).
    m_band, _ = integrate.quad(lambda w: ittc_spectrum(w, 1.5), 0.3, 3.0, epsrel=1e-12)
    assert m_band / (A_ITTC * 1.5**2 / (4 * B_ITTC)) == pytest.approx(band_fraction(1.5), rel=1e-9)
    assert band_fraction(1.5) == pytest.approx(0.98308, abs=1e-5)


def test_sampled_m0_gives_back_hs():
    # Expected 4 sqrt(m0)/hs = sqrt(0.98308 (band) * 1.00259 (rounded constants)) = 0.99279: the
    # [0.3, 3] band loses 1.7 % of the variance (0.7 % of Hs). The jittered sampling adds a random
    # quadrature error: measured std 0.0019 over 2000 seeds, extreme deviation 0.0069. Bound 0.01.
    expected = math.sqrt(band_fraction(1.5) * A_ITTC / (4 * B_ITTC) * 16)
    assert expected == pytest.approx(0.99279, abs=1e-5)
    for seed in range(50):
        ratio = 4 * math.sqrt(field(seed=seed).m0) / 1.5
        assert abs(ratio - expected) < 0.01, (seed, ratio)
        # docs/model.md section 4: 4 sqrt(m0) gives back Hs
        assert abs(ratio - 1.0) < 0.02, (seed, ratio)


def test_jittered_amplitudes_are_unbiased():
    # E[S(w_j)] dw = integral of S over bin j, so the seed mean of m0 is the band integral.
    # Relative std of m0 per seed is 0.0038, so of a 200-seed mean 0.00027; bound = 4.5 sigma.
    m_band = band_fraction(1.5) * A_ITTC * 1.5**2 / (4 * B_ITTC)
    mean_m0 = np.mean([field(seed=s).m0 for s in range(200)])
    assert mean_m0 == pytest.approx(m_band, rel=1.2e-3)


def test_many_components_converge_to_band_integral():
    # Stratified sampling with 20000 bins: relative error ~1e-6; bound 1e-4.
    wf = field(n_waves=20000)
    m_band = band_fraction(1.5) * A_ITTC * 1.5**2 / (4 * B_ITTC)
    assert wf.m0 == pytest.approx(m_band, rel=1e-4)


@pytest.mark.parametrize("chi_deg", ANGLES_DEG)
def test_elevation_std_gives_back_hs(chi_deg):
    # 2000 s at 0.05 s. The sample variance of a sum of sinusoids converges to m0 as the beats
    # between neighbouring encounter frequencies (spacing ~ d_omega = 0.027 rad/s; closer where
    # omega_e(omega) folds in following seas) average out: Delta_omega_e T ~ 54 rad. Measured over
    # 20 seeds and angles 0-180 deg: std/sqrt(m0) within 2.3 % (worst at 60 deg), plus 0.7 % band
    # loss: total < 3.1 % < 5 %. Sampling: |omega_e| <= 13.5 rad/s at 30-150 deg, far below the
    # Nyquist frequency pi/0.05 = 63 rad/s.
    t = np.arange(40001) * 0.05
    for seed in (0, 1):
        eta = field(encounter_angle=math.radians(chi_deg), seed=seed).elevation(t)
        assert abs(4 * np.std(eta) / 1.5 - 1.0) < 0.05, (chi_deg, seed)


# -- encounter frequency ------------------------------------------------------------------------


def test_encounter_frequency_sign():
    follow = field(encounter_angle=0.0)
    w = follow.omega
    assert np.array_equal(follow.omega_e, w - w**2 / 9.81 * 22.9 * 1.0)
    # omega_e < 0 exactly where omega > g/U = 0.428 rad/s (the craft overtakes the waves).
    assert np.array_equal(follow.omega_e < 0, w > 9.81 / 22.9)
    assert np.any(follow.omega_e < 0) and np.any(follow.omega_e > 0)
    head = field(encounter_angle=math.pi)
    assert np.all(head.omega_e > head.omega)
    beam = field(encounter_angle=math.pi / 2)
    assert np.allclose(beam.omega_e, beam.omega, rtol=1e-15)  # cos(pi/2) = 6e-17, not 0


# -- kinematics ---------------------------------------------------------------------------------


def test_orbital_velocity_matches_design_formula():
    wf = field(encounter_angle=math.radians(30), seed=3)
    chi = math.radians(30)
    for t in (0.0, 1.234, 97.5):
        for x in (13.24, -4.62, 0.0):
            direct = -sum(
                a * om * math.exp(-k * 2.5) * math.sin(we * t - k * x * math.cos(chi) + ep)
                for a, om, k, we, ep in zip(
                    wf.amplitude, wf.omega, wf.wave_number, wf.omega_e, wf.phase, strict=True
                )
            )
            # 1e-12 m/s absolute: summation-order rounding of 100 terms of size <= 0.3 m/s.
            assert wf.orbital_velocity(t, x) == pytest.approx(direct, abs=1e-12)
            eta = sum(
                a * math.cos(we * t - k * x * math.cos(chi) + ep)
                for a, k, we, ep in zip(
                    wf.amplitude, wf.wave_number, wf.omega_e, wf.phase, strict=True
                )
            )
            assert wf.elevation(t, x) == pytest.approx(eta, abs=1e-12)


def test_foil_velocities_are_orbital_velocities_at_the_foils():
    wf = field(seed=5)
    t = np.linspace(0.0, 30.0, 301)
    w = wf.foil_velocities(t)
    assert w.shape == (301, 2)
    assert np.array_equal(w[:, 0], wf.orbital_velocity(t, 13.24))  # same operations: bit-exact
    assert np.array_equal(w[:, 1], wf.orbital_velocity(t, -4.62))


def test_velocity_is_earth_frame_time_derivative_of_elevation_at_rest():
    # U = 0, x = 0, h = 0: Airy w = d(eta)/dt. Central difference with dt = 1e-5 s: truncation
    # dt^2 sum A w^3 / 6 < 1e-10, rounding eps |eta| / dt ~ 1e-11; bound 1e-8 m/s.
    wf = field(speed=0.0, seed=2)
    t = np.array([0.3, 11.0, 250.0])
    dt = 1e-5
    deta = (wf.elevation(t + dt) - wf.elevation(t - dt)) / (2 * dt)
    assert np.allclose(wf.orbital_velocity(t, 0.0, depth=0.0), deta, rtol=0, atol=1e-8)
    assert np.max(np.abs(deta)) > 0.1  # not a trivially zero comparison


@pytest.mark.parametrize("chi_deg", [0, 60, 150])
def test_velocity_is_earth_frame_derivative_when_moving(chi_deg):
    # Craft frame at speed U: a fixed earth point is at x(t) = x0 - U t, so
    # w(h=0) = d(eta)/dt - U d(eta)/dx (central differences; error bound as above, dx = 1e-4 m
    # gives U * eps |eta| / dx ~ 5e-11). The moving-frame derivative alone (omega_e instead of
    # omega) must NOT match, which checks that w uses omega.
    wf = field(encounter_angle=math.radians(chi_deg), seed=4)
    t, x, dt, dx = np.array([0.7, 42.0]), 3.0, 1e-5, 1e-4
    d_t = (wf.elevation(t + dt, x) - wf.elevation(t - dt, x)) / (2 * dt)
    d_x = (wf.elevation(t, x + dx) - wf.elevation(t, x - dx)) / (2 * dx)
    w0 = wf.orbital_velocity(t, x, depth=0.0)
    assert np.allclose(w0, d_t - 22.9 * d_x, rtol=0, atol=1e-7)
    assert np.max(np.abs(w0 - d_t)) > 0.05


def test_depth_attenuation_single_component():
    # One component: w(h) / w(0) = exp(-k h) exactly (deep-water Airy decay).
    wf = field(n_waves=1, omega_min=1.0, omega_max=1.2, seed=1)
    t = np.array([0.5, 2.0])
    for h in (0.5, 2.5, 10.0):
        ratio = wf.orbital_velocity(t, 13.24, depth=h) / wf.orbital_velocity(t, 13.24, depth=0.0)
        assert np.allclose(ratio, math.exp(-wf.wave_number[0] * h), rtol=1e-13)


# -- disturbance --------------------------------------------------------------------------------


def test_disturbance_matches_design_formula():
    wf = field(encounter_angle=math.radians(120), seed=9)
    rho_f, rho_a = -NOMINAL.b6 / NOMINAL.a6, NOMINAL.b7 / NOMINAL.a7
    assert (wf.rho_fore, wf.rho_aft) == (rho_f, rho_a)
    assert rho_f == pytest.approx(4.58 / 51.5) and rho_a == pytest.approx(1.95 / 62.9)
    t = np.linspace(0.0, 20.0, 41)
    w_f, w_a = wf.orbital_velocity(t, 13.24), wf.orbital_velocity(t, -4.62)
    dz, dm = wf.disturbance(t)
    a1 = NOMINAL.a1
    # 1e-14 relative to the signal size: rounding of the two-term combination.
    assert np.allclose(dz, -a1 * (0.259 * w_f + 0.741 * w_a), rtol=0, atol=1e-13)
    assert np.allclose(dm, a1 * (0.259 * rho_f * w_f - 0.741 * rho_a * w_a), rtol=0, atol=1e-14)


def test_default_coefficients_are_the_plant_nominal():
    sea = SeaState(seed=1)
    t = np.arange(10) * 0.1
    assert np.array_equal(WaveField(sea).disturbance(t), WaveField(sea, NOMINAL).disturbance(t))


def test_rising_water_pushes_up_and_beam_moment_nearly_cancels():
    # Beam seas: both foils see the same w, so dZ = -a1 w (water rising, w > 0 -> dZ < 0, the
    # craft is pushed up; z is down) and dM = a1 (phi_f rho_f - phi_a rho_a) w = 6.2e-5 a1 w.
    wf = field(encounter_angle=math.pi / 2, seed=0)
    t = np.linspace(0.0, 50.0, 501)
    w = wf.orbital_velocity(t, 0.0)
    dz, dm = wf.disturbance(t)
    assert np.allclose(dz, -NOMINAL.a1 * w, rtol=0, atol=1e-9)  # cos(pi/2) = 6e-17 residual
    lever = 0.259 * 4.58 / 51.5 - 0.741 * 1.95 / 62.9
    assert lever == pytest.approx(6.2e-5, abs=1e-6)
    assert np.allclose(dm, NOMINAL.a1 * lever * w, rtol=0, atol=1e-9)


def disturbance_rms_table(seeds=range(5), duration=600.0, step=0.05):
    """dZ, dM RMS per encounter angle, mean over seeds (the report's table)."""
    t = np.arange(round(duration / step) + 1) * step
    table = {}
    for chi_deg in ANGLES_DEG:
        rz, rm = [], []
        for seed in seeds:
            dz, dm = field(encounter_angle=math.radians(chi_deg), seed=seed).disturbance(t)
            rz.append(math.sqrt(np.mean(dz**2)))
            rm.append(math.sqrt(np.mean(dm**2)))
        table[chi_deg] = (float(np.mean(rz)), float(np.mean(rm)))
    return table


def test_disturbance_rms_in_design_ranges():
    # docs/model.md section 4 at Hs = 1.5 m: dZ about 1-2 m/s^2, dM about 0.05-0.1 rad/s^2 RMS,
    # except beam seas where dM nearly cancels (lever 6.2e-5: dM ~ 1e-4 rad/s^2). Measured (5
    # seeds, 600 s): dZ 1.24-1.76, dM 0.053-0.066, beam dM 1.1e-4.
    table = disturbance_rms_table()
    for chi_deg, (rz, rm) in table.items():
        assert 1.0 <= rz <= 2.0, (chi_deg, rz)
        if chi_deg == 90:
            assert rm < 1e-3, rm
        else:
            assert 0.05 <= rm <= 0.1, (chi_deg, rm)


def test_component_rms_is_the_long_time_rms():
    # Head-quartering seas (monotonic omega_e): the time RMS over 10000 s converges to the
    # component formula; measured deviation <= 2.3e-4 at 20000 s over 9 cases, bound 0.5 %.
    wf = field(encounter_angle=math.radians(150), seed=0)
    sz = sm = 0.0
    n = 0
    for chunk in range(5):  # chunks keep the (times x 2 x N) array small
        t = 2000.0 * chunk + np.arange(20000) * 0.1
        dz, dm = wf.disturbance(t)
        sz, sm, n = sz + np.sum(dz**2), sm + np.sum(dm**2), n + t.size
    rz, rm = wf.disturbance_rms()
    assert math.sqrt(sz / n) == pytest.approx(rz, rel=5e-3)
    assert math.sqrt(sm / n) == pytest.approx(rm, rel=5e-3)


def test_rms_symmetric_in_following_and_head_quartering():
    # The RMS depends on cos(k Ls cos chi) only, even in cos chi: chi and pi - chi give equal
    # RMS (rounding only); the time series differ (different omega_e).
    for chi_deg in (30, 60):
        a = field(encounter_angle=math.radians(chi_deg)).disturbance_rms()
        b = field(encounter_angle=math.radians(180 - chi_deg)).disturbance_rms()
        assert a == pytest.approx(b, rel=1e-12)


# -- reproducibility, calm water, call forms ----------------------------------------------------


def test_same_seed_identical_other_seed_different():
    t = np.arange(2000) * 0.005
    a, b, c = field(seed=11), field(seed=11), field(seed=12)
    for name in ("elevation", "disturbance"):
        ra, rb, rc = (np.asarray(getattr(wf, name)(t)) for wf in (a, b, c))
        assert np.array_equal(ra, rb)
        assert not np.allclose(ra, rc)
    # Stateless: the value at a time does not depend on what was evaluated before.
    first = a.disturbance(3.0)
    a.disturbance(np.linspace(0, 1e4, 77))
    assert a.disturbance(3.0) == first


def test_scalar_and_array_calls_bit_identical():
    wf = field(seed=6)
    t = 3.0 + np.arange(60) * 0.005
    dz, dm = wf.disturbance(t)
    eta = wf.elevation(t)
    w = wf.orbital_velocity(t, 13.24)
    for i, ti in enumerate(t):
        assert wf.disturbance(float(ti)) == (dz[i], dm[i])
        assert wf.elevation(ti) == eta[i]
        assert wf.orbital_velocity(float(ti), 13.24) == w[i]
    dz2, _ = wf.disturbance(t.reshape(6, 10))
    assert dz2.shape == (6, 10) and np.array_equal(dz2.ravel(), dz)
    assert np.array_equal(wf.disturbance(t[7:9])[0], dz[7:9])
    assert isinstance(wf.disturbance(1.0)[0], float) and isinstance(wf.elevation(1), float)


def test_calm_water_gives_zeros():
    wf = field(significant_wave_height=0.0)
    t = np.linspace(0.0, 100.0, 11)
    assert wf.m0 == 0.0 and wf.calm
    dz, dm = wf.disturbance(t)
    for arr in (dz, dm, wf.elevation(t), wf.orbital_velocity(t, 13.24)):
        assert arr.shape == (11,) and np.all(arr == 0.0)
    assert wf.disturbance(5.0) == (0.0, 0.0)
    assert wf.foil_velocities(t).shape == (11, 2)
    assert wf.disturbance_rms() == (0.0, 0.0)


# -- errors -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field_name", "value", "fragment"),
    [
        ("significant_wave_height", -0.1, "[0, inf)"),
        ("significant_wave_height", math.nan, "[0, inf)"),
        ("encounter_angle", 60.0, "[-6.28319, 6.28319]"),
        ("encounter_angle", math.inf, "[-6.28319, 6.28319]"),
        ("speed", -1.0, "[0, inf)"),
        ("n_waves", 0, "[1, 100000]"),
        ("n_waves", 10.0, "[1, 100000]"),
        ("n_waves", True, "[1, 100000]"),
        ("seed", -1, "[0, "),
        ("seed", 1.5, "[0, "),
        ("omega_min", 0.0, "(0, 100]"),
        ("omega_max", 0.3, "(0.3, 100]"),
        ("omega_max", 0.2, "(0.3, 100]"),
        ("foil_depth", 0.0, "(0, 100]"),
        ("foil_depth", -2.5, "(0, 100]"),
        ("x_fore", math.nan, "(-inf, inf)"),
        ("x_aft", 13.24, "(-inf, 13.24)"),
        ("phi_fore", 1.2, "[0, 1]"),
        ("phi_aft", -0.1, "[0, 1]"),
        ("phi_aft", 0.5, "1 within 1e-9"),
        ("moment_scale", -1.0, "[0, 100]"),
        ("moment_scale", 101.0, "[0, 100]"),
    ],
)
def test_sea_state_rejects_bad_values(field_name, value, fragment):
    with pytest.raises(ValueError) as info:
        SeaState(**{field_name: value})
    msg = str(info.value)
    assert "SeaState" in msg and fragment in msg
    if field_name != "phi_aft" or value != 0.5:
        assert field_name in msg and repr(value) in msg


@pytest.mark.parametrize(
    ("omega", "hs", "fragment"),
    [
        (-1.0, 1.5, "omega = -1.0"),
        (np.array([1.0, np.nan]), 1.5, "omega = nan"),
        (1.0, -1.0, "significant wave height = -1.0"),
        (1.0, math.inf, "significant wave height = inf"),
    ],
)
def test_spectrum_rejects_bad_input(omega, hs, fragment):
    with pytest.raises(ValueError, match=r"ittc_spectrum.*\[0, inf\)") as info:
        ittc_spectrum(omega, hs)
    assert fragment in str(info.value)


def test_peak_frequency_rejects_calm_and_negative():
    with pytest.raises(ValueError, match=r"= 0.0 m; allowed \(0, inf\)"):
        ittc_peak_frequency(0.0)
    with pytest.raises(ValueError, match=r"= -2 m; allowed range \[0, inf\)"):
        ittc_peak_frequency(-2)


class _Coeffs:
    a1, a6, a7, b6, b7 = 6.06, 51.5, 62.9, -4.58, 1.95


@pytest.mark.parametrize(
    ("attr", "value", "fragment"),
    [
        ("a1", 0.0, "a1 = 0.0"),
        ("a1", math.nan, "a1 = nan"),
        ("a6", 0.0, "a6 = 0.0"),
        ("a7", 0.0, "a7 = 0.0"),
        ("b6", math.inf, "b6 = inf"),
        ("b7", None, "has no attribute 'b7'"),
    ],
)
def test_wave_field_rejects_bad_coefficients(attr, value, fragment):
    coeffs = _Coeffs()
    if value is None:
        coeffs = type("C", (), {k: getattr(_Coeffs, k) for k in ("a1", "a6", "a7", "b6")})()
    else:
        setattr(coeffs, attr, value)
    with pytest.raises(ValueError, match="WaveField") as info:
        WaveField(SeaState(), coeffs)
    assert fragment in str(info.value)


def test_wave_field_rejects_bad_arguments():
    with pytest.raises(ValueError, match="sea = .*SeaState"):
        WaveField({"significant_wave_height": 1.5}, NOMINAL)
    wf = field()
    with pytest.raises(ValueError, match=r"time t = nan s; allowed: finite"):
        wf.disturbance(math.nan)
    with pytest.raises(ValueError, match=r"time t = inf s"):
        wf.elevation(np.array([0.0, np.inf]))
    with pytest.raises(ValueError, match=r"WaveField.x = nan"):
        wf.orbital_velocity(0.0, math.nan)
    with pytest.raises(ValueError, match=r"WaveField.depth = -1.0 m; allowed range \[0, inf\)"):
        wf.orbital_velocity(0.0, 0.0, depth=-1.0)



# -- pitch-disturbance sensitivity ---------------------------------------------------------------
@pytest.mark.parametrize("scale", (0.0, 2.0, 25.0, 3.7))
def test_moment_scale_scales_dm_exactly_and_leaves_dz(scale):
    t = np.linspace(0.0, 60.0, 1201)
    base = WaveField(SeaState(encounter_angle=math.radians(60.0)))
    scaled = WaveField(SeaState(encounter_angle=math.radians(60.0), moment_scale=scale))
    dz0, dm0 = base.disturbance(t)
    dz1, dm1 = scaled.disturbance(t)
    np.testing.assert_array_equal(dz1, dz0)  # dZ untouched, bit for bit
    # dM = scale * (the model's sum): the same product, bit for bit
    np.testing.assert_array_equal(dm1, scale * dm0)
    assert scaled.disturbance(12.5)[1] == scale * base.disturbance(12.5)[1]  # scalar path
    rz0, rm0 = base.disturbance_rms()
    rz1, rm1 = scaled.disturbance_rms()
    assert rz1 == rz0 and rm1 == scale * rm0
    np.testing.assert_array_equal(scaled.elevation(t), base.elevation(t))


def test_moment_scale_one_is_the_model_bit_for_bit():
    t = np.linspace(0.0, 10.0, 201)
    a = WaveField(SeaState()).disturbance(t)
    b = WaveField(SeaState(moment_scale=1.0)).disturbance(t)
    np.testing.assert_array_equal(a[1], b[1])


# -- forcing on a grid (phasor tables) ----------------------------------------------------------


@pytest.mark.parametrize("chi_deg", [0, 90, 180])
def test_disturbance_grid_equals_disturbance_to_rounding(chi_deg):
    # disturbance_grid sums the same components with exp(i omega_e t_m) = T1[a] T2[b] instead
    # of one sine per component and time: equal up to rounding, which both carry in the phase
    # (|omega_e t| eps, growing with t). Scale: the un-cancelled gain sum_j c_j (|g_f| + |g_a|)
    # (beam seas nearly cancel dM). Bound 1e-13 of it over 100 s at 0.5 ms; measured <= 3e-14
    # over chi = 0..180 deg, seeds 0 and 3.
    wf = field(seed=3, encounter_angle=math.radians(chi_deg))
    n, dt = 200_001, 5e-4
    dz, dm = wf.disturbance_grid(0.0, dt, 0, n)
    rz, rm = wf.disturbance(np.arange(n) * dt)
    (gzf, gza), (gmf, gma) = wf._gain_floats
    c = np.sum(wf._vel_amp)
    assert np.max(np.abs(dz - rz)) <= 1e-13 * c * (abs(gzf) + abs(gza))
    assert np.max(np.abs(dm - rm)) <= 1e-13 * c * (abs(gmf) + abs(gma))


def test_disturbance_grid_is_batch_independent():
    # Each value is a function of (t0, dt, m) only: any split of the index range gives the
    # same bits (the plant caches blocks of it and restarts blocks anywhere after set_state).
    wf = field(seed=2)
    t0, dt = 1.25, 5e-4
    dz, dm = wf.disturbance_grid(t0, dt, 37, 3000)
    rng = np.random.default_rng(0)
    m, parts = 37, []
    while m < 37 + 3000:
        c = int(rng.integers(1, 300))
        parts.append(wf.disturbance_grid(t0, dt, m, c))
        m += c
    assert np.array_equal(np.concatenate([p[0] for p in parts])[:3000], dz)
    assert np.array_equal(np.concatenate([p[1] for p in parts])[:3000], dm)
    one = wf.disturbance_grid(t0, dt, 1000, 1)
    assert one[0][0] == dz[1000 - 37] and one[1][0] == dm[1000 - 37]
    # another spacing builds its own table and leaves these values unchanged
    wf.disturbance_grid(t0, 1e-3, 0, 50)
    assert np.array_equal(wf.disturbance_grid(t0, dt, 37, 3000)[0], dz)


def test_disturbance_grid_calm_and_bad_arguments():
    calm = field(significant_wave_height=0.0)
    dz, dm = calm.disturbance_grid(0.0, 1e-3, 0, 5)
    assert dz.shape == dm.shape == (5,) and not dz.any() and not dm.any()
    wf = field()
    with pytest.raises(ValueError, match="dt"):
        wf.disturbance_grid(0.0, 0.0, 0, 5)
    with pytest.raises(ValueError, match="t0"):
        wf.disturbance_grid(math.nan, 1e-3, 0, 5)
    with pytest.raises(ValueError, match="start"):
        wf.disturbance_grid(0.0, 1e-3, -1, 5)
    with pytest.raises(ValueError, match="count"):
        wf.disturbance_grid(0.0, 1e-3, 0, 0)


def test_kernel_wave_sums_check_their_buffers():
    # the kernel's sums read raw float64 bytes: wrong sizes or types are refused, never read past
    from foilsim.kernel import KERNEL, doubles, out_doubles

    wf = field()
    _, t_re, t_im, gains = wf._grid_tables(5e-4)
    we, out = doubles(wf.omega_e), out_doubles(10)[0]
    with pytest.raises(ValueError, match="wave_grid: inconsistent sizes"):
        KERNEL.wave_grid(0.0, 5e-4, 0, 11, we, t_re, t_im, gains, out, out)
    with pytest.raises(ValueError, match="wave_grid: inconsistent sizes"):
        KERNEL.wave_grid(0.0, 5e-4, 0, 10, we, t_re, t_im, gains[:-8], out, out)
    with pytest.raises(TypeError, match="omega_e must be bytes or a bytearray of float64"):
        KERNEL.wave_grid(0.0, 5e-4, 0, 10, wf.omega_e, t_re, t_im, gains, out, out)
    with pytest.raises(TypeError, match="out_dz must be a bytearray of float64"):
        KERNEL.wave_grid(0.0, 5e-4, 0, 10, we, t_re, t_im, gains, bytes(80), out)
    with pytest.raises(TypeError, match="times must be bytes or a bytearray of float64"):
        KERNEL.phase_sums(doubles(np.zeros(3))[:-4], we, doubles(wf.phase),
                          doubles(wf.amplitude), True, out_doubles(3)[0])
    with pytest.raises(ValueError, match="phase_sums: inconsistent sizes"):
        KERNEL.phase_sums(doubles(np.zeros(3)), we, doubles(wf.phase[:-1]),
                          doubles(wf.amplitude), True, out_doubles(3)[0])


def test_spectrum_of_an_array_is_the_spectrum_of_each_element():
    w = np.linspace(0.0, 4.0, 41).reshape(41, 1)
    s = ittc_spectrum(w, 2.0)
    assert s.shape == (41, 1)
    assert [float(v) for v in s.ravel()] == [ittc_spectrum(float(v), 2.0) for v in w.ravel()]
