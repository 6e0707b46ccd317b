"""The recording observers' interface, as the master calls it during :meth:`Master.run`.

An observer has ``on_start(names, units)``, ``on_sample(k, t, values)``, ``on_end(status)`` and
optionally ``set_horizon(k0, k_end, t0, h)`` (implementations: :mod:`foilcosim.observers`).
Order of the calls in one run::

    set_horizon(k0, k_end, t0, h)   # every observer that has it, before anything else
    on_start(names, units)          # names and units of the recording vector (copies)
    on_sample(k, t_k, values)       # at t_k0, then after every macro step; ``values`` is the
                                    # recording vector itself, valid only during the call
    on_end(status)                  # always, with 'ok', 'error' or 'interrupted'; an observer
                                    # failing to close is logged and the others still closed
"""

from __future__ import annotations

import logging
from collections.abc import Iterable

__all__ = ["ObserverGroup"]

_log = logging.getLogger("foilcosim.master")


class ObserverGroup:
    """The observers of one run, called in the order above."""

    def __init__(self, observers: Iterable):
        self.observers = list(observers)

    def set_horizon(self, k0: int, k_end: int, t0: float, h: float) -> None:
        """Tell every observer with ``set_horizon`` the run's steps k0..k_end of t0 + k h [s]."""
        for o in self.observers:
            horizon = getattr(o, "set_horizon", None)
            if horizon is not None:
                horizon(k0, k_end, t0, h)

    def samplers(self) -> list:
        """The bound ``on_sample`` methods (called per sample without attribute look-ups)."""
        return [o.on_sample for o in self.observers]

    def start(self, names: list[str], units: list[str | None]) -> None:
        for o in self.observers:
            o.on_start(list(names), list(units))

    def end(self, status: str) -> None:
        """``on_end(status)`` of every observer; failures are logged, not raised."""
        for o in self.observers:
            try:
                o.on_end(status)
            except Exception as e:  # noqa: BLE001 - close every observer regardless
                _log.error("observer %r failed to close: %s", o, e)
