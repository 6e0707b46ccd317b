"""The README's single-FMU command lines run as written (so the examples cannot rot)."""

import csv
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fmu_driver import run_fmpy_cli

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.fmu


def readme_fmpy_commands():
    text = (ROOT / "README.md").read_text()
    return re.findall(r"^\.venv/bin/fmpy (simulate .*)$", text, flags=re.M)


def test_readme_lists_the_examples():
    assert len(readme_fmpy_commands()) >= 2


@pytest.mark.parametrize("command", readme_fmpy_commands())
def test_readme_command_runs(command, fmu_dir, tmp_path):
    args = command.replace("--show-plot", "").split()
    out = tmp_path / "out.csv"
    proc = run_fmpy_cli([*args, "--output-file", out], cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 10
    if "FlapActuator" in command:
        limit = math.radians(45.0)
        fore = [float(r["flap_fore"]) for r in rows]
        assert max(abs(v) for v in fore) == pytest.approx(limit, rel=1e-12)  # saturates at 45 deg
        assert any(r["saturated_fore"] == "True" for r in rows)
