"""Values set during initialization: type coercion, the ``.ssv``-then-overrides list, setting.

Per component the values are the parameter sets' (``.ssv``) values in document order, then the
``MasterOptions.overrides``; a later value of the same variable replaces an earlier one. Only
non-constant parameters and inputs not driven by a connection can be overridden.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

from .errors import ConfigurationError
from .lookup import close_names, find_variable

__all__ = ["coerce_value", "start_values", "apply_values"]

_INT32 = (-(2**31), 2**31 - 1)
_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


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
        return _real(value, name)
    if vtype in ("Integer", "Enumeration"):
        return _integer(value, vtype, name)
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


def _real(value: Any, name: str) -> float:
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


def _integer(value: Any, vtype: str, name: str) -> int:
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


def start_values(system, by_name: Mapping, overrides: Mapping[str, Any]
                 ) -> dict[str, list[tuple[Any, Any]]]:
    """Per component: (ModelVariable, value) to set in initialization, .ssv then overrides.

    `by_name` maps component name -> slave (with ``variables``), in the system's order.
    """
    connected = {(c.end_element, c.end_connector): c for c in system.connections}
    values: dict[str, dict[str, tuple[Any, Any]]] = {name: {} for name in by_name}
    for comp_name, pset in system.parameter_sets.items():
        sl = by_name[comp_name]
        for pname, (_t, value) in pset.values.items():
            v = sl.variables[pname]
            values[comp_name][pname] = (v, coerce_value(value, v.type, f"{comp_name}.{pname}"))
    for name, value in dict(overrides).items():
        sl, v = find_variable(by_name, name, "override")
        settable = v.causality in ("parameter", "input") and v.variability != "constant"
        if not settable:
            names = [
                f"{s.name}.{n}" for s in by_name.values() for n, x in s.variables.items()
                if x.causality in ("parameter", "input") and x.variability != "constant"
            ]
            raise ConfigurationError(
                f"override {name!r}: causality {v.causality}, variability {v.variability}; "
                f"only non-constant parameters and inputs can be set"
                f"{close_names(name, names)}"
            )
        if (sl.name, v.name) in connected:
            raise ConfigurationError(
                f"override {name!r}: the input is driven by the connection "
                f"{connected[(sl.name, v.name)]}; a value set here would be overwritten"
            )
        values[sl.name][v.name] = (v, coerce_value(value, v.type, f"override {name}"))
    return {k: list(d.values()) for k, d in values.items()}


def apply_values(fmu, values: list[tuple[Any, Any]]) -> None:
    """Set (ModelVariable, value) pairs on an fmpy FMU, one set call per FMI type."""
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
