"""The HydrofoilPlant FMU carries the core's C kernel (foilsim._kernel: the plant's RK4 and the
wave sums) and uses it: under fmpy and in the C host (tests/hosts/c_host.c), each from the FMU's
own resources/<package>/foilsim/ folder (foilcosim.fmubundle)."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from foilcosim.fmubundle import bundle_package
from foilcosim.nativebuild import plant_kernel_path

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def plant_fmu(fmu_dir) -> Path:
    assert plant_kernel_path().exists(), "make venv builds the kernel"
    return fmu_dir / "HydrofoilPlant.fmu"


def _member(fmu: Path) -> str:
    return f"resources/{bundle_package(fmu)}/foilsim/{plant_kernel_path().name}"


def test_fmu_bundles_the_kernel_byte_for_byte(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as archive:
        assert archive.read(_member(plant_fmu)) == plant_kernel_path().read_bytes()


_PROBE = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05)
core = sys.argv[2] + ".foilsim"
plant, kernel = sys.modules[core + ".plant"], sys.modules[core + "._kernel"]
print(plant.KERNEL is kernel, "foilsim" not in sys.modules,
      "resources/" + core.replace(".", "/") in kernel.__file__, kernel.__file__)
"""


def test_fmpy_runs_the_fmus_own_kernel(plant_fmu):
    """A fresh process that never imported foilsim: fmpy loads the FMU's copy and the plant
    integrates with its kernel."""
    proc = subprocess.run([sys.executable, "-c", _PROBE, str(plant_fmu), bundle_package(plant_fmu)],
                          capture_output=True, text=True, timeout=120, cwd=HERE)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("True True True"), proc.stdout


def test_c_host_loads_the_fmus_own_kernel(plant_fmu, c_host, tmp_path):
    """c_host runs the FMU (no PYTHONPATH, no VIRTUAL_ENV); the dynamic loader's log shows the
    kernel loaded from the unzipped FMU's resources."""
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(plant_fmu) as archive:
        archive.extractall(folder)
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    env.update(LD_DEBUG="files", FOILCOSIM_PYTHON=sys.executable)
    proc = subprocess.run([str(c_host), str(folder), "HydrofoilPlant", "run", "0.005"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    assert "HydrofoilPlant: run, 0 failed" in proc.stdout
    assert f"calling init: {folder / _member(plant_fmu)}" in proc.stderr
