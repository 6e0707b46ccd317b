"""FMU variables of the component set: declaration and typed value access (FMI 2.0).

Holds:

- :class:`Var`, one FMU variable declared once (name, causality, start, unit, range,
  description, source) and its range check; explicit variability for Integer/Boolean variables;
- :class:`SlaveVariables`, the mixin of :class:`fmu_base.FoilSlave` that registers the declared
  variables with pythonfmu and serves fmi2Get/fmi2Set Real/Integer/Boolean/String: the same
  semantics as pythonfmu's Fmi2Slave, through per-type tables vr -> attribute name (or getter
  of a live output) instead of its per-variable checks, and the tables our native FMI layer
  reads directly (:meth:`fmu_base.FoilSlave.native_tables`). A get/set the FMU cannot honour (an
  unknown value reference, a variable of another type, any String reference) raises ValueError
  naming the FMU and the value reference, the instance marked failed first (every later doStep
  refused until fmi2Reset, or until a valid state is restored); a call with one bad reference
  writes nothing;
- :func:`declared_variables` / :func:`declared_values`: FMU parameters from the fields of a
  core dataclass (foilsim.declarations) and back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmu_description import _UnitReal
from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial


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


_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}


class SlaveVariables:
    """Mixin of :class:`fmu_base.FoilSlave`: its variables and their typed get/set access.

    Uses the slave's ``_by_name`` (name -> :class:`Var`), pythonfmu's ``vars`` (vr -> registered
    variable), ``modelName`` and ``_fail`` (mark the instance failed, log the message)."""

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

    def _direct_real_access(self, with_live: bool) -> tuple[dict, dict, list]:
        """``(get_real, set_real, live vrs)`` of :meth:`fmu_base.FoilSlave.native_tables`:
        vr -> attribute name of the Real variables read as ``self.__dict__[name]`` (with
        ``with_live``, the live Real outputs too, listed in live vrs), vr -> attribute name of
        those written as ``self.__dict__[name] = value``."""
        cls, tables = type(self), self._access()
        get_real = {vr: key for vr, key in tables[("get", Real)].items() if key.__class__ is str}
        set_real = dict(tables[("set", Real)])
        live_vrs = []
        if with_live:
            for vr, var in self.vars.items():
                decl = self._by_name.get(var.name)
                if (isinstance(var, Real) and decl is not None and decl.causality == "output"
                        and decl.depends and "." not in var.name and not hasattr(cls, var.name)):
                    get_real[vr] = var.name
                    live_vrs.append(vr)
        return get_real, set_real, live_vrs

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
