"""Controller comparison tables from the in-process closed loop.

Run:  .venv/bin/python bench/closed_loop_table.py            (about 2 minutes on one core)
      .venv/bin/python bench/closed_loop_table.py --stop-time 30 --t-start 10   (quick look)

Table 1: 60 deg, Hs = 1.5 m, perturbation 0.1, seed 0, 100 s, metrics over t >= 20 s (paper eq 38):
heave RMSE (m), pitch RMSE (deg), RMS flap rate (deg/s) per controller, 45 deg flap limit.
Table 2: the same sea with a 5 deg flap limit: AFONTSMC with its anti-windup (eq 18, linear
form), without it (k3/rho path disabled), with the paper's normalisation term; FOTSMC and TSMC at
the same limit for reference. Table 3: saturation-active scenarios with the 5 deg limit: Hs = 3 m
(100 s), and the paper's tracking case 1 (0.1 tanh((t - 30)/0.1), convergence time to the 5 % band
of the 0.2 m step, RMSE over t >= 30 s) in the Hs = 1.5 m sea.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np

from foilsim.closed_loop import LoopOptions, compare, convergence_time, metrics, run_closed_loop
from foilsim.controllers import AntiWindupGains
from foilsim.plant import PlantDiverged
from foilsim.reference import ReferenceParameters

DEG = math.pi / 180.0
KINDS = ("tsmc", "fotsmc", "afontsmc")


def _fmt(name: str, m: dict) -> str:
    if "diverged" in m:
        return f"{name:<28} DIVERGED: {m['diverged']}"
    return (
        f"{name:<28} {m['heave_rmse']:10.5f} {m['heave_mean_abs']:10.5f} {m['pitch_rmse']:10.5f} "
        f"{m['pitch_mean_abs']:10.5f} {m['flap_rate_rms']:10.2f} {m['flap_max']:8.2f} "
        f"{100 * m['limited_fraction']:7.2f}"
    )


HEADER = (
    f"{'variant':<28} {'heave RMSE':>10} {'heave |e|':>10} {'pitch RMSE':>10} {'pitch |e|':>10} "
    f"{'flap rate':>10} {'flap max':>8} {'limit %':>7}\n"
    f"{'':<28} {'m':>10} {'m':>10} {'deg':>10} {'deg':>10} {'deg/s RMS':>10} {'deg':>8} {'':>7}"
)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=100.0, help="run length [s] (100)")
    ap.add_argument("--t-start", type=float, default=20.0, help="metric window start [s] (20)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    base = LoopOptions(encounter_angle=60 * DEG, significant_wave_height=1.5, perturbation=0.1,
                       seed=args.seed, stop_time=args.stop_time)
    tight = replace(base, flap_limit=5 * DEG)
    aw_variants = {
        "AFONTSMC anti-windup": AntiWindupGains(),
        "AFONTSMC no anti-windup": AntiWindupGains(enabled=False),
        "AFONTSMC eq18 normalised": AntiWindupGains(normalisation=True),
    }

    print(f"Table 1: 60 deg, Hs 1.5 m, perturbation 0.1, seed {args.seed}, {args.stop_time:g} s, "
          f"t >= {args.t_start:g} s, flap limit 45 deg")
    print(HEADER)
    res = compare({k.upper(): replace(base, controller=k) for k in KINDS}, args.t_start)
    for name, m in res.items():
        print(_fmt(name, m))

    print("\nTable 2: same sea, flap limit 5 deg")
    print(HEADER)
    variants = {n: replace(tight, controller="afontsmc", antiwindup=a)
                for n, a in aw_variants.items()}
    variants.update({"FOTSMC": replace(tight, controller="fotsmc"),
                     "TSMC": replace(tight, controller="tsmc")})
    for name, m in compare(variants, args.t_start).items():
        print(_fmt(name, m))

    print(f"\nTable 3a: Hs 3 m, 60 deg, flap limit 5 deg, {args.stop_time:g} s, "
          f"t >= {args.t_start:g} s")
    print(HEADER)
    heavy = replace(tight, significant_wave_height=3.0)
    variants = {n: replace(heavy, controller="afontsmc", antiwindup=a)
                for n, a in aw_variants.items()}
    variants.update({"FOTSMC": replace(heavy, controller="fotsmc"),
                     "TSMC": replace(heavy, controller="tsmc")})
    for name, m in compare(variants, args.t_start).items():
        print(_fmt(name, m))

    t_step = 30.0
    stop = max(args.stop_time, t_step + 30.0) if args.stop_time >= 60 else t_step + 10.0
    print(f"\nTable 3b: tracking case 1, z_d = 0.1 tanh((t - 30)/0.1), Hs 1.5 m, 60 deg, flap "
          f"limit 5 deg, {stop:g} s; convergence = last entry into |z - 0.1| <= 0.01 m "
          "(5 % of the 0.2 m step) after t = 30 s; metrics over t >= 30 s")
    print(f"{'variant':<28} {'conv. s':>8} {'heave RMSE':>10} {'pitch RMSE':>10} "
          f"{'max |e| m':>10} {'limit %':>7}")
    ref = ReferenceParameters(mode="tanh_step", z_step_time=t_step)
    step_opts = {n: replace(tight, controller="afontsmc", antiwindup=a, reference=ref,
                            stop_time=stop) for n, a in aw_variants.items()}
    step_opts.update({k.upper(): replace(tight, controller=k, reference=ref, stop_time=stop)
                      for k in ("fotsmc", "tsmc")})
    for name, opt in step_opts.items():
        try:
            r = run_closed_loop(opt)
        except PlantDiverged as exc:
            print(f"{name:<28} DIVERGED: {exc}")
            continue
        m = metrics(r, t_step)
        tc = convergence_time(r["time"], r["z"], 0.1, t_step, 0.2)
        emax = float(np.max(np.abs(r["z"] - r["z_ref"])[r["time"] >= t_step]))
        print(f"{name:<28} {tc:8.3f} {m['heave_rmse']:10.5f} {m['pitch_rmse']:10.5f} "
              f"{emax:10.5f} {100 * m['limited_fraction']:7.2f}")
    print(f"\n(wall time {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
