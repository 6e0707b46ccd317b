"""A process pool that survives the death of a worker and leaves no process behind.

:func:`run_tasks` runs ``fn(*args)`` for every argument tuple on ``jobs`` long-lived worker
processes ('spawn' context: no FMU library loaded in the parent is inherited) and returns one
:class:`TaskOutcome` per task, in the order of the tasks. A supervisor (the calling process)
hands each worker one task at a time over its own pipe, so it always knows which task a worker
holds:

- a worker that dies (``kill -9``, a segfault inside an FMU, the OOM killer) loses only the task
  it held: that task is RETRIED ONCE on a fresh worker (``retries=1``; a task that kills its
  worker twice fails with the signal named), every other task runs as usual;
- an exception inside a task is that task's failed outcome (no retry: it is deterministic);
- SIGINT/SIGTERM/SIGHUP of the supervisor (see :mod:`foilcosim.master`'s stop request) stop the
  pool: every worker gets SIGTERM (it ends its simulation at the next macro step, removing its
  temporary folder) and after ``GRACE`` seconds SIGKILL; all are joined, then
  :class:`PoolInterrupted` is raised. Workers ignore SIGINT (the terminal sends it to the whole
  process group: the supervisor decides), and on Linux ask the kernel to kill them when the
  supervisor dies (``PR_SET_PDEATHSIG``), so even a ``kill -9`` of the supervisor leaves no
  worker; the resource tracker of multiprocessing then exits as its pipe closes.

Compared to ``concurrent.futures.ProcessPoolExecutor`` (the previous implementation): one dead
worker there breaks the whole pool (``BrokenProcessPool`` for every unfinished task),
and a SIGTERM of the parent left its workers and resource tracker running.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import time as _time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any

__all__ = ["GRACE", "PoolInterrupted", "TaskOutcome", "run_tasks"]

GRACE = 5.0
"""[s] a stopped worker gets this long after SIGTERM to clean up before SIGKILL."""
_POLL = 0.2  # [s] the supervisor checks for a stop request this often
_PR_SET_PDEATHSIG = 1


class PoolInterrupted(KeyboardInterrupt):
    """The pool was stopped by a signal (``signum``); workers are gone when this is raised."""

    def __init__(self, signum: int, done: int, total: int):
        super().__init__(f"stopped by signal {signum} after {done} of {total} tasks")
        self.signum = signum


@dataclass
class TaskOutcome:
    """What one task gave: ``ok`` and ``value``, or the ``error`` text; ``attempts`` used."""

    ok: bool
    value: Any = None
    error: str | None = None
    attempts: int = 1


def _die_with_parent() -> None:
    """Linux: the kernel sends SIGKILL to this process when its parent thread exits."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass


def _worker(conn, parent_pid: int, initializer: Callable[[], None] | None) -> None:
    """Worker main loop: receive (index, fn, args), send (index, ok, value or error text)."""
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        from foilcosim.master import request_stop
    except ImportError:  # pragma: no cover - the pool used without the harness
        request_stop = None

    busy = [False]

    def on_term(signum, frame):
        # Inside a task: only ask the master to stop at its next macro step (an exception
        # raised inside an FMU's Python code would become that FMU's fmi2Fatal); the run then
        # ends with master.Interrupted, removing its extraction folder. Idle: leave now.
        if request_stop is not None:
            request_stop(signum)
        if not busy[0] or request_stop is None:
            raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, on_term)
    if initializer is not None:
        initializer()
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            break
        if msg is None:
            break
        index, fn, args = msg
        busy[0] = True
        try:
            reply = (index, True, fn(*args))
        except KeyboardInterrupt:  # stopped by the supervisor (master.Interrupted)
            break
        except Exception as e:  # noqa: BLE001 - a failing task is its own outcome
            reply = (index, False, f"{type(e).__name__}: {e}")
        finally:
            busy[0] = False
        try:
            conn.send(reply)
        except (BrokenPipeError, OSError):
            break
    conn.close()


class _Slot:
    """One worker process, its pipe end and the task it holds (None: idle)."""

    def __init__(self, ctx, initializer):
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker, args=(child, os.getpid(), initializer),
                                daemon=True)
        self.proc.start()
        child.close()
        self.task: int | None = None

    def stop(self, sig=signal.SIGTERM) -> None:
        if self.proc.is_alive():
            try:
                os.kill(self.proc.pid, sig)
            except ProcessLookupError:
                pass


def _signal_name(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exited with code {exitcode}"


def run_tasks(
    fn: Callable[..., Any],
    tasks: Sequence[tuple],
    jobs: int = 2,
    *,
    retries: int = 1,
    initializer: Callable[[], None] | None = None,
    on_done: Callable[[int, int, TaskOutcome], None] | None = None,
    on_retry: Callable[[int, str], None] | None = None,
) -> list[TaskOutcome]:
    """Run ``fn(*tasks[i])`` on `jobs` worker processes; outcomes in task order.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled to the spawned workers), like its arguments and
        its return value.
    tasks : sequence of tuple
    jobs : int
        Worker processes (at most ``len(tasks)``).
    retries : int
        Times a task whose worker died is run again on a fresh worker (default 1).
    initializer : callable, optional
        Run once in each worker at its start (e.g. ``foilcosim.exitguard.exit_guard``).
    on_done : callable, optional
        ``on_done(i, done_count, outcome)`` in the supervisor as each task finishes.
    on_retry : callable, optional
        ``on_retry(i, reason)`` when task i is run again after its worker died.

    Raises
    ------
    PoolInterrupted
        A stop was requested (SIGINT/SIGTERM/SIGHUP handled by :func:`foilcosim.master.
        request_stop`, or KeyboardInterrupt): every worker is terminated and joined first.
    """
    from foilcosim.master import stop_requested

    n = len(tasks)
    out: list[TaskOutcome | None] = [None] * n
    attempts = [0] * n
    pending = deque(range(n))
    ctx = multiprocessing.get_context("spawn")
    slots: list[_Slot] = []
    done = 0
    try:
        slots = [_Slot(ctx, initializer) for _ in range(min(max(int(jobs), 1), n))]
        while done < n:
            signum = stop_requested()
            if signum is not None:
                raise PoolInterrupted(signum, done, n)
            for slot in slots:
                if slot.task is None and pending:
                    i = pending.popleft()
                    attempts[i] += 1
                    try:
                        slot.conn.send((i, fn, tasks[i]))
                        slot.task = i
                    except (BrokenPipeError, OSError):  # died while idle: retried below
                        pending.appendleft(i)
                        attempts[i] -= 1
                        slot.task = -1
            ready = wait([s.conn for s in slots if s.task is not None]
                         + [s.proc.sentinel for s in slots if s.task is not None],
                         timeout=_POLL)
            for k, slot in enumerate(slots):
                if slot.task is None:
                    continue
                if slot.conn in ready:
                    try:
                        i, ok, value = slot.conn.recv()
                    except (EOFError, OSError):
                        ok = None  # died while answering: handled as a death below
                    else:
                        res = TaskOutcome(ok, value if ok else None, None if ok else value,
                                          attempts[i])
                        out[i], slot.task = res, None
                        done += 1
                        if on_done is not None:
                            on_done(i, done, res)
                        continue
                if slot.proc.sentinel in ready or not slot.proc.is_alive():
                    slot.proc.join()
                    reason = f"worker {slot.proc.pid} {_signal_name(slot.proc.exitcode)}"
                    i = slot.task
                    slot.conn.close()
                    slots[k] = _Slot(ctx, initializer)
                    if i is None or i < 0:
                        continue
                    if attempts[i] <= retries:
                        pending.appendleft(i)
                        if on_retry is not None:
                            on_retry(i, reason)
                    else:
                        res = TaskOutcome(False, None, f"{reason} (after {attempts[i]} "
                                                       "attempts)", attempts[i])
                        out[i] = res
                        done += 1
                        if on_done is not None:
                            on_done(i, done, res)
    except KeyboardInterrupt as e:
        _shutdown(slots, graceful=False)
        if isinstance(e, PoolInterrupted):
            raise
        raise PoolInterrupted(signal.SIGINT, done, n) from None
    except BaseException:
        _shutdown(slots, graceful=False)
        raise
    _shutdown(slots, graceful=True)
    return list(out)


def _shutdown(slots: list[_Slot], graceful: bool) -> None:
    """Graceful: tell idle workers to leave. Otherwise SIGTERM, GRACE, SIGKILL. Join all."""
    for slot in slots:
        if graceful and slot.task is None:
            try:
                slot.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        else:
            slot.stop(signal.SIGTERM)
    deadline = _time.monotonic() + GRACE
    for slot in slots:
        slot.proc.join(max(deadline - _time.monotonic(), 0.0))
        if slot.proc.is_alive():
            slot.stop(signal.SIGKILL)
            slot.proc.join()
        slot.conn.close()
