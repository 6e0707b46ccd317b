"""System records shared by the harness tests (imported as a module: tests/harness is on sys.path).

``closed_loop_records`` is the paper's closed loop with the port names of issues 3-5, for tests
that need no FMUs; ``mock_system`` wires the mock FMUs of mock_fmus/.
"""

from __future__ import annotations

from foilcosim.ssd import (
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    ParameterSet,
    System,
)
from foilcosim.system import CONNECTIONS

# connectors of the mock FMUs (mock_fmus/hmock_*.py)
MOCK_CONNECTORS = {
    "MockCounter": [
        Connector("y", "output", "Real"), Connector("n", "output", "Integer"),
        Connector("last_time", "output", "Real"), Connector("flag", "output", "Boolean"),
    ],
    "MockGain": [Connector("u", "input", "Real"), Connector("y", "output", "Real")],
    "MockIntegrator": [
        Connector("u", "input", "Real"), Connector("m", "input", "Integer"),
        Connector("b", "input", "Boolean"), Connector("x", "output", "Real"),
        Connector("m_seen", "output", "Integer"), Connector("b_seen", "output", "Boolean"),
    ],
    "MockFailer": [Connector("u", "input", "Real"), Connector("y", "output", "Real")],
}


def mock_system(components, connections, step_size=0.125, stop_time=1.0, parameter_sets=None,
                name="MockSystem"):
    """A system of mock FMUs.

    components: list of (instance name, model identifier); connections: 'a.y -> b.u' strings;
    parameter_sets: instance -> {variable: (type, value)} (bound to resources/<instance>.ssv).
    """
    psets = {
        inst: ParameterSet(f"{inst}_parameters", values)
        for inst, values in (parameter_sets or {}).items()
    }
    comps = [
        Component(inst, f"resources/{ident}.fmu", MOCK_CONNECTORS[ident],
                  f"resources/{inst}.ssv" if inst in psets else None)
        for inst, ident in components
    ]
    conns = []
    for text in connections:
        a, b = (s.strip() for s in text.split("->"))
        conns.append(Connection(*a.split("."), *b.split(".")))
    return System(name, comps, conns, DefaultExperiment(0.0, stop_time, step_size), psets)


def closed_loop_records(step_size: float = 0.005):
    """The paper's closed loop (issues 3-5 port names) as records, for FMU-free tests.

    Declared reference, plant, sensor, estimator, observer, controller, actuator; parameter sets
    for plant and controller.
    """
    ref = ("z_ref", "z_ref_dot", "z_ref_ddot", "theta_ref", "theta_ref_dot", "theta_ref_ddot")
    ref_units = ("m", "m/s", "m/s2", "rad", "rad/s", "rad/s2")
    meas = ("z", "theta", "z_dot", "theta_dot")
    meas_units = ("m", "rad", "m/s", "rad/s")

    def real(names, kind, units):
        return [Connector(n, kind, "Real", u) for n, u in zip(names, units, strict=True)]

    flaps = ("flap_fore", "flap_aft")
    comps = [
        Component("reference", "resources/HeightReference.fmu", real(ref, "output", ref_units)),
        Component(
            "plant", "resources/HydrofoilPlant.fmu",
            real(flaps, "input", ("rad", "rad")) + real(meas, "output", meas_units)
            + real(("dist_z", "dist_theta", "z_ddot"), "output", ("m/s2", "rad/s2", "m/s2")),
            "resources/plant.ssv",
        ),
        Component(
            "sensor", "resources/MotionSensor.fmu",
            real(meas, "input", meas_units) + real(("z_ddot",), "input", ("m/s2",))
            + real(tuple(f"{m}_meas" for m in meas), "output", meas_units)
            + real(("acc_z_meas",), "output", ("m/s2",)),
        ),
        Component(
            "estimator", "resources/StateEstimator.fmu",
            real(tuple(f"{m}_meas" for m in meas), "input", meas_units)
            + real(("acc_z_meas",), "input", ("m/s2",)) + real(flaps, "input", ("rad", "rad"))
            + real(meas, "output", meas_units),
        ),
        Component(
            "observer", "resources/DisturbanceObserver.fmu",
            real(meas, "input", meas_units) + real(flaps, "input", ("rad", "rad"))
            + real(ref, "input", ref_units)
            + real(("dhat_z", "dhat_theta"), "output", ("m/s2", "rad/s2")),
        ),
        Component(
            "controller", "resources/AfontsmcController.fmu",
            real(meas, "input", meas_units) + real(ref, "input", ref_units)
            + real(("dhat_z", "dhat_theta"), "input", ("m/s2", "rad/s2"))
            + real(("excess_fore", "excess_aft", "limit_excess_fore", "limit_excess_aft"),
                   "input", ("rad",) * 4)
            + real(("cmd_fore", "cmd_aft", "s_z", "s_theta", "gain_hat"), "output",
                   ("rad", "rad", "1", "1", "1")),
            "resources/controller.ssv",
        ),
        Component(
            "actuator", "resources/FlapActuator.fmu",
            real(("cmd_fore", "cmd_aft"), "input", ("rad", "rad"))
            + real(flaps + ("excess_fore", "excess_aft", "limit_excess_fore",
                            "limit_excess_aft"), "output", ("rad",) * 6),
        ),
    ]
    psets = {
        "plant": ParameterSet("plant_parameters", {
            "significant_wave_height": ("Real", 1.5),
            "encounter_angle": ("Real", 0.1 + 0.2),  # not a short decimal: exact round trip
            "seed": ("Integer", 7),
            "waves": ("Boolean", True),
        }),
        "controller": ParameterSet("controller_parameters", {"label": ("String", 'a<b&"c"')}),
    }
    return System(
        "FshcClosedLoop", comps, CONNECTIONS,  # the real system's wiring
        DefaultExperiment(0.0, 100.0, step_size), psets,
    )


# dependencies of the closed loop: only the actuator has direct feedthrough (cmd -> flap, excesses)
CLOSED_LOOP_DEPS = {
    "reference": {},
    "plant": {v: [] for v in ("z", "theta", "z_dot", "theta_dot", "dist_z", "dist_theta",
                              "z_ddot")},
    "sensor": {f"{v}_meas": [] for v in ("z", "theta", "z_dot", "theta_dot", "acc_z")},
    "estimator": {v: [] for v in ("z", "theta", "z_dot", "theta_dot")},
    "observer": {"dhat_z": [], "dhat_theta": []},
    "controller": {v: [] for v in ("cmd_fore", "cmd_aft", "s_z", "s_theta", "gain_hat")},
    "actuator": {
        "flap_fore": ["cmd_fore"], "flap_aft": ["cmd_aft"],
        "excess_fore": ["cmd_fore"], "excess_aft": ["cmd_aft"],
        "limit_excess_fore": ["cmd_fore"], "limit_excess_aft": ["cmd_aft"],
    },
}
