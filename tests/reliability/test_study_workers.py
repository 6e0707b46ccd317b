"""Issue 11 case 3 on a real study: a worker's death, and SIGTERM of the study.

Before: ``kill -9`` of one worker failed every unfinished case (12 of 12, 10 of 12) with
BrokenProcessPool; after SIGTERM of the study two workers and the resource tracker were left.
Now (foilcosim.pool): the killed worker's case is run again on a new worker and every case
finishes; SIGTERM stops the workers and the study exits with 143, nothing left.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from foilcosim.master import WORKDIR_PREFIX

pytestmark = pytest.mark.fmu
N_CASES = 24  # --quick: one angle; 4 seeds x (4 controllers with LQR + 2 variants)


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def _start_study(tmp_path, fmu_dir):
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir(exist_ok=True)
    proc = subprocess.Popen(
        [sys.executable, "-m", "foilcosim.cli", "compare-controllers", "--quick", "--seeds", "4",
         "--jobs", "2", "--out", str(tmp_path / "out"), "--fmu-dir", str(fmu_dir),
         "--no-build"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines: list[str] = []
    first_done = threading.Event()

    def read():
        for line in proc.stderr:
            lines.append(line)
            if f"/{N_CASES}]" in line:
                first_done.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    assert first_done.wait(300), "".join(lines)
    return proc, lines, reader


def _workers(pid: int) -> list[int]:
    return [c for c in _children(pid) if "resource_tracker" not in _cmdline(c)]


def _cpu_ticks(pid: int) -> int:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return -1
    return int(fields[11]) + int(fields[12])  # utime + stime


def _busy_worker(workers: list[int]) -> int:
    """A worker that is running a case (its CPU time grows over 0.2 s), so that killing it
    loses a case; an idle worker, killed between two cases, would hold none (and the pool
    would rightly have nothing to run again). Cases take far longer than 0.2 s."""
    for _ in range(50):
        before = [_cpu_ticks(w) for w in workers]
        time.sleep(0.2)
        for w, b in zip(workers, before, strict=True):
            if b >= 0 and _cpu_ticks(w) > b:
                return w
    return workers[0]


def test_killing_one_worker_costs_no_case(fmu_dir, tmp_path):
    proc, lines, reader = _start_study(tmp_path, fmu_dir)
    workers = _workers(proc.pid)
    assert len(workers) == 2, [_cmdline(c) for c in _children(proc.pid)]
    os.kill(_busy_worker(workers), signal.SIGKILL)
    out = proc.stdout.read()
    proc.wait(timeout=600)
    reader.join(10)
    err = "".join(lines)
    assert proc.returncode == 0, err
    assert f"[comparison (paper): {N_CASES} runs, 0 failed" in out, out
    assert "killed by SIGKILL; running it again" in err  # the case it held, retried
    assert (tmp_path / "out" / "paper" / "comparison").is_dir()


def test_sigterm_of_the_study_leaves_no_process_and_no_folder(fmu_dir, tmp_path):
    proc, lines, reader = _start_study(tmp_path, fmu_dir)
    children = _children(proc.pid)  # workers and the resource tracker
    assert len(children) >= 3, [_cmdline(c) for c in children]
    proc.send_signal(signal.SIGTERM)
    proc.stdout.read()
    proc.wait(timeout=120)
    reader.join(10)
    assert proc.returncode == 143, "".join(lines)
    assert "interrupted by SIGTERM" in "".join(lines)
    deadline = time.monotonic() + 30
    while any(_alive(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [c for c in children if _alive(c)] == []
    assert list((tmp_path / "tmp").glob(f"{WORKDIR_PREFIX}*")) == []
