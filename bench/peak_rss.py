"""Peak resident memory of one run, in a fresh process: in-process loop vs FMI run, per controller.

Each measurement starts a new Python (the environment of this one), which imports what the run
needs, runs one closed loop of ``--stop`` s at 5 ms (regulation, Hs 1.5 m, 60 deg; the FMI run
records every connected output, as ``foilcosim run`` does) and exits; its peak RSS is the
child's own ``ru_maxrss`` (``os.wait4`` of that child, Linux: KiB), started from a bare
launcher process (Linux carries a parent's RSS high-water mark into a forked child). A child
that only imports the same modules gives the baseline (interpreter, numpy, scipy, fmpy), so
"run" = peak - baseline is what the run itself adds. The FMUs run in the child (our FMUs load
their Python code into the host's interpreter).

    .venv/bin/python bench/peak_rss.py [--stop 40]
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from foilcosim.fmubuild import ROOT, build_all
from foilcosim.system import CONTROLLERS

IMPORTS = {
    "in-process": "from foilsim.closed_loop import LoopOptions, run_closed_loop",
    "FMI": "from foilcosim.master import MasterOptions, simulate\n"
           "from foilcosim.system import closed_loop\nfrom pathlib import Path",
}
RUNS = {
    "in-process": "run_closed_loop(LoopOptions(controller={kind!r}, stop_time={stop!r}))",
    "FMI": "system = closed_loop({kind!r}, {fmu_dir!r})\n"
           "fmus = {{c.source: Path({fmu_dir!r}) / Path(c.source).name "
           "for c in system.components}}\n"
           "simulate(system, fmus, MasterOptions(), stop_time={stop!r})",
}
EXIT = "\nimport os\nos._exit(0)\n"  # no native finalizers (docs/decisions.md)


# A fresh process's ru_maxrss starts from the RSS of the process it was forked from (Linux keeps
# the high-water mark across exec), so the measured child is started by a bare launcher (python
# -S, a few MiB) rather than by this process (tens of MiB with numpy and the harness imported).
LAUNCHER = """import os, subprocess, sys
proc = subprocess.Popen([sys.executable, "-c", sys.argv[1]])
_, status, usage = os.wait4(proc.pid, 0)
print(os.waitstatus_to_exitcode(status), usage.ru_maxrss)
"""


def peak_kib(code: str) -> int:
    """Peak RSS [KiB] of a fresh `python -c code` (started by the launcher); raises if it
    fails."""
    out = subprocess.run([sys.executable, "-S", "-c", LAUNCHER, code], check=True,
                         capture_output=True, text=True).stdout.split()
    code_, kib = int(out[-2]), int(out[-1])
    if code_ != 0:
        raise RuntimeError(f"child exited with {code_}:\n{code}")
    return kib


def launcher_kib() -> int:
    """Peak RSS [KiB] of a child that does nothing: the floor the launcher leaves."""
    return peak_kib("pass")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=40.0, help="simulated seconds per run")
    args = parser.parse_args(argv)
    fmu_dir = str(ROOT / "fmus")
    build_all(ROOT / "fmus")
    base = {path: peak_kib(IMPORTS[path] + EXIT) for path in IMPORTS}
    print(f"one run of {args.stop:g} s at 5 ms per fresh process; peak RSS [MiB] "
          f"(baseline = the same imports, no run: in-process {base['in-process'] / 1024:.1f}, "
          f"FMI {base['FMI'] / 1024:.1f}; an empty child: {launcher_kib() / 1024:.1f})")
    print(f"{'controller':<10} {'path':<11} {'peak':>7} {'run':>7}")
    peaks = {}
    for kind in CONTROLLERS:
        for path in IMPORTS:
            code = IMPORTS[path] + "\n" + RUNS[path].format(kind=kind, stop=args.stop,
                                                            fmu_dir=fmu_dir) + EXIT
            peaks[(kind, path)] = kib = peak_kib(code)
            print(f"{kind:<10} {path:<11} {kib / 1024:>7.1f} {(kib - base[path]) / 1024:>7.1f}")
    ratio = [peaks[(k, "FMI")] / peaks[(k, "in-process")] for k in CONTROLLERS]
    print(f"FMI / in-process peak: {min(ratio):.2f} to {max(ratio):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
