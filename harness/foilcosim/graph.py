"""Connection graph of an SSP system: direct-feedthrough order, step order, algebraic loops.

Two graphs are built from a :class:`foilcosim.ssd.System` and, per component, the direct
dependencies of its outputs on its inputs (FMI 2.0 ``ModelStructure/Outputs/Unknown``
``dependencies``: an empty list means no direct feedthrough, a missing attribute means the
output may depend on every input):

1. The direct-feedthrough graph on ports (component, variable). Edges: every connection
   ``output -> input``, and inside a component ``input -> output`` for each output that depends
   directly on that input. :func:`feedthrough_order` is a topological order of it; a cycle is an
   algebraic loop (the value of a port would depend on itself within one communication point)
   and raises :class:`AlgebraicLoopError` naming the components and variables of the loop.

2. The component graph: edge A -> B when an output of A drives an input of B.
   :func:`gauss_seidel_order` gives the order in which a Gauss-Seidel master steps the
   components. Rule: Kahn's algorithm, taking among the ready components (all drivers already
   placed) the earliest declared; when blocked by a cycle, place the earliest-declared remaining
   component without direct-feedthrough outputs (a "state" component, whose outputs do not
   depend on its current inputs, so it can be stepped with last round's inputs), or, if every
   remaining component has feedthrough, the earliest-declared remaining one; then continue. An
   explicit order may be given instead; it must be a permutation of the components.

For the paper's closed loop declared as reference, plant, observer, controller, actuator (the
actuator has direct feedthrough cmd -> flap and cmd -> excess) the rule gives reference, plant,
observer, controller, actuator: the plant integrates with the flap angles of the previous
communication point, everything downstream sees the new state in the same macro step.

No units or equations of the paper (Niu et al. 2025) are involved: this is plumbing.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from .ssd import System

__all__ = [
    "Port",
    "AlgebraicLoopError",
    "output_dependencies",
    "normalize_dependencies",
    "feedthrough_graph",
    "feedthrough_order",
    "feedthrough_components",
    "component_graph",
    "gauss_seidel_order",
]

Port = tuple[str, str]
"""A variable of a component: (component name, variable name)."""

Dependencies = Mapping[str, Mapping[str, Iterable[str] | None]]


class AlgebraicLoopError(ValueError):
    """A cycle in the direct-feedthrough graph.

    Parameters
    ----------
    loop : sequence of Port
        The ports of the cycle in data-flow order (the first port follows the last).

    Attributes
    ----------
    loop : list of Port
    components : list of str
        The components on the loop, in loop order, without repetition.
    """

    def __init__(self, loop: Sequence[Port]):
        self.loop = list(loop)
        comps: list[str] = []
        for c, _ in self.loop:
            if c not in comps:
                comps.append(c)
        self.components = comps
        path = " -> ".join(f"{c}.{v}" for c, v in [*self.loop, self.loop[0]])
        super().__init__(
            f"algebraic loop through components {', '.join(comps)}: {path} (every output on it "
            "depends directly on its input; break it with a component without direct "
            "feedthrough)"
        )


def output_dependencies(model_description: Any) -> dict[str, frozenset[str]]:
    """Direct dependencies of an FMU's outputs on its inputs.

    Parameters
    ----------
    model_description : fmpy.model_description.ModelDescription

    Returns
    -------
    dict
        Output name -> frozenset of input names it depends on directly. An output listed with
        ``dependencies=""`` maps to the empty set; an output without the attribute, or missing
        from ``ModelStructure/Outputs``, maps to all inputs (FMI 2.0 section 2.2.8). Dependencies
        on non-inputs (states, parameters) are dropped: they do not couple components.
    """
    inputs = frozenset(v.name for v in model_description.modelVariables if v.causality == "input")
    deps: dict[str, frozenset[str]] = {}
    for u in model_description.outputs:
        if u.dependencies is None:
            deps[u.variable.name] = inputs
        else:
            deps[u.variable.name] = frozenset(
                d.name for d in u.dependencies if d.causality == "input"
            )
    for v in model_description.modelVariables:
        if v.causality == "output" and v.name not in deps:
            deps[v.name] = inputs
    return deps


def normalize_dependencies(
    system: System, dependencies: Dependencies
) -> dict[str, dict[str, frozenset[str]]]:
    """Complete and normalise a dependency mapping for `system`.

    Parameters
    ----------
    system : System
    dependencies : mapping
        Component -> {output -> iterable of inputs, or None for "all inputs"}. A component
        missing from the mapping, or an output used by a connection but missing from its entry,
        is taken to depend on all of the component's input connectors (the FMI default).

    Returns
    -------
    dict
        Component -> {output -> frozenset of inputs}, covering every component.
    """
    out: dict[str, dict[str, frozenset[str]]] = {}
    for comp in system.components:
        inputs = frozenset(k.name for k in comp.connectors if k.kind == "input")
        given = dependencies.get(comp.name)
        d: dict[str, frozenset[str]] = {}
        if given is not None:
            for o, ins in given.items():
                d[o] = inputs if ins is None else frozenset(ins)
        for k in comp.connectors:
            if k.kind == "output" and k.name not in d:
                d[k.name] = inputs
        out[comp.name] = d
    return out


def feedthrough_components(system: System, dependencies: Dependencies) -> list[str]:
    """Components with at least one output depending directly on an input, declared order."""
    deps = normalize_dependencies(system, dependencies)
    return [c.name for c in system.components if any(deps[c.name].values())]


def feedthrough_graph(system: System, dependencies: Dependencies) -> dict[Port, list[Port]]:
    """The direct-feedthrough graph on ports (successor lists).

    Parameters
    ----------
    system : System
    dependencies : mapping
        See :func:`normalize_dependencies`.

    Returns
    -------
    dict
        Port -> list of successor ports. Nodes: every connection end and every output of the
        dependency mapping; edges: connections, and input -> output inside a component when the
        output depends directly on the input.
    """
    deps = normalize_dependencies(system, dependencies)
    succ: dict[Port, list[Port]] = {}

    def node(p: Port) -> None:
        succ.setdefault(p, [])

    for comp in system.components:
        for o, ins in deps[comp.name].items():
            node((comp.name, o))
            for i in sorted(ins):
                node((comp.name, i))
                succ[(comp.name, i)].append((comp.name, o))
    for c in system.connections:
        a, b = (c.start_element, c.start_connector), (c.end_element, c.end_connector)
        node(a)
        node(b)
        succ[a].append(b)
    return succ


def _port_key(system: System):
    index = {c.name: i for i, c in enumerate(system.components)}
    kinds = {
        (c.name, k.name): (0 if k.kind == "input" else 1)
        for c in system.components
        for k in c.connectors
    }
    return lambda p: (index.get(p[0], len(index)), kinds.get(p, 1), p[1])


def feedthrough_order(system: System, dependencies: Dependencies) -> list[Port]:
    """Topological order of the direct-feedthrough graph.

    Ties are broken by component declaration order, inputs before outputs, then name, so the
    order is deterministic.

    Parameters
    ----------
    system : System
    dependencies : mapping
        See :func:`normalize_dependencies`.

    Returns
    -------
    list of Port
        Every node of :func:`feedthrough_graph`; a port comes after every port it depends on
        within one communication point.

    Raises
    ------
    AlgebraicLoopError
        If the graph has a cycle.
    """
    succ = feedthrough_graph(system, dependencies)
    key = _port_key(system)
    indeg = {p: 0 for p in succ}
    for ss in succ.values():
        for s in ss:
            indeg[s] += 1
    heap = [(key(p), p) for p, n in indeg.items() if n == 0]
    heapq.heapify(heap)
    order: list[Port] = []
    while heap:
        _, p = heapq.heappop(heap)
        order.append(p)
        for s in succ[p]:
            indeg[s] -= 1
            if indeg[s] == 0:
                heapq.heappush(heap, (key(s), s))
    if len(order) < len(succ):
        raise AlgebraicLoopError(_find_cycle(succ, {p for p, n in indeg.items() if n > 0}, key))
    return order


def _find_cycle(succ: dict[Port, list[Port]], remaining: set[Port], key) -> list[Port]:
    """A cycle among `remaining` (every remaining node has a remaining predecessor)."""
    pred: dict[Port, list[Port]] = {p: [] for p in remaining}
    for p in remaining:
        for s in succ[p]:
            if s in remaining:
                pred[s].append(p)
    start = min(remaining, key=key)
    seen: dict[Port, int] = {}
    walk: list[Port] = []
    p = start
    while p not in seen:
        seen[p] = len(walk)
        walk.append(p)
        p = min(pred[p], key=key)
    cycle = walk[seen[p]:][::-1]  # predecessors walked backwards: reverse to data-flow order
    i = min(range(len(cycle)), key=lambda j: key(cycle[j]))
    return cycle[i:] + cycle[:i]


def component_graph(system: System) -> dict[str, list[str]]:
    """Component -> components it drives (declared order, no self edges, no repeats)."""
    succ: dict[str, list[str]] = {c.name: [] for c in system.components}
    for c in system.connections:
        a, b = c.start_element, c.end_element
        if a != b and a in succ and b in succ and b not in succ[a]:
            succ[a].append(b)
    return succ


def gauss_seidel_order(
    system: System,
    dependencies: Dependencies,
    order: Sequence[str] | None = None,
) -> list[str]:
    """The order in which a Gauss-Seidel master steps the components.

    Parameters
    ----------
    system : System
    dependencies : mapping
        See :func:`normalize_dependencies` (used to tell state components from feedthrough ones).
    order : sequence of str, optional
        An explicit order; validated to be a permutation of the component names.

    Returns
    -------
    list of str
        Component names. Rule (module docstring): Kahn's algorithm with the earliest-declared
        ready component first; when blocked by a cycle, the earliest-declared remaining component
        without direct-feedthrough outputs (else the earliest-declared remaining one) is placed.

    Raises
    ------
    ValueError
        If `order` is not a permutation of the components.
    """
    names = system.component_names
    if order is not None:
        order = list(order)
        missing = [n for n in names if n not in order]
        extra = [n for n in order if n not in names]
        dups = sorted({n for n in order if order.count(n) > 1})
        if missing or extra or dups:
            raise ValueError(
                f"explicit order {order}: not a permutation of the components {names} "
                f"(missing {missing}, unknown {extra}, repeated {dups})"
            )
        return order
    succ = component_graph(system)
    ft = set(feedthrough_components(system, dependencies))
    npred = {n: 0 for n in names}
    for a in names:
        for b in succ[a]:
            npred[b] += 1
    remaining = list(names)  # declared order
    result: list[str] = []
    while remaining:
        ready = [n for n in remaining if npred[n] == 0]
        if ready:
            pick = ready[0]
        else:
            state = [n for n in remaining if n not in ft]
            pick = state[0] if state else remaining[0]
        remaining.remove(pick)
        result.append(pick)
        for b in succ[pick]:
            if b in remaining:
                npred[b] -= 1
    return result
