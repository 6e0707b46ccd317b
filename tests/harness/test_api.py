"""The Python API (foilcosim.run, simulate_ssp, campaign) and the README's example."""

from __future__ import annotations

import builtins
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import foilcosim
from foilcosim.api import IN_PROCESS_COLUMNS, RunResult

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"stop": 2.0, "window": 0.5}


def test_import_foilcosim_stays_cheap():
    code = ("import sys, foilcosim; bad = [m for m in ('numpy', 'foilcosim.api', "
            "'foilcosim.master') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
    assert callable(foilcosim.run) and "run" in dir(foilcosim)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        foilcosim.nothing  # noqa: B018


@pytest.mark.fmu
def test_run_fmi_and_in_process_give_the_same_signals_and_metrics(fmu_dir):
    fmi = foilcosim.run("tsmc", angle=120.0, hs=2.0, seed=3, fmu_dir=fmu_dir, **SHORT)
    loop = foilcosim.run("tsmc", angle=120.0, hs=2.0, seed=3, engine="in-process", **SHORT)
    assert isinstance(fmi, RunResult) and fmi.status == loop.status == "ok"
    assert fmi.case.describe() == loop.case.describe()
    names = fmi.signals.dtype.names
    assert names[0] == "time" and set(IN_PROCESS_COLUMNS.values()) <= set(names)
    assert loop.signals.dtype.names == ("time", *IN_PROCESS_COLUMNS.values())
    assert len(fmi.signals) == 401
    # the same operations in the same order (tests/system/test_fmi_matches_in_process.py)
    for name in loop.signals.dtype.names:
        np.testing.assert_array_equal(fmi.signals[name], loop.signals[name], err_msg=name)
    for name, value in loop.metrics.items():  # sat_*: no servo flags recorded in process
        assert name.startswith("sat_") or value == fmi.metrics[name], name
    assert 0 < fmi.metrics["heave_rmse"] < 0.05  # [m], a mm-range error in this sea
    assert {"zone_eps_z", "sat_fore"} <= set(fmi.metrics)


def test_run_in_process_scenario_and_set_are_applied():
    base = foilcosim.run(scenario="physical", engine="in-process", **SHORT)
    slow = foilcosim.run(scenario="physical", engine="in-process",
                         set={"actuator.rate_limit": 0.2}, **SHORT)
    rate = lambda r: np.abs(np.diff(r.signals["actuator.flap_fore"])).max() / 0.005  # noqa: E731
    assert rate(slow) <= 0.2 + 1e-9 < rate(base)  # [rad/s]: the 30 deg/s limit is 0.52
    assert slow.metrics["heave_rmse"] != base.metrics["heave_rmse"]
    assert np.any(base.signals["estimator.z"] != base.signals["sensor.z_meas"])  # filter on


@pytest.mark.parametrize("kwargs, match", [
    ({"controller": "pid"}, r"Case.controller: controller 'pid': choose one of tsmc, fotsmc, "
                            r"afontsmc, lqr or give the path of an \.fmu file"),
    ({"scenario": "stormy"}, r"scenario = 'stormy': choose one of paper, physical"),
    ({"angle": 400.0}, r"foilcosim.run: angle = 400.0: allowed range is \[0, 360\] deg"),
    ({"hs": -1.0}, r"foilcosim.run: hs = -1.0: allowed range is \[0, 15\] m"),
    ({"seed": 1.5}, r"foilcosim.run: seed = 1.5: an integer in \[0, 2147483647\]"),
    ({"stop": 0.0}, r"foilcosim.run: stop = 0.0: allowed range is \(0, 1e\+06\] s"),
    ({"stop": 2.0, "window": 3.0}, r"window = 3.0: must be < stop = 2.0 s"),
    ({"step": 2.0}, r"foilcosim.run: step = 2.0: allowed range is \[1e-06, 1\] s"),
    ({"step_time": 99.0}, r"Case.step_time = 99.0: allowed range is \[0, 30\]"),
    ({"engine": "gpu"}, r"engine = 'gpu': choose one of fmi, in-process"),
    ({"set": {"rate_limit": 1.0}}, r"set key 'rate_limit': 'component.variable' is required"),
    ({"set": [("a.b", 1)]}, r"set = .*: a dict"),
    ({"controller": 3}, r"controller = 3: a controller name"),
])
def test_run_bad_input_names_the_argument_and_the_allowed_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        foilcosim.run(**kwargs)


def test_run_in_process_refuses_what_it_has_no_counterpart_for():
    with pytest.raises(ValueError, match=r"plant parameters \['foil_depth'\] have no "
                                         "in-process counterpart"):
        foilcosim.run(engine="in-process", set={"plant.foil_depth": 3.0}, **SHORT)
    with pytest.raises(ValueError, match=r"ordering = 'jacobi': engine 'in-process'"):
        foilcosim.run(engine="in-process", ordering="jacobi", **SHORT)


def test_run_lost_control_is_a_status_with_nan_metrics():
    r = foilcosim.run(engine="in-process", hs=15.0, angle=180.0, stop=20.0, window=1.0,
                      set={"actuator.limit_fore": 0.01, "actuator.limit_aft": 0.01})
    assert r.status == "lost_control" and "t =" in r.error
    assert math.isnan(r.metrics["heave_rmse"]) and len(r.signals) == 0


def test_to_pandas_and_its_message_without_pandas(monkeypatch):
    r = foilcosim.run(engine="in-process", **SHORT)
    pd = pytest.importorskip("pandas")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.index.name == "time"
    np.testing.assert_array_equal(df["plant.z"].to_numpy(), r.signals["plant.z"])
    real_import = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("No module named 'pandas'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"to_pandas\(\) needs pandas, which is not "
                                          r"installed: pip install pandas"):
        r.to_pandas()


@pytest.mark.fmu
def test_simulate_ssp_is_foilcosim_simulate_as_a_structured_array(fmu_dir, tmp_path):
    from foilcosim.master import simulate
    from foilcosim.sspfiles import read_ssp
    from foilcosim.system import pack_all

    archive = pack_all(fmu_dir, tmp_path / "ssp")[0]
    res = foilcosim.simulate_ssp(archive, stop_time=0.5, parameter_set="initialValues",
                                 record=["plant.w"])
    assert res.dtype.names[0] == "time" and "plant.w" in res.dtype.names
    assert len(res) == 101 and res["time"][-1] == 0.5
    system = read_ssp(archive, parameter_set="initialValues")
    from foilcosim.api import prepare_ssp

    _, options, stop, n = prepare_ssp(archive, 0.5, None, "initialValues", record=["plant.w"])
    assert (stop, n) == (0.5, 100)
    ref = simulate(system, None, options, stop_time=0.5)
    for name in res.dtype.names:
        np.testing.assert_array_equal(res[name], ref[name], err_msg=name)
    with pytest.raises(ValueError, match="ordering = 'sideways': choose one of"):
        foilcosim.simulate_ssp(archive, ordering="sideways")
    with pytest.raises(ValueError, match="not found|no such|does not exist"):
        foilcosim.simulate_ssp(tmp_path / "missing.ssp")


@pytest.mark.fmu
def test_campaign_from_a_dict_and_from_a_file(fmu_dir, tmp_path):
    pytest.importorskip("pandas")
    spec = {"campaign": {"name": "api", "metrics": ["heave_rmse", "pitch_rmse"]},
            "fixed": {"stop": 1.0, "window_start": 0.5},
            "axes": {"variant": ["tsmc", "afontsmc"]}}
    table = foilcosim.campaign(spec, workers=1, fmu_dir=fmu_dir)
    assert list(table["variant"]) == ["tsmc", "afontsmc"]
    assert list(table["status"]) == ["ok", "ok"] and (table["heave_rmse"] > 0).all()
    one = foilcosim.run("tsmc", stop=1.0, window=0.5, fmu_dir=fmu_dir)
    assert table["heave_rmse"][0] == one.metrics["heave_rmse"]  # the same case, same code
    path = tmp_path / "api.toml"
    path.write_text('[campaign]\nmetrics = ["heave_rmse"]\n[fixed]\nstop = 1.0\n'
                    'window_start = 0.5\n[axes]\nvariant = ["tsmc"]\n')
    out = tmp_path / "out"
    again = foilcosim.campaign(path, workers=1, out=out, fmu_dir=fmu_dir)
    assert (out / "cases.parquet").is_file() and again["heave_rmse"][0] == table["heave_rmse"][0]
    with pytest.raises(ValueError, match="exists: use --resume"):
        foilcosim.campaign(path, workers=1, out=out, fmu_dir=fmu_dir)
    assert foilcosim.campaign(path, workers=1, out=out, resume=True, fmu_dir=fmu_dir).equals(
        again)


def test_campaign_bad_input():
    with pytest.raises(ValueError, match=r"workers = 0: a positive integer"):
        foilcosim.campaign({}, workers=0)
    with pytest.raises(ValueError, match=r"spec = 3: a TOML file path or a dict"):
        foilcosim.campaign(3)
    with pytest.raises(ValueError, match=r"axes"):
        foilcosim.campaign({"axes": {"colour": ["red"]}})


def test_readme_python_api_example_runs_as_written(capsys):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Python API"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, "README.md (Python API)", "exec"), {})  # noqa: S102
    out = capsys.readouterr().out
    assert re.search(r"heave RMSE \d+\.\d{3} mm, pitch RMSE", out)
    assert "('time', 'plant.z', 'plant.theta', 'plant.z_dot') (1001,)" in out
