"""ecos (ecospy 0.7.x) runs our SSP archives and the archives around C FMUs, and agrees with us.

What ecos does, measured here: it applies only the parameter sets of the name it is given, steps
libcosim's way (Jacobi, no feedthrough refresh: our 'jacobi-plain' ordering), and reads an output
when asked, i.e. after the inputs of the next step were set: a direct-feedthrough output (the flap
actuator's, the C gain's) then already shows the next exchange. So, bit for bit:

    ecos[k] == ours_jacobi_plain[k]      every output that does not depend on an input directly
    ecos[k] == ours_jacobi_plain[k + 1]  direct-feedthrough outputs

Our archives carry one set name (``initialValues``) and FMU start values equal to the archive's
values, so ecos with the set, and ecos with no set (start values only), run the same scenario.

ecos needs Debian's ``libtbb12`` (``.ci/run`` installs it) and the executable bit on its bundled
binaries (:func:`foilcosim.engines.prepare_ecos` sets it). Without ecospy or libtbb12 the module
is skipped outside CI and fails in CI.

The ecos CLI test (:func:`test_ecos_cli_runs_every_archive`) loads our Python FMUs from a C host:
with pythonfmu's stock binary it needs ``LD_PRELOAD`` of the build's libpython and ``PYTHONPATH``
to this environment (computed with sysconfig here). With our loader in the FMUs the test runs
without the preload, FOILCOSIM_PYTHON naming this run's python, and requires exit status 0; see
:func:`_needs_preload`.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from cfmu_archives import demo_archive, run, types_archive
from cfmu_models import build_all
from fmpy import read_model_description

from foilcosim.engines import prepare_ecos, run_ecos
from foilcosim.master import MasterOptions, simulate
from foilcosim.sspfiles import read_ssp
from foilcosim.system import CONTROLLERS, PARAMETER_SET_NAME, pack_all

pytestmark = pytest.mark.fmu

try:
    prepare_ecos()
    import ecospy  # noqa: F401  (loads libecosc.so, which needs libtbb12)
except (ImportError, OSError) as e:
    if os.environ.get("CI"):
        raise
    pytest.skip(f"ecos not available ({e}); pip install ecospy and apt-get install libtbb12",
                allow_module_level=True)

SIGNALS = ("plant.z", "plant.theta", "plant.z_dot", "plant.theta_dot", "observer.dhat_z",
           "observer.dhat_theta", "controller.cmd_fore", "controller.cmd_aft",
           "actuator.flap_fore", "actuator.flap_aft", "actuator.excess_fore")
FEEDTHROUGH = ("actuator.flap_fore", "actuator.flap_aft", "actuator.excess_fore")
STOP = 2.0


@pytest.fixture(scope="module", autouse=True)
def _ecos_temp_dir(tmp_path_factory):
    """ecos extracts each archive into ``ecos_ssp_*`` under the temp directory and leaves it
    there: point TMPDIR (read by ecos in-process and by its CLI) at this module's temp folder."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TMPDIR", str(tmp_path_factory.mktemp("ecos_tmp")))
        yield


@pytest.fixture(scope="module")
def archives(fmu_dir, tmp_path_factory):
    return pack_all(fmu_dir, tmp_path_factory.mktemp("ssp"))


def assert_ecos_equals_jacobi_plain(theirs, ours, signals, feedthrough):
    for name in signals:
        if name in feedthrough:
            np.testing.assert_array_equal(theirs[name][:-1], ours[name][1:], err_msg=name)
        else:
            np.testing.assert_array_equal(theirs[name], ours[name], err_msg=name)


def test_archives_carry_one_set_name_and_one_binding_per_component(archives):
    for archive in archives:
        system = read_ssp(archive)
        assert system.set_names == [PARAMETER_SET_NAME], archive
        assert all(len(b) == 1 for b in system.bindings.values())
        assert set(system.bindings) == set(system.component_names)


def test_fmu_start_values_equal_the_archive_values(archives, tmp_path):
    """Hosts that ignore the bindings run the archive's scenario."""
    for archive in archives:
        system = read_ssp(archive)
        with zipfile.ZipFile(archive) as zf:
            for comp in system.components:
                fmu = tmp_path / Path(comp.source).name
                fmu.write_bytes(zf.read(comp.source))
                starts = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables}
                for pname, (vtype, value) in system.parameter_sets[comp.name].values.items():
                    start = starts[pname]
                    if vtype == "Real":
                        assert float(start) == value, (archive.name, comp.name, pname)
                    elif vtype == "Integer":
                        assert int(start) == value, (archive.name, comp.name, pname)
                    elif vtype == "Boolean":
                        assert (str(start).lower() in ("true", "1")) == value, (comp.name, pname)
                    else:
                        assert start == value, (comp.name, pname)


@pytest.mark.parametrize("index", range(len(CONTROLLERS)))
def test_ecos_python_api_equals_our_master_in_jacobi_plain(archives, index):
    archive = archives[index]
    theirs = run_ecos(archive, STOP, SIGNALS)  # step(1) n times: no time accumulation
    assert theirs["final_time"] == pytest.approx(STOP, abs=1e-9)  # ecos adds h up
    ours = simulate(read_ssp(archive), None, MasterOptions(ordering="jacobi-plain"),
                    stop_time=STOP)
    assert_ecos_equals_jacobi_plain(theirs, ours, SIGNALS, FEEDTHROUGH)


def test_ecos_without_a_set_name_runs_the_same_scenario(archives):
    """No set applied: ecos runs the FMU start values, which are the archive's values."""
    archive = archives[0]
    with_set = run_ecos(archive, 0.5, SIGNALS)
    without = run_ecos(archive, 0.5, SIGNALS, parameter_set=None)
    for name in SIGNALS:
        np.testing.assert_array_equal(with_set[name], without[name], err_msg=name)


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory):
    return build_all(tmp_path_factory.mktemp("cfmus"))


def test_ecos_runs_the_c_fmu_archives(c_fmus, tmp_path):
    """Inline ParameterValues and a LinearTransformation: ecos applies both."""
    archive = demo_archive(tmp_path, c_fmus, step=0.125)
    theirs = run_ecos(archive, 2.0, ("integrator.x", "gain.y"))
    ours = run(read_ssp(archive), "jacobi-plain", 2.0)
    assert_ecos_equals_jacobi_plain(theirs, ours, ("integrator.x", "gain.y"), ("gain.y",))
    # no mapping tables, no unit conversion: ecos applies neither (measured)
    archive = types_archive(tmp_path, c_fmus, "lin.ssp", mappings=False, unit_conversion=False)
    signals = ("counter.n", "counter.y", "integ.x", "integ.m_seen", "integ.b_seen", "gain.y")
    theirs = run_ecos(archive, 1.0, signals)
    ours = run(read_ssp(archive, parameter_set="initialValues"), "jacobi-plain", 1.0)
    assert_ecos_equals_jacobi_plain(theirs, ours, signals, ("gain.y",))


# ---------------------------------------------------------------------------------------------
# ecos CLI (a C++ host)


def _ecos_cli() -> Path:
    exe = prepare_ecos() / "ecos"
    if not exe.is_file():
        pytest.fail(f"ecospy ships no CLI at {exe}")
    return exe


def _needs_preload(fmu_dir: Path) -> bool:
    """True when the FMUs carry pythonfmu's stock binary: no loader of ours, which comes with
    the FMI layer ``binaries/linux64/foilcosim-fmi2.abi3.so``. With ours no preload is given
    (FOILCOSIM_PYTHON names the python to start) and the host must exit 0."""
    from foilcosim.nativebuild import LAYER_NAME

    with zipfile.ZipFile(fmu_dir / "HydrofoilPlant.fmu") as zf:
        return f"binaries/linux64/{LAYER_NAME}" not in zf.namelist()


def _python_env() -> dict[str, str]:
    """PYTHONPATH to this environment, and LD_PRELOAD of this build's libpython (sysconfig)."""
    env = dict(os.environ)
    paths = sysconfig.get_paths()
    env["PYTHONPATH"] = os.pathsep.join([paths["purelib"], paths["platlib"]])
    libdir = Path(sysconfig.get_config_var("LIBDIR"))
    names = [sysconfig.get_config_var(k) for k in ("LDLIBRARY", "INSTSONAME")]
    candidates = [libdir / n for n in names if n and ".so" in n]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    if multiarch:
        candidates += [libdir / multiarch / n for n in names if n and ".so" in n]
    lib = next((c for c in candidates if c.is_file()), None)
    if lib is None:
        message = (f"no shared libpython of this Python ({[str(c) for c in candidates]}); a C "
                   "host needs it (Debian: apt-get install libpython3-dev)")
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    env["LD_PRELOAD"] = str(lib)
    return env


def _read_ecos_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    header = [h.split("[")[0].replace("::", ".") for h in rows[0]]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, j] for j, name in enumerate(header)}


@pytest.mark.parametrize("index", range(len(CONTROLLERS)))
def test_ecos_cli_runs_every_archive(archives, fmu_dir, tmp_path, index):
    archive, stop = archives[index], 0.5
    env = os.environ.copy()
    preload = _needs_preload(fmu_dir)
    if preload:  # stock pythonfmu binary: the C host must preload libpython (docs: README)
        env = _python_env()
    else:  # our loader: told which python to start (its venv holds the packages)
        env["FOILCOSIM_PYTHON"] = sys.executable
    proc = subprocess.run(
        [str(_ecos_cli()), "simulate", "--path", str(archive), "--stepSize", "0.005",
         # ecos adds h up in floating point: --stopTime 0.5 stops at 0.495 (measured), so
         # the stop is given half a step late (README: known limits)
         "--stopTime", str(stop + 0.0025), "--parameterSet", PARAMETER_SET_NAME, "--noParallel"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    result = tmp_path / f"{archive.stem}.csv"
    assert result.is_file(), f"rc {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    if preload:
        # pythonfmu 0.7.0's library destructor may abort the host at exit (rc 134) after the
        # CSV is complete (README, docs/decisions.md); the native layer must exit 0
        assert proc.returncode in (0, 134, -6), proc.stderr[-2000:]
    else:
        assert proc.returncode == 0, proc.stderr[-2000:]
    theirs = _read_ecos_csv(result)
    n = round(stop / 0.005)
    assert len(theirs["time"]) == n + 1
    ours = simulate(read_ssp(archive), None, MasterOptions(ordering="jacobi-plain"),
                    stop_time=stop)
    for name in SIGNALS:  # ecos writes %f: 6 decimals, so agreement to half the last digit
        if name in FEEDTHROUGH:
            got, expected = theirs[name][:-1], ours[name][1:]
        else:
            got, expected = theirs[name], ours[name]
        np.testing.assert_allclose(got, expected, rtol=0, atol=5.000001e-7, err_msg=name)


def test_ecos_cli_runs_the_c_fmu_demo_without_preload(c_fmus, tmp_path):
    """A C host needs no Python for C FMUs: the demo archive (inline values) as a user runs it."""
    archive = demo_archive(tmp_path, c_fmus, step=0.125)
    proc = subprocess.run(
        [str(_ecos_cli()), "simulate", "--path", str(archive), "--stepSize", "0.125",
         "--stopTime", "2.0625", "--parameterSet", "initialValues", "--noParallel"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    theirs = _read_ecos_csv(tmp_path / "demo.csv")
    ours = run(read_ssp(archive), "jacobi-plain", 2.0)
    assert len(theirs["time"]) == 17
    np.testing.assert_allclose(theirs["integrator.x"], ours["integrator.x"], rtol=0,
                               atol=5.000001e-7)  # 6 decimals in ecos' CSV
    np.testing.assert_array_equal(theirs["gain.k"], -0.5)  # the inline ParameterValues
