"""fmi2Instantiate checks resources/requirements.txt in the running Python before it imports the
slave (components/native/requirements.c): a missing or too old package is one fmi2Error
message naming it, the Python looked in and the pip command, and no instance.

The hosts are ``fmpy simulate`` in a fresh virtual environment of the build's Python holding
fmpy only (so numpy, a dependency of fmpy, is there and scipy is not), and in this project's
environment (everything installed) with a copied FMU whose requirement was edited.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from foilcosim.fmumeta import REQUIREMENTS
from foilcosim.nativebuild import selected_layer

pytestmark = pytest.mark.fmu
MODEL = "HydrofoilPlant"  # requires numpy and scipy


@pytest.fixture(autouse=True)
def _our_layer():
    if selected_layer().name != "foilcosim":
        pytest.skip("the requirements check is part of our native layer")


@pytest.fixture(scope="module")
def fmpy_only_python(tmp_path_factory) -> Path:
    """The python of a fresh venv of the build's interpreter with `pip install fmpy` only."""
    venv = tmp_path_factory.mktemp("fmpy-only") / "venv"
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    proc = subprocess.run([str(python), "-m", "pip", "install", "-q", "fmpy"],
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.skip(f"pip cannot install fmpy here (offline?): {proc.stderr.strip()[-300:]}")
    return python


def with_requirements(fmu: Path, dest: Path, text: str) -> Path:
    """A copy of ``fmu`` at ``dest`` whose resources/requirements.txt is ``text``."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = text.encode() if info.filename == REQUIREMENTS else src.read(info.filename)
            dst.writestr(info, data)
    return dest


def simulate(python: Path, fmu: Path, cwd: Path) -> subprocess.CompletedProcess:
    code = "import sys; from fmpy.cli import main; sys.argv[0] = 'fmpy'; main()"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(python), "-c", code, "simulate", str(fmu), "--stop-time", "0.01"],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def error_lines(proc) -> list[str]:
    return [line for line in (proc.stdout + proc.stderr).splitlines()
            if "fmi2Instantiate" in line]


def test_a_missing_package_is_named_with_the_pip_command(fmu_dir, fmpy_only_python, tmp_path):
    proc = simulate(fmpy_only_python, fmu_dir / f"{MODEL}.fmu", tmp_path)
    assert proc.returncode != 0
    [line] = error_lines(proc)  # one message
    print(line)
    venv = fmpy_only_python.parents[1]
    assert line.startswith(f"[ERROR] {MODEL}: fmi2Instantiate: ")
    assert "scipy>=1.10 (not installed)" in line
    assert "numpy" not in line  # fmpy depends on numpy: it is there, recent enough
    assert f"Python looked in: {fmpy_only_python} (sys.executable), prefix {venv}" in line
    assert line.endswith(f"Install them with: {fmpy_only_python} -m pip install 'scipy>=1.10'")
    assert "Traceback" not in proc.stdout  # the slave module was never imported


def test_every_unmet_line_is_listed_with_the_version_found(fmu_dir, fmpy_only_python,
                                                          tmp_path):
    numpy = subprocess.run([str(fmpy_only_python), "-c", "import numpy; print(numpy.__version__)"],
                           capture_output=True, text=True, check=True).stdout.strip()
    fmu = with_requirements(fmu_dir / f"{MODEL}.fmu", tmp_path / f"{MODEL}.fmu",
                            "numpy>=999.1\nscipy>=1.10\n")
    [line] = error_lines(simulate(fmpy_only_python, fmu, tmp_path))
    print(line)
    assert (f"(resources/requirements.txt): numpy>=999.1 (version {numpy} found), "
            "scipy>=1.10 (not installed). ") in line
    assert line.endswith(f"-m pip install 'numpy>=999.1' 'scipy>=1.10'")


def bumped(version: str, index: int) -> str:
    """``version``'s release with component ``index`` one higher (later ones dropped)."""
    parts = [int(p) for p in re.match(r"\d+(?:\.\d+)*", version).group(0).split(".")]
    parts += [0] * (index + 1 - len(parts))
    return ".".join(map(str, parts[:index] + [parts[index] + 1]))


def test_versions_compare_by_the_numeric_components_of_the_release(fmu_dir, tmp_path):
    # numpy as installed here, e.g. 2.4.6: ">= 2.4.6", ">= 2.4.6.0" and ">= 2.4" pass (padded
    # with zeros), ">= 2.4.7" and ">= 2.5" fail; scipy stays met
    found = importlib.metadata.version("numpy")
    release = re.match(r"\d+(?:\.\d+)*", found).group(0)
    short = release.rsplit(".", 1)[0]
    cases = {release: True, release + ".0": True, short: True,
             bumped(release, release.count(".")): False, bumped(release, 1): False}
    for minimum, met in cases.items():
        fmu = with_requirements(fmu_dir / f"{MODEL}.fmu", tmp_path / f"{MODEL}.fmu",
                                f"numpy>={minimum}\nscipy>=1.10\n")
        proc = simulate(Path(sys.executable), fmu, tmp_path)
        lines = error_lines(proc)
        if met:
            assert proc.returncode == 0 and not lines, (minimum, proc.stdout, proc.stderr)
        else:
            [line] = lines
            assert f"numpy>={minimum} (version {found} found). " in line, line
            assert line.endswith(f"{sys.executable} -m pip install 'numpy>={minimum}'"), line
