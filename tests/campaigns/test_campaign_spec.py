"""Campaign specs: TOML -> cases, the axis mappings, case keys and the errors naming the key."""

from __future__ import annotations

import math

import pytest

from foilcosim.campaigns.spec import (
    NOISE_REFERENCE,
    SpecError,
    case_key,
    load_spec,
    parse_spec,
)
from foilcosim.fmubuild import ROOT
from foilcosim.studies.cases import Case
from foilcosim.studies.parameters import DEG

EXAMPLES = ROOT / "examples"


def test_quick_example_is_small_and_ordered():
    spec = load_spec(EXAMPLES / "campaign_quick.toml")
    assert spec.name == "quick"
    assert len(spec.cases) <= 20
    assert len({cc.key for cc in spec.cases}) == len(spec.cases)
    assert [cc.index for cc in spec.cases] == list(range(len(spec.cases)))
    # seeds innermost: the first cases are one cell's seeds
    assert [cc.axes["seed"] for cc in spec.cases[:3]] == [0, 1, 2]
    assert {cc.axes["variant"] for cc in spec.cases[:3]} == {"tsmc"}
    assert spec.axes[-1] == "seed" and "seed" not in spec.cell_axes


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("campaign_*.toml")))
def test_every_example_parses(name):
    spec = load_spec(EXAMPLES / name)
    assert spec.cases and spec.metrics


def test_case_key_is_stable_and_distinguishes_cases():
    a, b = Case(seed=1, overrides={"plant.perturbation": 0.0}), Case(seed=1)
    assert case_key(a) == case_key(Case(seed=1, overrides={"plant.perturbation": 0.0}))
    assert case_key(a) != case_key(b) != case_key(Case(seed=2))
    assert len(case_key(a)) == 16


def test_named_axes_become_overrides():
    spec = parse_spec({
        "fixed": {"stop": 2.0, "window_start": 0.5, "overrides": {"plant.internal_step": 0.001}},
        "axes": {"variant": ["fotsmc_nocomp"], "perturbation": [0.0], "noise_scale": [2.0],
                 "delay": [0.01], "rate_limit": [30], "servo_lag": [0.05],
                 "override": {"controller.alpha": [0.6, 0.9]}, "seed": [7]},
    })
    assert len(spec.cases) == 2
    cc = spec.cases[1]
    ov = cc.case.overrides
    assert cc.case.controller == "fotsmc" and cc.case.tag == "fotsmc_nocomp"
    assert ov["controller.variant"] == 1  # from the variant
    assert ov["plant.internal_step"] == 0.001 and ov["plant.perturbation"] == 0.0
    for c in ("z", "theta", "z_dot", "theta_dot"):
        assert ov[f"sensor.noise_{c}"] == pytest.approx(2.0 * NOISE_REFERENCE[c], rel=1e-15)
        assert ov[f"sensor.delay_{c}"] == 2  # 10 ms at the 5 ms macro step (paper scenario)
    assert ov["actuator.rate_limit"] == pytest.approx(30 * DEG, rel=1e-15)
    assert ov["actuator.time_constant"] == 0.05 and ov["controller.alpha"] == 0.9
    assert cc.case.seed == 7 and cc.case.stop == 2.0
    assert spec.axes == ("variant", "controller", "scenario", "angle", "hs", "perturbation",
                         "noise_scale", "delay", "rate_limit", "servo_lag", "controller.alpha",
                         "seed")
    assert math.isclose(cc.axes["rate_limit"], 30.0)


def test_delay_in_the_physical_scenario_uses_each_channel_period():
    spec = parse_spec({"axes": {"scenario": ["physical"], "delay": [0.05]}})
    ov = spec.cases[0].case.overrides
    assert ov["sensor.delay_z"] == 1 and ov["sensor.delay_theta"] == 5  # 50 ms and 10 ms periods


def test_custom_variant():
    spec = parse_spec({
        "variants": {"no_aw": {"base": "afontsmc", "overrides": {"controller.antiwindup": False},
                               "label": "AFONTSMC w/o anti-windup"}},
        "axes": {"variant": ["afontsmc", "no_aw"]},
    })
    assert [cc.case.overrides for cc in spec.cases] == [{}, {"controller.antiwindup": False}]
    assert spec.variants["no_aw"][2] == "AFONTSMC w/o anti-windup"


def test_matched_estimator_is_told_the_case_sensor():
    """``[fixed] estimator = "matched"``: the StateEstimator on, its channel settings those of
    the case's sensor (noise scale, delay in samples, the scenario's quant/period), noise at
    least MATCHED_NOISE_FLOOR x the physical noise; explicit estimator overrides win."""
    from foilcosim.campaigns.spec import MATCHED_NOISE_FLOOR
    from foilcosim.scenarios import scenario_parameters

    spec = parse_spec({"fixed": {"estimator": "matched", "overrides": {
        "estimator.disturbance_walk_heave": 1.0}}, "axes": {
        "scenario": ["paper"], "noise_scale": [0.0, 2.0], "delay": [0.0, 0.02]}})
    assert spec.estimator == "matched" and "estimator" not in spec.axes
    by = {(cc.axes["noise_scale"], cc.axes["delay"]): cc.case.overrides for cc in spec.cases}
    for (scale, delay), ov in by.items():
        assert ov["estimator.enabled"] is True
        assert ov["estimator.disturbance_walk_heave"] == 1.0  # the explicit override kept
        for c in ("z", "theta", "z_dot", "theta_dot"):
            assert ov[f"estimator.delay_{c}"] == ov[f"sensor.delay_{c}"] == round(delay / 0.005)
            assert ov[f"estimator.period_{c}"] == 0.0 and ov[f"estimator.quant_{c}"] == 0.0
            told = max(scale, MATCHED_NOISE_FLOOR) * NOISE_REFERENCE[c]
            assert ov[f"estimator.noise_{c}"] == pytest.approx(told, rel=1e-15)
    # in the physical scenario the matched estimator is the scenario's own estimator
    spec = parse_spec({"fixed": {"estimator": "matched", "scenario": "physical"}})
    ov = spec.cases[0].case.overrides
    own = scenario_parameters("physical")["estimator"]
    assert {k.split(".", 1)[1]: v for k, v in ov.items()} == {
        k: own.get(k, v) for k, v in {k.split(".", 1)[1]: v for k, v in ov.items()}.items()}
    assert set(own) <= {k.split(".", 1)[1] for k in ov}
    # the default leaves the estimator to the scenario: no estimator override
    plain = parse_spec({"axes": {"noise_scale": [1.0]}}).cases[0].case.overrides
    assert not any(k.startswith("estimator.") for k in plain)


@pytest.mark.parametrize("data, words", [
    ({"fixed": {"estimator": "kalman"}}, ["fixed.estimator", "'kalman'", "matched", "scenario"]),
    ({"axes": {"estimator": ["matched"]}}, ["axes.estimator", "[fixed]"]),
    ({"axes": {"variant": ["pid"]}}, ["axes.variant", "'pid'", "afontsmc"]),
    ({"axes": {"scenario": ["ocean"]}}, ["axes.scenario", "paper", "physical"]),
    ({"axes": {"angle": [400]}}, ["axes.angle", "[0, 360]"]),
    ({"axes": {"hs": []}}, ["axes.hs", "non-empty list"]),
    ({"axes": {"hs": [1.0, 1.0]}}, ["axes.hs", "distinct"]),
    ({"axes": {"seed": 0}}, ["axes.seed", "count"]),
    ({"axes": {"seed": [-1]}}, ["axes.seed", "-1"]),
    ({"axes": {"sea": [1]}}, ["axes", "'sea'", "noise_scale"]),
    ({"axes": {"override": {"alpha": [0.5]}}}, ["axes.override", "'alpha'", "component.variable"]),
    ({"axes": {"delay": [0.003]}}, ["axes.delay", "'z'", "0.005"]),
    ({"axes": {"scenario": ["physical"], "delay": [0.01]}}, ["axes.delay", "'z'", "0.05"]),
    ({"fixed": {"stop": -1}}, ["fixed.stop"]),
    ({"fixed": {"stop": 5.0, "window_start": 5.0}}, ["window_start"]),
    ({"fixed": {"angle": 30}, "axes": {"angle": [30]}}, ["fixed.angle", "also"]),
    ({"fixed": {"stopp": 1}}, ["fixed", "'stopp'", "window_start"]),
    ({"campaign": {"metrics": ["rmse"]}}, ["campaign.metrics", "'rmse'", "heave_rmse"]),
    ({"variants": {"x": {"base": "pid"}}}, ["variants.x.base", "'pid'"]),
    ({"variants": {"tsmc": {"base": "tsmc"}}}, ["variants.tsmc", "already"]),
    ({"axes": {"perturbation": [0.1], "override": {"plant.perturbation": [0.0, 0.2]}}},
     ["same run", "duplicate"]),
    ({"job": {}}, ["top level", "'job'"]),
])
def test_errors_name_the_key_and_the_allowed_values(data, words):
    with pytest.raises(SpecError) as info:
        parse_spec(data)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[axes\nvariant = 1\n", encoding="utf-8")
    with pytest.raises(SpecError, match="bad.toml: not valid TOML"):
        load_spec(bad)
    with pytest.raises(SpecError, match="cannot read"):
        load_spec(tmp_path / "missing.toml")
    named = tmp_path / "my_sweep.toml"
    named.write_text('[axes]\nvariant = ["tsmc"]\n', encoding="utf-8")
    assert load_spec(named).name == "my_sweep"


def test_comparison_example_is_the_comparison_study():
    """examples/campaign_comparison.toml names exactly the comparison study's main cases (the
    three controllers and LQR x angles x 3 seeds, both scenarios): equal case keys, so equal
    runs."""
    import dataclasses

    from foilcosim.studies.comparison import comparison_cases
    from foilcosim.studies.parameters import CONTROLLER_ORDER
    from foilcosim.studies.settings import StudySettings

    spec = load_spec(EXAMPLES / "campaign_comparison.toml")
    study = set()
    for scenario in ("paper", "physical"):
        settings = StudySettings(seeds=(0, 1, 2), scenario=scenario)
        for case in comparison_cases(settings):
            if case.tag in CONTROLLER_ORDER:
                study.add(case_key(dataclasses.replace(case, keep_series=False)))
    assert len(study) == 120
    assert {cc.key for cc in spec.cases} == study
