"""The comparison report ``results/report.md``: both scenarios beside the paper, claims, figures.

Reads what the studies wrote (``<out>/<scenario>/<study>/*.csv`` and ``run_info.json``, see
:mod:`foilcosim.studies`), so it can be re-run on its own (``foilcosim report``). Layout: the
scenarios' settings with their sources; the paper's headline tables beside ours for each
scenario; the paper's claims checked per scenario and on the paper's own numbers
(:mod:`.claims`, criteria fixed in advance); then, per scenario, the claims' evidence, the run
settings and one section per study (:mod:`.sections`); last the ablation and robustness
campaigns (:mod:`.campaigns`, from ``<out>/campaigns/``). :data:`PAPER` (:mod:`.paper`) holds the
paper's published numbers.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from foilcosim.fmubuild import ROOT
from foilcosim.report.baseline import baseline_section
from foilcosim.report.campaigns import campaigns_section
from foilcosim.report.claims import CLAIM_CRITERIA, NOT_COMPARABLE, UNDECIDED, check_claims
from foilcosim.report.markdown import ci, fmt, md_table, read_rows
from foilcosim.report.paper import PAPER
from foilcosim.report.sections import (
    SECTIONS,
    comparison_cells,
    perturbation_overview,
    settings_section,
)

__all__ = ["PAPER", "CLAIM_CRITERIA", "NOT_COMPARABLE", "UNDECIDED", "check_claims",
           "write_report"]

VERDICT = {True: "**TRUE**", False: "**FALSE**", UNDECIDED: "undecided",
           NOT_COMPARABLE: "not comparable", None: "not measured"}
STUDIES = tuple(s for s, _, _ in SECTIONS)
READING = """Where the paper's ordering does not appear, the sections below show why:

- Sizes. In 'paper' (noise-free, delay-free full-state feedback, ideal servo) every controller's
  errors are two to three orders of magnitude below the paper's: such a loop is far stiffer than
  the paper's, whose Table 2 also rises again above g = 10, which a noise-free observer cannot
  do (compare the observer study in 'physical'). Our wave pitch moment is also about 25 times
  smaller than the paper's (the fore and aft foils' wave lift nearly balances about the CG): the
  pitch-disturbance sensitivity shows what a larger moment does.
- Regularised zones ('paper', comparison): at these error sizes the terminal term and the
  reaching law's power term spend most of the time inside their regularised (linear) zones, so
  the controllers differ mostly by their linear gains and by what their surfaces feed back; the
  full-order TSMC (continuous control, its poles matched to the first-order design, no
  fractional operator) is then not the weakest.
- Controller definitions: the comparison's variants table shows the first-order sign-law TSMC
  (bang-bang flaps at the sampling rate) and AFONTSMC without its compensator (the other reading
  of "FOTSMC without saturation compensation").
- Which loop. Only 'physical' is an autopilot's loop (servo, sensors, state estimator); the
  claims are read there first. 'physical-unfiltered' feeds raw sensor samples to the control
  law, which no autopilot does: measurement noise through the fractional controllers'
  D^(1-alpha) (each sample step amplified by h^-(1-alpha)), the boundary layers' slopes and B^-1
  becomes flap commands thousands of deg/s fast (attribution, 'raw sensor only'), the servo
  slews at its rate limit, and the runs are chaotic (the perturbation study): its per-run
  numbers do not reproduce, and the perturbation study lists which of its verdicts survive.
  Statements about that loop are about the missing front end, not about a controller. With the
  estimator the same sensor costs each controller far less (what the control law reads: the
  state-error table).
- 'physical', AFONTSMC. Its result there is not the compensator's or the observer's: the
  attribution's last two columns rerun 'physical' with the pitch terminal zone back at the
  heave number, and with the compensator fed the servo's applied - commanded instead of eqs
  17-18's position excess; either brings AFONTSMC back to the size of FOTSMC. With the pitch
  terminal zone in pitch units (the rule fixed from the craft geometry before any run) the
  terminal term is steeper on small pitch errors; with the estimate's residual noise and the
  30 deg/s servo, AFONTSMC's adaptive gain climbs to its cap on some seeds and its commands
  chatter faster than the servo can follow (its RMS flap rate sits at the limit: the flap
  activity table), a rate-limit cycle in which heave errors grow; on other seeds it stays small,
  so its seed spread is wide. FOTSMC, the same surface with a fixed gain, and TSMC do not enter
  it. Nothing was retuned for this: the scenario's values are as fixed in advance, the same for
  the three controllers.
- 'physical', FOTSMC and TSMC: the paired differences (evidence per scenario) decide between
  them cell by cell; 'physical-accel' shows how much that verdict depends on the front end (a
  vertical accelerometer, its bias estimated, sharpens the rate estimate, which helps the
  integer-order TSMC most).
- Chaos and step size. The perturbation study names the loops whose single runs move with a
  1e-12 m change of z0 and how far the metrics move with the macro step (2.5 / 10 ms): only the
  verdicts listed there as holding across the perturbations are claims we make; per-run
  numbers of a chaotic loop are one sample of a distribution, and its tables' intervals say how
  wide. Where TSMC's runs move in 'physical', the cause is the sensor's quantization: a
  difference below one pitch-rate quantum changes no sample, and TSMC, whose only disturbance
  rejection is its integrated sign, lets it grow like the open-loop craft until a sample
  differs ('Which loop is chaotic' above; docs/decisions.md).
- The LQR baseline (not in the paper): linear state feedback on the same nominal model, Bryson
  weights from the paper's numbers, fixed before any run; its design is told the scenario's
  servo (docs/decisions.md, 'LQR baseline'). Each scenario's 'Against the LQR baseline' table
  says where each sliding-mode controller beats it. With the ideal servo ('paper') nothing
  prices flap rate; behind the physical servo Bryson's rule on its 30 deg/s rate limit makes
  the LQR a slow, smooth loop (flap rates far below the limit): a conservative linear
  reference, not a controller tuned to compete.
"""


CAMPAIGNS_INTRO = """Sweeps from spec files (`foilcosim campaign`, `examples/`), each case a closed
loop as in the studies, with the mean and 95 % t interval over seeds; tables and figures in
`campaigns/<name>/`. The ablation ladder asks which of AFONTSMC's additions buys what, in the
paper's loop, the autopilot loop and the unfiltered loop; the two robustness maps where each
controller stops working over sensor noise x delay x servo rate limit, once with the state
estimator told the sensor and once with raw samples to the control law (the unfiltered map),
with the threshold fixed in advance (docs/decisions.md, 'Robustness map'). The maps run on the
paper's loop underneath (heave terminal zone in both channels), so AFONTSMC's rate-limit cycle
of 'physical' (its attribution) does not appear in them."""


def _scenarios(out: Path) -> list[str]:
    """The scenario folders present under `out`, in the order of foilcosim.scenarios."""
    from foilcosim.scenarios import SCENARIOS

    return [s for s in SCENARIOS if (out / s).is_dir()]


def _units(fmu_dir: Path) -> dict[tuple[str, str], str]:
    """(component, variable) -> unit, from the built FMUs' model descriptions (if built)."""
    from fmpy import read_model_description

    from foilcosim.system import FIXED_COMPONENTS

    units = {}
    for comp, ident in FIXED_COMPONENTS.items():
        path = fmu_dir / f"{ident}.fmu"
        if path.is_file():
            for v in read_model_description(str(path)).modelVariables:
                units[(comp, v.name)] = v.unit or ""
    return units


def _display(value, unit: str) -> str:
    """A parameter value in its display unit: rad -> deg, rad/s -> deg/s (6 digits)."""
    if unit in ("rad", "rad/s") and isinstance(value, float):
        return f"{math.degrees(value):.6g} {unit.replace('rad', 'deg')}"
    return f"{value:.6g} {unit}".strip() if isinstance(value, float) else f"{value} {unit}"


def _scenario_section(fmu_dir: Path) -> str:
    """Every parameter a scenario sets, its value in display units and its source."""
    from foilcosim.scenarios import SCENARIOS

    units = _units(fmu_dir)
    rows = []
    for sc in SCENARIOS.values():
        for comp, values in sc.settings.items():
            for name, setting in values.items():
                rows.append([sc.name, f"{comp}.{name}",
                             _display(setting.value, units.get((comp, name), "")),
                             setting.source])
    text = [f"- **{sc.name}**: {sc.description}" for sc in SCENARIOS.values()]
    text += ["", "Values in display units (the FMUs take SI and rad; the sources and the "
             "reasoning behind each value are in docs/scenarios.md); the same for all three "
             "controllers, chosen before any controller was run in them.", "",
             md_table(["scenario", "parameter", "value", "source"], rows)]
    return "\n".join(text)


def _headline(out: Path, scenarios: list[str]) -> str:
    """Tables 3 and 5 (RMSE) and the RMS flap rates: the paper and each scenario side by side."""
    text = []
    for key, unit, scale, digits in (("table3", "mm", 1e3, 2), ("table5", "deg", 1.0, 3)):
        cells = {sc: comparison_cells(out, sc, key) for sc in scenarios}
        cells = {sc: c for sc, c in cells.items() if c}
        if not cells:
            continue
        first = next(iter(next(iter(cells.values())).values()))
        angles = [c[: -len("deg_mean")] for c in first if c.endswith("deg_mean")]
        body = []
        for label, ctrl in (("AFONTSMC", "afontsmc"), ("FOTSMC", "fotsmc"), ("TSMC", "tsmc"),
                            ("LQR", "lqr")):
            if ctrl in PAPER[key]["rows"]:  # the LQR baseline is ours only
                body.append([label, "paper", *(fmt(PAPER[key]["rows"][ctrl][int(float(a))]
                                                   * scale, digits) for a in angles)])
            for sc, rows in cells.items():
                r = rows.get(label)
                body.append([label, f"ours, {sc}", *(
                    ci(r, f"{a}deg", digits, scale) if r else "n/a" for a in angles)])
        what = "heave" if key == "table3" else "pitch"
        text += [f"**{what} RMSE [{unit}]** (paper Table {key[-1]}; ours: mean over seeds "
                 "[95 % interval of the mean]; seeds per scenario in its run settings)", "",
                 md_table(["controller", "source", *(f"{a} deg" for a in angles)], body), ""]
    rates = []
    for sc in scenarios:
        limit = _rate_limit_text(sc)
        for r in read_rows(out / sc / "comparison" / "flaps.csv") or []:
            rates.append([r["label"], sc, ci(r, "flap_fore_rate_rms", 1),
                          ci(r, "flap_aft_rate_rms", 1), limit, ci(r, "flap_fore_rms", 3),
                          ci(r, "flap_aft_rms", 3)])
    if rates:
        text += ["**Flap activity** (mean over angles and seeds [95 % interval over the seeds' "
                 "angle means]; the paper gives no numbers). An RMS rate at the servo's rate "
                 "limit means the flaps slew at the limit most of the time: the command moves "
                 "faster than the servo can follow.",
                 "", md_table(["controller", "scenario", "RMS rate fore [deg/s]",
                               "RMS rate aft [deg/s]", "servo rate limit [deg/s]",
                               "RMS fore [deg]", "RMS aft [deg]"], rates)]
    state = [[r["label"], sc, ci(r, "est_z_rmse", 3, 1e3), ci(r, "est_theta_rmse", 4),
              ci(r, "est_z_dot_rmse", 3, 1e3), ci(r, "est_theta_dot_rmse", 4)]
             for sc in scenarios for r in read_rows(out / sc / "comparison" / "state.csv") or []]
    if state:
        text += ["", "**What the control law reads**: RMS error of the z, theta, z_dot, "
                 "theta_dot fed to the observer and the controllers (the estimator's output, "
                 "the raw sensor in 'physical-unfiltered', the exact states in 'paper') against "
                 "the true states; mean over angles and seeds [95 % interval].", "",
                 md_table(["controller", "scenario", "z [mm]", "theta [deg]", "z_dot [mm/s]",
                           "theta_dot [deg/s]"], state)]
    return "\n".join(text) if text else "No comparison results yet."


def _rate_limit_text(scenario: str) -> str:
    """The scenario's flap servo rate limit [deg/s] ('none' for the ideal servo)."""
    from foilcosim.scenarios import scenario_parameters

    limit = scenario_parameters(scenario).get("actuator", {}).get("rate_limit", 0.0)
    return f"{math.degrees(limit):g}" if limit else "none"


def _claims_matrix(claims: dict[str, list[dict]]) -> str:
    order: dict[str, dict] = {}
    for items in claims.values():
        for c in items:
            order.setdefault(c["claim"], c)
    rows = []
    for text, first in order.items():
        per = {sc: next((c for c in items if c["claim"] == text), None)
               for sc, items in claims.items()}
        if all(c is None or c["holds"] is None for c in per.values()):
            continue  # a study run in no scenario: its placeholder claim says nothing
        paper = first["paper"]
        rows.append([text, "n/a" if paper is None else VERDICT[paper],
                     *(VERDICT[c["holds"]] if c else "not measured" for c in per.values())])
    lo, hi = CLAIM_CRITERIA["ratio_range"]
    return "\n".join([
        "Criteria fixed in advance, on paired differences over common seeds (the same seed "
        "gives every controller the same waves, perturbation and sensor noise): 'A better "
        "(smaller) than B' in a cell is TRUE where the 95 % Student-t interval of the mean of "
        "A - B over the seeds lies below 0, FALSE where it lies above 0, and undecided where it "
        "contains 0; a claim over m cells (every pair of the ordering, every angle, both "
        "channels) is TRUE if every cell is TRUE, FALSE if any is FALSE, else undecided, where "
        "a cell of it is FALSE only if its interval at 1 - 0.05/m lies above 0 (Bonferroni: "
        "one FALSE cell suffices, a union of m tests). "
        f"'About 3 times': the per-seed ratio TSMC/AFONTSMC averaged over the angles, TRUE if "
        f"the 95 % interval of its mean over seeds lies inside [{lo:g}, {hi:g}], FALSE if "
        "wholly outside, else undecided. 'Not comparable': the quantities are equal by "
        "construction (e.g. all settling times 0). The column 'paper's numbers' judges the "
        "paper's own single numbers by plain strict comparisons (no seeds, no interval). The "
        "paired intervals of every cell are listed per scenario below.", "",
        md_table(["claim", "paper's numbers", *(f"ours, {sc}" for sc in claims)], rows)])


def _scenario_part(out: Path, scenario: str, claims: list[dict]) -> list[str]:
    parts = [f"## Scenario '{scenario}'", "", "### Claims: evidence", "",
             "Differences are mean [95 % interval] over the seeds both ran, with the cell's "
             "verdict; heave in mm, pitch in deg.", "",
             md_table(["claim", "measured", "evidence"],
                      [[c["claim"], VERDICT[c["holds"]], c["evidence"]] for c in claims])]
    for c in claims:
        if c.get("table"):
            header, rows = c["table"]
            note = f" ({c['note']})" if c.get("note") else ""
            parts += ["", f"**{c['claim']}**: {VERDICT[c['holds']]}{note}", "",
                      md_table(header, rows)]
    parts += ["", *baseline_section(out / scenario)]
    parts += ["", "### Run settings", "", settings_section(out, scenario, STUDIES), ""]
    from foilcosim.studies.parameters import COMPARE_SCENARIOS

    for study, heading, section in SECTIONS:
        elsewhere = scenario not in COMPARE_SCENARIOS.get(study, (scenario,))
        if elsewhere and not (out / scenario / study).is_dir():
            continue  # a study `compare` runs in another scenario only
        parts += [f"### {heading}", "", section(out, scenario), ""]
    return parts


def _perturbation_part(out: Path, scenarios: list[str]) -> list[str]:
    """Which scenario is chaotic and which verdicts survive z0 and macro-step perturbations."""
    table = perturbation_overview(out, scenarios)
    if table is None:
        return []
    return ["## Which loop is chaotic: single runs under perturbations", "",
            "Per scenario, from its perturbation study (a 1e-12 m initial heave, macro steps "
            "2.5 and 10 ms against 5 ms; rule fixed in advance, docs/decisions.md): whether "
            "single runs are reproducible, and which paired verdicts (AFONTSMC - TSMC, "
            "AFONTSMC - FOTSMC, FOTSMC - TSMC in heave and pitch RMSE) are the same under all "
            "four variants. Only those are claims the perturbations do not move.", "", table,
            "", MOVING_RUNS, ""]


MOVING_RUNS = (
    "Why a run moves (docs/decisions.md, 'Why TSMC's runs move in physical'; "
    "`bench/tsmc_divergence.py`): a difference between two runs below one step of a quantized "
    "sensor channel (in 'physical' the pitch rate's 0.01 deg/s) changes no sample, so the loop "
    "sees it only through the channels without a quantizer. TSMC rejects disturbances only "
    "through the integral of sign(s), which such a difference does not flip, so in its loop the "
    "difference grows like the craft's unstable open-loop heave mode until one quantized sample "
    "or one sign comes out different, and from that step on the runs part. FOTSMC and AFONTSMC "
    "feed back the disturbance observer's estimate, built continuously from the estimated "
    "velocities (the unquantized heave rate among them), which holds such a difference. Past "
    "that step a run's numbers are reproducible to the size of the change in the table, not "
    "to their digits; the claims rest on the seed-paired verdicts listed as holding across."
)
"""Which element makes a run move with z0, stated as the mechanism (the numbers are in the
table above and in docs/decisions.md)."""

COMPARE_INFO = "compare_info.json"  # the last `foilcosim compare`'s wall time, for rewrites


def _compare_wall_time(out: Path, given: float | None) -> float | None:
    """The given wall time, stored in ``out/compare_info.json``; without one (``foilcosim
    report``, ``make campaigns``) the stored one of the last compare, if any."""
    info = out / COMPARE_INFO
    if given is not None:
        out.mkdir(parents=True, exist_ok=True)
        info.write_text(json.dumps({"compare_wall_time_s": given}) + "\n", encoding="utf-8")
        return given
    try:
        return float(json.loads(info.read_text(encoding="utf-8"))["compare_wall_time_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_report(
    out: str | os.PathLike = ROOT / "results",
    compare_wall_time: float | None = None,
    path: str | os.PathLike | None = None,
) -> Path:
    """Write ``<out>/report.md`` from the study results under ``<out>/<scenario>/``.

    Parameters
    ----------
    out : path
        The results root the studies wrote into.
    compare_wall_time : float, optional
        Wall time of the whole ``foilcosim compare`` run [s], stated at the top.
    path : path, optional
        Where to write (default ``<out>/report.md``).

    Returns
    -------
    Path
        The report written.
    """
    out = Path(out)
    compare_wall_time = _compare_wall_time(out, compare_wall_time)
    scenarios = _scenarios(out)
    claims = {sc: check_claims(out / sc) for sc in scenarios}
    wall = ("" if compare_wall_time is None or not math.isfinite(compare_wall_time) else
            f" Total wall time of `foilcosim compare`: {compare_wall_time:.1f} s.")
    sections = [
        "# FSHC co-simulation: the paper's Section 4 reproduced through FMI/SSP",
        "",
        "Niu et al. (2025), AFONTSMC for a fully submerged hydrofoil craft. Runs: the SSP closed "
        "loop (HeightReference, HydrofoilPlant, MotionSensor, DisturbanceObserver, controller, "
        "FlapActuator) on the harness master (Gauss-Seidel, fmpy), in two scenarios. The "
        "paper's sea model and ours differ (docs/model.md section 4), so only orderings and "
        "ratios are comparable, not absolute values. Nothing was tuned per controller: all "
        "three share the common gains (docs/decisions.md), and the scenarios' values come from "
        f"sources chosen before the runs (docs/scenarios.md).{wall}",
        "",
        "## Scenarios", "", _scenario_section(ROOT / "fmus"), "",
        "## Side by side with the paper", "", _headline(out, scenarios), "",
        "## Claims of the paper, checked", "", _claims_matrix(claims), "",
        *_perturbation_part(out, scenarios),
        "## Reading the results", "", READING, "",
    ]
    for sc in scenarios:
        sections += _scenario_part(out, sc, claims[sc])
    sections += ["## Campaigns: ablation ladder and robustness maps", "", CAMPAIGNS_INTRO, "",
                 campaigns_section(out), ""]
    target = Path(path) if path is not None else out / "report.md"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text("\n".join(sections), encoding="utf-8")
    return target
