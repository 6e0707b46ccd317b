"""make fmus: mechanical naming, relative destinations, rebuild only what is stale."""

import os
from pathlib import Path

from foilcosim.fmubuild import COMPONENTS, build_fmu, fmu_scripts, is_stale, model_identifier


def test_mechanical_names_and_support_modules_excluded():
    names = {s.name: model_identifier(s) for s in fmu_scripts()}
    assert names["hydrofoil_plant.py"] == "HydrofoilPlant"
    assert names["afontsmc_controller.py"] == "AfontsmcController"
    support = {"fmu_base.py", "fmu_variables.py", "fmu_description.py", "fmu_state.py",
               "controller_slave.py"}
    assert not support & set(names)


def test_relative_destination_and_staleness(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    script = COMPONENTS / "height_reference.py"
    fmu = build_fmu(script, Path("out"))  # relative to the caller, not to components/
    assert fmu == (tmp_path / "out" / "HeightReference.fmu").resolve() and fmu.exists()
    assert not is_stale(script, fmu)
    os.utime(fmu, (0, 0))  # the FMU older than its sources (1970, whatever their age) -> stale
    assert is_stale(script, fmu)
    assert is_stale(script, tmp_path / "missing.fmu")
