"""The master's two errors, and the translation of a failed FMU call into one.

:class:`ConfigurationError` is raised before anything runs (a system, option, override or record
request that cannot be run as given); :class:`SimulationError` when an FMU call fails (fmpy's
``FMICallException``: status discard, error or fatal), carrying the component, the simulation
time [s], the FMI function and the messages the FMU logged with status error.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["ConfigurationError", "SimulationError", "call_failure", "STATUS"]

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
"""fmi2Status names by code."""


class ConfigurationError(ValueError):
    """A system, option, override or record request that cannot be run as given."""


class SimulationError(RuntimeError):
    """An FMU call failed.

    Attributes
    ----------
    component : str
        Component (FMU instance) name.
    time : float or None
        Simulation time [s] of the failing call (t_k of the macro step, t0 during
        initialization, None before initialization).
    function : str
        The FMI function, e.g. ``'fmi2DoStep'``.
    status : str
        ``'discard'``, ``'error'``, ``'fatal'`` (or ``'exception'`` for a failure inside fmpy).
    messages : list of str
        What the FMU logged with status error or fatal (if nothing, its last messages).
    """

    def __init__(
        self,
        component: str,
        time: float | None,
        function: str,
        status: str,
        messages: Sequence[str],
        detail: str | None = None,
    ):
        self.component = component
        self.time = time
        self.function = function
        self.status = status
        self.messages = list(messages)
        when = "before initialization" if time is None else f"at t = {time!r} s"
        text = f"component {component!r}: {function} failed {when} (status {status})"
        if detail:
            text += f": {detail}"
        if self.messages:
            text += "; FMU log: " + " | ".join(self.messages)
        else:
            text += "; the FMU logged nothing"
        super().__init__(text)


def call_failure(sl, t: float | None, e: Exception) -> SimulationError:
    """The SimulationError for exception `e` of a call into slave `sl` (or None) at time `t`.

    Records the worst FMI status on ``sl.failed_status`` (terminate() decides from it whether
    the instance may still be terminated and freed).
    """
    status_code = getattr(e, "status", None)
    if sl is not None and status_code is not None:
        sl.failed_status = max(sl.failed_status, int(status_code))
    status = STATUS[status_code] if status_code in range(6) else "exception"
    function = getattr(e, "function", type(e).__name__)
    name = sl.name if sl is not None else "?"
    messages = sl.messages() if sl is not None else []
    detail = None if status_code is not None else str(e)
    return SimulationError(name, t, function, status, messages, detail)
