"""Stopping a run on a signal (SIGINT, SIGTERM, SIGHUP), between macro steps.

A signal must not be raised inside an FMU's Python code (pythonfmu would report the
KeyboardInterrupt as fmi2Fatal of that FMU). Signal handlers call :func:`request_stop` instead,
and :meth:`foilcosim.master.Master.run` checks the request between macro steps: it raises
:class:`Interrupted` (a KeyboardInterrupt), the observers are closed with 'interrupted' (a CSV
keeps what was recorded) and the master is terminated.
"""

from __future__ import annotations

__all__ = ["Interrupted", "request_stop", "stop_requested", "clear_stop"]

STOP: list[int | None] = [None]  # the signal number of a pending stop request


def request_stop(signum: int = 2) -> None:
    """Ask every running :meth:`Master.run` of this process to stop at its next macro step
    (safe in a signal handler: it only sets a flag)."""
    STOP[0] = int(signum)


def stop_requested() -> int | None:
    """The signal number of a pending stop request, or None."""
    return STOP[0]


def clear_stop() -> None:
    """Forget a stop request (a new run may start)."""
    STOP[0] = None


class Interrupted(KeyboardInterrupt):
    """A run stopped on request (:func:`request_stop`); ``signum`` and the time reached."""

    def __init__(self, signum: int, time: float):
        super().__init__(f"stopped by signal {signum} at t = {time!r} s")
        self.signum = signum
        self.time = time
