"""Matplotlib helpers shared by the studies' figures."""

from __future__ import annotations

import math
from pathlib import Path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 100, "font.size": 9})
    return plt


def _save(fig, path: Path, files: list[Path]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    files.append(path)
    import matplotlib.pyplot as plt

    plt.close(fig)



# One colour per controller variant in every figure.
COLOURS = {
    "tsmc": "C0", "tsmc_first_order": "C9", "fotsmc": "C2", "afontsmc": "C3",
    "fotsmc_nocomp": "C1", "lqr": "C7",
}
ZOOM_SPAN = 0.5  # [s] of the flap zoom windows: 100 macro steps at 5 ms, chattering visible


def zoom_window(case) -> tuple[float, float]:
    """(t0, t1) of a flap zoom: ZOOM_SPAN s from 10 s into the metrics window (or its end)."""
    t0 = min(case.window_start + 10.0, case.stop - ZOOM_SPAN)
    return max(t0, case.start), max(t0, case.start) + ZOOM_SPAN


def interval_errorbar(ax, x, stats, scale: float = 1.0, **kw):
    """Seed means with error bars of their 95 % interval (``summarize`` dicts; no bar for n < 2).

    The Student-t interval is symmetric, but the bars are drawn from low and high so that they
    show exactly the tables' numbers.
    """
    mean = [st["mean"] * scale for st in stats]
    below = [0.0 if math.isnan(st["low"]) else (st["mean"] - st["low"]) * scale for st in stats]
    above = [0.0 if math.isnan(st["high"]) else (st["high"] - st["mean"]) * scale
             for st in stats]
    return ax.errorbar(x, mean, yerr=[below, above], **kw)


def limit_lines(ax, limit_deg: float) -> None:
    """Dashed grey lines at +-limit on a flap axis [deg]."""
    for sign in (-1.0, 1.0):
        ax.axhline(sign * limit_deg, color="0.4", lw=0.7, ls="--")
