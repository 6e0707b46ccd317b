"""The benchmark scripts stay importable (the runs themselves take minutes: `make bench`)."""

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


def load(name):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    "name", ["closed_loop_table", "plant_facts", "fmi_overhead", "hot_path", "fmi_breakdown",
             "seed_intervals"]
)
def test_long_scripts_import(name):
    assert callable(load(name).main)


@pytest.mark.fmu
def test_master_vs_libcosim_runs_tiny(fmu_dir, capsys):
    pytest.importorskip("libcosimpy")
    assert load("master_vs_libcosim").main(["--stop", "0.05", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    from foilcosim.system import CONTROLLERS

    assert out.count("ClosedLoop_") == len(CONTROLLERS) and "ratio" in out  # one per archive


@pytest.mark.fmu
def test_campaign_throughput_runs_tiny(fmu_dir, capsys):
    assert load("campaign_throughput").main(["--cases", "3", "--stop", "0.1", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "scaling efficiency" in out and "Dask overhead per case" in out
    assert "tables identical on every engine: True" in out


@pytest.mark.fmu
def test_peak_rss_runs_tiny(fmu_dir, capsys):
    assert load("peak_rss").main(["--stop", "0.05"]) == 0
    out = capsys.readouterr().out
    assert out.count("in-process ") >= 3 and out.count("FMI ") >= 3


@pytest.mark.fmu
def test_fmi_breakdown_runs_tiny_and_times_every_slave(fmu_dir, capsys):
    """Every component's shared-base time is measured (a wrapper the native layer never calls
    would leave 'base' = -advance)."""
    assert load("fmi_breakdown").main(["--stop", "0.05", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines()
            if line.split() and line.split()[0] in ("plant", "observer", "controller",
                                                    "actuator", "reference")]
    assert len(rows) == 5, out
    assert all(float(base) > 0.0 and float(adv) > 0.0 for _, base, adv in rows), out


def test_tsmc_divergence_runs_tiny(tmp_path, capsys):
    out_png = tmp_path / "tsmc_divergence.png"
    assert load("tsmc_divergence").main(["--quick", "--out", str(out_png)]) == 0
    out = capsys.readouterr().out
    assert "physical, TSMC" in out and "pitch-rate quantization off" in out
    assert out_png.stat().st_size > 10_000  # a PNG with the curves, not an empty canvas
