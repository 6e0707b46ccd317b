"""Every FMU class driven in-process (no FMI binary): init, steps, JSON state, bad input."""

import importlib
import math

import pytest
from slave_factory import state_round_trip

from foilcosim.fmubuild import fmu_scripts, model_identifier

SLAVES = [(s.stem, model_identifier(s)) for s in fmu_scripts()]


def make(module, cls):
    slave = getattr(importlib.import_module(module), cls)(instance_name="x")
    slave.setup_experiment(0.0)
    slave.exit_initialization_mode()
    return slave


def inputs(slave):
    return [v.name for v in slave.VARIABLES if v.causality == "input" and v.fmi_type == "Real"]


def outputs(slave):
    return [v.name for v in slave.VARIABLES if v.causality == "output"]


def drive(slave, k):
    for i, name in enumerate(inputs(slave)):
        setattr(slave, name, 0.01 * math.sin(0.37 * (i + 1) * k))


@pytest.mark.parametrize("module, cls", SLAVES)
def test_steps_and_json_state_round_trip(module, cls):
    ref, again, _ = state_round_trip(
        make(module, cls), drive, lambda s: [s.live_output(n) for n in outputs(s)], 20, 40)
    assert again == ref


@pytest.mark.parametrize("module, cls", [s for s in SLAVES if s[1] != "HeightReference"])
def test_infinite_input_refused_with_message(module, cls):
    slave = make(module, cls)
    name = inputs(slave)[0]
    setattr(slave, name, math.inf)
    assert slave.do_step(0.0, 0.005) is False
    text = [m.msg for m in slave.log_queue if int(m.status) >= 3][-1]
    assert name in text and cls in text and "allowed range" in text
    assert slave.do_step(0.0, 0.005) is False  # stays failed
