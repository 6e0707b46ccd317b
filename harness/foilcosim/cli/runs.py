"""The single-run commands: ``ssp`` (build and pack the SSP system), ``simulate`` (any SSP 1.0
archive or folder), ``run`` (one closed-loop system, its metrics, optionally a streamed CSV)."""

from __future__ import annotations

import argparse
import signal
import sys
import time as _time
from pathlib import Path

from foilcosim.fmubuild import ROOT
from foilcosim.master import ORDERINGS

from .common import (
    UsageError,
    assignment,
    common_fmu,
    ensure_fmus,
    number,
    quantity,
    quantity_help,
    run_failed,
    scenario_option,
)
from .limits import check_size


def add_parsers(sub, fmt) -> None:
    """The ``ssp``, ``simulate`` and ``run`` subparsers."""
    p = sub.add_parser("ssp", help="build stale FMUs, write and pack the SSP system",
                       formatter_class=fmt, epilog="example:\n  foilcosim ssp\n")
    p.add_argument("--sources", type=Path, default=ROOT / "ssp" / "ClosedLoop",
                   help="SSP source folder to (re)write (default: %(default)s)")
    p.add_argument("--build-dir", type=Path, default=ROOT / "ssp" / "build",
                   help="where the .ssp archives go (default: %(default)s)")
    common_fmu(p)

    _simulate_parser(sub.add_parser(
        "simulate", help="run an SSP 1.0 archive or folder (ours or anyone's)",
        formatter_class=fmt, epilog=SIMULATE_EPILOG))

    p = sub.add_parser(
        "run", help="run one closed-loop system", formatter_class=fmt,
        epilog="examples:\n"
               "  foilcosim run --controller fotsmc --angle 30 --stop 20\n"
               "  foilcosim run --hs 0 --step-time 10 --stop 30 --output step.csv\n"
               "  foilcosim run --set actuator.rate_limit=0.5 --ordering jacobi\n")
    from foilcosim.studies.ranges import QUANTITIES
    from foilcosim.system import CONTROLLERS

    p.add_argument("--controller", choices=sorted(CONTROLLERS), default="afontsmc",
                   help="controller (default %(default)s)")
    for option, name in (("--angle", "angle"), ("--hs", "hs"), ("--seed", "seed"),
                         ("--step", "step")):
        p.add_argument(option, type=quantity(option, name), default=QUANTITIES[name].default,
                       help=quantity_help(name))
    p.add_argument("--stop", type=quantity("--stop", "stop"), default=100.0,
                   help="stop time [s] (default 100)")
    p.add_argument("--window", type=quantity("--window", "time"), default=20.0,
                   help="metrics over t >= WINDOW [s] (default 20; 0 if WINDOW >= stop)")
    p.add_argument("--step-time", type=quantity("--step-time", "time"), default=None,
                   help="tracking: tanh heave step 0.1 tanh((t - T)/0.1) at T [s] "
                        "(paper cases 1-2: 30, 50)")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="C.V=X",
                   help="override component.variable (repeatable), in the FMU's units")
    p.add_argument("--ordering", choices=ORDERINGS,
                   default="gauss-seidel",
                   help="master algorithm (default %(default)s)")
    p.add_argument("--output", type=Path, default=None,
                   help="stream every recorded signal to this CSV (kept if the run fails)")
    scenario_option(p)
    common_fmu(p)


def cmd_ssp(args) -> int:
    from foilcosim.system import pack_all, write_sources

    if not args.no_build:
        for fmu in ensure_fmus(args.fmu_dir):
            print(f"built {fmu}")
    folder = write_sources(args.fmu_dir, args.sources)
    print(f"wrote {folder}")
    for archive in pack_all(args.fmu_dir, args.build_dir):
        print(f"packed {archive}")
    return 0


SIMULATE_EPILOG = """\
Runs FMI 2.0 co-simulation FMUs (ours or anyone's, for this platform) wired by an SSP 1.0 system:
parameter values from .ssv files or inline ssd:ParameterValues, Real/Integer/Boolean connectors,
unit conversion and ssc:LinearTransformation / Boolean- and IntegerMappingTransformation on
connections, ssd:DefaultExperiment start and stop time, the step from the OSP FixedStepAlgorithm
annotation. Parameter sets: by default every ParameterBinding of each component is applied in
document order (a later value overrides an earlier one); --parameter-set NAME applies only the
sets called NAME (as ecos does). Connections whose units measure different quantities are an
error unless the connection has suppressUnitConversion="true".

examples:
  foilcosim simulate ssp/build/ClosedLoop_AfontsmcController.ssp --stop 20 --output loop.csv
  foilcosim simulate my_system.ssp --step 1e-3 --stop 5 --record plant.x --ordering jacobi-plain
  foilcosim simulate ssp/ClosedLoop --parameter-set initialValues --set plant.hs=2
"""


def _simulate_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("archive", type=Path, metavar="ARCHIVE",
                   help="an .ssp archive, a folder with SystemStructure.ssd, or an .ssd file")
    p.add_argument("--stop", type=number("--stop", -1e9, 1e9), default=None,
                   help="stop time [s] (default: the SSD's DefaultExperiment stopTime)")
    p.add_argument("--step", type=number("--step", 0.0, 1e6, lo_open=True), default=None,
                   help="macro step [s] (default: the SSD's OSP FixedStepAlgorithm baseStepSize)")
    p.add_argument("--ordering", choices=ORDERINGS, default="gauss-seidel",
                   help="master algorithm (default %(default)s; jacobi-plain = libcosim's)")
    p.add_argument("--parameter-set", default=None, metavar="NAME",
                   help="apply only the parameter sets of this name (default: every binding)")
    p.add_argument("--record", nargs="+", action="extend", default=[], metavar="C.V",
                   help="record component.variable too (every output connector the SSD "
                        "declares is recorded)")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="C.V=X",
                   help="override component.variable after the parameter sets (repeatable)")
    p.add_argument("--output", type=Path, default=None,
                   help="stream every recorded signal to this CSV (kept if the run fails)")


def cmd_simulate(args) -> int:
    from foilcosim.api import prepare_ssp
    from foilcosim.graph import AlgebraicLoopError
    from foilcosim.master import ConfigurationError, SimulationError, simulate
    from foilcosim.observers import CsvRecorder, ProgressBar
    from foilcosim.sspfiles import SspError

    try:
        system, options, stop, n = prepare_ssp(
            args.archive, args.stop, args.step, args.parameter_set, args.ordering, args.record,
            dict(args.set), names=("--stop", "--step"))
    except ValueError as e:  # SspError, ConfigurationError: the file and what is missing
        raise UsageError(str(e)) from None
    exp, step = system.experiment, options.step_size
    observers = [ProgressBar()]
    if args.output is not None:
        observers.append(CsvRecorder(args.output))
    selection = ("every binding, in document order (default)" if args.parameter_set is None
                 else f"the sets named {args.parameter_set!r}")
    wall0 = _time.perf_counter()
    try:
        data = simulate(system, None, options, stop_time=stop, observers=observers)
    except (ConfigurationError, SspError, AlgebraicLoopError) as e:
        raise UsageError(str(e)) from None
    except SimulationError as e:
        return run_failed("simulate", e, args.output)
    wall = _time.perf_counter() - wall0
    applied = ", ".join(f"{c}: {ps.name}" for c, ps in system.parameter_sets.items()) or "none"
    print(f"{system.name}: {len(system.components)} components, {n} steps of {step:g} s from "
          f"{exp.start_time:g} to {stop:g} s ({args.ordering}) in {wall:.2f} s")
    print(f"parameter sets: {selection}; applied: {applied}")
    names = [k for k in data if k != "time"]
    shown = list(args.record) or names
    print(f"final values (t = {data['time'][-1]:g} s):")
    for name in shown[:40]:
        print(f"  {name:40s} {float(data[name][-1])!r}")
    if len(shown) > 40:
        print(f"  ... {len(shown) - 40} more (use --output or --record)")
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0


def cmd_run(args) -> int:
    from foilcosim.master import ConfigurationError, Interrupted, SimulationError
    from foilcosim.observers import CsvRecorder, OutputError, ProgressBar, RunningMetrics
    from foilcosim.studies import Case, case_metrics, simulate_case
    from foilcosim.studies.case_metrics import case_settings, case_signals

    window = args.window if args.window < args.stop else 0.0
    try:
        case = Case(controller=args.controller, angle_deg=args.angle, hs=args.hs,
                    seed=args.seed, stop=args.stop, step=args.step, window_start=window,
                    overrides=dict(args.set), step_time=args.step_time,
                    ordering=args.ordering, scenario=args.scenario)
    except ValueError as e:
        raise UsageError(str(e)) from None
    steps = check_size("run", case.stop - case.start, case.step, 1, args.output is not None)
    observers = [ProgressBar()]
    recorder = running = None
    if args.output is not None:  # checked and locked before anything is built or simulated
        recorder = CsvRecorder(args.output)
        try:
            recorder.claim()
        except OutputError as e:
            raise UsageError(f"--output: {e}") from None
        running = RunningMetrics(case_settings(case), case_signals(case))
        observers += [recorder, running]
    try:
        if not args.no_build:
            ensure_fmus(args.fmu_dir)
        wall0 = _time.perf_counter()
        try:
            data = _simulate_streaming(case, args.fmu_dir, observers) if recorder else (
                simulate_case(case, args.fmu_dir, observers))
        except ConfigurationError as e:
            raise UsageError(str(e)) from None
        except SimulationError as e:
            return run_failed("run", e, args.output)
        except Interrupted as e:
            kept = f"; samples up to it are in {args.output}" if args.output else ""
            print(f"foilcosim run: interrupted by {signal.Signals(e.signum).name} at "
                  f"t = {e.time:g} s{kept}", file=sys.stderr)
            return 128 + e.signum
    finally:
        if recorder is not None:
            recorder.release()
    wall = _time.perf_counter() - wall0
    m = running.result() if running is not None else case_metrics(case, data)
    print(f"{case.describe()}: {steps} steps of {case.step:g} s in {wall:.2f} s")
    print(f"metrics over t >= {window:g} s (paper eq 38):")
    rows = [
        ("heave RMSE", m["heave_rmse"], "m"), ("heave mean |e|", m["heave_mean_abs"], "m"),
        ("pitch RMSE", m["pitch_rmse"], "deg"), ("pitch mean |e|", m["pitch_mean_abs"], "deg"),
        ("flap RMS fore/aft", (m["flap_fore_rms"], m["flap_aft_rms"]), "deg"),
        ("flap max fore/aft", (m["flap_fore_max"], m["flap_aft_max"]), "deg"),
        ("RMS flap rate fore/aft", (m["flap_fore_rate_rms"], m["flap_aft_rate_rms"]), "deg/s"),
        ("saturated fore/aft", (m["sat_fore"], m["sat_aft"]), "fraction"),
        ("observer RMSE force", m["obs_force_rmse"], "m/s2"),
        ("observer RMSE moment", m["obs_moment_rmse"], "rad/s2"),
        ("state error z / theta", (m["est_z_rmse"], m["est_theta_rmse"]), "m / deg"),
        ("state error z_dot/theta_dot", (m["est_z_dot_rmse"], m["est_theta_dot_rmse"]),
         "m/s / deg/s"),
    ]
    if case.step_time is not None:
        rows += [("settling time (5 % band, 0.01 m)", m["settle_time"], "s"),
                 ("settling time (2 % band, 4 mm)", m["settle_time_2pct"], "s"),
                 ("reaching time", m["reach_time"], "s")]
    for label, value, unit in rows:
        text = " / ".join(f"{v:.6g}" for v in value) if isinstance(value, tuple) else (
            f"{value:.6g}")
        print(f"  {label:28s} {text} {unit}")
    if args.output is not None:
        print(f"wrote {args.output}")
    return 0


def _simulate_streaming(case, fmu_dir: Path, observers) -> dict:
    """Run `case` with no in-memory record (the observers stream): memory independent of the
    run length. Returns {} (the metrics come from a RunningMetrics observer)."""
    from foilcosim.studies import case_system
    from foilcosim.studies.cases import simulate_system

    return simulate_system(case, *case_system(case, fmu_dir), fmu_dir, observers, memory=False)
