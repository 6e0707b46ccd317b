"""The master's round of FMI calls, in C: one ctypes call per macro step for every FMU call.

Every master algorithm (:mod:`foilcosim.master.orderings`) and the initial exchange
(:mod:`foilcosim.master.initialization`) is a sequence of ``(operation, slave)`` pairs:

    ``"set"``   gather the slave's inputs from the signal vector (Reals with the connection's
                ``factor x + offset`` when it is not the identity, Integers and Booleans through
                their mapping tables) and fmi2SetReal / fmi2SetInteger / fmi2SetBoolean;
    ``"step"``  fmi2DoStep(t, h, fmi2True);
    ``"get"``   fmi2GetReal / fmi2GetInteger / fmi2GetBoolean into the slave's slice of the
                signal vector (Integers and Booleans as floats).

:meth:`Round.compile` turns it once into an array of C ops (one per FMI call, calls with no
values left out) for ``foil_round`` (components/native/round/gsround.c, built by
:func:`foilcosim.nativebuild.build_round_library`), which calls the FMUs' own exported FMI 2.0
functions in that order. :meth:`Round.run` does one round: a status above fmi2Warning stops it
there and raises :class:`~foilcosim.master.errors.SimulationError` for fmpy's
``FMICallException(function, status)`` naming the component (``Slave.failed_status`` updated);
a Python exception raised inside an FMU call is reported the same way for the component whose
call was running.

The GIL: held through the round when every FMU has our native layer (each of its calls takes
the GIL anyway), else released as by a plain ctypes call (other FMUs may run threads).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence

import numpy as np
from fmpy.fmi1 import FMICallException

from .errors import ConfigurationError, call_failure
from .slave import FMI_CALLS

__all__ = ["Round", "OPERATIONS"]

OPERATIONS = ("set", "step", "get")
SET_REAL, SET_INTEGER, SET_BOOLEAN, DO_STEP, GET_REAL, GET_INTEGER, GET_BOOLEAN = range(7)
FUNCTION = FMI_CALLS
"""The FMI function of each op kind (the names ``Slave.functions`` maps to addresses)."""

_P = ctypes.c_void_p


class _Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int64), ("component", _P), ("fn", _P), ("n", ctypes.c_size_t),
                ("vr", _P), ("index", _P), ("real_buf", _P), ("int_buf", _P), ("factor", _P),
                ("offset", _P), ("map_start", _P), ("map_from", _P), ("map_to", _P),
                ("out", _P)]


class _Round(ctypes.Structure):
    _fields_ = [("ops", _P), ("n_ops", ctypes.c_size_t), ("signals", _P),
                ("t", ctypes.c_double), ("h", ctypes.c_double),
                ("at", ctypes.c_int64), ("status", ctypes.c_int64)]


@functools.lru_cache(maxsize=1)
def _functions():
    """foil_round from the built library as (GIL released, GIL held); ConfigurationError when
    it cannot be built (the master has no other round)."""
    from foilcosim.nativebuild import build_round_library

    library, reason = build_round_library()
    if library is None:
        raise ConfigurationError(
            "the master's round (components/native/round/gsround.c) cannot be built: "
            f"{reason}; the master needs a C compiler (cc or gcc, or $CC)")
    out = []
    for loader in (ctypes.CDLL, ctypes.PyDLL):
        fn = loader(str(library)).foil_round
        fn.restype = ctypes.c_int64  # one argument, a prepared c_void_p: no argtypes to convert
        out.append(fn)
    return tuple(out)


def _address(obj) -> int | None:
    """The C address of a numpy array's data or of a ctypes object (None for None)."""
    if obj is None:
        return None
    if isinstance(obj, np.ndarray):
        return obj.ctypes.data
    return ctypes.addressof(obj)


def _int64(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.int64)


def _tables(maps: Sequence[dict], keep: list):
    """(map_start, map_from, map_to) addresses of per-value mapping tables (None: all empty)."""
    if not any(maps):
        return None, None, None
    start, src, dst = [0], [], []
    for table in maps:
        for a, b in table.items():
            src.append(int(a))
            dst.append(int(b))
        start.append(len(src))
    arrays = [_int64(start), _int64(src or [0]), _int64(dst or [0])]
    keep.extend(arrays)
    return tuple(a.ctypes.data for a in arrays)


class Round:
    """A compiled sequence of FMI calls (module docstring); :meth:`run` does it once."""

    def __init__(self, calls: list[tuple[int, object]], signals: np.ndarray, gil_held: bool):
        self.calls = calls  # (kind, slave) per op: the failing one is named from it
        self._keep: list = []
        self._ops = (_Op * max(len(calls), 1))()
        self._struct = _Round(ctypes.addressof(self._ops), len(calls), signals.ctypes.data)
        self._signals = signals
        self._fn = _functions()[1 if gil_held else 0]
        self._arg = ctypes.c_void_p(ctypes.addressof(self._struct))

    @classmethod
    def compile(cls, program: Sequence[tuple[str, object]], signals: np.ndarray) -> Round:
        """The round of ``(operation, slave)`` pairs (module docstring) over the signal vector
        `signals` (float64, C-contiguous: the one every slave was bound to)."""
        if not (signals.dtype == np.float64 and signals.flags.c_contiguous):
            raise ValueError("Round.compile: the signal vector must be C-contiguous float64")
        specs = []
        for operation, sl in program:
            if operation not in OPERATIONS:
                raise ValueError(f"Round.compile: operation {operation!r} not in {OPERATIONS}")
            specs.extend(_op_specs(operation, sl))
        slaves = {id(sl): sl for _, sl in program}.values()
        gil_held = bool(slaves) and all(getattr(sl, "embeds_python", False) for sl in slaves)
        rnd = cls([(spec["kind"], sl) for spec, sl in specs], signals, gil_held)
        for op, (spec, sl) in zip(rnd._ops, specs, strict=False):
            rnd._fill(op, spec, sl)
        return rnd

    def _fill(self, op, spec: dict, sl) -> None:
        kind = spec["kind"]
        op.kind, op.component, op.n = kind, sl.component_address, spec.get("n", 0)
        op.fn = sl.functions[FUNCTION[kind]]
        for name in ("vr", "index", "real_buf", "int_buf", "factor", "offset"):
            obj = spec.get(name)
            if obj is not None:
                self._keep.append(obj)
                setattr(op, name, _address(obj))
        if "maps" in spec:
            op.map_start, op.map_from, op.map_to = _tables(spec["maps"], self._keep)
        if "out" in spec:  # the slave's slice of the signal vector
            address = self._signals.ctypes.data + 8 * spec["out"]
            if kind == GET_REAL:
                op.real_buf = address
            else:
                op.out = address

    def run(self, t: float, h: float) -> None:
        """One round from t = t_k [s] with step h [s]; SimulationError for a failed call."""
        s = self._struct
        s.t, s.h = t, h
        try:
            k = self._fn(self._arg)
        except Exception as exc:  # noqa: BLE001 - a Python error left set inside an FMU call
            raise call_failure(self.calls[self._struct.at][1], t, exc) from None
        if k >= 0:
            kind, sl = self.calls[k]
            raise call_failure(sl, t, FMICallException(FUNCTION[kind],
                                                       self._struct.status)) from None


def _op_specs(operation: str, sl) -> list[tuple[dict, object]]:
    """The C ops of one operation on slave `sl` (its exchange plan, foilcosim.master.exchange)."""
    ops = []
    if operation == "step":
        ops.append({"kind": DO_STEP})
    elif operation == "set":
        if sl.n_in_real:
            scale = sl.in_real_scale
            ops.append({"kind": SET_REAL, "n": sl.n_in_real, "vr": sl.in_real_vr,
                        "index": _int64(sl.in_real_src), "real_buf": sl.in_real_buf,
                        "factor": None if scale is None else np.ascontiguousarray(scale[0]),
                        "offset": None if scale is None else np.ascontiguousarray(scale[1])})
        if sl.n_in_int:
            ops.append({"kind": SET_INTEGER, "n": sl.n_in_int, "vr": sl.in_int_vr,
                        "index": _int64(sl.in_int_src), "int_buf": sl.in_int_arr,
                        "maps": sl.in_int_map})
        if sl.n_in_bool:
            ops.append({"kind": SET_BOOLEAN, "n": sl.n_in_bool, "vr": sl.in_bool_vr,
                        "index": _int64(sl.in_bool_src), "int_buf": sl.in_bool_arr,
                        "maps": sl.in_bool_map})
    else:
        if sl.n_out_real:
            ops.append({"kind": GET_REAL, "n": sl.n_out_real, "vr": sl.out_real_vr,
                        "out": sl.out_start})
        if sl.n_out_int:
            ops.append({"kind": GET_INTEGER, "n": sl.n_out_int, "vr": sl.out_int_vr,
                        "int_buf": sl.out_int_arr, "out": sl.out_int_slice.start})
        if sl.n_out_bool:
            ops.append({"kind": GET_BOOLEAN, "n": sl.n_out_bool, "vr": sl.out_bool_vr,
                        "int_buf": sl.out_bool_arr, "out": sl.out_bool_slice.start})
    return [(spec, sl) for spec in ops]
