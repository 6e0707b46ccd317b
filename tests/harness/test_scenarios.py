"""Named scenarios (foilcosim.scenarios): contents, sources, errors, and their use in the system."""

import math

import pytest
from afontsmc_controller import AfontsmcController as AfontsmcSlave
from flap_actuator import FlapActuator as ActuatorSlave
from lqr_controller import LqrController as LqrSlave
from motion_sensor import MotionSensor as SensorSlave
from state_estimator import StateEstimator as EstimatorSlave

from foilcosim.scenarios import (
    SCENARIOS,
    loop_options,
    scenario_names,
    scenario_parameters,
)
from foilcosim.system import closed_loop
from foilsim.closed_loop import LoopOptions
from foilsim.sensor import SensorParameters

PHYSICAL = ("physical", "physical-unfiltered", "physical-accel")
SLAVES = {"sensor": (SensorSlave,), "estimator": (EstimatorSlave,), "actuator": (ActuatorSlave,),
          "controller": (AfontsmcSlave, LqrSlave)}  # a controller setting: the laws declaring it


def test_the_scenarios_paper_first():
    assert scenario_names() == ("paper", *PHYSICAL)
    assert scenario_parameters("paper") == {}  # the paper is the FMUs' defaults


def test_unknown_scenario_names_the_allowed_ones():
    with pytest.raises(ValueError, match=r"scenario 'real' is unknown: choose one of paper, "
                                         r"physical, physical-unfiltered, physical-accel"):
        scenario_parameters("real")


@pytest.mark.parametrize("name", PHYSICAL)
def test_every_physical_value_has_a_source_and_is_inside_the_fmu_range(name):
    scenario = SCENARIOS[name]
    expected = {"actuator", "sensor", "controller"} | (
        set() if name == "physical-unfiltered" else {"estimator"})
    assert set(scenario.settings) == expected
    for comp, settings in scenario.settings.items():
        declaring = [{v.name: v for v in slave.VARIABLES} for slave in SLAVES[comp]]
        for pname, setting in settings.items():
            assert ("docs/" in setting.source or "= sensor." in setting.source
                    or "= actuator." in setting.source), (comp, pname)
            found = [variables[pname] for variables in declaring if pname in variables]
            assert found, (comp, pname)
            for var in found:
                var.check(setting.value, comp)  # raises if outside
    # a servo slower than ideal, and a sensor that is not exact
    act = scenario.parameters()["actuator"]
    assert act["rate_limit"] > 0 and act["time_constant"] > 0
    ctrl = scenario.parameters()["controller"]  # the LQR design is told that servo
    assert (ctrl["servo_time_constant"], ctrl["servo_rate_limit"]) == (
        act["time_constant"], act["rate_limit"])
    assert not SensorParameters.from_flat(scenario.parameters()["sensor"]).ideal


@pytest.mark.parametrize("name", ["physical", "physical-accel"])
def test_the_estimator_is_told_the_sensors_noise_and_schedule(name):
    p = scenario_parameters(name)
    sensor = SensorParameters.from_flat(p["sensor"]).flat()
    est = p["estimator"]
    shared = [n for n in est if n in sensor]
    assert len(shared) == 18  # four channels x (noise, quant, period, delay), acc noise, period
    assert all(est[n] == sensor[n] for n in shared)
    assert est["enabled"] is True
    assert est.get("use_acc_z", False) == sensor["enable_acc_z"] == (name == "physical-accel")


def test_scenario_parameters_returns_a_fresh_copy():
    a = scenario_parameters("physical")
    a["sensor"]["noise_z"] = 99.0
    assert scenario_parameters("physical")["sensor"]["noise_z"] != 99.0


def test_loop_options_apply_the_scenario_to_the_in_process_loop():
    base = LoopOptions(controller="tsmc", stop_time=3.0)
    assert loop_options("paper", base) == base
    opt = loop_options("physical", base)
    p = scenario_parameters("physical")
    assert opt.rate_limit == p["actuator"]["rate_limit"]
    assert opt.time_constant == p["actuator"]["time_constant"]
    assert opt.sensor == SensorParameters.from_flat(p["sensor"])
    assert opt.estimator.enabled and opt.estimator.noise_z == p["sensor"]["noise_z"]
    assert opt.common.zone_rule == "terminal"
    assert (opt.controller, opt.stop_time) == ("tsmc", 3.0)
    assert not loop_options("physical-unfiltered", base).estimator.enabled
    assert math.isclose(math.degrees(opt.rate_limit), 30.0, rel_tol=1e-12)


@pytest.mark.fmu
def test_closed_loop_takes_the_scenario_and_parameters_win_over_it(fmu_dir):
    system = closed_loop("afontsmc", fmu_dir, scenario="physical",
                         parameters={"sensor": {"noise_z": 0.02}})
    sensor = system.parameter_sets["sensor"].values
    assert sensor["noise_z"] == ("Real", 0.02)
    assert sensor["period_z"] == ("Real", scenario_parameters("physical")["sensor"]["period_z"])
    assert sensor["delay_z"] == ("Integer", 1)
    paper = closed_loop("afontsmc", fmu_dir).parameter_sets["sensor"].values
    # paper: exact states; the acc_z channel is on only in 'physical-accel' (its noise and
    # bias keep their data-sheet defaults, unused while enable_acc_z is false)
    assert paper["enable_acc_z"] == ("Boolean", False)
    assert sensor["enable_acc_z"] == ("Boolean", False)
    accel = closed_loop("afontsmc", fmu_dir, scenario="physical-accel").parameter_sets
    assert accel["sensor"].values["enable_acc_z"] == ("Boolean", True)
    assert accel["estimator"].values["use_acc_z"] == ("Boolean", True)
    assert all(v == 0 for name, (_, v) in paper.items() if not name.endswith("_acc_z"))
    with pytest.raises(ValueError, match=r"choose one of paper, physical, "):
        closed_loop("afontsmc", fmu_dir, scenario="nope")
