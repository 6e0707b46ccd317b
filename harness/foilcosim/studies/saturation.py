"""Saturation-active tasks (beyond the paper): tight flap limits, a rate limit."""

from __future__ import annotations

import math
import time as _time
from pathlib import Path
from typing import Any

from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.comparison import SUMMARY_METRICS
from foilcosim.studies.figures import COLOURS, _plt, _save, limit_lines
from foilcosim.studies.parameters import (
    DEG,
    QUICK,
    SATURATION_ANGLE_DEG,
    SATURATION_LIMIT_DEG,
    SATURATION_RATE_DEG,
    SATURATION_TASKS,
    SATURATION_VARIANTS,
    STOP,
    TRACKING_LEAD,
    TRACKING_STEP_TIMES,
    VARIANTS,
)
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import (
    Table,
    _long_table,
    _summary_table,
    _write_series,
    interval_row,
    stat_columns,
    summarize,
)
from foilcosim.studies.tracking import _tracking_after


def saturation_cases(settings: StudySettings) -> list[Case]:
    """Flap limit and rate limit with a tracking step in waves (docs/model.md section 4).

    Tasks (:data:`SATURATION_TASKS`) x :data:`SATURATION_VARIANTS` (the three controllers and
    AFONTSMC without its compensator, i.e. FOTSMC's variant 1) x seeds, in the settings' scenario
    (the tight limits are overrides on top of it). A step task runs like a tracking case
    (``settings.stop`` = time after the step, default TRACKING_AFTER).
    """
    lim, rate = SATURATION_LIMIT_DEG * DEG, SATURATION_RATE_DEG * DEG
    act = {"actuator.limit_fore": lim, "actuator.limit_aft": lim, "actuator.rate_limit": rate}
    variants = [(v, *VARIANTS[v][:2]) for v in SATURATION_VARIANTS]
    cases = []
    for task, (hs, with_step) in SATURATION_TASKS.items():
        if with_step:
            ts = QUICK["step_time"] if settings.quick else TRACKING_STEP_TIMES["case1"]
            lead = QUICK["step_time"] if settings.quick else TRACKING_LEAD
            timing = dict(start=ts - lead, stop=ts + _tracking_after(settings), window_start=ts,
                          step_time=ts)
        else:  # regulation: the study's --stop is the time after the step, so a fixed length
            stop = QUICK["stop"] if settings.quick else STOP
            timing = dict(stop=stop, window_start=min(settings.window_start, stop / 2))
        for name, ctrl, extra in variants:
            for i, seed in enumerate(settings.seeds):
                cases.append(Case(
                    controller=ctrl, angle_deg=SATURATION_ANGLE_DEG, hs=hs, seed=seed,
                    step=settings.step, overrides={**act, **extra}, keep_series=(i == 0),
                    scenario=settings.scenario, tag=f"{task}/{name}", **timing))
    return cases


SATURATION_COLUMNS = (
    "heave_rmse", "heave_mean_abs", "pitch_rmse", "pitch_mean_abs", "flap_fore_rate_rms",
    "flap_aft_rate_rms", "sat_fore", "sat_aft", "settle_time", "peak_error",
)


def saturation_study(settings: StudySettings) -> StudyOutput:
    """Saturation-active scenarios (docs/model.md section 4): same metrics + fraction saturated."""
    wall0 = _time.perf_counter()
    cases = saturation_cases(settings)
    results = run_cases(cases, settings.fmu_dir, settings.jobs, settings.progress)
    out_dir = settings.study_dir("saturation")
    files: list[Path] = []
    metrics = (*SUMMARY_METRICS, "settle_time", "reach_time", "peak_error", "track_rmse")
    long = _long_table("Saturation tasks, per run", results, ["case", "controller", "seed"],
                       metrics)
    groups: dict[tuple, list[CaseResult]] = {}
    for r in results:
        groups.setdefault(tuple(r.case.tag.split("/")), []).append(r)
    summary = _summary_table("Saturation tasks, over seeds", groups, ["task", "variant"],
                             metrics)
    table = Table(
        f"Saturation tasks: flap limit +-{SATURATION_LIMIT_DEG:g} deg, rate limit "
        f"{SATURATION_RATE_DEG:g} deg/s, chi {SATURATION_ANGLE_DEG:g} deg; " + "; ".join(
            f"'{k}': Hs {hs:g} m, " + ("case-1 tanh step, metrics from t_s" if step else
                                       f"regulation, t >= {settings.run_window():g} s")
            for k, (hs, step) in SATURATION_TASKS.items())
        + f"; mean, 95 % interval (low, high) and std over {len(settings.seeds)} seed(s)",
        ["task", "variant", "n", "settled", *stat_columns(SATURATION_COLUMNS)])
    for (task, tag), rs in groups.items():
        row: list[Any] = [task, VARIANTS[tag][2],
                          summarize(r.metrics["heave_rmse"] for r in rs)["n"],
                          summarize(r.metrics.get("settle_time", math.nan) for r in rs)["n"]]
        row += interval_row(rs, SATURATION_COLUMNS)
        table.rows.append(row)
    files += [long.write_csv(out_dir / "metrics.csv"), summary.write_csv(out_dir / "summary.csv"),
              table.write_csv(out_dir / "saturation.csv")]
    reps = {r.case.tag: r for r in results if r.case.keep_series and r.ok}
    series_cols = {"z_ref": "reference.z_ref", "z": "plant.z", "theta": "plant.theta",
                   "flap_fore": "actuator.flap_fore", "flap_aft": "actuator.flap_aft",
                   "cmd_fore": "controller.cmd_fore", "cmd_aft": "controller.cmd_aft"}
    for tag, r in reps.items():
        files.append(_write_series(
            out_dir / f"series_{tag.replace('/', '_')}_seed{r.case.seed}.csv", r.series,
            series_cols, r.case.step))
    _saturation_figures(reps, out_dir, files)
    return _finish("saturation", settings, results, {"saturation": table}, files, wall0, {
        "limit_deg": SATURATION_LIMIT_DEG, "rate_limit_deg_s": SATURATION_RATE_DEG,
        "tasks": {k: {"hs_m": v[0], "tanh_step": v[1]} for k, v in SATURATION_TASKS.items()},
        "angle_deg": SATURATION_ANGLE_DEG, "after_s": _tracking_after(settings),
        "lead_s": QUICK["step_time"] if settings.quick else TRACKING_LEAD,
        "variants": {v: VARIANTS[v][2] for v in SATURATION_VARIANTS}})


def _saturation_figures(reps, out_dir: Path, files: list[Path]) -> None:
    plt = _plt()
    for task in SATURATION_TASKS:
        mine = {tag.split("/")[1]: r for tag, r in reps.items() if tag.split("/")[0] == task}
        if not mine:
            continue
        fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
        for variant, r in mine.items():
            s, colour = r.series, COLOURS[variant]
            e = s["plant.z"] - s["reference.z_ref"]
            axes[0].plot(s["time"], e * 1e3, colour, lw=0.7, label=VARIANTS[variant][2])
            axes[1].plot(s["time"], s["plant.theta"] / DEG, colour, lw=0.7)
            axes[2].plot(s["time"], s["actuator.flap_fore"] / DEG, colour, lw=0.7)
            axes[3].plot(s["time"], s["actuator.flap_aft"] / DEG, colour, lw=0.7)
        for ax in axes[2:]:
            limit_lines(ax, SATURATION_LIMIT_DEG)
        axes[0].set(ylabel="z - z_ref [mm]", title=f"Saturation task '{task}': flap limit "
                    f"+-{SATURATION_LIMIT_DEG:g} deg (dashed), rate limit "
                    f"{SATURATION_RATE_DEG:g} deg/s (first seed)")
        axes[1].set(ylabel="theta [deg]")
        axes[2].set(ylabel="fore flap [deg]")
        axes[3].set(ylabel="aft flap [deg]", xlabel="t [s]")
        axes[0].legend(loc="upper right", fontsize=7)
        _save(fig, out_dir / f"saturation_{task}.png", files)
