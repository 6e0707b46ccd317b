"""When a direct-feedthrough component is refreshed (inputs set, outputs re-read, no doStep).

A component F is direct feedthrough when one of its outputs depends on an input
(:func:`foilcosim.graph.output_dependencies`). In the Gauss-Seidel round F is refreshed whenever
a component that reads F's outputs is about to step and one of F's drivers has changed since F's
outputs were read (the feedthrough drivers of F are refreshed first, transitively); at the end of
the round every feedthrough component whose drivers changed after its last read is refreshed as
well. Refreshes of one group go in feedthrough order (:func:`foilcosim.graph.feedthrough_order`).
So a chain through a feedthrough component has no extra delay wherever F sits in the step order.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..graph import (
    feedthrough_order,
    gauss_seidel_order,
    normalize_dependencies,
    output_dependencies,
)
from .errors import ConfigurationError
from .slave import Slave

__all__ = ["Schedule", "order_system", "compile_schedule"]


def order_system(system, mds: Mapping[str, Any], order: Sequence[str] | None):
    """(deps, feedthrough_ports, step_order) of `system` with model descriptions `mds`.

    deps: component -> output -> the inputs it depends on (normalized); feedthrough_ports:
    :func:`foilcosim.graph.feedthrough_order`; step_order: the Gauss-Seidel step order
    (:func:`foilcosim.graph.gauss_seidel_order`, `order` if given). Raises
    AlgebraicLoopError for a cycle of direct feedthrough, ConfigurationError for a bad `order`.
    """
    deps = normalize_dependencies(
        system, {name: output_dependencies(md) for name, md in mds.items()})
    feedthrough_ports = feedthrough_order(system, deps)
    try:
        step_order = gauss_seidel_order(system, deps, order)
    except ValueError as e:
        raise ConfigurationError(f"MasterOptions.order: {e}") from None
    return deps, feedthrough_ports, step_order


@dataclass
class Schedule:
    """The compiled refresh plan.

    Attributes
    ----------
    gs_ops : list of (int, Slave)
        The Gauss-Seidel round: (1, slave) steps it, (0, slave) refreshes it.
    refresh_all : list of Slave
        Every feedthrough component in feedthrough order (the initial exchange, and the
        refresh after a Jacobi round).
    """

    gs_ops: list[tuple[int, Slave]]
    refresh_all: list[Slave]


def compile_schedule(system, slaves: Sequence[Slave], by_name: Mapping[str, Slave],
                     deps: Mapping[str, Mapping[str, Iterable[str]]],
                     feedthrough_ports: Sequence[tuple[str, str]],
                     step_order: Sequence[str]) -> Schedule:
    """The Gauss-Seidel round in `step_order` with its refreshes, and the full refresh list.

    `deps` maps component -> output -> the inputs it depends on (normalized).
    """
    by = by_name
    drivers: dict[str, list[str]] = {sl.name: [] for sl in slaves}
    ft_drivers: dict[str, set[str]] = {sl.name: set() for sl in slaves}
    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a not in drivers[b]:
            drivers[b].append(a)
        if a != b and any(c.end_connector in ins for ins in deps[b].values()):
            ft_drivers[b].add(a)
    ft_readers: dict[str, list[str]] = {sl.name: [] for sl in slaves}
    for b, srcs in ft_drivers.items():
        for a in srcs:
            ft_readers[a].append(b)
    # refresh order: the components of the feedthrough outputs in feedthrough order
    ft_port_order = [comp for comp, var in feedthrough_ports if deps[comp].get(var)]

    def refresh_ops(group: set[str]) -> list[tuple[int, Slave]]:
        ops: list[tuple[int, Slave]] = []
        for comp in ft_port_order:
            if comp in group and not (ops and ops[-1][1].name == comp):
                ops.append((0, by[comp]))
        return ops

    dirty: set[str] = set()

    def needs(x: str, visiting: frozenset = frozenset()) -> bool:
        if x in dirty:
            return True
        return any(needs(y, visiting | {x}) for y in ft_drivers[x] if y not in visiting)

    def closure(targets: Iterable[str]) -> set[str]:
        group: set[str] = set()
        stack = [t for t in targets if needs(t)]
        while stack:
            x = stack.pop()
            if x in group:
                continue
            group.add(x)
            stack.extend(y for y in ft_drivers[x] if needs(y) and y not in group)
        return group

    def refresh(group: set[str], ops: list) -> None:
        ops.extend(refresh_ops(group))
        for x in group:
            dirty.update(ft_readers[x])
        dirty.difference_update(group)

    gs: list[tuple[int, Slave]] = []
    for name in step_order:
        refresh(closure(drivers[name]), gs)
        gs.append((1, by[name]))
        dirty.discard(name)
        dirty.update(ft_readers[name])
    refresh(closure([sl.name for sl in slaves if sl.feedthrough]), gs)
    all_ft = {sl.name for sl in slaves if sl.feedthrough}
    return Schedule(gs, [sl for _, sl in refresh_ops(all_ft)])
