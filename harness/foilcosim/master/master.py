"""The master interface: setup, initialize, run (or step), terminate.

Call order (each stage checks its inputs and names what is wrong)::

    m = Master(system, fmus, MasterOptions(...))
    m.setup()           # resolve + read modelDescriptions, check_system, graph and ordering,
                        # validate options, extract and instantiate every FMU (logging on)
    m.initialize(t0)    # setupExperiment(t0); enterInitializationMode; .ssv values then
                        # overrides; exitInitializationMode; initial exchange (feedthrough order)
    m.run(t_stop, observers)   # records t0, then step() and records after each macro step
    m.terminate()       # terminate/freeInstance every FMU, remove the extracted files

``terminate()`` is always reached: ``run`` calls it itself when a step fails, ``simulate`` and
``with Master(...)`` call it on every exit. A failing FMU call becomes
:class:`~foilcosim.master.errors.SimulationError`.

Time base (integer, :mod:`foilcosim.master.timegrid`): t_k = t0 + k h with integer k, never
accumulated. The macro step's order of FMU calls is a strategy object
(:mod:`foilcosim.master.orderings`); the recording vector and the exchange buffers are laid out
by :mod:`foilcosim.master.exchange`.

Recording: observers receive the recording vector at t0 after initialization and after every
macro step (see :mod:`foilcosim.observers`). A stop request (:mod:`foilcosim.master.stop`) is
checked between macro steps.

Units: times in s. No equation of the paper (Niu et al. 2025) is computed here.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..ssd import System, check_system, connection_exchanges
from .errors import ConfigurationError, SimulationError
from .exchange import plan_exchange
from .fmufiles import check_fmu_archive, make_workdir, read_model_descriptions, resolver
from .initialization import initialize_slaves
from .lookup import find_slave, find_variable
from .options import MasterOptions
from .orderings import STRATEGIES, Ordering
from .recording import ObserverGroup
from .schedule import compile_schedule, order_system
from .slave import Slave
from .stop import STOP, Interrupted
from .timegrid import check_start_time, check_step_size, steps_between
from .values import start_values

__all__ = ["Master", "simulate"]


class Master:
    """Fixed-step master (Gauss-Seidel or Jacobi) running an SSP system on fmpy ``FMU2Slave``.

    Parameters
    ----------
    system : foilcosim.ssd.System
    fmus : mapping, callable, path or None
        Where the FMUs are: a mapping ``source -> FMU file``, a callable ``source -> FMU file``,
        a folder (sources relative to it) or a ``.ssp`` archive (sources extracted from it).
        None: ``system.origin`` (the archive or folder the system was read from).
    options : MasterOptions, optional

    Notes
    -----
    Call order: :meth:`setup`, :meth:`initialize`, then :meth:`run` (or :meth:`step`), and
    :meth:`terminate` (idempotent; also on errors). ``with Master(...) as m`` calls
    :meth:`setup` on entry and :meth:`terminate` on exit.
    """

    def __init__(
        self,
        system: System,
        fmus: Mapping[str, Any] | Callable[[str], Any] | str | Path | None = None,
        options: MasterOptions | None = None,
    ):
        self.system = system
        self.options = options if options is not None else MasterOptions()
        self._fmus = fmus if fmus is not None else system.origin
        self._slaves: list[Slave] = []
        self._by_name: dict[str, Slave] = {}
        self._ordering: Ordering | None = None
        self._workdir: Path | None = None
        self._set_up = False
        self._initialized = False
        self._terminated = False
        self._k = 0
        self._t0 = 0.0
        self._h = 0.0
        self.names: list[str] = []
        self.units: list[str | None] = []
        self.step_order: list[str] = []
        self.feedthrough_ports: list[tuple[str, str]] = []
        self.schedule: list[str] = []

    # context manager ---------------------------------------------------------------------

    def __enter__(self) -> Master:
        if not self._set_up:
            self.setup()
        return self

    def __exit__(self, *exc) -> None:
        self.terminate()

    # properties -------------------------------------------------------------------------

    @property
    def step_size(self) -> float:
        """Macro step h [s] (after setup)."""
        return self._h

    @property
    def k(self) -> int:
        """Number of macro steps done since initialization."""
        return self._k

    @property
    def time(self) -> float:
        """Current communication point t_k = t0 + k h [s]."""
        return self._t0 + self._k * self._h

    @property
    def workdir(self) -> Path | None:
        """The temporary folder holding the extracted FMUs (removed by terminate)."""
        return self._workdir

    @property
    def values(self) -> np.ndarray:
        """The recording vector (``names`` order) at the current communication point (a copy)."""
        return self._signals.copy()

    def logs(self, component: str) -> list[tuple[int, str, str]]:
        """Messages logged by `component`: (status, category, message), oldest first."""
        return list(find_slave(self._by_name, component).logs)

    def get(self, name: str) -> Any:
        """Read the current value of ``'component.variable'`` from its FMU."""
        sl, v = find_variable(self._by_name, name, "get")
        return sl.get(v)

    # setup ---------------------------------------------------------------------------

    def setup(self) -> None:
        """Resolve and check the FMUs, order the system, instantiate every FMU.

        Raises
        ------
        ConfigurationError
            Missing FMU, bad options, unknown override/record names or wrong value types.
        foilcosim.ssd.SspError
            System inconsistent with the FMUs' model descriptions.
        foilcosim.graph.AlgebraicLoopError
            A cycle of direct feedthrough.
        SimulationError
            An FMU cannot be loaded or instantiated.
        """
        if self._set_up or self._terminated:
            raise ConfigurationError("Master.setup: already set up (or terminated)")
        try:
            self._setup()
        except BaseException:
            self.terminate()
            raise
        self._set_up = True

    def _setup(self) -> None:
        import fmpy

        opts = self.options
        self._workdir = make_workdir(opts.workdir)
        mds, paths = read_model_descriptions(self.system, resolver(self._fmus, self._workdir))
        check_system(self.system, mds, file=self.system.origin)
        self._exchanges = connection_exchanges(self.system, mds, file=self.system.origin)
        self._deps, self.feedthrough_ports, self.step_order = order_system(
            self.system, mds, opts.order)
        self._h = self._step_size()
        for comp in self.system.components:
            sl = Slave(comp, mds[comp.name], paths[comp.source], opts.log_capacity)
            sl.feedthrough = any(self._deps[comp.name].values())
            self._slaves.append(sl)
            self._by_name[comp.name] = sl
        self._values = start_values(self.system, self._by_name, opts.overrides)
        self.names, self.units, self._signals = plan_exchange(
            self.system, self._slaves, self._by_name, self._exchanges, opts.record)
        plan = compile_schedule(self.system, self._slaves, self._by_name, self._deps,
                                self.feedthrough_ports, self.step_order)
        self._ordering = STRATEGIES[opts.ordering](self._slaves, plan)
        self.schedule = self._ordering.schedule

        extracted: dict[str, str] = {}
        for i, sl in enumerate(self._slaves):
            if sl.source not in extracted:
                target = self._workdir / f"fmu{i}_{sl.md.coSimulation.modelIdentifier}"
                check_fmu_archive(sl.fmu_path)
                extracted[sl.source] = fmpy.extract(str(sl.fmu_path), unzipdir=str(target))
            sl.instantiate(extracted[sl.source])
            sl.bind(self._signals)
        self._ordering.prepare()

    def _step_size(self) -> float:
        """h [s]: MasterOptions.step_size, else the SSD's OSP baseStepSize."""
        h = self.options.step_size
        return check_step_size(self.system.experiment.step_size if h is None else h)

    # initialization -------------------------------------------------------------------

    def initialize(self, start_time: float | None = None) -> None:
        """Initialize every FMU and exchange the initial values.

        FMI 2.0 sequence per component: setupExperiment(startTime=t0, no stop time),
        enterInitializationMode, set the ``.ssv`` values then the overrides,
        exitInitializationMode. Then every connected output is read and the feedthrough
        components are refreshed in feedthrough order.

        Parameters
        ----------
        start_time : float, optional
            t0 [s]; default: the SSD's DefaultExperiment startTime.

        Raises
        ------
        SimulationError
            If an FMU call fails (the master is then terminated).
        """
        if not self._set_up or self._initialized or self._terminated:
            raise ConfigurationError(
                "Master.initialize: call setup() first, and initialize only once"
            )
        t0 = self.system.experiment.start_time if start_time is None else start_time
        self._t0 = check_start_time(t0)
        try:
            initialize_slaves(self._slaves, self._values, self._ordering.refresh_init, self._t0)
        except SimulationError:
            self.terminate()
            raise
        self._k = 0
        self._initialized = True

    # stepping -------------------------------------------------------------------------

    def step(self) -> float:
        """Do one macro step t_k -> t_k+1; return t_k+1 [s].

        Raises
        ------
        SimulationError
            If an FMU call fails (the master is then terminated).
        """
        if not self._initialized or self._terminated:
            raise ConfigurationError("Master.step: call initialize() first (and not after "
                                     "terminate())")
        try:
            self._ordering.round(self._t0 + self._k * self._h, self._h)
        except SimulationError:
            self.terminate()
            raise
        self._k += 1
        return self.time

    def run(self, stop_time: float | None = None, observers: Sequence[Any] = ()) -> float:
        """Step to `stop_time`, recording at the current point and after every macro step.

        Parameters
        ----------
        stop_time : float, optional
            [s]; default the SSD's DefaultExperiment stopTime. Must be t0 + n h (see
            :func:`steps_between`).
        observers : sequence
            Objects with ``on_start(names, units)``, ``on_sample(k, t, values)``,
            ``on_end(status)`` and optionally ``set_horizon(k0, k_end, t0, h)``, called as
            :mod:`foilcosim.master.recording` states (:mod:`foilcosim.observers`).

        Returns
        -------
        float
            The time reached [s].

        Raises
        ------
        SimulationError
            If an FMU fails: the observers are closed with 'error' and the master terminated.
        """
        if not self._initialized or self._terminated:
            raise ConfigurationError("Master.run: call initialize() first (and not after "
                                     "terminate())")
        n_end = self._stop_steps(stop_time)
        group = ObserverGroup(observers)
        group.set_horizon(self._k, n_end, self._t0, self._h)
        samplers = group.samplers()
        status = "ok"
        try:
            group.start(self.names, self.units)
            self._loop(n_end, samplers)
        except BaseException as e:
            status = "interrupted" if isinstance(e, KeyboardInterrupt) else "error"
            raise
        finally:
            group.end(status)
            if status != "ok":
                self.terminate()
        return self.time

    def _stop_steps(self, stop_time: float | None) -> int:
        """n_end with t0 + n_end h = `stop_time` (default: the SSD's), not before t_k."""
        stop = self.system.experiment.stop_time if stop_time is None else stop_time
        if stop is None:
            raise ConfigurationError("Master.run: no stop time given and none in the SSD")
        n_end = steps_between(self._t0, float(stop), self._h)
        if n_end < self._k:
            raise ConfigurationError(
                f"Master.run: stop time {stop!r} s lies before the current time {self.time!r} s"
            )
        return n_end

    def _loop(self, n_end: int, samplers: list) -> None:
        """Sample at t_k, then step and sample until k = n_end (a stop request between)."""
        round_ = self._ordering.round
        sig, t0, h = self._signals, self._t0, self._h
        k = self._k
        for s in samplers:
            s(k, t0 + k * h, sig)
        stop = STOP
        while k < n_end:
            if stop[0] is not None:  # a signal arrived: stop between macro steps
                raise Interrupted(stop[0], t0 + k * h)
            round_(t0 + k * h, h)
            k += 1
            self._k = k
            tk = t0 + k * h
            for s in samplers:
                s(k, tk, sig)

    # termination ---------------------------------------------------------------------

    def terminate(self) -> None:
        """Terminate and free every FMU and remove the extracted files (idempotent).

        FMUs that failed with status error are only freed (FMI 2.0 forbids fmi2Terminate
        then); FMUs that failed with status fatal are neither terminated nor freed (freeing a
        pythonfmu FMU after a fatal exception crashes the process); failures while terminating
        are logged, not raised (:meth:`Slave.release`).
        """
        if self._terminated:
            return
        self._terminated = True
        for sl in reversed(self._slaves):
            sl.release()
        if self._workdir is not None:
            shutil.rmtree(self._workdir, ignore_errors=True)


def simulate(
    system: System,
    fmus: Mapping[str, Any] | Callable[[str], Any] | str | Path | None = None,
    options: MasterOptions | None = None,
    *,
    start_time: float | None = None,
    stop_time: float | None = None,
    observers: Sequence[Any] = (),
    memory: bool = True,
) -> dict[str, np.ndarray]:
    """Set up, initialize, run and terminate a system in one call.

    Parameters
    ----------
    system, fmus, options
        As for :class:`Master`.
    start_time, stop_time : float, optional
        [s]; defaults from the SSD's DefaultExperiment.
    observers : sequence
        Extra observers (e.g. a CsvRecorder or ProgressBar).
    memory : bool
        Keep every sample in memory and return it (default). False: only the `observers` see
        the samples (memory independent of the run length, e.g. streaming to a CSV) and the
        result is ``{}``.

    Returns
    -------
    dict
        ``'time'`` and every recorded ``'component.variable'`` -> numpy array.
    """
    from ..observers import MemoryRecorder

    rec = MemoryRecorder() if memory else None
    master = Master(system, fmus, options)
    try:
        master.setup()
        master.initialize(start_time)
        master.run(stop_time, [rec, *observers] if rec is not None else list(observers))
    finally:
        master.terminate()
    return rec.as_dict() if rec is not None else {}
