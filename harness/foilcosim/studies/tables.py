"""Result tables (CSV, text) and seed summaries."""

from __future__ import annotations

import csv
import math
import os
import statistics as pystats
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from foilcosim.controller_fmu import controller_label
from foilcosim.statistics import mean_interval
from foilcosim.studies.cases import CaseResult
from foilcosim.studies.parameters import SERIES_INTERVAL


def _fmt(value: Any) -> str:
    if isinstance(value, float | np.floating):
        return "nan" if math.isnan(value) else f"{float(value):.6g}"
    return str(value)


@dataclass
class Table:
    """A small table: a title, column names and rows (written as CSV, text or markdown)."""

    title: str
    columns: list[str]
    rows: list[list[Any]] = field(default_factory=list)

    def write_csv(self, path: str | os.PathLike) -> Path:
        """Write the table (header + rows, floats with 6 significant digits)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", encoding="utf-8", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(self.columns)
            for row in self.rows:
                writer.writerow([_fmt(v) for v in row])
        return path

    def to_text(self, width: int = 100) -> str:
        """Plain-text rendering with aligned columns, at most `width` characters a line.

        A table wider than `width` is printed in column blocks, each repeating the first
        column (the row key).
        """
        cells = [self.columns] + [[_fmt(v) for v in row] for row in self.rows]
        widths = [max(len(r[i]) for r in cells) for i in range(len(self.columns))]
        blocks, block = [], [0]
        for i in range(1, len(widths)):
            if sum(widths[j] + 2 for j in block) + widths[i] > width and len(block) > 1:
                blocks.append(block)
                block = [0]
            block.append(i)
        blocks.append(block)
        lines = textwrap.wrap(self.title, width) or [""]
        for n, cols in enumerate(blocks):
            if n:
                lines.append("")
            for k, r in enumerate(cells):
                lines.append("  ".join(r[i].rjust(widths[i]) for i in cols))
                if k == 0:
                    lines.append("  ".join("-" * widths[i] for i in cols))
        return "\n".join(lines)


STATS = ("mean", "low", "high", "std")
"""Columns of a metric in the study tables: the seed mean, its 95 % interval and the std."""


def stat_columns(metrics: Iterable[str]) -> list[str]:
    """``<metric>_mean``, ``_low``, ``_high``, ``_std`` for each metric in turn."""
    return [f"{m}_{s}" for m in metrics for s in STATS]


def interval_row(results, metrics) -> list[float]:
    """[mean, low, high, std] over the results (:func:`summarize`) of each metric in turn."""
    row: list[float] = []
    for m in metrics:
        st = summarize(r.metrics.get(m, math.nan) for r in results)
        row += [st[s] for s in STATS]
    return row


def summarize(values: Iterable[float]) -> dict[str, float]:
    """n (finite values), mean, 95 % interval of the mean, sample std, min, max.

    The interval is the Student-t one of :func:`foilcosim.statistics.mean_interval`
    (mean +- t_{0.975, n-1} s / sqrt(n)); std is s (ddof 1). low, high and std are NaN for
    n < 2, everything but n is NaN for n = 0.
    """
    x = [float(v) for v in values if v is not None and math.isfinite(v)]
    iv = mean_interval(x)
    return {
        "n": iv.n, "mean": iv.mean, "low": iv.low, "high": iv.high,
        "std": pystats.stdev(x) if len(x) > 1 else math.nan,
        "min": min(x) if x else math.nan, "max": max(x) if x else math.nan,
    }


def seed_summary(results: Iterable[CaseResult], metric: str) -> dict[str, float]:
    """:func:`summarize` over seeds of each seed's mean over its results (e.g. over angles).

    The seed is the random factor (waves, perturbation, noise); the cells pooled (angles) are
    fixed conditions, so the interval of a mean over seeds and angles is taken over the seeds'
    angle means. A seed with a non-finite value in any of its results is left out.
    """
    by: dict[int, list[float]] = {}
    for r in results:
        by.setdefault(r.case.seed, []).append(r.metrics.get(metric, math.nan))
    return summarize(math.fsum(v) / len(v) for v in by.values())


def _write_series(path: Path, series: Mapping[str, np.ndarray], columns: Mapping[str, str],
                  step: float) -> Path:
    """CSV of selected series decimated to SERIES_INTERVAL: columns = {header: series key}."""
    every = max(1, round(SERIES_INTERVAL / step))
    keys = [k for k in columns.values() if k in series]
    heads = [h for h, k in columns.items() if k in series]
    table = Table("", ["time", *heads])
    t = series["time"]
    for i in range(0, t.size, every):
        table.rows.append([float(t[i]), *(float(series[k][i]) for k in keys)])
    return table.write_csv(path)



def _long_table(title: str, results: Sequence[CaseResult], keys: Sequence[str],
                metrics: Sequence[str]) -> Table:
    table = Table(title, [*keys, "status", *metrics])
    for r in results:
        c = r.case
        vals = {"controller": controller_label(c.controller), "angle_deg": c.angle_deg,
                "seed": c.seed, "variant": c.tag, "case": c.tag, "hs": c.hs}
        table.rows.append([*(vals[k] for k in keys), r.status,
                           *(r.metrics.get(m, math.nan) for m in metrics)])
    return table


SUMMARY_COLUMNS = ("n", "mean", "low", "high", "std", "min", "max")


def _summary_table(title: str, groups: Mapping[tuple, list[CaseResult]], keys: Sequence[str],
                   metrics: Sequence[str]) -> Table:
    """One row per cell and metric: n, mean, 95 % interval (low, high), std, min, max."""
    table = Table(title, [*keys, "metric", *SUMMARY_COLUMNS])
    for key, rs in groups.items():
        for m in metrics:
            s = summarize(r.metrics.get(m, math.nan) for r in rs)
            table.rows.append([*key, m, *(s[c] for c in SUMMARY_COLUMNS)])
    return table

