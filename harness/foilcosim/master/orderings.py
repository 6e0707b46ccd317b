"""How a macro step t_k -> t_k+1 is ordered: one small strategy class per master algorithm.

Every ordering has the same interface (:class:`Ordering`): built from the slaves and their
compiled :class:`~foilcosim.master.schedule.Schedule`, it describes its round (``schedule``,
one line per FMU operation), states it as a ``program`` of set/step/get operations, and does
one round (``round(t_k, h)``) by running that program in the master's C round
(:class:`foilcosim.master.fmiround.Round`, the same for every ordering), raising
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

from .fmiround import Round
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
    program : list of (str, Slave)
        The round as ``("set" | "step" | "get", slave)`` operations, in call order: what
        :class:`foilcosim.master.fmiround.Round` executes (compiled at the first round, after every
        slave is bound).
    refresh_init : list of Slave
        Refreshed, in this order, after the initial exchange (every ordering resolves
        feedthrough at initialization).
    """

    name = ""

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        self.slaves = list(slaves)
        self.refresh_init = list(plan.refresh_all)
        self.schedule: list[str] = []
        self.program: list[tuple[str, Slave]] = []
        self._round: Round | None = None

    def prepare(self) -> None:
        """Compile the program into the C round (after every slave is bound; else at the first
        round). ConfigurationError when the round library cannot be built."""
        if self._round is None and self.program:
            self._round = Round.compile(self.program, self.program[0][1].signals)

    def round(self, t: float, h: float) -> None:
        """One macro step from t = t_k [s] with step h [s]."""
        if self._round is None:
            self.prepare()
        if self._round is not None:  # None: no component, nothing to call
            self._round.run(t, h)


def refresh(sl: Slave) -> list[tuple[str, Slave]]:
    """A feedthrough refresh: inputs set, outputs re-read, no doStep."""
    return [("set", sl), ("get", sl)]


class GaussSeidel(Ordering):
    """Step the components one after another, each seeing its drivers' latest outputs."""

    name = "gauss-seidel"

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        super().__init__(slaves, plan)
        self.schedule = [("step " if k else "refresh ") + sl.name for k, sl in plan.gs_ops]
        for is_step, sl in plan.gs_ops:
            self.program += [("set", sl), ("step", sl), ("get", sl)] if is_step else refresh(sl)


class Jacobi(Ordering):
    """Set every input from the outputs at t_k, step all, read all, refresh feedthrough."""

    name = "jacobi"

    def __init__(self, slaves: Sequence[Slave], plan: Schedule):
        super().__init__(slaves, plan)
        after = self._refresh_after_step(plan)
        self.schedule = (
            ["set inputs " + sl.name for sl in self.slaves]
            + ["step " + sl.name for sl in self.slaves]
            + ["read outputs " + sl.name for sl in self.slaves]
            + ["refresh " + sl.name for sl in after]
        )
        self.program = ([("set", sl) for sl in self.slaves]
                        + [("step", sl) for sl in self.slaves]
                        + [("get", sl) for sl in self.slaves]
                        + [op for sl in after for op in refresh(sl)])

    @staticmethod
    def _refresh_after_step(plan: Schedule) -> list[Slave]:
        return list(plan.refresh_all)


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
