"""The exchange plan: the recording vector's layout and each component's inputs and outputs.

The recording vector holds every connected output and every variable named in
``MasterOptions.record``, per component in system order, grouped Real, Integer (and
Enumeration), Boolean (one float64 each; Integers and Booleans are recorded as floats). Each
component's outputs are one contiguous slice of it: fmi2GetReal writes straight into the vector.
Each input is gathered from the vector by index, with the connection's unit conversion or SSP
transformation (``foilcosim.sspfiles.conversion``): Reals ``factor x + offset`` (skipped when
every one is the identity), Integers and Booleans a mapping table. The master's C round
(:mod:`foilcosim.master.fmiround`) does the gathering and the FMI calls from these buffers.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigurationError
from .lookup import find_variable
from .slave import Slave, vr_array

__all__ = ["plan_exchange"]


def plan_exchange(system, slaves: Sequence[Slave], by_name: Mapping[str, Slave],
                  exchanges: Mapping, record: Sequence[str]
                  ) -> tuple[list[str], list[str | None], np.ndarray]:
    """Fill every slave's exchange buffers; return (names, units, recording vector).

    `exchanges` maps each connection to its conversion (``identity``, ``factor``, ``offset``,
    ``table``), as :func:`foilcosim.ssd.connection_exchanges` gives it.
    """
    reads: dict[str, list[str]] = {sl.name: [] for sl in slaves}
    for c in system.connections:
        lst = reads[c.start_element]
        if c.start_connector not in lst:
            lst.append(c.start_connector)
    for name in record:
        sl, v = find_variable(by_name, name, "record")
        if v.type == "String":
            raise ConfigurationError(f"record {name!r}: String variables cannot be recorded")
        if v.name not in reads[sl.name]:
            reads[sl.name].append(v.name)
    index: dict[tuple[str, str], int] = {}
    names: list[str] = []
    units: list[str | None] = []
    for sl in slaves:
        _plan_outputs(sl, [sl.variables[n] for n in reads[sl.name]], index, names, units)
    signals = np.zeros(len(names))

    inputs: dict[str, list[tuple[Any, int, Any]]] = {sl.name: [] for sl in slaves}
    for c in system.connections:
        sl = by_name[c.end_element]
        inputs[sl.name].append((sl.variables[c.end_connector],
                                index[(c.start_element, c.start_connector)],
                                exchanges[c]))
    for sl in slaves:
        _plan_inputs(sl, inputs[sl.name])
    return names, units, signals


def _plan_outputs(sl: Slave, vs: list, index: dict, names: list, units: list) -> None:
    """Append `sl`'s recorded variables `vs` to the vector layout; set its output buffers."""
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
    sl.out_real_vr = vr_array([v.valueReference for v in real])
    i0 = sl.out_start + len(real)
    sl.out_int_vr = vr_array([v.valueReference for v in ints])
    sl.out_int_arr = (ctypes.c_int * max(len(ints), 1))()
    sl.out_int_view = np.ctypeslib.as_array(sl.out_int_arr)[: len(ints)]
    sl.out_int_slice = slice(i0, i0 + len(ints))
    i1 = i0 + len(ints)
    sl.out_bool_vr = vr_array([v.valueReference for v in bools])
    sl.out_bool_arr = (ctypes.c_int * max(len(bools), 1))()
    sl.out_bool_view = np.ctypeslib.as_array(sl.out_bool_arr)[: len(bools)]
    sl.out_bool_slice = slice(i1, i1 + len(bools))


def _plan_inputs(sl: Slave, ins: list[tuple[Any, int, Any]]) -> None:
    """Set `sl`'s input buffers from (ModelVariable, vector index, conversion) triples."""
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
    sl.in_real_vr = vr_array([v.valueReference for v, _ in real])
    sl.in_real_src = np.array([i for _, i in real], dtype=np.intp)
    sl.in_real_buf = np.zeros(max(len(real), 1))
    sl.in_int_vr = vr_array([v.valueReference for v, _ in ints])
    sl.in_int_src = np.array([i for _, i in ints], dtype=np.intp)
    sl.in_int_arr = (ctypes.c_int * max(len(ints), 1))()
    sl.in_bool_vr = vr_array([v.valueReference for v, _ in bools])
    sl.in_bool_src = np.array([i for _, i in bools], dtype=np.intp)
    sl.in_bool_arr = (ctypes.c_int * max(len(bools), 1))()
