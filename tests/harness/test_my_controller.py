"""'Write your own controller' as a user does it: the commands of docs/controllers.md, run as
written in a fresh folder holding only the template and the virtual environment."""

from __future__ import annotations

import csv
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MARKER = "<!-- the commands below are run as written by tests/harness/test_my_controller.py -->"


def documented_commands() -> list[str]:
    """The lines of the sh block after MARKER in docs/controllers.md."""
    text = (ROOT / "docs" / "controllers.md").read_text(encoding="utf-8")
    block = text.split(MARKER, 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line.strip()]


def test_documented_commands_build_and_compare_the_template(fmu_dir, tmp_path):
    commands = documented_commands()
    assert commands[0].startswith(".venv/bin/pythonfmu build -f examples/my_controller/")
    assert "--controllers tsmc build/MyController.fmu" in commands[1]
    (tmp_path / ".venv").symlink_to(ROOT / ".venv")
    (tmp_path / "examples" / "my_controller").mkdir(parents=True)
    shutil.copy(ROOT / "examples" / "my_controller" / "my_controller.py",
                tmp_path / "examples" / "my_controller")
    outputs = []
    for command in commands:
        proc = subprocess.run(["bash", "-c", command], cwd=tmp_path, capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == 0, f"{command}\n{proc.stdout}\n{proc.stderr}"
        outputs.append(proc.stdout)
    assert (tmp_path / "build" / "MyController.fmu").is_file()
    assert ("controller MyController (" in outputs[1] and "12 of 16 standard inputs connected; "
            "unconnected: excess_fore, excess_aft, limit_excess_fore, limit_excess_aft"
            in outputs[1])
    metrics = tmp_path / "results" / "mine" / "paper" / "comparison" / "metrics.csv"
    with open(metrics, newline="", encoding="utf-8") as f:
        rows = {r["variant"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"tsmc", "MyController"}
    assert rows["MyController"]["status"] == "ok"
    assert 0.0 < float(rows["MyController"]["heave_rmse"]) < 0.05  # [m]: it flies
