"""The HydrofoilPlant FMU carries the plant's C RK4 (foilsim._rk4) and uses it: under fmpy and
in the C host (tests/hosts/c_host.c), each from the FMU's own resources/foilsim/ folder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from foilcosim.nativebuild import plant_kernel_path, selected_layer

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.fmu
MEMBER = f"resources/foilsim/{plant_kernel_path().name}"


@pytest.fixture(scope="module")
def plant_fmu(fmu_dir) -> Path:
    fmu = fmu_dir / "HydrofoilPlant.fmu"
    if not plant_kernel_path().exists():
        pytest.skip("no plant kernel built here (no compiler or FOILSIM_NATIVE_PLANT=0)")
    return fmu


def test_fmu_bundles_the_kernel_byte_for_byte(plant_fmu):
    with zipfile.ZipFile(plant_fmu) as archive:
        assert archive.read(MEMBER) == plant_kernel_path().read_bytes()


_PROBE = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05)
plant, rk4 = sys.modules["foilsim.plant"], sys.modules["foilsim._rk4"]
print(plant.KERNEL is rk4, "resources/foilsim" in rk4.__file__, rk4.__file__)
"""


def test_fmpy_runs_the_fmus_own_kernel(plant_fmu):
    """A fresh process that never imported foilsim: fmpy loads the FMU's copy and the plant
    integrates with its kernel."""
    env = {k: v for k, v in os.environ.items() if k != "FOILSIM_NATIVE_PLANT"}
    proc = subprocess.run([sys.executable, "-c", _PROBE, str(plant_fmu)], capture_output=True,
                          text=True, timeout=120, cwd=HERE, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("True True"), proc.stdout


def test_c_host_loads_the_fmus_own_kernel(plant_fmu, tmp_path):
    """c_host runs the FMU (no PYTHONPATH, no VIRTUAL_ENV); the dynamic loader's log shows the
    kernel loaded from the unzipped FMU's resources."""
    if selected_layer().name != "foilcosim":
        pytest.skip("the FMUs carry pythonfmu's stock binary here")
    import fmpy

    exe = tmp_path / "c_host"
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    subprocess.run([cc, "-O1", "-Wall", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(HERE / "c_host.c"), "-o", str(exe), "-ldl"], check=True)
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(plant_fmu) as archive:
        archive.extractall(folder)
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME",
                        "FOILSIM_NATIVE_PLANT")}
    env["LD_DEBUG"] = "files"
    proc = subprocess.run([str(exe), str(folder), "HydrofoilPlant", "run", "0.005"],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-2000:]
    assert "HydrofoilPlant: run, 0 failed" in proc.stdout
    assert f"calling init: {folder / MEMBER}" in proc.stderr
