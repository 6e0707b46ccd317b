"""Our native layer's direct value access (components/native/fmi2values.c, FoilSlave.native_tables)
behaves as the slave's get_real/set_real: exact bits, live (feedthrough) outputs that follow the
inputs with no doStep, the inputs' range check at doStep, fmi2Reset and FMU state."""

import math
import struct

import pytest
from fmu_driver import FMICallException, Instance

pytestmark = pytest.mark.fmu
H = 0.005
DEG = math.pi / 180.0


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


@pytest.fixture
def actuator(fmu_dir):
    inst = Instance(fmu_dir / "FlapActuator.fmu")
    yield inst
    inst.close()


def test_set_then_get_returns_the_exact_bits(actuator):
    for value in (-0.0, 5e-324, 0.1, -9.999999999999998, 1.0 / 3.0):
        actuator.set(cmd_fore=value)
        assert bits(actuator.get("cmd_fore")) == bits(value)


def test_live_outputs_follow_the_inputs_without_a_step(actuator):
    """Ideal servo (the defaults): flap = sat(cmd) at once, excess = flap - cmd (paper eq 17-18);
    the default limit is 45 deg."""
    actuator.step(H)
    actuator.set(cmd_fore=1.0, cmd_aft=-0.1)  # the fore command beyond the 45 deg limit
    limit = 45 * DEG
    assert actuator.get("flap_fore", "flap_aft") == [limit, -0.1]
    assert actuator.get("excess_fore") == limit - 1.0
    assert actuator.get("saturated_fore")  # Boolean, through get_boolean
    actuator.set(cmd_fore=0.2)
    assert actuator.get("flap_fore", "excess_fore") == [0.2, 0.0]
    actuator.step(H)  # the step holds the last command: same outputs after it
    assert actuator.get("flap_fore", "flap_aft", "excess_fore") == [0.2, -0.1, 0.0]


def test_out_of_range_input_is_refused_at_the_step(actuator):
    actuator.step(H)
    actuator.set(cmd_aft=10.5)  # allowed range [-10, 10]
    with pytest.raises(FMICallException):
        actuator.step(H)
    assert any("cmd_aft" in m and "outside the allowed range" in m for m in actuator.errors())


def test_reset_and_state_keep_direct_access_right(fmu_dir):
    inst = Instance(fmu_dir / "HydrofoilPlant.fmu")  # waves: the outputs move
    try:
        inst.step(H, 3)
        names = [v.name for v in inst.md.modelVariables if v.causality == "output"]
        state = inst.fmu.getFMUstate()
        saved = inst.get(*names)
        inst.step(H, 5)
        assert inst.get(*names) != saved
        inst.fmu.setFMUstate(state)
        assert [bits(v) for v in inst.get(*names)] == [bits(v) for v in saved]
        inst.fmu.freeFMUstate(state)
        inst.fmu.reset()  # a new slave object: the layer's tables follow it
        inst.fmu.setupExperiment(startTime=0.0)
        inst.fmu.enterInitializationMode()
        inst.fmu.exitInitializationMode()
        inst.k = 0
        inst.step(H, 3)
        assert [bits(v) for v in inst.get(*names)] == [bits(v) for v in saved]
    finally:
        inst.close()
