"""The closed-loop FSHC system of the paper (Fig. 2) as typed SSP records, and its SSP files.

    HeightReference -> controller -> FlapActuator -> HydrofoilPlant
                        ^  ^   ^          |  excess        |  z, theta, z_dot, theta_dot,
                        |  |   +----------+                v  z_ddot (true)
                        |  |                          MotionSensor
                        |  |                               |  z_meas, ..., acc_z_meas
                        |  +---- z, theta, ... ---- StateEstimator <- applied flaps
                        |                                  |
                        +----- dhat ----- DisturbanceObserver <- applied flaps, reference

Component names (the contract of every study, override and third-party run): ``reference``,
``plant``, ``sensor``, ``estimator``, ``observer``, ``controller``, ``actuator``, declared in that
order so that the Gauss-Seidel order is reference -> plant -> sensor -> estimator -> observer ->
controller -> actuator (sampled-data loop without extra delay; the estimator ticks in the same
macro step as the sensor; see docs/decisions.md). The observer and the controller read the
estimator's outputs (``estimator.z`` -> ``z`` etc.), the estimator the sensor's
(``sensor.z_meas`` -> ``z_meas``) and the applied flaps; the plant's own outputs stay the true
states, recorded for the metrics. The plant's true vertical acceleration ``z_ddot`` feeds the
sensor's optional acc_z channel, read by the estimator only with ``use_acc_z``. With their
defaults the sensor and the estimator pass the states through bit for bit (docs/decisions.md,
"Motion sensor", "State estimator"), so the archives' defaults are the paper's loop. The three
controllers have identical ports, so a system differs from another only by the controller
component's ``source``.

Connectors and parameter sets are derived from the FMUs' model descriptions (names, causality,
types, units and start values are declared once, in the FMU scripts); the .ssv of each component
lists every parameter with its value, so a third-party engine runs exactly what we run.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from fmpy import read_model_description

from foilcosim.fmubuild import ROOT
from foilcosim.scenarios import scenario_parameters
from foilcosim.ssd import (
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    ParameterSet,
    System,
    pack_ssp,
    write_ssp_folder,
)
from foilcosim.sspfiles.validate import _fmu_unit

CONTROLLERS = {
    "tsmc": "TsmcController",
    "fotsmc": "FotsmcController",
    "afontsmc": "AfontsmcController",
    "lqr": "LqrController",  # the linear baseline (foilsim.lqr), a reference row
}
FIXED_COMPONENTS = {
    "reference": "HeightReference",
    "plant": "HydrofoilPlant",
    "sensor": "MotionSensor",
    "estimator": "StateEstimator",
    "observer": "DisturbanceObserver",
    "actuator": "FlapActuator",
}
ORDER = ("reference", "plant", "sensor", "estimator", "observer", "controller", "actuator")
SSP_SOURCES = ROOT / "ssp" / "ClosedLoop"
SYSTEM_NAME = "FshcClosedLoop"
DEFAULT_STEP = 0.005  # macro step [s] (docs/model.md section 8)
DEFAULT_STOP = 100.0  # run length [s] (docs/model.md section 8)

_REF = ("z_ref", "z_ref_dot", "z_ref_ddot", "theta_ref", "theta_ref_dot", "theta_ref_ddot")
_MEAS = ("z", "theta", "z_dot", "theta_dot")


def _connections() -> tuple[Connection, ...]:
    wires = []
    wires += [("plant", v, "sensor", v) for v in _MEAS]
    wires += [("plant", "z_ddot", "sensor", "z_ddot")]  # the optional acc_z channel's input
    wires += [("sensor", f"{v}_meas", "estimator", f"{v}_meas") for v in (*_MEAS, "acc_z")]
    for target in ("controller", "observer"):
        wires += [("reference", v, target, v) for v in _REF]
        wires += [("estimator", v, target, v) for v in _MEAS]
    wires += [("observer", v, "controller", v) for v in ("dhat_z", "dhat_theta")]
    wires += [("controller", v, "actuator", v) for v in ("cmd_fore", "cmd_aft")]
    for v in ("flap_fore", "flap_aft"):
        wires += [("actuator", v, target, v) for target in ("plant", "estimator", "observer")]
    wires += [("actuator", v, "controller", v) for v in ("excess_fore", "excess_aft",
                                                         "limit_excess_fore", "limit_excess_aft")]
    return tuple(Connection(*w) for w in wires)


CONNECTIONS = _connections()

# Parameter values of the system that differ from the FMUs' own start values. Kept empty: the
# FMUs' start values ARE the archives' values (HeightReference.mode = 0, regulation), so hosts
# that ignore parameter bindings run the same scenario (tests/system/test_ecos.py checks it).
SYSTEM_DEFAULTS: dict[str, dict[str, object]] = {}
# The one ParameterSet name of every .ssv of an archive: ecos applies the sets of one name
# (``--parameterSet``), libcosim the first binding of each component.
PARAMETER_SET_NAME = "initialValues"


def model_identifiers(controller: str) -> dict[str, str]:
    """Component name -> model identifier for a controller: a key of :data:`CONTROLLERS` or
    the path of a controller FMU (:mod:`foilcosim.controller_fmu`, its modelIdentifier)."""
    from foilcosim.controller_fmu import ControllerError, inspect_controller, is_controller_path

    if is_controller_path(controller):
        ident = inspect_controller(controller).model_identifier
        if ident in FIXED_COMPONENTS.values():
            raise ControllerError(f"controller FMU {controller}: its modelIdentifier {ident!r} "
                                  "is that of another component of the loop; rename it")
    else:
        ident = CONTROLLERS[controller]
    ids = dict(FIXED_COMPONENTS, controller=ident)
    return {name: ids[name] for name in ORDER}


def component_fmu(name: str, ident: str, controller: str, fmu_dir: Path) -> Path:
    """The FMU file of component ``name``: a path controller's own file, else fmu_dir/ID.fmu."""
    from foilcosim.controller_fmu import controller_path, is_controller_path

    if name == "controller" and is_controller_path(controller):
        return controller_path(controller)
    return Path(fmu_dir) / f"{ident}.fmu"


def _controller_contract(controller: str, mds: Mapping, merged: dict) -> tuple[Connection, ...]:
    """A path controller: checked against the port contract (units: ours are the source
    connectors'), the connections into it limited to the inputs it has, and the scenario's
    controller settings limited to the parameters it declares."""
    from foilcosim.controller_fmu import inspect_controller, standard_inputs

    units = {}
    for name, source in standard_inputs():
        comp, var = source.split(".")
        v = next(x for x in mds[comp].modelVariables if x.name == var)
        units[name] = _fmu_unit(v)
    ctrl = inspect_controller(controller, units)
    if "controller" in merged:
        merged["controller"] = {k: v for k, v in merged["controller"].items()
                                if k in ctrl.parameters}
    return tuple(c for c in CONNECTIONS
                 if c.end_element != "controller" or c.end_connector in ctrl.inputs)


def _connectors(md) -> tuple[Connector, ...]:
    kinds = ("input", "output", "parameter")
    return tuple(
        Connector(v.name, v.causality, v.type, v.unit if v.type == "Real" else None)
        for v in md.modelVariables if v.causality in kinds
    )


def _start_value(var):
    text = var.start
    if var.type == "Real":
        return float(text)
    if var.type == "Integer":
        return int(text)
    if var.type == "Boolean":
        return text in (True, "true", "1", 1)
    return str(text)


def _parameter_set(name: str, md, values: Mapping[str, object]) -> ParameterSet:
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    unknown = sorted(set(values) - set(params))
    if unknown:
        raise ValueError(f"component {name!r}: unknown parameters {unknown}")
    entries = {}
    for pname, var in params.items():
        value = values.get(pname, _start_value(var))
        entries[pname] = (var.type, value)
    return ParameterSet(name=PARAMETER_SET_NAME, values=entries)


def closed_loop(
    controller: str = "afontsmc",
    fmu_dir: Path = ROOT / "fmus",
    step: float = DEFAULT_STEP,
    stop: float = DEFAULT_STOP,
    parameters: Mapping[str, Mapping[str, object]] | None = None,
    scenario: str = "paper",
) -> System:
    """The closed-loop system with the given controller, as typed records.

    ``controller``: a key of :data:`CONTROLLERS` or the path of a controller FMU (checked
    against the port contract, :mod:`foilcosim.controller_fmu`; only the inputs it has are
    wired; the component's source is ``resources/<modelIdentifier>.fmu``).

    Parameter values, later ones winning: :data:`SYSTEM_DEFAULTS`, then the overrides of the
    named ``scenario`` (:mod:`foilcosim.scenarios`: 'paper' | 'physical'), then ``parameters``
    (component -> {parameter: value}).
    """
    merged = {k: dict(v) for k, v in SYSTEM_DEFAULTS.items()}
    ids = model_identifiers(controller)
    mds = {name: read_model_description(str(component_fmu(name, ident, controller, fmu_dir)))
           for name, ident in ids.items()}
    declared = {v.name for v in mds["controller"].modelVariables if v.causality == "parameter"}
    for comp, values in scenario_parameters(scenario).items():
        if comp == "controller":  # a scenario's controller settings (the sliding-mode laws'
            # zone rule, the servo the LQR is told) apply to the controllers that declare them
            values = {k: v for k, v in values.items() if k in declared}
        merged.setdefault(comp, {}).update(values)
    for comp, values in (parameters or {}).items():
        merged.setdefault(comp, {}).update(values)
    connections = CONNECTIONS
    if controller not in CONTROLLERS:
        connections = _controller_contract(controller, mds, merged)
    components, sets = [], {}
    for name, ident in ids.items():
        md = mds[name]
        components.append(Component(
            name=name, source=f"resources/{ident}.fmu", connectors=_connectors(md),
            parameter_source=f"resources/{name}.ssv",
        ))
        sets[name] = _parameter_set(name, md, merged.get(name, {}))
    return System(
        name=SYSTEM_NAME, components=tuple(components), connections=connections,
        experiment=DefaultExperiment(start_time=0.0, stop_time=stop, step_size=step),
        parameter_sets=sets,
    )


def write_sources(fmu_dir: Path = ROOT / "fmus", dest: Path = SSP_SOURCES) -> Path:
    """(Re)write the committed SSP sources: ssp/ClosedLoop/SystemStructure.ssd and .ssv files.

    The committed SSD names the AFONTSMC controller; the archives of the other controllers
    differ only in that component's source (:func:`pack_all`).
    """
    return write_ssp_folder(closed_loop("afontsmc", fmu_dir), dest)


def pack_all(fmu_dir: Path = ROOT / "fmus", out_dir: Path = ROOT / "ssp" / "build") -> list[Path]:
    """One archive per controller, out_dir/ClosedLoop_<Controller>.ssp (FMUs under resources/)."""
    out_dir = Path(out_dir)
    archives = []
    for kind in CONTROLLERS:
        system = closed_loop(kind, fmu_dir)
        folder = out_dir / f"ClosedLoop_{CONTROLLERS[kind]}"
        write_ssp_folder(system, folder)
        fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
        archives.append(pack_ssp(folder, fmus, out_dir / f"ClosedLoop_{CONTROLLERS[kind]}.ssp"))
    return archives
