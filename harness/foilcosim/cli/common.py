"""What every ``foilcosim`` subcommand shares: defaults, the usage error, option types that name
the option and its allowed range, the shared options, building stale FMUs, reporting a failed run.
"""

from __future__ import annotations

import argparse
import fcntl
import math
import sys
from pathlib import Path

from foilcosim.fmubuild import ROOT
from foilcosim.studies.parameters import DEFAULT_SEEDS  # noqa: F401  (re-exported)

DEFAULT_OUT = ROOT / "results"
DEFAULT_FMU_DIR = ROOT / "fmus"


class UsageError(Exception):
    """A bad option value found after parsing (exit code 2)."""


# ---------------------------------------------------------------------------------------------
# option types: each names the option and the allowed range
# ---------------------------------------------------------------------------------------------
def number(name: str, lo: float, hi: float, lo_open: bool = False):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r} is not a number") from None
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
        if not ok:
            left = "(" if lo_open else "["
            raise argparse.ArgumentTypeError(
                f"{name} {text!r} out of range: allowed {left}{lo:g}, {hi:g}]"
            )
        return v

    return parse


def integer(name: str, lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(
                f"{name} {text!r} out of range: allowed [{lo}, {hi}]"
            )
        return v

    return parse


def quantity(option: str, name: str):
    """Option type of the case quantity ``name`` (:data:`foilcosim.studies.ranges.QUANTITIES`:
    the range the Case record and the campaign specs accept too)."""
    from foilcosim.studies.ranges import QUANTITIES

    q = QUANTITIES[name]

    def parse(text: str):
        try:
            v = int(text) if q.integer else float(text)
        except ValueError:
            kind = "an integer" if q.integer else "a number"
            raise argparse.ArgumentTypeError(f"{option} {text!r} is not {kind}") from None
        return q.check(option, v, argparse.ArgumentTypeError)

    return parse


def quantity_help(name: str) -> str:
    """The ``--help`` line of the case quantity ``name``."""
    from foilcosim.studies.ranges import QUANTITIES

    return QUANTITIES[name].help()


def assignment(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    comp, dot, var = name.strip().partition(".")
    if not sep or not dot or not comp or not var or not value.strip():
        raise argparse.ArgumentTypeError(
            f"--set {text!r}: expected component.variable=value, e.g. actuator.limit_fore=0.1"
        )
    return name.strip(), value.strip()


def angle_list(text: str) -> tuple[float, ...]:
    parse = quantity("--angles", "angle")
    try:
        return tuple(parse(t) for t in text.split(",") if t.strip())
    except argparse.ArgumentTypeError:
        raise
    except Exception:  # noqa: BLE001
        raise argparse.ArgumentTypeError(f"--angles {text!r}: comma-separated degrees") from None


def controller(text: str) -> str:
    """Option type of a controller: one of our names or the path of a controller FMU (made
    absolute, so that worker processes and result files find it)."""
    from foilcosim.controller_fmu import ControllerError, controller_path, is_controller_path

    if not is_controller_path(text):
        return text
    try:
        return str(controller_path(text).resolve())
    except ControllerError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def controller_help() -> str:
    from foilcosim.system import CONTROLLERS

    return (f"{', '.join(CONTROLLERS)} or the path of a controller FMU (docs/controllers.md)")


def check_controllers(controllers, fmu_dir: Path) -> None:
    """Check each path controller against the port contract in the loop (after the build) and
    print one line per FMU: what it reads, which standard inputs it left unconnected."""
    from foilcosim.controller_fmu import ControllerError, inspect_controller, is_controller_path
    from foilcosim.system import closed_loop

    unique = list(dict.fromkeys(controllers))
    labels = {}
    for c in unique:
        if is_controller_path(c):
            try:
                ident = inspect_controller(c).model_identifier
            except ControllerError as e:
                raise UsageError(str(e)) from None
            if ident in labels or ident in unique:
                raise UsageError(f"controller FMUs {labels.get(ident, ident)} and {c}: the same "
                                 f"modelIdentifier {ident!r}; results name a controller by it: "
                                 "rename one")
            labels[ident] = c
    for c in unique:
        if is_controller_path(c):
            try:
                closed_loop(c, fmu_dir)
            except ControllerError as e:
                raise UsageError(str(e)) from None
            print(inspect_controller(c).summary(), flush=True)


# ---------------------------------------------------------------------------------------------
# parser
# ---------------------------------------------------------------------------------------------
def common_fmu(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                   help="folder of the built FMUs (default: %(default)s)")
    p.add_argument("--no-build", action="store_true",
                   help="do not rebuild stale FMUs first")


def scenario_option(p: argparse.ArgumentParser, every: bool = False) -> None:
    """``--scenario``; ``every``: 'all' (each study in its scenarios) is a choice and the
    default."""
    from foilcosim.scenarios import SCENARIOS

    choices = [*SCENARIOS, "all"] if every else list(SCENARIOS)
    p.add_argument("--scenario", choices=choices, default="all" if every else "paper",
                   help="servo and sensor parameter set (docs/scenarios.md; default "
                        "%(default)s)")


def ensure_fmus(fmu_dir: Path) -> list[Path]:
    """Build the stale FMUs into `fmu_dir` under a file lock (shared with the test fixture)."""
    from foilcosim.fmubuild import build_all

    fmu_dir = Path(fmu_dir)
    fmu_dir.mkdir(parents=True, exist_ok=True)
    with open(fmu_dir / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return build_all(fmu_dir)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def run_failed(command: str, error, output) -> int:
    """Report a failed run (the component, time and FMU message are in `error`); exit code 1."""
    print(f"foilcosim {command}: run failed: {error}", file=sys.stderr)
    if output is not None:
        print(f"foilcosim {command}: samples up to the failure are in {output}", file=sys.stderr)
    return 1
