"""Why TSMC's runs in 'physical' move with a 1e-12 m change of z0: the experiment behind
docs/decisions.md, "Why TSMC's runs move in physical".

Each pair of in-process runs (``foilsim.closed_loop``, the scenario by
``foilcosim.scenarios.loop_options``, 60 deg, Hs 1.5 m, seeds 0-2, 30 s, heave RMSE over
t >= 10 s, as the perturbation study) differs only in ``plant.z0`` (0 and 1e-12 m). Printed per
configuration (the scenario, then one override at a time):

- the relative change |m' - m| / m of heave RMSE per seed and its median (the study's rule);
- the growth rate [1/s] of |delta z|: a least-squares line through ln of its per-second maximum,
  over the seconds from 1 s on where it is below 1e-6 m (before the runs part);
- t*: the first step at which a quantized sensor sample (z, theta, theta_dot in 'physical')
  differs between the two runs; t_sign: the first at which sign(s_z) or sign(s_theta) differs
  (the sign that TSMC integrates into v).

Then t* of TSMC for z0 = 1e-9, 1e-12, 1e-15 m (seed 0, 40 s). The figure (``--out``):
|delta z|(t) on a log scale, TSMC seeds 0-2 with t* marked, TSMC with the pitch-rate quantizer
off, FOTSMC, and the craft's unstable open-loop pole (``foilsim.plant.linearize`` of the seed's
perturbed coefficients) as a slope from 1e-12 m.

Run: .venv/bin/python bench/tsmc_divergence.py [--out results/bench/tsmc_divergence.png]
(about 40 s; ``--quick``: one seed, 3 s, two configurations, the plumbing only).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from pathlib import Path

import numpy as np

from foilcosim.scenarios import loop_options
from foilsim.closed_loop import metrics, run_closed_loop
from foilsim.plant import NOMINAL, linearize, perturbed_coefficients

Z0 = 1e-12  # [m], the perturbation study's z0 variant
WINDOW = 10.0  # [s], start of the metric window (the study's at 30 s)
MEASURED = ("z_meas", "theta_meas", "z_dot_meas", "theta_dot_meas")  # SensorParameters order
NO_QUANT = {"quant_z": 0.0, "quant_theta": 0.0, "quant_theta_dot": 0.0}
NO_NOISE = {"noise_z": 0.0, "noise_theta": 0.0, "noise_z_dot": 0.0, "noise_theta_dot": 0.0,
            "bias_theta_dot": 0.0}
# label -> (scenario, controller, overrides: component -> {parameter: value}; 'observer' is a
# LoopOptions.observer field, the others FMU parameter names)
CONFIGS = {
    "physical, TSMC": ("physical", "tsmc", {}),
    "  sensor quantization off": ("physical", "tsmc", {"sensor": NO_QUANT}),
    "  pitch-rate quantization off": ("physical", "tsmc", {"sensor": {"quant_theta_dot": 0.0}}),
    "  pitch quantization off": ("physical", "tsmc", {"sensor": {"quant_theta": 0.0}}),
    "  heave quantization off": ("physical", "tsmc", {"sensor": {"quant_z": 0.0}}),
    "  sensor noise and bias off": ("physical", "tsmc", {"sensor": NO_NOISE}),
    "  servo rate limit off": ("physical", "tsmc", {"actuator": {"rate_limit": 0.0}}),
    "  switching term ~0 (K_v = 1e-6)": ("physical", "tsmc", {"controller": {
        "rate_bound_z": 1e-6, "rate_bound_theta": 1e-6}}),
    "physical-accel, TSMC": ("physical-accel", "tsmc", {}),
    "physical, FOTSMC": ("physical", "fotsmc", {}),
    "  observer g = 3 1/s": ("physical", "fotsmc", {"observer": {"g_z": 3.0, "g_theta": 3.0}}),
    "  observer g = 1 1/s": ("physical", "fotsmc", {"observer": {"g_z": 1.0, "g_theta": 1.0}}),
    "  z_dot quantized too (1 mm/s)": ("physical", "fotsmc", {"sensor": {"quant_z_dot": 1e-3}}),
    "physical, AFONTSMC": ("physical", "afontsmc", {}),
    "  z_dot quantized too (1 mm/s) ": ("physical", "afontsmc", {"sensor": {
        "quant_z_dot": 1e-3}}),
}
QUICK = ("physical, TSMC", "  pitch-rate quantization off")


def options(scenario: str, controller: str, seed: int, z0: float, stop: float,
            overrides: dict | None = None):
    """LoopOptions of one run: the scenario, the case's seed (plant and sensor noise), z0."""
    over = dict(overrides or {})
    observer = over.pop("observer", None)
    params = {"plant": {"seed": seed, "z0": z0}, "sensor": {"seed": seed}}
    for comp, values in over.items():
        params.setdefault(comp, {}).update(values)
    base = dataclasses.replace(loop_options(scenario), controller=controller, stop_time=stop)
    opt = loop_options(scenario, base, params)
    if observer:
        opt = dataclasses.replace(opt, observer=dataclasses.replace(opt.observer, **observer))
    return opt


def pair(scenario, controller, seed, stop, overrides=None, z0=Z0):
    """The base run (z0 = 0) and the perturbed one (z0), in-process."""
    return tuple(run_closed_loop(options(scenario, controller, seed, z, stop, overrides))
                 for z in (0.0, z0))


def first_step(mask: np.ndarray) -> int | None:
    """Index of the first True, None if none."""
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def quantized(opt) -> tuple[str, ...]:
    """The measured channels with a quantization step in ``opt.sensor``."""
    return tuple(c for c, q in zip(MEASURED, opt.sensor.quantization, strict=True) if q)


def parting(a: dict, b: dict, channels=("z_meas", "theta_meas", "theta_dot_meas")) -> dict:
    """Per pair: relative change of heave RMSE, growth rate, t* (over the quantized
    ``channels``) and t_sign (module docstring)."""
    t = a["time"]
    ma, mb = (metrics(r, min(WINDOW, t[-1] / 2))["heave_rmse"] for r in (a, b))
    dz = np.abs(a["z"] - b["z"])
    secs = np.arange(int(t[-1]))
    peak = np.array([dz[(t >= s) & (t < s + 1)].max() for s in secs])
    fit = (secs >= 1) & (peak > 0) & (peak < 1e-6)
    rate = float(np.polyfit(secs[fit], np.log(peak[fit]), 1)[0]) if fit.sum() > 2 else math.nan
    k_q = first_step(np.logical_or.reduce([a[c] != b[c] for c in channels])) if channels else None
    k_s = first_step((np.sign(a["s_z"]) != np.sign(b["s_z"]))
                     | (np.sign(a["s_theta"]) != np.sign(b["s_theta"])))
    return {"rel": abs(mb - ma) / ma, "rate": rate, "k_q": k_q, "k_s": k_s, "dz": dz,
            "dz_before": float(dz[k_q - 1]) if k_q else math.nan, "time": t}


def unstable_pole(seed: int) -> float:
    """The open-loop craft's divergent pole [1/s], seed's perturbed coefficients (+-10 %)."""
    a, _ = linearize(perturbed_coefficients(NOMINAL, 0.10, seed))
    return float(max(np.linalg.eigvals(a).real))


def _when(r: dict, key: str) -> str:
    return "-" if r[key] is None else f"{r['time'][r[key]]:.3f}"


def table(labels, seeds, stop) -> dict:
    """Print one line per configuration; return label -> list of per-seed parting dicts."""
    print(f"in-process, 60 deg, Hs 1.5 m, {stop:g} s, z0 = {Z0:g} m vs 0; open-loop divergent "
          "pole [1/s]: " + ", ".join(f"seed {s} {unstable_pole(s):.3f}" for s in seeds))
    out = {}
    for label in labels:
        scenario, ctrl, over = CONFIGS[label]
        channels = quantized(options(scenario, ctrl, seeds[0], 0.0, stop, over))
        res = out[label] = [parting(*pair(scenario, ctrl, s, stop, over), channels)
                            for s in seeds]
        rel = " ".join(f"{r['rel']:8.2g}" for r in res)
        rate = " ".join(f"{r['rate']:5.2f}" for r in res)
        before = " ".join(f"{r['dz_before']:.1e}" for r in res)
        print(f"{label:36s} rel {rel}  median {statistics.median(r['rel'] for r in res):8.2g} "
              f"| rate {rate} | t* {' '.join(_when(r, 'k_q') for r in res)} | t_sign "
              f"{' '.join(_when(r, 'k_s') for r in res)} | |dz| before t* {before}", flush=True)
    return out


def z0_scan(seed: int = 0, stop: float = 40.0) -> None:
    """t* of TSMC in 'physical' for z0 = 1e-9, 1e-12, 1e-15 m: exponential growth from z0 at a
    rate lambda reaches a quantum ln(1000) / lambda later for each factor 1000 less."""
    base = run_closed_loop(options("physical", "tsmc", seed, 0.0, stop))
    channels = quantized(options("physical", "tsmc", seed, 0.0, stop))
    for z0 in (1e-9, 1e-12, 1e-15):
        r = parting(base, run_closed_loop(options("physical", "tsmc", seed, z0, stop)), channels)
        print(f"TSMC, physical, seed {seed}, {stop:g} s, z0 = {z0:g} m: t* = {_when(r, 'k_q')} s")


def figure(res: dict, seeds, path: Path) -> None:
    """|delta z|(t), log scale, t* marked (module docstring)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    for s, r in zip(seeds, res["physical, TSMC"], strict=True):
        line, = ax.semilogy(r["time"], np.maximum(r["dz"], 1e-18), lw=0.8,
                            label=f"TSMC, seed {s}")
        if r["k_q"] is not None:
            ax.axvline(r["time"][r["k_q"]], color=line.get_color(), ls=":", lw=1.0)
    for label, name, color in (("  pitch-rate quantization off", "TSMC, pitch-rate quantizer off",
                                "k"), ("physical, FOTSMC", "FOTSMC", "grey")):
        if label in res:
            r = res[label][0]
            ax.semilogy(r["time"], np.maximum(r["dz"], 1e-18), color=color, lw=0.8,
                        label=f"{name}, seed {seeds[0]}")
    t = res["physical, TSMC"][0]["time"]
    lam = unstable_pole(seeds[0])
    ax.semilogy(t, Z0 * np.array([math.exp(lam * x) for x in t]), "r--", lw=0.8,
                label=f"1e-12 m x exp({lam:.2f} t): open-loop pole, seed {seeds[0]}")
    ax.set(xlabel="t [s]", ylabel="|z(z0 = 1e-12 m) - z(z0 = 0)| [m]", ylim=(1e-13, 1e-1),
           title="'physical': a 1e-12 m z0 difference (dotted: t*, first quantized sample "
           "that differs)")
    ax.grid(True, which="major", lw=0.3)
    ax.legend(fontsize=7, loc="upper left")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    print(f"figure: {path}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/bench/tsmc_divergence.png"))
    ap.add_argument("--stop", type=float, default=30.0, help="run length [s] (30)")
    ap.add_argument("--quick", action="store_true", help="one seed, 3 s, two configurations")
    args = ap.parse_args(argv)
    seeds, stop, labels = ((0,), 3.0, QUICK) if args.quick else ((0, 1, 2), args.stop, CONFIGS)
    res = table(labels, seeds, stop)
    if not args.quick:
        z0_scan()
    figure(res, seeds, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
