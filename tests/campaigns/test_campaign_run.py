"""Campaign runs: the local pool, a local Dask cluster (same table), resume and the CLI."""

from __future__ import annotations

import io
import math

import pytest

from foilcosim.campaigns import CampaignError, parse_spec, run_campaign
from foilcosim.campaigns.table import read_rows, write_tables

pytestmark = pytest.mark.fmu

# 4 short cases (1.5 s simulated each): two controllers x two seeds; the physical scenario so
# that the sensor noise and servo limits are in the loop.
SPEC = {
    "campaign": {"name": "tiny", "metrics": ["heave_rmse", "pitch_rmse", "flap_fore_rate_rms"]},
    "fixed": {"stop": 1.5, "window_start": 0.5, "scenario": "physical"},
    "axes": {"variant": ["tsmc", "afontsmc"], "seed": 2},
}


@pytest.fixture(scope="module")
def spec():
    return parse_spec(SPEC)


@pytest.fixture(scope="module")
def local_run(spec, fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign_local")
    progress = io.StringIO()
    run = run_campaign(spec, out, fmu_dir, workers=2, progress=progress)
    return out, run, progress.getvalue()


def test_local_pool_writes_one_row_per_case(spec, local_run):
    out, run, progress = local_run
    assert run.n_run == 4 and run.n_reused == 0 and run.n_failed == 0
    rows = read_rows(out)
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    assert [r["key"] for r in rows] == [cc.key for cc in spec.cases]
    assert [(r["variant"], r["seed"]) for r in rows] == [
        ("tsmc", 0), ("tsmc", 1), ("afontsmc", 0), ("afontsmc", 1)]
    for r in rows:
        assert r["status"] == "ok" and r["error"] == ""
        assert all(math.isfinite(r[m]) and r[m] >= 0.0 for m in spec.metrics)
    assert (out / "cases.csv").read_text().splitlines()[0].startswith('"index","key","variant"')
    assert "[4/4]" in progress and "4 to run" in progress
    digest = (out / "summary.md").read_text()  # a spec without figure kinds: every cell
    assert "## Cells" in digest and "4 of 4 cases in the table: 4 ok" in digest
    assert not list(out.glob("*.png"))


def test_summary_has_the_t_interval_over_seeds(spec, local_run):
    import pyarrow.parquet as pq
    from scipy import stats

    out, run, _ = local_run
    summary = pq.read_table(out / "summary.parquet").to_pylist()
    assert len(summary) == 2 * len(spec.metrics)  # two cells x metrics
    s = summary[0]
    assert (s["variant"], s["metric"], s["n"], s["n_values"]) == ("tsmc", "heave_rmse", 2, 2)
    assert (s["n_lost"], s["lost_fraction"]) == (0, 0.0)
    v = [r["heave_rmse"] for r in run.rows[:2]]
    mean, sd = sum(v) / 2, abs(v[0] - v[1]) / math.sqrt(2)
    half = stats.t.ppf(0.975, 1) * sd / math.sqrt(2)
    # tolerance: float rounding of two different evaluation orders of the same formula
    assert s["mean"] == pytest.approx(mean, rel=1e-12)
    assert s["ci95_high"] - s["mean"] == pytest.approx(half, rel=1e-9)
    assert s["mean"] - s["ci95_low"] == pytest.approx(half, rel=1e-9)


def test_dask_cluster_gives_the_same_table(spec, local_run, fmu_dir, tmp_path):
    import pyarrow.parquet as pq
    from distributed import LocalCluster

    out_local, _, _ = local_run
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster:
        run = run_campaign(spec, tmp_path, fmu_dir, scheduler=cluster.scheduler_address)
    assert run.n_run == 4 and run.engine.startswith("dask tcp://127.0.0.1:")
    for name in ("cases", "summary"):
        assert pq.read_table(tmp_path / f"{name}.parquet").equals(
            pq.read_table(out_local / f"{name}.parquet")), name
        assert (tmp_path / f"{name}.csv").read_bytes() == (out_local / f"{name}.csv").read_bytes()


def test_resume_runs_only_the_missing_cases(spec, local_run, fmu_dir, tmp_path):
    out_local, first, _ = local_run
    with pytest.raises(CampaignError, match="--resume"):
        run_campaign(spec, out_local, fmu_dir)
    again = run_campaign(spec, out_local, fmu_dir, resume=True)
    assert again.n_run == 0 and again.n_reused == 4 and again.rows == first.rows
    import json

    info = json.loads((out_local / "run_info.json").read_text())
    assert [r["n_run"] for r in info["runs"]][:2] == [4, 0]  # the first run is kept
    assert sorted(info["case_wall_times_s"]) == sorted(cc.key for cc in spec.cases)
    # a table holding cases 0 and 3 (3 as a tool error): resume runs 1, 2 and 3
    partial = [dict(first.rows[0]), dict(first.rows[3], status="error", error="x")]
    write_tables(spec, partial, tmp_path)
    resumed = run_campaign(spec, tmp_path, fmu_dir, workers=1, resume=True)
    assert (resumed.n_run, resumed.n_reused) == (3, 1)
    assert resumed.rows == first.rows


def test_cli_campaign_resume(spec, local_run, fmu_dir, tmp_path, capsys):
    from foilcosim.cli import main

    out_local, _, _ = local_run
    spec_file = tmp_path / "tiny.toml"
    spec_file.write_text(
        '[campaign]\nname = "tiny"\nmetrics = ["heave_rmse", "pitch_rmse", '
        '"flap_fore_rate_rms"]\n[fixed]\nstop = 1.5\nwindow_start = 0.5\n'
        'scenario = "physical"\n[axes]\nvariant = ["tsmc", "afontsmc"]\nseed = 2\n',
        encoding="utf-8")
    argv = ["campaign", str(spec_file), "--out", str(out_local), "--fmu-dir", str(fmu_dir),
            "--no-build"]
    assert main(argv) == 2  # the table exists: refuses without --resume
    assert "--resume" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0
    captured = capsys.readouterr()
    assert "4 already done, 0 to run" in captured.err
    assert "(0 run, 4 reused;" in captured.out
    bad = tmp_path / "bad.toml"
    bad.write_text('[axes]\nvariant = ["pid"]\n', encoding="utf-8")
    assert main(["campaign", str(bad), "--no-build"]) == 2
    assert "axes.variant" in capsys.readouterr().err


class _StopOnFirstCase:
    """A progress stream that asks for a stop (as one Ctrl-C does) when the first case ends."""

    def __init__(self):
        self.text = []

    def write(self, s):
        from foilcosim.master import request_stop

        self.text.append(s)
        if "[1/" in s:
            request_stop(2)  # SIGINT
        return len(s)

    def flush(self):
        pass


def test_one_ctrl_c_stops_a_dask_campaign_and_keeps_the_finished_rows(fmu_dir, tmp_path,
                                                                      monkeypatch):
    from distributed import LocalCluster

    from foilcosim.cli import main

    # 12 cases of 1.5 s: after the first finishes, the stop lands within one poll (0.2 s),
    # while the two workers still hold cases of about a second each; so 1 <= rows < 12
    spec_file = tmp_path / "stop.toml"
    spec_file.write_text(
        '[campaign]\nname = "stop"\nmetrics = ["heave_rmse"]\n[fixed]\nstop = 1.5\n'
        'window_start = 0.5\n[axes]\nvariant = ["tsmc", "fotsmc", "afontsmc"]\nseed = 4\n',
        encoding="utf-8")
    stream = _StopOnFirstCase()
    monkeypatch.setattr("sys.stderr", stream)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster:
        code = main(["campaign", str(spec_file), "--out", str(tmp_path / "out"), "--fmu-dir",
                     str(fmu_dir), "--no-build", "--scheduler", cluster.scheduler_address])
    assert code == 130  # 128 + SIGINT, as the local pool
    assert "interrupted by SIGINT" in "".join(stream.text)
    rows = read_rows(tmp_path / "out")
    assert 1 <= len(rows) < 12
    assert all(r["status"] == "ok" for r in rows)


def test_a_campaign_with_the_estimator_matched_runs_end_to_end(fmu_dir, tmp_path):
    """``[fixed] estimator = "matched"`` through the FMUs: every point runs (noise 0 too, on the
    noise floor) and the filter is on: its theta estimate is closer to the true pitch than the
    raw samples of the same noisy sensor (est_theta_rmse: estimate minus truth); the summary
    names the front end."""
    spec = {"campaign": {"name": "tiny-map", "figures": ["robustness"],
                         "metrics": ["heave_rmse", "pitch_rmse", "est_theta_rmse"]},
            "fixed": {"stop": 1.5, "window_start": 0.5, "scenario": "paper"},
            "axes": {"variant": ["tsmc"], "noise_scale": [0.0, 1.0], "delay": [0.01],
                     "seed": [0]}}
    got = {}
    for mode in ("matched", "scenario"):
        data = {**spec, "fixed": {**spec["fixed"], "estimator": mode}}
        run = run_campaign(parse_spec(data), tmp_path / mode, fmu_dir, workers=1)
        assert [r["status"] for r in run.rows] == ["ok", "ok"], run.rows
        got[mode] = {r["noise_scale"]: r["est_theta_rmse"] for r in run.rows}
    # the raw samples' error is the sensor noise (0.05 deg std); the filter removes most of it
    assert got["matched"][1.0] < 0.5 * got["scenario"][1.0]
    digest = (tmp_path / "matched" / "summary.md").read_text()
    assert "Front end: StateEstimator matched to the sensor." in digest
    assert "Front end: none (unfiltered)" in (tmp_path / "scenario" / "summary.md").read_text()
