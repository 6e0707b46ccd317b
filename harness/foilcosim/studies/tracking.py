"""Tracking: paper Figs 15-16 and convergence times."""

from __future__ import annotations

import math
import time as _time
from pathlib import Path

from foilcosim.controller_fmu import controller_label
from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.figures import COLOURS, _plt, _save
from foilcosim.studies.parameters import (
    CONTROLLER_LABELS,
    HS,
    QUICK,
    TRACKING_AFTER,
    TRACKING_AMPLITUDE,
    TRACKING_ANGLE_DEG,
    TRACKING_BAND_FRACTION,
    TRACKING_BANDS,
    TRACKING_CONDITIONS,
    TRACKING_LEAD,
    TRACKING_STEP_TIMES,
)
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import (
    STATS,
    Table,
    _long_table,
    _write_series,
    stat_columns,
    summarize,
)


def _tracking_after(settings: StudySettings) -> float:
    if settings.stop is not None:
        return float(settings.stop)
    return QUICK["after"] if settings.quick else TRACKING_AFTER


def tracking_cases(settings: StudySettings) -> list[Case]:
    """The cells of :data:`TRACKING_CONDITIONS` x controllers x seeds (paper Figs 15-16).

    Each run starts TRACKING_LEAD s before the step (quick: at 0), the craft at rest on the
    reference. Conditions: 'waves' = the system as wired (the reference's derivatives fed
    forward); '*_setpoint' = the same step with the derivative connections removed (a
    set-point step without feed-forward, see :class:`Case`). In calm water the loop is
    time-invariant, so case 2 in calm water would repeat case 1: it is run in waves only.
    """
    after = _tracking_after(settings)
    if settings.quick:
        steps = {"case1": QUICK["step_time"]}
        lead = QUICK["step_time"]
    else:
        steps, lead = dict(TRACKING_STEP_TIMES), TRACKING_LEAD
    cases = []
    for name, ts in steps.items():
        for cond, hs, ff in TRACKING_CONDITIONS[name]:
            for ctrl in settings.compared():
                for i, seed in enumerate(settings.seeds):
                    cases.append(Case(
                        controller=ctrl, angle_deg=TRACKING_ANGLE_DEG, hs=hs, seed=seed,
                        stop=ts + after, step=settings.step, start=ts - lead, window_start=ts,
                        step_time=ts, feedforward=ff, keep_series=(i == 0),
                        scenario=settings.scenario, tag=f"{name}/{cond}"))
    return cases


def tracking_study(settings: StudySettings) -> StudyOutput:
    """Paper Figs 15-16 and convergence times (package docstring; bands 2 % and 5 %)."""
    wall0 = _time.perf_counter()
    cases = tracking_cases(settings)
    results = run_cases(cases, settings.fmu_dir, settings.jobs, settings.progress)
    out_dir = settings.study_dir("tracking")
    files: list[Path] = []
    metrics = (*TRACKING_BANDS, "reach_time", "peak_error", "track_rmse", "heave_rmse",
               "pitch_rmse", "flap_fore_max", "flap_aft_max", "sat_fore", "sat_aft")
    long = _long_table("Tracking, per run", results, ["case", "controller", "seed"], metrics)
    files.append(long.write_csv(out_dir / "metrics.csv"))
    conv = _convergence_table(results, len(settings.seeds))
    files.append(conv.write_csv(out_dir / "convergence.csv"))
    reps: dict[str, dict[str, CaseResult]] = {}
    for r in results:
        if r.case.keep_series and r.ok:
            reps.setdefault(r.case.tag, {})[controller_label(r.case.controller)] = r
    for tag, by in reps.items():
        any_r = next(iter(by.values()))
        series = {"time": any_r.series["time"], "z_ref": any_r.series["reference.z_ref"]}
        cols = {"z_ref": "z_ref"}
        for ctrl, r in by.items():
            series[f"z_{ctrl}"] = r.series["plant.z"]
            cols[f"z_{ctrl}"] = f"z_{ctrl}"
        files.append(_write_series(out_dir / f"series_{tag.replace('/', '_')}.csv", series,
                                   cols, any_r.case.step))
    band = TRACKING_BAND_FRACTION * 2 * TRACKING_AMPLITUDE
    _tracking_figures(reps, out_dir, files, band)
    return _finish("tracking", settings, results, {"convergence": conv}, files, wall0,
                   {"angle_deg_waves": TRACKING_ANGLE_DEG, "hs_m_waves": HS,
                    "band_m": band, "bands": dict(TRACKING_BANDS),
                    "after_s": _tracking_after(settings),
                    "lead_s": QUICK["step_time"] if settings.quick else TRACKING_LEAD,
                    "step_times_s": sorted({c.step_time for c in cases})})


def _convergence_table(results: list[CaseResult], n_seeds: int) -> Table:
    """Settling times at each band of :data:`TRACKING_BANDS`, per case, condition, controller."""
    from foilcosim.report import PAPER

    bands = ", ".join(f"{100 * f:g} % = {f * 2 * TRACKING_AMPLITUDE:g} m"
                      for f in TRACKING_BANDS.values())
    conv = Table(
        f"Tracking convergence: settling times [s] at bands of the 0.2 m step ({bands}), "
        f"reaching time at 5 % [s], peak error and RMSE after t_s + 5 s [m]: mean, 95 % "
        f"interval (low, high), std over {n_seeds} seed(s) (n: runs that settled); paper beside",
        ["case", "condition", "feedforward", "controller", "runs",
         *(f"{k}_{s}" for k in TRACKING_BANDS for s in ("n", *STATS, "min", "max")),
         *stat_columns(("reach", "peak_error", "track_rmse")), "paper_time"])
    groups: dict[tuple, list[CaseResult]] = {}
    for r in results:
        groups.setdefault((r.case.tag, controller_label(r.case.controller)), []).append(r)
    for (tag, ctrl), rs in groups.items():
        name, cond = tag.split("/")
        row = [name, cond, int(rs[0].case.feedforward), CONTROLLER_LABELS.get(ctrl, ctrl),
               sum(r.ok for r in rs)]
        for key in TRACKING_BANDS:
            st = summarize(r.metrics[key] for r in rs)
            row += [st[s] for s in ("n", *STATS, "min", "max")]
        for metric in ("reach_time", "peak_error", "track_rmse"):
            st = summarize(r.metrics[metric] for r in rs)
            row += [st[s] for s in STATS]
        row.append(PAPER["convergence"][name].get(ctrl, math.nan))  # LQR: not in the paper
        conv.rows.append(row)
    return conv


def _tracking_figures(reps, out_dir: Path, files: list[Path], band: float) -> None:
    plt = _plt()
    names = sorted({tag.split("/")[0] for tag in reps})
    for name in names:
        num = 15 if name == "case1" else 16
        conds = [c for c, _, _ in TRACKING_CONDITIONS[name] if f"{name}/{c}" in reps]
        fig, axes = plt.subplots(2, len(conds), figsize=(3.6 * len(conds) + 1, 5),
                                 sharex="col", squeeze=False)
        for j, cond in enumerate(conds):
            by = reps[f"{name}/{cond}"]
            ts = next(iter(by.values())).case.step_time
            s0 = next(iter(by.values())).series
            ax, ax_e = axes[0, j], axes[1, j]
            ax.plot(s0["time"], s0["reference.z_ref"], "k--", lw=1, label="z_ref")
            for ctrl, r in by.items():
                s = r.series
                ax.plot(s["time"], s["plant.z"], color=COLOURS.get(ctrl), lw=0.8,
                        label=CONTROLLER_LABELS.get(ctrl, ctrl))
                ax_e.plot(s["time"], 1e3 * (s["plant.z"] - s["reference.z_ref"]),
                          color=COLOURS.get(ctrl), lw=0.8)
            for fraction, style in zip(TRACKING_BANDS.values(), (":", "-."), strict=True):
                for sign in (-1, 1):
                    ax_e.axhline(sign * fraction * 2e3 * TRACKING_AMPLITUDE, color="grey",
                                 lw=0.6, ls=style)
            ax_e.set_ylim(-3e3 * band, 3e3 * band)
            ax.set_xlim(ts - 1.0, min(ts + 12.0, next(iter(by.values())).case.stop))
            ax.set(title=cond.replace("_", ", "))
            ax_e.set(xlabel="t [s]")
        axes[0, 0].set(ylabel="z [m] (down)")
        axes[1, 0].set(ylabel="z - z_ref [mm] (bands 5 % : and 2 % -.)")
        axes[0, 0].legend(loc="lower right", fontsize=7)
        fig.suptitle(f"Fig. {num}: tracking, {name} (first seed)")
        _save(fig, out_dir / f"fig{num}_tracking_{name}.png", files)
