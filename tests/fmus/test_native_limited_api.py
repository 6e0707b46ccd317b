"""The FMI layer (components/native) and the core's plant kernel use only the limited API of
CPython 3.10 (the stable ABI), and the one kernel build imports in other CPython minors.

The proof of the limited API is a clean compile: with ``-DPy_LIMITED_API=0x030A0000`` the
headers of this Python (>= 3.10) declare nothing outside the 3.10 limited API, so a call
outside it is an implicit declaration, an error under ``-Werror``. The loader
(components/native/loader) includes no Python header at all: it reaches libpython only through
dlsym.
"""

from __future__ import annotations

import importlib.machinery
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from foilcosim.nativebuild import (
    LAYER_NAME,
    LIMITED_API,
    LOADER_NAME,
    LOADER_SOURCES,
    NATIVE_SOURCES,
    compile_commands,
    plant_kernel_command,
    plant_kernel_path,
)

LIMITED_FLAG = f"-DPy_LIMITED_API={LIMITED_API}"


def _command(which: str, folder: Path):
    if which == "kernel":
        return plant_kernel_command(folder / "out.so")
    cmds, reason = compile_commands(folder)
    return (cmds[LAYER_NAME if which == "layer" else LOADER_NAME] if cmds else None), reason


@pytest.mark.parametrize("which", ["layer", "kernel", "loader"])
def test_compiles_on_the_limited_api_without_a_warning(which, tmp_path):
    cmd, reason = _command(which, tmp_path)
    if cmd is None:
        pytest.skip(f"cannot be compiled here: {reason}")
    assert (LIMITED_FLAG in cmd) == (which != "loader")
    proc = subprocess.run([*cmd, "-Werror"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_no_file_leaves_the_limited_api_and_the_loader_sees_no_python_header():
    outside = {p.name for p in NATIVE_SOURCES.glob("*.[ch]")
               if "#undef Py_LIMITED_API" in p.read_text()}
    assert outside == set()
    loader = [*LOADER_SOURCES.glob("*.[ch]"), *NATIVE_SOURCES.glob("fileuri.[ch]")]
    assert len(loader) >= 7 and not [p.name for p in loader if "Python.h" in p.read_text()]


def test_the_kernel_is_one_abi3_extension():
    from foilsim.kernel import KERNEL

    module = plant_kernel_path()
    assert module.name == "_kernel.abi3.so" and ".abi3.so" in importlib.machinery.EXTENSION_SUFFIXES
    assert Path(KERNEL.__file__) == module
    assert sorted(p.name for p in module.parent.glob("_kernel.*.so")) == [module.name]


def other_minors() -> list[str]:
    """CPython 3.10-3.13 interpreters of another minor than this one, found on PATH or next to
    this one (pyenv's versions folder)."""
    found = {}
    for minor in range(10, 14):
        if minor == sys.version_info[1]:
            continue
        exe = shutil.which(f"python3.{minor}")
        candidates = [exe] if exe else []
        candidates += sorted(str(p) for p in
                             Path(sys.base_prefix).parent.glob(f"3.{minor}.*/bin/python3"))
        for candidate in candidates:
            probe = subprocess.run([candidate, "-c", "import sys; print(sys.version_info[1])"],
                                   capture_output=True, text=True)
            if probe.returncode == 0 and probe.stdout.strip() == str(minor):
                found[minor] = candidate
                break
    return list(found.values())


LOAD = """
import importlib.util, sys
spec = importlib.util.spec_from_file_location("foilsim._kernel", sys.argv[1])
kernel = importlib.util.module_from_spec(spec)
spec.loader.exec_module(kernel)
import struct
nominal = struct.pack("=15d", *range(1, 16))
print(sys.version_info[1], kernel.SOURCE_SHA256, kernel.nominal_terms(nominal, 1.0, 2.0, 3.0,
      4.0, 0.1, 0.2, 0.3, 0.4))
"""


def test_the_kernel_imports_in_other_cpython_minors():
    # the extension alone (no numpy needed): its module init, a call, the same bits
    pythons = other_minors()
    if not pythons:
        pytest.skip("no CPython 3.10-3.13 of another minor found")
    module = str(plant_kernel_path())
    here = subprocess.run([sys.executable, "-c", LOAD, module], capture_output=True, text=True,
                          check=True).stdout.split(" ", 1)[1]
    for python in pythons:
        proc = subprocess.run([python, "-c", LOAD, module], capture_output=True, text=True)
        assert proc.returncode == 0, (python, proc.stderr)
        assert proc.stdout.split(" ", 1)[1] == here, python
