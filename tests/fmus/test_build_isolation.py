"""Two builds of an FMU in one process each run their own code (foilcosim.fmubundle).

The case of the defect: a HydrofoilPlant.fmu built from a copy of components/ whose wave
elevation is doubled, loaded in one fmpy process after the repository's HydrofoilPlant.fmu.
Under shared module names the first-loaded build's code would run for both (ratio 1); with one
package per build each reports its own values. A state saved by one build is refused by the
other with a message naming both builds and the model.
"""

import re
import shutil
import zipfile
from pathlib import Path

from importlib.util import MAGIC_NUMBER, source_hash

import pytest
from fmu_driver import FMICallException, Instance

from foilcosim.fmubuild import COMPONENTS, build_fmu, fmu_scripts, model_identifier
from foilcosim.fmubundle import (
    PACKAGE_PREFIX,
    RESOURCES,
    SLAVE_MODULE,
    bare_imports,
    bundle_package,
    bytecode_path,
    top_level_names,
)

pytestmark = pytest.mark.fmu
H = 0.005  # [s] the plant's default communication step
N = 400  # 2 s of interleaved steps
ELEVATION = "self._elevation_at(k), z_ddot"  # foilsim/plant.py, PlantCore.output_values


def _copy_components(dest: Path) -> Path:
    shutil.copytree(COMPONENTS, dest, ignore=shutil.ignore_patterns(
        "__pycache__", "*.egg-info", "native"))
    return dest


@pytest.fixture(scope="module")
def doubled_plant(tmp_path_factory) -> Path:
    """HydrofoilPlant.fmu built, by the same builder, from a copy of components/ whose core
    (foilsim/plant.py) reports twice the wave elevation."""
    root = tmp_path_factory.mktemp("doubled")
    components = _copy_components(root / "components")
    plant = components / "foilsim" / "plant.py"
    text = plant.read_text()
    assert text.count(ELEVATION) == 1, "the wave elevation output moved: update this test"
    plant.write_text(text.replace(ELEVATION, "2.0 * " + ELEVATION))
    return build_fmu(components / "hydrofoil_plant.py", root / "fmus")


def _build_id(fmu: Path) -> str:
    return bundle_package(fmu)[len(PACKAGE_PREFIX):]


@pytest.mark.parametrize("first", ["main", "doubled"])
def test_two_builds_in_one_process_each_run_their_own_code(fmu_dir, doubled_plant, first):
    """Main's plant and the doubled one (either loaded first), stepped alternately.

    Exact: 2.0 * x is exactly rounded (a power of two) and both builds see the same sea, so
    the doubled build's elevation is twice main's to the last bit; mixed builds give 1."""
    if first == "main":
        main = Instance(fmu_dir / "HydrofoilPlant.fmu", name="main")
        doubled = Instance(doubled_plant, name="doubled")
    else:
        doubled = Instance(doubled_plant, name="doubled")
        main = Instance(fmu_dir / "HydrofoilPlant.fmu", name="main")
    try:
        elevations = []
        for _ in range(N):
            main.step(H)
            doubled.step(H)
            elevations.append((main.get("wave_elevation"), doubled.get("wave_elevation")))
    finally:
        doubled.close()
        main.close()
    peak_main = max(abs(a) for a, _ in elevations)
    peak_doubled = max(abs(b) for _, b in elevations)
    assert peak_main > 0.01  # a real sea, not zeros
    assert peak_doubled == 2.0 * peak_main
    assert all(b == 2.0 * a for a, b in elevations)


@pytest.mark.parametrize("how", ["serialized", "in memory"])
def test_a_state_of_another_build_is_refused_naming_both(fmu_dir, doubled_plant, how):
    main = Instance(fmu_dir / "HydrofoilPlant.fmu", name="main")
    doubled = Instance(doubled_plant, name="doubled")
    try:
        main.step(H, 3)
        doubled.step(H, 3)
        state = main.fmu.getFMUstate()
        with pytest.raises(FMICallException):
            if how == "serialized":
                doubled.fmu.deSerializeFMUstate(main.fmu.serializeFMUstate(state))
            else:
                doubled.fmu.setFMUstate(state)
        main.fmu.freeFMUstate(state)
        text = "\n".join(doubled.errors())
        assert f"FMU state saved by build '{_build_id(fmu_dir / 'HydrofoilPlant.fmu')}'" in text
        assert f"this FMU is build '{_build_id(doubled_plant)}'" in text
        assert "HydrofoilPlant" in text
        own = doubled.fmu.getFMUstate()  # the same build's state still restores
        doubled.fmu.setFMUstate(doubled.fmu.deSerializeFMUstate(
            doubled.fmu.serializeFMUstate(own)))
        doubled.fmu.freeFMUstate(own)
    finally:
        doubled.close()
        main.close()


@pytest.mark.parametrize("script", fmu_scripts(), ids=lambda s: s.stem)
def test_every_fmu_bundles_its_code_in_one_package_with_no_bare_import(fmu_dir, script):
    model = model_identifier(script)
    fmu = fmu_dir / f"{model}.fmu"
    package = bundle_package(fmu)
    assert re.fullmatch(rf"{PACKAGE_PREFIX}{model}_[0-9a-f]{{12}}", package or ""), package
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        assert archive.read(SLAVE_MODULE).decode() == f"{package}.{script.stem}"
        inside = [n[len(RESOURCES) + len(package) + 1:] for n in names
                  if n.startswith(f"{RESOURCES}{package}/")]
        outside = {n for n in names if n.startswith(RESOURCES)} - {
            f"{RESOURCES}{package}/{n}" for n in inside}
        assert outside == {SLAVE_MODULE, "resources/requirements.txt",
                           f"resources/{package}.{script.stem}.py"}  # the stock binary's file
        bundled = top_level_names(inside)
        assert {"foilsim", "fmu_base", "fmu_variables", "fmu_description", "fmu_state",
                "controller_slave", "pythonfmu", script.stem} <= bundled
        assert any(re.fullmatch(r"foilsim/_kernel.*\.so", n) for n in inside)
        for name in names:
            if name.startswith(RESOURCES) and name.endswith(".py"):
                assert bare_imports(archive.read(name), bundled) == [], name
        for path in (p for p in inside if p.endswith(".py")):  # checked hash-based bytecode
            pyc = archive.read(f"{RESOURCES}{package}/{bytecode_path(path)}")
            source = archive.read(f"{RESOURCES}{package}/{path}")
            assert pyc[:16] == MAGIC_NUMBER + b"\x03\0\0\0" + source_hash(source), path


def test_the_same_sources_give_the_same_package(fmu_dir, doubled_plant, tmp_path):
    """A second build of the repository's plant gets the name of fmus/'s; the doubled copy
    another (its hash covers foilsim/plant.py)."""
    again = build_fmu(COMPONENTS / "hydrofoil_plant.py", tmp_path)
    assert bundle_package(again) == bundle_package(fmu_dir / "HydrofoilPlant.fmu")
    assert bundle_package(doubled_plant) != bundle_package(again)
    assert _build_id(doubled_plant).startswith("HydrofoilPlant_")
