"""Reading the studies' files and writing Markdown: CSV rows, numbers, tables, figure links."""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["comparison_summary", "read_rows", "num", "fmt", "ci", "md_table", "figures",
           "run_info"]


def read_rows(path: Path) -> list[dict[str, str]] | None:
    """The rows of a CSV file as dicts, or None when the file does not exist."""
    if not path.is_file():
        return None
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def num(text: str | None) -> float:
    """A CSV cell as a float (NaN for empty or non-numeric cells)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def fmt(x: float, digits: int = 3) -> str:
    """Fixed decimals, but 3 significant digits below 0.01 (our errors are mm and mdeg)."""
    if x is None or math.isnan(x):
        return "n/a"
    if 0.0 < abs(x) < 0.01:
        return f"{x:.3g}"
    return f"{x:.{digits}f}"


def ci(r: Mapping[str, str], base: str, digits: int, scale: float = 1.0) -> str:
    """'mean [low, high]' of the columns ``<base>_mean``, ``_low``, ``_high`` of a row (``mean``,
    ``low``, ``high`` for an empty base), times scale: the seed mean and its 95 % interval
    (the mean alone when there is no interval, e.g. one seed)."""
    pre = f"{base}_" if base else ""
    mean, low, high = (num(r.get(f"{pre}{c}")) * scale for c in ("mean", "low", "high"))
    if math.isnan(mean):
        return "n/a"
    if math.isnan(low) or math.isnan(high):
        return fmt(mean, digits)
    return f"{fmt(mean, digits)} [{fmt(low, digits)}, {fmt(high, digits)}]"


def _cell(value: Any) -> str:
    return str(value).replace("|", "\\|")


def md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table (cells escaped)."""
    lines = ["| " + " | ".join(map(_cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(_cell, r)) + " |" for r in rows]
    return "\n".join(lines)


def figures(root: Path, folder: str) -> list[str]:
    """Markdown image links to the PNGs of ``root/folder`` (natural sort), relative to root."""
    path = root / folder
    if not path.is_dir():
        return []

    def key(p: Path):
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.stem)]

    return [f"![{p.stem}]({folder}/{p.name})" for p in sorted(path.glob("*.png"), key=key)]


def run_info(folder: Path) -> dict | None:
    """A study folder's run_info.json, or None."""
    path = folder / "run_info.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None


def comparison_summary(folder: Path) -> dict[str, dict[tuple[str, float], dict]] | None:
    """metric -> {(variant, angle_deg): row of ``folder/comparison/summary.csv``} (or None)."""
    rows = read_rows(folder / "comparison" / "summary.csv")
    if rows is None:
        return None
    cells: dict[str, dict[tuple[str, float], dict]] = {}
    for r in rows:
        cells.setdefault(r["metric"], {})[(r["variant"], num(r["angle_deg"]))] = r
    return cells
