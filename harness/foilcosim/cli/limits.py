"""Size limits of a run, checked before anything is simulated.

A run of more than ``MAX_STEPS`` macro steps is refused, and so is a run whose in-memory record
would exceed ``MEMORY_LIMIT`` (``run --output`` streams to the CSV and keeps no record: memory
independent of the run length); a run of more than ``ESTIMATE_STEPS`` steps prints its estimated
wall time and memory first.
"""

from __future__ import annotations

import sys

from .common import UsageError

MAX_STEPS = 10_000_000  # macro steps per run: about 1.5 h at STEP_COST (1e6: 5000 s at 5 ms)
MEMORY_LIMIT = 2 * 2**30  # [bytes] in-memory record of one run (studies: of all workers)
ESTIMATE_STEPS = 100_000  # runs longer than this print an estimate first
STEP_COST = 1.0e-3  # [s] wall time of one macro step of the closed loop (measured with
#                     `foilcosim run`: 0.57 ms/step for 2e4 steps on an idle core, 1.1-1.5 ms/step
#                     for 1e5 and 1e6 steps with the 2 cores shared by other jobs)
RECORDED_SIGNALS = 30  # signals recorded by a closed-loop run (28) + time and index
CSV_ROW_BYTES = 450  # [bytes] one CSV row of a closed-loop run (measured: 437 MB for 1e6 rows)


def size_text(n: float) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n:.0f} B"


def check_size(what: str, duration: float, step: float, runs: int, streaming: bool,
                jobs: int = 1) -> int:
    """Refuse (UsageError) a run beyond MAX_STEPS or MEMORY_LIMIT; print an estimate for a long
    one (stderr). Returns the number of macro steps of one run."""
    steps = int(round(duration / step))
    if steps > MAX_STEPS:
        raise UsageError(
            f"--stop/--step: {duration:g} s at {step:g} s is {steps:,} macro steps per run, "
            f"more than the limit of {MAX_STEPS:,} (about {MAX_STEPS * STEP_COST / 3600:.1f} h "
            "of wall time): use a larger --step or a shorter --stop")
    memory = 0 if streaming else steps * RECORDED_SIGNALS * 8 * max(min(jobs, runs), 1)
    if memory > MEMORY_LIMIT:
        hint = " (foilcosim run --output FILE streams to the file instead)" if (
            what == "run") else ""
        raise UsageError(
            f"--stop/--step: {steps:,} macro steps per run would keep {size_text(memory)} of "
            f"samples in memory, more than the limit of {size_text(MEMORY_LIMIT)}{hint}")
    if steps * runs > ESTIMATE_STEPS:
        wall = steps * runs * STEP_COST / max(jobs, 1)
        extra = f", CSV about {size_text(steps * CSV_ROW_BYTES)}" if streaming else ""
        print(f"foilcosim {what}: {runs} run(s) of {steps:,} macro steps of {step:g} s: about "
              f"{wall / 60:.1f} min of wall time, memory "
              f"{'bounded (streaming)' if streaming else 'about ' + size_text(memory)}{extra}",
              file=sys.stderr, flush=True)
    return steps
