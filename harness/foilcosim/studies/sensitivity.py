"""Pitch-disturbance sensitivity (beyond the paper, a sensitivity and never a default).

Our wave pitch moment is about 25 times smaller than the paper's (the fore and aft foils' wave
lift nearly balances about the CG; docs/decisions.md), so pitch errors come out far below the
paper's Table 5. This study scales the wave moment dM alone by ``plant.moment_scale`` in
:data:`MOMENT_SCALES` (heave forcing unchanged) and runs the three controllers at
:data:`SENSITIVITY_ANGLE_DEG`, Hs 1.5 m, regulation: how the pitch results move toward the
paper's magnitudes, and whether the controllers' ordering changes with the moment's size.
"""

from __future__ import annotations

import math
import time as _time
from pathlib import Path

from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.figures import COLOURS, _plt, _save, interval_errorbar
from foilcosim.studies.parameters import (
    CONTROLLER_ORDER,
    HS,
    MOMENT_SCALES,
    SENSITIVITY_ANGLE_DEG,
    VARIANTS,
)
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import Table, _long_table, interval_row, stat_columns, summarize

SCALE_PARAMETER = "plant.moment_scale"
METRICS = ("heave_rmse", "pitch_rmse", "pitch_mean_abs", "obs_moment_rmse",
           "flap_fore_rate_rms", "flap_aft_rate_rms", "flap_fore_max", "flap_aft_max")


def sensitivity_cases(settings: StudySettings) -> list[Case]:
    """The controllers (:data:`CONTROLLER_ORDER`, with the LQR baseline) x :data:`MOMENT_SCALES` x
    seeds at one angle."""
    return [
        Case(controller=ctrl, angle_deg=SENSITIVITY_ANGLE_DEG, hs=HS, seed=seed,
             stop=settings.run_stop(), step=settings.step, window_start=settings.run_window(),
             overrides={SCALE_PARAMETER: scale}, keep_series=False, scenario=settings.scenario,
             tag=f"{scale:g}")
        for scale in MOMENT_SCALES for ctrl in CONTROLLER_ORDER for seed in settings.seeds
    ]


def sensitivity_study(settings: StudySettings) -> StudyOutput:
    """Pitch RMSE and flap effort vs the wave-moment scale (module docstring)."""
    from foilcosim.report import PAPER

    wall0 = _time.perf_counter()
    results = run_cases(sensitivity_cases(settings), settings.fmu_dir, settings.jobs,
                        settings.progress)
    out_dir = settings.study_dir("sensitivity")
    long = _long_table("Pitch-disturbance sensitivity, per run", results,
                       ["case", "controller", "seed"], METRICS)
    groups: dict[tuple, list[CaseResult]] = {}
    for r in results:
        groups.setdefault((float(r.case.tag), r.case.controller), []).append(r)
    table = Table(
        f"Pitch-disturbance sensitivity (a sensitivity, not a default): wave moment x "
        f"moment_scale, chi {SENSITIVITY_ANGLE_DEG:g} deg, Hs {HS:g} m; mean, 95 % interval "
        f"(low, high) and std over {len(settings.seeds)} seed(s); paper's Table 5 at this "
        "angle beside",
        ["moment_scale", "controller", "n", *stat_columns(METRICS), "paper_pitch_rmse"])
    angle = int(SENSITIVITY_ANGLE_DEG)
    for (scale, ctrl), rs in groups.items():
        row = [scale, VARIANTS[ctrl][2], sum(r.ok for r in rs)]
        row += interval_row(rs, METRICS)
        row.append(PAPER["table5"]["rows"].get(ctrl, {}).get(angle, math.nan))
        table.rows.append(row)
    files: list[Path] = [long.write_csv(out_dir / "metrics.csv"),
                         table.write_csv(out_dir / "sensitivity.csv")]
    _sensitivity_figure(groups, out_dir, files, PAPER["table5"]["rows"], angle)
    return _finish("sensitivity", settings, results, {"sensitivity": table}, files, wall0,
                   {"angle_deg": SENSITIVITY_ANGLE_DEG, "hs_m": HS,
                    "moment_scales": list(MOMENT_SCALES), "parameter": SCALE_PARAMETER,
                    "stop_s": settings.run_stop()})


def _sensitivity_figure(groups, out_dir: Path, files: list[Path], paper_rows, angle) -> None:
    if not any(r.ok for rs in groups.values() for r in rs):
        return  # nothing to plot: every run failed (listed in run_info.json)
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ctrl in CONTROLLER_ORDER:
        scales = [s for s in MOMENT_SCALES if (s, ctrl) in groups]
        for ax, metric in zip(axes, ("pitch_rmse", "flap_aft_rate_rms"), strict=True):
            st = [summarize(r.metrics[metric] for r in groups[(s, ctrl)]) for s in scales]
            interval_errorbar(ax, scales, st, fmt="o-", color=COLOURS[ctrl], capsize=3,
                              label=VARIANTS[ctrl][2])
        if ctrl in paper_rows:  # the LQR baseline is not in the paper
            axes[0].axhline(paper_rows[ctrl].get(angle, math.nan), color=COLOURS[ctrl], lw=0.8,
                            ls="--")
    axes[0].set(xscale="log", yscale="log", xlabel="wave moment scale",
                ylabel="pitch RMSE [deg]",
                title=f"pitch RMSE, chi = {angle} deg (seed mean, 95 % interval; "
                      "dashed: paper Table 5)")
    axes[1].set(xscale="log", xlabel="wave moment scale", ylabel="RMS aft flap rate [deg/s]",
                title="aft flap effort (seed mean, 95 % interval)")
    axes[0].legend(fontsize=7)
    _save(fig, out_dir / "sensitivity_pitch.png", files)
