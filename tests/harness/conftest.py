"""Fixtures of the harness tests: the mock FMUs of tests/harness/mock_fmus built once per session.

Each ``hmock_*.py`` script is built with ``python -m pythonfmu build -f script
--no-external-tool`` (in its own subprocess) into a temporary folder, together with the shared
``hmock_common.py`` helper (byte-identical in every mock, as pythonfmu FMUs share one interpreter).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

MOCK_DIR = Path(__file__).parent / "mock_fmus"
MOCKS = {
    "MockCounter": "hmock_counter.py",
    "MockGain": "hmock_gain.py",
    "MockIntegrator": "hmock_integrator.py",
    "MockFailer": "hmock_failer.py",
}


@pytest.fixture(scope="session")
def mock_fmus(tmp_path_factory) -> dict[str, Path]:
    """Model identifier -> path of the built mock FMU."""
    out = tmp_path_factory.mktemp("mock_fmus")
    paths = {}
    for ident, script in MOCKS.items():
        cmd = [
            sys.executable, "-m", "pythonfmu", "build", "-f", str(MOCK_DIR / script),
            "--no-external-tool", "-d", str(out), str(MOCK_DIR / "hmock_common.py"),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        fmu = out / f"{ident}.fmu"
        if proc.returncode != 0 or not fmu.is_file():
            pytest.fail(f"building {script} failed:\n{proc.stdout}\n{proc.stderr}")
        paths[ident] = fmu
    return paths


@pytest.fixture(scope="session")
def mock_sources(mock_fmus) -> dict[str, Path]:
    """SSD source URI ('resources/MockX.fmu') -> built FMU, the mapping Master takes."""
    return {f"resources/{ident}.fmu": path for ident, path in mock_fmus.items()}

