"""Running a campaign: on the local pool, or on a Dask distributed cluster.

Local (default): :func:`foilcosim.pool.run_tasks` with ``workers`` processes ('spawn'; a dead
worker loses only its case, which is retried once), or this process for ``workers = 1``.

Dask (``scheduler`` = a scheduler address such as ``tcp://SCHEDULER_HOST:8786``): Dask is the
engine, there is no scheduler of ours. ``distributed.Client(address)``, then
``client.map(run_case, cases, fmu_dir=..., pure=False)`` and ``as_completed``. The workers must
import ``foilcosim`` (the same environment) and see the FMU folder at the path given (a shared
or identically laid out file system); a case whose task raises (e.g. its worker was lost
repeatedly: ``KilledWorker``) is an 'error' row with the message. A stop request (the CLI's
SIGINT/SIGTERM/SIGHUP handler: one Ctrl-C) cancels the unfinished futures within :data:`POLL`
seconds and raises :class:`CampaignInterrupted` (exit code 128 + signal, as the local pool's
:class:`foilcosim.pool.PoolInterrupted`).

Each finished case becomes a row of ``out/cases.parquet`` (:mod:`.table`); the table is
rewritten at most every :data:`SAVE_EVERY` seconds while the campaign runs and once at the end,
so an interrupted campaign keeps its finished cases. At the end also the summary over seeds
(:mod:`.table`), the figures of the kinds the spec names (:mod:`.plots`) and ``summary.md``
(:mod:`.digest`). ``resume=True`` reads the table
in ``out`` and runs only the cases it lacks: a case counts as done when its key is in the table
with status 'ok' or 'lost_control' (an outcome of the controller); 'error' rows (a failure of
the tool) are run again. Progress (one line per finished case) goes to ``progress``.
"""

from __future__ import annotations

import json
import os
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from foilcosim.campaigns.digest import write_digest
from foilcosim.campaigns.plots import write_figures
from foilcosim.campaigns.spec import CampaignCase, CampaignSpec
from foilcosim.campaigns.table import CASES_FILE, case_row, read_rows, write_tables
from foilcosim.studies.case_metrics import nan_metrics
from foilcosim.studies.cases import CaseResult
from foilcosim.studies.parameters import DEFAULT_FMU_DIR
from foilcosim.studies.runner import run_case

__all__ = ["CampaignError", "CampaignInterrupted", "CampaignRun", "DONE_STATUSES", "POLL",
           "SAVE_EVERY", "run_campaign"]

SAVE_EVERY = 10.0  # [s] the cases table is rewritten at most this often while running
POLL = 0.2  # [s] a Dask campaign checks for finished cases and a stop request this often
DONE_STATUSES = ("ok", "lost_control")


class CampaignError(RuntimeError):
    """The campaign cannot start (existing results without --resume, bad scheduler, ...)."""


class CampaignInterrupted(KeyboardInterrupt):
    """A Dask campaign stopped on a signal (``signum``) after `done` of `total` cases; its
    unfinished futures are cancelled and the finished rows written (the CLI exits 128 + signum,
    as for the local pool's :class:`foilcosim.pool.PoolInterrupted`)."""

    def __init__(self, signum: int, done: int, total: int):
        super().__init__(f"stopped by signal {signum} after {done} of {total} cases")
        self.signum = signum


@dataclass
class CampaignRun:
    """What a campaign run did: rows (case order), counts, files, wall time, engine."""

    rows: list[dict[str, Any]]
    n_run: int
    n_reused: int
    files: list[Path]
    wall_time: float
    engine: str
    case_wall_times: dict[str, float] = field(default_factory=dict)

    @property
    def n_failed(self) -> int:
        return sum(r["status"] == "error" for r in self.rows)

    @property
    def n_lost(self) -> int:
        return sum(r["status"] == "lost_control" for r in self.rows)


def _history(info_path: Path, this: dict) -> tuple[list[dict], dict[str, float]]:
    """Every run of this folder (a --resume keeps the earlier ones: engine, counts, wall time)
    and the earlier case wall times."""
    runs, walls = [], {}
    if info_path.is_file():
        try:
            old = json.loads(info_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        walls = old.get("case_wall_times_s", {})
        runs = old.get("runs") or [
            {k: v for k, v in old.items() if k not in ("case_wall_times_s", "runs")}]
    return [*runs, dict(this)], walls


def _reusable(spec: CampaignSpec, out: Path) -> dict[str, dict]:
    rows = read_rows(out)
    keys = {cc.key: cc for cc in spec.cases}
    done = {}
    for r in rows:
        cc = keys.get(r.get("key"))
        if cc is None or r.get("status") not in DONE_STATUSES:
            continue
        if any(m not in r for m in spec.metrics) or any(a not in r for a in spec.axes):
            continue  # written by a spec with other metrics or axes: run it again
        row = {c: r[c] for c in ("key", *spec.axes, "status", "error", *spec.metrics)}
        row["index"] = cc.index  # the position in this spec
        done[cc.key] = row
    return done


def _local(todo: list[CampaignCase], fmu_dir: str, workers: int,
           on_result: Callable[[CampaignCase, CaseResult], None], progress) -> None:
    if workers == 1 or len(todo) <= 1:
        for cc in todo:
            on_result(cc, run_case(cc.case, fmu_dir))
        return
    from foilcosim.exitguard import exit_guard
    from foilcosim.pool import run_tasks

    def done(i: int, _n: int, outcome) -> None:
        cc = todo[i]
        res = outcome.value if outcome.ok else CaseResult(
            cc.case, "error", nan_metrics(cc.case), f"worker failed: {outcome.error}")
        on_result(cc, res)

    def retry(i: int, reason: str) -> None:
        if progress is not None:
            print(f"  {todo[i].case.describe()}: {reason}; running it again", file=progress,
                  flush=True)

    run_tasks(run_case, [(cc.case, fmu_dir) for cc in todo], workers, initializer=exit_guard,
              on_retry=retry, on_done=done)


def _dask(todo: list[CampaignCase], fmu_dir: str, scheduler: str,
          on_result: Callable[[CampaignCase, CaseResult], None]) -> None:
    """Run `todo` on the Dask cluster at `scheduler`; a stop request cancels what is left.

    The main thread polls the finished futures every :data:`POLL` seconds and checks
    :func:`foilcosim.master.stop_requested` (set by the CLI's SIGINT/SIGTERM/SIGHUP handler),
    so a single Ctrl-C stops the campaign: the unfinished futures are cancelled (a case already
    running on a worker ends there, its result is dropped) and :class:`CampaignInterrupted` is
    raised; the caller has already recorded every finished case.
    """
    try:
        from distributed import Client, as_completed
    except ImportError as e:  # pragma: no cover - a dependency of the package
        raise CampaignError(f"--scheduler needs dask[distributed] ({e})") from None
    from foilcosim.master import stop_requested

    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as e:
        raise CampaignError(f"cannot connect to the Dask scheduler {scheduler!r}: {e}") from None
    with client:
        futures = client.map(run_case, [cc.case for cc in todo], fmu_dir=fmu_dir, pure=False)
        of = {f.key: cc for f, cc in zip(futures, todo, strict=True)}
        pending = set(of)
        done = as_completed(futures)
        while not done.is_empty():
            signum = stop_requested()
            if signum is not None:
                client.cancel([f for f in futures if f.key in pending], force=True)
                raise CampaignInterrupted(signum, len(todo) - len(pending), len(todo))
            batch = done.next_batch(block=False)
            if not batch:
                _time.sleep(POLL)
                continue
            for fut in batch:
                cc = of[fut.key]
                try:
                    res = fut.result()
                except Exception as e:  # noqa: BLE001 - a lost task is its case's error row
                    res = CaseResult(cc.case, "error", nan_metrics(cc.case),
                                     f"dask task failed: {type(e).__name__}: {e}")
                fut.release()
                pending.discard(fut.key)
                on_result(cc, res)


def run_campaign(spec: CampaignSpec, out: str | os.PathLike,
                 fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR, workers: int = 2,
                 scheduler: str | None = None, resume: bool = False,
                 progress: Any = None) -> CampaignRun:
    """Run the cases of `spec` not yet done and write the tables to `out`.

    Raises
    ------
    CampaignError
        `out` already holds a cases table and `resume` is False (nothing is overwritten);
        bad `workers`; the scheduler cannot be reached.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CampaignError(f"workers = {workers!r}: a positive integer is required")
    out = Path(out)
    if (out / CASES_FILE).exists() and not resume:
        raise CampaignError(f"{out / CASES_FILE} exists: use --resume to run only the missing "
                            "cases, or another --out")
    wall0 = _time.perf_counter()
    rows = _reusable(spec, out) if resume else {}
    todo = [cc for cc in spec.cases if cc.key not in rows]
    n_reused = len(rows)
    engine = f"dask {scheduler}" if scheduler else f"local pool, {workers} worker(s)"
    if progress is not None:
        print(f"campaign {spec.name}: {len(spec.cases)} cases, {n_reused} already done, "
              f"{len(todo)} to run ({engine})", file=progress, flush=True)
    walls: dict[str, float] = {}
    state = {"done": 0, "saved": _time.monotonic()}

    def on_result(cc: CampaignCase, res: CaseResult) -> None:
        rows[cc.key] = case_row(spec, cc, res.status, res.metrics, res.error)
        walls[cc.key] = round(res.wall_time, 3)
        state["done"] += 1
        if progress is not None:
            msg = "ok" if res.ok else f"{res.status.upper()}: {res.error}"
            print(f"  [{state['done']}/{len(todo)}] {cc.key} {cc.case.describe()}: {msg} "
                  f"({res.wall_time:.1f} s)", file=progress, flush=True)
        if _time.monotonic() - state["saved"] >= SAVE_EVERY:
            write_tables(spec, list(rows.values()), out, summary=False)
            state["saved"] = _time.monotonic()

    try:
        if todo and scheduler:
            _dask(todo, str(fmu_dir), scheduler, on_result)
        elif todo:
            _local(todo, str(fmu_dir), workers, on_result, progress)
    finally:
        if rows:  # keep what finished, also when interrupted
            write_tables(spec, list(rows.values()), out, summary=False)
    ordered = sorted(rows.values(), key=lambda r: r["index"])
    files = write_tables(spec, ordered, out)
    figures = write_figures(spec, ordered, out)
    files += [*figures, *write_digest(spec, ordered, out, figures)]
    wall = _time.perf_counter() - wall0
    info_path = out / "run_info.json"
    info = {
        "campaign": spec.name, "n_cases": len(spec.cases), "n_run": len(todo),
        "n_reused": n_reused, "engine": engine, "wall_time_s": round(wall, 2),
        "n_failed": sum(r["status"] == "error" for r in ordered),
        "n_lost_control": sum(r["status"] == "lost_control" for r in ordered),
    }
    info["runs"], old_walls = _history(info_path, info)
    keys = {r["key"] for r in ordered}
    info["case_wall_times_s"] = {**{k: v for k, v in old_walls.items() if k in keys}, **walls}
    info_path.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return CampaignRun(ordered, len(todo), n_reused, [*files, info_path], wall, engine, walls)
