"""The Python API: one closed-loop run, any SSP archive, a campaign, as a notebook calls them.

- :func:`run`: one closed-loop case (the :class:`~foilcosim.studies.cases.Case` record that
  ``foilcosim run`` and the campaigns build), through FMI (the FMUs and our master, as
  ``foilcosim run``) or in process (:func:`foilsim.closed_loop.run_closed_loop`, no FMUs);
  the metrics are those of the campaigns (:mod:`foilsim.metrics` via
  :mod:`foilcosim.studies.case_metrics`), e.g. ``heave_rmse`` [m], ``pitch_rmse`` [deg].
- :func:`simulate_ssp`: any SSP 1.0 archive or folder on our master (``foilcosim simulate``),
  shaped like fmpy's ``fmpy.ssp.simulation.simulate_ssp``: a numpy structured array.
- :func:`campaign`: a sweep spec (TOML file or dict) on the local pool (``foilcosim campaign``),
  returning its tidy cases table as a pandas DataFrame.

Units: SI and rad in the signals (z DOWN [m], theta BOW UP [rad], flaps [rad]); the encounter
angle argument in deg; the metrics in the units of :data:`foilsim.metrics.METRICS`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ENGINES", "IN_PROCESS_COLUMNS", "RunResult", "campaign", "prepare_ssp", "run",
           "simulate_ssp"]

ENGINES = ("fmi", "in-process")
"""``run(engine=...)``: 'fmi' (the FMUs on our master, as ``foilcosim run``) or 'in-process'
(the core objects in one loop, the FMI runs' reference; the built-in controllers only)."""

IN_PROCESS_COLUMNS = {
    "z": "plant.z", "theta": "plant.theta", "z_dot": "plant.z_dot",
    "theta_dot": "plant.theta_dot", "z_ref": "reference.z_ref", "theta_ref": "reference.theta_ref",
    "dist_z": "plant.dist_z", "dist_theta": "plant.dist_theta", "dhat_z": "observer.dhat_z",
    "dhat_theta": "observer.dhat_theta", "cmd_fore": "controller.cmd_fore",
    "cmd_aft": "controller.cmd_aft", "flap_fore": "actuator.flap_fore",
    "flap_aft": "actuator.flap_aft", "s_z": "controller.s_z", "s_theta": "controller.s_theta",
    "gain_hat": "controller.gain_hat", "wave_elevation": "plant.wave_elevation",
    "z_meas": "sensor.z_meas", "theta_meas": "sensor.theta_meas",
    "z_dot_meas": "sensor.z_dot_meas", "theta_dot_meas": "sensor.theta_dot_meas",
    "acc_z_meas": "sensor.acc_z_meas", "z_est": "estimator.z", "theta_est": "estimator.theta",
    "z_dot_est": "estimator.z_dot", "theta_dot_est": "estimator.theta_dot",
}
"""In-process result key -> the FMI system's ``component.variable`` of the same signal."""

_PANDAS_MISSING = ("{what} needs pandas, which is not installed: pip install pandas "
                   "(or use {instead})")


def _pandas(what: str, instead: str):
    try:
        import pandas
    except ImportError:
        raise ImportError(_PANDAS_MISSING.format(what=what, instead=instead)) from None
    return pandas


def _structured(data: Mapping[str, np.ndarray], names: Sequence[str] | None = None) -> np.ndarray:
    """``{'time': t, name: values}`` as a numpy structured array (float64 fields, 'time' first;
    booleans and integers as they were recorded)."""
    names = ["time", *(n for n in (names if names is not None else data) if n != "time")]
    fields = [(n, np.asarray(data[n]).dtype) for n in names]
    out = np.empty(len(data["time"]), dtype=fields)
    for n in names:
        out[n] = data[n]
    return out


@dataclass(frozen=True)
class RunResult:
    """What :func:`run` returns.

    Attributes
    ----------
    case : foilcosim.studies.Case
        The run's record (controller, scenario, angle [deg], Hs [m], seed, times [s], ...).
    engine : {'fmi', 'in-process'}
    status : {'ok', 'lost_control'}
        'lost_control': the craft left the plant's envelope (the controller failed); then the
        metrics are NaN but ``lost_control_time`` [s] (engine 'fmi': the macro step of the
        loss; 'in-process': NaN, the time is in ``error``), and ``signals`` is empty.
    metrics : dict
        Metric name -> value, the campaign names and units (:data:`foilsim.metrics.METRICS`:
        ``heave_rmse`` [m], ``pitch_rmse`` [deg], ``flap_fore_rate_rms`` [deg/s], ...) over
        t >= ``case.window_start``.
    signals : numpy structured array
        Field ``time`` [s] and one field per recorded ``component.variable`` (SI, rad).
    error : str or None
        The plant's message for a lost run.
    """

    case: Any
    engine: str
    status: str
    metrics: dict
    signals: np.ndarray
    error: str | None = None

    def to_pandas(self):
        """``signals`` as a pandas DataFrame indexed by ``time`` [s]; ImportError naming pandas
        where it is not installed.

        >>> df = foilcosim.run(stop=5.0, window=1.0).to_pandas()   # doctest: +SKIP
        >>> df["plant.z"].plot()                                     # doctest: +SKIP
        """
        pd = _pandas("RunResult.to_pandas()", "RunResult.signals, a numpy structured array")
        return pd.DataFrame.from_records(self.signals).set_index("time")


def _check_choice(name: str, value, allowed: Sequence[str]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"foilcosim.run: {name} = {value!r}: choose one of "
                         f"{', '.join(allowed)}")
    return value


def _case(controller, scenario, angle, hs, seed, stop, window, step, step_time, set, ordering):
    """The :class:`Case` of :func:`run` (its checks name the field and the allowed range)."""
    from foilcosim.scenarios import SCENARIOS
    from foilcosim.studies import Case
    from foilcosim.studies.parameters import HS, STEP, STOP, WINDOW_START
    from foilcosim.studies.ranges import QUANTITIES

    _check_choice("scenario", scenario, tuple(SCENARIOS))
    if not isinstance(controller, str | os.PathLike):
        raise ValueError(f"foilcosim.run: controller = {controller!r}: a controller name "
                         "(str) is required")
    if not isinstance(set, Mapping):
        raise ValueError(f"foilcosim.run: set = {set!r}: a dict 'component.variable' -> value "
                         "is required")
    for name in set:
        if not isinstance(name, str) or name.count(".") != 1 or not all(name.split(".")):
            raise ValueError(f"foilcosim.run: set key {name!r}: 'component.variable' is "
                             "required (e.g. 'actuator.rate_limit')")
    hs = HS if hs is None else hs
    stop = STOP if stop is None else stop
    window = WINDOW_START if window is None else window
    step = STEP if step is None else step
    for arg, quantity, value in (("angle", "angle", angle), ("hs", "hs", hs),
                                 ("seed", "seed", seed), ("stop", "stop", stop),
                                 ("window", "time", window), ("step", "step", step)):
        QUANTITIES[quantity].check(f"foilcosim.run: {arg}", value)
    if window >= stop:
        raise ValueError(f"foilcosim.run: window = {window!r}: must be < stop = {stop!r} s")
    try:
        return Case(controller=os.fspath(controller), scenario=scenario, angle_deg=angle, hs=hs,
                    seed=seed, stop=stop, window_start=window, step=step, step_time=step_time,
                    overrides=dict(set), ordering=ordering)
    except ValueError as e:
        raise ValueError(f"foilcosim.run: {e}") from None


def run(controller: str = "afontsmc", scenario: str = "paper", angle: float = 60.0,
        hs: float | None = None, seed: int = 0, stop: float | None = None,
        window: float | None = None, set: Mapping[str, Any] | None = None,  # noqa: A002
        engine: str = "fmi", *, step: float | None = None, step_time: float | None = None,
        ordering: str = "gauss-seidel", fmu_dir: str | os.PathLike | None = None) -> RunResult:
    """Run one closed-loop case and return its metrics and signals.

    The case is the record ``foilcosim run`` and the campaigns build
    (:class:`foilcosim.studies.Case`), run by the same code: engine 'fmi' is
    :func:`foilcosim.studies.runner.simulate_and_measure` (the campaigns' run of a case),
    'in-process' the core loop :func:`foilsim.closed_loop.run_closed_loop` with the case's
    scenario and values (:func:`foilcosim.scenarios.loop_options`). Both give the campaign
    metrics (:mod:`foilcosim.studies.case_metrics`) and, for the same case, the same signals
    (tested bit for bit in 'paper'); the in-process loop records no zone fractions and no
    servo saturation flags (those metrics are absent or NaN there) and its ``set`` takes the
    parameters it has a counterpart for (:func:`foilcosim.scenarios.loop_options`).

    Parameters
    ----------
    controller : str or path
        'tsmc', 'fotsmc', 'afontsmc', 'lqr' (:data:`foilcosim.system.CONTROLLERS`), or the path
        of a controller FMU (the port contract of docs/controllers.md; engine 'fmi' only).
    scenario : str
        'paper' (default), 'physical', 'physical-unfiltered', 'physical-accel'
        (:mod:`foilcosim.scenarios`).
    angle : float
        Encounter angle [deg], 0 following, 90 beam, 180 head seas; [0, 360].
    hs : float, optional
        Significant wave height [m], [0, 15]; default 1.5 (paper Sec. 4.1).
    seed : int
        Wave and coefficient-perturbation seed (and the sensor's noise), [0, 2**31 - 1].
    stop : float, optional
        Stop time [s]; default 30 (the studies' horizon).
    window : float, optional
        The metrics are over t >= window [s]; default 10; must be < stop.
    set : dict, optional
        ``{'component.variable': value}`` overrides in the FMU's units (e.g.
        ``{'actuator.rate_limit': 0.5}`` [rad/s]), applied after the scenario.
    engine : {'fmi', 'in-process'}
    step : float, optional
        Macro step [s]; default 5 ms.
    step_time : float, optional
        Tracking: the reference's tanh heave step 0.1 tanh((t - T)/0.1) at T [s].
    ordering : {'gauss-seidel', 'jacobi', 'jacobi-plain'}
        The master's algorithm (engine 'fmi').
    fmu_dir : path, optional
        The built FMUs (default ``fmus/`` of the checkout: ``make fmus``).

    Returns
    -------
    RunResult
        ``.metrics`` (e.g. ``heave_rmse`` [m]), ``.signals`` (structured array: ``time`` and
        ``component.variable`` fields), ``.to_pandas()``.

    Raises
    ------
    ValueError
        A bad argument, naming it and the allowed values or range.
    foilcosim.master.SimulationError
        A failed FMU call other than the plant leaving its envelope.

    Examples
    --------
    >>> import foilcosim
    >>> r = foilcosim.run("tsmc", angle=120, hs=2.0, stop=5.0, window=1.0)  # doctest: +SKIP
    >>> r.metrics["heave_rmse"]          # [m]                               # doctest: +SKIP
    >>> r.signals["plant.z"][-1]         # [m], z down                       # doctest: +SKIP
    """
    _check_choice("engine", engine, ENGINES)
    case = _case(controller, scenario, angle, hs, seed, stop, window, step, step_time,
                 set or {}, ordering)
    if engine == "in-process":
        return _run_in_process(case)
    return _run_fmi(case, fmu_dir)


def _lost(case, engine: str, time: float, message: str) -> RunResult:
    from foilcosim.studies.case_metrics import lost_metrics

    return RunResult(case, engine, "lost_control", lost_metrics(case, time),
                     _structured({"time": np.empty(0)}), message)


def _run_fmi(case, fmu_dir) -> RunResult:
    from foilcosim.master import SimulationError
    from foilcosim.studies.parameters import DEFAULT_FMU_DIR
    from foilcosim.studies.runner import lost_control, simulate_and_measure

    try:
        data, metrics = simulate_and_measure(case, DEFAULT_FMU_DIR if fmu_dir is None
                                             else fmu_dir)
    except SimulationError as e:
        if lost_control(e):
            return _lost(case, "fmi", e.time, str(e))
        raise
    return RunResult(case, "fmi", "ok", metrics, _structured(data))


def _run_in_process(case) -> RunResult:
    from foilcosim.observers import SYSTEM_SIGNALS
    from foilcosim.scenarios import loop_options
    from foilcosim.studies.case_metrics import case_settings, case_signals
    from foilcosim.studies.cases import case_parameters
    from foilsim.closed_loop import LoopOptions, run_closed_loop
    from foilsim.controllers import CONTROLLER_KINDS
    from foilsim.metrics import batch_metrics
    from foilsim.plant import PlantDiverged

    if case.controller not in CONTROLLER_KINDS:
        raise ValueError(f"foilcosim.run: controller = {case.controller!r}: engine "
                         f"'in-process' runs {', '.join(CONTROLLER_KINDS)} (others: engine "
                         "'fmi')")
    if case.ordering != "gauss-seidel":
        raise ValueError(f"foilcosim.run: ordering = {case.ordering!r}: engine 'in-process' "
                         "is the Gauss-Seidel loop (others: engine 'fmi')")
    params = case_parameters(case, scenario=False)  # loop_options applies the scenario
    for name, value in case.overrides.items():
        comp, var = name.split(".")
        params.setdefault(comp, {})[var] = value
    base = LoopOptions(controller=case.controller, stop_time=case.stop, step=case.step)
    try:
        options = loop_options(case.scenario, base, params)
    except (ValueError, TypeError) as e:
        raise ValueError(f"foilcosim.run: set/engine 'in-process': {e}") from None
    try:
        result = run_closed_loop(options)
    except PlantDiverged as e:
        return _lost(case, "in-process", getattr(e, "time", math.nan), str(e))
    data = {"time": result["time"], **{IN_PROCESS_COLUMNS[k]: v for k, v in result.items()
                                       if k != "time"}}
    signals = dataclasses.replace(case_signals(case, signals=SYSTEM_SIGNALS),
                                  saturated_fore=None, saturated_aft=None)
    metrics = batch_metrics(data, case_settings(case), signals)
    return RunResult(case, "in-process", "ok", metrics, _structured(data))


# --- any SSP --------------------------------------------------------------------------------
def prepare_ssp(filename, stop_time=None, step_size=None, parameter_set=None,
                ordering="gauss-seidel", record=(), overrides=None,
                names=("stop_time", "step_size")):
    """The system, master options and stop time of an SSP run (``foilcosim simulate`` and
    :func:`simulate_ssp`): step from ``step_size`` or the OSP annotation, stop from
    ``stop_time`` or the SSD's DefaultExperiment, every declared output connector recorded plus
    ``record``. ``names``: how the caller calls stop and step in its errors.

    Returns ``(system, options, stop, n_steps)``; raises ValueError (SspError,
    ConfigurationError) naming the file and what is missing."""
    from foilcosim.master import ORDERINGS, ConfigurationError, MasterOptions, steps_between
    from foilcosim.sspfiles import read_ssp

    if ordering not in ORDERINGS:
        raise ValueError(f"ordering = {ordering!r}: choose one of {', '.join(ORDERINGS)}")
    system = read_ssp(filename, parameter_set=parameter_set)
    exp = system.experiment
    step = step_size if step_size is not None else exp.step_size
    if step is None:
        raise ValueError(f"{filename}: no step size: give {names[1]} [s] (the SSD has no OSP "
                         "FixedStepAlgorithm baseStepSize annotation)")
    stop = stop_time if stop_time is not None else exp.stop_time
    if stop is None:
        raise ValueError(f"{filename}: no stop time: give {names[0]} [s] (the SSD's "
                         "DefaultExperiment has no stopTime)")
    try:
        n = steps_between(exp.start_time, stop, step)
    except ConfigurationError as e:
        raise ConfigurationError(f"{names[0]}/{names[1]}: {e}") from None
    declared = [f"{c.name}.{k.name}" for c in system.components for k in c.connectors
                if k.kind == "output"]
    options = MasterOptions(step_size=step, ordering=ordering,
                            record=list(dict.fromkeys(declared + list(record))),
                            overrides=dict(overrides or {}))
    return system, options, stop, n


def simulate_ssp(filename: str | os.PathLike, stop_time: float | None = None,
                 step_size: float | None = None, parameter_set: str | None = None,
                 ordering: str = "gauss-seidel", record: Sequence[str] | None = None,
                 set: Mapping[str, Any] | None = None) -> np.ndarray:  # noqa: A002
    """Run an SSP 1.0 archive or folder (ours or anyone's) on our master, as fmpy's
    ``fmpy.ssp.simulation.simulate_ssp``, and return the results as a structured array.

    The code of ``foilcosim simulate`` (:func:`prepare_ssp`, :func:`foilcosim.master.simulate`):
    parameter sets, unit conversion and the linear and mapping transformations of the
    connections as the README's "Using the FMUs in other tools" says.

    Parameters
    ----------
    filename : path
        An ``.ssp`` archive, a folder with ``SystemStructure.ssd``, or an ``.ssd`` file.
    stop_time : float, optional
        [s]; default the SSD's DefaultExperiment stopTime.
    step_size : float, optional
        Macro step [s]; default the SSD's OSP FixedStepAlgorithm baseStepSize.
    parameter_set : str, optional
        Apply only the parameter sets of this name (default: every binding in document order).
    ordering : {'gauss-seidel', 'jacobi', 'jacobi-plain'}
        'jacobi-plain' is libcosim's and ecos' algorithm.
    record : sequence of str, optional
        ``component.variable`` to record besides every output connector the SSD declares.
    set : dict, optional
        ``{'component.variable': value}`` applied after the parameter sets.

    Returns
    -------
    numpy structured array
        Field ``time`` [s] and one field per recorded ``component.variable``, in the units of
        the FMUs.

    Examples
    --------
    >>> import foilcosim
    >>> res = foilcosim.simulate_ssp("ssp/build/ClosedLoop_AfontsmcController.ssp",
    ...                              stop_time=2.0)                      # doctest: +SKIP
    >>> res["plant.z"][-1]          # [m]                                # doctest: +SKIP
    """
    from foilcosim.master import simulate

    system, options, stop, _ = prepare_ssp(filename, stop_time, step_size, parameter_set,
                                           ordering, record or (), set)
    data = simulate(system, None, options, stop_time=stop)
    return _structured(data, ["time", *options.record])


# --- campaigns ------------------------------------------------------------------------------
def campaign(spec: str | os.PathLike | Mapping[str, Any], workers: int = 2,
             out: str | os.PathLike | None = None, resume: bool = False,
             fmu_dir: str | os.PathLike | None = None, progress: Any = None):
    """Run a campaign (``foilcosim campaign``) and return its tidy cases table.

    Parameters
    ----------
    spec : path or dict
        A TOML spec file, or the same content as a dict (format: :mod:`foilcosim.campaigns.spec`,
        the README's "Campaigns").
    workers : int
        Local worker processes (>= 1; 1 runs in this process). With more than one, a script
        must guard its entry point with ``if __name__ == "__main__":`` (spawned workers).
    out : path, optional
        Results folder (tables, figures, summary.md); default: a temporary folder removed
        afterwards (only the returned table is kept).
    resume : bool
        Run only the cases missing from ``out/cases.parquet``.
    progress : file, optional
        Where to print one line per finished case (e.g. ``sys.stderr``).

    Returns
    -------
    pandas.DataFrame
        ``cases.parquet`` as the campaign writes it: one row per case in spec order (index,
        key, the axes, status, error, the spec's metrics, e.g. ``heave_rmse`` [m]).

    Raises
    ------
    ValueError
        A bad spec (:class:`foilcosim.campaigns.SpecError`, naming the key) or bad
        ``workers``; existing results in ``out`` without ``resume``.
    ImportError
        pandas is not installed.

    Examples
    --------
    >>> import foilcosim
    >>> table = foilcosim.campaign({"fixed": {"stop": 5.0, "window_start": 1.0},
    ...                             "axes": {"variant": ["tsmc", "afontsmc"]}})  # doctest: +SKIP
    >>> table[["variant", "heave_rmse"]]                                           # doctest: +SKIP
    """
    import pyarrow.parquet as pq

    from foilcosim.campaigns import CampaignError, load_spec, parse_spec
    from foilcosim.campaigns.table import CASES_FILE
    from foilcosim.studies.parameters import DEFAULT_FMU_DIR

    _pandas("foilcosim.campaign()", "the cases.parquet it writes in out")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"foilcosim.campaign: workers = {workers!r}: a positive integer is "
                         "required")
    if isinstance(spec, Mapping):
        parsed = parse_spec(spec)
    elif isinstance(spec, str | os.PathLike):
        parsed = load_spec(spec)
    else:
        raise ValueError(f"foilcosim.campaign: spec = {spec!r}: a TOML file path or a dict is "
                         "required")
    fmus = DEFAULT_FMU_DIR if fmu_dir is None else fmu_dir
    with tempfile.TemporaryDirectory(prefix="foilcosim-campaign-") as tmp:
        folder = Path(tmp) if out is None else Path(out)
        try:
            from foilcosim.campaigns import run_campaign

            run_campaign(parsed, folder, fmus, workers, None, resume, progress)
        except CampaignError as e:
            raise ValueError(f"foilcosim.campaign: {e}") from None
        return pq.read_table(folder / CASES_FILE).to_pandas()
