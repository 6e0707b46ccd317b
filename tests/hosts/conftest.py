"""Fixtures of the host tests: our native layer (else skip) and ``c_host.c`` compiled."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from foilcosim.nativebuild import NativeLayer, selected_layer

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def layer() -> NativeLayer:
    chosen = selected_layer()
    if chosen.name != "foilcosim":
        pytest.skip(f"the FMUs carry pythonfmu's stock binary here: {chosen.reason}")
    return chosen


@pytest.fixture(scope="module")
def c_host(tmp_path_factory, layer) -> Path:
    """``c_host.c``: a minimal FMI 2.0 host using only dlopen/dlsym, compiled with ``cc``."""
    import fmpy

    exe = tmp_path_factory.mktemp("host") / "c_host"
    headers = Path(fmpy.__file__).parent / "c-code"
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    subprocess.run([cc, "-O1", "-Wall", "-Werror", f"-I{headers}", str(HERE / "c_host.c"),
                    "-o", str(exe), "-ldl"], check=True)
    return exe
