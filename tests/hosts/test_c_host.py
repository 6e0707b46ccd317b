"""Our FMUs in a C host and in the plain fmpy command, with our native layer (components/native).

``c_host.c`` (next to this file) is a minimal FMI 2.0 host using only dlopen/dlsym, compiled
here with ``cc``. It runs with no LD_PRELOAD, no PYTHONPATH, no VIRTUAL_ENV and no PYTHONHOME in
its environment, and with FOILCOSIM_PYTHON naming this test run's python: the FMU's loader
(components/native/loader) starts that interpreter, whose virtual environment holds numpy
(docs/model.md section 11). Every scenario exits 0 only when all of its expectations hold
(return codes and logged messages, see c_host.c); a crash gives a signal.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from foilcosim.fmubuild import COMPONENTS, ROOT, build_fmu, fmu_scripts, model_identifier
from foilcosim.nativebuild import has_layer, stock_layer

HERE = Path(__file__).resolve().parent
MODELS = [model_identifier(s) for s in fmu_scripts()]
EXIT_RUNS = 5  # repeated clean exits per FMU (the closing note measured 20)
SCENARIOS = ("unknown-vr", "early-step", "issue11", "null-arrays", "states")
BARE_ENV = {
    k: v for k, v in os.environ.items()
    if k not in ("LD_PRELOAD", "PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "FOILCOSIM_PYTHON")
}
CLEAN_ENV = {**BARE_ENV, "FOILCOSIM_PYTHON": sys.executable}

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory, fmu_dir, layer) -> dict[str, Path]:
    out = {}
    for model in MODELS:
        fmu = fmu_dir / f"{model}.fmu"
        assert has_layer(fmu, model, layer), f"{fmu.name} does not carry our native layer"
        folder = tmp_path_factory.mktemp(model)
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(folder)
        out[model] = folder
    return out


def run_host(c_host, folder, model, scenario, *extra, env=None):
    step = read_model_description(str(folder / "modelDescription.xml")).defaultExperiment.stepSize
    return subprocess.run([str(c_host), str(folder), model, scenario, str(step), *map(str, extra)],
                          capture_output=True, text=True, env=env or CLEAN_ENV, timeout=120)


def test_binaries_link_no_libpython_and_name_no_build_path(layer):
    """Both files (the loader and the layer) need only libc, carry no RUNPATH and no path of
    this checkout or of the building Python; both stay loaded once loaded (NODELETE)."""
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) not installed")
    build_paths = {str(ROOT), sys.prefix, sys.base_prefix, os.path.expanduser("~")}
    for _, path in layer.files:
        dynamic = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True,
                                 check=True).stdout
        needed = [line.split("[")[1].rstrip("]") for line in dynamic.splitlines()
                  if "(NEEDED)" in line]
        assert not [n for n in needed if "python" in n], (path.name, needed)
        assert "RUNPATH" not in dynamic and "RPATH" not in dynamic, dynamic
        assert "NODELETE" in dynamic, dynamic
        data = path.read_bytes()
        assert not [p for p in build_paths if p.encode() in data], path.name


def test_no_python_at_all_gives_the_places_tried(c_host, unzipped):
    env = {**BARE_ENV, "PATH": "/nonexistent"}
    proc = run_host(c_host, unzipped["FlapActuator"], "FlapActuator", "run", env=env)
    assert proc.returncode == 3 and "fmi2Instantiate returned NULL" in proc.stdout, proc.stdout
    for text in ("no usable Python found", "(a) an interpreter in this process: none",
                 "(b) FOILCOSIM_PYTHON: not set", "foilcosim-python.txt: none",
                 "(d) python3 on PATH: not found (PATH=/nonexistent)", "FOILCOSIM_PYTHON=",
                 "foilcosim deploy"):
        assert text in proc.stdout, (text, proc.stdout)


def test_a_named_python_that_cannot_be_used_is_an_error(c_host, unzipped, tmp_path):
    env = {**BARE_ENV, "FOILCOSIM_PYTHON": str(tmp_path / "python3")}
    proc = run_host(c_host, unzipped["FlapActuator"], "FlapActuator", "run", env=env)
    assert proc.returncode == 3, proc.stdout
    assert f"FOILCOSIM_PYTHON={tmp_path / 'python3'} cannot be used" in proc.stdout
    assert "is not an executable file" in proc.stdout


def test_python_from_path_and_from_the_deploy_hint(c_host, unzipped, tmp_path):
    """(d) python3 on PATH (this run's venv bin/); (c) the hint `foilcosim deploy` writes."""
    folder = unzipped["HeightReference"]
    env = {**BARE_ENV, "PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin"}
    assert (Path(sys.executable).parent / "python3").exists()
    proc = run_host(c_host, folder, "HeightReference", "run", env=env)
    assert proc.returncode == 0, proc.stdout
    hinted = tmp_path / "hinted"
    shutil.copytree(folder, hinted)
    (hinted / "resources" / "foilcosim-python.txt").write_text(sys.executable + "\n")
    proc = run_host(c_host, hinted, "HeightReference", "run", env={**BARE_ENV, "PATH": "/x"})
    assert proc.returncode == 0, proc.stdout


def test_a_libpython_loaded_rtld_local_is_used_and_promoted(c_host, unzipped):
    """(a): the host embeds this run's Python with libpython RTLD_LOCAL; the loader finds it
    loaded and initialized and re-opens it RTLD_GLOBAL, so the layer's symbols resolve."""
    import sysconfig

    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    if not lib.exists():
        pytest.skip(f"no shared libpython at {lib}")
    env = {**BARE_ENV, "PATH": "/nonexistent", "C_HOST_EMBED_LIBPYTHON": str(lib),
           "C_HOST_EMBED_PROGRAM": sys.executable}
    proc = run_host(c_host, unzipped["HeightReference"], "HeightReference", "run", env=env)
    assert "started RTLD_LOCAL" in proc.stdout
    assert proc.returncode == 0, proc.stdout


def test_100_instantiate_free_cycles_and_a_clean_exit(c_host, unzipped):
    proc = run_host(c_host, unzipped["HydrofoilPlant"], "HydrofoilPlant", "cycles", 100)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "HydrofoilPlant: cycles 100, 0 failed" in proc.stdout


@pytest.mark.parametrize("model", MODELS)
def test_runs_and_exits_cleanly_without_preload(c_host, unzipped, model):
    for run in range(EXIT_RUNS):
        proc = run_host(c_host, unzipped[model], model, "run")
        assert proc.returncode == 0, f"run {run}: rc {proc.returncode}\n{proc.stdout}{proc.stderr}"
        assert f"{model}: run, 0 failed" in proc.stdout


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("model", MODELS)
def test_bad_calls_give_fmi2error_not_a_crash(c_host, unzipped, model, scenario):
    proc = run_host(c_host, unzipped[model], model, scenario)
    assert proc.returncode == 0, f"rc {proc.returncode}\n{proc.stdout}{proc.stderr}"


@pytest.mark.parametrize("model", MODELS)
def test_bad_parameter_gives_fmi2error_at_exit_initialization(c_host, unzipped, model):
    md = read_model_description(str(unzipped[model] / "modelDescription.xml"))
    ranged = [v for v in md.modelVariables
              if v.causality == "parameter" and v.type == "Real" and v.min is not None]
    assert ranged, f"{model} has no Real parameter with a min to violate"
    var = ranged[0]
    low = float(var.min)
    bad = low - max(1.0, abs(low))
    proc = run_host(c_host, unzipped[model], model, "bad-param", var.valueReference, bad)
    assert proc.returncode == 0, f"rc {proc.returncode}\n{proc.stdout}{proc.stderr}"
    assert var.name in proc.stdout  # the logged message names the parameter


def _fmpy(*args, **kwargs):
    fmpy_cli = Path(sys.executable).parent / "fmpy"
    return subprocess.run([str(fmpy_cli), *map(str, args)], capture_output=True, text=True,
                          timeout=300, **kwargs)


def test_plain_fmpy_simulate_shows_why_initialization_failed(fmu_dir, layer, tmp_path):
    proc = _fmpy("simulate", fmu_dir / "FlapActuator.fmu", "--stop-time", "0.1",
                 "--start-values", "limit_fore", "-1", "--output-file", tmp_path / "out.csv")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "[ERROR] FlapActuator [exitInitializationMode]: parameter limit_fore = -1.0 is " \
           "outside the allowed range" in proc.stdout
    assert "fmi2ExitInitializationMode failed with status 3 (error)" in proc.stderr


def test_plain_fmpy_simulate_shows_why_a_run_ended_early(fmu_dir, layer, tmp_path):
    inputs = tmp_path / "cmd.csv"
    inputs.write_text("time,cmd_fore,cmd_aft\n0.0,0.1,0.0\n0.1,0.1,0.0\n0.1,50.0,0.0\n"
                      "0.2,50.0,0.0\n")  # a step to 50 rad at t = 0.1 s (range [-10, 10])
    out = tmp_path / "out.csv"
    proc = _fmpy("simulate", fmu_dir / "FlapActuator.fmu", "--stop-time", "0.2",
                 "--input-file", inputs, "--output-file", out)
    # fmpy ends the run at the discarded step (fmi2Terminated is true) and exits 0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "[ERROR] FlapActuator [doStep(t = 0.1, " in proc.stdout, proc.stdout
    assert "cmd_fore = 50.0 is outside the allowed range" in proc.stdout
    rows = out.read_text().splitlines()[1:]
    # the last row is at the end of the last successful step (fmi2LastSuccessfulTime); fmpy's
    # time grid adds steps in floating point, hence the tolerance
    assert float(rows[-1].split(",")[0]) == pytest.approx(0.1, abs=1e-12)


def test_stock_fallback_still_builds_and_runs(tmp_path):
    """`fmubuild --layer pythonfmu` or no compiler: pythonfmu's binary, with its own semantics
    (a bad parameter is reported at the first doStep, which is discarded)."""
    stock = stock_layer("test")
    fmu = build_fmu(COMPONENTS / "flap_actuator.py", tmp_path, layer=stock)
    assert has_layer(fmu, "FlapActuator", stock)
    from fmu_driver import run_fmpy_cli

    proc = run_fmpy_cli(["simulate", fmu, "--stop-time", "0.05", "--output-file",
                         tmp_path / "ok.csv"])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert len((tmp_path / "ok.csv").read_text().splitlines()) == 1 + 11


_PROBE = """
import sys
from fmpy import simulate_fmu
from foilcosim.exitguard import stock_pythonfmu_loaded
simulate_fmu(sys.argv[1], stop_time=0.01)
print("stock loaded:", stock_pythonfmu_loaded())
"""


def test_exit_guard_detects_only_the_stock_binary(fmu_dir, layer, tmp_path):
    """foilcosim.exitguard skips normal exit only where pythonfmu's faulty finalizer is loaded."""
    ours = subprocess.run([sys.executable, "-c", _PROBE, fmu_dir / "FlapActuator.fmu"],
                          capture_output=True, text=True, timeout=120)
    assert ours.returncode == 0 and "stock loaded: False" in ours.stdout, ours.stderr
    stock = build_fmu(COMPONENTS / "flap_actuator.py", tmp_path,
                      layer=stock_layer("test"))
    theirs = subprocess.run([sys.executable, "-c", _PROBE + "import os; os._exit(0)\n", stock],
                            capture_output=True, text=True, timeout=120)
    assert "stock loaded: True" in theirs.stdout, theirs.stdout + theirs.stderr


def test_all_fmus_in_one_c_process(tmp_path, unzipped, layer):
    """Every FMU in one C process (one interpreter, started by the first), 200 steps, exit 0."""
    import fmpy

    exe = tmp_path / "c_multi_host"
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    subprocess.run([cc, "-O1", "-Wall", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(HERE / "c_multi_host.c"), "-o", str(exe), "-ldl"], check=True)
    args = [arg for model in MODELS for arg in (unzipped[model], model)]
    for run in range(3):
        proc = subprocess.run([str(exe), "0.005", *map(str, args)], capture_output=True,
                              text=True, env=CLEAN_ENV, timeout=300)
        assert proc.returncode == 0, f"run {run}: rc {proc.returncode}\n{proc.stdout}"
        assert f"ok: {len(MODELS)} FMUs" in proc.stdout
