"""The benchmark scripts stay runnable (a short run, or at least an import)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


def load(name):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.fmu
def test_fmi_overhead_short_run(fmu_dir):
    proc = subprocess.run([sys.executable, str(BENCH / "fmi_overhead.py"), "--stop", "0.05",
                           "--repeat", "1"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert len([line for line in proc.stdout.splitlines() if line.split()[:1] in
                (["tsmc"], ["fotsmc"], ["afontsmc"])]) == 3


@pytest.mark.parametrize("name", ["closed_loop_table", "plant_facts"])
def test_long_scripts_import(name):
    assert callable(load(name).main)
