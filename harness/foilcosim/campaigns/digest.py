"""The Markdown summary of a campaign (``summary.md``) and its derived tables.

Written next to the cases table by :func:`write_digest` (called by
:func:`foilcosim.campaigns.run_campaign`): the outcome counts; for a spec with
``figures = ["ablation"]`` the ablation ladder (``ladder.csv``: per scenario and variant, the
mean over angles and seeds with its 95 % t interval, the ratio to the full controller, the lost
runs) and its figure; for ``figures = ["robustness"]`` where each controller stops working
(``breaks.csv``, :func:`.analysis.breaks`; threshold in docs/decisions.md "Robustness map") and
the maps; for any other spec of at most :data:`MAX_CELLS` cells, a table of every cell. Nothing
in it depends on where or when the cases ran (wall times stay in ``run_info.json``), so a local
pool and a cluster write the same file. Figure links are relative to the campaign folder; the
report (:mod:`foilcosim.report.campaigns`) re-roots them.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from foilcosim.campaigns.analysis import (
    BREAK_HEAVE_RMSE,
    breaks,
    front_end,
    ladder,
    map_front_end,
    ordered,
)
from foilcosim.campaigns.plots import LADDER_METRICS
from foilcosim.campaigns.spec import MATCHED_NOISE_FLOOR, NOISE_REFERENCE
from foilcosim.campaigns.table import summary_rows

__all__ = ["DIGEST_FILE", "MAX_CELLS", "digest_markdown", "write_digest"]

DIGEST_FILE = "summary.md"
MAX_CELLS = 40  # a generic spec lists its cells when it has at most this many


def _g(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.3g}"


def _ci(stats: Mapping[str, float], scale: float) -> str:
    mean, half = stats["mean"] * scale, stats["half"] * scale
    if not math.isfinite(mean):
        return "n/a"
    if not math.isfinite(half):
        return _g(mean)
    return f"{_g(mean)} [{_g(mean - half)}, {_g(mean + half)}]"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    from foilcosim.report.markdown import md_table

    return md_table(header, rows)


def _label(spec, variant: str) -> str:
    entry = spec.variants.get(variant)
    return entry[2] if entry else variant


def _ladder(spec, rows) -> tuple[str, list[dict]]:
    metrics = [m for m in LADDER_METRICS if m[0] in spec.metrics]
    stats = ladder(rows, [m for m, _, _ in metrics])
    variants = ordered(rows, "variant")
    body, records = [], []
    for sc in ordered(rows, "scenario"):
        full = stats.get((sc, variants[0]))
        for v in variants:
            g = stats.get((sc, v))
            if g is None:
                continue
            cells, rec = [], {"scenario": sc, "variant": v, "label": _label(spec, v),
                              "n": g["n"], "n_lost": g["n_lost"], "n_error": g["n_error"]}
            for m, _, scale in metrics:
                text = _ci(g[m], scale)
                ratio = g[m]["mean"] / full[m]["mean"] if full else math.nan
                if v != variants[0] and math.isfinite(ratio):
                    text += f" (x{ratio:.2f})"
                cells.append(text)
                rec.update({f"{m}_mean": g[m]["mean"], f"{m}_ci95_half": g[m]["half"],
                            f"{m}_ratio_to_full": ratio})
            loop = front_end(sc)
            body.append([f"{sc} ({loop})" if loop else sc, _label(spec, v), g["n"], g["n_lost"],
                         *cells])
            records.append(rec)
    text = (
        "Mean over encounter angles and seeds with its 95 % Student-t interval; (xR) = the "
        f"ratio to the full controller ({_label(spec, variants[0])}) in the same scenario. Runs "
        "that lost control have no RMSE: they are counted in 'lost' and left out of the mean.\n\n"
        + _table(["scenario", "variant", "runs", "lost", *(label for _, label, _ in metrics)],
                 body))
    reading = _ladder_reading(records, variants[0])
    return text + ("\n\n" + reading if reading else ""), records


EFFECT_BAND = 0.10  # a removal changing the mean heave RMSE by less than 10 % has "no effect"


def _ladder_reading(records: list[dict], full: str) -> str:
    """Per scenario, which addition buys what in heave RMSE: removals that raise it by more
    than :data:`EFFECT_BAND` (the addition helps), lower it (it hurts), or neither."""
    key = "heave_rmse_ratio_to_full"
    lines = []
    for sc in dict.fromkeys(r["scenario"] for r in records):
        rs = [r for r in records if r["scenario"] == sc and r["variant"] != full
              and math.isfinite(r.get(key, math.nan))]
        if not rs:
            continue
        helps = sorted((r for r in rs if r[key] > 1 + EFFECT_BAND), key=lambda r: -r[key])
        hurts = sorted((r for r in rs if r[key] < 1 - EFFECT_BAND), key=lambda r: r[key])
        none = [r for r in rs if r not in helps and r not in hurts]

        def names(group):
            return ", ".join(f"{r['label']} (x{r[key]:.2f})" for r in group) or "none"

        lines.append(f"- {sc}: removing raises the heave RMSE (the addition helps): "
                     f"{names(helps)}; removing lowers it (the addition costs accuracy): "
                     f"{names(hurts)}; within {EFFECT_BAND:.0%}: {names(none)}.")
    if not lines:
        return ""
    return ("Reading (heave RMSE, ratio of the mean to the full controller's; a change under "
            f"{EFFECT_BAND:.0%} counts as none):\n\n" + "\n".join(lines))


def _loop_text(spec, rows) -> str:
    """The map's front end in one sentence (and the matched estimator's noise floor)."""
    text = f"Front end: {map_front_end(spec, rows)}."
    if spec.estimator == "matched":
        text += (" The StateEstimator is told the sensor's noise and delay at every point; the "
                 "filter needs a measurement variance > 0, so where the sensor noise is below "
                 f"{MATCHED_NOISE_FLOOR:g} x the physical noise (noise scale 0) it is told "
                 f"{MATCHED_NOISE_FLOOR:g} x the physical noise (docs/decisions.md, 'Robustness "
                 "map').")
    return text


def _breaks(spec, rows) -> tuple[str, list[dict]]:
    records = breaks(rows)
    noises = sorted(ordered(rows, "noise_scale"))
    delays = sorted(ordered(rows, "delay"))
    body = []
    for b in records:
        rl = b["rate_limit"]
        body.append([
            _label(spec, b["variant"]), "none" if not rl else f"{rl:g}",
            f"none up to {noises[-1]:g}" if b["first_noise"] is None else f"{b['first_noise']:g}",
            f"none up to {delays[-1] * 1e3:g}" if b["first_delay"] is None
            else f"{b['first_delay'] * 1e3:g}",
            f"{b['working']}/{b['cells']}", b["lost_cells"]])
    text = (
        f"{_loop_text(spec, rows)} A cell (mean over its seeds) stops working when a seed lost "
        "control or its mean heave "
        f"RMSE exceeds {BREAK_HEAVE_RMSE * 1e3:g} mm, the largest heave RMSE of the paper's "
        "Table 3 (TSMC at 60 deg): the threshold was fixed before the results were read "
        "(docs/decisions.md, 'Robustness map'). Noise scale 1 = the 'physical' scenario's sensor "
        f"noise (std {NOISE_REFERENCE['z'] * 100:g} cm on z, "
        f"{math.degrees(NOISE_REFERENCE['theta']):.3g} deg on theta, docs/scenarios.md); the "
        f"noise line is at delay {delays[0] * 1e3:g} ms, the delay line at noise scale "
        f"{noises[0]:g}.\n\n"
        + _table(["controller", "rate limit [deg/s]", "first failing noise scale",
                  "first failing delay [ms]", "working cells", "cells with a lost seed"], body))
    return text, records


def _cells(spec, rows) -> str:
    srows = summary_rows(spec, rows)
    cells: dict[tuple, dict] = {}
    for r in srows:
        key = tuple(r[a] for a in spec.cell_axes)
        cells.setdefault(key, {"n": r["n"], "n_lost": r["n_lost"]})[r["metric"]] = r
    body = [[*key, c["n"], c["n_lost"],
             *(_ci({"mean": c[m]["mean"], "half": c[m]["ci95_high"] - c[m]["mean"]}, 1.0)
               for m in spec.metrics)] for key, c in cells.items()]
    return ("Per cell (every axis but the seed): mean over seeds [95 % t interval], in the "
            "table's units (m, deg, deg/s, fractions, s).\n\n"
            + _table([*spec.cell_axes, "runs", "lost", *spec.metrics], body))


def _write_csv(path: Path, records: list[dict]) -> Path:
    with open(path, "w", encoding="utf-8", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
    return path


def digest_markdown(spec, rows: Sequence[Mapping[str, Any]], figures: Sequence[str] = (),
                    out: Path | None = None, files: list[Path] | None = None) -> str:
    """The summary's Markdown; with `out`, also write ladder.csv / breaks.csv there (their paths
    appended to `files`)."""
    files = [] if files is None else files
    n_lost = sum(r["status"] == "lost_control" for r in rows)
    n_err = sum(r["status"] == "error" for r in rows)
    parts = [f"# Campaign '{spec.name}'", ""]
    if spec.description:
        parts += [spec.description + ".", ""]
    parts += [f"{len(rows)} of {len(spec.cases)} cases in the table: "
              f"{len(rows) - n_lost - n_err} ok, {n_lost} lost control, {n_err} failed (tool "
              "errors). Tables: `cases.parquet`/`.csv` (one row per case), "
              "`summary.parquet`/`.csv` (per cell: n, n_values, n_lost, lost_fraction, mean, "
              "std, 95 % t interval over seeds); wall times in `run_info.json`.", ""]
    if not rows:
        return "\n".join(parts)
    links = [f"![{Path(f).stem}]({Path(f).name})" for f in figures]
    if "ablation" in spec.figures:
        text, records = _ladder(spec, rows)
        parts += ["## Ablation ladder", "", text, ""]
        parts += [ln for ln in links if "ablation" in ln] + [""]
        if out is not None and records:
            files.append(_write_csv(out / "ladder.csv", records))
    if "robustness" in spec.figures:
        text, records = _breaks(spec, rows)
        parts += ["## Robustness: where each controller stops working", "", text, ""]
        parts += [ln for ln in links if "robustness" in ln] + [""]
        if out is not None and records:
            files.append(_write_csv(out / "breaks.csv", records))
    if not spec.figures and len({tuple(r[a] for a in spec.cell_axes) for r in rows}) \
            <= MAX_CELLS:
        parts += ["## Cells", "", _cells(spec, rows), ""]
    return "\n".join(parts).rstrip() + "\n"


def write_digest(spec, rows: Sequence[Mapping[str, Any]], out: str | Path,
                 figures: Sequence[Path] = ()) -> list[Path]:
    """Write ``out/summary.md`` (and ladder.csv / breaks.csv); the files written."""
    out = Path(out)
    files: list[Path] = []
    text = digest_markdown(spec, rows, [p.name for p in figures], out, files)
    path = out / DIGEST_FILE
    path.write_text(text, encoding="utf-8")
    return [path, *files]
