"""Running cases: one case, or a campaign on a process pool."""

from __future__ import annotations

import numbers
import os
import time as _time
from collections.abc import Sequence
from typing import Any

from foilcosim.exitguard import exit_guard
from foilcosim.studies.case_metrics import case_metrics, lost_metrics, nan_metrics
from foilcosim.studies.cases import (
    Case,
    CaseResult,
    case_system,
    controller_view,
    simulate_system,
)
from foilcosim.studies.parameters import DEFAULT_FMU_DIR, SERIES_VARIABLES


def simulate_and_measure(case: Case, fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR
                         ) -> tuple[dict, dict[str, float]]:
    """One FMI run of `case`: every recorded signal (``{'time': t, 'component.variable':
    values}``) and its metrics (:func:`case_metrics`, with what the controller sees: the zone
    fractions too). Raises what :func:`simulate_case` raises."""
    system, options = case_system(case, fmu_dir)
    data = simulate_system(case, system, options, fmu_dir)
    return data, case_metrics(case, data, controller_view(system, options))


def run_case(case: Case, fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR) -> CaseResult:
    """Run one case and compute its metrics; never raises for a failing run.

    Returns
    -------
    CaseResult
        status 'ok' with the metrics; 'lost_control' when the plant left its physical envelope
        (:func:`lost_control`: an outcome of the controller, not a failure of the tool), with
        NaN metrics, ``lost_control_time`` [s] and the plant's message; or 'error' with NaN
        metrics and the message (for a failed FMU call: component, time and the FMU's logged
        message).
    """
    from foilcosim.master import SimulationError

    wall0 = _time.perf_counter()
    try:
        data, metrics = simulate_and_measure(case, fmu_dir)
    except SimulationError as e:
        status = "lost_control" if lost_control(e) else "error"
        metrics = lost_metrics(case, e.time) if status == "lost_control" else nan_metrics(case)
        return CaseResult(case, status, metrics, f"{type(e).__name__}: {e}",
                          _time.perf_counter() - wall0)
    except Exception as e:  # noqa: BLE001 - a failed case is reported with its case
        return CaseResult(case, "error", nan_metrics(case), f"{type(e).__name__}: {e}",
                          _time.perf_counter() - wall0)
    series = None
    if case.keep_series:
        names = list(SERIES_VARIABLES) + [
            f"{n}.{v}" for n, _ in case.extra_observers for v in ("dhat_z", "dhat_theta")
        ]
        series = {"time": data["time"]}
        series.update({n: data[n] for n in names if n in data})
    return CaseResult(case, "ok", metrics, None, _time.perf_counter() - wall0, series)


def lost_control(error) -> bool:
    """True if a SimulationError is the plant leaving its envelope (foils out of the water,
    heave or pitch beyond the model): HydrofoilPlant's doStep returns fmi2Discard for that
    (``foilsim.plant.PlantDiverged``) and for nothing else once its inputs passed their checks,
    which name the input (docs/decisions.md)."""
    return (error.component == "plant" and error.function == "fmi2DoStep"
            and error.status == "discard" and error.time is not None
            and not any(" input " in m for m in error.messages))


def _run_case_task(case: Case, fmu_dir: str) -> CaseResult:
    return run_case(case, fmu_dir)


def run_cases(
    cases: Sequence[Case],
    fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR,
    jobs: int = 2,
    progress: Any = None,
) -> list[CaseResult]:
    """Run a campaign; results in the order of `cases` (independent of `jobs` and timing).

    Parameters
    ----------
    cases : sequence of Case
    fmu_dir : path
        Folder holding the built FMUs.
    jobs : int
        Worker processes (:func:`foilcosim.pool.run_tasks`, 'spawn' context so that no FMU
        library loaded in the parent is inherited); 1 runs in this process.
    progress : file, optional
        Where to print one line per finished case (e.g. ``sys.stderr``).

    Returns
    -------
    list of CaseResult
        A worker that raises gives a failed result for its case, with the message; a case
        whose worker dies (kill -9, segfault) is run once more on a new worker, and fails
        (with the signal named) only if that worker dies too; the other cases are unaffected.

    Notes
    -----
    With ``jobs > 1`` the workers are spawned: a script calling this must guard its entry point
    with ``if __name__ == "__main__":`` (the workers import the main module).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, numbers.Integral) or jobs < 1:
        raise ValueError(f"run_cases: jobs = {jobs!r}; a positive integer is required")
    cases = list(cases)
    n = len(cases)

    def report(i: int, done: int, res: CaseResult) -> None:
        if progress is not None:
            msg = "ok" if res.ok else f"FAILED: {res.error}"
            print(f"  [{done}/{n}] {res.case.describe()}: {msg} ({res.wall_time:.1f} s)",
                  file=progress, flush=True)

    if jobs == 1 or n <= 1:
        results = []
        for i, case in enumerate(cases):
            results.append(run_case(case, fmu_dir))
            report(i, i + 1, results[-1])
        return results
    from foilcosim.pool import run_tasks  # a dead worker fails (after one retry) only its case

    def result(i: int, o) -> CaseResult:
        return o.value if o.ok else CaseResult(cases[i], "error", nan_metrics(cases[i]),
                                               f"worker failed: {o.error}")

    def retry(i: int, reason: str) -> None:
        if progress is not None:
            print(f"  {cases[i].describe()}: {reason}; running it again", file=progress,
                  flush=True)

    outcomes = run_tasks(_run_case_task, [(c, str(fmu_dir)) for c in cases], jobs,
                         initializer=exit_guard, on_retry=retry,
                         on_done=lambda i, done, o: report(i, done, result(i, o)))
    return [result(i, o) for i, o in enumerate(outcomes)]


# ---------------------------------------------------------------------------------------------
