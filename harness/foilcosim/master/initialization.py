"""The FMI 2.0 initialization sequence of every component, written out call by call.

For all components, stage by stage (each stage for every component before the next)::

    fmi2SetupExperiment(startTime = t0, no tolerance, no stop time)
    fmi2EnterInitializationMode
    set the .ssv values then the overrides (foilcosim.master.values)
    fmi2ExitInitializationMode
    read every connected output (the initial exchange)
    refresh the feedthrough components in feedthrough order (inputs set, outputs re-read)

Every ordering resolves feedthrough here (libcosim iterates its initial exchange too).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .errors import call_failure
from .fmiround import Round
from .slave import Slave
from .values import apply_values

__all__ = ["initialize_slaves"]


def initialize_slaves(slaves: Sequence[Slave], values: Mapping[str, list[tuple[Any, Any]]],
                      refresh: Sequence[Slave], t0: float) -> None:
    """Run the sequence above at t0 [s]; `values` maps component -> (ModelVariable, value).

    Raises
    ------
    SimulationError
        For the first failing call, naming its component (``Slave.failed_status`` updated).
    """
    sl = None
    try:
        for sl in slaves:
            sl.fmu.setupExperiment(tolerance=None, startTime=t0, stopTime=None)
        for sl in slaves:
            sl.fmu.enterInitializationMode()
            sl.initialized = True
        for sl in slaves:
            apply_values(sl.fmu, values[sl.name])
        for sl in slaves:
            sl.fmu.exitInitializationMode()
    except Exception as e:
        raise call_failure(sl, t0, e) from None
    exchange = [("get", sl) for sl in slaves]
    exchange += [op for sl in refresh for op in (("set", sl), ("get", sl))]
    if exchange:  # the C round of every macro step (foilcosim.master.fmiround), no doStep here
        Round.compile(exchange, exchange[0][1].signals).run(t0, 0.0)
