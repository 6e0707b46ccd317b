"""Campaign figures and summaries from synthetic cases tables (no FMUs: the drawing only)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from foilcosim.campaigns import SpecError, parse_spec
from foilcosim.campaigns.analysis import BREAK_HEAVE_RMSE, breaks, ladder
from foilcosim.campaigns.plots import write_figures
from foilcosim.campaigns.table import case_row

METRICS = ["heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "flap_aft_rate_rms",
           "lost_control_time"]
ABLATION = {
    "campaign": {"name": "abl", "metrics": METRICS, "figures": ["ablation"]},
    "variants": {"no_aw": {"base": "afontsmc", "overrides": {"controller.antiwindup": False},
                           "label": "w/o anti-windup"},
                 "no_ff": {"base": "afontsmc",
                           "overrides": {"observer.g_z": 1e-6, "observer.g_theta": 1e-6}}},
    "axes": {"variant": ["afontsmc", "no_aw", "no_ff"], "scenario": ["paper", "physical"],
             "angle": [30.0, 150.0], "seed": 3},
}
ROBUSTNESS = {
    "campaign": {"name": "rob", "metrics": METRICS, "figures": ["robustness"]},
    "fixed": {"scenario": "paper"},
    "axes": {"variant": ["tsmc", "afontsmc"], "noise_scale": [0.0, 1.0, 2.0],
             "delay": [0.0, 0.01, 0.05], "rate_limit": [0.0, 30.0], "seed": 2},
}


def synthetic(spec, lost):
    """Rows with metrics growing along the axes; `lost(axes)` -> that case lost control."""
    rng = np.random.default_rng(1)
    rows = []
    for cc in spec.cases:
        a = cc.axes
        grow = 1.0 + 10.0 * a.get("noise_scale", 0.0) + 400.0 * a.get("delay", 0.0)
        grow *= 30.0 if a.get("variant") == "no_ff" else 1.0
        grow *= 50.0 if a.get("scenario") == "physical" else 1.0
        m = {"heave_rmse": 1e-3 * grow * rng.uniform(0.8, 1.2),
             "pitch_rmse": 1e-2 * grow * rng.uniform(0.8, 1.2),
             "flap_fore_rate_rms": 3.0 * grow, "flap_aft_rate_rms": 2.0 * grow,
             "lost_control_time": math.nan}
        status = "ok"
        if lost(a):
            status, m = "lost_control", dict.fromkeys(METRICS, math.nan)
            m["lost_control_time"] = 12.0
        rows.append(case_row(spec, cc, status, m, None))
    return rows


def _png(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, path


def test_ablation_ladder_figure_and_its_lost_runs(tmp_path):
    spec = parse_spec(ABLATION)
    rows = synthetic(spec, lambda a: a["variant"] == "no_ff" and a["scenario"] == "physical"
                     and (a["seed"] == 0 or a["angle"] == 150.0))
    files = write_figures(spec, rows, tmp_path)
    assert files == [tmp_path / "ablation_ladder.png"]
    _png(files[0])
    lad = ladder(rows, ["heave_rmse"])
    assert (lad[("physical", "no_ff")]["n"], lad[("physical", "no_ff")]["n_lost"]) == (6, 4)
    assert lad[("physical", "no_ff")]["heave_rmse"]["n"] == 2  # the lost runs have no RMSE
    assert lad[("paper", "afontsmc")]["n_lost"] == 0


def test_robustness_maps_and_where_each_controller_stops(tmp_path):
    spec = parse_spec(ROBUSTNESS)
    # tsmc loses control at the largest delay; heave grows with noise and delay
    rows = synthetic(spec, lambda a: a["variant"] == "tsmc" and a["delay"] == 0.05)
    files = write_figures(spec, rows, tmp_path)
    assert [f.name for f in files] == [
        "robustness_heave_rmse.png", "robustness_pitch_rmse.png",
        "robustness_flap_aft_rate_rms.png", "robustness_flap_fore_rate_rms.png"]
    for f in files:
        _png(f)
    got = {(b["variant"], b["rate_limit"]): b for b in breaks(rows)}
    tsmc = got[("tsmc", 0.0)]
    assert (tsmc["first_delay"], tsmc["lost_cells"]) == (0.05, 3)
    # 1 mm x (1 + 10 noise) x [0.8, 1.2] stays below 76 mm: no noise break at zero delay
    assert tsmc["first_noise"] is None and got[("afontsmc", 30.0)]["first_delay"] is None
    assert got[("afontsmc", 0.0)]["working"] == 9
    # threshold: the paper's worst heave RMSE (Table 3, TSMC at 60 deg)
    assert BREAK_HEAVE_RMSE == 0.076


def test_a_figure_kind_needs_its_axes():
    with pytest.raises(SpecError, match="robustness.*missing noise_scale, delay"):
        parse_spec({"campaign": {"figures": ["robustness"]},
                    "axes": {"variant": ["tsmc", "afontsmc"]}})
    with pytest.raises(SpecError, match="'heatmap' is not a figure kind"):
        parse_spec({"campaign": {"figures": ["heatmap"]}, "axes": {"variant": ["tsmc"]}})


def test_digest_and_the_report_section_when_the_campaigns_exist(tmp_path):
    from foilcosim.campaigns.digest import write_digest
    from foilcosim.report.campaigns import campaigns_section

    spec = parse_spec(ABLATION | {"campaign": {**ABLATION["campaign"], "name": "ablation"}})
    rows = synthetic(spec, lambda a: a["variant"] == "no_ff" and a["seed"] == 0)
    folder = tmp_path / "campaigns" / "ablation"
    files = write_digest(spec, rows, folder, write_figures(spec, rows, folder))
    assert [f.name for f in files] == ["summary.md", "ladder.csv"]
    digest = (folder / "summary.md").read_text()
    assert "## Ablation ladder" in digest
    # lost runs counted, not hidden; each scenario named with its front end
    assert "| physical (sensor + estimator) | no_ff | 6 | 2 |" in digest
    assert "| paper (exact states) | w/o anti-windup | 6 | 0 |" in digest
    assert "![ablation_ladder](ablation_ladder.png)" in digest
    text = campaigns_section(tmp_path)
    assert "#### Ablation ladder" in text and "# Campaign '" not in text
    assert "![ablation_ladder](campaigns/ablation/ablation_ladder.png)" in text
    assert (tmp_path / "campaigns/ablation/ablation_ladder.png").is_file()
    # the robustness campaigns are absent: the section says how to produce them
    assert text.count("Not run. `make campaigns`") == 2
    assert "foilcosim campaign examples/campaign_robustness.toml" in text
    assert "foilcosim campaign examples/campaign_robustness_unfiltered.toml" in text


def test_the_report_titles_each_campaign_with_its_loop(tmp_path):
    """Three campaigns, each titled with its front end; the robustness maps' summaries say
    theirs (matched estimator, or unfiltered) beside the unchanged 'stops working' rule."""
    from foilcosim.campaigns.digest import write_digest
    from foilcosim.report.campaigns import CAMPAIGNS, campaigns_section

    assert [c[0] for c in CAMPAIGNS] == ["ablation", "robustness", "robustness-unfiltered"]
    for name, estimator in (("robustness", "matched"), ("robustness-unfiltered", "scenario")):
        spec = parse_spec(ROBUSTNESS | {"campaign": {**ROBUSTNESS["campaign"], "name": name},
                                        "fixed": {"scenario": "paper", "estimator": estimator}})
        assert spec.estimator == estimator
        folder = tmp_path / "campaigns" / name
        folder.mkdir(parents=True)
        write_digest(spec, synthetic(spec, lambda a: False), folder)
    text = campaigns_section(tmp_path)
    assert "### Robustness map with the StateEstimator matched to the sensor" in text
    assert "### Robustness map, unfiltered (raw sensor samples, no estimator)" in text
    assert "### Ablation ladder: paper (exact states), physical (sensor + StateEstimator)" in text
    matched, unfiltered = text.split("### Robustness map, unfiltered")
    assert "Front end: StateEstimator matched to the sensor." in matched
    assert "0.1 x the physical noise" in matched
    assert "Front end: none (unfiltered), raw sensor samples" in unfiltered
    for part in (matched, unfiltered):
        assert f"mean heave RMSE exceeds {BREAK_HEAVE_RMSE * 1e3:g} mm" in part


def test_report_section_without_campaigns_and_with_a_table_only(tmp_path):
    from foilcosim.campaigns.table import write_tables
    from foilcosim.report import write_report

    text = write_report(tmp_path).read_text()
    assert "## Campaigns: ablation ladder and robustness map" in text
    assert text.count("Not run. `make campaigns`") == 3
    spec = parse_spec(ROBUSTNESS)
    write_tables(spec, synthetic(spec, lambda a: False), tmp_path / "campaigns" / "robustness")
    text = write_report(tmp_path).read_text()
    assert text.count("Not run. `make campaigns`") == 2
    assert "examples/campaign_robustness.toml --resume" in text


def test_ladder_reading_sorts_removals_by_their_effect():
    """Removals raising the heave RMSE by > 10 % are 'helps', lowering it 'costs', else none."""
    from foilcosim.campaigns.digest import _ladder_reading

    def rec(sc, v, ratio):
        return {"scenario": sc, "variant": v, "label": v, "heave_rmse_ratio_to_full": ratio}

    text = _ladder_reading([rec("paper", "full", 1.0), rec("paper", "a", 2.0),
                            rec("paper", "b", 0.5), rec("paper", "c", 1.05),
                            rec("paper", "d", float("nan"))], "full")
    line = text.splitlines()[-1]
    assert line.startswith("- paper:")
    assert "helps): a (x2.00);" in line and "accuracy): b (x0.50);" in line
    assert "10%: c (x1.05)." in line and " d " not in line
    assert _ladder_reading([rec("paper", "full", 1.0)], "full") == ""


def test_report_rewrite_keeps_the_compare_wall_time(tmp_path):
    """`foilcosim report` (and `make campaigns`) after `compare` keep compare's wall time."""
    from foilcosim.report import write_report

    write_report(tmp_path, compare_wall_time=123.4)
    assert "`foilcosim compare`: 123.4 s" in (tmp_path / "report.md").read_text()
    write_report(tmp_path)  # a rewrite without a compare run
    assert "`foilcosim compare`: 123.4 s" in (tmp_path / "report.md").read_text()
    (tmp_path / "compare_info.json").write_text("not json")
    write_report(tmp_path)
    assert "`foilcosim compare`:" not in (tmp_path / "report.md").read_text()
