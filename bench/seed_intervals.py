"""How many seeds a cell needs: relative half-width of the 95 % interval of the seed mean.

Run:  .venv/bin/python bench/seed_intervals.py                     (about 1 min on 2 cores)
      .venv/bin/python bench/seed_intervals.py --scenarios paper physical --angle 60 --seeds 10

Runs the comparison study's cells of the three controllers (Hs 1.5 m, regulation, 30 s runs,
metrics over t >= 10 s) at one encounter angle on seeds 0..N-1 in each scenario, then prints,
for the first k seeds of each count k in ``--counts``, the relative half-width of the Student-t
95 % interval of the mean (half-width / |mean|, :func:`foilcosim.statistics.mean_interval`) of
heave and pitch RMSE per controller, and the coefficient of variation s / |mean| over all N
seeds. The seed count of ``foilcosim compare`` per scenario (``SCENARIO_SEEDS``,
docs/decisions.md "Statistics that decide") is chosen from this table: about +-10 % wanted.
"""

from __future__ import annotations

import argparse
import math
import statistics as pystats
from dataclasses import replace

from foilcosim.statistics import mean_interval
from foilcosim.studies import CONTROLLER_ORDER, SCENARIO_ORDER, StudySettings, run_cases
from foilcosim.studies.comparison import comparison_cases

METRICS = (("heave_rmse", "heave RMSE"), ("pitch_rmse", "pitch RMSE"))


def _cells(scenario: str, angle: float, seeds: int, jobs: int) -> dict[tuple, list[float]]:
    """(controller, metric) -> per-seed values in seed order."""
    settings = StudySettings(seeds=tuple(range(seeds)), scenario=scenario, angles=(angle,),
                             jobs=jobs)
    cases = [c for c in comparison_cases(settings) if c.tag in CONTROLLER_ORDER]
    cases = [replace(c, keep_series=False) for c in cases]
    values: dict[tuple, list[float]] = {}
    for r in run_cases(cases, settings.fmu_dir, jobs):
        for m, _ in METRICS:
            values.setdefault((r.case.controller, m), []).append(r.metrics[m])
    return values


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIO_ORDER))
    p.add_argument("--angle", type=float, default=60.0, help="encounter angle [deg]")
    p.add_argument("--seeds", type=int, default=10, help="seeds run per cell (0..N-1)")
    p.add_argument("--counts", type=int, nargs="+", default=[3, 5, 10],
                   help="first-k seed counts whose interval is shown")
    p.add_argument("--jobs", type=int, default=2)
    a = p.parse_args(argv)
    counts = [k for k in a.counts if 2 <= k <= a.seeds]
    print(f"relative half-width of the 95 % interval of the seed mean, chi {a.angle:g} deg, "
          f"seeds 0..k-1; CV = s/|mean| over {a.seeds} seeds")
    head = " ".join(f"{f'k={k}':>7s}" for k in counts)
    print(f"{'scenario':22s} {'controller':10s} {'metric':11s} {'mean':>13s} {head} {'CV':>6s}")
    for sc in a.scenarios:
        cells = _cells(sc, a.angle, a.seeds, a.jobs)
        for ctrl in CONTROLLER_ORDER:
            for m, label in METRICS:
                v = cells[(ctrl, m)]
                widths = [mean_interval(v[:k]).relative_half_width for k in counts]
                finite = [x for x in v if math.isfinite(x)]
                mean = pystats.fmean(finite) if finite else math.nan
                cv = pystats.stdev(finite) / abs(mean) if len(finite) > 1 else math.nan
                scale, unit = (1e3, "mm") if m == "heave_rmse" else (1.0, "deg")
                print(f"{sc:22s} {ctrl:10s} {label:11s} {mean * scale:9.4g} {unit:3s} "
                      + " ".join(f"{100 * w:6.1f}%" for w in widths) + f" {cv:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
