"""The summary over seeds counts every case: n, n_values, n_lost and lost_fraction (no FMUs)."""

from __future__ import annotations

import math

import pytest

from foilcosim.campaigns import parse_spec
from foilcosim.campaigns.table import SUMMARY_STATS, case_row, summary_rows

SPEC = {
    "campaign": {"name": "t", "metrics": ["heave_rmse", "lost_control_time"]},
    "axes": {"variant": ["tsmc", "afontsmc"], "seed": 4},
}


def _rows(spec, outcomes):
    """outcomes[i] = (status, heave_rmse, lost time) of case i."""
    rows = []
    for cc, (status, rmse, t_lost) in zip(spec.cases, outcomes, strict=True):
        rows.append(case_row(spec, cc, status, {"heave_rmse": rmse,
                                                "lost_control_time": t_lost}, None))
    return rows


def test_lost_control_time_counts_every_run_and_the_lost_fraction():
    spec = parse_spec(SPEC)
    nan = math.nan
    # tsmc: seeds 0, 1 ok, 2, 3 lost at 12 s and 20 s; afontsmc: all four ok
    rows = _rows(spec, [("ok", 0.01, nan), ("ok", 0.03, nan), ("lost_control", nan, 12.0),
                        ("lost_control", nan, 20.0), *[("ok", 0.02, nan)] * 4])
    summary = {(r["variant"], r["metric"]): r for r in summary_rows(spec, rows)}
    assert set(summary[("tsmc", "heave_rmse")]) >= set(SUMMARY_STATS)
    lost = summary[("tsmc", "lost_control_time")]
    assert (lost["n"], lost["n_values"], lost["n_lost"], lost["lost_fraction"]) == (4, 2, 2, 0.5)
    assert lost["mean"] == 16.0  # the time of the loss, given a loss (exact in binary)
    rmse = summary[("tsmc", "heave_rmse")]
    assert (rmse["n"], rmse["n_values"], rmse["n_lost"], rmse["lost_fraction"]) == (4, 2, 2, 0.5)
    # tolerance: one float rounding of (0.01 + 0.03) / 2
    assert rmse["mean"] == pytest.approx(0.02, rel=1e-15)
    calm = summary[("afontsmc", "lost_control_time")]
    assert (calm["n"], calm["n_values"], calm["lost_fraction"]) == (4, 0, 0.0)
    assert math.isnan(calm["mean"]) and math.isnan(calm["ci95_low"])


def test_a_tool_error_is_counted_in_n_but_not_as_lost():
    spec = parse_spec(SPEC)
    nan = math.nan
    rows = _rows(spec, [("error", nan, nan), *[("ok", 0.02, nan)] * 7])
    s = next(r for r in summary_rows(spec, rows)
             if (r["variant"], r["metric"]) == ("tsmc", "heave_rmse"))
    assert (s["n"], s["n_values"], s["n_lost"], s["lost_fraction"]) == (4, 3, 0, 0.0)
