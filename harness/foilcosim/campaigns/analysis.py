"""What the campaign figures and summaries show, computed from the cases table (no plotting).

- :func:`interval`: mean, std and the 95 % Student-t interval of the finite values,
  mean -+ t_{0.975, n-1} s / sqrt(n) (as the summary table, :mod:`.table`).
- :func:`ladder`: the ablation ladder, per (scenario, variant) and metric, pooled over every
  other axis (angles and seeds): a lost run has no RMSE, so it is counted (``n_lost`` of ``n``)
  and left out of the mean.
- :func:`grid`: the robustness map, per (variant, rate_limit, noise_scale, delay) cell, the
  mean over seeds of one metric and the losses.
- :func:`breaks`: where each controller stops working. A cell fails when any of its seeds lost
  control or its mean heave RMSE exceeds :data:`BREAK_HEAVE_RMSE` (0.076 m, the largest heave
  RMSE in the paper's Table 3: TSMC at 60 deg; fixed before any result was read,
  docs/decisions.md "Robustness map"). Per controller and rate limit: the first noise scale
  (at zero delay) and the first delay (at zero noise) of a failing cell, and the working cells.

- :func:`front_end` / :func:`map_front_end`: what the observer and the controllers see (exact
  states, raw sensor samples, or the StateEstimator's estimates), named in the ladder's rows and
  the maps' titles so that no result is read without its loop.

Rows are the dicts of ``cases.parquet`` (:func:`foilcosim.campaigns.table.read_rows`); axis
values keep the order of their first appearance (the spec's order).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from foilcosim.report.paper import PAPER

__all__ = ["BREAK_HEAVE_RMSE", "CONFIDENCE", "breaks", "fails", "front_end", "grid", "interval",
           "ladder", "map_front_end", "ordered"]

CONFIDENCE = 0.95
BREAK_HEAVE_RMSE = max(v for row in PAPER["table3"]["rows"].values() for v in row.values())
"""[m] heave RMSE above which a robustness cell 'stops working': the paper's worst (Table 3)."""


def front_end(scenario: str) -> str:
    """What the observer and controllers see in `scenario` (its settings in
    :data:`foilcosim.scenarios.SCENARIOS`); '' for a name that is not a scenario."""
    from foilcosim.scenarios import SCENARIOS

    if scenario not in SCENARIOS:
        return ""
    settings = SCENARIOS[scenario].settings
    estimator = settings.get("estimator", {})
    if "enabled" in estimator and estimator["enabled"].value:
        acc = "use_acc_z" in estimator and estimator["use_acc_z"].value
        return "sensor + estimator" + (" + accelerometer" if acc else "")
    return "raw sensor samples" if settings.get("sensor") else "exact states"


def map_front_end(spec, rows: Sequence[Mapping[str, Any]]) -> str:
    """The front end of a robustness map (its noise and delay axes act on the sensor): the
    matched StateEstimator (``[fixed] estimator = "matched"``), the scenario's estimator, or
    none (unfiltered)."""
    if spec is not None and spec.estimator == "matched":
        return "StateEstimator matched to the sensor"
    ends = {front_end(s) for s in ordered(rows, "scenario")} if rows else set()
    if ends and all(e in ("exact states", "raw sensor samples") for e in ends):
        return "none (unfiltered), raw sensor samples to the observer and controllers"
    return "the scenario's front end (" + ", ".join(sorted(e for e in ends if e)) + ")"


def interval(values: Iterable[float]) -> dict[str, float]:
    """n, mean, std (ddof 1) and the 95 % t half-width of the finite values (NaN if n < 2)."""
    from scipy import stats

    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = int(v.size)
    mean = float(np.mean(v)) if n else math.nan
    std = float(np.std(v, ddof=1)) if n > 1 else math.nan
    half = (float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * std / math.sqrt(n)
            if n > 1 else math.nan)
    return {"n": n, "mean": mean, "std": std, "half": half}


def ordered(rows: Sequence[Mapping[str, Any]], axis: str) -> list:
    """The values of `axis` in the order they first appear (the spec's order)."""
    return list(dict.fromkeys(r[axis] for r in rows))


def _lost(rows: Sequence[Mapping[str, Any]]) -> int:
    return sum(r["status"] == "lost_control" for r in rows)


def ladder(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str]) -> dict[tuple, dict]:
    """(scenario, variant) -> {'n', 'n_lost', 'n_error', metric: interval} over angles+seeds."""
    groups: dict[tuple, list] = {}
    for r in rows:
        groups.setdefault((r.get("scenario", ""), r["variant"]), []).append(r)
    out = {}
    for key, rs in groups.items():
        entry: dict[str, Any] = {"n": len(rs), "n_lost": _lost(rs),
                                 "n_error": sum(r["status"] == "error" for r in rs)}
        for m in metrics:
            entry[m] = interval(r[m] for r in rs if m in r)
        out[key] = entry
    return out


def grid(rows: Sequence[Mapping[str, Any]], metric: str) -> dict[tuple, dict]:
    """(variant, rate_limit, noise_scale, delay) -> {'mean', 'n', 'n_lost', 'n_values'}."""
    cells: dict[tuple, list] = {}
    for r in rows:
        key = (r["variant"], r.get("rate_limit", 0.0), r["noise_scale"], r["delay"])
        cells.setdefault(key, []).append(r)
    out = {}
    for key, rs in cells.items():
        stats = interval(r[metric] for r in rs)
        out[key] = {"mean": stats["mean"], "n": len(rs), "n_lost": _lost(rs),
                    "n_values": stats["n"]}
    return out


def fails(cell: Mapping[str, Any], threshold: float = BREAK_HEAVE_RMSE) -> bool:
    """A heave-RMSE cell of :func:`grid` stops working: a lost seed or mean > threshold (a cell
    of tool errors only has no mean and is not judged)."""
    return cell["n_lost"] > 0 or (math.isfinite(cell["mean"]) and cell["mean"] > threshold)


def breaks(rows: Sequence[Mapping[str, Any]],
           threshold: float = BREAK_HEAVE_RMSE) -> list[dict[str, Any]]:
    """Per controller and rate limit: first failing noise (delay 0), delay (noise 0), counts.

    ``first_noise`` / ``first_delay`` are None when no cell on that line fails; the lines start
    at the smallest delay / noise of the map (0 in the example spec).
    """
    cells = grid(rows, "heave_rmse")
    noises = sorted(ordered(rows, "noise_scale"))
    delays = sorted(ordered(rows, "delay"))
    rates = ordered(rows, "rate_limit") if rows and "rate_limit" in rows[0] else [0.0]
    out = []
    for v in ordered(rows, "variant"):
        for rl in rates:
            mine = {k: c for k, c in cells.items() if k[0] == v and k[1] == rl}
            first_noise = next((x for x in noises if (v, rl, x, delays[0]) in mine
                                and fails(mine[(v, rl, x, delays[0])], threshold)), None)
            first_delay = next((d for d in delays if (v, rl, noises[0], d) in mine
                                and fails(mine[(v, rl, noises[0], d)], threshold)), None)
            out.append({
                "variant": v, "rate_limit": rl, "first_noise": first_noise,
                "first_delay": first_delay,
                "working": sum(not fails(c, threshold) for c in mine.values()),
                "cells": len(mine), "lost_cells": sum(c["n_lost"] > 0 for c in mine.values()),
            })
    return out
