"""Fixed-step co-simulation master for an SSP system of FMI 2.0 co-simulation FMUs (fmpy).

One concept per module:

========================  ==========================================================
``master.py``             :class:`Master` (setup, initialize, run/step, terminate), simulate
``orderings.py``          how a macro step is ordered: Gauss-Seidel, Jacobi, Jacobi-plain
``schedule.py``           the step and feedthrough orders; when a feedthrough component is
                          refreshed
``initialization.py``     the FMI 2.0 initialization sequence, call by call
``recording.py``          the recording observers' interface (call order)
``exchange.py``           the recording vector's layout and each component's exchange buffers
``slave.py``              one FMU instance: per-step ctypes calls, logger, release
``fmufiles.py``           FMU locations, extraction folders, zip-bomb limits
``values.py``             start values (.ssv then overrides) and their type coercion
``options.py``            :class:`MasterOptions`
``timegrid.py``           t_k = t0 + k h, :func:`steps_between`
``stop.py``               stop requests from signal handlers, :class:`Interrupted`
``errors.py``             :class:`ConfigurationError`, :class:`SimulationError`
``lookup.py``             component and ``'component.variable'`` look-up with close names
========================  ==========================================================

Every public name is importable from ``foilcosim.master``. Units: times in s. No equation of
the paper (Niu et al. 2025) is computed here.
"""

from .errors import ConfigurationError, SimulationError
from .fmufiles import (
    MAX_FMU_BYTES,
    MAX_FMU_MEMBERS,
    WORKDIR_PREFIX,
    check_fmu_archive,
    clean_stale_workdirs,
    default_workdir_parent,
)
from .master import Master, simulate
from .options import MasterOptions
from .orderings import ORDERINGS, STRATEGIES, GaussSeidel, Jacobi, JacobiPlain, Ordering
from .stop import Interrupted, clear_stop, request_stop, stop_requested
from .timegrid import TIME_TOLERANCE, steps_between
from .values import coerce_value

__all__ = [
    "ConfigurationError",
    "SimulationError",
    "MasterOptions",
    "Master",
    "simulate",
    "steps_between",
    "coerce_value",
    "TIME_TOLERANCE",
    "Interrupted",
    "request_stop",
    "stop_requested",
    "clear_stop",
    "clean_stale_workdirs",
    "default_workdir_parent",
    "check_fmu_archive",
    "WORKDIR_PREFIX",
    "MAX_FMU_BYTES",
    "MAX_FMU_MEMBERS",
    "ORDERINGS",
    "STRATEGIES",
    "Ordering",
    "GaussSeidel",
    "Jacobi",
    "JacobiPlain",
]
