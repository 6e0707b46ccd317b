"""Campaign throughput: 1 vs 2 local workers vs a 2-worker local Dask cluster, one spec.

The same spec (``--cases`` cases: the three controllers x seeds, ``--stop`` s each, the
'paper' scenario) runs three times into fresh folders: on the local pool with 1 worker (in this
process), with 2 worker processes (spawned inside the timing, as every campaign does), and twice
on a Dask ``LocalCluster`` of 2 worker processes with one thread each: "dask, cold" times the
cluster's start too, "dask, 2 workers" is the next campaign on the same (running) cluster, the
usual case of a cluster that exists (the client connection is inside both timings). The four
runs are repeated ``--repeat`` times, interleaved, a new cluster each round, and the fastest of
each is kept (the machine may be shared).
Printed: wall time, cases/s, the scaling efficiency t1 / (2 t2) and the Dask overhead per case,
(t_dask - t_local2) / n_cases with the running cluster, also as a % of the mean case time
(t1 / n_cases). The tables must be identical (checked). Targets: efficiency
>= 85 %, overhead <= 5 %.

    .venv/bin/python bench/campaign_throughput.py [--cases 12] [--stop 20] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from foilcosim.campaigns import parse_spec, run_campaign
from foilcosim.fmubuild import ROOT, build_all

CONTROLLERS = ("tsmc", "fotsmc", "afontsmc")


def spec_for(n_cases: int, stop: float):
    """`n_cases` cases (a multiple of 3): the three controllers x n_cases / 3 seeds."""
    if n_cases < 3 or n_cases % 3:
        raise SystemExit(f"--cases {n_cases}: a positive multiple of 3 is required")
    return parse_spec({
        "campaign": {"name": "throughput", "metrics": ["heave_rmse", "pitch_rmse"]},
        "fixed": {"stop": stop, "window_start": min(10.0, stop / 2)},
        "axes": {"variant": list(CONTROLLERS), "seed": n_cases // 3},
    })


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=12, help="cases (a multiple of 3)")
    parser.add_argument("--stop", type=float, default=20.0, help="simulated seconds per case")
    parser.add_argument("--repeat", type=int, default=2,
                        help="rounds of the four runs, interleaved (fastest of each kept)")
    args = parser.parse_args(argv)
    from distributed import LocalCluster

    fmu_dir = ROOT / "fmus"
    build_all(fmu_dir)
    spec = spec_for(args.cases, args.stop)
    n = len(spec.cases)
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores here); {n} cases of "
          f"{args.stop:g} s at 5 ms")
    walls: dict[str, list[float]] = {}
    cases: dict[str, list[float]] = {}
    tables = {}

    def record(label, out, t0, run):
        walls.setdefault(label, []).append(time.perf_counter() - t0)
        cases.setdefault(label, []).extend(run.case_wall_times.values())
        tables[label] = (out / "cases.csv").read_bytes()

    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):
            for label, workers in (("local, 1 worker", 1), ("local, 2 workers", 2)):
                out = Path(tmp) / f"{rep}_{workers}"
                t0 = time.perf_counter()
                record(label, out, t0, run_campaign(spec, out, fmu_dir, workers=workers))
            t0 = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              host="127.0.0.1", dashboard_address=":0") as cluster:
                for label in ("dask, cold", "dask, 2 workers"):
                    out = Path(tmp) / f"{rep}_{label[6:]}"
                    t0 = t0 if label == "dask, cold" else time.perf_counter()
                    record(label, out, t0, run_campaign(spec, out, fmu_dir,
                                                        scheduler=cluster.scheduler_address))
    wall = {k: min(v) for k, v in walls.items()}
    print(f"{'engine':<18} {'wall [s]':>9} {'cases/s':>8} {'mean case [s]':>14}")
    for label, w in wall.items():
        print(f"{label:<18} {w:>9.2f} {n / w:>8.3f} {sum(cases[label]) / len(cases[label]):>14.2f}")
    print("(fastest wall of each; 'dask, cold' includes the cluster's start; mean case = the "
          "run time of a case inside its worker, all repeats)")
    t1, t2, td = wall["local, 1 worker"], wall["local, 2 workers"], wall["dask, 2 workers"]
    case = t1 / n
    overhead = (td - t2) / n
    print(f"scaling efficiency t1 / (2 t2) = {t1 / (2 * t2) * 100:.1f} % (target >= 85 %)")
    print(f"Dask overhead per case (t_dask - t_local2) / n = {overhead * 1e3:.1f} ms = "
          f"{overhead / case * 100:.1f} % of the mean case time t1 / n = {case:.2f} s "
          "(target <= 5 %)")
    same = len(set(tables.values())) == 1
    print(f"tables identical on every engine: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    from foilcosim.exitguard import hard_exit

    hard_exit(main())
