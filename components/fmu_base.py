"""Shared pythonfmu base class for every FMU of the component set (FMI 2.0 Co-Simulation).

Written once here, used by every thin FMU script in ``components/``:

- variables declared as :class:`Var` records (name, causality, start, unit, range, description,
  source); ``unit``/``displayUnit`` on every Real and a ``<UnitDefinitions>`` block (pythonfmu's
  ``Real`` has neither);
- ``ModelStructure`` with ``Outputs`` dependencies (empty = no direct feedthrough) and
  ``InitialUnknowns``, so ``fmpy validate`` reports no problem; explicit variability for
  Integer/Boolean variables;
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
- complete FMU state: registered variables + the core's evolving state (fractional memories,
  integrators) + the base's own bookkeeping (time index, failure), JSON-serialisable, bit-exact;
  a state names the build that saved it (:data:`BUILD_ID`) and is restored only into that
  build; a state given to setFMUstate is validated whole (its build and model, every variable
  name and type, the bookkeeping) and applied as one transaction: on any failure the instance
  is rolled back to where it was, so nothing is partly applied;
- calls the FMU cannot honour raise ValueError naming the FMU and the value reference: an
  unknown value reference, a variable of another type (get/set Real/Integer/Boolean/String), a
  rejected FMU state or undecodable state bytes. The instance is marked failed first (every later
  doStep is refused until fmi2Reset, or until a valid state is restored). The C layer decides
  the status: a layer that maps Python exceptions to fmi2Error gives Error; pythonfmu 0.7.0's
  stock binary gives fmi2Fatal (and then frees the Python slave: no later call is allowed);
- every doStep bounds its work: at most ``MAX_SUBSTEPS`` internal steps, finite times, and the
  sample period of a sampled FMU (fixed by its first doStep) never changes; a doStep before
  exitInitializationMode is refused with a message.

FMUs must be built with ``--handle-state --serialize-state --no-external-tool`` (``make fmus``).
"""

from __future__ import annotations

import copy
import ctypes
import json
import math
import sys
import traceback
from dataclasses import dataclass
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

STEP_TOLERANCE = 1e-9
"""Relative tolerance of the fixed-step guard: step/internal_step must be an integer
within this, and a step must start where the last one ended within this times the time scale."""

MAX_SUBSTEPS = 100_000
"""Most internal steps one doStep may take (a step of 1e6 s at the plant's 1 ms RK4
step would be 1e9 steps, an apparent hang). 1e5 steps are 100 s of simulated time at the plant's
default 1 ms (about 10 s of wall time); a longer communication step is refused with a message
giving this limit (split it into several doSteps)."""

BUNDLE_PREFIX = "foilcosim_"
"""A built FMU's code is the package ``foilcosim_<modelIdentifier>_<h>`` (foilcosim.fmubundle,
whose PACKAGE_PREFIX this is; <h>: the hash of the bundled sources)."""

SOURCE_BUILD = "source"
"""The build id of the sources run in-process (``components/`` on sys.path, ``import fmu_base``)."""


def build_id(package: str | None) -> str:
    """The build id of FMU code in ``package``: ``<modelIdentifier>_<h>`` for a built FMU's
    package ``foilcosim_<modelIdentifier>_<h>``, :data:`SOURCE_BUILD` outside a bundle."""
    if package and package.startswith(BUNDLE_PREFIX):
        return package[len(BUNDLE_PREFIX):]
    return SOURCE_BUILD


BUILD_ID = build_id(__package__)
"""This code's build: every FMU state carries it, and a state of another build is refused."""

STATE_FORMAT = 2
_STATE_KEYS = frozenset({"format", "build", "model", "vars", "run", "core"})
_RUN_KEYS = frozenset({"t0", "h_int", "n", "error", "built"})
_FMAX = sys.float_info.max

# Unit name -> SI base-unit exponents (FMI 2.0 BaseUnit attributes).
BASE_UNITS = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/m": {"m": -1},
    "rad/m": {"rad": 1, "m": -1},
    "m/s3": {"m": 1, "s": -3},
    "rad/s3": {"rad": 1, "s": -3},
    "m.s": {"m": 1, "s": 1},
    # fractional orders: non-integer exponents (alpha is a parameter), so no BaseUnit element
    "m/s^alpha": None,
    "rad/s^alpha": None,
    "m/s^(1+alpha)": None,
}
# Display units: unit -> (display unit, factor) with display = factor * value.
DISPLAY_UNITS = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
}


@dataclass(frozen=True)
class Var:
    """One FMU variable, declared once.

    causality: 'parameter', 'input' or 'output'. The Python type of ``start`` selects the FMI type
    (float -> Real, bool -> Boolean, int -> Integer). ``low``/``high``: allowed closed range,
    checked for parameters at exitInitializationMode and for inputs at every step (None = open).
    ``depends``: for outputs, the inputs they depend on directly (direct feedthrough); () = none.
    ``source``: where the default comes from (paper equation, a docs/ section), shown in the
    description.
    """

    name: str
    causality: str
    start: float | int | bool
    unit: str = "1"
    description: str = ""
    low: float | None = None
    high: float | None = None
    depends: tuple[str, ...] = ()
    source: str = ""

    @property
    def fmi_type(self) -> str:
        if isinstance(self.start, bool):
            return "Boolean"
        if isinstance(self.start, int):
            return "Integer"
        return "Real"

    def range_text(self) -> str:
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        return f"[{lo}, {hi}]"

    def check(self, value, component: str) -> None:
        """Raise ValueError naming component, variable, value and range when out of range."""
        what = f"{component}: {self.causality} {self.name} = {value!r}"
        if self.fmi_type == "Real":
            if not math.isfinite(value):
                raise ValueError(f"{what} is not finite (allowed range {self.range_text()})")
        if self.fmi_type in ("Real", "Integer"):
            if (self.low is not None and value < self.low) or (
                self.high is not None and value > self.high
            ):
                raise ValueError(f"{what} is outside the allowed range {self.range_text()}")


class _UnitReal(Real):
    """pythonfmu Real with unit, displayUnit, min and max attributes."""

    def __init__(self, name, unit, low, high, **kwargs):
        super().__init__(name, **kwargs)
        self._unit = unit
        self._low = low
        self._high = high

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.start is not None:  # repr: shortest exact round trip (pythonfmu writes %.16g)
            real.set("start", repr(float(self.start)))
        if self._unit != "1":
            real.set("unit", self._unit)
            if self._unit in DISPLAY_UNITS:
                real.set("displayUnit", DISPLAY_UNITS[self._unit][0])
        if self._low is not None and math.isfinite(self._low):
            real.set("min", f"{self._low:.16g}")
        if self._high is not None and math.isfinite(self._high):
            real.set("max", f"{self._high:.16g}")
        return node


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


def _check_build(state: dict, model: str) -> None:
    """Raise ValueError naming both builds and the model unless ``state`` is of this build.

    Another build's state may hold another version's variables and core memory, so it is
    refused whole rather than decoded."""
    if state.get("build") != BUILD_ID:
        raise ValueError(
            f"{model}: FMU state saved by build {state.get('build')!r} (model "
            f"{state.get('model')!r}), this FMU is build {BUILD_ID!r}: a state is restored only "
            f"into the build that saved it")


_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}


class FoilSlave(Fmi2Slave):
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

    # -- variable declaration --------------------------------------------------------------------
    def _make_variable(self, var: Var):
        causality = _CAUSALITY[var.causality]
        desc = var.description + (f" [source: {var.source}]" if var.source else "")
        kwargs = {"causality": causality, "description": desc or None}
        if var.causality == "parameter":
            kwargs["variability"] = Fmi2Variability.fixed
            kwargs["initial"] = Fmi2Initial.exact
        elif var.fmi_type != "Real":
            kwargs["variability"] = Fmi2Variability.discrete
        if var.causality == "output" and var.depends:
            kwargs["getter"] = lambda name=var.name: self.live_output(name)
        if var.fmi_type == "Real":
            return _UnitReal(var.name, var.unit, var.low, var.high, **kwargs)
        cls = Boolean if var.fmi_type == "Boolean" else Integer
        return cls(var.name, **kwargs)

    def live_output(self, name: str):
        """The current value of output `name` (pythonfmu's getter of a live output)."""
        self.refresh_outputs()
        return getattr(self, name)

    def refresh_outputs(self) -> None:
        """Hook: recompute the live outputs from the current inputs (default: nothing)."""

    # -- value access (the same semantics as pythonfmu's Fmi2Slave, without its per-variable
    # -- isinstance checks on ABCs and lambda calls) ------------------------------------------
    def _access(self) -> dict:
        """Per FMI type: vr -> attribute name (plain variables) or getter (live outputs), and
        vr -> attribute name for setting; rebuilt if variables were registered since."""
        tables = self.__dict__.get("_access_tables")
        if tables is None or tables["count"] != len(self.vars):
            tables = {"count": len(self.vars)}
            for kind in (Real, Integer, Boolean):
                tables[("get", kind)], tables[("set", kind)] = {}, {}
            cls = type(self)
            for vr, var in self.vars.items():
                kind = next((k for k in (Real, Integer, Boolean) if isinstance(var, k)), None)
                if kind is None:
                    continue
                decl = self._by_name.get(var.name)
                # a plain instance attribute: pythonfmu's default getter/setter is
                # getattr/setattr(self, name), i.e. this instance's __dict__ entry
                plain = "." not in var.name and not hasattr(cls, var.name)
                live = decl is not None and decl.causality == "output" and bool(decl.depends)
                if plain and not live and decl is not None:
                    tables[("get", kind)][vr] = var.name
                else:
                    tables[("get", kind)][vr] = var.getter
                if plain and decl is not None and var.setter is not None:
                    tables[("set", kind)][vr] = var.name
            self._access_tables = tables
        return tables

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
        cls, tables = type(self), self._access()
        get_real = {vr: key for vr, key in tables[("get", Real)].items() if key.__class__ is str}
        set_real = dict(tables[("set", Real)])
        live_vrs = []
        if cls.live_output is FoilSlave.live_output:
            for vr, var in self.vars.items():
                decl = self._by_name.get(var.name)
                if (isinstance(var, Real) and decl is not None and decl.causality == "output"
                        and decl.depends and "." not in var.name and not hasattr(cls, var.name)):
                    get_real[vr] = var.name
                    live_vrs.append(vr)
        if cls.get_real is not FoilSlave.get_real:
            get_real, live_vrs = {}, []
        if cls.set_real is not FoilSlave.set_real:
            set_real = {}
        bounds = self._input_bounds if cls.do_step is FoilSlave.do_step else None
        live = (self.refresh_outputs, tuple(live_vrs)) if live_vrs else None
        return get_real, set_real, bounds, live

    def _bad_reference(self, function: str, kind, vr) -> ValueError:
        """The error of a get/set on an unknown value reference or a variable of another type.

        The instance is marked failed (doStep refused until reset): a host that reads or
        writes the wrong variable has lost track of this FMU's interface."""
        var = self.vars.get(vr) if isinstance(vr, int) else None
        wanted = kind.__name__ if isinstance(kind, type) else str(kind)
        if var is None:
            known = f"known: 0..{len(self.vars) - 1}" if self.vars else "none declared"
            text = f"{function}: unknown value reference {vr!r} ({known})"
        else:
            text = (f"{function}: value reference {vr} is {var.name!r}, a "
                    f"{type(var).__name__.lstrip('_').replace('Unit', '')}, not a {wanted}")
        exc = ValueError(f"{self.modelName}: {text}")
        self._fail(exc, function)
        return exc

    def _get_values(self, kind, convert, vrs, function):
        table = self._access()[("get", kind)]
        values = self.__dict__
        out = []
        for vr in vrs:
            getter = table.get(vr)
            if getter is None:  # unknown vr or another type
                raise self._bad_reference(function, kind, vr)
            out.append(convert(values[getter] if getter.__class__ is str else getter()))
        return out

    def _set_values(self, kind, vrs, values, function) -> None:
        access = self._access()
        table = access[("set", kind)]
        attrs = self.__dict__
        vrs, values = list(vrs), list(values)
        # Check every reference before writing any: a call with one bad reference writes nothing.
        for vr in vrs:
            if vr not in table and vr not in access[("get", kind)]:
                raise self._bad_reference(function, kind, vr)
        for vr, value in zip(vrs, values, strict=False):  # pythonfmu's zip semantics
            name = table.get(vr)
            if name is None:  # a variable of this type with its own setter: pythonfmu's path
                setter = self.vars[vr].setter
                if setter is None:
                    raise self._bad_reference(function, kind, vr)
                setter(value)
            else:
                attrs[name] = value

    def get_real(self, vrs):
        return self._get_values(Real, float, vrs, "getReal")

    def get_integer(self, vrs):
        return self._get_values(Integer, int, vrs, "getInteger")

    def get_boolean(self, vrs):
        return self._get_values(Boolean, bool, vrs, "getBoolean")

    def get_string(self, vrs):  # no String variables: any reference is an error
        vrs = list(vrs)
        if vrs:
            raise self._bad_reference("getString", "String", vrs[0])
        return []

    def set_real(self, vrs, values):
        self._set_values(Real, vrs, values, "setReal")

    def set_integer(self, vrs, values):
        self._set_values(Integer, vrs, values, "setInteger")

    def set_boolean(self, vrs, values):
        self._set_values(Boolean, vrs, values, "setBoolean")

    def set_string(self, vrs, values):
        vrs = list(vrs)
        if vrs:
            raise self._bad_reference("setString", "String", vrs[0])

    # -- model description -----------------------------------------------------------------------
    def to_xml(self, model_options=None) -> Element:
        root = super().to_xml(model_options or {})
        # communication steps must be integer multiples of the internal step (_check_step)
        root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "false")
        self._add_unit_definitions(root)
        self._rewrite_model_structure(root)
        return root

    def _add_unit_definitions(self, root: Element) -> None:
        used = sorted({v.unit for v in self.VARIABLES if v.fmi_type == "Real" and v.unit != "1"})
        if not used:
            return
        units = Element("UnitDefinitions")
        for name in used:
            unit = SubElement(units, "Unit", {"name": name})
            if BASE_UNITS[name] is not None:
                SubElement(unit, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[name].items()})
            if name in DISPLAY_UNITS:
                display, factor = DISPLAY_UNITS[name]
                SubElement(unit, "DisplayUnit", {"name": display, "factor": f"{factor:.16g}"})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, units)

    def _rewrite_model_structure(self, root: Element) -> None:
        index = {var.name: i + 1 for i, var in enumerate(self.vars.values())}
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = [v for v in self.VARIABLES if v.causality == "output"]
        if not outputs:
            return
        out_node = SubElement(structure, "Outputs")
        init_node = SubElement(structure, "InitialUnknowns")
        for var in outputs:
            deps = " ".join(str(index[d]) for d in var.depends)
            attrib = {"index": str(index[var.name]), "dependencies": deps}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in var.depends)
            SubElement(out_node, "Unknown", attrib)
            SubElement(init_node, "Unknown", {"index": str(index[var.name])})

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

    # -- FMU state -------------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict:
        values = {v.name: getattr(self, v.name) for v in self.VARIABLES}
        core = self.core_state() if self._run["built"] else None  # None: nothing built yet
        return copy.deepcopy({"format": STATE_FORMAT, "build": BUILD_ID, "model": self.modelName,
                              "vars": values, "run": self._run, "core": core})

    def _check_fmu_state(self, state) -> None:
        """Raise ValueError (with the reason) unless `state` is a whole state of this FMU."""
        what = "FMU state"
        if not isinstance(state, dict):
            raise ValueError(f"{what} is a {type(state).__name__}, not a foilcosim state")
        if state.get("format") != STATE_FORMAT:
            raise ValueError(f"{what} format {state.get('format')!r} unsupported "
                             f"(this FMU writes format {STATE_FORMAT})")
        if set(state) != _STATE_KEYS:
            raise ValueError(f"{what} has keys {sorted(state)}, expected {sorted(_STATE_KEYS)}")
        if state["model"] != self.modelName:
            raise ValueError(f"{what} belongs to FMU {state['model']!r}, not {self.modelName!r}")
        _check_build(state, self.modelName)
        values = state["vars"]
        if not isinstance(values, dict) or set(values) != set(self._by_name):
            extra = sorted(set(values) - set(self._by_name)) if isinstance(values, dict) else []
            missing = sorted(set(self._by_name) - set(values)) if isinstance(values, dict) else []
            raise ValueError(f"{what}: variables differ from this FMU's (unknown {extra}, "
                             f"missing {missing})")
        kinds = {"Real": (float, int), "Integer": (int,), "Boolean": (bool,)}
        for name, value in values.items():
            var = self._by_name[name]
            ok = isinstance(value, kinds[var.fmi_type]) and (
                var.fmi_type == "Boolean" or not isinstance(value, bool))
            if not ok:
                raise ValueError(f"{what}: {name} = {value!r} is not a {var.fmi_type}")
        run = state["run"]
        if not isinstance(run, dict) or set(run) != _RUN_KEYS:
            raise ValueError(f"{what}: bookkeeping {run!r} malformed (keys {sorted(_RUN_KEYS)})")
        n, h = run["n"], run["h_int"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"{what}: step index n = {n!r} is not an integer >= 0")
        if h is not None and not (isinstance(h, float) and math.isfinite(h) and h > 0.0):
            raise ValueError(f"{what}: internal step {h!r} is not a finite positive float")
        if not (isinstance(run["t0"], float) and math.isfinite(run["t0"])):
            raise ValueError(f"{what}: start time {run['t0']!r} is not a finite float")

    def _set_fmu_state(self, state: dict) -> None:
        """Validate `state` whole, then apply it as one transaction (rollback on failure)."""
        try:
            self._check_fmu_state(state)
        except ValueError as exc:
            self._fail(exc, "setFMUstate")
            raise
        state = copy.deepcopy(state)
        saved, built = self._get_fmu_state(), self._core_built
        try:
            self._apply_fmu_state(state)
        except Exception as exc:  # the core refused its part: roll back to `saved`, then fail
            self._core_built = built
            self._apply_fmu_state(saved)
            self._core_built = built
            error = ValueError(f"{self.modelName}: FMU state rejected by the model "
                               f"({type(exc).__name__}: {exc}); nothing applied")
            self._fail(error, "setFMUstate")
            raise error from exc

    def _apply_fmu_state(self, state: dict) -> None:
        changed = any(getattr(self, v.name) != state["vars"][v.name] for v in self._params)
        for name, value in state["vars"].items():
            setattr(self, name, value)
        self._run = state["run"]
        self._next = None
        if self._run["built"]:
            if not self._core_built or changed:  # a core built from other parameter values
                self.build()
                self._core_built = True
            self.restore_core_state(state["core"])

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict:
        """Decode serialized state bytes (JSON); ValueError with the reason if they are not one
        or were saved by another build.

        Only the encoding and the build are checked here (the instance is not known); the
        content is validated whole by setFMUstate."""
        try:
            decoded = json.loads(bytes(state).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"FMU state bytes ({len(state)} bytes) are not a serialized "
                             f"foilcosim state: {exc}") from None
        if not isinstance(decoded, dict) or decoded.get("format") != STATE_FORMAT:
            raise ValueError(f"FMU state bytes ({len(state)} bytes) decode to JSON that is not a "
                             f"foilcosim state of format {STATE_FORMAT}")
        _check_build(decoded, cls.__name__)
        return decoded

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


# ---------------------------------------------------------------------------------------------
# parameters declared on a core dataclass (foilsim.declarations)
# ---------------------------------------------------------------------------------------------
def declared_variables(cls, where: str, only=None) -> tuple[Var, ...]:
    """FMU parameters of the fields of core dataclass ``cls`` (all, or the names in ``only``),
    each from its declaration (:func:`foilsim.declarations.parameter`): start = the default,
    unit, low/high = the range, description, source (+ ``where``, the class's public path).
    A (heave, pitch) pair field becomes ``<name>_z``, ``<name>_theta``; a str field with
    ``choices`` an Integer index into them."""
    from foilsim.declarations import declared_parameters

    out = []
    for f, info in declared_parameters(cls, only):
        name, default = info.name or f.name, f.default
        source = f"{info.source} ({where})" if info.source else where
        low, high = info.range if info.range is not None else (None, None)
        if info.choices is not None:
            listed = ", ".join(f"{i} = {c}" for i, c in enumerate(info.choices))
            out.append(Var(name, "parameter", info.choices.index(default), "1",
                           f"{info.description} ({listed})", low=0,
                           high=len(info.choices) - 1, source=source))
        elif isinstance(default, tuple):
            for suffix, value, unit in zip(("z", "theta"), default, info.channel_units(),
                                           strict=True):
                out.append(Var(f"{name}_{suffix}", "parameter", float(value), unit,
                               f"{info.description} ({suffix} channel)", low=low, high=high,
                               source=source))
        else:
            value = default if isinstance(default, bool | int) else float(default)
            out.append(Var(name, "parameter", value, info.unit, info.description, low=low,
                           high=high, source=source))
    return tuple(out)


def declared_values(slave, cls, only=None) -> dict:
    """The keyword arguments of ``cls`` read back from the slave's parameters (the inverse of
    :func:`declared_variables`, :func:`foilsim.declarations.from_external`)."""
    from foilsim.declarations import external_names, from_external

    return from_external(cls, {n: getattr(slave, n) for n in external_names(cls, only)}, only)
