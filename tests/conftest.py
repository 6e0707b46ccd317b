"""Shared fixtures: the components folder on sys.path (in-process slaves) and the built FMUs."""

import fcntl
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
COMPONENTS = ROOT / "components"
if str(COMPONENTS) not in sys.path:
    sys.path.insert(0, str(COMPONENTS))


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """fmus/ with every FMU up to date (incremental build, serialized across xdist workers)."""
    from foilcosim.fmubuild import build_all

    dest = ROOT / "fmus"
    dest.mkdir(exist_ok=True)
    with open(dest / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        build_all(dest)
        fcntl.flock(lock, fcntl.LOCK_UN)
    return dest


def pytest_sessionfinish(session, exitstatus):
    """End the test process without pythonfmu's faulty library finalizer (foilcosim.exitguard)."""
    from foilcosim.exitguard import exit_guard

    exit_guard(int(exitstatus))
