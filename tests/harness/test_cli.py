"""Tests of the ``foilcosim`` command line: help, option errors (exit 2), a failed run (exit 1),
every subcommand on a short horizon writing its files, and byte-identical result CSVs."""

from __future__ import annotations

import filecmp
import re
import zipfile

import pytest

from foilcosim import cli
from foilcosim.observers import read_csv
from foilcosim.system import CONTROLLERS

STUDY_COMMANDS = {  # subcommand -> results folder and the files it must write
    "observer-study": ("paper/observer", [
        "table2.csv", "fndob_vs_dob.csv", "metrics.csv", "series_seed0.csv", "run_info.json",
        "table2_rmse.png"]),
    "compare-controllers": ("paper/comparison", [
        "table3_heave_rmse.csv", "table6_pitch_mean_abs.csv", "flaps.csv", "summary.csv",
        "metrics.csv", "series_afontsmc_60deg_seed0.csv", "fig9_theta.png",
        "fig12_flaps_tsmc.png", "zones.csv", "variants.csv",
        "series_tsmc_first_order_60deg_seed0.csv"]),
    "tracking": ("paper/tracking", [
        "convergence.csv", "metrics.csv", "series_case1_waves.csv",
        "series_case1_calm_setpoint.csv", "fig15_tracking_case1.png"]),
    "saturation": ("paper/saturation", [
        "saturation.csv", "summary.csv", "metrics.csv", "series_step_fotsmc_nocomp_seed0.csv",
        "saturation_step.png"]),
    "sensitivity": ("paper/sensitivity", [
        "sensitivity.csv", "metrics.csv", "sensitivity_pitch.png"]),
    "perturbation": ("paper/perturbation", [
        "changes.csv", "claims.csv", "claims_across.csv", "metrics.csv", "run_info.json"]),
}


def _main(argv, capsys):
    """Run the CLI in-process: (exit code, stdout, stderr)."""
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse and UsageError exit through SystemExit
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def test_help_of_every_subcommand_has_examples(capsys):
    code, out, _ = _main(["--help"], capsys)
    assert code == 0 and "examples:" in out and "foilcosim compare" in out
    for command in ("ssp", "run", "report", "compare", *STUDY_COMMANDS):
        code, out, _ = _main([command, "--help"], capsys)
        assert code == 0, command
        assert "example" in out, command


def test_seeds_per_cell_default_per_scenario_and_study_and_seeds_overrides_it():
    from foilcosim.cli.studies import _settings
    from foilcosim.studies.parameters import DEFAULT_SEEDS, SCENARIO_SEEDS, seeds_per_cell

    parser = cli.build_parser()
    args = parser.parse_args(["compare", "--quiet"])
    for scenario in SCENARIO_SEEDS:
        for study in ("comparison", "tracking"):
            n = seeds_per_cell(scenario, study)
            assert _settings(args, study, scenario).seeds == tuple(range(n))
    assert seeds_per_cell("paper", "tracking") == DEFAULT_SEEDS  # not named: the default
    args = parser.parse_args(["compare", "--quiet", "--seeds", "4", "--first-seed", "2"])
    assert _settings(args, "comparison", "physical").seeds == (2, 3, 4, 5)
    args = parser.parse_args(["tracking", "--quiet", "--quick"])
    assert _settings(args, "tracking", "paper").seeds == (0,)


@pytest.mark.parametrize("argv, words", [
    (["run", "--angle", "400"], ["--angle", "400", "[0, 360]"]),
    (["run", "--controller", "pid"], ["--controller", "pid"]),
    (["run", "--set", "actuator.limit_fore"], ["--set", "component.variable=value"]),
    (["compare-controllers", "--seeds", "0"], ["--seeds", "0"]),
    (["compare-controllers", "--angles", "30,abc"], ["--angles", "abc"]),
    (["tracking", "--jobs", "-1"], ["--jobs"]),
    (["observer-study", "--stop", "5", "--window", "5", "--no-build"], ["--window", "5"]),
    (["compare-controllers", "--stop", "11.0001", "--no-build"], ["--stop", "integer multiple"]),
])
def test_bad_option_values_exit_2_naming_the_option(capsys, argv, words):
    code, _, err = _main(argv, capsys)
    assert code == 2
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


@pytest.mark.fmu
@pytest.mark.parametrize("assignment, words", [
    ("actuator.limit_forx=0.1", ["actuator.limit_forx", "limit_fore"]),  # close name offered
    ("nope.x=1", ["nope", "reference, plant, sensor, estimator, observer, controller, actuator"]),
    ("actuator.limit_fore=abc", ["actuator.limit_fore", "abc", "not a number"]),
    ("plant.z=1", ["plant.z", "causality output"]),
])
def test_set_errors_exit_2_naming_the_variable(capsys, fmu_dir, assignment, words):
    code, _, err = _main(["run", "--stop", "0.1", "--fmu-dir", str(fmu_dir), "--no-build",
                          "--set", assignment], capsys)
    assert code == 2, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


@pytest.mark.fmu
def test_run_streams_a_csv_and_prints_the_metrics(capsys, fmu_dir, tmp_path):
    out_csv = tmp_path / "run.csv"
    code, out, err = _main(["run", "--controller", "fotsmc", "--angle", "120", "--stop", "1",
                            "--window", "0.5", "--set", "actuator.rate_limit=1.0",
                            "--fmu-dir", str(fmu_dir), "--no-build", "--output", str(out_csv)],
                           capsys)
    assert code == 0, err
    assert "heave RMSE" in out and "RMS flap rate" in out
    data = read_csv(out_csv)
    assert data.size == 201  # t = 0, 0.005, ..., 1.0: 200 steps + the initial sample
    assert data["time"][-1] == 200 * 0.005
    assert "plant.dist_z" in data.dtype.names and "actuator.saturated_fore" in data.dtype.names


@pytest.mark.fmu
def test_a_failed_run_exits_1_with_component_time_and_fmu_message(capsys, fmu_dir, tmp_path):
    # A +-0.06 deg flap limit cannot hold the open-loop-unstable craft in a 3 m sea: the plant
    # leaves its envelope (|z| > 10 m) after about 8 s and stops with an error.
    out_csv = tmp_path / "fail.csv"
    code, _, err = _main(["run", "--controller", "tsmc", "--hs", "3", "--stop", "12",
                          "--set", "actuator.limit_fore=0.001", "--set", "actuator.limit_aft=0.001",
                          "--fmu-dir", str(fmu_dir), "--no-build", "--output", str(out_csv)],
                         capsys)
    assert code == 1
    assert "Traceback" not in err
    assert "component 'plant'" in err and "fmi2DoStep failed at t = " in err
    assert "HydrofoilPlant" in err and "beyond" in err  # the FMU's own message
    assert read_csv(out_csv).size > 100  # what was recorded before the failure is kept


@pytest.mark.fmu
def test_a_closed_stdout_ends_the_command_quietly(fmu_dir):
    """`foilcosim run | head -1`: the reader closes the pipe; the command stops with 128 +
    SIGPIPE and no traceback (here the pipe is closed before anything is written)."""
    import signal
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-m", "foilcosim.cli", "run", "--stop", "1",
                          "--window", "0.5", "--fmu-dir", str(fmu_dir), "--no-build"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()
    err = p.stderr.read()
    assert p.wait(timeout=120) == 128 + signal.SIGPIPE, err
    assert "Traceback" not in err and "BrokenPipe" not in err, err


@pytest.mark.fmu
def test_ssp_writes_the_sources_and_one_archive_per_controller(capsys, fmu_dir, tmp_path):
    code, out, err = _main(["ssp", "--fmu-dir", str(fmu_dir), "--no-build", "--sources",
                            str(tmp_path / "src"), "--build-dir", str(tmp_path / "build")],
                           capsys)
    assert code == 0, err
    assert (tmp_path / "src" / "SystemStructure.ssd").is_file()
    for ident in CONTROLLERS.values():
        archive = tmp_path / "build" / f"ClosedLoop_{ident}.ssp"
        assert archive.is_file()
        names = zipfile.ZipFile(archive).namelist()
        assert "SystemStructure.ssd" in names and f"resources/{ident}.fmu" in names


@pytest.fixture(scope="module")
def quick_runs(fmu_dir, tmp_path_factory):
    """Each study subcommand, then report, into one folder; then compare into another."""
    import io
    import sys

    single = tmp_path_factory.mktemp("single")
    both = tmp_path_factory.mktemp("compare")
    common = ["--quick", "--jobs", "2", "--quiet", "--no-build", "--fmu-dir", str(fmu_dir)]
    codes = {}
    old = sys.stdout
    sys.stdout = io.StringIO()
    try:
        for command in STUDY_COMMANDS:
            codes[command] = cli.main([command, *common, "--out", str(single)])
        codes["report"] = cli.main(["report", "--out", str(single)])
        codes["compare"] = cli.main(["compare", *common, "--out", str(both)])
        printed = sys.stdout.getvalue()
    finally:
        sys.stdout = old
    return single, both, codes, printed


@pytest.mark.fmu
@pytest.mark.parametrize("command", list(STUDY_COMMANDS))
def test_each_study_subcommand_writes_its_files(quick_runs, command):
    single, _, codes, _ = quick_runs
    assert codes[command] == 0
    folder, files = STUDY_COMMANDS[command]
    for name in files:
        assert (single / folder / name).is_file(), f"{folder}/{name}"


@pytest.mark.fmu
def test_report_and_compare_write_the_report(quick_runs):
    single, both, codes, printed = quick_runs
    assert codes["report"] == 0 and codes["compare"] == 0
    for root in (single, both):
        text = (root / "report.md").read_text()
        assert "**Table 2**" in text and "**Table 6**" in text
        assert "**TRUE**" in text or "**FALSE**" in text  # claims were measured
    assert "Total wall time of `foilcosim compare`" in (both / "report.md").read_text()
    assert "Table 3: RMSE of heave motion" in printed  # the studies print their tables


@pytest.mark.fmu
def test_same_inputs_give_byte_identical_result_csvs(quick_runs):
    # The individual subcommands ('paper' scenario) and `compare` (both scenarios) ran the
    # same 'paper' cases in separate worker pools.
    single, both, _, _ = quick_runs
    csvs = sorted(p.relative_to(single) for p in single.rglob("*.csv"))
    assert len(csvs) >= 20
    assert csvs == sorted(p.relative_to(both) for p in (both / "paper").rglob("*.csv"))
    assert (both / "physical" / "comparison" / "table3_heave_rmse.csv").is_file()
    _, mismatch, errors = filecmp.cmpfiles(single, both, [str(p) for p in csvs], shallow=False)
    assert not mismatch and not errors, mismatch + errors


@pytest.mark.parametrize("quantity, value, case_field, option", [
    ("angle", 361.0, "angle_deg", "--angle"), ("hs", 15.5, "hs", "--hs"),
    ("seed", 2**31, "seed", "--seed"), ("step", 2.0, "step", "--step"),
])
def test_the_case_the_campaign_spec_and_the_cli_share_one_range(capsys, quantity, value,
                                                                  case_field, option):
    # one declaration (foilcosim.studies.ranges); each consumer names itself in the error
    from foilcosim.campaigns.spec import SpecError, parse_spec
    from foilcosim.studies import Case
    from foilcosim.studies.ranges import QUANTITIES

    allowed = QUANTITIES[quantity].range_text()
    with pytest.raises(ValueError, match=rf"Case\.{case_field} = .*{re.escape(allowed)}"):
        Case(**{case_field: value})
    if quantity in ("angle", "hs"):
        with pytest.raises(SpecError, match=rf"axes\.{quantity} = .*{re.escape(allowed)}"):
            parse_spec({"axes": {quantity: [value]}})
    elif quantity == "seed":
        with pytest.raises(SpecError, match=rf"axes\.seed = .*{re.escape(allowed)}"):
            parse_spec({"axes": {"seed": [value]}})
    else:
        with pytest.raises(SpecError, match=rf"fixed\.step = .*{re.escape(allowed)}"):
            parse_spec({"fixed": {"step": value}})
    code, _, err = _main(["run", option, repr(value), "--no-build"], capsys)
    assert code == 2 and option in err and allowed in err, err
    # and the help text states the same range
    code, out, _ = _main(["run", "--help"], capsys)
    assert allowed in " ".join(out.split())
