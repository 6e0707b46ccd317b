"""One build of the FMUs in every CPython 3.10-3.13 (the stable ABI; docs/model.md section 11).

For each minor version found (pyenv's ``~/.pyenv/versions/3.X.*`` or ``python3.X`` on PATH) a
virtual environment holding only fmpy, numpy and scipy is made once under ``build/pythons/``
(pip, from the package registry). The FMUs are copied out of the project and run there:

- ``fmpy simulate`` of every FMU: the outputs equal those of this run's own Python;
- a C host finds the Python through PATH (3.12) and through ``FOILCOSIM_PYTHON`` (3.13);
- a venv without numpy: fmi2Instantiate fails with the requirement message.

A minor version that is not installed is skipped with the reason; in CI a venv that cannot be
made fails the test.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from foilcosim.fmubuild import ROOT, fmu_scripts, model_identifier

MINORS = ("3.10", "3.11", "3.12", "3.13")
MODELS = [model_identifier(s) for s in fmu_scripts()]
VENVS = ROOT / "build" / "pythons"
STOP = 0.2  # s: 40 macro steps; every FMU's outputs move in that time (reference, sea, noise)
OUTPUT_RTOL = 1e-12
"""Outputs across Pythons: the per-step arithmetic is IEEE operations in our order and the C
library's sin/cos/exp, identical in every interpreter on one machine; numpy's generators are
stable across its versions. Measured equal bit for bit; the tolerance only allows for a numpy
version whose elementwise loop differs in the last bit."""

pytestmark = pytest.mark.fmu


def interpreter(minor: str) -> Path | None:
    """A CPython ``minor`` (e.g. "3.12") on this machine, or None."""
    root = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    for folder in sorted(root.glob(f"{minor}.*"), reverse=True):
        exe = folder / "bin" / f"python{minor}"
        if exe.exists() and not folder.name.endswith("t"):
            return exe
    found = shutil.which(f"python{minor}")
    return Path(found) if found else None


def make_venv(minor: str, packages: tuple[str, ...], name: str) -> Path:
    """``build/pythons/<name>`` with ``packages`` (made once; ``.complete`` marks it done)."""
    exe = interpreter(minor)
    if exe is None:
        pytest.skip(f"CPython {minor} is not installed here (pyenv or python{minor} on PATH)")
    folder = VENVS / name
    if (folder / ".complete").exists():
        return folder
    shutil.rmtree(folder, ignore_errors=True)
    steps = [[str(exe), "-m", "venv", str(folder)]]
    if packages:
        steps.append([str(folder / "bin" / "python"), "-m", "pip", "install", "-q",
                      "--disable-pip-version-check", *packages])
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        if proc.returncode != 0:
            message = f"cannot make the {name} venv: {' '.join(cmd)}: {proc.stderr[-500:]}"
            if os.environ.get("CI"):
                pytest.fail(message)
            pytest.skip(message)
    (folder / ".complete").write_text(" ".join(packages))
    return folder


@pytest.fixture(scope="module")
def copied_fmus(tmp_path_factory, fmu_dir, layer) -> Path:
    out = tmp_path_factory.mktemp("copied_fmus")
    for model in MODELS:
        shutil.copy2(fmu_dir / f"{model}.fmu", out)
    return out


def simulate(python_bin: Path, fmu: Path, out: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(python_bin / "fmpy"), "simulate", str(fmu), "--stop-time",
                           str(STOP), "--output-file", str(out)], capture_output=True, text=True,
                          timeout=300, cwd=out.parent, env=env)


BOOLEANS = {"True": 1.0, "False": 0.0}


def read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    """fmpy's CSV: a header row, then numbers (Booleans as True/False)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[BOOLEANS[x] if x in BOOLEANS else float(x) for x in r] for r in rows[1:]]


@pytest.fixture(scope="module")
def own_outputs(copied_fmus, tmp_path_factory) -> dict[str, Path]:
    """Every FMU simulated by this run's own fmpy (the build's Python)."""
    folder = tmp_path_factory.mktemp("own")
    out = {}
    for model in MODELS:
        out[model] = folder / f"{model}.csv"
        proc = simulate(Path(sys.executable).parent, copied_fmus / f"{model}.fmu", out[model])
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.mark.parametrize("minor", MINORS)
def test_fmpy_simulate_every_fmu_in_each_python(minor, copied_fmus, own_outputs, tmp_path):
    venv = make_venv(minor, ("fmpy", "numpy", "scipy"), f"venv{minor}")
    for model in MODELS:
        out = tmp_path / f"{model}.csv"
        proc = simulate(venv / "bin", copied_fmus / f"{model}.fmu", out)
        assert proc.returncode == 0, f"{model} in {minor}:\n{proc.stdout}{proc.stderr}"
        names, rows = read_csv(out)
        own_names, own_rows = read_csv(own_outputs[model])
        assert names == own_names and len(rows) == len(own_rows) == round(STOP / 0.005) + 1
        for row, own in zip(rows, own_rows, strict=True):
            assert row == pytest.approx(own, rel=OUTPUT_RTOL, abs=0.0), (model, minor)


def run_c_host(c_host, fmu: Path, folder: Path, env: dict) -> subprocess.CompletedProcess:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    bare = {k: v for k, v in os.environ.items()
            if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "FOILCOSIM_PYTHON")}
    return subprocess.run([str(c_host), str(folder), "HydrofoilPlant", "run", "0.005"],
                          capture_output=True, text=True, timeout=300, env={**bare, **env})


def test_c_host_finds_a_312_venv_through_path(c_host, copied_fmus, tmp_path):
    venv = make_venv("3.12", ("fmpy", "numpy", "scipy"), "venv3.12")
    proc = run_c_host(c_host, copied_fmus / "HydrofoilPlant.fmu", tmp_path / "fmu",
                      {"PATH": f"{venv / 'bin'}:/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "HydrofoilPlant: run, 0 failed" in proc.stdout


def test_c_host_starts_313_named_by_foilcosim_python(c_host, copied_fmus, tmp_path):
    venv = make_venv("3.13", ("fmpy", "numpy", "scipy"), "venv3.13")
    proc = run_c_host(c_host, copied_fmus / "HydrofoilPlant.fmu", tmp_path / "fmu",
                      {"PATH": "/nonexistent", "FOILCOSIM_PYTHON": str(venv / "bin" / "python")})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "HydrofoilPlant: run, 0 failed" in proc.stdout


def test_c_host_with_a_venv_lacking_numpy_names_the_requirements(c_host, copied_fmus, tmp_path):
    venv = make_venv("3.12", (), "bare3.12")
    proc = run_c_host(c_host, copied_fmus / "HydrofoilPlant.fmu", tmp_path / "fmu",
                      {"PATH": "/nonexistent", "FOILCOSIM_PYTHON": str(venv / "bin" / "python")})
    assert proc.returncode == 3 and "fmi2Instantiate returned NULL" in proc.stdout, proc.stdout
    for text in ("numpy>=", "scipy>=", "not installed", "-m pip install"):
        assert text in proc.stdout, (text, proc.stdout)
