"""Where a system's FMUs come from, and the folder they are extracted to.

An FMU location is a mapping ``source -> FMU file``, a callable ``source -> FMU file``, a folder
(sources relative to it) or a ``.ssp`` archive (sources extracted from it); :func:`resolver`
turns it into one callable. FMUs are read (modelDescription) and checked against the zip-bomb
limits before anything is unpacked. Temporary extraction folders are named
``foilcosim-<pid>-*``; :func:`clean_stale_workdirs` (called at every setup) removes those of
processes that no longer exist (a run killed with SIGKILL cannot clean up after itself).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..ssd import _safe_member
from .errors import ConfigurationError

__all__ = [
    "WORKDIR_PREFIX",
    "MAX_FMU_BYTES",
    "MAX_FMU_MEMBERS",
    "check_fmu_archive",
    "default_workdir_parent",
    "clean_stale_workdirs",
    "make_workdir",
    "resolver",
    "read_model_descriptions",
]

WORKDIR_PREFIX = "foilcosim-"

MAX_FMU_BYTES = 512 * 2**20
"""[bytes] largest FMU taken from an .ssp archive, and largest total of the files unpacked from
one FMU (ours: 0.3-1 MB each). Checked on the sizes the zip declares before anything is written;
zipfile enforces them (it stops there and checks the CRC)."""
MAX_FMU_MEMBERS = 10_000  # files in one FMU


def check_fmu_archive(path: str | os.PathLike) -> None:
    """ConfigurationError if the FMU at `path` would unpack to more than MAX_FMU_BYTES or
    MAX_FMU_MEMBERS files (a zip bomb), or is not a zip archive."""
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError) as e:
        raise ConfigurationError(f"FMU {path}: not a readable zip archive: {e}") from None
    total = sum(i.file_size for i in infos)
    if len(infos) > MAX_FMU_MEMBERS or total > MAX_FMU_BYTES:
        raise ConfigurationError(
            f"FMU {path}: {len(infos):,} files, {total:,} bytes uncompressed; the limits are "
            f"{MAX_FMU_MEMBERS:,} files and {MAX_FMU_BYTES:,} bytes (refused unextracted)")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


def default_workdir_parent() -> str | None:
    """Where FMUs are extracted when ``MasterOptions.workdir`` is not given: ``/dev/shm``
    (tmpfs: extracting and removing an FMU folder there costs about 2 ms instead of 50-130 ms
    on a disk with discard, measured) when it is a writable folder and ``TMPDIR`` is not set;
    else None, the system's temp dir (``TMPDIR`` is always honoured)."""
    shm = "/dev/shm"
    if "TMPDIR" not in os.environ and os.path.isdir(shm) and os.access(shm, os.W_OK | os.X_OK):
        return shm
    return None


def clean_stale_workdirs(parent: str | os.PathLike | None = None) -> list[Path]:
    """Remove ``foilcosim-<pid>-*`` folders in `parent` (default: the temp dir) whose process
    is gone; returns the removed paths. Folders of live processes are never touched."""
    root = Path(parent) if parent is not None else Path(tempfile.gettempdir())
    removed = []
    pattern = re.compile(rf"^{re.escape(WORKDIR_PREFIX)}(\d+)-")
    try:
        entries = list(root.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None or int(m.group(1)) == os.getpid() or _pid_alive(int(m.group(1))):
            continue
        try:
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
                removed.append(entry)
        except OSError:
            pass
    return removed


def make_workdir(workdir: str | None) -> Path:
    """A new ``foilcosim-<pid>-*`` folder in `workdir` (default :func:`default_workdir_parent`),
    after removing the stale ones there."""
    parent = workdir if workdir is not None else default_workdir_parent()
    if parent is not None:
        Path(parent).mkdir(parents=True, exist_ok=True)
    clean_stale_workdirs(parent)
    return Path(tempfile.mkdtemp(prefix=f"{WORKDIR_PREFIX}{os.getpid()}-", dir=parent))


def resolver(fmus: Mapping[str, Any] | Callable[[str], Any] | str | Path | None,
             workdir: Path) -> Callable[[str], Any]:
    """A callable ``source -> FMU file`` for the FMU location `fmus` (module docstring); FMUs
    taken from an ``.ssp`` archive are extracted to ``workdir/ssp``."""
    if fmus is None:
        raise ConfigurationError(
            "no FMU location: pass fmus= (mapping, folder or .ssp) or read the system with "
            "read_ssp so that system.origin is set"
        )
    if callable(fmus):
        return fmus
    if isinstance(fmus, Mapping):
        def from_mapping(source: str):
            if source not in fmus:
                raise ConfigurationError(
                    f"no FMU given for source {source!r}; given: {sorted(fmus)}"
                )
            return fmus[source]
        return from_mapping
    path = Path(fmus)
    if path.is_file() and zipfile.is_zipfile(path):
        target = workdir / "ssp"

        def from_archive(source: str):
            member = _safe_member(source, "component source", str(path))
            with zipfile.ZipFile(path) as zf:
                if member not in zf.namelist():
                    raise ConfigurationError(f"{path}: no member {member!r} in the archive")
                size = zf.getinfo(member).file_size
                if size > MAX_FMU_BYTES:  # refused before anything is written
                    raise ConfigurationError(
                        f"{path}: member {member!r} is {size:,} bytes uncompressed, more "
                        f"than the limit of {MAX_FMU_BYTES:,} for an FMU")
                return zf.extract(member, target)
        return from_archive
    if path.is_file():
        path = path.parent
    if path.is_dir():
        return lambda source: path / _safe_member(source, "component source", str(path))
    raise ConfigurationError(f"FMU location {fmus!r}: not a mapping, folder or .ssp archive")


def read_model_descriptions(system, resolve: Callable[[str], Any]
                            ) -> tuple[dict[str, Any], dict[str, Path]]:
    """(component name -> fmpy ModelDescription, source -> FMU path); each source read once.

    Raises ConfigurationError naming the component if an FMU is missing, unreadable or has no
    CoSimulation interface.
    """
    from fmpy import read_model_description

    mds: dict[str, Any] = {}
    paths: dict[str, Path] = {}
    md_by_source: dict[str, Any] = {}
    for comp in system.components:
        if comp.source not in paths:
            path = Path(resolve(comp.source))
            if not path.is_file():
                raise ConfigurationError(
                    f"component {comp.name!r}: FMU {comp.source!r} not found at {path}"
                )
            paths[comp.source] = path
            try:
                md_by_source[comp.source] = read_model_description(str(path))
            except Exception as e:
                raise ConfigurationError(
                    f"component {comp.name!r}: cannot read the modelDescription of {path}: {e}"
                ) from None
        md = md_by_source[comp.source]
        if md.coSimulation is None:
            raise ConfigurationError(
                f"component {comp.name!r}: {comp.source} has no CoSimulation interface"
            )
        mds[comp.name] = md
    return mds, paths
