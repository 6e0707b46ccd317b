"""``foilcosim``: the command line of the FSHC co-simulation (SSP archives, runs, studies, report).

Subcommands (``foilcosim <command> --help`` for the options of each):

    ssp                  build stale FMUs, write ssp/ClosedLoop (SSD + .ssv), pack ssp/build/*.ssp
    simulate             run any SSP 1.0 archive or folder of FMI 2.0 co-simulation FMUs
    run                  run one closed-loop system, print its metrics, optionally stream a CSV
    observer-study       paper Table 2, Figs 3-6 (observer gains, FNDOB vs DOB)
    compare-controllers  paper Tables 3-6, Figs 7-14 (TSMC / FOTSMC / AFONTSMC, five angles)
    tracking             paper Figs 15-16 (tanh steps, convergence times at 2 % and 5 %)
    saturation           tight flap limit and rate limit (anti-windup; beyond the paper)
    sensitivity          wave pitch moment scaled x1, x5, x25 (a sensitivity; beyond the paper)
    attribution          the 'physical' servo, sensor and estimator alone (why results change)
    perturbation         per-run changes for z0 = 1e-12 m and macro steps 2.5 / 10 ms (chaos)
    report               write <out>/report.md from the study results
    compare              every study in its scenarios, then the report (``make compare``)

Scenarios (``--scenario``, docs/scenarios.md): 'paper' = the paper's literal settings (ideal
servo, +-45 deg, exact states); 'physical' = an autopilot's loop: a rate-limited, lagging flap
servo, a motion sensor with noise, sampling and delay, and a Kalman state estimator, the same for
every controller; 'physical-unfiltered' = the same without the estimator; 'physical-accel' = with
a vertical accelerometer too. A study writes
OUT/<scenario>/<study>/.

Exit codes: 0 success; 1 a run failed (the message names the component, the time and the FMU's
message; the studies still write everything else and list the failures); 2 a bad option value,
an unknown ``--set`` name, an output path that cannot be written or is held by another run, or
a run beyond the size limits (the message names it; checked before anything is simulated);
128 + N when stopped by signal N: 130 Ctrl-C (SIGINT), 143 SIGTERM, 129 SIGHUP. Units on the
command line: angles in deg, heights in m, times in s; ``--set`` values in the FMU's units (SI,
rad).

Signals: SIGINT, SIGTERM and SIGHUP ask the running simulation to stop at its next
macro step (a second one stops at once): a ``run`` keeps its partial CSV (renamed into place),
a study stops its workers (foilcosim.pool) and the extraction folders are removed; folders left
by killed processes are removed at the next start (foilcosim.master.clean_stale_workdirs).

Size limits: a run of more than ``MAX_STEPS`` macro steps is refused, and so is a run whose
in-memory record would exceed ``MEMORY_LIMIT`` (``run --output`` streams to the CSV and keeps
no record: memory independent of the run length); a run of more than ``ESTIMATE_STEPS`` steps
prints its estimated wall time and memory first.

Layout: this module builds the parser and dispatches (signals, exit codes); each subcommand group
has its parsers and commands in one module: ``runs.py`` (ssp, simulate, run), ``studies.py``
(the studies, compare, report), ``campaign.py``; ``common.py`` holds the shared option types and
helpers, ``limits.py`` the size limits.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from foilcosim.exitguard import hard_exit

from . import campaign, deploy, runs, studies
from .common import DEFAULT_FMU_DIR, DEFAULT_OUT, DEFAULT_SEEDS, UsageError, ensure_fmus
from .limits import (
    CSV_ROW_BYTES,
    ESTIMATE_STEPS,
    MAX_STEPS,
    MEMORY_LIMIT,
    RECORDED_SIGNALS,
    STEP_COST,
)

__all__ = ["main", "console", "build_parser", "ensure_fmus", "UsageError", "COMMANDS",
           "DEFAULT_OUT", "DEFAULT_FMU_DIR", "DEFAULT_SEEDS", "MAX_STEPS", "MEMORY_LIMIT",
           "ESTIMATE_STEPS", "STEP_COST", "RECORDED_SIGNALS", "CSV_ROW_BYTES"]

EPILOG = """\
examples:
  foilcosim ssp                                  # SSP sources and one .ssp per controller
  foilcosim simulate ssp/build/ClosedLoop_TsmcController.ssp --stop 10 --output loop.csv
  foilcosim run --controller tsmc --angle 120 --hs 2 --seed 3 --stop 40 --output run.csv
  foilcosim run --set actuator.limit_fore=0.0873 --set actuator.rate_limit=0.5
  foilcosim observer-study --seeds 5
  foilcosim compare-controllers --seeds 3 --stop 100 --jobs 2 --scenario physical
  foilcosim tracking --quick
  foilcosim compare                              # everything + results/report.md
"""


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``foilcosim`` (one subparser per command)."""
    parser = argparse.ArgumentParser(
        prog="foilcosim", description=__doc__.splitlines()[0].replace("``", ""), epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="command", required=True)
    fmt = argparse.RawDescriptionHelpFormatter
    runs.add_parsers(sub, fmt)
    studies.add_study_parsers(sub, fmt)
    campaign.add_parser(sub, fmt)
    deploy.add_parser(sub, fmt)
    studies.add_report_parser(sub, fmt)
    return parser


COMMANDS = {
    "ssp": runs.cmd_ssp, "simulate": runs.cmd_simulate, "run": runs.cmd_run,
    "observer-study": studies.cmd_study, "compare-controllers": studies.cmd_study,
    "tracking": studies.cmd_study, "saturation": studies.cmd_study,
    "sensitivity": studies.cmd_study, "attribution": studies.cmd_study,
    "perturbation": studies.cmd_study,
    "report": studies.cmd_report, "compare": studies.cmd_compare,
    "campaign": campaign.cmd_campaign, "deploy": deploy.cmd_deploy,
}


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _on_stop_signal(signum, frame) -> None:
    """First signal: ask the simulation to stop at its next macro step (never raise inside an
    FMU's Python code: pythonfmu would report it as that FMU's fatal error). A second one: stop
    now."""
    from foilcosim.master import request_stop, stop_requested

    if stop_requested() is None:
        request_stop(signum)
    else:
        raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``foilcosim`` console script; returns the exit code."""
    from foilcosim.master import (
        clean_stale_workdirs,
        clear_stop,
        default_workdir_parent,
        stop_requested,
    )

    parser = build_parser()
    args = parser.parse_args(argv)  # exits 2 with a message on a bad option value
    clear_stop()
    clean_stale_workdirs()  # extraction folders of killed runs (their pid is gone)
    if default_workdir_parent() is not None:
        clean_stale_workdirs(default_workdir_parent())
    previous = {}
    try:
        for sig in STOP_SIGNALS:
            previous[sig] = signal.signal(sig, _on_stop_signal)
    except ValueError:  # not the main thread (main() called from a thread): default handling
        pass
    try:
        return COMMANDS[args.command](args)
    except UsageError as e:
        print(f"foilcosim {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", None) or stop_requested() or signal.SIGINT
        print(f"foilcosim {args.command}: interrupted by {signal.Signals(signum).name}",
              file=sys.stderr)
        return 128 + int(signum)
    except BrokenPipeError:  # stdout closed by the reader (`foilcosim run | head`)
        _silence_stdout()
        return 128 + int(signal.SIGPIPE)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        clear_stop()


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's final flush of the closed pipe
    raises nothing (the recipe of the Python docs, 'Note on SIGPIPE')."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def console() -> None:
    """Console-script entry point: :func:`main`, then an exit without native finalizers."""
    hard_exit(main())
