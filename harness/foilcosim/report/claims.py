"""The paper's claims decided on one scenario's per-seed results (docs/decisions.md, "Claims").

The seed decides the waves, the coefficient perturbation and the sensor noise, so two controllers
run on the same seed meet the same sea and noise. A claim "A better (smaller) than B" in one cell
(a metric at one angle, task or tracking condition) is decided on the paired differences
A_i - B_i over the seeds i both ran with finite values (:func:`foilcosim.statistics.
paired_difference`, Student-t 95 % interval of their mean):

- TRUE where the whole interval of A - B is below 0, FALSE where it is above 0, UNDECIDED where
  it contains 0 (or fewer than 2 pairs exist);
- a claim over m cells (every pair of an ordering, every angle, both channels or flaps; m counted
  in the claim) is TRUE if every cell is TRUE, FALSE if any cell is FALSE, else UNDECIDED (the
  undecided cells are named in the evidence). TRUE needs all m cells (an intersection-union
  test: level 95 % as it is); FALSE needs only one, a union of m tests, so a cell is FALSE only
  where its interval at the Bonferroni level 1 - 0.05/m
  (:func:`foilcosim.statistics.family_level`) lies above 0, valid under any dependence between
  the cells (they share seeds). The tables print each cell's 95 % interval; with m = 1 the two
  levels agree;
- "about 3 times": per seed, the ratio TSMC/AFONTSMC averaged over the angles; the 95 % interval
  of its mean over seeds is TRUE inside [2, 4], FALSE wholly outside, else UNDECIDED.

The paper's own numbers (one realization, no seeds) are judged by plain strict comparisons and a
mean ratio in [2, 4]. Other verdicts: NOT COMPARABLE (the quantities are equal by construction,
e.g. settling times all 0 because the error never leaves the band) and None (not measured: the
study was not run). Nothing is tuned to make a claim hold.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from foilcosim.report.markdown import num, read_rows
from foilcosim.report.paper import ANGLES, PAPER, paper_ratios
from foilcosim.statistics import (
    LEVEL,
    Interval,
    family_level,
    mean_interval,
    paired_difference,
    verdict,
)

__all__ = ["CLAIM_CRITERIA", "NOT_COMPARABLE", "UNDECIDED", "check_claims", "family_note"]

CLAIM_CRITERIA = {
    "ratio_range": (2.0, 4.0),  # "approximately threefold": TSMC/AFONTSMC RMSE ratio in [2, 4]
}
NOT_COMPARABLE = "not comparable"
UNDECIDED = "undecided"
ORDER = ("afontsmc", "fotsmc", "tsmc")  # the paper's claimed order, best first
PAIRS = (("afontsmc", "fotsmc"), ("fotsmc", "tsmc"), ("afontsmc", "tsmc"))  # every pair of it
LABELS = {"tsmc": "TSMC", "fotsmc": "FOTSMC", "afontsmc": "AFONTSMC"}
METRICS = (("heave_rmse", "heave RMSE", "mm", 1e3, "table3"),
           ("heave_mean_abs", "heave mean abs(e)", "mm", 1e3, "table4"),
           ("pitch_rmse", "pitch RMSE", "deg", 1.0, "table5"),
           ("pitch_mean_abs", "pitch mean abs(e)", "deg", 1.0, "table6"))
MARK = {True: "TRUE", False: "FALSE", UNDECIDED: "undecided"}

Seeds = Mapping[str, float]  # seed (as written in the CSV) -> value


# --- verdicts ------------------------------------------------------------------------------
def less(a: Seeds, b: Seeds, m: int = 1) -> tuple[Any, Interval]:
    """Verdict of 'a smaller than b' in one of the m cells of a claim, and the 95 % interval.

    True if the 95 % interval of a - b lies below 0, False if its interval at
    :func:`~foilcosim.statistics.family_level` (m) lies above 0, else UNDECIDED (the module
    docstring says why)."""
    diff = paired_difference(a, b)
    v = verdict(diff)
    if v == "a > b" and m > 1:  # the wider interval contains the 95 % one: 'a > b' or undecided
        v = verdict(paired_difference(a, b, level=family_level(m)))
    return {"a < b": True, "a > b": False}.get(v, UNDECIDED), diff


def family_note(m: int) -> str:
    """The evidence's statement of the FALSE side of a claim over m cells ('' for m = 1)."""
    if m == 1:
        return ""
    return (f"FALSE needs the interval at 1 - {1.0 - LEVEL:g}/m (Bonferroni, m = {m}: "
            f"{100.0 * family_level(m):.2f} %) above 0")


def combine(verdicts: Iterable) -> Any:
    """TRUE if every cell is TRUE, FALSE if any is FALSE, else UNDECIDED (also when empty)."""
    vs = list(verdicts)
    if any(v is False for v in vs):
        return False
    return True if vs and all(v is True for v in vs) else UNDECIDED


def in_range(iv: Interval, lo: float, hi: float) -> Any:
    """TRUE if [low, high] lies inside [lo, hi], FALSE if wholly outside, else UNDECIDED."""
    if iv.n >= 2 and lo <= iv.low and iv.high <= hi:
        return True
    if iv.n >= 2 and (iv.high < lo or iv.low > hi):
        return False
    return UNDECIDED


def _strictly_ordered(v: Sequence[float]) -> bool:
    """v[0] < v[1] < ... (the paper's single numbers; NaN: False)."""
    return all(math.isfinite(x) and math.isfinite(y) and x < y
               for x, y in zip(v, v[1:], strict=False))


def _cell(diff: Interval, v, scale: float, unit: str) -> str:
    """'mean [low, high] unit (verdict)' of a paired difference ('no pairs' without one)."""
    if diff.n == 0:
        return f"no pairs ({MARK[v]})"
    return f"{diff.text(scale)} {unit} ({MARK[v]})"


# --- per-seed values from the studies' per-run tables ---------------------------------------
def _per_seed(rows: Sequence[Mapping[str, str]], key, metric: str) -> dict[Any, dict[str, float]]:
    """key(row) -> {seed: value of metric} (lost or failed runs have NaN values)."""
    out: dict[Any, dict[str, float]] = {}
    for r in rows:
        out.setdefault(key(r), {})[r["seed"]] = num(r.get(metric))
    return out


class _Claims:
    def __init__(self):
        self.items: list[dict[str, Any]] = []

    def add(self, claim: str, holds, evidence: str, paper=None, table=None, m: int = 1) -> None:
        """holds / paper: True, False, UNDECIDED, NOT_COMPARABLE or None (not measured / not
        applicable); table: None or (header, rows) of the paired intervals per cell; m: the
        number of cells the claim combines (its FALSE side is stated in the evidence)."""
        note = "" if holds == NOT_COMPARABLE else family_note(m)  # no cell decided it
        self.items.append({"claim": claim, "holds": holds,
                           "evidence": f"{evidence}; {note}" if note else evidence,
                           "paper": paper, "table": table, "note": note})


def _counts(cells: Sequence[tuple[str, Any]], what: str, name_false: bool = True) -> str:
    """'k TRUE, l FALSE, m undecided of n <what>; FALSE: ...; undecided: ...' (the cells named;
    FALSE ones only with ``name_false``, e.g. when no table lists them)."""
    vs = [v for _, v in cells]
    text = (f"{sum(v is True for v in vs)} TRUE, {sum(v is False for v in vs)} FALSE, "
            f"{vs.count(UNDECIDED)} undecided of {len(vs)} {what}")
    for v, word in ((False, "FALSE"), (UNDECIDED, "undecided")):
        names = [name for name, x in cells if x is v]
        if names and (v is not False or name_false):
            text += f"; {word}: {', '.join(names)}"
    return text


# --- comparison (Tables 3-6) -----------------------------------------------------------------
def _ordering_claim(c: _Claims, values, angles, metric) -> None:
    key, label, unit, scale, table = metric
    by = _per_seed(values, lambda r: (r["variant"], num(r["angle_deg"])), key)
    cells, rows, m = [], [], len(PAIRS) * len(angles)
    for a, b in PAIRS:
        row = [f"{LABELS[a]} - {LABELS[b]}"]
        for ang in angles:
            v, diff = less(by.get((a, ang), {}), by.get((b, ang), {}), m)
            cells.append((f"{LABELS[a]} - {LABELS[b]} at {ang:g} deg", v))
            row.append(_cell(diff, v, scale, unit))
        rows.append(row)
    holds = combine(v for _, v in cells)
    paper_ok = all(_strictly_ordered([PAPER[table]["rows"][k][a] for k in ORDER])
                   for a in ANGLES)
    n = sorted({len(by.get((k, a), {})) for k in ORDER for a in angles})
    c.add(f"AFONTSMC < FOTSMC < TSMC in {label} at every angle (paired over seeds)", holds,
          _counts(cells, f"pair-angle cells (seeds per cell: {', '.join(map(str, n))})", False),
          paper_ok,
          (["difference", *(f"{a:g} deg" for a in angles)], rows), m)


def _value(by, variant: str, angle: float, seed: str) -> float:
    return by.get((variant, angle), {}).get(seed, math.nan)


def _seed_ratios(by, angles) -> tuple[dict[float, Interval], Interval]:
    """Per angle, the interval of TSMC/AFONTSMC over seeds; and of each seed's angle mean."""
    per_angle: dict[float, list[float]] = {a: [] for a in angles}
    per_seed: list[float] = []
    seeds = set().union(*(by.get(("afontsmc", a), {}) for a in angles))
    for s in sorted(seeds):
        r = [_value(by, "tsmc", a, s) / _value(by, "afontsmc", a, s) for a in angles]
        for a, x in zip(angles, r, strict=True):
            per_angle[a].append(x)
        if all(math.isfinite(x) for x in r):  # a seed lost at some angle has no angle mean
            per_seed.append(math.fsum(r) / len(r))
    return {a: mean_interval(v) for a, v in per_angle.items()}, mean_interval(per_seed)


def _ratio_claim(c: _Claims, values, angles, metric) -> None:
    key, label, _unit, _scale, table = metric
    lo, hi = CLAIM_CRITERIA["ratio_range"]
    by = _per_seed(values, lambda r: (r["variant"], num(r["angle_deg"])), key)
    per_angle, overall = _seed_ratios(by, angles)
    holds = in_range(overall, lo, hi)
    paper = list(paper_ratios(table).values())
    paper_mean = sum(paper) / len(paper)
    c.add(f"TSMC/AFONTSMC {label} ratio about 3 (criterion: the 95 % interval of the per-seed "
          f"ratio averaged over angles inside [{lo:g}, {hi:g}])", holds,
          f"mean over angles {overall.text(1.0)} over {overall.n} seeds; the paper's own Table "
          f"{table[-1]}: {', '.join(f'{r:.2f}' for r in paper)}, mean {paper_mean:.2f}",
          lo <= paper_mean <= hi,
          (["ratio", *(f"{a:g} deg" for a in angles), "mean over angles"],
           [["TSMC/AFONTSMC", *(per_angle[a].text(1.0) for a in angles),
             f"{overall.text(1.0)} ({MARK[holds]})"]]))


def _flap_claim(c: _Claims, values, angles) -> None:
    sides = ("fore", "aft")
    cells, rows, m = [], [], len(sides) * len(angles)
    for side in sides:
        by = _per_seed(values, lambda r: (r["variant"], num(r["angle_deg"])),
                       f"flap_{side}_rate_rms")
        row = [f"{side}: AFONTSMC - TSMC"]
        for ang in angles:
            v, diff = less(by.get(("afontsmc", ang), {}), by.get(("tsmc", ang), {}), m)
            cells.append((f"{side} at {ang:g} deg", v))
            row.append(_cell(diff, v, 1.0, "deg/s"))
        rows.append(row)
    c.add("AFONTSMC flaps smoother than TSMC's (lower RMS flap rate, both flaps, every angle)",
          combine(v for _, v in cells), _counts(cells, "flap-angle cells", False), None,
          (["RMS flap rate difference", *(f"{a:g} deg" for a in angles)], rows), m)


def _comparison_claims(c: _Claims, folder: Path) -> None:
    rows = read_rows(folder / "comparison" / "metrics.csv")
    if rows is None:
        c.add("AFONTSMC < FOTSMC < TSMC (Tables 3-6)", None, "comparison study not run")
        return
    angles = sorted({num(r["angle_deg"]) for r in rows if r["variant"] in ORDER})
    for metric in METRICS:
        _ordering_claim(c, rows, angles, metric)
    for metric in METRICS[::2]:
        _ratio_claim(c, rows, angles, metric)
    _flap_claim(c, rows, angles)


# --- tracking, observer, saturation ----------------------------------------------------------
def _pairs_text(by: Mapping[str, Seeds], pairs, scale: float, unit: str, m: int):
    """(verdicts, 'A - B: mean [low, high] unit (verdict); ...') of the pairs of `by`, cells of
    a claim over m cells."""
    vs, parts = [], []
    for a, b, name in pairs:
        v, diff = less(by.get(a, {}), by.get(b, {}), m)
        vs.append((name, v))
        parts.append(f"{name}: {_cell(diff, v, scale, unit)}")
    return vs, "; ".join(parts)


def _finite(values: Seeds) -> int:
    return sum(math.isfinite(x) for x in values.values())


def _tracking_claims(c: _Claims, folder: Path) -> None:
    rows = read_rows(folder / "tracking" / "metrics.csv")
    if rows is None:
        c.add("Convergence times AFONTSMC < FOTSMC < TSMC (Figs 15-16)", None,
              "tracking study not run")
        return
    paper_ok = {case: _strictly_ordered([PAPER["convergence"][case][k] for k in ORDER])
                for case in PAPER["convergence"]}
    pairs = [(a, b, f"{LABELS[a]} - {LABELS[b]}") for a, b in PAIRS]
    for tag in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == tag]
        case, cond = tag.split("/")
        for key, band in (("settle_time", "5 %"), ("settle_time_2pct", "2 %")):
            by = _per_seed(mine, lambda r: r["controller"], key)
            finite = [x for v in by.values() for x in v.values() if math.isfinite(x)]
            settled = ", ".join(f"{LABELS[k]} {_finite(by.get(k, {}))}/{len(by.get(k, {}))}"
                                for k in ORDER)
            vs, text = _pairs_text(by, pairs, 1.0, "s", len(pairs))
            holds = (NOT_COMPARABLE if finite and all(x == 0.0 for x in finite)
                     else combine(v for _, v in vs))
            paper = " / ".join(f"{PAPER['convergence'][case][k]:.1f}" for k in ORDER)
            c.add(f"{case}, {cond}: settling time ({band} band) AFONTSMC < FOTSMC < TSMC",
                  holds, f"{text} (settled: {settled}); paper {paper} s", paper_ok.get(case),
                  m=len(pairs))


def _observer_claims(c: _Claims, folder: Path) -> None:
    from foilcosim.studies.observer_study import _gain_name
    from foilcosim.studies.parameters import DOB_NAME, IN_LOOP_GAIN, OBSERVER_GAINS

    rows = read_rows(folder / "observer" / "metrics.csv")
    if rows is None:
        c.add("FNDOB estimates better than DOB (Figs 4, 6)", None, "observer study not run")
        return
    fn = _gain_name(*IN_LOOP_GAIN)
    channels = (("force", "m/s^2"), ("moment", "rad/s^2"))
    cells, parts = [], []
    for chan, unit in channels:
        by = _per_seed(rows, lambda r: r["observer"], f"{chan}_rmse")
        vs, text = _pairs_text(by, [(fn, DOB_NAME, f"{chan}: FNDOB - DOB")], 1.0, unit,
                               len(channels))
        cells += vs
        parts.append(text)
    c.add("FNDOB estimation error below DOB's in both channels (Figs 4, 6)",
          combine(v for _, v in cells), "RMSE " + "; ".join(parts), m=len(channels))
    cells = []
    others = [g for g in OBSERVER_GAINS if g != IN_LOOP_GAIN]
    m = len(channels) * len(others)
    for chan, _unit in channels:
        by = _per_seed(rows, lambda r: r["observer"], f"{chan}_rmse")
        for g in others:
            v, diff = less(by.get(fn, {}), by.get(_gain_name(*g), {}), m)
            cells.append((f"{chan} vs ({g[0]:g}, {g[1]:g})", v))
    g, p = PAPER["table2"]["g"], PAPER["table2"]["rows"]
    paper_best = all(g[min(range(len(g)), key=lambda i, k=k: p[i][k])] == IN_LOOP_GAIN
                     for k in (0, 1))
    c.add("g = (10, 12) gives the smallest RMSE in both channels (Table 2; paired against each "
          "other gain)", combine(v for _, v in cells),
          _counts(cells, "gain-channel cells"), paper_best, m=m)


def _saturation_claims(c: _Claims, folder: Path) -> None:
    from foilcosim.studies.parameters import VARIANTS

    rows = read_rows(folder / "saturation" / "metrics.csv")
    if rows is None:
        c.add("Anti-windup helps under saturation (AFONTSMC better than FOTSMC)", None,
              "saturation study not run")
        return
    for task in dict.fromkeys(r["case"].split("/")[0] for r in rows):
        mine = [r for r in rows if r["case"].split("/")[0] == task]
        for other, what in (("fotsmc", "below FOTSMC's"),
                            ("fotsmc_nocomp", "with its compensator below without")):
            if not any(r["case"].endswith(f"/{other}") for r in mine):
                continue
            cells, parts = [], []
            metrics = (("heave_rmse", "mm", 1e3), ("pitch_rmse", "deg", 1.0))
            for key, unit, scale in metrics:
                by = _per_seed(mine, lambda r: r["case"].split("/")[1], key)
                vs, text = _pairs_text(by, [("afontsmc", other, key.split("_")[0])], scale,
                                       unit, len(metrics))
                cells += vs
                parts.append(text)
            c.add(f"Saturation '{task}': AFONTSMC heave and pitch RMSE {what}",
                  combine(v for _, v in cells),
                  f"AFONTSMC - {VARIANTS[other][2]}: " + "; ".join(parts), m=len(metrics))


def check_claims(folder: str | Path) -> list[dict[str, Any]]:
    """Check the paper's claims against the per-seed study results of one scenario folder.

    Parameters
    ----------
    folder : path
        ``<out>/<scenario>``, holding the studies' folders (their ``metrics.csv``).

    Returns
    -------
    list of dict
        ``claim`` (text), ``holds`` (True, False, :data:`UNDECIDED`, :data:`NOT_COMPARABLE` or
        None when the data are missing), ``evidence`` (the paired intervals, as text), ``paper``
        (the verdict on the paper's own numbers, or None where it does not apply), ``table``
        (None or (header, rows): the paired interval of every cell of a multi-angle claim) and
        ``note`` (the FALSE side of a claim over m > 1 cells, also ending the evidence; '').
    """
    folder = Path(folder)
    c = _Claims()
    for part in (_comparison_claims, _tracking_claims, _observer_claims, _saturation_claims):
        part(c, folder)
    return c.items
