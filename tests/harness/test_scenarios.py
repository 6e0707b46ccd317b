"""Named scenarios (foilcosim.scenarios): contents, sources, errors, and their use in the system."""

import math

import pytest
from motion_sensor import MotionSensor as SensorSlave

from foilcosim.scenarios import (
    SCENARIOS,
    loop_options,
    scenario_names,
    scenario_parameters,
)
from foilcosim.system import closed_loop
from foilsim.closed_loop import LoopOptions
from foilsim.sensor import SensorParameters


def test_the_two_scenarios_paper_first():
    assert scenario_names() == ("paper", "physical")
    assert scenario_parameters("paper") == {}  # the paper is the FMUs' defaults


def test_unknown_scenario_names_the_allowed_ones():
    with pytest.raises(ValueError, match=r"scenario 'real' is unknown: choose one of paper, "
                                         r"physical"):
        scenario_parameters("real")


def test_every_physical_value_has_a_source_and_is_inside_the_fmu_range():
    sensor_vars = {v.name: v for v in SensorSlave.VARIABLES}
    physical = SCENARIOS["physical"]
    assert set(physical.settings) == {"actuator", "sensor"}
    for comp, settings in physical.settings.items():
        for name, setting in settings.items():
            assert setting.source.strip(), (comp, name)
            assert "docs/scenarios.md" in setting.source
            if comp == "sensor":
                sensor_vars[name].check(setting.value, "MotionSensor")  # raises if outside
    # a servo slower than ideal, and a sensor that is not exact
    act = physical.parameters()["actuator"]
    assert act["rate_limit"] > 0 and act["time_constant"] > 0
    assert not SensorParameters.from_flat(physical.parameters()["sensor"]).ideal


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
    assert (opt.controller, opt.stop_time) == ("tsmc", 3.0)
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
    # paper: exact states; the acc_z channel is off in every scenario (its noise and bias keep
    # their data-sheet defaults, unused while enable_acc_z is false)
    assert paper["enable_acc_z"] == ("Boolean", False)
    assert sensor["enable_acc_z"] == ("Boolean", False)
    assert all(v == 0 for name, (_, v) in paper.items() if not name.endswith("_acc_z"))
    with pytest.raises(ValueError, match=r"choose one of paper, physical"):
        closed_loop("afontsmc", fmu_dir, scenario="nope")
