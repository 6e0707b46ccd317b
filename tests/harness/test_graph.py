"""Connection graph: feedthrough order, Gauss-Seidel step order, algebraic loops (no FMUs)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from harness_systems import CLOSED_LOOP_DEPS, closed_loop_records, mock_system

from foilcosim.graph import (
    AlgebraicLoopError,
    feedthrough_components,
    feedthrough_graph,
    feedthrough_order,
    gauss_seidel_order,
    output_dependencies,
)
from foilcosim.ssd import System

GAIN = {"y": ["u"]}
INTEG = {"x": [], "m_seen": [], "b_seen": []}
COUNTER = {"y": [], "n": [], "last_time": [], "flag": []}


def _reordered(system: System, names: list[str]) -> System:
    comps = [system.component(n) for n in names]
    return System(system.name, comps, system.connections, system.experiment,
                  system.parameter_sets)


def test_closed_loop_gauss_seidel_order_is_the_physical_one():
    system = closed_loop_records()
    assert feedthrough_components(system, CLOSED_LOOP_DEPS) == ["actuator"]
    order = gauss_seidel_order(system, CLOSED_LOOP_DEPS)
    assert order == ["reference", "plant", "sensor", "estimator", "observer", "controller",
                     "actuator"]


def test_closed_loop_order_also_with_feedthrough_observer_and_controller():
    # dhat = L + g H and u = B^-1(...) use the measured z_dot etc. directly: both may declare
    # direct feedthrough from the measurements (not from the flaps/excess); the order holds.
    deps = dict(CLOSED_LOOP_DEPS)
    meas = ["z", "theta", "z_dot", "theta_dot"]
    deps["observer"] = {"dhat_z": meas, "dhat_theta": meas}
    deps["controller"] = {v: meas + ["dhat_z", "dhat_theta"] for v in ("cmd_fore", "cmd_aft")}
    system = closed_loop_records()
    feedthrough_order(system, deps)  # no algebraic loop
    assert gauss_seidel_order(system, deps) == [
        "reference", "plant", "sensor", "estimator", "observer", "controller", "actuator",
    ]


def test_cycle_breaking_rule_follows_declaration_order():
    # declared backwards: reference (no inputs) is ready first; then the loop is blocked and the
    # earliest-declared state component (controller) is placed, after which Kahn continues:
    # actuator (driven by controller only), plant (by actuator), sensor (by plant), estimator
    # (by sensor, actuator), observer (by estimator, actuator).
    system = _reordered(closed_loop_records(),
                        ["actuator", "controller", "observer", "estimator", "sensor", "plant",
                         "reference"])
    assert gauss_seidel_order(system, CLOSED_LOOP_DEPS) == [
        "reference", "controller", "actuator", "plant", "sensor", "estimator", "observer",
    ]


def test_acyclic_chain_is_ordered_by_data_flow_not_declaration():
    system = mock_system(
        [("integ", "MockIntegrator"), ("gain", "MockGain"), ("counter", "MockCounter")],
        ["counter.y -> gain.u", "gain.y -> integ.u"],
    )
    deps = {"integ": INTEG, "gain": GAIN, "counter": COUNTER}
    assert gauss_seidel_order(system, deps) == ["counter", "gain", "integ"]


def test_feedthrough_order_is_topological():
    system = closed_loop_records()
    order = feedthrough_order(system, CLOSED_LOOP_DEPS)
    pos = {p: i for i, p in enumerate(order)}
    succ = feedthrough_graph(system, CLOSED_LOOP_DEPS)
    assert set(pos) == set(succ)
    n_edges = 0
    for a, bs in succ.items():
        for b in bs:
            assert pos[a] < pos[b], (a, b)
            n_edges += 1
    assert n_edges == len(system.connections) + 6  # + the actuator's 6 internal edges
    chain = [("controller", "cmd_fore"), ("actuator", "cmd_fore"), ("actuator", "flap_fore"),
             ("plant", "flap_fore")]
    assert [pos[p] for p in chain] == sorted(pos[p] for p in chain)


def test_two_gains_in_a_loop_are_an_algebraic_loop():
    system = mock_system([("g1", "MockGain"), ("g2", "MockGain")],
                         ["g1.y -> g2.u", "g2.y -> g1.u"])
    with pytest.raises(AlgebraicLoopError) as info:
        feedthrough_order(system, {"g1": GAIN, "g2": GAIN})
    err = info.value
    assert err.components == ["g1", "g2"]
    assert err.loop == [("g1", "u"), ("g1", "y"), ("g2", "u"), ("g2", "y")]
    assert "g1.u -> g1.y -> g2.u -> g2.y -> g1.u" in str(err)


def test_default_all_inputs_dependencies_close_an_algebraic_loop():
    # an observer that does not declare its dependencies "may depend on all inputs", including
    # the applied flaps: actuator -> observer -> controller -> actuator becomes algebraic.
    deps = dict(CLOSED_LOOP_DEPS)
    deps["observer"] = {"dhat_z": None, "dhat_theta": None}
    deps["controller"] = {"cmd_fore": None, "cmd_aft": None}
    with pytest.raises(AlgebraicLoopError) as info:
        feedthrough_order(closed_loop_records(), deps)
    assert {"observer", "controller", "actuator"} <= set(info.value.components)


def test_loop_through_state_components_is_not_algebraic():
    system = mock_system([("i2", "MockIntegrator"), ("i1", "MockIntegrator")],
                         ["i1.x -> i2.u", "i2.x -> i1.u"])
    deps = {"i1": INTEG, "i2": INTEG}
    feedthrough_order(system, deps)
    assert gauss_seidel_order(system, deps) == ["i2", "i1"]  # blocked: earliest declared


def test_explicit_order_must_be_a_permutation():
    system = closed_loop_records()
    good = ["actuator", "plant", "sensor", "estimator", "reference", "observer", "controller"]
    assert gauss_seidel_order(system, CLOSED_LOOP_DEPS, good) == good
    with pytest.raises(ValueError, match=r"missing \['controller'\].*unknown \['ctrl'\]"):
        gauss_seidel_order(system, CLOSED_LOOP_DEPS,
                           ["reference", "plant", "sensor", "estimator", "observer", "ctrl",
                            "actuator"])
    with pytest.raises(ValueError, match=r"repeated \['plant'\]"):
        gauss_seidel_order(system, CLOSED_LOOP_DEPS,
                           ["reference", "plant", "plant", "sensor", "estimator", "observer",
                            "controller", "actuator"])


def test_output_dependencies_from_model_structure():
    var = SimpleNamespace
    u, v = var(name="u", causality="input"), var(name="v", causality="input")
    s = var(name="s", causality="local")
    y1, y2, y3 = (var(name=n, causality="output") for n in ("y1", "y2", "y3"))
    md = SimpleNamespace(
        modelVariables=[u, v, s, y1, y2, y3],
        outputs=[
            SimpleNamespace(variable=y1, dependencies=[]),  # dependencies=""
            SimpleNamespace(variable=y2, dependencies=None),  # no attribute: all inputs
            SimpleNamespace(variable=y3, dependencies=[u, s]),  # s is no input: dropped
        ],
    )
    assert output_dependencies(md) == {
        "y1": frozenset(), "y2": frozenset({"u", "v"}), "y3": frozenset({"u"}),
    }


def test_output_dependencies_of_the_mock_fmus(mock_fmus):
    from fmpy import read_model_description

    gain = output_dependencies(read_model_description(str(mock_fmus["MockGain"])))
    counter = output_dependencies(read_model_description(str(mock_fmus["MockCounter"])))
    assert gain == {"y": frozenset({"u"})}
    assert counter == {k: frozenset() for k in COUNTER}
