"""The built HydrofoilPlant FMU driven through fmpy."""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from fmu_driver import FMICallException, Instance

from foilsim.plant import NOMINAL, linearize

pytestmark = pytest.mark.fmu
STATE = ("z", "theta", "w", "q")
H = 0.1  # macro step of the long wave runs
# The long wave-statistics runs integrate at 10 ms: RK4 with |lambda h| <= 0.1 is accurate to
# ~1e-6 relative, far below the statistical tolerances, and keeps the tests fast.
FAST = {"internal_step": 0.01}


@pytest.fixture
def plant_fmu(fmu_dir):
    return fmu_dir / "HydrofoilPlant.fmu"


def discrete_lqr(h):
    """Discrete LQR for the nominal linear model sampled with ZOH at h (test-only stabilizer)."""
    a, b = linearize(NOMINAL)
    ad, bd, *_ = scipy.signal.cont2discrete((a, b, np.eye(4), np.zeros((4, 2))), h)
    q = np.diag([100.0, 1000.0, 1.0, 1.0])
    r = np.diag([10.0, 10.0])
    p = scipy.linalg.solve_discrete_are(ad, bd, q, r)
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)


def closed_loop(inst, n, names, h=H):
    """n steps with the LQR on the flaps; returns the sampled outputs (n + 1, len(names))."""
    k_gain = discrete_lqr(h)
    rows = []
    for _ in range(n + 1):
        rows.append(inst.get(*names))
        u = -k_gain @ np.array(inst.get(*STATE))
        inst.set(flap_fore=u[0], flap_aft=u[1])
        if len(rows) <= n:
            inst.step(h)
    return np.array(rows, dtype=float).reshape(n + 1, -1)


def test_unstable_heave_growth_in_calm_water(plant_fmu):
    inst = Instance(plant_fmu, parameters={"significant_wave_height": 0.0, "perturbation": 0.0,
                                          "z0": 1e-3})
    try:
        z = np.array([row for row in inst.run(0.005, 1600, "z")])
    finally:
        inst.close()
    t = np.arange(z.size) * 0.005
    window = (t >= 4.0) & (t <= 8.0)  # fast modes (<= -1.22 1/s) have decayed by e^-5 at 4 s
    rate = np.polyfit(t[window], np.log(np.abs(z[window])), 1)[0]
    # e^(-1.22 * 4) = 0.8 % residual of the next mode bends log|z| slightly: 1 % tolerance.
    assert rate == pytest.approx(0.8252, rel=1e-2)


def test_wave_elevation_recovers_hs(plant_fmu):
    inst = Instance(plant_fmu, parameters={"seed": 3, **FAST})
    try:
        eta = closed_loop(inst, 12000, ["wave_elevation"])[:, 0]
    finally:
        inst.close()
    # 1200 s spans ~1800 periods of the 100 fixed-amplitude components; their cross terms in the
    # sample variance average out to < 1 %; the [0.3, 3] rad/s band holds > 99 % of m0.
    assert 4 * np.std(eta) == pytest.approx(1.5, rel=0.05)


@pytest.mark.parametrize("angle_deg", [30, 60, 90, 120, 150])
def test_disturbance_rms_per_encounter_angle(plant_fmu, angle_deg):
    inst = Instance(plant_fmu, parameters={"encounter_angle": math.radians(angle_deg), **FAST})
    try:
        dist = closed_loop(inst, 3000, ["dist_z", "dist_theta"])
    finally:
        inst.close()
    rms_z, rms_m = np.sqrt(np.mean(dist[200:] ** 2, axis=0))
    # docs/model.md section 4: dZ about 1-2 m/s^2 RMS, dM about 0.05-0.1 rad/s^2 RMS, except beam seas
    # where the fore/aft moments nearly cancel (measured ~0.02; bound it below 0.1).
    assert 0.8 < rms_z < 2.2
    if angle_deg == 90:
        assert rms_m < 0.1
    else:
        assert 0.04 < rms_m < 0.12


def test_same_seed_identical_other_seed_different(plant_fmu):
    def run(seed):
        inst = Instance(plant_fmu, parameters={"seed": seed})
        try:
            return closed_loop(inst, 100, ["z", "dist_z", "wave_elevation"], h=0.005)
        finally:
            inst.close()

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_nominal_calm_plant_has_zero_disturbance(plant_fmu):
    inst = Instance(plant_fmu, parameters={"significant_wave_height": 0.0, "perturbation": 0.0,
                                          "z0": 0.05, "theta0": 0.01})
    try:
        dist = closed_loop(inst, 200, ["dist_z", "dist_theta"], h=0.005)
    finally:
        inst.close()
    # Exact cancellation up to rounding of accelerations O(10 m/s^2): 1e-12.
    assert np.max(np.abs(dist)) < 1e-12


def test_state_round_trip_bit_identical(plant_fmu):
    names = ["z", "theta", "dist_z", "wave_elevation"]
    inst = Instance(plant_fmu, parameters={"seed": 2})
    try:
        inst.set(flap_fore=0.01, flap_aft=-0.005)
        inst.step(0.005, 50)
        state = inst.fmu.getFMUstate()
        blob = inst.fmu.serializeFMUstate(state)
        k_saved = inst.k
        reference = inst.run(0.005, 50, *names)
        inst.fmu.setFMUstate(state)
        inst.k = k_saved
        again = inst.run(0.005, 50, *names)
        restored = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(restored)
        inst.k = k_saved
        from_bytes = inst.run(0.005, 50, *names)
        inst.fmu.freeFMUstate(state)
    finally:
        inst.close()
    assert again == reference and from_bytes == reference


def test_state_restores_into_a_fresh_instance(plant_fmu):
    first = Instance(plant_fmu, parameters={"seed": 4})
    second = Instance(plant_fmu, parameters={"seed": 4})
    try:
        first.step(0.005, 40)
        blob = first.fmu.serializeFMUstate(first.fmu.getFMUstate())
        second.fmu.setFMUstate(second.fmu.deSerializeFMUstate(blob))
        second.k = first.k
        second.h = first.h
        assert first.run(0.005, 20, "z", "q") == second.run(0.005, 20, "z", "q")
    finally:
        first.close()
        second.close()


def test_wrong_step_is_an_error_status_with_message(plant_fmu):
    inst = Instance(plant_fmu)
    try:
        with pytest.raises(FMICallException):
            inst.step(0.0015)  # not an integer multiple of the 1 ms internal step
        assert any("integer multiple" in m for m in inst.errors())
    finally:
        inst.close()


def test_step_not_starting_where_last_ended(plant_fmu):
    inst = Instance(plant_fmu)
    try:
        inst.step(0.005)
        with pytest.raises(FMICallException):
            inst.fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.005)
        assert any("last step ended" in m and "0.005" in m for m in inst.errors())
        with pytest.raises(FMICallException):  # the instance stays failed
            inst.step(0.005)
    finally:
        inst.close()


def test_bad_parameter_is_reported_with_name_and_range(plant_fmu):
    # our native layer (components/native): fmi2Error at exitInitializationMode; pythonfmu's
    # stock binary (fallback): OK there, and the first doStep is refused
    try:
        inst = Instance(plant_fmu, parameters={"significant_wave_height": -1.0})
    except FMICallException as err:
        assert err.function == "fmi2ExitInitializationMode" and err.status == 3
        errors = [text for status, text in err.messages if status >= 3]
    else:
        try:
            errors = inst.errors()
            with pytest.raises(FMICallException):
                inst.step(0.005)
        finally:
            inst.close()
    assert any("significant_wave_height" in m and "[0, 15]" in m for m in errors)


def test_nan_input_is_rejected(plant_fmu):
    inst = Instance(plant_fmu)
    try:
        inst.set(flap_fore=float("nan"))
        with pytest.raises(FMICallException):
            inst.step(0.005)
        assert any("flap_fore" in m and "not finite" in m for m in inst.errors())
    finally:
        inst.close()


def test_divergence_stops_with_clear_error(plant_fmu):
    inst = Instance(plant_fmu, parameters={"significant_wave_height": 0.0, "z0": 0.5})
    try:
        with pytest.raises(FMICallException):
            inst.step(0.01, 2000)
        assert any("beyond" in m or "left the water" in m for m in inst.errors())
    finally:
        inst.close()
