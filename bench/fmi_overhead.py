"""FMI overhead: the closed loop through the FMUs and our master vs the same loop in-process.

Both compute bit-identical results (tests/system/test_fmi_matches_in_process.py), so the
difference is the cost of FMI: the master's round of FMI calls (in C,
foilcosim.master.fmiround), our native layer (components/native: value access, the do_step
call), the FMU base's guards and the scripts' adapters. Runs are interleaved and the fastest of
``--repeat`` is kept (the machine may be shared). Prints per-macro-step times and their ratio,
per controller. The FMI figure is a whole ``simulate`` call, so it includes the master's setup
and terminate (extracting, loading and removing the FMUs: 0.05-0.2 s per run measured here, i.e.
50-200 us per macro step of a 5 s run); bench/hot_path.py times the stepping apart from them, in
CPU time.

    .venv/bin/python bench/fmi_overhead.py [--stop 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from foilcosim.fmubuild import ROOT, build_all
from foilcosim.master import MasterOptions, simulate
from foilcosim.system import CONTROLLERS, closed_loop
from foilsim.closed_loop import LoopOptions, run_closed_loop


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per variant (fastest kept)")
    args = parser.parse_args(argv)
    fmu_dir = ROOT / "fmus"
    build_all(fmu_dir)
    steps = round(args.stop / 0.005)
    print(f"closed loop, {args.stop:g} s at 5 ms ({steps} macro steps), fastest of {args.repeat}")
    print(f"{'controller':<10} {'in-process us/step':>19} {'FMI us/step':>12} {'ratio':>7}")
    for kind in CONTROLLERS:
        system = closed_loop(kind, fmu_dir)
        fmus = {c.source: Path(fmu_dir) / Path(c.source).name for c in system.components}
        options = LoopOptions(controller=kind, stop_time=args.stop)
        t_core, t_fmi = [], []
        for _ in range(args.repeat):
            t_core.append(timed(lambda: run_closed_loop(options)))  # noqa: B023
            t_fmi.append(timed(lambda: simulate(system, fmus, MasterOptions(),  # noqa: B023
                                                stop_time=args.stop)))
        core_us, fmi_us = min(t_core) / steps * 1e6, min(t_fmi) / steps * 1e6
        print(f"{kind:<10} {core_us:>19.1f} {fmi_us:>12.1f} {fmi_us / core_us:>7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
