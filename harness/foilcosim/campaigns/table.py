"""Campaign tables: one tidy row per case (Parquet + CSV) and the summary over seeds.

``cases.parquet`` / ``cases.csv``: columns ``index``, ``key``, the spec's axis columns
(:attr:`CampaignSpec.axes`: variant, controller, scenario, angle [deg], hs [m], the swept
axes, seed), ``status`` ('ok' | 'lost_control' | 'error'), ``error`` (message or empty) and
the spec's metrics (NaN for a run that did not finish). Rows are in case order (the spec's
product order), never in completion order, and hold nothing that depends on where or when a
case ran (wall times go to ``run_info.json``): the same spec gives the same table on a local
pool and on a cluster.

``summary.parquet`` / ``summary.csv``: one row per cell (every axis but seed) and metric:
``n`` (every case of the cell, whatever its outcome), ``n_values`` (cases with a finite value
of the metric: those behind mean, std and interval), ``n_lost`` (lost control),
``lost_fraction`` = n_lost / n, ``mean``, ``std`` (ddof 1) and the 95 % confidence interval of
the mean, mean -+ t_{0.975, m-1} std / sqrt(m) with m = n_values (Student t; NaN for m < 2).
For the ordinary metrics m = n - n_lost - (tool errors): a lost run has no RMSE. For
``lost_control_time`` it is the other way round: only lost runs have a value, so its mean is the
time of the loss GIVEN a loss, over n_values = n_lost runs, and ``lost_fraction`` says how
often that happened out of n.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from foilcosim.campaigns.spec import CampaignCase, CampaignSpec

__all__ = ["CASES_FILE", "SUMMARY_FILE", "SUMMARY_STATS", "case_row", "read_rows",
           "summary_rows", "write_tables"]

CASES_FILE = "cases.parquet"
SUMMARY_FILE = "summary.parquet"
CONFIDENCE = 0.95
SUMMARY_STATS = ("n", "n_values", "n_lost", "lost_fraction", "mean", "std", "ci95_low",
                 "ci95_high")


def case_row(spec: CampaignSpec, cc: CampaignCase, status: str, metrics: Mapping[str, Any],
             error: str | None) -> dict[str, Any]:
    """The table row of one finished case."""
    row: dict[str, Any] = {"index": cc.index, "key": cc.key}
    row.update({a: cc.axes[a] for a in spec.axes})
    row["status"] = status
    row["error"] = error or ""
    for m in spec.metrics:
        v = metrics.get(m, math.nan)
        row[m] = float(v) if v is not None else math.nan
    return row


def _columns(spec: CampaignSpec) -> list[str]:
    return ["index", "key", *spec.axes, "status", "error", *spec.metrics]


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _arrow(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]):
    import pyarrow as pa

    return pa.table({c: [r[c] for r in rows] for c in columns}) if rows else pa.table(
        {c: pa.array([], pa.null()) for c in columns})


def _write(table, out: Path, parquet_name: str) -> list[Path]:
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    out.mkdir(parents=True, exist_ok=True)
    pq_path, csv_path = out / parquet_name, out / parquet_name.replace(".parquet", ".csv")
    _atomic_write(pq_path, lambda p: pq.write_table(table, p))
    _atomic_write(csv_path, lambda p: pcsv.write_csv(table, p))
    return [pq_path, csv_path]


def summary_rows(spec: CampaignSpec, rows: Sequence[Mapping[str, Any]]) -> list[dict]:
    """Mean, std and the 95 % t confidence interval over seeds, per cell and metric."""
    from scipy import stats

    cells: dict[tuple, list] = {}
    for r in rows:
        cells.setdefault(tuple(r[a] for a in spec.cell_axes), []).append(r)
    out = []
    for cell, rs in cells.items():
        for m in spec.metrics:
            v = np.array([r[m] for r in rs if math.isfinite(r[m])], dtype=float)
            n = int(v.size)
            mean = float(np.mean(v)) if n else math.nan
            std = float(np.std(v, ddof=1)) if n > 1 else math.nan
            half = (float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * std / math.sqrt(n)
                    if n > 1 else math.nan)
            n_lost = sum(r["status"] == "lost_control" for r in rs)
            out.append({
                **dict(zip(spec.cell_axes, cell, strict=True)), "metric": m, "n": len(rs),
                "n_values": n, "n_lost": n_lost, "lost_fraction": n_lost / len(rs),
                "mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half,
            })
    return out


def write_tables(spec: CampaignSpec, rows: Sequence[Mapping[str, Any]], out: Path,
                 summary: bool = True) -> list[Path]:
    """Write cases.parquet/.csv (rows sorted by case index) and, with `summary`, the summary.

    Each file is replaced atomically (written to a temporary name, then renamed), so an
    interrupted campaign leaves the previous complete table.
    """
    rows = sorted(rows, key=lambda r: r["index"])
    files = _write(_arrow(rows, _columns(spec)), Path(out), CASES_FILE)
    if summary:
        srows = summary_rows(spec, rows)
        cols = [*spec.cell_axes, "metric", *SUMMARY_STATS]
        files += _write(_arrow(srows, cols), Path(out), SUMMARY_FILE)
    return files


def read_rows(out: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of ``out/cases.parquet`` ([] if there is none)."""
    import pyarrow.parquet as pq

    path = Path(out) / CASES_FILE
    if not path.exists():
        return []
    return pq.read_table(path).to_pylist()
