"""The controller port contract: any FMI 2.0 Co-Simulation FMU as the loop's controller.

A controller is named (a key of :data:`foilcosim.system.CONTROLLERS`, our FMUs in the FMU
folder) or given as a path to an ``.fmu`` file (anyone's: pythonfmu, C, Simulink, Modelica).
The contract of a controller FMU (docs/controllers.md):

- outputs ``cmd_fore``, ``cmd_aft``: the commanded fore and aft flap angles, Real, causality
  ``output``, in rad (or a unit convertible to rad, e.g. deg; the master converts as SSP 1.0
  does, :mod:`foilcosim.sspfiles.units`);
- inputs: any subset of the standard inputs, :func:`standard_inputs` (the connections into
  ``controller`` of :data:`foilcosim.system.CONNECTIONS`, the one declaration): states, the
  reference and its derivatives, the observer's disturbance estimates and the actuator excess.
  The harness connects the standard inputs the FMU has (Real, causality ``input``, a unit equal
  or convertible to ours), leaves the others unconnected and says which; inputs of the FMU's own
  keep their start values. The commands must not depend directly (ModelStructure) on the
  inputs the actuator feeds (``excess_*``, ``limit_excess_*``): the actuator's excess depends
  directly on the commands, so that would be an algebraic loop.

A path controller's results are labelled by its ``modelIdentifier``
(:func:`controller_label`). Violations raise :class:`ControllerError` naming the FMU, the
variable and what is expected.
"""

from __future__ import annotations

import functools
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "COMMANDS", "ControllerError", "ControllerFmu", "controller_label", "controller_path",
    "inspect_controller", "is_controller_path", "standard_inputs",
]

COMMANDS = ("cmd_fore", "cmd_aft")
COMMAND_UNIT = "rad"
_IGNORED_CAUSALITIES = ("local", "independent")


class ControllerError(ValueError):
    """A controller FMU breaks the port contract (the message names FMU, variable, expected)."""


def standard_inputs() -> tuple[tuple[str, str], ...]:
    """(input, source 'component.variable') of every standard controller input, in wiring
    order: the connections into ``controller`` of :data:`foilcosim.system.CONNECTIONS`."""
    from foilcosim.system import CONNECTIONS

    return tuple((c.end_connector, f"{c.start_element}.{c.start_connector}")
                 for c in CONNECTIONS if c.end_element == "controller")


def controller_names() -> tuple[str, ...]:
    from foilcosim.system import CONTROLLERS

    return tuple(CONTROLLERS)


def is_controller_path(controller: str) -> bool:
    """True if ``controller`` is not one of our names (it is then a path to an .fmu file)."""
    return controller not in controller_names()


def controller_path(controller: str) -> Path:
    """The .fmu file of a path controller (checked: exists, an FMU archive)."""
    path = Path(controller)
    if path.suffix.lower() != ".fmu":
        raise ControllerError(
            f"controller {controller!r}: choose one of {', '.join(controller_names())} or give "
            "the path of an .fmu file")
    if not path.is_file():
        raise ControllerError(f"controller FMU {controller}: no such file")
    if not zipfile.is_zipfile(path):
        raise ControllerError(f"controller FMU {controller}: not an FMU (not a zip archive)")
    return path


@dataclass(frozen=True)
class ControllerFmu:
    """A checked controller FMU: where it is, its identifier and what the harness connects.

    ``inputs``: the standard inputs it has (connected); ``unconnected``: the standard inputs it
    lacks; ``own_inputs``: its other inputs (start values); ``units``: input or command -> the
    unit the FMU declares (None: none declared, taken as ours).
    """

    path: Path
    model_identifier: str
    inputs: tuple[str, ...]
    unconnected: tuple[str, ...]
    own_inputs: tuple[str, ...]
    units: tuple[tuple[str, str | None], ...]
    parameters: tuple[str, ...]

    def summary(self) -> str:
        """One line: the FMU, what it reads, what it left unconnected."""
        own = (f"; its own inputs keep their start values: {', '.join(self.own_inputs)}"
               if self.own_inputs else "")
        left = ", ".join(self.unconnected) or "none"
        return (f"controller {self.model_identifier} ({self.path}): {len(self.inputs)} of "
                f"{len(self.inputs) + len(self.unconnected)} standard inputs connected; "
                f"unconnected: {left}{own}")


def _where(path: Path, md) -> str:
    ident = md.coSimulation.modelIdentifier if md.coSimulation is not None else md.modelName
    return f"controller FMU {ident} ({path})"


def _unit(v) -> str | None:
    from foilcosim.sspfiles.validate import _fmu_unit

    return _fmu_unit(v)


def _check_unit(where: str, name: str, unit: str | None, ours: str | None, md) -> None:
    """A unit the FMU declares must be ours or convertible to it (SSP 1.0 conversion)."""
    from foilcosim.sspfiles.records import SspError
    from foilcosim.sspfiles.units import conversion, resolve_unit

    if unit is None or ours is None or unit == ours:
        return
    try:
        conversion(resolve_unit(unit, {}, md), resolve_unit(ours, {}))
    except SspError as e:
        raise ControllerError(
            f"{where}: variable {name!r} is in {unit!r}; expected {ours!r} or a unit "
            f"convertible to it ({e.problems[0] if hasattr(e, 'problems') else e})") from None


def _check_commands(where: str, variables: dict, md) -> None:
    for name in COMMANDS:
        v = variables.get(name)
        if v is None:
            raise ControllerError(
                f"{where}: no variable {name!r}; a controller FMU must have the outputs "
                f"{', '.join(COMMANDS)} (Real, causality 'output', [{COMMAND_UNIT}])")
        if v.causality != "output" or v.type != "Real":
            raise ControllerError(
                f"{where}: variable {name!r} is a {v.type} with causality {v.causality!r}; "
                f"expected a Real with causality 'output' [{COMMAND_UNIT}]")
        _check_unit(where, name, _unit(v), COMMAND_UNIT, md)


def _check_feedthrough(where: str, md, connected: list[str]) -> None:
    """The actuator's excess outputs depend directly on the commands, so a command that depends
    directly on an input the actuator feeds closes an algebraic loop."""
    from foilcosim.graph import output_dependencies

    fed = [n for n, source in standard_inputs()
           if source.startswith("actuator.") and n in connected]
    deps = output_dependencies(md)
    for cmd in COMMANDS:
        loop = [n for n in fed if n in deps.get(cmd, ())]
        if loop:
            raise ControllerError(
                f"{where}: output {cmd!r} depends directly on the input(s) {', '.join(loop)} "
                "(its ModelStructure; no 'dependencies' attribute means every input), which the "
                "actuator computes from the commands: an algebraic loop. Declare that the commands "
                "do not depend on them (ModelStructure dependencies), or remove those inputs "
                "(stock pythonfmu cannot declare dependencies)")


def inspect_controller(controller: str | os.PathLike,
                       units: dict[str, str | None] | None = None) -> ControllerFmu:
    """Check a controller FMU against the contract (module docstring).

    Parameters
    ----------
    controller : path
        The .fmu file.
    units : mapping, optional
        Standard input -> our unit (the unit of its source connector); None: units of the
        inputs are not checked here (the master still converts or refuses them).
    """
    path = controller_path(str(controller))
    stat = path.stat()
    return _inspect(str(path.resolve()), stat.st_mtime_ns, stat.st_size,
                    tuple(sorted((units or {}).items())))


@functools.lru_cache(maxsize=64)
def _inspect(path_text: str, _mtime: int, _size: int, units: tuple) -> ControllerFmu:
    from fmpy import read_model_description

    path = Path(path_text)
    try:
        md = read_model_description(path_text)
    except Exception as e:  # noqa: BLE001 - fmpy raises many kinds; the message says which
        raise ControllerError(f"controller FMU {path}: cannot read its modelDescription.xml "
                              f"({type(e).__name__}: {e})") from None
    where = _where(path, md)
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ControllerError(f"{where}: an FMI 2.0 Co-Simulation FMU is required (fmiVersion "
                              f"{md.fmiVersion!r}, Co-Simulation "
                              f"{'yes' if md.coSimulation else 'no'})")
    variables = {v.name: v for v in md.modelVariables}
    _check_commands(where, variables, md)
    ours = dict(units)
    standard = [name for name, _source in standard_inputs()]
    connected, unconnected = [], []
    for name in standard:
        v = variables.get(name)
        if v is None or v.causality in _IGNORED_CAUSALITIES:
            unconnected.append(name)
            continue
        if v.causality != "input" or v.type != "Real":
            raise ControllerError(
                f"{where}: variable {name!r} (a standard input) is a {v.type} with causality "
                f"{v.causality!r}; expected a Real with causality 'input', or another name")
        _check_unit(where, name, _unit(v), ours.get(name), md)
        connected.append(name)
    declared = tuple((name, _unit(variables[name])) for name in (*connected, *COMMANDS))
    _check_feedthrough(where, md, connected)
    own = tuple(v.name for v in md.modelVariables
                if v.causality == "input" and v.name not in standard)
    params = tuple(v.name for v in md.modelVariables if v.causality == "parameter")
    ident = md.coSimulation.modelIdentifier
    return ControllerFmu(path, ident, tuple(connected), tuple(unconnected), own, declared,
                         params)


def controller_label(controller: str) -> str:
    """How results name a controller: its name, or a path controller's modelIdentifier."""
    if not is_controller_path(controller):
        return controller
    return inspect_controller(controller).model_identifier
