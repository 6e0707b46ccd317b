"""``foilcosim deploy``: point FMUs at one Python, the loader's place (c).

The FMU's loader (components/native/loader/findpython.h) looks for Python in the process, then
``$FOILCOSIM_PYTHON``, then the hint ``resources/foilcosim-python.txt``, then ``python3`` on
PATH. This module writes (or removes) that hint inside ``.fmu`` archives, after checking that the
named Python is one the loader accepts: CPython >= :data:`foilcosim.fmumeta.MIN_PYTHON`, the
standard GIL build, with a shared libpython. Its packages are checked by the FMU itself at
fmi2Instantiate against ``resources/requirements.txt`` (components/native/requirements.c), which
names what is missing and the pip command. Nothing else ever writes the hint: an FMU built here
carries none.
"""

from __future__ import annotations

import json
import os
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

from foilcosim.fmumeta import MIN_PYTHON

HINT = "resources/foilcosim-python.txt"

_PROBE = r"""
import json, os, sys, sysconfig
v = sysconfig.get_config_var
libs = [os.path.join(v('LIBDIR') or '', n) for n in (v('INSTSONAME'), v('LDLIBRARY'))
        if n and '.so' in n]
print(json.dumps({'version': list(sys.version_info[:2]), 'gil_disabled': bool(v('Py_GIL_DISABLED')),
                  'libpython': next((p for p in libs if os.path.exists(p)), None),
                  'executable': sys.executable}))
"""


class DeployError(ValueError):
    """The named Python cannot run the FMU (the message says why and what to do)."""


@dataclass(frozen=True)
class PythonFacts:
    executable: str
    version: tuple[int, int]
    gil_disabled: bool
    libpython: str | None


def probe(python: Path) -> PythonFacts:
    """Ask ``python`` for its version, build and libpython, as the loader does."""
    try:
        proc = subprocess.run([str(python), "-c", _PROBE], capture_output=True,
                              text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DeployError(f"cannot run {python}: {exc}") from None
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        raise DeployError(f"{python} is not a usable CPython ({last})")
    facts = json.loads(proc.stdout.strip().splitlines()[-1])
    return PythonFacts(facts["executable"], tuple(facts["version"]), facts["gil_disabled"],
                       facts["libpython"])


def check(python: Path) -> PythonFacts:
    """The facts of ``python``, or :class:`DeployError` saying why the loader would refuse it."""
    facts = probe(python)
    oldest = ".".join(map(str, MIN_PYTHON))
    where = f"{python} (Python {facts.version[0]}.{facts.version[1]})"
    if facts.version < MIN_PYTHON:
        raise DeployError(f"{where}: the FMUs need CPython {oldest} or newer")
    if facts.gil_disabled:
        raise DeployError(f"{where} is a free-threaded build; the FMUs need the "
                          "standard GIL build")
    if facts.libpython is None:
        raise DeployError(f"{where} has no shared libpython (a static build): use a "
                          "Python built with --enable-shared (Debian/Ubuntu: apt-get install "
                          f"libpython{facts.version[0]}.{facts.version[1]})")
    return facts


def _rewrite(fmu: Path, hint: str | None) -> None:
    """``fmu`` with the hint member set to ``hint`` (None: removed), other members unchanged."""
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename != HINT:
                dst.writestr(info, src.read(info.filename))
        if hint is not None:
            dst.writestr(zipfile.ZipInfo(HINT, date_time=src.infolist()[0].date_time),
                         hint + "\n", compress_type=zipfile.ZIP_DEFLATED)
    os.replace(partial, fmu)


def deploy(fmu: Path, python: Path | None) -> str:
    """Write ``python`` (absolute) as the hint of ``fmu`` after :func:`check`; None removes the
    hint. Returns one line saying what was done."""
    if python is None:
        _rewrite(fmu, None)
        return f"{fmu}: hint removed"
    path = Path(os.path.abspath(python))
    facts = check(path)
    _rewrite(fmu, str(path))
    return (f"{fmu}: {HINT} = {path} (Python {facts.version[0]}.{facts.version[1]}, "
            f"{facts.libpython})")
