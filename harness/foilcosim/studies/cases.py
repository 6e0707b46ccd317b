"""Case records (one closed-loop run each), their SSP system and one simulation."""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from foilcosim.controller_fmu import (
    ControllerError,
    controller_label,
    controller_path,
    is_controller_path,
)
from foilcosim.master import ORDERINGS
from foilcosim.scenarios import SCENARIOS, scenario_parameters
from foilcosim.studies.parameters import (
    DEFAULT_FMU_DIR,
    DEG,
    FEEDFORWARD,
    HS,
    STEP,
    STOP,
    TRACKING_AMPLITUDE,
    TRACKING_WIDTH,
    WINDOW_START,
)
from foilcosim.studies.ranges import QUANTITIES
from foilcosim.system import CONTROLLERS, closed_loop


# ---------------------------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------------------------
def _check_real(name: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"Case.{name} = {value!r}: a number in [{lo:g}, {hi:g}] is required")
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"Case.{name} = {value!r}: allowed range is [{lo:g}, {hi:g}]")
    return v


@dataclass(frozen=True)
class Case:
    """One closed-loop run: a plain, picklable record (a run is a pure function of it).

    Units and allowed ranges of angle_deg, hs, seed, step and the times:
    :data:`foilcosim.studies.ranges.QUANTITIES`.

    Parameters
    ----------
    controller : str
        A key of :data:`foilcosim.system.CONTROLLERS` or the path of a controller FMU (the
        port contract: :mod:`foilcosim.controller_fmu`; results name it by its
        modelIdentifier).
    angle_deg : float
        Encounter angle chi [deg], 0 following, 90 beam, 180 head seas.
    hs : float
        Significant wave height [m]; 0 = calm water.
    seed : int
        Plant seed (wave phases/frequencies and coefficient perturbation).
    stop : float
        Stop time [s].
    start : float
        Start time t0 [s] (default 0). The sea is a function of absolute time, so a run from
        t0 > 0 sees the same wave realization over [t0, stop] as a run from 0 (the craft starts
        at rest there).
    step : float
        Macro step [s] (default 5 ms, docs/model.md section 8).
    window_start : float
        Metrics over t >= window_start [s]; must be < stop.
    overrides : mapping
        ``'component.variable'`` -> value, applied by the master after the parameter sets
        (unknown names are an error naming them).
    extra_observers : tuple of (name, {parameter: value})
        Additional DisturbanceObserver components wired to the same inputs as ``observer``,
        driving nothing; their ``dhat_z``, ``dhat_theta`` are recorded.
    step_time : float or None
        Tracking: time t_s [s] of the reference tanh step (reference mode 1); None = regulation.
    feedforward : bool
        True (the system as wired): the reference's derivatives z_ref_dot, z_ref_ddot,
        theta_ref_dot, theta_ref_ddot drive the controller and the observer. False: those
        connections are removed (the inputs stay 0): a set-point step without feed-forward.
    ordering : {'gauss-seidel', 'jacobi', 'jacobi-plain'}
    scenario : {'paper', 'physical'}
        Named parameter set of servo and sensor (:mod:`foilcosim.scenarios`, docs/scenarios.md),
        applied before the case's own values and overrides. Default 'paper'.
    keep_series : bool
        Return the recorded time series (for figures) in the result.
    tag : str
        Free label of the case within its study (e.g. the variant name).
    """

    controller: str = "afontsmc"
    angle_deg: float = 60.0
    hs: float = HS
    seed: int = 0
    stop: float = STOP
    step: float = STEP
    start: float = 0.0
    window_start: float = WINDOW_START
    overrides: Mapping[str, Any] = field(default_factory=dict)
    extra_observers: tuple = ()
    step_time: float | None = None
    feedforward: bool = True
    ordering: str = "gauss-seidel"
    scenario: str = "paper"
    keep_series: bool = False
    tag: str = ""

    def __post_init__(self):
        if not isinstance(self.controller, str):
            raise ValueError(f"Case.controller = {self.controller!r}: choose one of "
                             f"{', '.join(CONTROLLERS)} or give the path of an .fmu file")
        if self.controller not in CONTROLLERS:
            try:
                controller_path(self.controller)
            except ControllerError as e:
                raise ValueError(f"Case.controller: {e}") from None
        q = QUANTITIES
        q["angle"].check("Case.angle_deg", self.angle_deg)
        q["hs"].check("Case.hs", self.hs)
        q["seed"].check("Case.seed", self.seed)
        q["step"].check("Case.step", self.step)
        q["time"].check("Case.start", self.start)
        _check_real("stop", self.stop, self.start + self.step, q["time"].hi)
        _check_real("window_start", self.window_start, self.start, self.stop)
        if self.window_start >= self.stop:
            raise ValueError(
                f"Case.window_start = {self.window_start!r}: must be < stop = {self.stop!r} s"
            )
        if self.step_time is not None:
            _check_real("step_time", self.step_time, self.start, self.stop)
        if self.ordering not in ORDERINGS:
            raise ValueError(
                f"Case.ordering = {self.ordering!r}: allowed values are {', '.join(ORDERINGS)}"
            )
        if self.scenario not in SCENARIOS:
            raise ValueError(
                f"Case.scenario = {self.scenario!r}: choose one of {', '.join(SCENARIOS)}"
            )
        object.__setattr__(self, "overrides", dict(self.overrides))
        extras = []
        for entry in self.extra_observers:
            try:
                name, params = entry
            except (TypeError, ValueError):
                raise ValueError(
                    f"Case.extra_observers: entry {entry!r} is not a (name, parameters) pair"
                ) from None
            if not isinstance(name, str) or not name or "." in name:
                raise ValueError(f"Case.extra_observers: name {name!r} must be non-empty, no '.'")
            extras.append((name, dict(params)))
        object.__setattr__(self, "extra_observers", tuple(extras))

    def describe(self) -> str:
        """Short text naming the case (used in progress and error messages)."""
        tag = f" [{self.tag}]" if self.tag else ""
        return (
            f"{controller_label(self.controller)} chi={self.angle_deg:g}deg Hs={self.hs:g}m "
            f"seed={self.seed} "
            f"stop={self.stop:g}s {self.scenario}{tag}"
        )

    def to_dict(self) -> dict:
        """JSON-serialisable description of the case."""
        d = dataclasses.asdict(self)
        d["extra_observers"] = [[n, dict(p)] for n, p in self.extra_observers]
        return d


@dataclass
class CaseResult:
    """What a run returns: its case, status, metrics, wall time and (optionally) series.

    Attributes
    ----------
    case : Case
    status : {'ok', 'lost_control', 'error'}
        'lost_control': the craft left the plant's envelope (the controller failed, not the
        tool); 'error': the run could not be done (the message says why).
    metrics : dict
        Metric name -> float (NaN for a failed run), see :func:`case_metrics`.
    error : str or None
        The failure message (component, time and FMU message for a failed FMU call).
    wall_time : float
        [s] (not part of any result file).
    series : dict or None
        ``'time'`` and the variables of :data:`SERIES_VARIABLES` plus the extra observers'
        estimates, when ``case.keep_series``.
    """

    case: Case
    status: str
    metrics: dict
    error: str | None = None
    wall_time: float = 0.0
    series: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"


# ---------------------------------------------------------------------------------------------
# system of a case, one run
# ---------------------------------------------------------------------------------------------
def case_parameters(case: Case, scenario: bool = True) -> dict[str, dict[str, Any]]:
    """Component -> parameter values of the case (written into the system's parameter sets).

    The scenario's values first (:func:`foilcosim.scenarios.scenario_parameters`; left out with
    ``scenario = False``, for ``closed_loop(..., scenario=...)`` to apply them), then the case's
    sea, seed and reference; ``case.overrides`` are applied later, by the master.
    """
    params = ({c: dict(v) for c, v in scenario_parameters(case.scenario).items()}
              if scenario else {})
    params.setdefault("plant", {}).update({
        "significant_wave_height": float(case.hs),
        "encounter_angle": float(case.angle_deg) * DEG,
        "seed": int(case.seed),
    })
    params.setdefault("sensor", {})["seed"] = int(case.seed)  # its noise: one stream per seed
    if case.step_time is not None:
        params["reference"] = {
            "mode": 1, "z_amplitude": TRACKING_AMPLITUDE, "z_step_time": float(case.step_time),
            "z_width": TRACKING_WIDTH,
        }
        # Start on the reference (z_ref(t0) = -0.1 m): the step is the only transient.
        params["plant"]["z0"] = -TRACKING_AMPLITUDE * math.tanh(
            (case.step_time - case.start) / TRACKING_WIDTH)
    return params


def case_system(case: Case, fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR):
    """The SSP system records of a case and the master options to run them.

    Returns
    -------
    system : foilcosim.ssd.System
        ``closed_loop(case.controller, ...)`` with the case's parameter values, and the extra
        observers (copies of the ``observer`` component with their own parameter sets, inputs
        wired from the same sources as ``observer``'s), declared right after ``observer`` so that
        the Gauss-Seidel order steps them with exactly the inputs the in-loop observer sees.
    options : foilcosim.master.MasterOptions
        Step, ordering, overrides and every component output recorded.
    """
    from foilcosim.master import MasterOptions
    from foilcosim.ssd import ParameterSet

    system = closed_loop(case.controller, Path(fmu_dir), case.step, case.stop,
                         case_parameters(case, scenario=False), scenario=case.scenario)
    if not case.feedforward:
        system = dataclasses.replace(system, connections=tuple(
            c for c in system.connections
            if not (c.start_element == "reference" and c.start_connector in FEEDFORWARD)
        ))
    if case.extra_observers:
        base = system.component("observer")
        base_set = system.parameter_sets["observer"]
        taken = set(system.component_names)
        components, connections = [], list(system.connections)
        sets = dict(system.parameter_sets)
        for name, params in case.extra_observers:
            if name in taken:
                raise ValueError(f"Case.extra_observers: component name {name!r} already used")
            taken.add(name)
            unknown = sorted(set(params) - set(base_set.values))
            if unknown:
                raise ValueError(
                    f"Case.extra_observers: {name!r}: unknown observer parameters {unknown}; "
                    f"known: {sorted(base_set.values)}"
                )
            components.append(dataclasses.replace(
                base, name=name, parameter_source=f"resources/{name}.ssv"
            ))
            values = dict(base_set.values)
            for pname, value in params.items():
                values[pname] = (values[pname][0], value)
            sets[name] = ParameterSet(name=f"{name}_parameters", values=values)
            connections += [
                dataclasses.replace(c, end_element=name)
                for c in system.connections if c.end_element == "observer"
            ]
        ordered = []
        for comp in system.components:
            ordered.append(comp)
            if comp.name == "observer":
                ordered += components
        system = dataclasses.replace(
            system, components=tuple(ordered), connections=tuple(connections),
            parameter_sets=sets,
        )
    record = [
        f"{c.name}.{k.name}" for c in system.components for k in c.connectors
        if k.kind == "output"
    ]
    options = MasterOptions(
        step_size=case.step, ordering=case.ordering, overrides=dict(case.overrides),
        record=record,
    )
    return system, options


def _fmu_resolver(fmu_dir: Path, case: Case, system) -> Callable[[str], Path]:
    """source -> FMU file: fmu_dir/NAME.fmu, a path controller's source -> its own file."""
    own = {}
    if is_controller_path(case.controller):
        comp = system.component("controller")
        own[comp.source] = controller_path(case.controller)

    def resolve(source: str) -> Path:
        return own.get(source) or fmu_dir / PurePosixPath(source).name

    return resolve


def simulate_case(
    case: Case, fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR, observers: Sequence[Any] = ()
) -> dict[str, np.ndarray]:
    """Run a case through the master; return ``{'time': t, 'component.variable': values}``.

    Raises
    ------
    foilcosim.master.ConfigurationError
        Unknown override names, bad values.
    foilcosim.master.SimulationError
        A failed FMU call (component, time, FMU message).
    """
    return simulate_system(case, *case_system(case, fmu_dir), fmu_dir, observers)


def simulate_system(case: Case, system, options, fmu_dir: str | os.PathLike = DEFAULT_FMU_DIR,
                    observers: Sequence[Any] = (), memory: bool = True) -> dict[str, np.ndarray]:
    """:func:`simulate_case` on the records of :func:`case_system` (built once by the caller).

    ``memory=False``: no in-memory record (the observers stream; returns ``{}``), so memory does
    not grow with the run length."""
    from foilcosim.master import simulate

    return simulate(system, _fmu_resolver(Path(fmu_dir), case, system), options,
                    start_time=case.start, stop_time=case.stop, observers=observers, memory=memory)


@dataclass(frozen=True)
class ControllerView:
    """What the controller of a case sees and its regularisation zones.

    ``z``, ``theta``: the recorded signals wired to the controller's z and theta inputs (the
    estimator's outputs, equal to the sensor's measurements when it is off, and to the plant's
    true states in the 'paper' scenario); ``terminal_eps`` = e_c (heave [m], pitch [rad]) and
    ``eps`` (heave, pitch) [units of S]: the half-widths of the zones where sig^(p/q)(e1) and the
    reaching law's sig^m(S) are replaced by C^1 cubics (regularised, i.e. linear near 0), per
    channel as the controller's ``zone_rule`` sets them for the run (parameter set, then
    overrides).
    """

    z: str
    theta: str
    terminal_eps: tuple[float, float]
    eps: tuple[float, float]


def controller_view(system, options) -> ControllerView | None:
    """The :class:`ControllerView` of a case's system records and master options; None for a
    controller without our sliding-mode gain parameters (a path controller, the LQR baseline:
    no zone metrics)."""
    from foilsim.controllers import ControllerGains
    from foilsim.declarations import external_names, from_external

    values = system.parameter_sets["controller"].values
    names = external_names(ControllerGains)
    if any(name not in values for name in names):
        return None
    sources = {(c.end_element, c.end_connector): f"{c.start_element}.{c.start_connector}"
               for c in system.connections}
    given = {name: options.overrides.get(f"controller.{name}", values[name][1])
             for name in names}
    gains = ControllerGains(**from_external(ControllerGains, given))
    return ControllerView(sources[("controller", "z")], sources[("controller", "theta")],
                          gains.terminal_eps_pair, gains.eps_pair)
