"""Core plant model: linearization facts, nominal model consistency, RK4, perturbation, envelope."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from foilsim.plant import (
    NOMINAL,
    Coefficients,
    PlantDiverged,
    PlantModel,
    craft_in_sea,
    linearize,
    nominal_model,
    paper_literal_state_matrix,
    perturbed_coefficients,
)


def test_linearization_eigenvalues_match_design():
    # docs/model.md section 3 quotes them to 3 significant digits: tolerance 5e-3 absolute.
    a, _ = linearize(NOMINAL)
    eig = np.sort(np.linalg.eigvals(a).real)
    np.testing.assert_allclose(eig, [-9.86, -4.31, -1.22, 0.825], atol=5e-3)
    assert np.all(np.abs(np.linalg.eigvals(a).imag) < 1e-12)


def test_paper_literal_eqs_11_12_are_an_oscillatory_divergence_unlike_eqs_7_9():
    # docs/model.md section 3: the literal eqs 11-12 have eigenvalues +7.36 +- 2.54j, -0.08 +-
    # 0.61j (quoted to 3 digits: 5e-3); ours from eqs 7-9 are real and only one is unstable
    eig = np.linalg.eigvals(paper_literal_state_matrix(NOMINAL))
    eig = eig[np.argsort(-eig.real)]
    np.testing.assert_allclose(eig.real, [7.362, 7.362, -0.080, -0.080], atol=5e-3)
    np.testing.assert_allclose(np.abs(eig.imag), [2.541, 2.541, 0.606, 0.606], atol=5e-3)


def test_open_loop_unstable_but_controllable_with_both_flaps():
    a, b = linearize(NOMINAL)
    ctrb = np.hstack([np.linalg.matrix_power(a, i) @ b for i in range(4)])
    assert np.linalg.matrix_rank(ctrb) == 4
    assert max(np.linalg.eigvals(a).real) > 0.8


def test_nominal_model_is_the_plant_in_calm_water():
    # With nominal coefficients and no waves the lumped disturbance is zero up to rounding
    # (1e-12: a few ulps of accelerations of order 10).
    plant = PlantModel(x0=(0.05, 0.01, 0.2, -0.03))
    out = plant.outputs((0.02, -0.01))
    assert abs(out.dist_z) < 1e-12 and abs(out.dist_theta) < 1e-12


def test_nominal_model_matches_linearization_at_trim():
    a, b = linearize(NOMINAL)
    x1, x2 = np.array([1e-6, 0.0]), np.array([0.0, 0.0])
    f, bmat = nominal_model(x1, x2)
    # At theta = 0: z_ddot = w_dot - U q, so B equals the body-acceleration rows of the linear B,
    # and f = d(z_dot, theta_dot)/dt of the linear model: rows (A[0] @ A) and A[3].
    np.testing.assert_allclose(bmat, b[2:], rtol=1e-12)
    x = np.array([1e-6, 0.0, 0.0, 0.0])  # z_dot = 0 at this state since w = 0, theta = 0
    expected = np.array([a[0] @ (a @ x), a[1] @ (a @ x)])
    np.testing.assert_allclose(f, expected, rtol=1e-9, atol=1e-18)


def test_rk4_matches_matrix_exponential_for_small_motion():
    # Tiny amplitudes keep the kinematics linear (theta ~1e-6 rad: sin/cos nonlinearity ~1e-12
    # relative); RK4 at 1 ms has local error ~(h*9.86)^5/120 -> global ~1e-9 relative.
    x0 = np.array([1e-4, 1e-6, 0.0, 0.0])
    plant = PlantModel(x0=x0)
    plant.advance((0.0, 0.0), 2000)
    a, _ = linearize(NOMINAL)
    exact = scipy.linalg.expm(a * 2.0) @ x0
    np.testing.assert_allclose(plant.x, exact, rtol=1e-6, atol=1e-12)
    assert plant.k == 2000 and plant.time == pytest.approx(2.0, abs=1e-15)


def test_unstable_mode_growth_rate():
    # Start on the unstable eigenvector: the state grows as exp(0.825 t).
    a, _ = linearize(NOMINAL)
    vals, vecs = np.linalg.eig(a)
    v = vecs[:, np.argmax(vals.real)].real
    v = 1e-4 * v / v[0]
    plant = PlantModel(x0=v)
    plant.advance((0.0, 0.0), 3000)
    rate = math.log(plant.x[0] / v[0]) / 3.0
    assert rate == pytest.approx(max(vals.real), rel=1e-4)


def test_perturbation_is_seeded_bounded_and_zero_gives_nominal():
    p1 = perturbed_coefficients(NOMINAL, 0.1, seed=7)
    p2 = perturbed_coefficients(NOMINAL, 0.1, seed=7)
    p3 = perturbed_coefficients(NOMINAL, 0.1, seed=8)
    assert p1 == p2 and p1 != p3
    assert perturbed_coefficients(NOMINAL, 0.0, seed=7) is NOMINAL
    for name in ("a1", "a5", "b6", "b7"):
        ratio = getattr(p1, name) / getattr(NOMINAL, name)
        assert 0.9 <= ratio <= 1.1
    assert p1.speed == NOMINAL.speed


def test_perturbed_plant_has_nonzero_disturbance():
    plant = PlantModel(coeffs=perturbed_coefficients(NOMINAL, 0.1, seed=1), x0=(0.1, 0.0, 0, 0))
    out = plant.outputs((0.0, 0.0))
    assert abs(out.dist_z) > 1e-4


def test_state_round_trip_bit_exact():
    plant = PlantModel(x0=(0.01, 0.0, 0.0, 0.0))
    plant.advance((0.01, 0.0), 100)
    saved = plant.get_state()
    plant.advance((0.01, 0.0), 100)
    expected = list(plant.x)
    plant.set_state(saved)
    plant.advance((0.01, 0.0), 100)
    assert plant.x == expected


def test_divergence_raises_clear_error():
    plant = PlantModel(x0=(0.5, 0.0, 0.0, 0.0))
    with pytest.raises(PlantDiverged, match="heave"):
        plant.advance((0.0, 0.0), 20000)
    plant = PlantModel(x0=(-0.5, 0.0, 0.0, 0.0))
    with pytest.raises(PlantDiverged, match="foils left the water"):
        plant.advance((0.0, 0.0), 20000)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"speed": 0.0}, "speed"),
        ({"a1": float("nan")}, "a1"),
        ({"a3": 62.5, "b1": 0.016}, "singular"),
    ],
)
def test_bad_coefficients(kwargs, match):
    with pytest.raises(ValueError, match=match):
        replace(Coefficients(), **kwargs)


def test_bad_plant_arguments():
    with pytest.raises(ValueError, match="internal_step"):
        PlantModel(internal_step=0.0)
    with pytest.raises(ValueError, match="x0"):
        PlantModel(x0=(0.0, float("inf"), 0.0, 0.0))
    with pytest.raises(ValueError, match="perturbation"):
        perturbed_coefficients(NOMINAL, 1.5, 0)


def _sea_plant(monkeypatch=None, block=None, elevation_block=None, grid=True):
    from foilsim.plant import craft_in_sea
    from foilsim.waves import SeaState

    if block is not None:
        monkeypatch.setattr("foilsim.plant.FORCING_BLOCK", block)
        monkeypatch.setattr("foilsim.plant.ELEVATION_BLOCK", elevation_block)
    plant = craft_in_sea(SeaState(seed=4), NOMINAL, perturbation=0.1, z0=0.02, theta0=0.01)
    if not grid:  # the forcing as a function of time (WaveField.disturbance) instead
        plant.forcing_grid = None
    return plant


def _drive(plant, steps):
    """Steps of varying length (5, 5, 3, 5, 1, ...) and a state jump back, outputs recorded."""
    out = [plant.outputs((0.0, 0.0))]
    saved = None
    for i, n_sub in enumerate(steps):
        u = (0.01 * math.sin(0.1 * i), -0.02 * math.cos(0.07 * i))
        if i == len(steps) // 2:
            saved = plant.get_state()
        plant.advance(u, n_sub)
        out.append(plant.outputs(u))
    plant.set_state(saved)  # back in time: the caches hold pure functions of time
    plant.advance((0.003, 0.001), 7)
    out.append(plant.outputs((0.003, 0.001)))
    return out


STEPS = [5] * 30 + [3, 5, 1, 5, 5, 2] * 8 + [5] * 40


@pytest.mark.parametrize("grid", [True, False])
def test_forcing_blocks_equal_per_call_evaluation(monkeypatch, grid):
    # The plant evaluates the wave forcing in blocks of FORCING_BLOCK half steps (and the
    # elevation in blocks of communication points) and caches them: pure functions of time
    # (of the grid index) evaluated batch-independently, so the trajectory and every output
    # are bit-identical to evaluating each step's stage times alone (blocks of 1).
    blocked = _drive(_sea_plant(grid=grid), STEPS)
    single = _drive(_sea_plant(monkeypatch, block=1, elevation_block=1, grid=grid), STEPS)
    assert blocked == single  # PlantOutputs dataclasses compared field by field, exactly


def test_grid_and_time_forcing_agree_to_rounding():
    # craft_in_sea integrates with WaveField.disturbance_grid (phasor tables); with
    # WaveField.disturbance (one sine per component and time) the trajectory differs by
    # rounding only. Bound 1e-12 (m, rad, m/s, m/s^2): measured 2.7e-15 over these 0.52 s
    # (open loop).
    a = _drive(_sea_plant(grid=True), STEPS)
    b = _drive(_sea_plant(grid=False), STEPS)
    for oa, ob in zip(a, b, strict=True):
        np.testing.assert_allclose([oa.z, oa.theta, oa.w, oa.q, oa.dist_z, oa.dist_theta],
                                   [ob.z, ob.theta, ob.w, ob.q, ob.dist_z, ob.dist_theta],
                                   rtol=0, atol=1e-12)


def test_forcing_is_evaluated_once_per_block():
    from foilsim.plant import FORCING_BLOCK

    plant = _sea_plant()
    calls = []
    grid = plant.forcing_grid

    def counted(t0, dt, start, count):
        calls.append(count)
        return grid(t0, dt, start, count)

    plant.forcing_grid = counted
    for _ in range(100):
        plant.advance((0.0, 0.0), 5)
        plant.outputs((0.0, 0.0))
    # 100 steps of 10 half steps: the first block starts at 0, each block holds
    # (FORCING_BLOCK - 1) / 10 steps
    assert calls == [FORCING_BLOCK] * math.ceil(100 * 10 / (FORCING_BLOCK - 1))


def _craft_in_waves():
    from foilsim.waves import SeaState

    sea = SeaState(significant_wave_height=1.5, encounter_angle=math.radians(60.0), seed=3)
    return craft_in_sea(sea, perturbation=0.1, internal_step=1e-3, z0=0.01, theta0=0.002)


def test_z_ddot_is_the_time_derivative_of_z_dot():
    """Central difference of z_dot over one 1 ms RK4 step, flaps held, in waves.

    Its truncation error is h^2/6 |d^3 z_dot/dt^3| (1.7e-7 s^2 x at most 26 m/s^5 on this run:
    4e-6 m/s^2) plus the RK4 error (h^4) and the rounding of z_dot (1e-16 m/s / 1e-3 s):
    1e-4 m/s^2 absolute bounds them with a margin of 20, 4e-5 of the largest |z_ddot| (2.6 m/s^2).
    """
    plant = _craft_in_waves()
    u = (0.01, -0.005)
    out = [plant.outputs(u)]
    for _ in range(2000):
        plant.advance(u, 1)
        out.append(plant.outputs(u))
    z_dot = np.array([o.z_dot for o in out])
    z_ddot = np.array([o.z_ddot for o in out])
    assert np.max(np.abs(z_ddot)) > 0.1  # the waves do accelerate the craft
    np.testing.assert_allclose(z_ddot[1:-1], (z_dot[2:] - z_dot[:-2]) / 2e-3, rtol=0, atol=1e-4)


def test_z_ddot_is_the_kernel_value_behind_the_lumped_disturbance():
    """dist_z = z_ddot - f0 - (B00 u0 + B01 u1) with the nominal model of foilsim.plant.

    The kernel computes dist_z from the same z_ddot in this order, so the identity holds to the
    rounding of one subtraction of the size of the largest term (4 ulp of it)."""
    from foilsim.plant import _flap_accelerations, _nominal_terms

    plant = _craft_in_waves()
    u = (0.02, 0.01)
    for _ in range(50):
        plant.advance(u, 5)
        y = plant.outputs(u)
        f0, _, b00, b01, _, _ = _nominal_terms(plant.nominal, _flap_accelerations(plant.nominal),
                                              y.z, y.theta, y.z_dot, y.q)
        bu = b00 * u[0] + b01 * u[1]
        scale = max(abs(y.z_ddot), abs(f0), abs(bu))
        assert y.dist_z == pytest.approx(y.z_ddot - f0 - bu, rel=0, abs=4 * np.spacing(scale))
        assert plant.output_values(u)[8] == y.z_ddot
