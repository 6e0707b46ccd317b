"""Fixed-step co-simulation master for an SSP system of FMI 2.0 co-simulation FMUs (fmpy).

Call order (each stage checks its inputs and names what is wrong)::

    m = Master(system, fmus, MasterOptions(...))
    m.setup()           # resolve + read modelDescriptions, check_system, graph and ordering,
                        # validate options, extract and instantiate every FMU (logging on)
    m.initialize(t0)    # setupExperiment(t0); enterInitializationMode; .ssv values then
                        # overrides; exitInitializationMode; initial exchange (feedthrough order)
    m.run(t_stop, observers)   # records t0, then step() and records after each macro step
    m.terminate()       # terminate/freeInstance every FMU, remove the extracted files

``terminate()`` is always reached: ``run`` calls it itself when a step fails, ``simulate`` and
``with Master(...)`` call it on every exit. A failing FMU call (fmpy's ``FMICallException``:
status discard, error or fatal) becomes :class:`SimulationError` carrying the component, the
simulation time, the FMI function and the messages the FMU logged with status error.

Time base (integer): t_k = t0 + k h with integer k, never accumulated. A run to t_stop takes
n = round((t_stop - t0)/h) steps and requires |n h - (t_stop - t0)| <= 1e-9 max(|t_stop - t0|, h).

Macro step k (t_k -> t_k+1), Gauss-Seidel (default). Components are stepped in
:func:`foilcosim.graph.gauss_seidel_order`; each step sets the component's inputs from the latest
outputs of its drivers (drivers already stepped in this round give t_k+1 values, the others
t_k values), calls doStep(t_k, h) and reads its outputs. A direct-feedthrough component F
(an output depending on an input) is "refreshed" (inputs set, outputs re-read, no doStep)
whenever a component that reads F's outputs is about to step and one of F's drivers has changed
since F's outputs were read; so a chain through a feedthrough component has no extra delay
wherever F sits in the order. At the end of the round every feedthrough component whose drivers
changed after its last read is refreshed as well, so recorded outputs are consistent.

Jacobi: every component's inputs are set from the outputs at t_k, every component steps, all
outputs are read, then the feedthrough components are refreshed in feedthrough order. So every
connection delays by one macro step except those through direct feedthrough, which are resolved
at each communication point.

Jacobi-plain: Jacobi without the feedthrough refresh after a step (the initial exchange still
resolves feedthrough, as libcosim's iterated initialization does): outputs are read only after
doStep, so a chain through a feedthrough component is delayed like any other connection. This
is libcosim's fixed-step algorithm; on our SSP archives and on archives around C FMUs the two
give bit-identical results (tests/system/test_libcosim.py, tests/system/test_any_ssp.py).

Example, Counter (y_k = k) -> Integrator (x_k+1 = x_k + h u): Gauss-Seidel gives
x_n = h n (n + 1)/2 (the integrator sees y_k+1), Jacobi x_n = h n (n - 1)/2 (it sees y_k).

Recording: every connected output (and every variable named in ``MasterOptions.record``) is read
into one float64 vector; observers receive it at t0 after initialization and after every macro
step (see :mod:`foilcosim.observers`). Integers and Booleans are recorded as floats.

Per-step cost: per component one fmi2SetReal (inputs gathered with one ``numpy.take``), one
fmi2DoStep and one fmi2GetReal writing straight into the recording vector; value references and
buffers are precomputed ctypes arrays; no dict look-ups in the loop. When all exchanged values are
Real, the Gauss-Seidel round runs over one flat list of the bound calls and their arguments
(``Master._compile_gs_fast``), in C where it can (foilcosim.gsround: one ctypes call per macro
step); bench/fmi_breakdown.py splits the per-step cost into the master, the FMI call bridge, the
FMU base and the components.

Stopping (issue 11): a signal must not be raised inside an FMU's Python code (pythonfmu would
report the KeyboardInterrupt as fmi2Fatal of that FMU). Signal handlers call :func:`request_stop`
instead, and :meth:`Master.run` checks the request between macro steps: it raises
:class:`Interrupted` (a KeyboardInterrupt), the observers are closed with 'interrupted' (a CSV
keeps what was recorded) and the master is terminated. Temporary extraction folders are named
``foilcosim-<pid>-*``; :func:`clean_stale_workdirs` (called at every setup) removes those of
processes that no longer exist (a run killed with SIGKILL cannot clean up after itself).

Units: times in s. No equation of the paper (Niu et al. 2025) is computed here (issue 6).
"""

from __future__ import annotations

import collections
import ctypes
import difflib
import logging
import math
import numbers
import os
import re
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.fmi1 import FMICallException

from .graph import (
    feedthrough_order,
    gauss_seidel_order,
    normalize_dependencies,
    output_dependencies,
)
from .gsround import NativeRound
from .ssd import Component, System, _safe_member, check_system, connection_exchanges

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
]

_log = logging.getLogger(__name__)

TIME_TOLERANCE = 1e-9
"""Relative tolerance of the stop time against t0 + n h (see :func:`steps_between`)."""

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_LOG_LEVEL = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL,
              logging.INFO)
_INT32 = (-(2**31), 2**31 - 1)
ORDERINGS = ("gauss-seidel", "jacobi", "jacobi-plain")
_LEAKED: list = []  # FMU objects deliberately never freed (after fmi2Fatal), kept referenced
_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


WORKDIR_PREFIX = "foilcosim-"
_STOP: list[int | None] = [None]  # the signal number of a pending stop request


def request_stop(signum: int = 2) -> None:
    """Ask every running :meth:`Master.run` of this process to stop at its next macro step
    (safe in a signal handler: it only sets a flag)."""
    _STOP[0] = int(signum)


def stop_requested() -> int | None:
    """The signal number of a pending stop request, or None."""
    return _STOP[0]


def clear_stop() -> None:
    """Forget a stop request (a new run may start)."""
    _STOP[0] = None


class Interrupted(KeyboardInterrupt):
    """A run stopped on request (:func:`request_stop`); ``signum`` and the time reached."""

    def __init__(self, signum: int, time: float):
        super().__init__(f"stopped by signal {signum} at t = {time!r} s")
        self.signum = signum
        self.time = time


MAX_FMU_BYTES = 512 * 2**20
"""[bytes] largest FMU taken from an .ssp archive, and largest total of the files unpacked from
one FMU (ours: 0.3-1 MB each). Checked on the sizes the zip declares before anything is written;
zipfile enforces them (it stops there and checks the CRC)."""
MAX_FMU_MEMBERS = 10_000  # files in one FMU


def check_fmu_archive(path: str | os.PathLike) -> None:
    """ConfigurationError if the FMU at `path` would unpack to more than MAX_FMU_BYTES or
    MAX_FMU_MEMBERS files (a zip bomb), or is not a zip archive."""
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
    except (zipfile.BadZipFile, OSError) as e:
        raise ConfigurationError(f"FMU {path}: not a readable zip archive: {e}") from None
    total = sum(i.file_size for i in infos)
    if len(infos) > MAX_FMU_MEMBERS or total > MAX_FMU_BYTES:
        raise ConfigurationError(
            f"FMU {path}: {len(infos):,} files, {total:,} bytes uncompressed; the limits are "
            f"{MAX_FMU_MEMBERS:,} files and {MAX_FMU_BYTES:,} bytes (refused unextracted)")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


def default_workdir_parent() -> str | None:
    """Where FMUs are extracted when ``MasterOptions.workdir`` is not given: ``/dev/shm``
    (tmpfs: extracting and removing an FMU folder there costs about 2 ms instead of 50-130 ms
    on a disk with discard, measured) when it is a writable folder and ``TMPDIR`` is not set;
    else None, the system's temp dir (``TMPDIR`` is always honoured)."""
    shm = "/dev/shm"
    if "TMPDIR" not in os.environ and os.path.isdir(shm) and os.access(shm, os.W_OK | os.X_OK):
        return shm
    return None


def clean_stale_workdirs(parent: str | os.PathLike | None = None) -> list[Path]:
    """Remove ``foilcosim-<pid>-*`` folders in `parent` (default: the temp dir) whose process
    is gone; returns the removed paths. Folders of live processes are never touched."""
    root = Path(parent) if parent is not None else Path(tempfile.gettempdir())
    removed = []
    pattern = re.compile(rf"^{re.escape(WORKDIR_PREFIX)}(\d+)-")
    try:
        entries = list(root.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m is None or int(m.group(1)) == os.getpid() or _pid_alive(int(m.group(1))):
            continue
        try:
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
                removed.append(entry)
        except OSError:
            pass
    return removed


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


@dataclass
class MasterOptions:
    """Options of a run.

    Parameters
    ----------
    step_size : float, optional
        Macro (communication) step [s]; default: the SSD's OSP ``baseStepSize``.
    ordering : {'gauss-seidel', 'jacobi', 'jacobi-plain'}
        Master algorithm (module docstring).
    order : sequence of str, optional
        Explicit Gauss-Seidel step order (a permutation of the components).
    overrides : mapping
        ``'component.variable'`` -> value, applied after the ``.ssv`` values. Reals take numbers
        or numeric strings, Integers ints or integer strings, Booleans bools or
        'true'/'false'/'1'/'0', Strings str.
    record : sequence of str
        ``'component.variable'`` to record in addition to every connected output.
    workdir : str, optional
        Folder in which a temporary extraction folder is made (default:
        :func:`default_workdir_parent`, tmpfs where available, else the system's temp dir).
    log_capacity : int
        Messages kept per component (older ones are dropped; error messages are kept apart).
    """

    step_size: float | None = None
    ordering: str = "gauss-seidel"
    order: Sequence[str] | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    record: Sequence[str] = ()
    workdir: str | None = None
    log_capacity: int = 1000

    def __post_init__(self):
        if self.ordering not in ORDERINGS:
            raise ConfigurationError(
                f"MasterOptions.ordering: {self.ordering!r} not in {ORDERINGS}"
            )
        if not isinstance(self.log_capacity, int) or self.log_capacity < 1:
            raise ConfigurationError(
                f"MasterOptions.log_capacity: {self.log_capacity!r}; a positive int is required"
            )
        if isinstance(self.record, str):
            self.record = [self.record]


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """Number of macro steps n with t0 + n h = t_stop.

    Parameters
    ----------
    start_time, stop_time, step_size : float
        [s]; ``step_size > 0``.

    Returns
    -------
    int
        n = round((t_stop - t0)/h).

    Raises
    ------
    ConfigurationError
        If t_stop < t0 or t_stop - t0 is not n h within ``TIME_TOLERANCE`` relative.
    """
    span = stop_time - start_time
    if not (math.isfinite(span) and span >= 0):
        raise ConfigurationError(
            f"stop time {stop_time!r} s: must be finite and >= the start time {start_time!r} s"
        )
    n = round(span / step_size)
    if abs(n * step_size - span) > TIME_TOLERANCE * max(abs(span), step_size):
        raise ConfigurationError(
            f"stop time {stop_time!r} s: stop - start = {span!r} s is not an integer multiple of "
            f"the step {step_size!r} s (nearest: {n} steps = {start_time + n * step_size!r} s; "
            f"relative tolerance {TIME_TOLERANCE})"
        )
    return n


def coerce_value(value: Any, vtype: str, name: str) -> Any:
    """Convert `value` to the Python value of FMI type `vtype`, or raise.

    Parameters
    ----------
    value : object
    vtype : {'Real', 'Integer', 'Boolean', 'String', 'Enumeration'}
    name : str
        ``'component.variable'`` for the message.

    Returns
    -------
    float, int, bool or str

    Raises
    ------
    ConfigurationError
        Naming the variable, the value and what is accepted.
    """
    if vtype == "Real":
        v = None
        if isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_):
            v = float(value)
        elif isinstance(value, str):
            try:
                v = float(value.strip())
            except ValueError:
                v = None
        if v is None:
            raise ConfigurationError(f"{name}: {value!r} is not a number (the variable is Real)")
        if not math.isfinite(v):
            raise ConfigurationError(f"{name}: {value!r} is not finite (the variable is Real)")
        return v
    if vtype in ("Integer", "Enumeration"):
        v = None
        if isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_):
            v = int(value)
        elif isinstance(value, str):
            try:
                v = int(value.strip())
            except ValueError:
                v = None
        if v is None:
            raise ConfigurationError(
                f"{name}: {value!r} is not an integer (the variable is {vtype}; give an int)"
            )
        if not _INT32[0] <= v <= _INT32[1]:
            raise ConfigurationError(f"{name}: {v} outside the 32-bit range {_INT32}")
        return v
    if vtype == "Boolean":
        if isinstance(value, bool | np.bool_):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
            return value.strip().lower() in _TRUE
        raise ConfigurationError(
            f"{name}: {value!r} is not a bool (the variable is Boolean; give True/False or "
            "'true'/'false')"
        )
    if vtype == "String":
        if isinstance(value, str):
            return value
        raise ConfigurationError(f"{name}: {value!r} is not a str (the variable is String)")
    raise ConfigurationError(f"{name}: variables of type {vtype} cannot be set")


def _close_names(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=5, cutoff=0.6)
    return f"; close names: {', '.join(close)}" if close else ""


class _Slave:
    """One FMU instance: its model description, fmpy object, logs and exchange plan."""

    def __init__(self, comp: Component, md, fmu_path: Path, log_capacity: int):
        self.name = comp.name
        self.source = comp.source
        self.md = md
        self.fmu_path = fmu_path
        self.variables = {v.name: v for v in md.modelVariables}
        self.logs: collections.deque = collections.deque(maxlen=log_capacity)
        self.errors: collections.deque = collections.deque(maxlen=100)
        self.fmu = None
        self.callbacks = None
        self.instantiated = False
        self.initialized = False
        self.failed_status = -1
        self.feedthrough = False
        # exchange plan (filled by Master._plan)
        self.n_in_real = self.n_in_int = self.n_in_bool = 0
        self.n_out_real = self.n_out_int = self.n_out_bool = 0

    # the per-step operations -------------------------------------------------------------

    def bind(self, signals: np.ndarray) -> None:
        """Precompute the ctypes arguments of the exchange (after instantiate).

        The raw ctypes functions fmpy loaded (``FMU2Slave._functions``) are called directly,
        checking the status here (> warning raises ``FMICallException`` like fmpy does): this
        skips fmpy's per-call Python wrapper, about a third of the per-step cost.
        """
        f = self.fmu
        self._c = f.component
        raw = getattr(f, "_functions", {})
        required = ("fmi2SetReal", "fmi2GetReal", "fmi2SetInteger", "fmi2GetInteger",
                    "fmi2SetBoolean", "fmi2GetBoolean", "fmi2DoStep")
        if all(name in raw for name in required):
            get = raw.__getitem__
        else:  # another fmpy version: fall back to the checked wrappers
            def get(name):
                return getattr(f, name)
        self._setReal, self._getReal = get("fmi2SetReal"), get("fmi2GetReal")
        self._setInteger, self._getInteger = get("fmi2SetInteger"), get("fmi2GetInteger")
        self._setBoolean, self._getBoolean = get("fmi2SetBoolean"), get("fmi2GetBoolean")
        self._doStep = get("fmi2DoStep")
        self.signals = signals
        dptr = ctypes.POINTER(ctypes.c_double)
        base = signals.ctypes.data
        self.out_real_ptr = ctypes.cast(ctypes.c_void_p(base + 8 * self.out_start), dptr)
        self.in_real_ptr = self.in_real_buf.ctypes.data_as(dptr)
        self._take = signals.take

    def set_inputs(self) -> None:
        if self.n_in_real:
            self._take(self.in_real_src, out=self.in_real_buf)
            if self.in_real_scale is not None:
                np.multiply(self.in_real_buf, self.in_real_scale[0], out=self.in_real_buf)
                np.add(self.in_real_buf, self.in_real_scale[1], out=self.in_real_buf)
            s = self._setReal(self._c, self.in_real_vr, self.n_in_real, self.in_real_ptr)
            if s > 1:
                raise FMICallException("fmi2SetReal", s)
        if self.n_in_int:
            arr = self.in_int_arr
            for i, v in enumerate(self.signals[self.in_int_src].tolist()):
                arr[i] = self.in_int_map[i].get(int(v), int(v))
            s = self._setInteger(self._c, self.in_int_vr, self.n_in_int, arr)
            if s > 1:
                raise FMICallException("fmi2SetInteger", s)
        if self.n_in_bool:
            arr = self.in_bool_arr
            for i, v in enumerate(self.signals[self.in_bool_src].tolist()):
                arr[i] = 1 if self.in_bool_map[i].get(bool(v), bool(v)) else 0
            s = self._setBoolean(self._c, self.in_bool_vr, self.n_in_bool, arr)
            if s > 1:
                raise FMICallException("fmi2SetBoolean", s)

    def read_outputs(self) -> None:
        if self.n_out_real:
            s = self._getReal(self._c, self.out_real_vr, self.n_out_real, self.out_real_ptr)
            if s > 1:
                raise FMICallException("fmi2GetReal", s)
        if self.n_out_int:
            s = self._getInteger(self._c, self.out_int_vr, self.n_out_int, self.out_int_arr)
            if s > 1:
                raise FMICallException("fmi2GetInteger", s)
            self.signals[self.out_int_slice] = self.out_int_view
        if self.n_out_bool:
            s = self._getBoolean(self._c, self.out_bool_vr, self.n_out_bool, self.out_bool_arr)
            if s > 1:
                raise FMICallException("fmi2GetBoolean", s)
            self.signals[self.out_bool_slice] = self.out_bool_view

    def do_step(self, t: float, h: float) -> None:
        s = self._doStep(self._c, t, h, 1)
        if s > 1:
            raise FMICallException("fmi2DoStep", s)

    # logging ---------------------------------------------------------------------------

    def make_logger(self):
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        logs, errors = self.logs, self.errors
        pylog = logging.getLogger(f"foilcosim.fmu.{self.name}")

        def logger(env, instance, status, category, message):
            try:
                text = message.decode("utf-8", "replace") if message else ""
                cat = category.decode("utf-8", "replace") if category else ""
                s = int(status)
                logs.append((s, cat, text))
                if s >= 3:
                    errors.append(text)
                if s >= 1:
                    pylog.log(_LOG_LEVEL[s] if 0 <= s < 6 else logging.ERROR, "%s", text)
            except Exception:  # noqa: BLE001 - nothing may escape into the C caller
                pass

        return fmi2CallbackLoggerTYPE(logger)

    def messages(self) -> list[str]:
        if self.errors:
            return list(self.errors)
        return [f"[{_STATUS[s] if 0 <= s < 6 else s}] {t}" for s, _, t in list(self.logs)[-5:]]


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
        self._slaves: list[_Slave] = []
        self._by_name: dict[str, _Slave] = {}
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
        return list(self._slave(component).logs)

    def get(self, name: str) -> Any:
        """Read the current value of ``'component.variable'`` from its FMU."""
        sl, v = self._variable(name, "get")
        fmu = sl.fmu
        getter = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Enumeration": fmu.getInteger,
                  "Boolean": fmu.getBoolean, "String": fmu.getString}[v.type]
        value = getter([v.valueReference])[0]
        if v.type == "Boolean":
            return bool(value)
        if v.type == "String":
            return value.decode("utf-8") if isinstance(value, bytes) else value
        return value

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
        from fmpy import read_model_description

        opts = self.options
        parent = opts.workdir if opts.workdir is not None else default_workdir_parent()
        if parent is not None:
            Path(parent).mkdir(parents=True, exist_ok=True)
        clean_stale_workdirs(parent)
        self._workdir = Path(tempfile.mkdtemp(prefix=f"{WORKDIR_PREFIX}{os.getpid()}-",
                                              dir=parent))
        resolve = self._resolver()
        mds: dict[str, Any] = {}
        paths: dict[str, Path] = {}
        md_by_source: dict[str, Any] = {}
        for comp in self.system.components:
            if comp.source not in paths:
                path = Path(resolve(comp.source))
                if not path.is_file():
                    raise ConfigurationError(
                        f"component {comp.name!r}: FMU {comp.source!r} not found at {path}"
                    )
                paths[comp.source] = path
                try:
                    md_by_source[comp.source] = read_model_description(str(path))
                except Exception as e:
                    raise ConfigurationError(
                        f"component {comp.name!r}: cannot read the modelDescription of {path}: {e}"
                    ) from None
            md = md_by_source[comp.source]
            if md.coSimulation is None:
                raise ConfigurationError(
                    f"component {comp.name!r}: {comp.source} has no CoSimulation interface"
                )
            mds[comp.name] = md
        check_system(self.system, mds, file=self.system.origin)
        self._exchanges = connection_exchanges(self.system, mds, file=self.system.origin)
        deps = {name: output_dependencies(md) for name, md in mds.items()}
        self._deps = normalize_dependencies(self.system, deps)
        self.feedthrough_ports = feedthrough_order(self.system, self._deps)
        try:
            self.step_order = gauss_seidel_order(self.system, self._deps, opts.order)
        except ValueError as e:
            raise ConfigurationError(f"MasterOptions.order: {e}") from None

        h = opts.step_size if opts.step_size is not None else self.system.experiment.step_size
        if h is None:
            raise ConfigurationError(
                "step size: neither MasterOptions.step_size nor the SSD's OSP baseStepSize is set"
            )
        if isinstance(h, bool) or not isinstance(h, numbers.Real) or not (
            math.isfinite(h) and h > 0
        ):
            raise ConfigurationError(f"step size {h!r}: a positive finite number of s is required")
        self._h = float(h)

        for comp in self.system.components:
            sl = _Slave(comp, mds[comp.name], paths[comp.source], opts.log_capacity)
            sl.feedthrough = any(self._deps[comp.name].values())
            self._slaves.append(sl)
            self._by_name[comp.name] = sl
        self._values = self._start_values()
        self._plan()

        extracted: dict[str, str] = {}
        for i, sl in enumerate(self._slaves):
            if sl.source not in extracted:
                target = self._workdir / f"fmu{i}_{sl.md.coSimulation.modelIdentifier}"
                check_fmu_archive(sl.fmu_path)
                extracted[sl.source] = fmpy.extract(str(sl.fmu_path), unzipdir=str(target))
            self._instantiate(sl, extracted[sl.source])
            sl.bind(self._signals)

    def _resolver(self) -> Callable[[str], Any]:
        fmus = self._fmus
        if fmus is None:
            raise ConfigurationError(
                "no FMU location: pass fmus= (mapping, folder or .ssp) or read the system with "
                "read_ssp so that system.origin is set"
            )
        if callable(fmus):
            return fmus
        if isinstance(fmus, Mapping):
            def from_mapping(source: str):
                if source not in fmus:
                    raise ConfigurationError(
                        f"no FMU given for source {source!r}; given: {sorted(fmus)}"
                    )
                return fmus[source]
            return from_mapping
        path = Path(fmus)
        if path.is_file() and zipfile.is_zipfile(path):
            target = self._workdir / "ssp"

            def from_archive(source: str):
                member = _safe_member(source, "component source", str(path))
                with zipfile.ZipFile(path) as zf:
                    if member not in zf.namelist():
                        raise ConfigurationError(f"{path}: no member {member!r} in the archive")
                    size = zf.getinfo(member).file_size
                    if size > MAX_FMU_BYTES:  # refused before anything is written
                        raise ConfigurationError(
                            f"{path}: member {member!r} is {size:,} bytes uncompressed, more "
                            f"than the limit of {MAX_FMU_BYTES:,} for an FMU")
                    return zf.extract(member, target)
            return from_archive
        if path.is_file():
            path = path.parent
        if path.is_dir():
            return lambda source: path / _safe_member(source, "component source", str(path))
        raise ConfigurationError(f"FMU location {fmus!r}: not a mapping, folder or .ssp archive")

    def _slave(self, name: str) -> _Slave:
        sl = self._by_name.get(name)
        if sl is None:
            raise ConfigurationError(
                f"unknown component {name!r}; components: {', '.join(self._by_name)}"
                f"{_close_names(name, self._by_name)}"
            )
        return sl

    def _variable(self, name: str, what: str):
        comp, sep, var = name.partition(".")
        if not sep or not var:
            raise ConfigurationError(f"{what} {name!r}: expected 'component.variable'")
        if comp not in self._by_name:
            raise ConfigurationError(
                f"{what} {name!r}: unknown component {comp!r}; components: "
                f"{', '.join(self._by_name)}{_close_names(comp, self._by_name)}"
            )
        sl = self._by_name[comp]
        v = sl.variables.get(var)
        if v is None:
            everything = [f"{s.name}.{n}" for s in self._slaves for n in s.variables]
            raise ConfigurationError(
                f"{what} {name!r}: component {comp!r} ({sl.source}) has no variable {var!r}"
                f"{_close_names(name, everything)}"
            )
        return sl, v

    def _start_values(self) -> dict[str, list[tuple[Any, Any]]]:
        """Per component: (ModelVariable, value) to set in initialization, .ssv then overrides."""
        connected = {(c.end_element, c.end_connector): c for c in self.system.connections}
        values: dict[str, dict[str, tuple[Any, Any]]] = {sl.name: {} for sl in self._slaves}
        for comp_name, pset in self.system.parameter_sets.items():
            sl = self._by_name[comp_name]
            for pname, (_t, value) in pset.values.items():
                v = sl.variables[pname]
                values[comp_name][pname] = (v, coerce_value(value, v.type, f"{comp_name}.{pname}"))
        for name, value in dict(self.options.overrides).items():
            sl, v = self._variable(name, "override")
            settable = v.causality in ("parameter", "input") and v.variability != "constant"
            if not settable:
                names = [
                    f"{s.name}.{n}" for s in self._slaves for n, x in s.variables.items()
                    if x.causality in ("parameter", "input") and x.variability != "constant"
                ]
                raise ConfigurationError(
                    f"override {name!r}: causality {v.causality}, variability {v.variability}; "
                    f"only non-constant parameters and inputs can be set"
                    f"{_close_names(name, names)}"
                )
            if (sl.name, v.name) in connected:
                raise ConfigurationError(
                    f"override {name!r}: the input is driven by the connection "
                    f"{connected[(sl.name, v.name)]}; a value set here would be overwritten"
                )
            values[sl.name][v.name] = (v, coerce_value(value, v.type, f"override {name}"))
        return {k: list(d.values()) for k, d in values.items()}

    def _plan(self) -> None:
        """Lay out the recording vector and the per-component exchange; compile the schedule."""
        reads: dict[str, list[str]] = {sl.name: [] for sl in self._slaves}
        for c in self.system.connections:
            lst = reads[c.start_element]
            if c.start_connector not in lst:
                lst.append(c.start_connector)
        for name in self.options.record:
            sl, v = self._variable(name, "record")
            if v.type == "String":
                raise ConfigurationError(f"record {name!r}: String variables cannot be recorded")
            if v.name not in reads[sl.name]:
                reads[sl.name].append(v.name)
        index: dict[tuple[str, str], int] = {}
        names, units = [], []
        for sl in self._slaves:
            vs = [sl.variables[n] for n in reads[sl.name]]
            for v in vs:
                if v.type == "String":
                    raise ConfigurationError(
                        f"component {sl.name!r}: connection of String variable {v.name!r}; "
                        "String connections are not supported by this master"
                    )
            groups = [
                [v for v in vs if v.type == "Real"],
                [v for v in vs if v.type in ("Integer", "Enumeration")],
                [v for v in vs if v.type == "Boolean"],
            ]
            sl.out_start = len(names)
            for g in groups:
                for v in g:
                    index[(sl.name, v.name)] = len(names)
                    names.append(f"{sl.name}.{v.name}")
                    unit = v.unit
                    if unit is None and v.declaredType is not None:
                        unit = getattr(v.declaredType, "unit", None)
                    units.append(unit)
            real, ints, bools = groups
            sl.n_out_real, sl.n_out_int, sl.n_out_bool = len(real), len(ints), len(bools)
            sl.out_real_vr = _vr_array([v.valueReference for v in real])
            i0 = sl.out_start + len(real)
            sl.out_int_vr = _vr_array([v.valueReference for v in ints])
            sl.out_int_arr = (ctypes.c_int * max(len(ints), 1))()
            sl.out_int_view = np.ctypeslib.as_array(sl.out_int_arr)[: len(ints)]
            sl.out_int_slice = slice(i0, i0 + len(ints))
            i1 = i0 + len(ints)
            sl.out_bool_vr = _vr_array([v.valueReference for v in bools])
            sl.out_bool_arr = (ctypes.c_int * max(len(bools), 1))()
            sl.out_bool_view = np.ctypeslib.as_array(sl.out_bool_arr)[: len(bools)]
            sl.out_bool_slice = slice(i1, i1 + len(bools))
        self.names, self.units = names, units
        self._signals = np.zeros(len(names))

        inputs: dict[str, list[tuple[Any, int]]] = {sl.name: [] for sl in self._slaves}
        for c in self.system.connections:
            sl = self._by_name[c.end_element]
            inputs[sl.name].append((sl.variables[c.end_connector],
                                    index[(c.start_element, c.start_connector)],
                                    self._exchanges[c]))
        for sl in self._slaves:
            ins = inputs[sl.name]
            real = [(v, i) for v, i, _ in ins if v.type == "Real"]
            ints = [(v, i) for v, i, _ in ins if v.type in ("Integer", "Enumeration")]
            bools = [(v, i) for v, i, _ in ins if v.type == "Boolean"]
            # unit conversion and SSP transformations (foilcosim.sspfiles.conversion)
            ex_real = [x for v, _, x in ins if v.type == "Real"]
            sl.in_real_scale = None if all(x.identity for x in ex_real) else (
                np.array([x.factor for x in ex_real]), np.array([x.offset for x in ex_real]))
            sl.in_int_map = [dict(x.table or ()) for v, _, x in ins
                             if v.type in ("Integer", "Enumeration")]
            sl.in_bool_map = [dict(x.table or ()) for v, _, x in ins if v.type == "Boolean"]
            sl.n_in_real, sl.n_in_int, sl.n_in_bool = len(real), len(ints), len(bools)
            sl.in_real_vr = _vr_array([v.valueReference for v, _ in real])
            sl.in_real_src = np.array([i for _, i in real], dtype=np.intp)
            sl.in_real_buf = np.zeros(max(len(real), 1))
            sl.in_int_vr = _vr_array([v.valueReference for v, _ in ints])
            sl.in_int_src = np.array([i for _, i in ints], dtype=np.intp)
            sl.in_int_arr = (ctypes.c_int * max(len(ints), 1))()
            sl.in_bool_vr = _vr_array([v.valueReference for v, _ in bools])
            sl.in_bool_src = np.array([i for _, i in bools], dtype=np.intp)
            sl.in_bool_arr = (ctypes.c_int * max(len(bools), 1))()
        self._compile()

    def _compile(self) -> None:
        """Build the Gauss-Seidel / Jacobi schedules (module docstring)."""
        by = self._by_name
        drivers: dict[str, list[str]] = {sl.name: [] for sl in self._slaves}
        ft_drivers: dict[str, set[str]] = {sl.name: set() for sl in self._slaves}
        for c in self.system.connections:
            a, b = c.start_element, c.end_element
            if a not in drivers[b]:
                drivers[b].append(a)
            if a != b and any(c.end_connector in ins for ins in self._deps[b].values()):
                ft_drivers[b].add(a)
        ft_readers: dict[str, list[str]] = {sl.name: [] for sl in self._slaves}
        for b, srcs in ft_drivers.items():
            for a in srcs:
                ft_readers[a].append(b)
        # refresh order: the components of the feedthrough outputs in feedthrough order
        ft_port_order = [
            comp for comp, var in self.feedthrough_ports if self._deps[comp].get(var)
        ]

        def refresh_ops(group: set[str]) -> list[tuple[int, _Slave]]:
            ops: list[tuple[int, _Slave]] = []
            for comp in ft_port_order:
                if comp in group and not (ops and ops[-1][1].name == comp):
                    ops.append((0, by[comp]))
            return ops

        dirty: set[str] = set()

        def needs(x: str, visiting: frozenset = frozenset()) -> bool:
            if x in dirty:
                return True
            return any(needs(y, visiting | {x}) for y in ft_drivers[x] if y not in visiting)

        def closure(targets: Iterable[str]) -> set[str]:
            group: set[str] = set()
            stack = [t for t in targets if needs(t)]
            while stack:
                x = stack.pop()
                if x in group:
                    continue
                group.add(x)
                stack.extend(y for y in ft_drivers[x] if needs(y) and y not in group)
            return group

        def refresh(group: set[str], ops: list) -> None:
            ops.extend(refresh_ops(group))
            for x in group:
                dirty.update(ft_readers[x])
            dirty.difference_update(group)

        gs: list[tuple[int, _Slave]] = []
        for name in self.step_order:
            refresh(closure(drivers[name]), gs)
            gs.append((1, by[name]))
            dirty.discard(name)
            dirty.update(ft_readers[name])
        refresh(closure([sl.name for sl in self._slaves if sl.feedthrough]), gs)
        self._gs_ops = gs
        all_ft = {sl.name for sl in self._slaves if sl.feedthrough}
        self._refresh_all = [sl for _, sl in refresh_ops(all_ft)]
        # initialization resolves feedthrough in every ordering (libcosim iterates its initial
        # exchange too); jacobi-plain then never refreshes (libcosim's fixed-step semantics)
        self._refresh_init = list(self._refresh_all)
        if self.options.ordering == "jacobi-plain":
            self._refresh_all = []
        if self.options.ordering == "gauss-seidel":
            self.schedule = [("step " if k else "refresh ") + sl.name for k, sl in gs]
        else:
            self.schedule = (
                ["set inputs " + sl.name for sl in self._slaves]
                + ["step " + sl.name for sl in self._slaves]
                + ["read outputs " + sl.name for sl in self._slaves]
                + ["refresh " + sl.name for sl in self._refresh_all]
            )

    def _instantiate(self, sl: _Slave, unzipdir: str) -> None:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
        )

        try:
            sl.fmu = FMU2Slave(
                guid=sl.md.guid,
                unzipDirectory=unzipdir,
                modelIdentifier=sl.md.coSimulation.modelIdentifier,
                instanceName=sl.name,
            )
        except Exception as e:
            raise SimulationError(sl.name, None, "load library", "exception", [], str(e)) from None
        # One callbacks struct and logger per instance. fmpy's addLoggerProxy is NOT used: it
        # keeps a single process-wide logger, so messages of every FMU would go to the last
        # registered logger (wrong component; a dangling pointer once that one is freed). The
        # cost: printf-style arguments of C FMUs are not substituted; pythonfmu passes the
        # finished text as the format string, which arrives verbatim (even with '%' in it).
        cb = fmi2CallbackFunctions()
        cb.logger = sl.make_logger()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        sl.callbacks = cb
        try:
            sl.fmu.instantiate(visible=False, callbacks=cb, loggingOn=True)
        except Exception as e:
            raise SimulationError(
                sl.name, None, "fmi2Instantiate", "error", sl.messages(), str(e)
            ) from None
        sl.instantiated = True

    # initialization -------------------------------------------------------------------

    def _fail(self, sl: _Slave | None, t: float | None, e: Exception) -> SimulationError:
        status_code = getattr(e, "status", None)
        if sl is not None and status_code is not None:
            sl.failed_status = max(sl.failed_status, int(status_code))
        status = _STATUS[status_code] if status_code in range(6) else "exception"
        function = getattr(e, "function", type(e).__name__)
        name = sl.name if sl is not None else "?"
        messages = sl.messages() if sl is not None else []
        detail = None if status_code is not None else str(e)
        return SimulationError(name, t, function, status, messages, detail)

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
        if isinstance(t0, bool) or not isinstance(t0, numbers.Real) or not math.isfinite(t0):
            raise ConfigurationError(f"start time {t0!r}: a finite number of s is required")
        self._t0 = float(t0)
        sl = None
        try:
            for sl in self._slaves:
                sl.fmu.setupExperiment(tolerance=None, startTime=self._t0, stopTime=None)
            for sl in self._slaves:
                sl.fmu.enterInitializationMode()
                sl.initialized = True
            for sl in self._slaves:
                self._apply(sl, self._values[sl.name])
            for sl in self._slaves:
                sl.fmu.exitInitializationMode()
            for sl in self._slaves:
                sl.read_outputs()
            for sl in self._refresh_init:
                sl.set_inputs()
                sl.read_outputs()
        except Exception as e:
            err = self._fail(sl, self._t0, e)
            self.terminate()
            raise err from None
        self._k = 0
        self._initialized = True

    @staticmethod
    def _apply(sl: _Slave, values: list[tuple[Any, Any]]) -> None:
        fmu = sl.fmu
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for v, value in values:
            t = "Integer" if v.type == "Enumeration" else v.type
            vrs, vals = by_type.setdefault(t, ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                   "String": fmu.setString}
        for t, (vrs, vals) in by_type.items():
            setters[t](vrs, vals)

    # stepping -------------------------------------------------------------------------

    def _round_gs(self, t: float, h: float) -> None:
        ops = self.__dict__.get("_gs_fast")
        if ops is None:
            ops = self._gs_fast = self._compile_gs_fast()
            self._gs_native = NativeRound.compile(self._gs_ops)  # None: the Python round
        if self._gs_native is not None:  # the same calls in C (foilcosim.gsround)
            failed = self._gs_native.run(t, h)
            if failed is not None:
                raise self._fail(failed[0], t, failed[1]) from None
            return
        self._round_gs_real(ops, t, h)

    def _compile_gs_fast(self) -> list:
        """The Gauss-Seidel schedule as flat tuples of the bound ctypes calls and buffers.

        The same calls as :meth:`_Slave.set_inputs` / ``do_step`` / ``read_outputs`` in the same
        order, without their per-call method and attribute look-ups, for every slave whose
        inputs are Real without a connection transformation; its non-Real outputs are read by
        ``read_outputs`` (``general_out``); a slave with non-Real or transformed inputs goes the
        general per-method path (``general``). Built at the first round (after ``bind``); set
        ``_gs_fast = None`` to rebuild after rebinding a slave's calls.
        """
        ops = []
        for is_step, sl in self._gs_ops:
            general = bool(sl.n_in_int or sl.n_in_bool or sl.in_real_scale is not None)
            general_out = bool(sl.n_out_int or sl.n_out_bool)
            ops.append((sl, general, general_out, is_step, sl.n_in_real, sl._take,
                        sl.in_real_src, sl.in_real_buf, sl._setReal, sl._c, sl.in_real_vr,
                        sl.in_real_ptr, sl._doStep, sl._getReal, sl.out_real_vr,
                        0 if general_out else sl.n_out_real, sl.out_real_ptr))
        return ops

    def _round_gs_real(self, ops: list, t: float, h: float) -> None:
        sl = None
        try:
            for (sl, general, general_out, is_step, n_in, take, src, buf, set_real, c, vr_in,  # noqa: B007 - sl names the failing component
                 p_in, do_step, get_real, vr_out, n_out, p_out) in ops:
                if general:
                    sl.set_inputs()
                elif n_in:
                    take(src, out=buf)
                    s = set_real(c, vr_in, n_in, p_in)
                    if s > 1:
                        raise FMICallException("fmi2SetReal", s)
                if is_step:
                    s = do_step(c, t, h, 1)
                    if s > 1:
                        raise FMICallException("fmi2DoStep", s)
                if general_out:
                    sl.read_outputs()
                elif n_out:
                    s = get_real(c, vr_out, n_out, p_out)
                    if s > 1:
                        raise FMICallException("fmi2GetReal", s)
        except Exception as e:
            raise self._fail(sl, t, e) from None

    def _round_jacobi(self, t: float, h: float) -> None:
        sl = None
        try:
            for sl in self._slaves:
                sl.set_inputs()
            for sl in self._slaves:
                sl.do_step(t, h)
            for sl in self._slaves:
                sl.read_outputs()
            for sl in self._refresh_all:
                sl.set_inputs()
                sl.read_outputs()
        except Exception as e:
            raise self._fail(sl, t, e) from None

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
        round_ = self._round_gs if self.options.ordering == "gauss-seidel" else self._round_jacobi
        try:
            round_(self._t0 + self._k * self._h, self._h)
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
            ``on_end(status)`` and optionally ``set_horizon(k0, k_end, t0, h)``
            (:mod:`foilcosim.observers`). ``values`` is the recording vector, valid only during
            the call. ``on_end`` receives 'ok', 'error' or 'interrupted'.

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
        stop = self.system.experiment.stop_time if stop_time is None else stop_time
        if stop is None:
            raise ConfigurationError("Master.run: no stop time given and none in the SSD")
        n_end = steps_between(self._t0, float(stop), self._h)
        if n_end < self._k:
            raise ConfigurationError(
                f"Master.run: stop time {stop!r} s lies before the current time {self.time!r} s"
            )
        observers = list(observers)
        for o in observers:
            horizon = getattr(o, "set_horizon", None)
            if horizon is not None:
                horizon(self._k, n_end, self._t0, self._h)
        round_ = self._round_gs if self.options.ordering == "gauss-seidel" else self._round_jacobi
        samplers = [o.on_sample for o in observers]
        sig, t0, h = self._signals, self._t0, self._h
        status = "ok"
        try:
            for o in observers:
                o.on_start(list(self.names), list(self.units))
            k = self._k
            for s in samplers:
                s(k, t0 + k * h, sig)
            stop = _STOP
            while k < n_end:
                if stop[0] is not None:  # a signal arrived: stop between macro steps
                    raise Interrupted(stop[0], t0 + k * h)
                round_(t0 + k * h, h)
                k += 1
                self._k = k
                tk = t0 + k * h
                for s in samplers:
                    s(k, tk, sig)
        except BaseException as e:
            status = "interrupted" if isinstance(e, KeyboardInterrupt) else "error"
            raise
        finally:
            for o in observers:
                try:
                    o.on_end(status)
                except Exception as e:  # noqa: BLE001 - close every observer regardless
                    _log.error("observer %r failed to close: %s", o, e)
            if status != "ok":
                self.terminate()
        return self.time

    # termination ---------------------------------------------------------------------

    def terminate(self) -> None:
        """Terminate and free every FMU and remove the extracted files (idempotent).

        FMUs that failed with status error are only freed (FMI 2.0 forbids fmi2Terminate
        then); FMUs that failed with status fatal are neither terminated nor freed (freeing a
        pythonfmu FMU after a fatal exception crashes the process); failures while terminating
        are logged, not raised.
        """
        if self._terminated:
            return
        self._terminated = True
        for sl in reversed(self._slaves):
            fmu = sl.fmu
            if fmu is None:
                continue
            if sl.instantiated and sl.failed_status >= 4:
                # After fmi2Fatal the instance is left allocated and its library loaded:
                # pythonfmu 0.7.0 has already released the Python slave when it reported the
                # fatal exception and releases it again in fmi2FreeInstance (measured: the
                # process segfaults at the next garbage collection). A leak of one dead
                # instance is the lesser evil.
                _log.debug("component %r: not freed after fmi2Fatal", sl.name)
                _LEAKED.append(fmu)
            elif sl.instantiated:
                if sl.initialized and sl.failed_status < 3:
                    try:
                        fmu.terminate()
                    except Exception as e:  # noqa: BLE001
                        _log.warning("component %r: fmi2Terminate failed: %s", sl.name, e)
                try:
                    fmu.freeInstance()
                except Exception as e:  # noqa: BLE001
                    _log.warning("component %r: fmi2FreeInstance failed: %s", sl.name, e)
            else:
                try:
                    fmu.freeLibrary()
                except Exception as e:  # noqa: BLE001
                    _log.warning("component %r: unloading the library failed: %s", sl.name, e)
            sl.fmu = None
        if self._workdir is not None:
            shutil.rmtree(self._workdir, ignore_errors=True)


def _vr_array(vrs: Sequence[int]):
    arr = (ctypes.c_uint * max(len(vrs), 1))()
    for i, vr in enumerate(vrs):
        arr[i] = vr
    return arr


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
    from .observers import MemoryRecorder

    rec = MemoryRecorder() if memory else None
    master = Master(system, fmus, options)
    try:
        master.setup()
        master.initialize(start_time)
        master.run(stop_time, [rec, *observers] if rec is not None else list(observers))
    finally:
        master.terminate()
    return rec.as_dict() if rec is not None else {}

