"""The study commands (``observer-study``, ``compare-controllers``, ``tracking``, ``saturation``,
``sensitivity``, ``attribution``, ``perturbation``), ``compare`` (every study in its scenarios,
then the report) and ``report``."""

from __future__ import annotations

import argparse
import sys
import time as _time
from pathlib import Path

from foilcosim.studies import STOP as DEFAULT_STOP
from foilcosim.studies import WINDOW_START as DEFAULT_WINDOW

from .common import (
    DEFAULT_OUT,
    DEFAULT_SEEDS,
    UsageError,
    angle_list,
    check_controllers,
    common_fmu,
    controller,
    controller_help,
    ensure_fmus,
    integer,
    quantity,
    scenario_option,
)
from .limits import check_size


def study_options(p: argparse.ArgumentParser, stop_help: str) -> None:
    p.add_argument("--seeds", type=integer("--seeds", 1, 1000), default=None,
                   help="number of wave seeds per cell (default: per scenario and study, "
                        f"foilcosim.studies.parameters.SCENARIO_SEEDS, else {DEFAULT_SEEDS}; "
                        "--quick: 1)")
    p.add_argument("--first-seed", type=integer("--first-seed", 0, 2**31 - 1001), default=0,
                   help="first seed; the seeds are first-seed .. first-seed + seeds - 1")
    p.add_argument("--stop", type=quantity("--stop", "stop"), default=None,
                   help=stop_help)
    p.add_argument("--step", type=quantity("--step", "step"), default=0.005,
                   help="macro step [s] (default %(default)s)")
    p.add_argument("--window", type=quantity("--window", "time"), default=None,
                   help=f"metrics over t >= WINDOW [s] (default {DEFAULT_WINDOW:g}; --quick: 1)")
    p.add_argument("--jobs", type=integer("--jobs", 1, 256), default=2,
                   help="worker processes (default %(default)s)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help="results root; a study writes OUT/<scenario>/<study>/ "
                        "(default: %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="short horizons, 1 seed, 1 angle (smoke test; what the tests run)")
    p.add_argument("--quiet", action="store_true", help="no per-run progress lines")
    common_fmu(p)


def add_study_parsers(sub, fmt) -> None:
    """One subparser per study, and ``compare``."""
    for name, help_, stop_help in (
        ("observer-study", "paper Table 2 and Figs 3-6",
         f"run length [s] (default {DEFAULT_STOP:g})"),
        ("compare-controllers", "paper Tables 3-6 and Figs 7-14",
         f"run length [s] (default {DEFAULT_STOP:g})"),
        ("tracking", "paper Figs 15-16, convergence times",
         "time simulated after each step [s] (default 15)"),
        ("saturation", "saturation-active tasks (anti-windup)",
         "time simulated after the step [s] (default 15)"),
        ("sensitivity", "pitch-disturbance sensitivity (wave moment scaled)",
         f"run length [s] (default {DEFAULT_STOP:g})"),
        ("attribution", "the physical scenario's servo alone and sensor alone",
         f"run length [s] (default {DEFAULT_STOP:g})"),
        ("perturbation", "per-run changes for z0 = 1e-12 m and macro steps 2.5 / 10 ms "
         "(which loop is chaotic); the first 3 seeds",
         f"run length [s] (default {DEFAULT_STOP:g})"),
        ("compare", "every study in its scenarios and the report (make compare)",
         f"run length [s] of the observer and comparison runs (default {DEFAULT_STOP:g}); "
         "tracking and saturation keep their 15 s after the step"),
    ):
        p = sub.add_parser(name, help=help_, formatter_class=fmt,
                           epilog=f"examples:\n  foilcosim {name}\n  foilcosim {name} --quick "
                                  f"--out /tmp/res\n  foilcosim {name} --seeds 3 --jobs 2\n")
        study_options(p, stop_help)
        scenario_option(p, every=(name == "compare"))
        if name in ("compare-controllers", "compare"):
            p.add_argument("--angles", type=angle_list, default=None,
                           help="encounter angles [deg], comma-separated "
                                "(default 30,60,90,120,150; --quick: 60)")
            p.add_argument("--controllers", nargs="+", type=controller,
                           default=None, metavar="NAME|PATH.fmu",
                           help=f"the comparison's controllers, each {controller_help()} "
                                "(default: ours and their variants)")


def add_report_parser(sub, fmt) -> None:
    """The ``report`` subparser."""
    p = sub.add_parser("report", help="write OUT/report.md from the study results",
                       formatter_class=fmt, epilog="example:\n  foilcosim report --out results\n")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help="results root (default: %(default)s)")


def _settings(args, study: str, scenario: str):
    """StudySettings of `study` from the options (tracking: --stop is the time after the step;
    under ``compare`` tracking keeps its own 30 s)."""
    from foilcosim.studies import QUICK, StudySettings
    from foilcosim.studies.parameters import seeds_per_cell

    seeds_n = args.seeds if args.seeds is not None else (
        1 if args.quick else seeds_per_cell(scenario, study))
    seeds = tuple(range(args.first_seed, args.first_seed + seeds_n))
    window = args.window if args.window is not None else (
        QUICK["window_start"] if args.quick else DEFAULT_WINDOW)
    angles = getattr(args, "angles", None)
    if angles is None:
        angles = (60.0,) if args.quick else (30.0, 60.0, 90.0, 120.0, 150.0)
    if not angles:
        raise UsageError("--angles: at least one angle is required")
    if study in ("tracking", "saturation"):  # --stop = the time after the step
        stop = None if args.command == "compare" else args.stop
    else:
        stop = args.stop if args.stop is not None else (None if args.quick else DEFAULT_STOP)
    settings = StudySettings(
        seeds=seeds, stop=stop, step=args.step, window_start=window, jobs=args.jobs,
        out=args.out, fmu_dir=args.fmu_dir, angles=tuple(angles), quick=args.quick,
        scenario=scenario, progress=None if args.quiet else sys.stderr,
        controllers=getattr(args, "controllers", None),
    )
    fixed_length = study in ("observer", "comparison", "sensitivity", "attribution",
                             "perturbation")
    if fixed_length and settings.window_start >= settings.run_stop():
        raise UsageError(
            f"--window {settings.window_start:g}: must be < the run length "
            f"{settings.run_stop():g} s"
        )
    return settings


def _check_cases(settings, study: str) -> None:
    """Every run of the study must end on the step grid (needs the FMUs: after the build)."""
    from foilcosim.master import ConfigurationError, steps_between
    from foilcosim.studies import CASE_BUILDERS

    try:
        cases = list(CASE_BUILDERS[study](settings))
        for case in cases:
            steps_between(case.start, case.stop, case.step)
    except (ConfigurationError, ValueError) as e:
        raise UsageError(f"--stop/--step: {e}") from None
    if cases:
        longest = max(cases, key=lambda c: c.stop - c.start)
        check_size(study, longest.stop - longest.start, longest.step, len(cases), False,
                    settings.jobs)


def _scenarios(args) -> tuple[str, ...]:
    from foilcosim.studies import SCENARIO_ORDER

    return SCENARIO_ORDER if args.scenario == "all" else (args.scenario,)


def _run_studies(args, studies: list[str]) -> tuple[int, float]:
    from foilcosim.observers import OutputError, check_output_dir
    from foilcosim.studies import STUDY_FUNCTIONS
    from foilcosim.studies.parameters import COMPARE_SCENARIOS

    cells = [(sc, study) for sc in _scenarios(args) for study in studies
             if args.command != "compare" or sc in COMPARE_SCENARIOS.get(study, (sc,))]
    settings = {cell: _settings(args, cell[1], cell[0]) for cell in cells}  # options first
    try:  # the results root is checked before anything runs
        check_output_dir(args.out)
    except OutputError as e:
        raise UsageError(f"--out: {e}") from None
    if not args.no_build:
        ensure_fmus(args.fmu_dir)
    check_controllers(getattr(args, "controllers", None) or (), args.fmu_dir)
    for (_, study), s in settings.items():
        _check_cases(s, study)
    wall0 = _time.perf_counter()
    failed = 0
    for (scenario, study), s in settings.items():
        if s.progress is not None:
            print(f"== {study}, scenario {scenario} ({len(s.seeds)} seed(s), jobs {s.jobs})",
                  file=s.progress)
        output = STUDY_FUNCTIONS[study](s)
        print(output.text())
        print(f"[{study} ({scenario}): {len(output.results)} runs, {len(output.failures)} "
              f"failed, {output.wall_time:.1f} s; files in {s.study_dir(study)}]\n", flush=True)
        failed += len(output.failures)
    return (1 if failed else 0), _time.perf_counter() - wall0


_STUDY_OF = {"observer-study": "observer", "compare-controllers": "comparison",
             "tracking": "tracking", "saturation": "saturation",
             "sensitivity": "sensitivity", "attribution": "attribution",
             "perturbation": "perturbation"}


def cmd_study(args) -> int:
    code, _ = _run_studies(args, [_STUDY_OF[args.command]])
    return code


def cmd_compare(args) -> int:
    from foilcosim.report import write_report
    from foilcosim.studies import STUDIES

    code, wall = _run_studies(args, list(STUDIES))
    path = write_report(args.out, compare_wall_time=wall)
    print(f"wrote {path} (foilcosim compare: {wall:.1f} s)")
    return code


def cmd_report(args) -> int:
    from foilcosim.observers import OutputError, check_output_dir
    from foilcosim.report import write_report

    try:
        check_output_dir(args.out)
    except OutputError as e:
        raise UsageError(f"--out: {e}") from None

    path = write_report(args.out)
    print(f"wrote {path}")
    return 0
