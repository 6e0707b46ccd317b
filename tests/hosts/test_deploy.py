"""``foilcosim deploy`` asks the FMU's own loader (components/native/loader, exported
``foilcosim_check_python``), so its verdict on a Python is the loader's.

For each Python the tests can make (this run's venv and the pyenv CPythons 3.10-3.13: accepted;
a missing path, ``/bin/true``, ``/bin/false``, shell scripts answering the loader's question as
a 3.9, a static or a free-threaded CPython would, a libpython without its python, a real
CPython 3.9 if installed: refused), deploy's verdict equals what fmi2Instantiate does in a C host
(``c_host.c``) with ``FOILCOSIM_PYTHON`` naming that Python, and a refusal's reason is the text
the FMU logs after "cannot be used: ".
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from foilcosim.cli import main
from foilcosim.deploy import CHECK, HINT, DeployError, check, deploy
from foilcosim.fmubuild import COMPONENTS, build_fmu
from foilcosim.nativebuild import LAYER_NAME, stock_layer

MODEL = "FlapActuator"
BARE_ENV = {
    k: v for k, v in os.environ.items()
    if k not in ("LD_PRELOAD", "PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME", "FOILCOSIM_PYTHON")
}
PYENV = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
ANSWER = 'printf "FOILCOSIM\\t%s\\t%s\\t%s\\t%s\\n" {version} {gil} {library} "$0"\n'
"""A fake python's answer to the loader's question (findpython_posix.c, ASK_SCRIPT)."""

pytestmark = pytest.mark.fmu


def pyenv_pythons(minors) -> list[Path]:
    """The newest pyenv CPython of each minor in ``minors`` (the GIL build), where installed."""
    found = []
    for minor in minors:
        folders = sorted(p for p in PYENV.glob(f"{minor}.*") if not p.name.endswith("t"))
        exe = folders[-1] / "bin" / f"python{minor}" if folders else None
        if exe and exe.exists():
            found.append(exe)
    return found


def fake_python(folder: Path, name: str, answer: str) -> Path:
    path = folder / name
    path.write_text("#!/bin/sh\n" + answer)
    path.chmod(0o755)
    return path


@pytest.fixture
def fmu(fmu_dir, layer, tmp_path) -> Path:
    """A copy of one built FMU (deploy rewrites it)."""
    return Path(shutil.copy2(fmu_dir / f"{MODEL}.fmu", tmp_path / f"{MODEL}.fmu"))


def instantiate(c_host, fmu: Path, folder: Path, env: dict) -> subprocess.CompletedProcess:
    """``fmu`` extracted into ``folder`` and run by the C host (scenario "run")."""
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return subprocess.run([str(c_host), str(folder), MODEL, "run", "0.005"], capture_output=True,
                          text=True, timeout=300, env={**BARE_ENV, "PATH": "/nonexistent", **env})


def refused(tmp_path: Path) -> list[Path]:
    fakes = tmp_path / "fakes"
    (fakes / "lib").mkdir(parents=True)
    library = fakes / "lib" / "libpython3.12.so.1.0"
    library.write_bytes(b"")
    pythons = [
        tmp_path / "missing" / "python3", Path("/bin/true"), Path("/bin/false"), fakes,
        fake_python(fakes, "python39", ANSWER.format(
            version="3.9", gil="0", library="/usr/lib/libpython3.9.so.1.0")),
        fake_python(fakes, "python-static", ANSWER.format(version="3.12", gil="0", library="''")),
        fake_python(fakes, "python-nogil", ANSWER.format(
            version="3.13", gil="1", library="/usr/lib/libpython3.13t.so.1.0")),
        fake_python(fakes, "python-fails", "echo 'Fatal Python error: init' >&2; exit 1\n"),
        library,
    ]
    return pythons + pyenv_pythons(["3.9"])


def test_a_refused_python_gives_the_loaders_reason_at_deploy_and_at_instantiation(
        c_host, fmu, tmp_path):
    before = fmu.read_bytes()
    for n, python in enumerate(refused(tmp_path)):
        with pytest.raises(DeployError) as caught:
            deploy(fmu, python)
        message = str(caught.value)
        assert message.startswith(f"{fmu}: {python} cannot be used: "), message
        why = message.split(" cannot be used: ", 1)[1]
        proc = instantiate(c_host, fmu, tmp_path / f"fmu{n}", {"FOILCOSIM_PYTHON": str(python)})
        assert proc.returncode == 3 and "fmi2Instantiate returned NULL" in proc.stdout, proc.stdout
        assert f"FOILCOSIM_PYTHON={python} cannot be used: {why}. Point" in proc.stdout, \
            (why, proc.stdout)
    assert fmu.read_bytes() == before  # no hint written


def test_reasons_name_what_is_wrong(fmu, tmp_path):
    reasons = {python.name: str(pytest.raises(DeployError, check, python, fmu).value)
               for python in refused(tmp_path)}
    assert reasons["python3"].endswith("is not an executable file")
    assert reasons["true"].endswith("did not answer as CPython does ()")
    assert "it is Python 3.9; the FMU needs CPython 3.10 or newer" in reasons["python39"]
    assert "has no shared libpython (a static build)" in reasons["python-static"]
    assert "free-threaded build of Python 3.13" in reasons["python-nogil"]
    assert "Fatal Python error: init" in reasons["python-fails"]
    assert "name the python executable instead" in reasons["libpython3.12.so.1.0"]


def test_an_accepted_python_passes_the_loaders_check_at_instantiation(c_host, fmu, tmp_path):
    """Deploy accepts it; the FMU starts it (and then, in a bare pyenv CPython without numpy,
    stops at the requirements, not at the Python)."""
    pythons = pyenv_pythons(["3.10", "3.11", "3.12", "3.13"])
    assert pythons or not os.environ.get("CI"), "no pyenv CPython 3.10-3.13"
    for n, python in enumerate(pythons):
        facts = check(python, fmu)
        assert facts.version == python.name.removeprefix("python"), facts
        assert Path(facts.libpython).exists() and Path(facts.executable).exists(), facts
        proc = instantiate(c_host, fmu, tmp_path / f"fmu{n}", {"FOILCOSIM_PYTHON": str(python)})
        assert "cannot be used" not in proc.stdout, proc.stdout
        assert proc.returncode == 0 or "not installed" in proc.stdout, proc.stdout


def test_the_hint_deploy_writes_is_found_by_the_fmu(c_host, fmu, tmp_path):
    line = deploy(fmu, Path(sys.executable))
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    assert line.startswith(f"{fmu}: {HINT} = {os.path.abspath(sys.executable)} (Python "
                           f"{version}, "), line
    with zipfile.ZipFile(fmu) as archive:
        assert archive.read(HINT).decode() == os.path.abspath(sys.executable) + "\n"
    proc = instantiate(c_host, fmu, tmp_path / "fmu", {})
    assert proc.returncode == 0 and f"{MODEL}: run, 0 failed" in proc.stdout, proc.stdout
    assert deploy(fmu, None) == f"{fmu}: hint removed"
    with zipfile.ZipFile(fmu) as archive:
        assert HINT not in archive.namelist()


def test_an_fmu_without_our_loader_is_named_with_what_is_missing(fmu, tmp_path):
    stock = build_fmu(COMPONENTS / "flap_actuator.py", tmp_path / "stock", layer=stock_layer("t"))
    with pytest.raises(DeployError, match=f"{stock} has no linux64 loader of foilcosim "
                       rf"\(binaries/linux64/{LAYER_NAME} missing: pythonfmu's stock binary"):
        check(Path(sys.executable), stock)
    # a loader without the check (another build): a plain library in its place
    other = tmp_path / "other.so"
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    subprocess.run([cc, "-shared", "-fPIC", "-x", "c", "-", "-o", str(other)],
                   input="int fmi2GetVersion(void) { return 0; }\n", text=True, check=True)
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(old, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, other.read_bytes() if info.filename ==
                         f"binaries/linux64/{MODEL}.so" else src.read(info.filename))
    with pytest.raises(DeployError, match=f"{old}: its loader binaries/linux64/{MODEL}.so has "
                       f"no {CHECK} .*rebuild the FMU"):
        check(Path(sys.executable), old)


def test_the_command_prints_the_loaders_reason(fmu, tmp_path, capsys):
    assert main(["deploy", str(fmu), "--python", "/bin/true"]) == 2
    assert capsys.readouterr().err == (f"foilcosim deploy: {fmu}: /bin/true cannot be used: "
                                       "/bin/true did not answer as CPython does ()\n")


CHECK_IN_A_FRESH_PROCESS = """
import os, signal, sys, threading
from pathlib import Path
from foilcosim.deploy import check
before = (dict(os.environ), [signal.getsignal(s) for s in signal.valid_signals()],
          threading.active_count(), os.getcwd())
facts = check(Path(sys.argv[1]), Path(sys.argv[2]))
after = (dict(os.environ), [signal.getsignal(s) for s in signal.valid_signals()],
         threading.active_count(), os.getcwd())
maps = Path("/proc/self/maps").read_text()
print(before == after, Path(facts.libpython).name in maps, os.path.basename(sys.argv[2]))
"""


def test_checking_opens_no_libpython_and_changes_nothing_in_the_process(fmu):
    """The loader is loaded and asked in a fresh Python: environment, signal handlers, threads
    and working directory are unchanged, and the checked Python's libpython is not mapped."""
    others = [p for p in pyenv_pythons(["3.10", "3.11", "3.12", "3.13"])
              if p.name != f"python{sys.version_info[0]}.{sys.version_info[1]}"]
    if not others:
        pytest.skip("no CPython 3.10-3.13 of another minor than this one")
    proc = subprocess.run([sys.executable, "-c", CHECK_IN_A_FRESH_PROCESS, str(others[0]),
                           str(fmu)], capture_output=True, text=True, timeout=120)
    assert proc.stdout.split() == ["True", "False", fmu.name], proc.stdout + proc.stderr


def test_the_loader_exports_fmi2_and_its_two_own_functions_only(layer):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) not installed")
    table = subprocess.run([readelf, "-W", "--dyn-syms", str(layer.library)],
                           capture_output=True, text=True, check=True).stdout
    defined = {row.split()[7] for row in table.splitlines()
               if len(row.split()) == 8 and row.split()[4] == "GLOBAL" and row.split()[6] != "UND"}
    assert {n for n in defined if not n.startswith("fmi2")} == {"foilcosim_native_layer", CHECK}
    assert "fmi2Instantiate" in defined and not [n for n in table.split() if n.startswith("Py")]
