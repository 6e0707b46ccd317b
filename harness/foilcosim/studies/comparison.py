"""Controller comparison: paper Tables 3-6 and Figs 7-14, plus the controller variants.

TSMC, FOTSMC, AFONTSMC and the LQR baseline (the reference row, ``foilsim.lqr``) at every
encounter angle x seed (regulation, Hs 1.5 m), and the extra
variants of :data:`COMPARISON_VARIANTS` (TSMC's first-order sign law, AFONTSMC without its
saturation compensation) at :data:`VARIANT_ANGLE_DEG`. A case's ``tag`` is its variant name.
"""

from __future__ import annotations

import math
import time as _time
from pathlib import Path
from typing import Any

from foilcosim.controller_fmu import controller_label
from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.figures import (
    COLOURS,
    ZOOM_SPAN,
    _plt,
    _save,
    interval_errorbar,
    zoom_window,
)
from foilcosim.studies.parameters import (
    COMPARISON_VARIANTS,
    DEG,
    HS,
    OBSERVER_ANGLE_DEG,
    VARIANT_ANGLE_DEG,
    VARIANT_SCENARIOS,
    VARIANTS,
)
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import (
    STATS,
    Table,
    _long_table,
    _summary_table,
    _write_series,
    seed_summary,
    stat_columns,
    summarize,
)

COMPARISON_TABLES = (  # key, metric, title (paper table number)
    ("table3", "heave_rmse", "Table 3: RMSE of heave motion [m]"),
    ("table4", "heave_mean_abs", "Table 4: error mean of heave motion [m]"),
    ("table5", "pitch_rmse", "Table 5: RMSE of pitch angle [deg]"),
    ("table6", "pitch_mean_abs", "Table 6: error mean of pitch angle [deg]"),
)
SUMMARY_METRICS = (
    "heave_rmse", "heave_mean_abs", "pitch_rmse", "pitch_mean_abs", "flap_fore_rms",
    "flap_aft_rms", "flap_fore_max", "flap_aft_max", "flap_fore_rate_rms", "flap_aft_rate_rms",
    "sat_fore", "sat_aft",
)
PAPER_TABLE_STATS = ("mean", "low", "high", "std", "n")  # per angle in Tables 3-6
ZONE_METRICS = ("zone_ec_z", "zone_ec_theta", "zone_eps_z", "zone_eps_theta")
LOG_SPAN = 20.0
"""Figs 13-14 use a log axis when the largest seed mean exceeds the smallest by this factor."""
STATE_METRICS = ("est_z_rmse", "est_theta_rmse", "est_z_dot_rmse", "est_theta_dot_rmse")
"""RMS error of the states the observer and the controllers read (estimator, raw sensor or exact
states), against the plant's true states."""
VARIANT_METRICS = ("heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "flap_aft_rate_rms",
                   "flap_fore_max", "flap_aft_max", *ZONE_METRICS)


def row_tag(controller: str) -> str:
    """A row's tag: the variant name, or a path controller's modelIdentifier."""
    return controller if controller in VARIANTS else controller_label(controller)


def row_label(tag: str) -> str:
    """A row's label in tables and figures: the variant's label, else the tag."""
    return VARIANTS[tag][2] if tag in VARIANTS else tag


def _case(settings: StudySettings, variant: str, angle: float, seed: int, first: bool) -> Case:
    kind, overrides, _ = VARIANTS.get(variant, (variant, {}, ""))
    return Case(controller=kind, angle_deg=float(angle), hs=HS, seed=seed,
                stop=settings.run_stop(), step=settings.step, window_start=settings.run_window(),
                overrides=overrides, keep_series=first, scenario=settings.scenario,
                tag=row_tag(variant))


def comparison_cases(settings: StudySettings) -> list[Case]:
    """The controllers (:meth:`StudySettings.compared`) x angles x seeds, then, for the
    default three, the extra variants at one angle (in the scenarios of
    :data:`VARIANT_SCENARIOS`)."""
    tags = [row_tag(c) for c in settings.compared()]
    if len(set(tags)) != len(tags):
        raise ValueError(f"compare-controllers: two controllers have the same name {tags}; "
                         "rename a modelIdentifier")
    cases = [_case(settings, ctrl, a, seed, i == 0) for ctrl in settings.compared()
             for a in settings.angles for i, seed in enumerate(settings.seeds)]
    if settings.scenario not in VARIANT_SCENARIOS or settings.controllers:
        return cases
    angle = VARIANT_ANGLE_DEG if VARIANT_ANGLE_DEG in settings.angles else settings.angles[0]
    cases += [_case(settings, v, angle, seed, i == 0) for v in COMPARISON_VARIANTS
              for i, seed in enumerate(settings.seeds)]
    return cases


def _paper_tables(groups, angles, settings: StudySettings,
                  tags: tuple[str, ...]) -> dict[str, Table]:
    from foilcosim.report import PAPER

    tables = {}
    for key, metric, title in COMPARISON_TABLES:
        cols = ["controller"]
        for a in angles:
            cols += [f"{a:g}deg_{c}" for c in (*PAPER_TABLE_STATS, "paper", "lost")]
        t = Table(f"{title}, mean, 95 % interval (low, high), std and n over "
                  f"{len(settings.seeds)} seed(s), t >= {settings.run_window():g} s (runs that "
                  "lost control counted, not averaged); paper beside", cols)
        for ctrl in tags:
            row: list[Any] = [row_label(ctrl)]
            for a in angles:
                rs = groups[(ctrl, a)]
                s = summarize(r.metrics[metric] for r in rs)
                row += [*(s[c] for c in PAPER_TABLE_STATS),
                        PAPER[key]["rows"].get(ctrl, {}).get(a, math.nan),
                        sum(r.status == "lost_control" for r in rs)]
            t.rows.append(row)
        tables[key] = t
    return tables


def _mean_table(title: str, by_variant: dict[str, list[CaseResult]],
                metrics: tuple[str, ...]) -> Table:
    """One row per variant: runs, lost runs, seeds, and per metric the mean, 95 % interval and
    std over seeds of each seed's mean over its runs (:func:`seed_summary`)."""
    table = Table(title, ["variant", "label", "n", "lost", "seeds", *stat_columns(metrics)])
    for variant, rs in by_variant.items():
        stats = [seed_summary(rs, m) for m in metrics]
        table.rows.append([variant, row_label(variant), sum(r.ok for r in rs),
                           sum(r.status == "lost_control" for r in rs),
                           stats[0]["n"] if stats else 0,
                           *(st[c] for st in stats for c in STATS)])
    return table


def comparison_study(settings: StudySettings) -> StudyOutput:
    """Paper Tables 3-6 and Figs 7-14, flap rates, zones and variants (module docstring)."""
    wall0 = _time.perf_counter()
    cases = comparison_cases(settings)
    results = run_cases(cases, settings.fmu_dir, settings.jobs, settings.progress)
    out_dir = settings.study_dir("comparison")
    groups: dict[tuple, list[CaseResult]] = {}
    for r in results:
        groups.setdefault((r.case.tag, r.case.angle_deg), []).append(r)
    metrics = (*SUMMARY_METRICS, *ZONE_METRICS, *STATE_METRICS)
    long = _long_table("Controller comparison, per run", results,
                       ["variant", "controller", "angle_deg", "seed"], metrics)
    summary = _summary_table("Controller comparison, over seeds", groups,
                             ["variant", "angle_deg"], metrics)
    files: list[Path] = [long.write_csv(out_dir / "metrics.csv"),
                         summary.write_csv(out_dir / "summary.csv")]
    angles = list(settings.angles)
    tags = tuple(map(row_tag, settings.compared()))
    tables = _paper_tables(groups, angles, settings, tags)
    files += [t.write_csv(out_dir / f"{key}_{metric}.csv")
              for (key, metric, _), t in zip(COMPARISON_TABLES, tables.values(), strict=True)]
    main = {c: [r for r in results if r.case.tag == c] for c in tags}
    tables["flaps"] = _mean_table(
        "Flaps (chattering): RMS angle [deg], RMS rate [deg/s], max [deg], fraction saturated; "
        "mean over seeds and angles, 95 % interval over seeds of their angle means", main,
        ("flap_fore_rms", "flap_aft_rms", "flap_fore_rate_rms", "flap_aft_rate_rms",
         "flap_fore_max", "flap_aft_max", "sat_fore", "sat_aft"))
    tables["zones"] = _mean_table(
        "Fraction of time in the regularised zones: |e| < e_c (terminal term linear) and "
        "|S| < eps (reaching law linear), per channel; mean over seeds and angles, 95 % "
        "interval over seeds of their angle means", main,
        ZONE_METRICS)
    tables["state"] = _mean_table(
        "Error of the states the observer and the controllers read (estimator, raw sensor or "
        "exact states) against the true states: RMS [m, deg, m/s, deg/s]; mean over seeds and "
        "angles, 95 % interval over seeds of their angle means", main, STATE_METRICS)
    angle_v = next((r.case.angle_deg for r in results if r.case.tag in COMPARISON_VARIANTS),
                   None)
    if angle_v is not None:
        tables["variants"] = _mean_table(
            f"Controller variants at chi = {angle_v:g} deg: RMSE [m, deg], RMS flap rate "
            "[deg/s], max flap [deg], zone fractions; mean and 95 % interval over seeds",
            {v: groups.get((v, angle_v), []) for v in VARIANTS}, VARIANT_METRICS)
    for key in ("flaps", "zones", "state", "variants"):
        if key in tables:
            files.append(tables[key].write_csv(out_dir / f"{key}.csv"))
    reps = {(r.case.tag, r.case.angle_deg): r for r in results if r.case.keep_series and r.ok}
    cols = {"z_ref": "reference.z_ref", "z": "plant.z", "theta": "plant.theta",
            "flap_fore": "actuator.flap_fore", "flap_aft": "actuator.flap_aft",
            "cmd_fore": "controller.cmd_fore", "cmd_aft": "controller.cmd_aft",
            "wave_elevation": "plant.wave_elevation"}
    for (variant, a), r in reps.items():
        files.append(_write_series(out_dir / f"series_{variant}_{a:g}deg_seed{r.case.seed}.csv",
                                   r.series, cols, r.case.step))
    _comparison_figures(reps, groups, angles, out_dir, files, tags)
    return _finish("comparison", settings, results, tables, files, wall0,
                   {"angles_deg": angles, "hs_m": HS, "stop_s": settings.run_stop(),
                    "variant_angle_deg": angle_v,
                    "variants": {v: {"controller": k, "overrides": o, "label": lab}
                                 for v, (k, o, lab) in VARIANTS.items()}})


def _comparison_figures(reps, groups, angles, out_dir: Path, files: list[Path],
                        tags: tuple[str, ...]) -> None:
    plt = _plt()
    angle = OBSERVER_ANGLE_DEG if OBSERVER_ANGLE_DEG in angles else angles[0]
    have = [c for c in tags if (c, angle) in reps]
    for num, var, scale, unit, what in ((7, "plant.z", 1e3, "mm", "heave z"),
                                        (9, "plant.theta", 1 / DEG, "deg", "pitch theta")):
        if not have:
            break
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(9, 3), gridspec_kw={"width_ratios": [3, 1]})
        for c in have:
            s = reps[(c, angle)].series
            ax.plot(s["time"], s[var] * scale, color=COLOURS.get(c), lw=0.8, label=row_label(c))
        ax.set(xlabel="t [s]", ylabel=f"{what} [{unit}]",
               title=f"Fig. {num}: {what}, chi = {angle:g} deg, Hs = {HS:g} m")
        ax.legend(loc="upper right")
        s = reps[(have[-1], angle)].series
        ax2.plot(s["time"], s[var] * scale, color=COLOURS.get(have[-1]), lw=0.8)
        ax2.set(xlabel="t [s]", title=f"Fig. {num + 1}: {row_label(have[-1])}")
        _save(fig, out_dir / f"fig{num}_{var.split('.')[1]}.png", files)
    for num, variant in ((11, "afontsmc"), (12, "tsmc"), (0, "fotsmc"),
                         (0, "tsmc_first_order"), (0, "fotsmc_nocomp"), (0, "lqr")):
        key = next(((v, a) for (v, a) in reps if v == variant and a == angle), None)
        key = key or next(((v, a) for (v, a) in reps if v == variant), None)
        if key is not None:
            head = f"Fig. {num}: " if num else ""
            _flap_figure(plt, reps[key], variant, key[1], head,
                         out_dir / f"fig{num or 'x'}_flaps_{variant}.png", files)
    for num, metric, scale, unit in ((13, "heave_rmse", 1e3, "mm"),
                                     (14, "pitch_rmse", 1.0, "deg")):
        fig, ax = plt.subplots(figsize=(6.2, 3))
        n, means = 0, []
        for c in tags:
            st = [summarize(r.metrics[metric] for r in groups[(c, a)]) for a in angles]
            interval_errorbar(ax, angles, st, scale, fmt="o-", color=COLOURS.get(c), capsize=3,
                              label=row_label(c))
            n = max([n, *(x["n"] for x in st)])
            means += [x["mean"] for x in st if x["mean"] > 0.0]
        log = bool(means) and max(means) > LOG_SPAN * min(means)
        if log:  # controllers decades apart: a linear axis would flatten all but one
            ax.set_yscale("log", nonpositive="clip")
        ax.set(xlabel="encounter angle [deg]",
               ylabel=f"RMSE [{unit}]" + (", log scale" if log else ""),
               title=f"Fig. {num}: {metric.replace('_', ' ')} (seed mean, 95 % interval, "
                     f"n = {n})")
        ax.title.set_fontsize(9)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)  # off the data
        _save(fig, out_dir / f"fig{num}_{metric}.png", files)


def _flap_figure(plt, result: CaseResult, variant: str, angle: float, head: str, path: Path,
                 files: list[Path]) -> None:
    """Both flaps over the run (left) and over a zoom window of ZOOM_SPAN s (right)."""
    s = result.series
    t0, t1 = zoom_window(result.case)
    fig, axes = plt.subplots(2, 2, figsize=(9, 4), sharex="col",
                             gridspec_kw={"width_ratios": [3, 1]})
    for row, side in enumerate(("fore", "aft")):
        for col in (0, 1):
            axes[row, col].plot(s["time"], s[f"actuator.flap_{side}"] / DEG, COLOURS[variant],
                                lw=0.6 if col == 0 else 0.9, marker="" if col == 0 else ".",
                                ms=2)
        axes[row, 0].set(ylabel=f"{side} flap [deg]")
        axes[row, 0].axvspan(t0, t1, color="0.85", lw=0)
        axes[row, 1].set_xlim(t0, t1)
        zoomed = s[f"actuator.flap_{side}"][(s["time"] >= t0) & (s["time"] <= t1)] / DEG
        if zoomed.size:
            pad = 0.1 * max(float(zoomed.max() - zoomed.min()), 1e-3)
            axes[row, 1].set_ylim(float(zoomed.min()) - pad, float(zoomed.max()) + pad)
    axes[-1, 0].set(xlabel="t [s]")
    axes[-1, 1].set(xlabel=f"t [s] (zoom, {ZOOM_SPAN:g} s, one dot per step)")
    axes[0, 0].set_title(f"{head}flap angles of {VARIANTS[variant][2]}, chi = {angle:g} deg")
    _save(fig, path, files)
