"""Tests of foilcosim.studies and foilcosim.report: metrics against closed forms, case records,
the campaign runner (order, determinism, failures), the observer study's extra observers, and the
report on a short horizon."""

from __future__ import annotations

import csv
import math
import pickle
import re

import numpy as np
import pytest

from foilcosim import report, studies
from foilcosim.studies import Case, StudySettings, Table, summarize

H = 0.005  # macro step of the synthetic signals [s]


# ------------------------------------------------------------------------------------------
# metrics against closed forms (no FMUs)
# ------------------------------------------------------------------------------------------
def test_settling_time_of_an_exponential_matches_the_closed_form():
    # e = 0.2 exp(-(t - ts)/tau) after the step: |e| <= 0.01 from t - ts = tau ln(20) on.
    ts, tau = 3.0, 0.7
    t = np.arange(0, 4001) * H
    e = np.where(t >= ts, 0.2 * np.exp(-(t - ts) / tau), 0.0)
    got = studies.settling_time(t, e, ts, 0.01)
    # the first sample at or after the exact crossing: within one macro step above it
    exact = tau * math.log(20.0)
    assert exact <= got < exact + H + 1e-12


def test_settling_time_is_nan_when_the_error_ends_outside_and_zero_when_never_outside():
    t = np.arange(0, 1001) * H
    assert math.isnan(studies.settling_time(t, np.full_like(t, 0.02), 1.0, 0.01))
    assert studies.settling_time(t, np.full_like(t, 0.005), 1.0, 0.01) == 0.0


def test_reaching_time_counts_from_the_step_and_ignores_the_first_three_widths():
    ts = 2.0
    t = np.arange(0, 2001) * H
    # the error leaves the band at ts and returns linearly at ts + 1.5 s
    e = np.where((t >= ts) & (t < ts + 1.5), 0.1, 0.0)
    assert studies.reaching_time(t, e, ts, 0.01) == pytest.approx(1.5, abs=H / 2)  # grid point
    # an error that stays in the band while the reference moves reaches it at once
    assert studies.reaching_time(t, np.zeros_like(t), ts, 0.01) == 0.0
    assert math.isnan(studies.reaching_time(t, np.where(t >= ts, 0.1, 0.0), ts, 0.01))


@pytest.mark.parametrize("step_time", [None, 20.0])
def test_running_metrics_of_a_long_record_are_the_bits_of_case_metrics(step_time):
    # 6001 samples: more than one accumulator block, so the block boundaries are exercised;
    # the observer feeds the same accumulator the same blocks as the batch form
    from foilcosim.observers import SYSTEM_SIGNALS, RunningMetrics
    from foilcosim.studies.case_metrics import case_settings, case_signals

    case = Case(stop=30.0, window_start=10.0, step_time=step_time)
    rng = np.random.default_rng(2)
    t = np.arange(6001) * H
    names = [c for c in SYSTEM_SIGNALS.columns().values() if c not in (None, "time")]
    names.append("plant.unused")
    data = {"time": t, **{n: 0.01 * rng.standard_normal(t.size) for n in names}}
    running = RunningMetrics(case_settings(case), case_signals(case))
    running.on_start(names, [None] * len(names))
    table = np.column_stack([data[n] for n in names])
    for k in range(t.size):
        running.on_sample(k, float(t[k]), table[k])
    running.on_end("ok")
    whole = studies.case_metrics(case, data)
    assert repr(running.result()) == repr(whole)


def test_rms_and_summarize_against_hand_values():
    assert studies.rms(np.array([3.0, -4.0])) == pytest.approx(math.sqrt(12.5), rel=1e-15)
    s = summarize([1.0, 2.0, 4.0, math.nan])  # NaN = a failed seed: not counted
    assert s["n"] == 3
    assert s["mean"] == pytest.approx(7.0 / 3.0, rel=1e-15)  # float rounding only
    assert s["std"] == pytest.approx(math.sqrt(7.0 / 3.0), rel=1e-14)  # sample std, ddof 1
    assert (s["min"], s["max"]) == (1.0, 4.0)
    # Student-t 95 % interval, s = sqrt(7/3); t_{0.975, 2} = 4.30265 (tables, 6 digits)
    half = 4.30265 * math.sqrt(7.0 / 3.0) / math.sqrt(3.0)
    assert (s["low"], s["high"]) == pytest.approx((7 / 3 - half, 7 / 3 + half), rel=1e-5)
    assert math.isnan(summarize([1.0])["std"])  # no spread from one seed
    assert math.isnan(summarize([1.0])["low"]) and math.isnan(summarize([1.0])["high"])
    assert summarize([])["n"] == 0


def test_table_csv_and_text(tmp_path):
    t = Table("title", ["a", "b"], [["x", 0.1234567891], [1, math.nan]])
    path = t.write_csv(tmp_path / "t.csv")
    assert path.read_text() == "a,b\nx,0.123457\n1,nan\n"
    assert t.to_text().splitlines()[0] == "title"


# ------------------------------------------------------------------------------------------
# cases
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, word",
    [({"controller": "pid"}, "controller"), ({"angle_deg": 400.0}, "angle_deg"),
     ({"seed": -1}, "seed"), ({"hs": -1.0}, "hs"), ({"stop": 5.0, "window_start": 5.0},
                                                     "window_start"),
     ({"ordering": "random"}, "ordering"), ({"extra_observers": (("a.b", {}),)}, "name")],
)
def test_case_rejects_bad_values_naming_the_field(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Case(**kwargs)


def test_case_is_picklable_and_describes_itself():
    c = Case("tsmc", 30.0, 1.5, 3, 10.0, window_start=2.0, overrides={"actuator.rate_limit": 1.0},
             extra_observers=(("obs_x", {"g_z": 5.0}),))
    assert pickle.loads(pickle.dumps(c)) == c
    assert "tsmc" in c.describe() and "seed=3" in c.describe()
    assert c.to_dict()["extra_observers"] == [["obs_x", {"g_z": 5.0}]]


def test_paper_numbers_are_the_published_ones():
    p = report.PAPER
    assert p["table3"]["rows"]["tsmc"][60] == 0.076  # paper Table 3
    assert p["table5"]["rows"]["afontsmc"][30] == 0.283  # paper Table 5 (FO-TSMC2)
    assert p["table6"]["rows"]["fotsmc"][150] == 0.319  # paper Table 6
    i = p["table2"]["g"].index((10.0, 12.0))
    assert p["table2"]["rows"][i] == (0.1858, 0.1586)  # paper Table 2
    assert p["convergence"]["case2"] == {"afontsmc": 2.8, "fotsmc": 3.1, "tsmc": 3.3}
    for key in ("table3", "table4", "table5", "table6"):
        assert sorted(p[key]["rows"]) == ["afontsmc", "fotsmc", "tsmc"]
        assert all(sorted(r) == [30, 60, 90, 120, 150] for r in p[key]["rows"].values())


def _write(path, columns, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows(rows)


SEEDS = range(5)


def _metrics_rows(values):
    """comparison/metrics.csv rows from {(variant, angle): [value per seed]} (every metric)."""
    from foilcosim.studies.comparison import SUMMARY_METRICS, ZONE_METRICS

    metrics = (*SUMMARY_METRICS, *ZONE_METRICS)
    rows = [[v, v, angle, seed, "ok", *([x[seed]] * len(metrics))]
            for (v, angle), x in values.items() for seed in SEEDS]
    return ["variant", "controller", "angle_deg", "seed", "status", *metrics], rows


def _constructed(fotsmc_60, tsmc_factor=lambda s: 2.0 + 0.01 * s):
    """Per-seed values with a large seed-to-seed spread (a rough sea is rough for everyone):
    AFONTSMC a_s = 0.02 (1 + 0.5 s); FOTSMC a_s + 0.003 (+-0.0005 by seed) at 30 deg and
    fotsmc_60(s, a_s) at 60 deg; TSMC a_s * tsmc_factor(s)."""
    values = {}
    for angle in (30.0, 60.0):
        a = [0.02 * (1.0 + 0.5 * s) for s in SEEDS]
        f = [x + 0.003 + 0.0005 * (-1) ** s for s, x in zip(SEEDS, a, strict=True)]
        if angle == 60.0:
            f = [fotsmc_60(s, x) for s, x in zip(SEEDS, a, strict=True)]
        values[("afontsmc", angle)] = a
        values[("fotsmc", angle)] = f
        values[("tsmc", angle)] = [x * tsmc_factor(s) for s, x in zip(SEEDS, a, strict=True)]
    return values


@pytest.mark.parametrize("fotsmc_60, holds", [
    (lambda s, a: a + 0.002 + 0.0005 * (-1) ** s, True),  # A - F below 0 on every seed
    (lambda s, a: a - 0.002 + 0.0005 * (-1) ** s, False),  # A - F above 0: FOTSMC better
    (lambda s, a: a + 0.004 * (-1) ** s, report.UNDECIDED),  # sign flips by seed: contains 0
])
def test_ordering_claim_is_decided_by_the_paired_interval(tmp_path, fotsmc_60, holds):
    # The seed-to-seed spread of the means (0.02 to 0.06) is far larger than the differences,
    # so only the pairing over common seeds can decide; the 60 deg cell decides the claim.
    _write(tmp_path / "comparison" / "metrics.csv", *_metrics_rows(_constructed(fotsmc_60)))
    claims = report.check_claims(tmp_path)
    first = claims[0]
    assert first["claim"].startswith("AFONTSMC < FOTSMC < TSMC in heave RMSE")
    assert first["holds"] is holds
    header, rows = first["table"]
    assert header == ["difference", "30 deg", "60 deg"] and rows[0][0] == "AFONTSMC - FOTSMC"
    assert rows[0][1].endswith("mm (TRUE)")  # 30 deg: A - F = -3 mm +- 0.5 mm over seeds
    if holds is report.UNDECIDED:
        assert "undecided: AFONTSMC - FOTSMC at 60 deg" in first["evidence"]
    assert first["paper"] is True  # the paper's own Table 3 is strictly ordered
    assert any(c["holds"] is None for c in claims)  # the studies not run are 'not measured'


@pytest.mark.parametrize("spread, holds", [
    (0.0005, False),  # A - F = 2 -+ 0.5 mm: above 0 at 95 % and at 1 - 0.05/6
    (0.001, report.UNDECIDED),  # 2 -+ 1 mm: above 0 at 95 % ([0.44, 3.16] mm), not at 99.17 %
])
def test_a_false_cell_needs_its_interval_at_the_bonferroni_level(tmp_path, spread, holds):
    # 3 pairs x 2 angles = 6 cells; only A - F at 60 deg is not TRUE, its 95 % interval above 0
    values = _constructed(lambda s, a: a - 0.002 + spread * (-1) ** s)
    _write(tmp_path / "comparison" / "metrics.csv", *_metrics_rows(values))
    first = report.check_claims(tmp_path)[0]
    assert first["holds"] is holds
    cell = first["table"][1][0][2]  # AFONTSMC - FOTSMC at 60 deg: the 95 % interval printed
    low = float(cell.split("[")[1].split(",")[0])
    assert low > 0.0 and cell.endswith("mm (FALSE)" if holds is False else "mm (undecided)")
    note = "FALSE needs the interval at 1 - 0.05/m (Bonferroni, m = 6: 99.17 %) above 0"
    assert first["note"] == note and first["evidence"].endswith(note)


@pytest.mark.parametrize("factor, holds", [
    (lambda s: 3.0 + 0.1 * (-1) ** s, True),  # per-seed ratio 2.9-3.1: inside [2, 4]
    (lambda s: 1.5 + 0.1 * (-1) ** s, False),  # 1.4-1.6: wholly below 2
    (lambda s: 2.0 + 1.5 * (-1) ** s, report.UNDECIDED),  # 0.5 or 3.5: the interval spans 2
])
def test_ratio_claim_is_decided_by_the_interval_of_the_per_seed_ratio(tmp_path, factor, holds):
    values = _constructed(lambda s, a: a + 0.003, factor)
    _write(tmp_path / "comparison" / "metrics.csv", *_metrics_rows(values))
    ratio = next(c for c in report.check_claims(tmp_path)
                 if c["claim"].startswith("TSMC/AFONTSMC heave RMSE ratio"))
    assert ratio["holds"] is holds
    assert ratio["paper"] is False  # the paper's Table 3 ratios average 1.94


def test_verdict_helpers_combine_cells_and_ranges():
    from foilcosim.report import claims
    from foilcosim.statistics import mean_interval

    assert claims.combine([True, True]) is True
    assert claims.combine([True, claims.UNDECIDED]) is claims.UNDECIDED
    assert claims.combine([claims.UNDECIDED, False, True]) is False
    assert claims.combine([]) is claims.UNDECIDED
    v, diff = claims.less({"0": 1.0, "1": 2.0, "2": 3.0}, {"0": 1.5, "1": 2.4, "2": 3.6})
    assert v is True and diff.n == 3 and diff.high < 0.0
    v, _ = claims.less({"0": 1.0}, {"0": 2.0})  # one pair: no interval
    assert v is claims.UNDECIDED
    # a - b = 0.4, 0.55, 0.25 (mean 0.4, s = 0.15): above 0 at 95 % (t_{0.975, 2} = 4.30:
    # [0.027, 0.773]), not at 1 - 0.05/2 (t_{0.9875, 2} = 6.21: [-0.137, 0.937]): FALSE in a
    # claim of 1 cell, undecided in a claim of 2
    a, b = {"0": 1.4, "1": 2.55, "2": 3.25}, {"0": 1.0, "1": 2.0, "2": 3.0}
    assert claims.less(a, b)[0] is False and claims.less(a, b, 1)[0] is False
    v, diff = claims.less(a, b, 2)
    assert v is claims.UNDECIDED and diff.level == 0.95 and diff.low > 0.0
    assert claims.family_note(1) == ""
    assert claims.in_range(mean_interval([2.9, 3.0, 3.1]), 2.0, 4.0) is True
    assert claims.in_range(mean_interval([4.5, 4.6, 4.7]), 2.0, 4.0) is False
    assert claims.in_range(mean_interval([1.0, 3.0, 5.0]), 2.0, 4.0) is claims.UNDECIDED


def test_settling_claim_of_all_zero_times_is_not_comparable(tmp_path):
    cols = ["case", "controller", "seed", "status", "settle_time", "settle_time_2pct"]
    rows = [["case1/waves", c, s, "ok", 0.0, 0.0] for c in ("afontsmc", "fotsmc", "tsmc")
            for s in SEEDS]
    rows += [["case1/calm_setpoint", c, s, "ok", t + 0.01 * s, t + 0.01 * s]
             for c, t in (("afontsmc", 1.0), ("fotsmc", 1.5), ("tsmc", 2.0)) for s in SEEDS]
    _write(tmp_path / "tracking" / "metrics.csv", cols, rows)
    claims = {c["claim"]: c for c in report.check_claims(tmp_path)}
    got = {k: c["holds"] for k, c in claims.items()}
    tie = claims["case1, waves: settling time (5 % band) AFONTSMC < FOTSMC < TSMC"]
    assert tie["holds"] == report.NOT_COMPARABLE and tie["note"] == ""  # no cell decided it
    assert got["case1, calm_setpoint: settling time (2 % band) AFONTSMC < FOTSMC < TSMC"] is True


def test_no_margin_criterion_remains():
    assert set(report.CLAIM_CRITERIA) == {"ratio_range"}


# ------------------------------------------------------------------------------------------
# through the FMUs
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_results(fmu_dir, tmp_path_factory):
    """All the studies on a 2 s horizon (quick settings, 2 seeds, 60 deg), both cores."""
    out = tmp_path_factory.mktemp("studies")
    settings = StudySettings.quick_settings(out, fmu_dir, jobs=2)
    settings.stop, settings.window_start = 2.0, 0.5
    settings.seeds = (0, 1)  # two seeds: the tables' intervals and the paired claims exist
    outputs = {name: fn(settings) for name, fn in studies.STUDY_FUNCTIONS.items()}
    return out, settings, outputs


@pytest.mark.fmu
def test_case_system_wires_the_extra_observers_like_the_loop_observer(fmu_dir):
    case = studies.observer_cases(StudySettings.quick_settings("/tmp", fmu_dir))[0]
    system, options = studies.case_system(case, fmu_dir)
    names = system.component_names
    assert names[:5] == ["reference", "plant", "sensor", "estimator", "observer"]
    assert names[5:14] == [n for n, _ in case.extra_observers]  # right after 'observer'
    loop_inputs = sorted((c.start_element, c.start_connector, c.end_connector)
                         for c in system.connections if c.end_element == "observer")
    for name, params in case.extra_observers:
        inputs = sorted((c.start_element, c.start_connector, c.end_connector)
                        for c in system.connections if c.end_element == name)
        assert inputs == loop_inputs
        assert not [c for c in system.connections if c.start_element == name]  # drives nothing
        values = system.parameter_sets[name].values
        assert all(values[k][1] == v for k, v in params.items())
        assert f"{name}.dhat_z" in options.record


@pytest.mark.fmu
def test_setpoint_cases_drop_only_the_reference_derivative_connections(fmu_dir):
    ff, _ = studies.case_system(Case(stop=1.0, window_start=0.0, step_time=0.5), fmu_dir)
    sp, _ = studies.case_system(Case(stop=1.0, window_start=0.0, step_time=0.5,
                                     feedforward=False), fmu_dir)
    dropped = set(ff.connections) - set(sp.connections)
    assert {c.start_connector for c in dropped} == set(studies.FEEDFORWARD)
    assert {c.end_element for c in dropped} == {"controller", "observer"}
    assert set(sp.connections) < set(ff.connections)


@pytest.mark.fmu
def test_extra_observer_with_the_loop_gain_equals_the_loop_observer_bit_for_bit(short_results):
    _, _, outputs = short_results
    s = outputs["observer"].results[0].series
    for chan in ("dhat_z", "dhat_theta"):
        assert np.array_equal(s[f"obs_g10_12.{chan}"], s[f"observer.{chan}"])  # same signals
        # and the test can fail: a different gain gives a different estimate
        assert not np.array_equal(s[f"obs_g2_12.{chan}"] if chan == "dhat_z"
                                  else s[f"obs_g10_5.{chan}"], s[f"observer.{chan}"])


@pytest.mark.fmu
def test_run_cases_is_independent_of_workers_and_reports_a_failure_with_its_case(fmu_dir):
    cases = [
        Case("tsmc", 90.0, 1.5, 1, 1.0, window_start=0.2),
        Case("afontsmc", 30.0, 1.0, 2, 1.0, window_start=0.2,
             overrides={"actuator.limit_fore": 5.0}),  # outside the FMU's range: fails
        Case("fotsmc", 150.0, 2.0, 3, 1.0, window_start=0.2),
    ]
    serial = studies.run_cases(cases, fmu_dir, jobs=1)
    parallel = studies.run_cases(cases, fmu_dir, jobs=2)
    assert [r.case for r in parallel] == cases  # input order, whatever finished first
    assert [r.status for r in parallel] == ["ok", "error", "ok"]
    for a, b in zip(serial, parallel, strict=True):
        assert a.metrics.keys() == b.metrics.keys()
        assert all(a.metrics[k] == b.metrics[k] or (math.isnan(a.metrics[k])
                                                   and math.isnan(b.metrics[k]))
                   for k in a.metrics)  # bit-identical: a run is a pure function of its case
    err = parallel[1].error
    assert "'actuator'" in err and "t = 0.0" in err and "limit_fore" in err
    assert math.isnan(parallel[1].metrics["heave_rmse"])


@pytest.mark.fmu
def test_studies_write_their_tables_and_the_report_contains_every_table(short_results):
    out, _, outputs = short_results
    expected = {
        "observer": ["table2.csv", "fndob_vs_dob.csv", "metrics.csv", "series_seed0.csv",
                     "fig3_disturbance_force.png", "fig6_error_moment.png"],
        "comparison": ["table3_heave_rmse.csv", "table4_heave_mean_abs.csv",
                       "table5_pitch_rmse.csv", "table6_pitch_mean_abs.csv", "flaps.csv",
                       "summary.csv", "state.csv", "fig7_z.png", "fig13_heave_rmse.png"],
        "tracking": ["convergence.csv", "metrics.csv", "fig15_tracking_case1.png"],
        "saturation": ["saturation.csv", "summary.csv", "saturation_step.png"],
    }
    for study, files in expected.items():
        assert not outputs[study].failures, outputs[study].failures
        for name in files:
            assert (out / "paper" / study / name).is_file(), f"{study}/{name}"
    table2 = list(csv.DictReader(open(out / "paper" / "observer" / "table2.csv")))
    assert len(table2) == 8  # the eight gains of paper Table 2
    for study, name, columns in (
        ("comparison", "table3_heave_rmse.csv", ["60deg_mean", "60deg_low", "60deg_high",
                                                  "60deg_n"]),
        ("comparison", "summary.csv", ["n", "mean", "low", "high"]),
        ("comparison", "flaps.csv", ["seeds", "flap_fore_rate_rms_low"]),
        ("comparison", "state.csv", ["est_z_rmse_mean", "est_theta_dot_rmse_high"]),
        ("comparison", "variants.csv", ["heave_rmse_mean", "heave_rmse_high"]),
        ("observer", "table2.csv", ["force_rmse_low", "moment_rmse_high"]),
        ("tracking", "convergence.csv", ["settle_time_n", "settle_time_low", "reach_high"]),
        ("saturation", "saturation.csv", ["n", "heave_rmse_low", "pitch_rmse_high"]),
    ):
        rows = list(csv.DictReader(open(out / "paper" / study / name)))
        for col in columns:  # two seeds: every interval is a number
            assert col in rows[0] and math.isfinite(float(rows[0][col])), (name, col)
    path = report.write_report(out, compare_wall_time=1.0)
    text = path.read_text()
    for heading in ("Claims of the paper", "Run settings", "**Table 2**", "**Table 3**",
                    "**Table 4**", "**Table 5**", "**Table 6**", "Flaps (chattering)",
                    "Tracking (Figs 15-16)", "Saturation-active", "76.00", "0.1858",
                    "Regularised zones", "Controller variants", "Pitch-disturbance",
                    "What the control law reads", "servo rate limit [deg/s]"):
        assert heading in text, heading
    assert "not measured" not in text  # every claim measured on these results
    assert "**AFONTSMC < FOTSMC < TSMC in heave RMSE at every angle (paired over seeds)**" in text
    assert "| AFONTSMC - TSMC | " in text  # the paired intervals per angle
    assert re.search(r"\| AFONTSMC \| ours, paper \| [0-9.]+ \[[0-9.e-]+, [0-9.e-]+\] \|", text)
    assert "paper/observer/fig3_disturbance_force.png" in text


def test_attribution_cases_are_the_parts_on_paper_and_the_changes_on_physical():
    from foilcosim.studies.attribution import CHANGES, PARTS, attribution_cases

    settings = StudySettings.quick_settings("/tmp")
    cases = attribution_cases(settings)
    parts = [c for c in cases if c.tag in PARTS]
    changes = [c for c in cases if c.tag in CHANGES]
    assert len(parts) == 3 * len(PARTS) and {c.scenario for c in parts} == {"paper"}
    estimator = next(c for c in parts if c.tag == "sensor + estimator only").overrides
    assert estimator["estimator.enabled"] is True and "sensor.noise_z" in estimator
    assert "estimator.enabled" not in next(c for c in parts if c.tag == "raw sensor only").overrides
    assert {c.scenario for c in changes} == {"physical"}
    # the servo excess only for the one controller with a compensator
    assert [c.controller for c in changes if c.tag == "physical, servo excess"] == ["afontsmc"]


@pytest.mark.fmu
def test_attribution_writes_every_part_and_change(short_results):
    out, _, outputs = short_results
    assert not outputs["attribution"].failures, outputs["attribution"].failures
    rows = list(csv.DictReader(open(out / "paper" / "attribution" / "attribution.csv")))
    assert {(r["part"], r["controller"]) for r in rows} >= {
        ("raw sensor only", "TSMC"), ("sensor + estimator only", "AFONTSMC"),
        ("physical, shared pitch zone", "FOTSMC"), ("physical, servo excess", "AFONTSMC")}


@pytest.mark.fmu
@pytest.mark.parametrize("kind", ["tsmc", "afontsmc"])
def test_fmi_metrics_equal_the_in_process_loop_metrics(fmu_dir, kind):
    # The same definition on the two runners' records. The FMI run reproduces the in-process
    # trajectories (tests/system/test_fmi_matches_in_process.py); 1e-9 relative bounds what a
    # trajectory difference at that test's tolerance can do to a mean over the window.
    from foilsim.closed_loop import LoopOptions, metrics, run_closed_loop

    case = Case(controller=kind, stop=2.0, window_start=0.5)
    fmi = studies.case_metrics(case, studies.simulate_case(case, fmu_dir))
    loop = metrics(run_closed_loop(LoopOptions(controller=kind, stop_time=2.0)), 0.5)
    shared = [k for k in loop if not math.isnan(loop[k])]
    assert {"heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "obs_force_rmse"} <= set(shared)
    for k in shared:
        assert fmi[k] == pytest.approx(loop[k], rel=1e-9, abs=1e-300), k


@pytest.mark.fmu
def test_a_known_lost_control_time(fmu_dir):
    # the craft starts beyond its pitch envelope (theta0 = 0.3 rad > max_pitch = 0.2 rad): the
    # plant refuses the first macro step, the one from t0 = 2 s, so lost_control_time = t0
    from foilcosim.studies.runner import run_case

    case = Case(start=2.0, stop=3.0, window_start=2.0,
                overrides={"plant.theta0": 0.3, "plant.max_pitch": 0.2})
    r = run_case(case, fmu_dir)
    assert r.status == "lost_control" and "pitch" in r.error
    assert r.metrics["lost_control_time"] == 2.0
    assert all(math.isnan(v) for k, v in r.metrics.items() if k != "lost_control_time")
