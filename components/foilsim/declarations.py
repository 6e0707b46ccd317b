"""Parameters declared once: a dataclass field with its unit, allowed range, description, source.

A core parameter dataclass declares each field with :func:`parameter`::

    chi: tuple = parameter((2.0, 2.0), "1/s", (1e-3, 1e3), "linear surface gain", "Sec. 3")

and every consumer reads that declaration (:func:`parameter_info`): the FMU adapters build their
parameter variables from it (name, start value = the default, unit, min/max, description and
source in the modelDescription), so a default, unit or range is written in one place.

Conventions. A (heave, pitch) pair field has a tuple default; its unit may be one string (both
channels) or a (heave, pitch) pair of strings; its range applies to both channels. ``range`` is
the closed envelope [lo, hi] the FMU checks before the core sees the value; the core's own
checks (open bounds such as n > 1, relations such as p < q) come after it. ``choices`` lists the
values of a str field (an FMU Integer index into it). ``name`` is the external (FMU) name when
the field's own is too generic (e.g. ``enabled``). Units follow the FMU unit strings ("1" =
dimensionless).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

__all__ = [
    "ParameterInfo", "declared_parameters", "external_names", "from_external", "parameter",
    "parameter_info", "to_external",
]

_KEY = "foilsim.parameter"


@dataclass(frozen=True)
class ParameterInfo:
    """Metadata of one parameter field (see the module docstring)."""

    unit: str | tuple[str, str] = "1"
    range: tuple[float, float] | None = None
    description: str = ""
    source: str = ""
    choices: tuple[str, ...] | None = None
    name: str | None = None

    def channel_units(self) -> tuple[str, str]:
        """(heave, pitch) units of a pair field."""
        return self.unit if isinstance(self.unit, tuple) else (self.unit, self.unit)


def parameter(default: Any, unit: str | tuple[str, str] = "1",
              range: tuple[float, float] | None = None, description: str = "",  # noqa: A002
              source: str = "", *, choices: tuple[str, ...] | None = None,
              name: str | None = None) -> Any:
    """A dataclass field with default ``default`` and its :class:`ParameterInfo`."""
    if choices is not None and default not in choices:
        raise ValueError(f"parameter: default {default!r} is not one of {choices}")
    info = ParameterInfo(unit, None if range is None else tuple(range), description, source,
                         None if choices is None else tuple(choices), name)
    return dataclasses.field(default=default, metadata={_KEY: info})


def parameter_info(f: dataclasses.Field) -> ParameterInfo:
    """The declaration of field ``f`` (a field declared without :func:`parameter`: an error)."""
    try:
        return f.metadata[_KEY]
    except KeyError:
        raise ValueError(f"field {f.name!r} is not declared with foilsim.declarations.parameter "
                         "(unit, range, description)") from None


def declared_parameters(cls, only=None) -> list[tuple[dataclasses.Field, ParameterInfo]]:
    """(field, info) of every field of dataclass ``cls`` (or of the names in ``only``), in
    declaration order."""
    fields = dataclasses.fields(cls)
    if only is not None:
        unknown = set(only) - {f.name for f in fields}
        if unknown:
            raise ValueError(f"{cls.__name__}: no fields {sorted(unknown)}")
        fields = [f for f in fields if f.name in only]
    return [(f, parameter_info(f)) for f in fields]


def external_names(cls, only=None) -> list[str]:
    """The external (FMU) names of the fields of ``cls``: ``name`` or the field's own, a pair
    field as ``<name>_z`` and ``<name>_theta``."""
    out = []
    for f, info in declared_parameters(cls, only):
        name = info.name or f.name
        out += [f"{name}_z", f"{name}_theta"] if isinstance(f.default, tuple) else [name]
    return out


def to_external(obj, only=None) -> dict[str, Any]:
    """External name -> value of the declared fields of dataclass instance ``obj`` (a choice
    as its index, a pair as two entries): the values an FMU's parameters hold for ``obj``."""
    out: dict[str, Any] = {}
    for f, info in declared_parameters(type(obj), only):
        name, value = info.name or f.name, getattr(obj, f.name)
        if info.choices is not None:
            out[name] = info.choices.index(value)
        elif isinstance(f.default, tuple):
            out[f"{name}_z"], out[f"{name}_theta"] = value
        else:
            out[name] = value
    return out


def from_external(cls, values, only=None) -> dict[str, Any]:
    """The keyword arguments of ``cls`` from external name -> value (the inverse of
    :func:`to_external`; a choice index out of range is a ValueError naming the parameter)."""
    kwargs: dict[str, Any] = {}
    for f, info in declared_parameters(cls, only):
        name = info.name or f.name
        if info.choices is not None:
            index = values[name]
            if isinstance(index, str) and index in info.choices:
                kwargs[f.name] = index
                continue
            if isinstance(index, bool) or not isinstance(index, int) or not (
                    0 <= index < len(info.choices)):
                raise ValueError(f"{cls.__name__}: {name} = {index!r}: allowed values are 0.."
                                 f"{len(info.choices) - 1} ({', '.join(info.choices)})")
            kwargs[f.name] = info.choices[index]
        elif isinstance(f.default, tuple):
            kwargs[f.name] = (values[f"{name}_z"], values[f"{name}_theta"])
        else:
            kwargs[f.name] = values[name]
    return kwargs
