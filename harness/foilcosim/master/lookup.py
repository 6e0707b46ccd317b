"""Finding a component or a ``'component.variable'`` of a set-up master, with close names in
the error message."""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping

from .errors import ConfigurationError

__all__ = ["close_names", "find_slave", "find_variable"]


def close_names(name: str, candidates: Iterable[str]) -> str:
    """``'; close names: a, b'`` for the up to five candidates closest to `name`, or ''."""
    close = difflib.get_close_matches(name, list(candidates), n=5, cutoff=0.6)
    return f"; close names: {', '.join(close)}" if close else ""


def find_slave(by_name: Mapping, name: str):
    """The slave named `name` in `by_name` (component name -> slave), or ConfigurationError."""
    sl = by_name.get(name)
    if sl is None:
        raise ConfigurationError(
            f"unknown component {name!r}; components: {', '.join(by_name)}"
            f"{close_names(name, by_name)}"
        )
    return sl


def find_variable(by_name: Mapping, name: str, what: str):
    """(slave, ModelVariable) of ``'component.variable'`` `name`; `what` ('override',
    'record', 'get') names the request in the ConfigurationError."""
    comp, sep, var = name.partition(".")
    if not sep or not var:
        raise ConfigurationError(f"{what} {name!r}: expected 'component.variable'")
    if comp not in by_name:
        raise ConfigurationError(
            f"{what} {name!r}: unknown component {comp!r}; components: "
            f"{', '.join(by_name)}{close_names(comp, by_name)}"
        )
    sl = by_name[comp]
    v = sl.variables.get(var)
    if v is None:
        everything = [f"{s.name}.{n}" for s in by_name.values() for n in s.variables]
        raise ConfigurationError(
            f"{what} {name!r}: component {comp!r} ({sl.source}) has no variable {var!r}"
            f"{close_names(name, everything)}"
        )
    return sl, v
