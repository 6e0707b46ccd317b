"""Figures of the known campaign kinds (``[campaign] figures = [...]`` in the spec).

- ``ablation`` -> ``ablation_ladder.png``: one row of panels per scenario (labelled with its
  front end, :func:`.analysis.front_end`), one panel per metric
  (heave RMSE [mm], pitch RMSE [deg], RMS aft and fore flap rate [deg/s]); per variant (the full
  AFONTSMC first, then each removal) the mean over angles and seeds with its 95 % t interval
  (:func:`.analysis.ladder`), a dashed line at the full controller's mean, a log axis where the
  values span more than a decade. Runs that lost control have no RMSE: "k/n lost" is written at
  the right of the row (red), and a row whose runs were all lost gets a red cross at the right
  edge, so no loss is hidden.
- ``robustness`` -> ``robustness_<metric>.png`` for heave RMSE, pitch RMSE and the RMS fore and
  aft flap rates (the title names the front end, :func:`.analysis.map_front_end`): one row of
  heatmaps per controller, one column per servo rate limit; in each
  panel sensor noise scale (x) by measurement delay (y), the mean over seeds, one logarithmic
  colour scale shared by all panels of the figure. Cells where a seed lost control are hatched
  and say "k/n lost"; on the heave map, cells that stop working (:func:`.analysis.fails`: mean
  heave RMSE > 0.076 m, the paper's worst, Table 3) are outlined in black.

:func:`write_figures` draws the kinds a spec names from the rows of its cases table; colours
and matplotlib settings as the studies' figures (:mod:`foilcosim.studies.figures`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from foilcosim.campaigns.analysis import (
    BREAK_HEAVE_RMSE,
    fails,
    front_end,
    grid,
    ladder,
    map_front_end,
    ordered,
)
from foilcosim.studies.figures import COLOURS, _plt

__all__ = ["LADDER_METRICS", "MAP_METRICS", "write_figures"]

# metric, label, scale from the table's unit to the figure's
LADDER_METRICS = (("heave_rmse", "heave RMSE [mm]", 1e3), ("pitch_rmse", "pitch RMSE [deg]", 1.0),
                  ("flap_aft_rate_rms", "RMS aft flap rate [deg/s]", 1.0),
                  ("flap_fore_rate_rms", "RMS fore flap rate [deg/s]", 1.0))
MAP_METRICS = LADDER_METRICS
_LOST = "#e7298a"  # lost control: magenta, apart from every controller colour
_DECADE = 10.0  # values spanning more than this ratio get a log axis


def _save(fig, path: Path, files: list[Path]) -> None:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, metadata={"Software": None})
    files.append(path)
    plt.close(fig)


def _log_ticks(axis) -> None:
    """Label a log axis at 1, 2, 5 x 10^k in plain numbers (no crowded minor labels)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _wrap(text: str, fig) -> str:
    """`text` in lines that fit the figure's width at 9 pt (about 13 characters per inch)."""
    import textwrap

    return textwrap.fill(text, width=int(fig.get_figwidth() * 13))


def _label(spec, variant: str) -> str:
    entry = spec.variants.get(variant) if spec is not None else None
    return entry[2] if entry else variant


# ---------------------------------------------------------------------------------------------
def ablation_figure(rows: Sequence[Mapping[str, Any]], path: Path, spec=None,
                    files: list[Path] | None = None) -> Path:
    """The ablation ladder (module docstring); returns the PNG path."""
    from matplotlib.ticker import MaxNLocator

    plt = _plt()
    files = [] if files is None else files
    metrics = [m for m in LADDER_METRICS if rows and m[0] in rows[0]]
    stats = ladder(rows, [m for m, _, _ in metrics])
    scenarios = ordered(rows, "scenario") if rows and "scenario" in rows[0] else [""]
    variants = ordered(rows, "variant")
    base = variants[0]
    fig, axes = plt.subplots(len(scenarios), len(metrics), squeeze=False, sharey=True,
                             figsize=(3.1 * len(metrics) + 1.6, 0.42 * len(variants) * len(
                                 scenarios) + 0.9 * len(scenarios)), layout="constrained")
    y = np.arange(len(variants))[::-1]
    for i, sc in enumerate(scenarios):
        for j, (m, label, scale) in enumerate(metrics):
            ax = axes[i, j]
            got = [stats.get((sc, v)) for v in variants]
            means = np.array([g[m]["mean"] * scale if g else math.nan for g in got])
            halves = np.array([g[m]["half"] * scale if g else math.nan for g in got])
            finite = means[np.isfinite(means)]
            span = np.concatenate([finite, (means + np.nan_to_num(halves))[np.isfinite(means)]])
            span = span[span > 0]
            log = span.size > 1 and span.max() / span.min() > _DECADE
            if log:
                ax.set_xscale("log")
                _log_ticks(ax.xaxis)
            else:  # few labels: narrow ranges print long numbers
                ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
            lo = np.where(np.isfinite(halves), halves, 0.0)
            if log:  # a lower bound <= 0 cannot be drawn on a log axis: stop at mean / 10
                lo = np.minimum(lo, 0.9 * means)
            hi = np.where(np.isfinite(halves), halves, 0.0)
            for k, v in enumerate(variants):
                if not math.isfinite(means[k]):
                    continue
                colour = COLOURS["afontsmc"] if v == base else "0.3"
                ax.errorbar(means[k], y[k], xerr=[[lo[k]], [hi[k]]], fmt="o", ms=4,
                            color=colour, ecolor=colour, capsize=2.5, lw=1)
            if math.isfinite(means[0]):
                ax.axvline(means[0], color=COLOURS["afontsmc"], lw=0.8, ls="--")
            for k, g in enumerate(got):
                if g and g["n_lost"]:
                    ax.text(1.0, y[k], f" {g['n_lost']}/{g['n']} lost", color=_LOST,
                            fontsize=7, va="center", ha="left",
                            transform=ax.get_yaxis_transform(), clip_on=False)
                    if not math.isfinite(means[k]):
                        ax.plot([0.97], [y[k]], marker="x", ms=7, color=_LOST,
                                transform=ax.get_yaxis_transform(), clip_on=False)
            ax.grid(True, axis="x", which="major", lw=0.3, alpha=0.6)
            ax.margins(x=0.08)
            ax.set_ylim(-0.6, len(variants) - 0.4)
            if i == len(scenarios) - 1:
                ax.set_xlabel(label)
            if i == 0:
                ax.set_title(label.split(" [")[0], fontsize=9)
        axes[i, 0].set_yticks(y, [_label(spec, v) for v in variants])
        loop = front_end(sc)
        axes[i, 0].set_ylabel((f"'{sc}'" + (f"\n({loop})" if loop else "")) if sc else "")
    n_runs = max((g["n"] for g in stats.values()), default=0)
    fig.suptitle(_wrap("Ablation ladder: mean and 95 % t interval over encounter angles and "
                       f"seeds ({n_runs} runs per row; runs that lost control have no value "
                       "and are counted at the right); dashed: the full controller", fig),
                 fontsize=9)
    _save(fig, path, files)
    return path


# ---------------------------------------------------------------------------------------------
def _fmt_cell(x: float) -> str:
    if not math.isfinite(x):
        return ""
    return f"{x:.2g}" if abs(x) < 10 else f"{x:.0f}"


def robustness_figure(rows: Sequence[Mapping[str, Any]], metric: str, label: str, scale: float,
                      path: Path, spec=None, files: list[Path] | None = None) -> Path:
    """One robustness heatmap figure of `metric` (module docstring); returns the PNG path."""
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    plt = _plt()
    files = [] if files is None else files
    cells = grid(rows, metric)
    heave = grid(rows, "heave_rmse") if metric != "heave_rmse" else cells
    variants = ordered(rows, "variant")
    rates = ordered(rows, "rate_limit") if rows and "rate_limit" in rows[0] else [0.0]
    noises, delays = sorted(ordered(rows, "noise_scale")), sorted(ordered(rows, "delay"))
    values = np.array([c["mean"] * scale for c in cells.values()])
    positive = values[np.isfinite(values) & (values > 0)]
    vmin, vmax = (positive.min(), positive.max()) if positive.size else (1e-3, 1.0)
    if vmax <= vmin:
        vmin, vmax = vmin / 2, vmax * 2
    norm = LogNorm(vmin=vmin, vmax=vmax)
    fig, axes = plt.subplots(len(variants), len(rates), squeeze=False, sharex=True, sharey=True,
                             figsize=(2.6 * len(rates) + 1.4, 2.2 * len(variants) + 0.8),
                             layout="constrained")
    image = None
    for i, v in enumerate(variants):
        for j, rl in enumerate(rates):
            ax = axes[i, j]
            z = np.full((len(delays), len(noises)), np.nan)
            for a, d in enumerate(delays):
                for b, x in enumerate(noises):
                    c = cells.get((v, rl, x, d))
                    if c is not None and math.isfinite(c["mean"]) and c["mean"] > 0:
                        z[a, b] = c["mean"] * scale
            image = ax.imshow(z, origin="lower", cmap="viridis", norm=norm, aspect="auto")
            for a, d in enumerate(delays):
                for b, x in enumerate(noises):
                    c = cells.get((v, rl, x, d))
                    if c is None:  # not in the table (yet): say so, not a blank
                        ax.text(b, a, "not run", ha="center", va="center", fontsize=6.5,
                                color="0.5")
                        continue
                    if c["n_lost"]:
                        ax.add_patch(Rectangle((b - 0.5, a - 0.5), 1, 1, fill=False,
                                               hatch="///", edgecolor=_LOST, lw=0))
                        text = f"{c['n_lost']}/{c['n']}\nlost"
                    else:
                        text = _fmt_cell(c["mean"] * scale)
                    h = heave.get((v, rl, x, d))
                    if h is not None and fails(h):
                        ax.add_patch(Rectangle((b - 0.47, a - 0.47), 0.94, 0.94, fill=False,
                                               edgecolor="black", lw=1.8))
                    shade = z[a, b]
                    dark = math.isfinite(shade) and norm(shade) < 0.55
                    box = dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85)
                    ax.text(b, a, text, ha="center", va="center", fontsize=6.5,
                            color="black" if c["n_lost"] or not dark else "white",
                            bbox=box if c["n_lost"] else None)
            ax.set_xticks(range(len(noises)), [f"{x:g}" for x in noises])
            ax.set_yticks(range(len(delays)), [f"{d * 1e3:g}" for d in delays])
            if i == 0:
                ax.set_title(f"rate limit {rl:g} deg/s" if rl else "no rate limit", fontsize=9)
            if i == len(variants) - 1:
                ax.set_xlabel("sensor noise scale")
            if j == 0:
                ax.set_ylabel(f"{_label(spec, v)}\ndelay [ms]")
    bar = fig.colorbar(image, ax=axes, shrink=0.8, label=f"{label}, mean over seeds (log)")
    _log_ticks(bar.ax.yaxis)
    title = (f"Robustness map [front end: {map_front_end(spec, rows)}] - {label}, mean over seeds. "
             "Hatched: a seed lost control; "
             f"outlined: stops working (a seed lost, or mean heave RMSE > "
             f"{BREAK_HEAVE_RMSE * 1e3:g} mm, the paper's worst, Table 3)")
    fig.suptitle(_wrap(title, fig), fontsize=9)
    _save(fig, path, files)
    return path


def write_figures(spec, rows: Sequence[Mapping[str, Any]], out: str | Path) -> list[Path]:
    """Draw the figures of the kinds `spec.figures` names into `out`; the PNGs written."""
    out, files = Path(out), []
    rows = list(rows)
    if not rows:
        return files
    for kind in spec.figures:
        if kind == "ablation":
            ablation_figure(rows, out / "ablation_ladder.png", spec, files)
        elif kind == "robustness":
            for m, label, scale in MAP_METRICS:
                if m in rows[0]:
                    robustness_figure(rows, m, label, scale, out / f"robustness_{m}.png", spec,
                                      files)
    return files
