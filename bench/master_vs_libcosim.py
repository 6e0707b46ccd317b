"""Our master vs libcosim on the same SSP archive: wall time per run and the ratio.

Per controller, the archive ``ClosedLoop_<Controller>.ssp`` (what ``make ssp`` writes, packed
afresh into a temporary folder from ``fmus/``) runs ``--stop`` s at its 5 ms OSP step:

- ours: ``foilcosim.master.simulate`` (fmpy), default Gauss-Seidel ordering and 'jacobi-plain'
  (libcosim's semantics: the two engines agree bit for bit, tests/system/test_libcosim.py);
  it records every connected output at every macro step;
- libcosim (libcosimpy): ``foilcosim.engines.run_libcosim``, the same outputs sampled after
  every step (like for like), and libcosim's ``simulate_until`` with nothing sampled (libcosim's
  own best case: no Python per step).

Each figure is a whole run from loading the archive to the last step (both engines extract and
instantiate the FMUs inside it). Runs are interleaved and the fastest of ``--repeat`` is kept
(the machine may be shared); ratio = libcosim time / our time (> 1: ours is faster).

    .venv/bin/python bench/master_vs_libcosim.py [--stop 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from foilcosim.engines import NANOSECONDS, run_libcosim
from foilcosim.fmubuild import ROOT, build_all
from foilcosim.master import MasterOptions, simulate
from foilcosim.ssd import read_ssp
from foilcosim.system import pack_all


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def archives(fmu_dir: Path, tmp: Path) -> list[Path]:
    """The archives, one per controller, packed afresh into tmp from the FMUs in `fmu_dir` (an
    ssp/build archive from an earlier `make ssp` may hold older FMUs)."""
    return list(pack_all(fmu_dir, tmp))


def libcosim_bare(archive: Path, stop: float) -> None:
    """libcosim to `stop` with nothing sampled (simulate_until in C++)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(archive))
    if not execution.simulate_until(round(stop * NANOSECONDS)):
        raise RuntimeError(f"libcosim: {archive.name} failed")


def outputs(system) -> tuple[str, ...]:
    """Every output connector of the system (what our master records)."""
    return tuple(f"{c.name}.{k.name}" for c in system.components for k in c.connectors
                 if k.kind == "output")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs per engine (fastest kept)")
    args = parser.parse_args(argv)
    build_all(ROOT / "fmus")
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores here); {args.stop:g} s at 5 ms, "
          f"fastest of {args.repeat}; times in s per run, ratio = libcosim / ours")
    head = (f"{'archive':<34} {'ours GS':>8} {'ours JP':>8} {'libcosim':>9} {'bare':>7} "
            f"{'ratio':>6} {'vs JP':>6} {'bare/GS':>8}")
    print(head)
    with tempfile.TemporaryDirectory() as tmp:
        for archive in archives(ROOT / "fmus", Path(tmp)):
            system = read_ssp(archive)
            record = outputs(system)
            t = {"gs": [], "jp": [], "lc": [], "bare": []}
            for _ in range(args.repeat):
                t["gs"].append(timed(lambda: simulate(  # noqa: B023
                    read_ssp(archive), None, MasterOptions(), stop_time=args.stop)))  # noqa: B023
                t["jp"].append(timed(lambda: simulate(  # noqa: B023
                    read_ssp(archive), None, MasterOptions(ordering="jacobi-plain"),  # noqa: B023
                    stop_time=args.stop)))
                t["lc"].append(timed(lambda: run_libcosim(archive, args.stop, record)))  # noqa: B023
                t["bare"].append(timed(lambda: libcosim_bare(archive, args.stop)))  # noqa: B023
            gs, jp, lc, bare = (min(t[k]) for k in ("gs", "jp", "lc", "bare"))
            print(f"{archive.name:<34} {gs:>8.2f} {jp:>8.2f} {lc:>9.2f} {bare:>7.2f} "
                  f"{lc / gs:>6.2f} {lc / jp:>6.2f} {bare / gs:>8.2f}")
    print("target: ratio >= 2; 'bare' = libcosim without sampling any signal")
    return 0


if __name__ == "__main__":
    from foilcosim.exitguard import hard_exit

    hard_exit(main())
