"""FMU side: bad calls refused with a message naming what is wrong; no hang, no crash.

Two layers: the Python slave classes in-process (the fmu_base guards, independent of the C
binary), and the built FMUs through fmpy in a subprocess (``fmi_probe.py``), so that a host crash
shows up as a return code instead of killing pytest.

About the C binary: fmu_base raises ValueError for an unknown value reference, a wrong type or a
bad state. A C layer that maps Python exceptions to fmi2Error returns Error; pythonfmu 0.7.0's
stock binary returns fmi2Fatal and frees the Python slave (``cleanPyObject``), after which any
further call crashes the host. FMI 2.0 forbids calls after fmi2Fatal; the tests that make them
anyway are expected to fail (xfail) under the stock binary.
"""

from __future__ import annotations

import importlib
import json
import math

import pytest
from conftest import run_probe

from foilcosim.fmubuild import fmu_scripts, model_identifier

SLAVES = [(s.stem, model_identifier(s)) for s in fmu_scripts()]
SAMPLED = ("DisturbanceObserver", "TsmcController", "FotsmcController", "AfontsmcController")
UNKNOWN_VR = 9999


def make(module, cls, init=True, **params):
    slave = getattr(importlib.import_module(module), cls)(instance_name="x")
    slave.setup_experiment(0.0)
    for name, value in params.items():
        setattr(slave, name, value)
    if init:
        slave.exit_initialization_mode()
    return slave


def errors(slave):
    return [m.msg for m in slave.log_queue if m.status >= 3]


# ------------------------------------------------------------------------------------------
# in-process: the fmu_base guards
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("module, cls", SLAVES)
@pytest.mark.parametrize("call", ["get_real", "get_integer", "get_boolean", "get_string"])
def test_unknown_reference_raises_naming_it_and_fails_the_instance(module, cls, call):
    slave = make(module, cls)
    with pytest.raises(ValueError, match=rf"{cls}: .*unknown value reference {UNKNOWN_VR}"):
        getattr(slave, call)([UNKNOWN_VR])
    assert slave.do_step(0.0, 0.005) is False  # refused until reset
    assert "failed earlier" in errors(slave)[-1] and str(UNKNOWN_VR) in errors(slave)[-1]


@pytest.mark.parametrize("module, cls", SLAVES)
def test_set_with_one_bad_reference_writes_nothing(module, cls):
    slave = make(module, cls)
    real_vr = next(vr for vr, v in slave.vars.items() if type(v).__name__ == "_UnitReal")
    before = slave.get_real([real_vr])
    with pytest.raises(ValueError, match=f"unknown value reference {UNKNOWN_VR}"):
        slave.set_real([real_vr, UNKNOWN_VR], [0.123, 1.0])
    assert slave.get_real([real_vr]) == before


@pytest.mark.parametrize("module, cls", SLAVES)
def test_wrong_type_names_the_variable_and_its_type(module, cls):
    slave = make(module, cls)
    vr, var = next((vr, v) for vr, v in slave.vars.items() if type(v).__name__ == "_UnitReal")
    with pytest.raises(ValueError, match=rf"value reference {vr} is '{var.name}', a Real, not a "
                                         r"Integer"):
        slave.set_integer([vr], [1])


@pytest.mark.parametrize("module, cls", SLAVES)
def test_do_step_before_exit_initialization_is_refused_with_a_message(module, cls):
    slave = make(module, cls, init=False)
    assert slave.do_step(0.0, 0.005) is False
    assert "before exitInitializationMode" in errors(slave)[-1]


@pytest.mark.parametrize("module, cls", SLAVES)
@pytest.mark.parametrize("time", [math.nan, math.inf])
def test_non_finite_current_time_is_refused(module, cls, time):
    slave = make(module, cls)
    assert slave.do_step(time, 0.005) is False
    assert "not finite" in errors(slave)[-1]


def test_plant_step_longer_than_the_bound_is_refused_at_once():
    from fmu_base import MAX_SUBSTEPS

    slave = make("hydrofoil_plant", "HydrofoilPlant")
    assert slave.do_step(0.0, 1e6) is False  # 1e9 RK4 steps before the bound
    assert f"at most {MAX_SUBSTEPS} per doStep" in errors(slave)[-1]
    fresh = make("hydrofoil_plant", "HydrofoilPlant")  # the bound itself is allowed
    assert fresh.do_step(0.0, 0.1) is True


@pytest.mark.parametrize("module, cls", [s for s in SLAVES if s[1] in SAMPLED])
def test_sample_period_fixed_by_the_first_step_bounds_the_samples(module, cls):
    slave = make(module, cls)
    assert slave.do_step(0.0, 1e-12) is True
    assert slave.do_step(1e-12, 0.005) is False  # 5e9 samples without the bound: a hang
    assert "at most 100000 per doStep" in errors(slave)[-1]


@pytest.mark.parametrize("module, cls", SLAVES)
def test_every_parameter_has_a_declared_range(module, cls):
    slave = make(module, cls, init=False)
    open_ = [v.name for v in slave.VARIABLES if v.causality == "parameter"
             and v.fmi_type != "Boolean" and (v.low is None or v.high is None)]
    assert open_ == []


@pytest.mark.parametrize("cls", ["TsmcController", "FotsmcController", "AfontsmcController"])
def test_huge_gain_refused_at_initialization(cls):
    module = next(m for m, c in SLAVES if c == cls)
    slave = make(module, cls, k1_z=1e300)  # unbounded, cmd_fore = 9e293
    assert "k1_z = 1e+300 is outside the allowed range" in errors(slave)[-1]
    assert slave.do_step(0.0, 0.005) is False


def test_state_of_another_fmu_is_refused_and_nothing_is_applied():
    plant = make("hydrofoil_plant", "HydrofoilPlant")
    for k in range(3):
        plant.do_step(k * 0.001, 0.001)
    before = json.dumps(plant._get_fmu_state())
    actuator = make("flap_actuator", "FlapActuator")
    with pytest.raises(ValueError, match="belongs to FMU 'FlapActuator', not 'HydrofoilPlant'"):
        plant._set_fmu_state(actuator._get_fmu_state())
    after = plant._get_fmu_state()
    after["run"]["error"] = None
    assert json.dumps(after) == before  # nothing applied


def test_state_rejected_by_the_core_is_rolled_back_whole():
    plant = make("hydrofoil_plant", "HydrofoilPlant")
    plant.do_step(0.0, 0.001)
    good = plant._get_fmu_state()
    plant.do_step(0.001, 0.001)
    before = json.dumps(plant._get_fmu_state())
    bad = json.loads(json.dumps(good))
    bad["vars"]["z"] = 0.5  # applied first in the old code ...
    bad["core"] = {"garbage": True}  # ... before the core refused its part
    with pytest.raises(ValueError, match="rejected by the model .*nothing applied"):
        plant._set_fmu_state(bad)
    after = plant._get_fmu_state()
    after["run"]["error"] = None
    assert json.dumps(after) == before
    plant._set_fmu_state(good)  # a valid state restores a failed instance
    assert plant.do_step(0.001, 0.001) is True


@pytest.mark.parametrize("blob, reason", [
    (b"\x00\xffgarbage", "not a serialized foilcosim state"),
    (b"[1, 2, 3]", "not a foilcosim state of format"),
])
def test_garbage_state_bytes_give_a_reason(blob, reason):
    from fmu_base import FoilSlave

    with pytest.raises(ValueError, match=reason):
        FoilSlave._fmu_state_from_bytes(blob)


def test_failure_survives_setup_experiment():
    slave = make("height_reference", "HeightReference")
    assert slave.do_step(math.nan, 0.005) is False
    slave.setup_experiment(0.0)
    assert slave.do_step(0.0, 0.005) is False and "failed earlier" in errors(slave)[-1]


# ------------------------------------------------------------------------------------------
# built FMUs through fmpy, in a subprocess
# ------------------------------------------------------------------------------------------
@pytest.mark.fmu
@pytest.mark.parametrize("name", ["FlapActuator", "HydrofoilPlant"])
def test_unknown_reference_status_names_the_reference(fmu_dir, name):
    r = run_probe([["init"], ["setReal", [UNKNOWN_VR], [1.0]]], fmu_dir / f"{name}.fmu")
    assert r.returncode == 0, r.stderr
    assert r.lines[1]["status"] in (3, 4)  # Error (native C layer) or Fatal (stock binary)
    # the native C layer checks the reference before Python ("Name: fmi2SetReal: unknown value
    # reference N ..."), the Python base otherwise ("Name [setReal]: setReal: unknown ...")
    text = r.messages(1)
    assert name in text and f"unknown value reference {UNKNOWN_VR}" in text, text


@pytest.mark.fmu
@pytest.mark.parametrize("name", ["FlapActuator", "HydrofoilPlant"])
def test_issue_case_1_sequence_does_not_crash_the_host(fmu_dir, name):
    """setReal, getReal on an unknown reference, then setInteger([0]), then doStep (case 1)."""
    calls = [["init"], ["setReal", [UNKNOWN_VR], [1.0]], ["getReal", [UNKNOWN_VR]],
             ["setInteger", [0], [1]], ["doStep", 0.0, 0.005]]
    r = run_probe(calls, fmu_dir / f"{name}.fmu", after_fatal=True)
    if r.lines and len(r.lines) > 1 and r.lines[1]["status"] == 4:
        pytest.xfail("pythonfmu's stock binary frees the slave after fmi2Fatal (cleanPyObject); "
                     "the next call crashes the host: fixed in the C layer, not in Python")
    assert r.returncode == 0, r.stderr
    assert r.statuses()[1:4] == [3, 3, 3]
    # refused: by the native layer's FMI phase check (after an fmi2Error only reset or a state
    # restore continue) or by the Python base ("failed earlier")
    text = r.messages(4)
    assert r.lines[4]["status"] in (2, 3)
    assert "failed earlier" in text or "not allowed in phase 'error" in text, text


@pytest.mark.fmu
@pytest.mark.parametrize("calls, expected", [
    ([["init"], ["doStep", 0.0, 1e6]], "at most 100000 per doStep"),  # was 1e9 RK4 steps
    ([["init"], ["doStep", "NaN", 0.005]], "is not finite"),  # was OK
    ([["setup"], ["doStep", 0.0, 0.005]], "before exitInitializationMode"),  # AttributeError
])
def test_plant_bad_steps_refused_quickly(fmu_dir, calls, expected):
    calls = [[c[0], *(float(a) for a in c[1:])] for c in calls]
    r = run_probe(calls, fmu_dir / "HydrofoilPlant.fmu", timeout=60)
    assert r.returncode == 0, r.stderr
    text = r.messages(len(r.lines) - 1)
    if calls[0][0] == "setup" and r.lines[-1]["status"] == 3:  # native layer: FMI call order
        assert "fmi2DoStep is not allowed" in text, text
        return
    assert r.lines[-1]["status"] == 2 and expected in text, text


@pytest.mark.fmu
@pytest.mark.parametrize("name", SAMPLED)
def test_tiny_first_step_then_normal_step_does_not_hang(fmu_dir, name):
    r = run_probe([["init"], ["doStep", 0.0, 1e-12], ["doStep", 1e-12, 0.005]],
                  fmu_dir / f"{name}.fmu", timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.statuses() == [0, 0, 2] and "at most 100000 per doStep" in r.messages(2)


@pytest.mark.fmu
@pytest.mark.parametrize("name", sorted({c for _, c in SLAVES}))
def test_nan_time_refused_on_every_fmu(fmu_dir, name):
    r = run_probe([["init"], ["doStep", math.nan, 0.005]], fmu_dir / f"{name}.fmu")
    assert r.returncode == 0, r.stderr
    assert r.statuses() == [0, 2] and "not finite" in r.messages(1)


@pytest.mark.fmu
def test_huge_gain_refused_by_the_built_fmu(fmu_dir):
    r = run_probe([["setup"], ["enter"], ["set", "k1_z", 1e300], ["exit"],
                   ["doStep", 0.0, 0.005]], fmu_dir / "AfontsmcController.fmu")
    assert r.returncode == 0, r.stderr
    text = "\n".join(r.messages(i) for i in range(len(r.lines)))
    assert "k1_z = 1e+300 is outside the allowed range [1e-06, 1000]" in text
    assert r.lines[-1]["status"] >= 2  # the step is refused (Error with the native C layer)


@pytest.mark.fmu
def test_state_of_another_fmu_refused_by_the_built_fmu(fmu_dir):
    calls = [{"fmu": 0, "call": ["init"]}, {"fmu": 1, "call": ["init"]},
             {"fmu": 1, "call": ["getState", "a"]}, {"fmu": 0, "call": ["setState", "1:a"]}]
    r = run_probe(calls, fmu_dir / "HydrofoilPlant.fmu", fmu_dir / "FlapActuator.fmu")
    assert r.returncode == 0, r.stderr
    assert r.lines[3]["status"] in (3, 4)
    assert "belongs to FMU 'FlapActuator', not 'HydrofoilPlant'" in r.messages(3)


@pytest.mark.fmu
def test_garbage_state_bytes_refused_by_the_built_fmu(fmu_dir):
    r = run_probe([["init"], ["deserialize", "hex:00ff6761726261676565", "s"]],
                  fmu_dir / "FlapActuator.fmu")
    assert r.returncode == 0, r.stderr
    assert r.lines[1]["status"] in (3, 4)
    if r.lines[1]["status"] == 4 and "foilcosim" not in r.messages(1):
        pytest.xfail("the stock binary releases the slave before reading the exception: its "
                     "fatal message says 'unknown error' (the C layer passes the reason on)")
    text = r.messages(1)  # the native layer's header check or the Python base's
    assert "not a serialized foilcosim state" in text or "not a serialized state" in text, text
