"""How a macro step t_k -> t_k+1 is ordered: one small strategy class per master algorithm.

Every ordering has the same interface (:class:`Ordering`): built from the slaves and their
compiled :class:`~foilcosim.master.schedule.Schedule`, it describes its round (``schedule``,
one line per FMU operation) and does one round (``round(t_k, h)``), raising
:class:`~foilcosim.master.errors.SimulationError` for a failed FMU call.

Gauss-Seidel (default). Components are stepped in :func:`foilcosim.graph.gauss_seidel_order`;
each step sets the component's inputs from the latest outputs of its drivers (drivers already
stepped in this round give t_k+1 values, the others t_k values), calls doStep(t_k, h) and reads
its outputs. Direct-feedthrough components are refreshed as :mod:`foilcosim.master.schedule`
states, so recorded outputs are consistent and a chain through a feedthrough component has no
extra delay.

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
"""

from __future__ import annotations

from collections.abc import Sequence

from fmpy.fmi1 import FMICallException

from ..gsround import NativeRound
from .errors import call_failure
from .schedule import Schedule
from .slave import Slave

__all__ = ["Ordering", "GaussSeidel", "Jacobi", "JacobiPlain", "STRATEGIES", "ORDERINGS"]


class Ordering:
    """A master algorithm: the order of the FMU calls of one macro step.

    Parameters
    ----------
    slaves : sequence of Slave
        Every component, in system order (bound: after ``Slave.bind``).
    plan : Schedule

    Attributes
    ----------
    schedule : list of str
        The round, one ``'step X'`` / ``'refresh X'`` / ... line per operation.
    refresh_init : list of Slave
        Refreshed, in this order, after the initial exchange (every ordering resolves
        feedthrough at initialization).
    """

    name = ""

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        self.slaves = list(slaves)
        self.refresh_init = list(plan.refresh_all)
        self.schedule: list[str] = []

    def round(self, t: float, h: float) -> None:
        """One macro step from t = t_k [s] with step h [s]."""
        raise NotImplementedError


class GaussSeidel(Ordering):
    """Step the components one after another, each seeing its drivers' latest outputs."""

    name = "gauss-seidel"

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        super().__init__(slaves, plan)
        self._gs_ops = plan.gs_ops
        self._gs_fast = None
        self._native = None
        self.schedule = [("step " if k else "refresh ") + sl.name for k, sl in plan.gs_ops]

    def round(self, t: float, h: float) -> None:
        ops = self._gs_fast
        if ops is None:
            ops = self._gs_fast = self._compile_gs_fast()
            self._native = NativeRound.compile(self._gs_ops)  # None: the Python round
        if self._native is not None:  # the same calls in C (foilcosim.gsround)
            failed = self._native.run(t, h)
            if failed is not None:
                raise call_failure(failed[0], t, failed[1]) from None
            return
        self._round_gs_real(ops, t, h)

    # the per-step fast path: compiled once, then one flat loop over ctypes calls -----------

    def _compile_gs_fast(self) -> list:
        """The Gauss-Seidel schedule as flat tuples of the bound ctypes calls and buffers.

        The same calls as :meth:`Slave.set_inputs` / ``do_step`` / ``read_outputs`` in the same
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
            raise call_failure(sl, t, e) from None


class Jacobi(Ordering):
    """Set every input from the outputs at t_k, step all, read all, refresh feedthrough."""

    name = "jacobi"

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        super().__init__(slaves, plan)
        self._refresh_all = self._refresh_after_step(plan)
        self.schedule = (
            ["set inputs " + sl.name for sl in self.slaves]
            + ["step " + sl.name for sl in self.slaves]
            + ["read outputs " + sl.name for sl in self.slaves]
            + ["refresh " + sl.name for sl in self._refresh_all]
        )

    @staticmethod
    def _refresh_after_step(plan: Schedule) -> list[Slave]:
        return list(plan.refresh_all)

    def round(self, t: float, h: float) -> None:
        sl = None
        try:
            for sl in self.slaves:
                sl.set_inputs()
            for sl in self.slaves:
                sl.do_step(t, h)
            for sl in self.slaves:
                sl.read_outputs()
            for sl in self._refresh_all:
                sl.set_inputs()
                sl.read_outputs()
        except Exception as e:
            raise call_failure(sl, t, e) from None


class JacobiPlain(Jacobi):
    """Jacobi without the feedthrough refresh after a step (libcosim's fixed-step algorithm)."""

    name = "jacobi-plain"

    @staticmethod
    def _refresh_after_step(plan: Schedule) -> list[Slave]:
        return []


STRATEGIES: dict[str, type[Ordering]] = {
    cls.name: cls for cls in (GaussSeidel, Jacobi, JacobiPlain)
}
"""Ordering name (``MasterOptions.ordering``) -> strategy class."""

ORDERINGS = tuple(STRATEGIES)
"""The ordering names: ('gauss-seidel', 'jacobi', 'jacobi-plain')."""
