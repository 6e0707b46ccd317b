"""Controller FMUs by path: a C FMU and a stock pythonfmu FMU in `run`, `compare-controllers`
and a campaign; the port contract's refusals (docs/controllers.md)."""

from __future__ import annotations

import csv
import math
import re

import pytest
from controller_fmus import build_c_controller, build_pythonfmu_controller
from fmpy import read_model_description

from foilcosim import cli
from foilcosim.controller_fmu import ControllerError, inspect_controller, standard_inputs
from foilcosim.studies import Case
from foilcosim.system import CONTROLLERS, closed_loop

SHORT = ["--stop", "2", "--window", "1", "--no-build"]


@pytest.fixture(scope="module")
def third_party(tmp_path_factory) -> dict[str, object]:
    """modelIdentifier -> path of the C and the pythonfmu controller; 'bad' -> variant ->
    path of the C controller breaking the contract."""
    out = tmp_path_factory.mktemp("controllers")
    fmus = {"CPdController": build_c_controller(out),
            "PyPdController": build_pythonfmu_controller(out)}
    fmus["bad"] = {v: build_c_controller(out / v, variant=v)
                   for v in ("no_cmd_aft", "cmd_fore_input", "z_in_rad", "deg")}
    return fmus


def _main(argv, capsys):
    try:
        code = cli.main(argv)
    except SystemExit as e:
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def _heave(out: str) -> float:
    line = next(x for x in out.splitlines() if x.strip().startswith("heave RMSE"))
    return float(line.split()[2])


def _rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_standard_inputs_are_the_inputs_of_our_controllers(fmu_dir):
    """The one declaration (the wiring into 'controller') lists every input our controller
    FMUs have, in their units."""
    names = [n for n, _ in standard_inputs()]
    for ident in CONTROLLERS.values():
        md = read_model_description(str(fmu_dir / f"{ident}.fmu"))
        assert sorted(v.name for v in md.modelVariables if v.causality == "input") == (
            sorted(names)), ident


@pytest.mark.parametrize("ident", ["CPdController", "PyPdController"])
def test_run_by_path(ident, third_party, fmu_dir, capsys):
    code, out, err = _main(["run", "--controller", str(third_party[ident]),
                            "--fmu-dir", str(fmu_dir), *SHORT], capsys)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith(f"controller {ident} (")
    assert "6 of 16 standard inputs connected; unconnected: z_ref_dot, z_ref_ddot," in lines[0]
    assert lines[1].startswith(f"{ident} chi=60deg")
    assert 0.0 < _heave(out) < 1.0


def test_c_and_pythonfmu_controllers_agree_and_units_convert(third_party, fmu_dir, capsys):
    """The same law in C (-ffp-contract=off) and in Python: the same IEEE operations in the
    same order, so equal metrics; the C FMU with its commands in deg (converted to rad on the
    connection by the SSP unit conversion) agrees to rounding (a factor pi/180 and back)."""
    heave = {}
    for key, fmu in (("c", third_party["CPdController"]), ("py", third_party["PyPdController"]),
                     ("deg", third_party["bad"]["deg"])):
        code, out, err = _main(["run", "--controller", str(fmu), "--fmu-dir", str(fmu_dir),
                                *SHORT], capsys)
        assert code == 0, err
        heave[key] = _heave(out)
    assert heave["c"] == heave["py"]
    assert heave["deg"] == pytest.approx(heave["c"], rel=1e-6)  # 6 printed digits


def test_path_controller_in_the_physical_scenario(third_party, fmu_dir, capsys):
    """The scenario's settings of our controllers (zone_rule) are not applied to an FMU
    without those parameters."""
    code, out, err = _main(["run", "--controller", str(third_party["CPdController"]),
                            "--scenario", "physical", "--fmu-dir", str(fmu_dir), *SHORT], capsys)
    assert code == 0, err
    assert math.isfinite(_heave(out))


def test_compare_controllers_mixes_names_and_paths(third_party, fmu_dir, tmp_path, capsys):
    code, out, err = _main(["compare-controllers", "--quick", "--quiet", "--controllers", "tsmc",
                            str(third_party["CPdController"]), str(third_party["PyPdController"]),
                            "--out", str(tmp_path), "--fmu-dir", str(fmu_dir), "--jobs", "1",
                            *SHORT[:2], "--no-build"], capsys)
    assert code == 0, err
    folder = tmp_path / "paper" / "comparison"
    rows = _rows(folder / "metrics.csv")
    assert [(r["variant"], r["controller"]) for r in rows] == [
        ("tsmc", "tsmc"), ("CPdController", "CPdController"),
        ("PyPdController", "PyPdController")]
    assert all(r["status"] == "ok" for r in rows)
    table = _rows(folder / "table3_heave_rmse.csv")
    assert [r["controller"] for r in table] == ["TSMC", "CPdController", "PyPdController"]
    assert (folder / "series_CPdController_60deg_seed0.csv").is_file()


def test_compare_runs_the_list_in_the_comparison_and_tracking(third_party, fmu_dir, tmp_path,
                                                              capsys):
    code, out, err = _main(["compare", "--quick", "--quiet", "--scenario", "paper",
                            "--controllers", "tsmc", str(third_party["CPdController"]),
                            "--out", str(tmp_path), "--fmu-dir", str(fmu_dir), "--jobs", "1",
                            "--stop", "2", "--no-build"], capsys)
    assert code == 0, err
    for study in ("comparison", "tracking"):
        rows = _rows(tmp_path / "paper" / study / "metrics.csv")
        assert {r["controller"] for r in rows} == {"tsmc", "CPdController"}, study
    assert (tmp_path / "report.md").is_file()


def test_campaign_variant_names_an_fmu(third_party, fmu_dir, tmp_path, capsys):
    for ident in ("CPdController", "PyPdController"):
        (tmp_path / f"{ident}.fmu").write_bytes(third_party[ident].read_bytes())
    spec = tmp_path / "tiny.toml"
    spec.write_text('[campaign]\nmetrics = ["heave_rmse", "pitch_rmse"]\n'
                    '[fixed]\nstop = 2.0\nwindow_start = 1.0\n'
                    '[axes]\nvariant = ["tsmc", "CPdController.fmu", "PyPdController.fmu", '
                    '"c_half"]\nseed = 1\n'
                    '[variants.c_half]\nbase = "CPdController.fmu"\n'
                    'overrides = { "controller.g00" = 0.035097 }\n', encoding="utf-8")
    code, out, err = _main(["campaign", str(spec), "--out", str(tmp_path / "out"),
                            "--workers", "1", "--fmu-dir", str(fmu_dir), "--no-build"], capsys)
    assert code == 0, err
    rows = _rows(tmp_path / "out" / "cases.csv")
    assert [(r["variant"], r["controller"], r["status"]) for r in rows] == [
        ("tsmc", "tsmc", "ok"), ("CPdController", "CPdController", "ok"),
        ("PyPdController", "PyPdController", "ok"), ("c_half", "CPdController", "ok")]
    assert rows[1]["heave_rmse"] == rows[2]["heave_rmse"]  # the same law, bit for bit
    assert rows[3]["heave_rmse"] != rows[1]["heave_rmse"]  # the override reached the FMU


@pytest.mark.parametrize("variant, message", [
    ("no_cmd_aft", r"controller FMU CPdController \(.*\): no variable 'cmd_aft'; a controller "
                   r"FMU must have the outputs cmd_fore, cmd_aft \(Real, causality 'output'"),
    ("cmd_fore_input", r"controller FMU CPdController \(.*\): variable 'cmd_fore' is a Real with "
                       r"causality 'input'; expected a Real with causality 'output' \[rad\]"),
    ("z_in_rad", r"controller FMU CPdController \(.*\): variable 'z' is in 'rad'; expected 'm' "
                 r"or a unit convertible to it"),
])
def test_refusals(variant, message, third_party, fmu_dir, capsys):
    fmu = third_party["bad"][variant]
    code, out, err = _main(["run", "--controller", str(fmu), "--fmu-dir", str(fmu_dir), *SHORT],
                           capsys)
    assert code == 2
    assert re.search(message, err), err
    with pytest.raises(ControllerError, match=message):
        closed_loop(str(fmu), fmu_dir)


def test_not_a_controller(tmp_path, capsys):
    code, _, err = _main(["run", "--controller", "lqr2", *SHORT], capsys)
    assert code == 2 and "choose one of tsmc, fotsmc, afontsmc" in err
    code, _, err = _main(["run", "--controller", str(tmp_path / "none.fmu"), *SHORT], capsys)
    assert code == 2 and "none.fmu: no such file" in err
    (tmp_path / "text.fmu").write_text("not a zip")
    with pytest.raises(ValueError, match="text.fmu: not an FMU"):
        Case(controller=str(tmp_path / "text.fmu"))


def test_two_fmus_with_one_identifier_are_refused(third_party, fmu_dir, tmp_path, capsys):
    code, _, err = _main(["compare-controllers", "--quick", "--controllers",
                          str(third_party["CPdController"]), str(third_party["bad"]["deg"]),
                          "--out", str(tmp_path), "--fmu-dir", str(fmu_dir), "--no-build"],
                         capsys)
    assert code == 2 and "the same modelIdentifier 'CPdController'" in err, err


def test_inspect_reports_what_it_connects(third_party):
    ctrl = inspect_controller(third_party["CPdController"])
    assert ctrl.model_identifier == "CPdController"
    assert ctrl.inputs == ("z_ref", "theta_ref", "z", "theta", "z_dot", "theta_dot")
    assert "dhat_z" in ctrl.unconnected and ctrl.own_inputs == ()


def test_python_api_runs_a_controller_fmu_by_path(third_party, fmu_dir):
    """foilcosim.run takes a controller FMU path as the CLI does (same case, same code); the
    in-process engine, which has no FMU, refuses it with the argument named."""
    import foilcosim

    fmu = third_party["CPdController"]
    r = foilcosim.run(controller=fmu, stop=2.0, window=1.0, fmu_dir=fmu_dir)
    assert r.status == "ok", r.message
    assert 0.0 < r.metrics["heave_rmse"] < 1.0  # [m]; the bound test_run_by_path uses
    assert r.signals["controller.cmd_fore"].shape == r.signals["time"].shape
    with pytest.raises(ValueError, match="controller"):
        foilcosim.run(controller=fmu, stop=2.0, window=1.0, engine="in-process")
