"""The report's 'Against the LQR baseline' section: paired differences and the claims' verdicts."""

import csv

from foilcosim.report.baseline import baseline_rows, baseline_section


def write(folder, rows):
    path = folder / "comparison" / "metrics.csv"
    path.parent.mkdir(parents=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, ["variant", "controller", "angle_deg", "seed", "status",
                               "heave_rmse", "pitch_rmse"])
        w.writeheader()
        w.writerows(rows)


def test_each_sliding_mode_controller_is_paired_with_lqr_per_angle(tmp_path):
    # heave: AFONTSMC 1 mm below LQR on every seed (better), TSMC 1 mm above (worse), FOTSMC
    # straddling (undecided); pitch equal to LQR's +- noise (undecided)
    offsets = {"afontsmc": (-1e-3,) * 3, "tsmc": (1e-3,) * 3, "fotsmc": (-1e-3, 1e-3, 0.0),
               "lqr": (0.0,) * 3}
    rows = [{"variant": c, "controller": c, "angle_deg": "60", "seed": str(s), "status": "ok",
             "heave_rmse": 2e-3 + 1e-4 * s + d, "pitch_rmse": 0.01 + (1e-4 if s % 2 else -1e-4)
             * (c == "lqr")}
            for c, ds in offsets.items() for s, d in enumerate(ds)]
    write(tmp_path, rows)
    header, body = baseline_rows(tmp_path)
    assert header == ["difference", "metric", "60 deg", "angles"]
    verdict = {(r[0], r[1]): r[-1] for r in body}
    assert verdict[("AFONTSMC - LQR", "heave RMSE")] == "1 better"
    assert verdict[("TSMC - LQR", "heave RMSE")] == "1 worse"
    assert verdict[("FOTSMC - LQR", "heave RMSE")] == "1 undecided"
    assert verdict[("AFONTSMC - LQR", "pitch RMSE")] == "1 undecided"
    text = "\n".join(baseline_section(tmp_path))
    assert "LQR runs that lost control: 0 of 3" in text and "-1 [-1, -1] mm (better)" in text


def test_no_section_without_an_lqr_row(tmp_path):
    write(tmp_path, [{"variant": "tsmc", "controller": "tsmc", "angle_deg": "60", "seed": "0",
                      "status": "ok", "heave_rmse": 1e-3, "pitch_rmse": 0.01}])
    assert baseline_rows(tmp_path) is None and baseline_section(tmp_path) == []


def test_worse_needs_the_interval_at_the_bonferroni_level_of_the_row(tmp_path):
    # TSMC - LQR heave: +1 mm on every seed at 30 deg (worse at any level); 0.4, 0.55, 0.25 mm
    # at 60 deg: above 0 at 95 % ([0.027, 0.773] mm) but not at 1 - 0.05/2 ([-0.137, 0.937])
    extra = {30.0: (1e-3,) * 3, 60.0: (0.4e-3, 0.55e-3, 0.25e-3)}
    rows = [{"variant": c, "controller": c, "angle_deg": f"{a:g}", "seed": str(s),
             "status": "ok", "heave_rmse": 2e-3 + 1e-4 * s + (d[s] if c == "tsmc" else 0.0),
             "pitch_rmse": 0.01}
            for c in ("tsmc", "lqr") for a, d in extra.items() for s in range(3)]
    write(tmp_path, rows)
    _, body = baseline_rows(tmp_path)
    row = next(r for r in body if r[:2] == ["TSMC - LQR", "heave RMSE"])
    assert row[2].endswith("mm (worse)") and row[3] == "0.4 [0.0274, 0.773] mm (undecided)"
    assert row[-1] == "1 worse, 1 undecided"
    assert "1 - 0.05/m above 0 (Bonferroni" in "\n".join(baseline_section(tmp_path))
