"""Observer study: paper Table 2 and Figs 3-6."""

from __future__ import annotations

import math
import time as _time
from pathlib import Path

import numpy as np

from foilcosim.studies.cases import Case
from foilcosim.studies.figures import _plt, _save
from foilcosim.studies.parameters import (
    DOB_NAME,
    HS,
    IN_LOOP_GAIN,
    OBSERVER_ANGLE_DEG,
    OBSERVER_GAINS,
)
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import STATS, Table, _write_series, stat_columns, summarize

VERSUS_METRICS = ("force_rmse", "force_mean_abs", "moment_rmse", "moment_mean_abs")


def _gain_name(gz: float, gt: float) -> str:
    return f"obs_g{gz:g}_{gt:g}".replace(".", "p")


def observer_cases(settings: StudySettings) -> list[Case]:
    """One AFONTSMC run per seed with the Table 2 observers and a DOB as extra components."""
    extras = [(_gain_name(gz, gt), {"g_z": gz, "g_theta": gt}) for gz, gt in OBSERVER_GAINS]
    extras.append((DOB_NAME, {"g_z": IN_LOOP_GAIN[0], "g_theta": IN_LOOP_GAIN[1],
                              "fractional": False}))
    return [
        Case(controller="afontsmc", angle_deg=OBSERVER_ANGLE_DEG, hs=HS, seed=seed,
             stop=settings.run_stop(), step=settings.step, window_start=settings.run_window(),
             extra_observers=tuple(extras), keep_series=(i == 0),
             scenario=settings.scenario, tag="observer")
        for i, seed in enumerate(settings.seeds)
    ]


def observer_study(settings: StudySettings) -> StudyOutput:
    """Paper Table 2 and Figs 3-6: observer-gain RMSE table, FNDOB vs DOB (module docstring)."""
    from foilcosim.report import PAPER

    wall0 = _time.perf_counter()
    cases = observer_cases(settings)
    results = run_cases(cases, settings.fmu_dir, settings.jobs, settings.progress)
    out_dir = settings.study_dir("observer")
    files: list[Path] = []
    paper = dict(zip(PAPER["table2"]["g"], PAPER["table2"]["rows"], strict=True))

    long = Table("Observer study, per seed", [
        "seed", "observer", "g_z", "g_theta", "fractional", "force_rmse", "force_mean_abs",
        "moment_rmse", "moment_mean_abs"])
    observers = [(_gain_name(gz, gt), gz, gt, True) for gz, gt in OBSERVER_GAINS]
    observers.append((DOB_NAME, *IN_LOOP_GAIN, False))
    for r in results:
        for name, gz, gt, frac in observers:
            long.rows.append([r.case.seed, name, gz, gt, int(frac),
                              r.metrics[f"{name}_force_rmse"], r.metrics[f"{name}_force_mean_abs"],
                              r.metrics[f"{name}_moment_rmse"],
                              r.metrics[f"{name}_moment_mean_abs"]])
    stats = ("mean", "low", "high", "std", "min", "max")
    table2 = Table(
        f"Table 2: RMSE of the disturbance estimate (force [m/s^2], moment [rad/s^2]), t >= "
        f"{settings.run_window():g} s: mean, 95 % interval (low, high), std, min, max over "
        f"{len(settings.seeds)} seed(s); paper beside",
        ["g_z", "g_theta", "n"] + [f"force_rmse_{s}" for s in stats]
        + [f"moment_rmse_{s}" for s in stats] + ["paper_force_rmse", "paper_moment_rmse"])
    for name, gz, gt, _ in observers[:-1]:
        f = summarize(r.metrics[f"{name}_force_rmse"] for r in results)
        mo = summarize(r.metrics[f"{name}_moment_rmse"] for r in results)
        p = paper[(gz, gt)]
        table2.rows.append([gz, gt, f["n"], *(f[s] for s in stats), *(mo[s] for s in stats),
                            p[0], p[1]])
    versus = Table(
        "FNDOB vs DOB at g = (10, 12): estimation error (force [m/s^2], moment [rad/s^2]), "
        "mean, 95 % interval (low, high) and std over seeds",
        ["observer", "n", *stat_columns(VERSUS_METRICS)])
    for label, name in (("FNDOB", _gain_name(*IN_LOOP_GAIN)), ("DOB", DOB_NAME)):
        st = [summarize(r.metrics[f"{name}_{m}"] for r in results) for m in VERSUS_METRICS]
        versus.rows.append([label, st[0]["n"], *(x[s] for x in st for s in STATS)])
    files += [long.write_csv(out_dir / "metrics.csv"),
              table2.write_csv(out_dir / "table2.csv"),
              versus.write_csv(out_dir / "fndob_vs_dob.csv")]

    rep = results[0] if results and results[0].ok else None
    if rep is not None:
        s = rep.series
        fn = _gain_name(*IN_LOOP_GAIN)
        cols = {
            "dist_z": "plant.dist_z", "dhat_z_fndob": f"{fn}.dhat_z",
            "dhat_z_dob": f"{DOB_NAME}.dhat_z", "dist_theta": "plant.dist_theta",
            "dhat_theta_fndob": f"{fn}.dhat_theta", "dhat_theta_dob": f"{DOB_NAME}.dhat_theta",
        }
        files.append(_write_series(out_dir / f"series_seed{rep.case.seed}.csv", s, cols,
                                   rep.case.step))
        _observer_figures(s, out_dir, files, table2)
    return _finish("observer", settings, results, {"table2": table2, "fndob_vs_dob": versus},
                   files, wall0, {"angle_deg": OBSERVER_ANGLE_DEG, "hs_m": HS,
                                  "stop_s": settings.run_stop(), "controller": "afontsmc"})


def _observer_figures(s, out_dir: Path, files: list[Path], table2: Table) -> None:
    plt = _plt()
    t = s["time"]
    fn = _gain_name(*IN_LOOP_GAIN)
    for num, chan, unit, what in ((3, "z", "m/s$^2$", "force"), (5, "theta", "rad/s$^2$",
                                                                   "moment")):
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(t, s[f"plant.dist_{chan}"], "k", lw=1.2, label="actual $d_w$")
        ax.plot(t, s[f"{DOB_NAME}.dhat_{chan}"], "C0--", lw=0.9, label="DOB")
        ax.plot(t, s[f"{fn}.dhat_{chan}"], "C3:", lw=0.9, label="FNDOB")
        ax.set(xlabel="t [s]", ylabel=f"disturbance {what} [{unit}]",
               title=f"Fig. {num}: lumped disturbance {what} and its estimates")
        ax.legend(loc="upper right")
        _save(fig, out_dir / f"fig{num}_disturbance_{what}.png", files)
        fig, ax = plt.subplots(figsize=(7, 3))
        ax.plot(t, s[f"plant.dist_{chan}"] - s[f"{DOB_NAME}.dhat_{chan}"], "C0", lw=0.8,
                label="DOB")
        ax.plot(t, s[f"plant.dist_{chan}"] - s[f"{fn}.dhat_{chan}"], "C3--", lw=0.8,
                label="FNDOB")
        ax.set(xlabel="t [s]", ylabel=f"estimation error [{unit}]",
               title=f"Fig. {num + 1}: estimation error of the disturbance {what}")
        ax.legend(loc="upper right")
        _save(fig, out_dir / f"fig{num + 1}_error_{what}.png", files)
    fig, axes = plt.subplots(1, 2, figsize=(8, 3))
    labels = [f"({r[0]:g},{r[1]:g})" for r in table2.rows]
    x = np.arange(len(labels))
    col = {name: i for i, name in enumerate(table2.columns)}
    for ax, chan, unit in ((axes[0], "force", "force [m/s$^2$]"),
                           (axes[1], "moment", "moment [rad/s$^2$]")):
        mean = [r[col[f"{chan}_rmse_mean"]] for r in table2.rows]
        bars = [[0.0 if math.isnan(r[col[f"{chan}_rmse_{end}"]]) else
                 abs(r[col[f"{chan}_rmse_{end}"]] - m) for r, m in zip(table2.rows, mean,
                                                                      strict=True)]
                for end in ("low", "high")]
        ax.bar(x - 0.2, mean, 0.4, yerr=bars, capsize=2,
               label="ours (seed mean, 95 % interval)")
        ax.bar(x + 0.2, [r[col[f"paper_{chan}_rmse"]] for r in table2.rows], 0.4,
               label="paper")
        ax.set_xticks(x, labels, rotation=60)
        ax.set(xlabel="g", ylabel=f"RMSE {unit}")
    axes[0].legend()
    fig.suptitle("Table 2: estimation RMSE vs observer gain")
    _save(fig, out_dir / "table2_rmse.png", files)
