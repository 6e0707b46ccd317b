"""The full system through the real FMUs and our master equals the in-process loop, bit for bit.

Both run the same core objects in the same sequence (Gauss-Seidel order reference -> plant ->
sensor -> estimator -> observer -> controller -> actuator, docs/decisions.md), so any difference
would be an adapter bug: a parameter mapped wrongly, a lost digit in a start value, a time
computed differently. With the sensor's and the estimator's defaults (exact pass-through) this is
the paper's loop; with noise, bias, sampling, delay and quantization on, the sensor FMU and the
in-process sensor must draw the same noise and hold and delay the same samples, and the two
estimators give the same estimates.
"""

from pathlib import Path

import numpy as np
import pytest

from foilcosim.master import MasterOptions, simulate
from foilcosim.scenarios import SCENARIOS, loop_options, scenario_parameters
from foilcosim.system import CONTROLLERS, ORDER, closed_loop
from foilsim.closed_loop import LoopOptions, run_closed_loop
from foilsim.sensor import SensorParameters

pytestmark = pytest.mark.fmu
SIGNALS = {
    "plant.z": "z", "plant.theta": "theta", "plant.dist_z": "dist_z",
    "observer.dhat_z": "dhat_z", "observer.dhat_theta": "dhat_theta",
    "controller.cmd_fore": "cmd_fore", "controller.cmd_aft": "cmd_aft",
    "controller.s_z": "s_z", "controller.gain_hat": "gain_hat",
    "actuator.flap_fore": "flap_fore", "actuator.flap_aft": "flap_aft",
    "sensor.z_meas": "z_meas", "sensor.theta_meas": "theta_meas",
    "sensor.z_dot_meas": "z_dot_meas", "sensor.theta_dot_meas": "theta_dot_meas",
    "sensor.acc_z_meas": "acc_z_meas", "estimator.z": "z_est", "estimator.theta": "theta_est",
    "estimator.z_dot": "z_dot_est", "estimator.theta_dot": "theta_dot_est",
}
# Every stage of the sensor on, on every channel (different periods and delays per channel).
NOISY = {
    "noise_z": 0.004, "noise_theta": 2e-4, "noise_z_dot": 0.01, "noise_theta_dot": 1e-3,
    "bias_z": 0.002, "bias_theta": -1e-4, "bias_z_dot": 0.001, "bias_theta_dot": 5e-5,
    "quant_z": 0.001, "quant_theta": 1e-4, "quant_z_dot": 0.0, "quant_theta_dot": 1e-4,
    "period_z": 0.05, "period_theta": 0.01, "period_z_dot": 0.0, "period_theta_dot": 0.01,
    "delay_z": 1, "delay_theta": 2, "delay_z_dot": 0, "delay_theta_dot": 1, "seed": 7,
}


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_fmi_run_equals_in_process_loop(fmu_dir, kind):
    stop = 2.0
    system = closed_loop(kind, fmu_dir)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    record = tuple(n for n in SIGNALS if n.split(".")[1] in ("dist_z", "s_z", "gain_hat"))
    fmi = simulate(system, fmus, MasterOptions(record=record), stop_time=stop)
    ref = run_closed_loop(LoopOptions(controller=kind, stop_time=stop))
    assert np.array_equal(fmi["time"], ref["time"])
    for fmi_name, ref_name in SIGNALS.items():
        np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_fmu_runs_at_a_1ms_macro_step(fmu_dir, kind):
    # docs/model.md section 8: every FMU must also run correctly at a 1 ms macro step (the plant
    # then takes one RK4 step per communication step; the fractional memories sample at 1 ms).
    stop, step = 0.5, 0.001
    system = closed_loop(kind, fmu_dir)
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    fmi = simulate(system, fmus, MasterOptions(step_size=step), stop_time=stop)
    ref = run_closed_loop(LoopOptions(controller=kind, stop_time=stop, step=step))
    assert fmi["time"].size == 501
    for fmi_name, ref_name in SIGNALS.items():
        if fmi_name in fmi:
            np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)


def test_the_sensor_and_the_estimator_sit_between_plant_and_observer():
    assert (ORDER.index("plant") < ORDER.index("sensor") < ORDER.index("estimator")
            < ORDER.index("observer"))


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_fmi_run_equals_in_process_loop_with_a_noisy_sensor(fmu_dir, kind):
    stop = 2.0
    system = closed_loop(kind, fmu_dir, parameters={"sensor": NOISY})
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    record = tuple(n for n in SIGNALS if n.split(".")[1] in ("dist_z", "s_z", "gain_hat"))
    fmi = simulate(system, fmus, MasterOptions(record=record), stop_time=stop)
    ref = run_closed_loop(LoopOptions(controller=kind, stop_time=stop,
                                      sensor=SensorParameters.from_flat(NOISY)))
    # the sensor really acts: the measurement differs from the true state
    assert not np.array_equal(ref["z_meas"][1:], ref["z"][1:])
    for fmi_name, ref_name in SIGNALS.items():
        np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)


@pytest.mark.parametrize("scenario", [s for s in SCENARIOS if s != "paper"])
@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_fmi_run_equals_in_process_loop_in_every_physical_scenario(fmu_dir, kind, scenario):
    # servo lag and rate limit, sensor, estimator (and accelerometer) through both paths
    stop = 1.0
    system = closed_loop(kind, fmu_dir, scenario=scenario)
    assert system.parameter_sets["actuator"].values["rate_limit"][1] == pytest.approx(
        scenario_parameters(scenario)["actuator"]["rate_limit"], rel=0, abs=0)
    # the servo the LQR is told reaches only the controller that declares it
    told = {k: system.parameter_sets["controller"].values.get(k, (None, None))[1]
            for k in ("servo_time_constant", "servo_rate_limit")}
    servo = scenario_parameters(scenario)["actuator"]
    assert told == ({"servo_time_constant": servo["time_constant"],
                     "servo_rate_limit": servo["rate_limit"]} if kind == "lqr"
                    else {"servo_time_constant": None, "servo_rate_limit": None})
    fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
    fmi = simulate(system, fmus, MasterOptions(record=tuple(SIGNALS)), stop_time=stop)
    ref = run_closed_loop(loop_options(scenario, LoopOptions(controller=kind, stop_time=stop)))
    filtered = "estimator" in scenario_parameters(scenario)
    # the estimator acts only where the scenario turns it on
    assert np.array_equal(ref["z_est"], ref["z_meas"]) != filtered
    for fmi_name, ref_name in SIGNALS.items():
        np.testing.assert_array_equal(fmi[fmi_name], ref[ref_name], err_msg=fmi_name)
