"""HydrofoilPlant and the shared FMU base driven in-process (no FMI binary)."""

import math

import numpy as np
import pytest
from hydrofoil_plant import HydrofoilPlant
from slave_factory import initialized, state_round_trip


def make(**params):
    return initialized(HydrofoilPlant, "plant", **params)


def error_messages(slave):
    return [m.msg for m in slave.log_queue if int(m.status) >= 3]


def test_model_description_has_units_and_structure():
    root = HydrofoilPlant(instance_name="x").to_xml()
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    assert {"m", "rad", "m/s", "rad/s", "m/s2", "rad/s2", "s"} <= units
    variables = root.find("ModelVariables")
    by_name = {sv.get("name"): sv for sv in variables}
    assert by_name["theta"].find("Real").get("displayUnit") == "deg"
    assert by_name["encounter_angle"].find("Real").get("unit") == "rad"
    assert by_name["seed"].get("variability") == "fixed"
    assert by_name["seed"].find("Integer") is not None
    outputs = [i + 1 for i, sv in enumerate(variables) if sv.get("causality") == "output"]
    structure = root.find("ModelStructure")
    listed = [int(u.get("index")) for u in structure.find("Outputs")]
    initial = [int(u.get("index")) for u in structure.find("InitialUnknowns")]
    assert listed == outputs == initial
    # The plant integrates its inputs: no direct feedthrough.
    assert all(u.get("dependencies") == "" for u in structure.find("Outputs"))
    children = [c.tag for c in root]
    assert children.index("UnitDefinitions") == children.index("CoSimulation") + 1


def test_in_process_step_and_outputs():
    slave = make(significant_wave_height=0.0, perturbation=0.0, z0=0.01)
    assert slave.z == 0.01
    for k in range(600):
        assert slave.do_step(k * 0.005, 0.005)
    assert slave.z > 0.02  # the heave mode diverges (+0.825 1/s) once the fast modes died out
    assert abs(slave.dist_z) < 1e-12  # nominal, calm: no lumped disturbance


def test_guard_and_errors_in_process():
    slave = make()
    assert not slave.do_step(0.0, 0.0025)  # 2.5 internal steps
    assert "integer multiple" in error_messages(slave)[-1]
    slave = make(encounter_angle=7.0)
    assert any("encounter_angle" in m and "[0, 6.28319]" in m for m in error_messages(slave))
    assert not slave.do_step(0.0, 0.005)


def test_exception_in_core_never_escapes():
    slave = make()
    slave.core = None  # sabotage: the core call raises AttributeError inside do_step
    assert slave.do_step(0.0, 0.005) is False
    assert "internal error AttributeError" in error_messages(slave)[-1]


def test_fmu_state_is_json_and_bit_exact():
    slave = make(seed=9)
    slave.flap_fore = 0.02
    ref, again, _ = state_round_trip(slave, lambda s, k: None,
                                     lambda s: (s.z, s.theta, s.dist_theta), 20, 40)
    assert again == ref
    assert math.isfinite(ref[-1][0])


@pytest.mark.parametrize("name", ["flap_fore", "flap_aft"])
def test_out_of_range_input(name):
    slave = make()
    setattr(slave, name, 2.0)  # beyond +-90 deg
    assert not slave.do_step(0.0, 0.005)
    assert name in error_messages(slave)[-1] and "outside the allowed range" in error_messages(
        slave
    )[-1]


def test_wave_frequencies_are_in_rad_per_second():
    root = HydrofoilPlant(instance_name="x").to_xml()
    by_name = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    for name in ("omega_min", "omega_max"):
        assert by_name[name].find("Real").get("unit") == "rad/s"


def test_moment_scale_multiplies_the_pitch_disturbance_only():
    # the parameter reaches the plant's wave forcing: dM x 10 (bit for bit), dZ unchanged; the
    # forcing itself is tested in tests/unit/test_waves.py
    base, scaled = make(perturbation=0.0), make(perturbation=0.0, moment_scale=10.0)
    f0 = base.core.forcing(np.array([0.3, 1.7]))
    f1 = scaled.core.forcing(np.array([0.3, 1.7]))
    assert list(f1[0]) == list(f0[0])
    assert list(f1[1]) == [10.0 * v for v in f0[1]]
    for k in range(40):
        assert base.do_step(k * 0.005, 0.005) and scaled.do_step(k * 0.005, 0.005)
    assert scaled.dist_theta != base.dist_theta


def test_z_ddot_output_is_the_core_value_in_m_per_s2():
    root = HydrofoilPlant(instance_name="x").to_xml()
    sv = {s.get("name"): s for s in root.find("ModelVariables")}["z_ddot"]
    assert sv.get("causality") == "output" and sv.find("Real").get("unit") == "m/s2"
    slave = make(significant_wave_height=1.5, perturbation=0.1, seed=2)
    for k in range(40):
        slave.flap_fore, slave.flap_aft = 0.01, -0.01
        assert slave.do_step(k * 0.005, 0.005)
        assert slave.z_ddot == slave.core.outputs((0.01, -0.01)).z_ddot
    assert slave.z_ddot != 0.0
