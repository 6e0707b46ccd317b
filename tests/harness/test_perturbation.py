"""The perturbation study: its cases, the chaos rule, the claims across variants, end to end."""

from __future__ import annotations

import csv
import json
import math

import pytest

from foilcosim import report
from foilcosim.report.sections import SECTIONS
from foilcosim.studies import CASE_BUILDERS, STUDIES, STUDY_FUNCTIONS, Case, StudySettings
from foilcosim.studies.cases import CaseResult
from foilcosim.studies.perturbation import (
    CHAOS_THRESHOLD,
    PERTURBATION_SEEDS,
    PERTURBATIONS,
    Z0_OFFSET,
    across,
    change_table,
    chaotic_controllers,
    claims_tables,
    is_chaotic,
    median_max,
    perturbation_cases,
    plant_internal_step,
    relative_change,
)

SENSOR_PERIODS = (0.01, 0.05)  # [s] the 'physical' sensor's theta/rates and height periods


# ------------------------------------------------------------------------------------------
# cases
# ------------------------------------------------------------------------------------------
def test_internal_step_is_the_largest_step_up_to_1ms_dividing_the_macro_step():
    assert plant_internal_step(0.005) == 1e-3  # exactly the plant's default: same runs as
    assert plant_internal_step(0.010) == 1e-3  # the comparison's at 5 ms
    assert plant_internal_step(0.0025) == 0.0025 / 3
    assert plant_internal_step(0.0005) == 0.0005  # a step below 1 ms is its own RK4 step
    for h in (0.0025, 0.005, 0.010, 0.004, 0.0015):
        n = h / plant_internal_step(h)
        assert abs(n - round(n)) <= 1e-9 * n  # the FMU's fixed-step guard accepts it
        assert plant_internal_step(h) <= 1e-3
        assert round(n) == math.ceil(h / 1e-3 - 1e-9)  # and no larger step divides h
    with pytest.raises(ValueError, match="perturbation"):
        plant_internal_step(0.0)


def test_cases_are_the_three_controllers_under_four_variants_on_the_first_seeds():
    settings = StudySettings(seeds=tuple(range(10)), scenario="physical")
    cases = perturbation_cases(settings)
    assert len(cases) == 4 * 3 * PERTURBATION_SEEDS
    assert {c.seed for c in cases} == set(range(PERTURBATION_SEEDS))
    assert [c.tag for c in cases[::3 * PERTURBATION_SEEDS]] == list(PERTURBATIONS)
    by_tag = {}
    for c in cases:
        by_tag.setdefault(c.tag, []).append(c)
        assert (c.angle_deg, c.hs, c.scenario, c.step_time) == (60.0, 1.5, "physical", None)
        assert (c.stop, c.window_start) == (30.0, 10.0)  # the comparison's horizon and window
        internal = c.overrides["plant.internal_step"]
        assert internal == plant_internal_step(c.step)
        for period in SENSOR_PERIODS:  # the sensor samples on the macro-step grid
            assert abs(period / c.step - round(period / c.step)) < 1e-9
    assert {c.controller for c in by_tag["base"]} == {"tsmc", "fotsmc", "afontsmc"}
    assert {(c.step, c.overrides["plant.z0"]) for c in by_tag["base"]} == {(0.005, 0.0)}
    assert {(c.step, c.overrides["plant.z0"]) for c in by_tag["z0"]} == {(0.005, Z0_OFFSET)}
    assert {(c.step, c.overrides["plant.z0"]) for c in by_tag["h2.5ms"]} == {(0.0025, 0.0)}
    assert {(c.step, c.overrides["plant.z0"]) for c in by_tag["h10ms"]} == {(0.010, 0.0)}
    assert {c.overrides["plant.internal_step"] for c in by_tag["h2.5ms"]} == {0.0025 / 3}


def test_the_study_is_registered_and_has_a_report_section():
    assert "perturbation" in STUDIES
    assert CASE_BUILDERS["perturbation"] is perturbation_cases
    assert "perturbation" in STUDY_FUNCTIONS
    assert "perturbation" in {s for s, _, _ in SECTIONS}


# ------------------------------------------------------------------------------------------
# the rule and the claims on constructed numbers
# ------------------------------------------------------------------------------------------
def test_relative_change_counts_a_lost_run_as_infinite_and_two_lost_runs_as_missing():
    assert relative_change(2.0, 2.5) == 0.25
    assert relative_change(2.0, 1.5) == 0.25
    assert relative_change(2.0, math.nan) == math.inf
    assert relative_change(math.nan, 2.0) == math.inf
    assert math.isnan(relative_change(math.nan, math.nan))
    assert median_max([0.1, math.nan, 0.3, 0.2]) == (0.2, 0.3)
    assert median_max([0.1, math.inf, 0.2]) == (0.2, math.inf)
    assert all(math.isnan(x) for x in median_max([math.nan]))


def test_chaos_rule_on_constructed_medians():
    smooth = {"tsmc": 1e-10, "fotsmc": 3e-11, "afontsmc": 7e-10}
    assert not is_chaotic(smooth)
    assert not is_chaotic({**smooth, "afontsmc": CHAOS_THRESHOLD})  # 'exceeds': strict
    assert is_chaotic({**smooth, "tsmc": 0.02})  # one controller is enough
    assert is_chaotic({**smooth, "fotsmc": math.inf})  # a run lost control in one variant only
    assert not is_chaotic({"tsmc": math.nan})  # no pair of runs: no evidence
    assert chaotic_controllers({**smooth, "tsmc": 0.02, "afontsmc": 0.5}) == ["tsmc",
                                                                              "afontsmc"]
    assert chaotic_controllers(smooth) == []


def test_across_needs_the_same_decided_verdict_under_every_variant():
    assert across(["a < b"] * 4) == "holds: a < b"
    assert across(["a > b"] * 4) == "holds: a > b"
    assert across(["undecided"] * 4) == "undecided throughout"
    assert across(["a < b", "a < b", "undecided", "a < b"]) == "changes"
    assert across(["a < b", "a < b", "a < b", "a > b"]) == "changes"


def _result(ctrl: str, variant: str, seed: int, heave: float, pitch: float) -> CaseResult:
    case = Case(controller=ctrl, seed=seed, tag=variant)
    status = "lost_control" if math.isnan(heave) else "ok"
    return CaseResult(case, status, {"heave_rmse": heave, "pitch_rmse": pitch,
                                     "flap_fore_rate_rms": 1.0, "flap_aft_rate_rms": 1.0})


def _groups(values):
    """values: (ctrl, variant) -> [(heave, pitch) per seed 0, 1, 2]."""
    groups = {}
    for (ctrl, variant), per_seed in values.items():
        groups[(variant, ctrl)] = [_result(ctrl, variant, s, h, p)
                                   for s, (h, p) in enumerate(per_seed)]
    return groups


def test_change_table_and_claims_on_constructed_runs():
    base = {"tsmc": [(1.0, 1.0), (2.0, 2.0), (4.0, 4.0)],
            "fotsmc": [(2.0, 1.5), (3.0, 2.5), (5.0, 4.5)],
            "afontsmc": [(0.5, 3.0), (1.5, 4.0), (3.5, 6.0)]}
    values = {}
    for ctrl, runs in base.items():
        values[(ctrl, "base")] = runs
        values[(ctrl, "h2.5ms")] = runs
        values[(ctrl, "h10ms")] = runs
        values[(ctrl, "z0")] = runs
    # AFONTSMC's z0 runs: +10 %, +30 %, one lost; its pitch ordering against TSMC flips at 10 ms
    values[("afontsmc", "z0")] = [(0.55, 3.0), (1.95, 4.0), (math.nan, 6.0)]
    values[("afontsmc", "h10ms")] = [(0.5, 0.5), (1.5, 1.5), (3.5, 3.0)]
    table, chaos = change_table(_groups(values), (0, 1, 2))
    assert chaos["tsmc"] == 0.0 and chaos["fotsmc"] == 0.0
    assert chaos["afontsmc"] == pytest.approx(0.3)  # median of 0.1, 0.3, inf
    assert is_chaotic(chaos)
    rows = {(r[0], r[1], r[2]): r for r in table.rows}
    r = rows[("AFONTSMC", "z0", "heave_rmse")]
    assert r[3] == 2 and r[5] == math.inf  # two pairs for the mean change, the lost run is max
    assert r[6] == pytest.approx(0.25)  # mean of +0.05 and +0.45 m
    _, wide = claims_tables(_groups(values))
    held = {(w[0], w[1], w[2]): w[-1] for w in wide.rows}
    # FOTSMC - TSMC in heave: +1 on every seed (no spread): decided 'a > b' under all four
    assert held[("FOTSMC", "TSMC", "heave_rmse")] == "holds: a > b"
    # AFONTSMC - TSMC in pitch: +2 under base, -0.5/-0.5/-1 at 10 ms: the verdict changes
    assert held[("AFONTSMC", "TSMC", "pitch_rmse")] == "changes"


# ------------------------------------------------------------------------------------------
# end to end through the FMUs
# ------------------------------------------------------------------------------------------
@pytest.mark.fmu
def test_perturbation_study_end_to_end_and_its_report_section(fmu_dir, tmp_path):
    settings = StudySettings.quick_settings(tmp_path, fmu_dir, jobs=2)
    settings.seeds, settings.stop, settings.window_start = (0, 1), 1.0, 0.2
    output = STUDY_FUNCTIONS["perturbation"](settings)
    assert not output.failures, output.failures
    assert len(output.results) == 4 * 3 * 2
    folder = tmp_path / "paper" / "perturbation"
    for name in ("metrics.csv", "changes.csv", "claims.csv", "claims_across.csv",
                 "run_info.json"):
        assert (folder / name).is_file(), name
    info = json.loads((folder / "run_info.json").read_text())
    assert info["settings"]["seeds"] == [0, 1]
    assert info["variants"]["h2.5ms"]["internal_step_s"] == 0.0025 / 3
    # the 'paper' loop contracts: a 1e-12 m offset moves heave RMSE by round-off only
    changes = list(csv.DictReader(open(folder / "changes.csv")))
    z0 = [float(r["max_rel"]) for r in changes
          if r["variant"] == "z0" and r["metric"] == "heave_rmse"]
    assert len(z0) == 3 and max(z0) < 1e-6
    assert info["chaotic"] is False and info["chaotic_controllers"] == []
    # and a different step is a different run (the test can see a change)
    h10 = [float(r["max_rel"]) for r in changes
           if r["variant"] == "h10ms" and r["metric"] == "heave_rmse"]
    assert min(h10) > 1e-6
    text = report.write_report(tmp_path).read_text()
    for phrase in ("### Perturbations", "'paper' is **not chaotic**", "Claims across the "
                   "perturbations", "## Which loop is chaotic", "h = 2.5 ms (h = 2.5 ms, plant "
                   "RK4 step 0.8333 ms)", "Why a run moves"):
        assert phrase in text, phrase
