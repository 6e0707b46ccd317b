"""Attribution: which part of the 'physical' scenario changes the results.

The 'physical' scenario (:mod:`foilcosim.scenarios`) adds to the paper's loop a rate-limited,
lagging flap servo (the ``actuator`` settings), the MotionSensor's noise, resolution, sampling and
delay (``sensor``), the StateEstimator told that sensor (``estimator``) and the pitch terminal
zone in pitch units (``controller``). This study runs the three controllers at
:data:`ATTRIBUTION_ANGLE_DEG`, Hs 1.5 m, regulation, with each part of :data:`PARTS` alone on top
of the 'paper' scenario (the sensor without and with its estimator); with none and with all, the
runs are the comparison's at that angle in 'paper' and 'physical' (the report puts them side by
side), so a change of ordering between the scenarios can be traced to its cause. Same seeds,
horizons and metrics as the comparison. It belongs to the 'physical' scenario's results (it
explains them) whatever ``settings.scenario`` says.
"""

from __future__ import annotations

import time as _time
from pathlib import Path

from foilcosim.scenarios import scenario_parameters
from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.parameters import HS, SLIDING_MODE, VARIANTS
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import Table, _long_table, interval_row, stat_columns
from foilsim.declarations import external_names
from foilsim.lqr import LqrGains

ATTRIBUTION_ANGLE_DEG = 60.0  # [deg], the paper's Sec. 4.1 sea
PARTS = {  # part -> components of the 'physical' scenario applied on top of 'paper'
    "servo only": ("actuator",),
    "raw sensor only": ("sensor",),
    "sensor + estimator only": ("sensor", "estimator"),
    "pitch zone only": ("controller",),
}
CHANGES = {  # label -> (overrides on top of 'physical', the controllers that have the parameter)
    "physical, shared pitch zone": ({"controller.zone_rule": 0}, SLIDING_MODE),
    "physical, servo excess": ({"controller.antiwindup_excess": 0}, ("afontsmc",)),
}
"""The 'physical' loop with one of its controller-side settings reverted: the pitch terminal
zone back to the heave number (``zone_rule`` 'shared'), and AFONTSMC's compensator fed the
servo's applied - commanded instead of the position excess of eqs 17-18."""
METRICS = ("heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "flap_aft_rate_rms",
           "obs_force_rmse")


def _overrides(part: str) -> dict[str, object]:
    """The 'physical' settings of the part's components that the sliding-mode controllers have
    (the servo the LQR baseline is told, ``LqrGains``, is no parameter of theirs)."""
    physical = scenario_parameters("physical")
    lqr_only = set(external_names(LqrGains))
    return {f"{comp}.{name}": value for comp in PARTS[part]
            for name, value in physical.get(comp, {}).items()
            if not (comp == "controller" and name in lqr_only)}


def attribution_cases(settings: StudySettings) -> list[Case]:
    """The three controllers x :data:`PARTS` x seeds ('paper' plus the part), then
    :data:`CHANGES` x their controllers x seeds ('physical' with the change)."""
    def case(ctrl, seed, overrides, scenario, tag):
        return Case(controller=ctrl, angle_deg=ATTRIBUTION_ANGLE_DEG, hs=HS, seed=seed,
                    stop=settings.run_stop(), step=settings.step,
                    window_start=settings.run_window(), overrides=overrides, scenario=scenario,
                    tag=tag)

    cases = [case(ctrl, seed, _overrides(part), "paper", part)
             for part in PARTS for ctrl in SLIDING_MODE for seed in settings.seeds]
    cases += [case(ctrl, seed, overrides, "physical", label)
              for label, (overrides, ctrls) in CHANGES.items() for ctrl in ctrls
              for seed in settings.seeds]
    return cases


def attribution_study(settings: StudySettings) -> StudyOutput:
    """Heave/pitch RMSE and flap rates with each part of 'physical' alone, and 'physical' with
    one controller setting reverted."""
    wall0 = _time.perf_counter()
    results = run_cases(attribution_cases(settings), settings.fmu_dir, settings.jobs,
                        settings.progress)
    out_dir = settings.study_dir("attribution")
    long = _long_table("Attribution, per run", results, ["case", "controller", "seed"], METRICS)
    groups: dict[tuple, list[CaseResult]] = {}
    for r in results:
        groups.setdefault((r.case.tag, r.case.controller), []).append(r)
    table = Table(
        f"Attribution at chi {ATTRIBUTION_ANGLE_DEG:g} deg, Hs {HS:g} m: the 'paper' loop with "
        "one part of 'physical' (servo, raw sensor, sensor + estimator, pitch zone), and "
        "'physical' with one controller setting reverted; mean, 95 % interval (low, high) and "
        "std over "
        f"{len(settings.seeds)} seed(s)",
        ["part", "controller", "n", "lost", *stat_columns(METRICS)])
    for (part, ctrl), rs in groups.items():
        row = [part, VARIANTS[ctrl][2], sum(r.ok for r in rs),
               sum(r.status == "lost_control" for r in rs)]
        row += interval_row(rs, METRICS)
        table.rows.append(row)
    files: list[Path] = [long.write_csv(out_dir / "metrics.csv"),
                         table.write_csv(out_dir / "attribution.csv")]
    return _finish("attribution", settings, results, {"attribution": table}, files, wall0,
                   {"angle_deg": ATTRIBUTION_ANGLE_DEG, "hs_m": HS, "stop_s": settings.run_stop(),
                    "parts": {p: list(c) for p, c in PARTS.items()},
                    "changes": {k: v[0] for k, v in CHANGES.items()}})
