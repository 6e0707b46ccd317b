"""Each sliding-mode controller against the LQR baseline, per scenario (a reference row).

Per scenario, metric (heave and pitch RMSE) and encounter angle, the paired difference
SMC_i - LQR_i over the seeds both ran (:func:`foilcosim.statistics.paired_difference`, Student-t
95 % interval of the mean), with the verdict rule of the claims (:func:`.claims.less`): "better"
where the whole interval lies below 0, "worse" where its interval at the Bonferroni level
1 - 0.05/m lies above 0 (m = the angles of the row: the row's count is a statement over them),
"undecided" else.
The baseline is not tuned against the sliding-mode results (docs/decisions.md, "LQR baseline").
"""

from __future__ import annotations

from pathlib import Path

from foilcosim.report.claims import UNDECIDED, _per_seed, less
from foilcosim.report.markdown import md_table, num, read_rows
from foilcosim.studies.parameters import (
    CONTROLLER_LABELS,
    REFERENCE_CONTROLLER,
    SLIDING_MODE,
)

__all__ = ["METRICS", "baseline_rows", "baseline_section"]

METRICS = (("heave_rmse", "heave RMSE", "mm", 1e3), ("pitch_rmse", "pitch RMSE", "deg", 1.0))
WORD = {True: "better", False: "worse", UNDECIDED: "undecided"}


def baseline_rows(folder: Path) -> tuple[list[str], list[list[str]]] | None:
    """(header, rows) of the paired differences SMC - LQR of one scenario folder (``<out>/
    <scenario>``); None without a comparison that ran the baseline."""
    return _table(_metrics_rows(folder))


def _metrics_rows(folder: Path) -> list[dict] | None:
    """The rows of the scenario's ``comparison/metrics.csv`` (None: no such file)."""
    return read_rows(Path(folder) / "comparison" / "metrics.csv")


def _table(rows: list[dict] | None) -> tuple[list[str], list[list[str]]] | None:
    """:func:`baseline_rows` of the comparison's metrics rows."""
    if not rows or not any(r["variant"] == REFERENCE_CONTROLLER for r in rows):
        return None
    angles = sorted({num(r["angle_deg"]) for r in rows if r["variant"] == REFERENCE_CONTROLLER})
    ref = CONTROLLER_LABELS[REFERENCE_CONTROLLER]
    body = []
    for metric, label, unit, scale in METRICS:
        by = _per_seed(rows, lambda r: (r["variant"], num(r["angle_deg"])), metric)
        for ctrl in SLIDING_MODE:
            line, counts = [f"{CONTROLLER_LABELS[ctrl]} - {ref}", label], dict.fromkeys(WORD, 0)
            for a in angles:
                v, diff = less(by.get((ctrl, a), {}), by.get((REFERENCE_CONTROLLER, a), {}),
                               len(angles))
                counts[v] += 1
                line.append("no pairs" if diff.n == 0 else
                            f"{diff.text(scale)} {unit} ({WORD[v]})")
            line.append(", ".join(f"{n} {WORD[v]}" for v, n in counts.items() if n))
            body.append(line)
    return ["difference", "metric", *(f"{a:g} deg" for a in angles), "angles"], body


def baseline_section(folder: Path) -> list[str]:
    """The report's lines for one scenario ([] when the comparison has no LQR row)."""
    rows = _metrics_rows(folder)
    table = _table(rows)
    if table is None:
        return []
    runs = [r for r in rows if r["variant"] == REFERENCE_CONTROLLER]
    lost = sum(r["status"] == "lost_control" for r in runs)
    return ["### Against the LQR baseline", "",
            "Paired differences over seeds, sliding-mode controller minus LQR (mean [95 % "
            "interval]); better = the whole interval below 0 (smaller error than LQR), worse = "
            "the interval at 1 - 0.05/m above 0 (Bonferroni, m = the row's angles), undecided "
            "else. LQR: Bryson weights fixed from the paper's numbers before any run, its "
            "design model including the servo the scenario has (lag and flap-rate weight; "
            "docs/decisions.md, 'LQR baseline'). LQR runs that lost "
            f"control: {lost} of {len(runs)} (no pairs where every LQR run was lost).", "",
            md_table(*table), ""]
