"""Other CPU kernels for the reproducibility tests: environments that make OpenBLAS and numpy pick
other code paths on this machine, and a runner of a script under each.

Our per-step arithmetic is IEEE operations in an order our code fixes (docs/decisions.md,
"Reproducibility"), so a run must give the same bytes whichever kernels OpenBLAS
(``OPENBLAS_CORETYPE``) and numpy's dispatch (``NPY_DISABLE_CPU_FEATURES``) choose.

- OpenBLAS: Prescott (SSE3, runs on every x86-64) and Haswell where the CPU has AVX2 and FMA.
  Where the environment already sets ``OPENBLAS_CORETYPE`` (machines whose OpenBLAS needs it)
  it is left alone and no OpenBLAS variant is tried.
- numpy: the dispatched features this CPU has (read from numpy, so that the names are valid for
  its version), all but the lowest disabled, then all of them (numpy's baseline code alone).
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _numpy_dispatch_found() -> list[str]:
    """numpy's dispatched CPU features that this CPU has, lowest first."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def environments() -> dict[str, dict[str, str]]:
    """label -> extra environment variables (the empty label: the default kernels)."""
    out: dict[str, dict[str, str]] = {"default": {}}
    if platform.machine() in ("x86_64", "AMD64") and "OPENBLAS_CORETYPE" not in os.environ:
        out["openblas-prescott"] = {"OPENBLAS_CORETYPE": "Prescott"}
        if {"avx2", "fma"} <= _cpu_flags():
            out["openblas-haswell"] = {"OPENBLAS_CORETYPE": "Haswell"}
    found = _numpy_dispatch_found()
    if len(found) > 1:
        out["numpy-" + found[0].lower()] = {"NPY_DISABLE_CPU_FEATURES": ",".join(found[1:])}
    if found:
        out["numpy-baseline"] = {"NPY_DISABLE_CPU_FEATURES": ",".join(found)}
    return out


def other_environments() -> dict[str, dict[str, str]]:
    """:func:`environments` without the default one (the ones to compare against it)."""
    return {k: v for k, v in environments().items() if k != "default"}


def run_under(script: str, extra: dict[str, str], timeout: float = 300.0) -> str:
    """stdout of ``python -c script`` (in the project root) with ``extra`` in its environment."""
    env = {**os.environ, **extra, "PYTHONHASHSEED": "0"}
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, text=True,
                          capture_output=True, timeout=timeout)
    if done.returncode != 0:
        raise AssertionError(f"script failed under {extra}:\n{done.stderr[-3000:]}")
    return done.stdout.strip()
