"""The built MotionSensor FMU (fmpy): noisy outputs equal the core, FMU state with the generator."""

import math

import pytest
from fmu_driver import Instance

from foilsim.sensor import CHANNELS
from foilsim.sensor import MotionSensor as CoreSensor
from foilsim.sensor import SensorParameters

pytestmark = pytest.mark.fmu
H = 0.005
NOISY = {
    "noise_z": 0.01, "noise_theta": 1e-3, "noise_z_dot": 0.02, "noise_theta_dot": 2e-3,
    "bias_z": 0.003, "quant_z": 0.01, "quant_theta_dot": 1e-4, "period_z": 0.05,
    "period_theta": 0.01, "delay_z": 1, "delay_z_dot": 3, "seed": 12345,
}
OUT = [f"{c}_meas" for c in CHANNELS]


def inputs(k):
    return {"z": 0.02 * math.sin(0.3 * k), "theta": 0.001 * k, "z_dot": -0.01 * math.cos(k),
            "theta_dot": 0.003}


def test_noisy_fmu_equals_the_core_bit_for_bit(fmu_dir):
    inst = Instance(fmu_dir / "MotionSensor.fmu", parameters=NOISY)
    core = CoreSensor(SensorParameters.from_flat(NOISY), H)
    try:
        for k in range(120):
            u = inputs(k)
            inst.set(**u)
            inst.step(H)
            assert tuple(inst.get(*OUT)) == core.step(tuple(u[c] for c in CHANNELS))
    finally:
        inst.close()



def test_acc_z_channel_of_the_fmu_equals_the_core_and_leaves_the_others_unchanged(fmu_dir):
    acc = {"enable_acc_z": True, "period_acc_z": 0.01, "delay_acc_z": 1, "quant_acc_z": 1e-3}
    on = Instance(fmu_dir / "MotionSensor.fmu", parameters={**NOISY, **acc})
    off = Instance(fmu_dir / "MotionSensor.fmu", parameters=NOISY)
    core = CoreSensor(SensorParameters.from_flat({**NOISY, **acc}), H)
    try:
        for k in range(120):
            u = inputs(k)
            a = 0.4 * math.sin(0.07 * k)
            for inst in (on, off):
                inst.set(**u, z_ddot=a)
                inst.step(H)
            want = core.step(tuple(u[c] for c in CHANNELS))
            assert tuple(on.get(*OUT)) == tuple(off.get(*OUT)) == want
            assert on.get("acc_z_meas") == core.step_acc_z(a)
            assert off.get("acc_z_meas") == 0.0
    finally:
        on.close()
        off.close()

def test_serialized_fmu_state_restores_the_noise_stream(fmu_dir):
    inst = Instance(fmu_dir / "MotionSensor.fmu", parameters=NOISY)
    try:
        for k in range(23):
            inst.set(**inputs(k))
            inst.step(H)
        blob = inst.fmu.serializeFMUstate(inst.fmu.getFMUstate())
        k0 = inst.k

        def continuation():
            rows = []
            for k in range(k0, k0 + 40):
                inst.set(**inputs(k))
                inst.step(H)
                rows.append(inst.get(*OUT))
            return rows

        reference = continuation()
        inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob))
        inst.k = k0
        assert continuation() == reference
    finally:
        inst.close()


def test_bad_sampling_period_is_an_error_status_naming_the_parameter(fmu_dir):
    from fmu_driver import FMICallException

    inst = Instance(fmu_dir / "MotionSensor.fmu", parameters={"period_theta": 0.007})
    try:
        with pytest.raises(FMICallException):
            inst.step(H)
        assert any("period_theta = 0.007" in m for m in inst.errors())
    finally:
        inst.close()
