"""The master's Gauss-Seidel round in C: one ctypes call per macro step for all the FMU calls.

``GaussSeidel.round`` (foilcosim.master.orderings) runs, per macro step and per FMU instance in
schedule order: gather the Real inputs from the signal vector, ``fmi2SetReal``, ``fmi2DoStep``,
``fmi2GetReal`` into the signal vector. In Python that is three ctypes calls per FMU (about
0.8 us each, the ctypes floor) plus the loop. :class:`NativeRound` hands the same schedule to
``foil_gs_round`` (components/native/round/gsround.c, built by foilcosim.nativebuild): the
same FMU functions (the FMU's own exported FMI 2.0 symbols, any FMU) with the same arguments
in the same order, so the results are bit-identical; a status above fmi2Warning stops the
round there and is raised as the same ``FMICallException`` as the Python path.

Used only for schedules whose every instance has Real inputs without a connection
transformation and Real outputs only (the master's ``general`` cases stay in Python), and
unless ``FOILCOSIM_NATIVE_ROUND=0``; without a C compiler the master keeps its Python round.
"""

from __future__ import annotations

import ctypes
import functools
import os

import numpy as np
from fmpy.fmi1 import FMICallException

SWITCH = "FOILCOSIM_NATIVE_ROUND"
"""Environment variable: "0" keeps the master's Python round."""
CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")


class _Op(ctypes.Structure):
    _fields_ = [
        ("component", ctypes.c_void_p),
        ("set_real", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("n_in", ctypes.c_size_t),
        ("vr_in", ctypes.c_void_p),
        ("src", ctypes.c_void_p),
        ("in_buf", ctypes.c_void_p),
        ("is_step", ctypes.c_int64),
        ("n_out", ctypes.c_size_t),
        ("vr_out", ctypes.c_void_p),
        ("out", ctypes.c_void_p),
    ]


@functools.lru_cache(maxsize=1)
def _function():
    """foil_gs_round from the built library as (GIL released, GIL held), or None (no
    compiler, switched off)."""
    if os.environ.get(SWITCH, "1").strip() == "0":
        return None
    from foilcosim.nativebuild import build_round_library

    library, _ = build_round_library()
    if library is None:
        return None
    out = []
    for loader in (ctypes.CDLL, ctypes.PyDLL):
        fn = loader(str(library)).foil_gs_round
        fn.restype = ctypes.c_int64
        fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, ctypes.c_double,
                       ctypes.c_double, ctypes.POINTER(ctypes.c_int32),
                       ctypes.POINTER(ctypes.c_int32)]
        out.append(fn)
    return tuple(out)


def _embeds_python(sl) -> bool:
    """True for an FMU with our native layer (components/native): its every call takes the
    GIL anyway, so the round may keep holding it (measured: about 1 us per FMU per step)."""
    dll = getattr(sl.fmu, "dll", None)
    try:
        return dll is not None and bool(getattr(dll, "foilcosim_native_layer", None))
    except (AttributeError, OSError):
        return False


def _address(fn) -> int | None:
    """The C address of a raw ctypes function (None for a Python wrapper)."""
    if not isinstance(fn, ctypes._CFuncPtr):
        return None
    return ctypes.cast(fn, ctypes.c_void_p).value


class NativeRound:
    """The schedule ``[(is_step, slave), ...]`` (``Schedule.gs_ops``) as a C array of ops.

    Build with :meth:`compile` (None when the C round cannot run this schedule); ``run(t, h)``
    does one round and returns None, or ``(slave, FMICallException)`` of the first failure.
    The arrays the C code reads (value references, index and input buffers, the signal
    vector) are the slaves' own, kept alive by the slaves and by this object.
    """

    def __init__(self, fn, ops, slaves, signals):
        self._fn, self._ops, self._slaves, self._signals = fn, ops, slaves, signals
        self._n = len(slaves)
        self._call, self._status = ctypes.c_int32(0), ctypes.c_int32(0)
        self._args = (ctypes.addressof(ops), self._n, signals.ctypes.data)

    @classmethod
    def compile(cls, schedule) -> NativeRound | None:
        fns = _function()
        if fns is None or not schedule:
            return None
        for _, sl in schedule:  # the master's general cases stay in its Python round
            if sl.n_in_int or sl.n_in_bool or sl.in_real_scale is not None:
                return None
            if sl.n_out_int or sl.n_out_bool:
                return None
        signals = schedule[0][1].signals
        if any(sl.signals is not signals for _, sl in schedule):
            return None
        if not (signals.dtype == np.float64 and signals.flags.c_contiguous):
            return None
        ops = (_Op * len(schedule))()
        slaves = []
        for op, (is_step, sl) in zip(ops, schedule, strict=True):
            addresses = [_address(f) for f in (sl._setReal, sl._getReal, sl._doStep)]
            if None in addresses:  # wrapped calls (fmpy's checked methods, a bench's timers)
                return None
            src, buf = sl.in_real_src, sl.in_real_buf
            if sl.n_in_real and not (src.dtype == np.intp and buf.dtype == np.float64
                                     and src.flags.c_contiguous and buf.flags.c_contiguous
                                     and np.intp(0).itemsize == 8):
                return None
            op.component = sl._c.value if isinstance(sl._c, ctypes.c_void_p) else sl._c
            op.set_real, op.get_real, op.do_step = addresses
            op.n_in = sl.n_in_real
            op.vr_in = ctypes.addressof(sl.in_real_vr)
            op.src = src.ctypes.data
            op.in_buf = buf.ctypes.data
            op.is_step = 1 if is_step else 0
            op.n_out = sl.n_out_real
            op.vr_out = ctypes.addressof(sl.out_real_vr)
            op.out = ctypes.cast(sl.out_real_ptr, ctypes.c_void_p).value
            slaves.append(sl)
        # the GIL: held through the round when every FMU is ours (Python inside), else
        # released as by the Python round's ctypes calls (other FMUs may run in parallel)
        fn = fns[1] if all(_embeds_python(sl) for sl in slaves) else fns[0]
        return cls(fn, ops, slaves, signals)

    def run(self, t: float, h: float):
        """One round: None, or (slave or None, exception) of the first failure."""
        try:
            k = self._fn(*self._args, t, h, self._call, self._status)
        except Exception as exc:  # noqa: BLE001 - a Python error left set by an FMU call
            return None, exc
        if k < 0:
            return None
        return self._slaves[k], FMICallException(CALLS[self._call.value], self._status.value)
