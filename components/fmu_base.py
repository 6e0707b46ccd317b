"""Shared pythonfmu base class for every FMU of the component set (FMI 2.0 Co-Simulation).

Written once here, used by every thin FMU script in ``components/``, which imports from this
module only (it re-exports :class:`Var`, :func:`declared_variables`, :func:`declared_values`
and the build id). :class:`FoilSlave` is composed of one mixin per concept:

- ``fmu_variables``: variables declared as :class:`Var` records (name, causality, start, unit,
  range, description, source) and their typed get/set access; a call the FMU cannot honour
  (an unknown value reference, a variable of another type) raises ValueError naming the FMU and
  the value reference;
- ``fmu_description``: the modelDescription (units, display units, ``<UnitDefinitions>``,
  ``ModelStructure`` with ``Outputs`` dependencies and ``InitialUnknowns``);
- ``fmu_state``: the complete FMU state, of one build, validated whole and applied as one
  transaction;

and this module holds the rest, the lifecycle and the stepping:

- parameter checks when initialization ends (value against its declared range, then the core's own
  validation), non-finite or out-of-range inputs rejected at every step;
- a fixed-step guard: a communication step must be a positive integer multiple of the internal step
  (within 1e-9 relative) and start where the last one ended; time is t0 + n h_int with integer n;
- errors never escape to the host. pythonfmu turns any exception into fmi2Fatal, and a ``False``
  from ``do_step`` into fmi2Discard, so: every failure is logged with status Error (naming the
  component, the variable, the value and the allowed range), ``do_step`` returns ``False``
  (fmi2Discard, the only non-fatal failure status pythonfmu can return) and the instance stays
  failed: every later ``do_step`` is refused with the same message. A bad parameter is reported at
  exitInitializationMode in the log and refuses the first ``do_step``; our own native layer
  (components/native) also returns fmi2Error from exitInitializationMode
  (``initialization_error``) and fmi2Error for exceptions;
- the calls that raise ValueError (a bad value reference, a rejected FMU state or undecodable
  state bytes) mark the instance failed first (every later doStep is refused until fmi2Reset, or
  until a valid state is restored). The C layer decides the status: a layer that maps Python
  exceptions to fmi2Error gives Error; pythonfmu 0.7.0's stock binary gives fmi2Fatal (and then
  frees the Python slave: no later call is allowed);
- every doStep bounds its work: at most ``MAX_SUBSTEPS`` internal steps, finite times, and the
  sample period of a sampled FMU (fixed by its first doStep) never changes; a doStep before
  exitInitializationMode is refused with a message.

FMUs must be built with ``--handle-state --serialize-state --no-external-tool`` (``make fmus``).
"""

from __future__ import annotations

import ctypes
import math
import sys
import traceback

from fmu_description import ModelDescription
from fmu_state import BUILD_ID, BUNDLE_PREFIX, SOURCE_BUILD, SlaveState, build_id
from fmu_variables import SlaveVariables, Var, declared_values, declared_variables
from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

__all__ = [  # the FMU scripts', tests' and benchmarks' one import point
    "BUILD_ID", "BUNDLE_PREFIX", "MAX_SUBSTEPS", "SOURCE_BUILD", "STEP_TOLERANCE", "FoilSlave",
    "SampledSlave", "Var", "build_id", "declared_values", "declared_variables",
]

STEP_TOLERANCE = 1e-9
"""Relative tolerance of the fixed-step guard: step/internal_step must be an integer
within this, and a step must start where the last one ended within this times the time scale."""

MAX_SUBSTEPS = 100_000
"""Most internal steps one doStep may take (a step of 1e6 s at the plant's 1 ms RK4
step would be 1e9 steps, an apparent hang). 1e5 steps are 100 s of simulated time at the plant's
default 1 ms (about 10 s of wall time); a longer communication step is refused with a message
giving this limit (split it into several doSteps)."""

_FMAX = sys.float_info.max


def _hold_module_globals(cls) -> None:
    """Add one reference to the globals dict of the module that defines ``cls``.

    pythonfmu 0.7.0's binary drops one reference to the FMU script module's ``__dict__`` every
    time it instantiates the slave (measured: the count falls by exactly 1 per fmi2Instantiate).
    A script whose module dict is referenced only by the module (a class without methods, like
    our controller scripts) then has its globals freed while the module lives, and the next
    garbage collection segfaults the host. One reference when the class is created and one per
    instantiation compensate exactly (outside pythonfmu's binary the extra references only keep
    a module dict alive that ``sys.modules`` keeps alive anyway). Tested in
    tests/fmus/test_lifecycle.py.
    """
    module = sys.modules.get(cls.__module__)
    if module is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(module.__dict__))


class FoilSlave(SlaveVariables, ModelDescription, SlaveState, Fmi2Slave):
    """Base of every FMU: declare ``VARIABLES`` and implement the hooks below.

    Hooks (subclasses):
    - ``build()``: create the core objects from the parameters (after range checks); raise
      ValueError for invalid combinations. Must also set the outputs at the start time.
    - ``advance(time, n_sub)``: one communication step = ``n_sub`` internal steps of
      ``self.internal_step_size`` starting at ``time``; set the outputs at its end.
    - ``core_state()`` / ``restore_core_state(state)``: the core's evolving state (JSON).
    - ``refresh_outputs()``: recompute the direct-feedthrough outputs (declared with
      ``depends``) from the current inputs and store them as attributes; the default does
      nothing (the stored attributes are the outputs). ``advance`` publishes every output for
      the inputs held over the step, so after a doStep the outputs are current until an input
      changes.

    ``INTERNAL_STEP`` names the parameter holding the internal step [s]; a value of 0 (or no such
    parameter) means "the first communication step", fixed from then on.
    """

    VARIABLES: tuple[Var, ...] = ()
    DESCRIPTION = ""
    DEFAULT_EXPERIMENT = (0.0, 10.0, 0.005)  # start, stop, step [s]
    INTERNAL_STEP: str | None = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _hold_module_globals(cls)

    def __init__(self, **kwargs):
        _hold_module_globals(type(self))
        super().__init__(**kwargs)
        self.description = self.DESCRIPTION
        start, stop, step = self.DEFAULT_EXPERIMENT
        self.default_experiment = DefaultExperiment(
            start_time=start, stop_time=stop, step_size=step
        )
        self._by_name = {v.name: v for v in self.VARIABLES}
        for var in self.VARIABLES:
            setattr(self, var.name, var.start)
            self.register_variable(self._make_variable(var))
        self._inputs = tuple(v for v in self.VARIABLES if v.causality == "input")
        # Fast per-step input check: lo <= value <= hi is False for NaN and for values out of
        # range; open bounds are the largest finite floats so that +-inf is rejected as well.
        self._input_bounds = tuple(
            (v.name, -_FMAX if v.low is None else v.low, _FMAX if v.high is None else v.high)
            for v in self._inputs if v.fmi_type == "Real"
        )
        self._params = tuple(v for v in self.VARIABLES if v.causality == "parameter")
        self._run = self._fresh_run(0.0)
        self._core_built = False
        self._next = None  # do_step's next step (time, step, n_sub), checked already

    def native_tables(self) -> tuple[dict, dict, tuple | None, tuple | None]:
        """What our native FMI layer (components/native/) may access without calling Python.

        Returns ``(get_real, set_real, input_bounds, live)``: vr -> attribute name of the
        Real variables whose fmi2GetReal is ``float(self.__dict__[name])`` (for a live output:
        after ``refresh_outputs()``), vr -> attribute name of those whose fmi2SetReal is
        ``self.__dict__[name] = value``, the (name, low, high) input checks of ``do_step``
        (open bounds = the largest finite floats), and ``(refresh_outputs, live vrs)`` (None
        without live Real outputs). The C layer reads and writes exactly those dict entries
        (the same operations as ``get_real``/``set_real``, falling back to them for any other
        value or reference), calls ``refresh_outputs`` before reading a live output when an
        input or the state changed since the last doStep or refresh, and when every input
        passes ``low <= value <= high`` it calls ``do_step(t, h, True)`` so that the check is
        not repeated. Queried after instantiation and fmi2Reset; pythonfmu's stock binary never
        calls it. A subclass that overrides ``get_real``, ``set_real``, ``live_output`` or
        ``do_step`` gets no direct access for it (empty table or no live outputs, or None for
        the bounds: then ``do_step`` is called with two arguments)."""
        cls = type(self)
        get_real, set_real, live_vrs = self._direct_real_access(
            cls.live_output is FoilSlave.live_output)
        if cls.get_real is not FoilSlave.get_real:
            get_real, live_vrs = {}, []
        if cls.set_real is not FoilSlave.set_real:
            set_real = {}
        bounds = self._input_bounds if cls.do_step is FoilSlave.do_step else None
        live = (self.refresh_outputs, tuple(live_vrs)) if live_vrs else None
        return get_real, set_real, bounds, live

    # -- FMI state machine -----------------------------------------------------------------------
    @staticmethod
    def _fresh_run(start_time: float) -> dict:
        return {"t0": start_time, "h_int": None, "n": 0, "error": None, "built": False}

    def setup_experiment(self, start_time=0.0, stop_time=None, tolerance=None):
        error = self._run["error"]  # a failure survives setupExperiment; only fmi2Reset clears
        self._next = None
        self._run = self._fresh_run(float(start_time))
        self._run["error"] = error

    def exit_initialization_mode(self):
        self._next = None
        try:
            for var in self._params:
                var.check(getattr(self, var.name), self.modelName)
            step_param = getattr(self, self.INTERNAL_STEP) if self.INTERNAL_STEP else 0.0
            self._run["h_int"] = float(step_param) if step_param > 0.0 else None
            self.build()
            self._core_built = True
            self._run["built"] = True
        except Exception as exc:  # noqa: BLE001 - never let an exception reach the host
            self._fail(exc, "exitInitializationMode")

    def initialization_error(self) -> str | None:
        """The message of a failed exitInitializationMode (already logged), else None.

        Queried by our native FMI layer (components/native/) right after
        ``exit_initialization_mode``: a message makes fmi2ExitInitializationMode return
        fmi2Error. pythonfmu's stock binary does not call it (there the first doStep is refused).
        """
        return None if self._run["built"] else self._run["error"]

    def do_step(self, current_time: float, step_size: float, inputs_checked: bool = False) -> bool:
        """One communication step; False (fmi2Discard) with the reason logged on any failure.

        ``inputs_checked``: the caller (our native layer, see :meth:`native_tables`) has already
        verified ``low <= value <= high`` for every input; pythonfmu passes two arguments.

        The fixed-step check is a pure function of (step, h_int) once a step starts exactly
        where the last one ended: after a step, ``_next`` holds (t0 + n h_int, step, n_sub) of
        the same step again, and a doStep matching it skips the check. Everything that changes
        the bookkeeping (setupExperiment, exitInitializationMode, a failure, setFMUstate)
        clears ``_next``."""
        nxt = self._next
        if nxt is None or current_time != nxt[0] or step_size != nxt[1]:
            nxt = self._plan_step(current_time, step_size)
            if nxt is None:
                return False
        try:
            if not inputs_checked:
                values = self.__dict__
                for name, low, high in self._input_bounds:
                    if not low <= values[name] <= high:
                        self._by_name[name].check(values[name], self.modelName)
            self.advance(nxt[0], nxt[2])
        except Exception as exc:  # noqa: BLE001 - never let an exception reach the host
            self._fail(exc, f"doStep(t = {current_time!r}, h = {step_size!r})")
            return False
        run = self._run
        run["n"] += nxt[2]
        self._next = (run["t0"] + run["n"] * run["h_int"], step_size, nxt[2])
        return True

    def _plan_step(self, current_time: float, step_size: float) -> tuple | None:
        """(t0 + n h_int, step, n_sub) of an acceptable doStep, else None (reason logged)."""
        run = self._run
        if run["error"] is not None:
            self.log(f"{self.modelName}: refused, instance failed earlier: {run['error']}",
                     Fmi2Status.error)
            return None
        if not run["built"]:  # before exitInitializationMode (or after it failed): no core yet
            self.log(f"{self.modelName}: doStep refused: called before exitInitializationMode "
                     "(FMI 2.0 call sequence: setupExperiment, enterInitializationMode, "
                     "exitInitializationMode, then doStep)", Fmi2Status.error)
            return None
        try:
            n_sub = self._check_step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - never let an exception reach the host
            self._fail(exc, f"doStep(t = {current_time!r}, h = {step_size!r})")
            return None
        return run["t0"] + run["n"] * run["h_int"], step_size, n_sub

    def _check_step(self, current_time: float, step_size: float) -> int:
        run = self._run
        if not (math.isfinite(step_size) and step_size > 0.0):
            raise ValueError(f"communication step {step_size!r} s must be finite and > 0")
        if not math.isfinite(current_time):
            raise ValueError(f"doStep current time {current_time!r} s is not finite")
        if run["h_int"] is None:
            run["h_int"] = float(step_size)
        h_int = run["h_int"]
        ratio = step_size / h_int
        if ratio > MAX_SUBSTEPS + 0.5:
            raise ValueError(
                f"communication step {step_size!r} s is {ratio:.4g} internal steps of "
                f"{h_int!r} s; at most {MAX_SUBSTEPS} per doStep (fmu_base.MAX_SUBSTEPS), "
                f"i.e. a step of at most {MAX_SUBSTEPS * h_int:.6g} s: split it into shorter steps"
            )
        n_sub = round(ratio)
        if n_sub < 1 or abs(ratio - n_sub) > STEP_TOLERANCE * max(n_sub, 1):
            raise ValueError(
                f"communication step {step_size!r} s is not a positive integer multiple of the "
                f"internal step {h_int!r} s (ratio {ratio!r}; "
                f"tolerance {STEP_TOLERANCE:g} relative)"
            )
        expected = run["t0"] + run["n"] * h_int
        if abs(current_time - expected) > STEP_TOLERANCE * max(abs(expected), h_int):
            raise ValueError(
                f"doStep starts at t = {current_time!r} s but the last step ended at "
                f"t = {expected!r} s (expected vs actual differ by {current_time - expected:.3g} s)"
            )
        return n_sub

    def _fail(self, exc: Exception, where: str) -> None:
        if isinstance(exc, ValueError | ArithmeticError) or type(exc).__name__ == "PlantDiverged":
            text = str(exc).removeprefix(f"{self.modelName}: ")  # the name is in the prefix
            message = f"{self.modelName} [{where}]: {text}"
        else:
            tb = traceback.format_exc(limit=6)
            message = (
                f"{self.modelName} [{where}]: internal error {type(exc).__name__}: {exc}\n{tb}"
            )
        self._run["error"] = message
        self._next = None
        self.log(message, Fmi2Status.error)

    @property
    def internal_step_size(self) -> float:
        """The resolved internal step h_int [s] (known from the first doStep at the latest)."""
        return self._run["h_int"]

    def time_after(self, n_sub: int) -> float:
        """t0 + (n + n_sub) h_int: the end time of a step of n_sub internal steps (integer time)."""
        run = self._run
        return run["t0"] + (run["n"] + n_sub) * run["h_int"]

    # -- hooks -----------------------------------------------------------------------------------
    def build(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def advance(self, time: float, n_sub: int) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def core_state(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def restore_core_state(self, state: dict) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


class SampledSlave(FoilSlave):
    """Base of the discrete-time components (observer, controllers) sampled once per doStep.

    Their core needs the sample period h (fractional memories are sampled at it), which is the
    first communication step: ``build()`` only validates the parameters into ``self.config``
    (subclass hook ``configure()``), and the core is created by ``make_core(h)`` at the first
    doStep (or when a saved state is restored). Each doStep is one sample: ``sample()`` reads
    the inputs, calls the core and sets the outputs; until the first doStep the outputs hold
    their start values (0). The sample period is fixed by the first doStep; a later step must be
    an integer multiple of it (n samples with the inputs held), and at most ``MAX_SUBSTEPS`` of
    them (a first step of 1e-12 s then 0.005 s would mean 5e9 samples, an apparent
    hang: refused by the base's step check).
    """

    def build(self):
        self.config = self.configure()
        self.core = None

    def _ensure_core(self):
        if self.core is None:
            self.core = self.make_core(self.internal_step_size)

    def advance(self, time, n_sub):
        if self.core is None:
            self.core = self.make_core(self.internal_step_size)
        if n_sub == 1:
            self.sample()
            return
        for _ in range(n_sub):
            self.sample()

    def core_state(self):
        return None if self.core is None else self.core.get_state()

    def restore_core_state(self, state):
        if state is None:
            self.core = None
            return
        self.core = None
        self._ensure_core()
        self.core.set_state(state)

    def configure(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def make_core(self, step: float):  # pragma: no cover - abstract
        raise NotImplementedError

    def sample(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError
