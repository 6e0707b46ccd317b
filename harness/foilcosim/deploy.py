"""``foilcosim deploy``: point FMUs at one Python, the loader's place (c).

The FMU's loader (components/native/loader/findpython.h) looks for Python in the process, then
``$FOILCOSIM_PYTHON``, then the hint ``resources/foilcosim-python.txt``, then ``python3`` on
PATH. This module writes (or removes) that hint inside ``.fmu`` archives, after asking the FMU's
own loader whether it would use the named Python: :func:`check` loads the archive's
``binaries/linux64/<modelIdentifier>.so`` with ctypes and calls its ``foilcosim_check_python``,
the check fmi2Instantiate applies to a Python named by ``$FOILCOSIM_PYTHON`` or the hint
(CPython >= 3.10, the standard GIL build, a shared libpython; it runs that python once, opens
no libpython and starts nothing). A refusal is the loader's own reason. Loading the loader has
no side effect: it has no constructor and links only libc; it stays mapped (``-z nodelete``),
once per distinct loader. The packages are checked by the FMU itself at fmi2Instantiate against
``resources/requirements.txt`` (components/native/requirements.c), which names what is missing
and the pip command. Nothing else ever writes the hint: an FMU built here carries none.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from foilcosim.fmumeta import model_identifier_in
from foilcosim.nativebuild import LAYER_NAME

HINT = "resources/foilcosim-python.txt"
CHECK = "foilcosim_check_python"
"""The loader's export: (path, answer, answer_size, why, why_size) -> 0 or -1 (findpython.h,
findpython_check_named)."""
WHY_BYTES = 1500
"""The reason's buffer, as large as the search's own (findpython.c, start_named), so that a
long reason is cut where fmi2Instantiate's message cuts it."""
ANSWER_BYTES = 2 * 4096 + 64
"""Version, library and executable (each path at most FP_PATH_BYTES = 4096)."""

_loaders: dict[str, ctypes.CDLL] = {}  # sha256 of a loader's bytes -> that loader, loaded


class DeployError(ValueError):
    """The named Python cannot run the FMU, or the FMU has no loader of ours (the message says
    why and what to do)."""


@dataclass(frozen=True)
class PythonFacts:
    """What the FMU's loader found out about a Python it accepts."""

    version: str  # "3.12"
    libpython: str  # the shared library it would open
    executable: str  # the python's sys.executable


def _loader_member(fmu: Path) -> tuple[str, bytes]:
    """(member name, bytes) of ``fmu``'s linux64 loader, or DeployError naming what is
    missing."""
    if not sys.platform.startswith("linux"):
        raise DeployError(f"{fmu}: deploy asks the FMU's linux64 loader, which cannot be loaded "
                          f"on {sys.platform}")
    with zipfile.ZipFile(fmu) as archive:
        member = f"binaries/linux64/{model_identifier_in(archive)}.so"
        names = set(archive.namelist())
        missing = [m for m in (member, f"binaries/linux64/{LAYER_NAME}") if m not in names]
        if missing:
            raise DeployError(
                f"{fmu} has no linux64 loader of foilcosim ({' and '.join(missing)} missing: "
                "pythonfmu's stock binary, for one, reads no hint): build it with foilcosim "
                "(`make fmus`)")
        return member, archive.read(member)


def _check_function(fmu: Path):
    """``fmu``'s loader's :data:`CHECK`, loaded RTLD_LOCAL (once per distinct loader)."""
    member, data = _loader_member(fmu)
    digest = hashlib.sha256(data).hexdigest()
    if digest not in _loaders:
        with tempfile.TemporaryDirectory(prefix="foilcosim-deploy-") as tmp:
            path = Path(tmp) / Path(member).name
            path.write_bytes(data)
            try:
                _loaders[digest] = ctypes.CDLL(str(path), mode=os.RTLD_LOCAL)
            except OSError as exc:
                raise DeployError(f"{fmu}: its loader {member} cannot be loaded: {exc}") from None
    try:
        function = getattr(_loaders[digest], CHECK)
    except AttributeError:
        raise DeployError(f"{fmu}: its loader {member} has no {CHECK} (a build of the loader "
                          "without deploy's check): rebuild the FMU (`make fmus`)") from None
    function.argtypes = (ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p,
                         ctypes.c_size_t)
    function.restype = ctypes.c_int
    return function


def check(python: Path, fmu: Path) -> PythonFacts:
    """What ``fmu``'s loader learns of ``python`` when it is named by ``$FOILCOSIM_PYTHON`` or
    the hint, or :class:`DeployError` with the loader's reason for refusing it."""
    function = _check_function(fmu)
    answer = ctypes.create_string_buffer(ANSWER_BYTES)
    why = ctypes.create_string_buffer(WHY_BYTES)
    if function(os.fsencode(python), answer, len(answer), why, len(why)) != 0:
        raise DeployError(f"{fmu}: {python} cannot be used: {os.fsdecode(why.value)}")
    version, libpython, executable = os.fsdecode(answer.value).split("\t")
    return PythonFacts(version, libpython, executable)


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
    """Write ``python`` (absolute) as the hint of ``fmu`` after :func:`check` by its loader;
    None removes the hint. Returns one line saying what was done."""
    if python is None:
        _rewrite(fmu, None)
        return f"{fmu}: hint removed"
    path = Path(os.path.abspath(python))
    facts = check(path, fmu)
    _rewrite(fmu, str(path))
    return f"{fmu}: {HINT} = {path} (Python {facts.version}, {facts.libpython})"
