"""Perturbation: how much one run's metrics move for a 1e-12 m z0 and for another macro step.

The three controllers at :data:`PERTURBATION_ANGLE_DEG`, Hs 1.5 m, regulation, the comparison's
horizon and window, on the first :data:`PERTURBATION_SEEDS` seeds, under the variants of
:data:`PERTURBATIONS`: ``base`` (z0 = 0, the run's macro step h), ``z0`` (initial heave
``plant.z0`` = :data:`Z0_OFFSET` m, z down), ``h2.5ms`` and ``h10ms`` (macro step 2.5 and 10
ms). The plant's RK4 step is :func:`plant_internal_step` (the largest step <= 1 ms dividing h),
set in every variant.

Per seed s, controller c, variant v and metric m (heave RMSE [m], pitch RMSE [deg], RMS fore and
aft flap rate [deg/s]; :data:`METRICS`):

- relative change r = |m_v - m_base| / m_base (infinite when exactly one of the two runs lost
  control, left out when both did);
- its median and max over seeds, and the paired mean change m_v - m_base with its 95 %
  Student-t interval (:func:`foilcosim.statistics.paired_difference`).

A scenario is chaotic (:func:`is_chaotic`, rule fixed before the runs, docs/decisions.md): the
median relative change of heave RMSE under ``z0`` exceeds :data:`CHAOS_THRESHOLD` for at least
one controller. Claims (:data:`CLAIM_PAIRS` x heave and pitch RMSE): the paired verdict of a - b
(:func:`foilcosim.statistics.verdict`) under each variant; :func:`across` says whether it holds
across all four. Beyond the paper (it has no such study).
"""

from __future__ import annotations

import dataclasses
import math
import statistics as _stats
import time as _time
from collections.abc import Mapping, Sequence
from pathlib import Path

from foilcosim.statistics import Interval, paired_difference, verdict
from foilcosim.studies.cases import Case, CaseResult
from foilcosim.studies.parameters import HS, SLIDING_MODE, VARIANTS
from foilcosim.studies.runner import run_cases
from foilcosim.studies.settings import StudyOutput, StudySettings, _finish
from foilcosim.studies.tables import Table, _long_table

PERTURBATION_ANGLE_DEG = 60.0  # [deg], the paper's Sec. 4.1 sea
PERTURBATION_SEEDS = 3  # seeds used: the first 3 of the run's (docs/decisions.md)
Z0_OFFSET = 1e-12  # [m] initial heave of the 'z0' variant (z down)
MAX_RK4_STEP = 1e-3  # [s] the plant's RK4 step at most: its default, docs/model.md section 8
# variant -> (initial heave z0 [m], macro step [s]; None = the run's step); 'base' first
PERTURBATIONS = {
    "base": (0.0, None),
    "z0": (Z0_OFFSET, None),
    "h2.5ms": (0.0, 0.0025),
    "h10ms": (0.0, 0.010),
}
LABELS = {"base": "base", "z0": "z0 = 1e-12 m", "h2.5ms": "h = 2.5 ms", "h10ms": "h = 10 ms"}
METRICS = ("heave_rmse", "pitch_rmse", "flap_fore_rate_rms", "flap_aft_rate_rms")
CLAIM_METRICS = ("heave_rmse", "pitch_rmse")
CLAIM_PAIRS = (("afontsmc", "tsmc"), ("afontsmc", "fotsmc"), ("fotsmc", "tsmc"))  # a - b
CHAOS_METRIC = "heave_rmse"
CHAOS_VARIANT = "z0"
CHAOS_THRESHOLD = 0.01  # median relative change above which a loop is chaotic
CHAOS_RULE = (
    f"chaotic = the median over seeds of the relative change |m' - m| / m of heave RMSE for "
    f"z0 = {Z0_OFFSET:g} m exceeds {CHAOS_THRESHOLD:.0%} for at least one controller (a "
    "contracting loop moves by about 1e-10); fixed before the runs, docs/decisions.md"
)


def plant_internal_step(step: float, max_step: float = MAX_RK4_STEP) -> float:
    """The largest RK4 step <= ``max_step`` [s] that divides the macro step ``step`` [s].

    ``max_step`` itself when step / max_step is an integer (within 1e-9, the FMU's fixed-step
    guard), else step / ceil(step / max_step): 1 ms at 5 and 10 ms, 2.5/3 ms at 2.5 ms.
    """
    if not (math.isfinite(step) and step > 0.0 and math.isfinite(max_step) and max_step > 0.0):
        raise ValueError(f"perturbation: macro step {step!r} s and RK4 step {max_step!r} s "
                         "must be finite and > 0")
    ratio = step / max_step
    n = round(ratio)
    if n >= 1 and abs(ratio - n) <= 1e-9 * n:
        return max_step
    return step / math.ceil(ratio)


def study_seeds(settings: StudySettings) -> tuple:
    """The seeds the study runs: the first :data:`PERTURBATION_SEEDS` of ``settings.seeds``."""
    return tuple(settings.seeds[:PERTURBATION_SEEDS])


def perturbation_cases(settings: StudySettings) -> list[Case]:
    """The three controllers x :data:`PERTURBATIONS` x seeds; ``tag`` = the variant."""
    cases = []
    for variant, (z0, step) in PERTURBATIONS.items():
        h = settings.step if step is None else step
        overrides = {"plant.z0": z0, "plant.internal_step": plant_internal_step(h)}
        cases += [Case(controller=ctrl, angle_deg=PERTURBATION_ANGLE_DEG, hs=HS, seed=seed,
                       stop=settings.run_stop(), step=h, window_start=settings.run_window(),
                       overrides=overrides, scenario=settings.scenario, tag=variant)
                  for ctrl in SLIDING_MODE for seed in study_seeds(settings)]
    return cases


# ---------------------------------------------------------------------------------------------
# per-run changes, the chaos rule, claims across variants
# ---------------------------------------------------------------------------------------------
def relative_change(base: float, other: float) -> float:
    """|other - base| / base; inf when exactly one is NaN (lost control), NaN when both are."""
    lost = (math.isnan(base), math.isnan(other))
    if all(lost):
        return math.nan
    if any(lost):
        return math.inf
    return abs(other - base) / base if base else (0.0 if other == base else math.inf)


def median_max(changes: Sequence[float]) -> tuple[float, float]:
    """Median and max of the non-NaN relative changes (NaN, NaN if none)."""
    x = [c for c in changes if not math.isnan(c)]
    return (_stats.median(x), max(x)) if x else (math.nan, math.nan)


def chaotic_controllers(medians: Mapping[str, float],
                        threshold: float = CHAOS_THRESHOLD) -> list[str]:
    """The controllers whose median relative change (of heave RMSE under z0) > threshold.

    ``medians``: controller -> median relative change (NaN: no pair of runs; not counted).
    """
    return [c for c, m in medians.items() if not math.isnan(m) and m > threshold]


def is_chaotic(medians: Mapping[str, float], threshold: float = CHAOS_THRESHOLD) -> bool:
    """The rule: a scenario is chaotic when :func:`chaotic_controllers` is not empty."""
    return bool(chaotic_controllers(medians, threshold))


def across(verdicts: Sequence[str]) -> str:
    """'holds: a < b' / 'holds: a > b' (the same decided verdict in every variant),
    'undecided throughout', or 'changes'."""
    first = verdicts[0]
    if any(v != first for v in verdicts):
        return "changes"
    return "undecided throughout" if first == "undecided" else f"holds: {first}"


def _by_seed(results: Sequence[CaseResult], metric: str) -> dict[int, float]:
    return {r.case.seed: r.metrics.get(metric, math.nan) for r in results}


def _groups(results: Sequence[CaseResult]) -> dict[tuple[str, str], list[CaseResult]]:
    groups: dict[tuple[str, str], list[CaseResult]] = {}
    for r in results:
        groups.setdefault((r.case.tag, r.case.controller), []).append(r)
    return groups


def change_table(groups, seeds: Sequence[int]) -> tuple[Table, dict[str, float]]:
    """Per controller x variant (not base) x metric: median, max, paired change and interval.

    Returns the table and, per controller, the median relative change the chaos rule reads."""
    table = Table(
        f"Perturbation: per-run relative change |m' - m| / m against base over seeds "
        f"{list(seeds)} (inf: one run lost control), and the paired mean change m' - m with its "
        "95 % interval (heave in m, pitch in deg, rates in deg/s)",
        ["controller", "variant", "metric", "n", "median_rel", "max_rel", "change_mean",
         "change_low", "change_high"])
    chaos: dict[str, float] = {}
    for ctrl in SLIDING_MODE:
        base = groups.get(("base", ctrl), [])
        for variant in list(PERTURBATIONS)[1:]:
            other = groups.get((variant, ctrl), [])
            for metric in METRICS:
                b, o = _by_seed(base, metric), _by_seed(other, metric)
                rel = [relative_change(b[s], o[s]) for s in b if s in o]
                med, top = median_max(rel)
                diff = paired_difference(o, b)
                table.rows.append([VARIANTS[ctrl][2], variant, metric, diff.n, med, top,
                                   diff.mean, diff.low, diff.high])
                if variant == CHAOS_VARIANT and metric == CHAOS_METRIC:
                    chaos[ctrl] = med
    return table, chaos


def claims_tables(groups) -> tuple[Table, Table]:
    """The paired verdicts of :data:`CLAIM_PAIRS` per variant, and whether each holds across."""
    long = Table("Perturbation: paired difference a - b over common seeds per variant, 95 % "
                 "interval and verdict", ["a", "b", "metric", "variant", "n", "mean", "low",
                                           "high", "verdict"])
    wide = Table("Perturbation: claims across the variants (the verdict under each; 'holds' = "
                 "the same decided verdict under all)",
                 ["a", "b", "metric", *PERTURBATIONS, "across"])
    for a, b in CLAIM_PAIRS:
        for metric in CLAIM_METRICS:
            verdicts = []
            for variant in PERTURBATIONS:
                diff: Interval = paired_difference(
                    _by_seed(groups.get((variant, a), []), metric),
                    _by_seed(groups.get((variant, b), []), metric))
                verdicts.append(verdict(diff))
                long.rows.append([VARIANTS[a][2], VARIANTS[b][2], metric, variant, diff.n,
                                  diff.mean, diff.low, diff.high, verdicts[-1]])
            wide.rows.append([VARIANTS[a][2], VARIANTS[b][2], metric, *verdicts,
                              across(verdicts)])
    return long, wide


def perturbation_study(settings: StudySettings) -> StudyOutput:
    """Per-run changes under z0 and macro-step perturbations, the chaos rule, claims across."""
    wall0 = _time.perf_counter()
    seeds = study_seeds(settings)
    settings = dataclasses.replace(settings, seeds=seeds)  # run_info states the seeds run
    results = run_cases(perturbation_cases(settings), settings.fmu_dir, settings.jobs,
                        settings.progress)
    out_dir = settings.study_dir("perturbation")
    groups = _groups(results)
    long = _long_table("Perturbation, per run", results, ["case", "controller", "seed"],
                       METRICS)
    changes, chaos = change_table(groups, seeds)
    claims, claims_across = claims_tables(groups)
    files: list[Path] = [long.write_csv(out_dir / "metrics.csv"),
                         changes.write_csv(out_dir / "changes.csv"),
                         claims.write_csv(out_dir / "claims.csv"),
                         claims_across.write_csv(out_dir / "claims_across.csv")]
    steps = {v: settings.step if h is None else h for v, (_, h) in PERTURBATIONS.items()}
    return _finish("perturbation", settings, results,
                   {"changes": changes, "claims_across": claims_across}, files, wall0, {
                       "angle_deg": PERTURBATION_ANGLE_DEG, "hs_m": HS,
                       "stop_s": settings.run_stop(),
                       "variants": {v: {"label": LABELS[v], "z0_m": z0, "step_s": steps[v],
                                        "internal_step_s": plant_internal_step(steps[v])}
                                    for v, (z0, _) in PERTURBATIONS.items()},
                       "chaos_rule": CHAOS_RULE, "chaos_threshold": CHAOS_THRESHOLD,
                       "chaos_medians": {VARIANTS[c][2]: m for c, m in chaos.items()},
                       "chaotic": is_chaotic(chaos),
                       "chaotic_controllers": [VARIANTS[c][2]
                                               for c in chaotic_controllers(chaos)]})
