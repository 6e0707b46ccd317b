"""Campaign specs: a TOML sweep file -> the list of cases it names.

A spec names axes (each a list of values; the campaign is their Cartesian product), settings
common to every case, and the metrics to keep::

    [campaign]
    name = "quick"                      # default: the file's stem
    metrics = ["heave_rmse", "pitch_rmse"]   # default: DEFAULT_METRICS
    figures = ["ablation"]              # figure kinds to draw: FIGURE_KINDS (default none)

    [fixed]                             # every case (defaults: foilcosim.studies.parameters)
    stop = 10.0                         # [s]
    window_start = 2.0                  # [s], metrics over t >= window_start
    step = 0.005                        # [s] macro step
    overrides = { "plant.internal_step" = 0.001 }   # fixed component.variable values
    estimator = "matched"               # ESTIMATOR_MODES; default "scenario"

    [axes]                              # any subset; an axis not given keeps its default
    variant = ["tsmc", "fotsmc", "afontsmc"]  # foilcosim.studies.parameters.VARIANTS or [variants]
    # a variant may be a controller FMU path ("build/MyController.fmu", relative to the spec's
    # folder), named by its modelIdentifier; also as a [variants.NAME] base
    scenario = ["paper", "physical"]
    angle = [30.0, 60.0]                # encounter angle [deg]
    hs = [1.5]                          # significant wave height [m]
    seed = 3                            # a count (seeds 0..2) or a list of seeds
    perturbation = [0.0, 0.1]           # plant.perturbation (relative)
    noise_scale = [0.0, 1.0]            # x the 'physical' scenario's sensor noise std
    delay = [0.0, 0.01]                 # [s] measurement delay of all four sensor channels
    rate_limit = [0.0, 30.0]            # [deg/s] actuator.rate_limit (0 = none)
    servo_lag = [0.0, 0.05]             # [s] actuator.time_constant (0 = ideal)

    [axes.override]                     # any component.variable, in the FMU's units
    "controller.alpha" = [0.6, 0.9]

    [variants.afontsmc_no_aw]           # extra named variants: a base variant + overrides
    base = "afontsmc"
    overrides = { "controller.antiwindup" = false }
    label = "AFONTSMC w/o anti-windup"

Axis order of the product (the case order, seeds innermost so that a cell's seeds are
adjacent): :data:`AXIS_ORDER`, then the override axes in file order, then ``seed``. Every case
has a key: the first 16 hex digits of the SHA-256 of its JSON (:meth:`Case.to_dict`, keys
sorted), so the same case gets the same key in any spec and on any machine.

Units follow the FMUs (SI, rad) except the named axes ``angle`` [deg] and ``rate_limit``
[deg/s], which are converted. Each named axis's unit and allowed range are those of
:data:`foilcosim.studies.ranges.QUANTITIES` (the Case record and the CLI use the same).
``delay`` [s] becomes ``sensor.delay_<c>`` = delay / period of
channel c (its sampling period in the case's scenario and overrides, or the macro step when it
samples every step); a delay that is not a whole number of samples is an error naming the
channel.

``estimator`` (under ``[fixed]`` only, so that a cell never mixes two front ends):
``"scenario"`` (default) leaves the StateEstimator as the case's scenario sets it; ``"matched"``
turns it on in every case, told the case's sensor: :func:`foilcosim.scenarios.matched_estimator`
over the scenario's sensor settings with the case's ``sensor.*`` overrides (the noise_scale and
delay axes, fixed and variant overrides) applied, so its noise_* is the sensor's scaled noise,
its delay_* the delay in whole samples and its quant_* / period_* the sensor's. The filter needs
a measurement variance > 0, so its noise std on channel c is at least
:data:`MATCHED_NOISE_FLOOR` x the 'physical' sensor noise of c (``NOISE_REFERENCE``): at
noise_scale 0 the filter runs, told a sensor ten times better than the data sheet (the rule and
its reason: docs/decisions.md, "Robustness map"). Explicit ``estimator.*`` overrides in the spec
win over the matched values.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import numbers
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from foilcosim.controller_fmu import ControllerError, controller_label, controller_path
from foilcosim.scenarios import (
    PHYSICAL,
    SCENARIOS,
    Setting,
    matched_estimator,
    scenario_parameters,
)
from foilcosim.studies.case_metrics import lost_metrics
from foilcosim.studies.cases import Case
from foilcosim.studies.parameters import DEG, STEP, STOP, VARIANTS, WINDOW_START
from foilcosim.studies.ranges import QUANTITIES

__all__ = [
    "AXIS_ORDER", "DEFAULT_METRICS", "ESTIMATOR_MODES", "FIGURE_KINDS", "MATCHED_NOISE_FLOOR",
    "CampaignCase", "CampaignSpec", "SpecError", "case_key", "load_spec", "parse_spec",
]

AXIS_ORDER = ("variant", "scenario", "angle", "hs", "perturbation", "noise_scale", "delay",
              "rate_limit", "servo_lag")
"""Named axes, outermost first (``seed`` is always innermost, override axes before it)."""
FIXED_KEYS = ("stop", "step", "start", "window_start", "step_time", "feedforward", "ordering",
              "overrides", "estimator", *AXIS_ORDER)
ESTIMATOR_MODES = {  # [fixed] estimator -> what it does (module docstring)
    "scenario": "the StateEstimator as the scenario sets it",
    "matched": "the StateEstimator on, matched to the case's sensor",
}
CAMPAIGN_KEYS = ("name", "description", "metrics", "figures")
FIGURE_KINDS = {  # kind -> the axes it needs swept (foilcosim.campaigns.plots)
    "ablation": ("variant",),
    "robustness": ("variant", "noise_scale", "delay"),
}
VARIANT_KEYS = ("base", "overrides", "label")
DEFAULT_METRICS = ("heave_rmse", "pitch_rmse", "flap_fore_rms", "flap_aft_rms",
                   "flap_fore_rate_rms", "flap_aft_rate_rms")
SENSOR_CHANNELS = ("z", "theta", "z_dot", "theta_dot")
# The 'physical' scenario's sensor noise std per channel (SI): noise_scale = 1 is that noise.
NOISE_REFERENCE = {c: float(PHYSICAL.settings["sensor"][f"noise_{c}"].value)
                   for c in SENSOR_CHANNELS}
_DEFAULTS = {"variant": "afontsmc", "scenario": "paper", "angle": QUANTITIES["angle"].default,
             "hs": QUANTITIES["hs"].default}
MATCHED_NOISE_FLOOR = 0.1
"""x NOISE_REFERENCE: the least noise std a matched estimator is told (it refuses R = 0)."""
_WHOLE = 1e-9  # relative tolerance of "delay is a whole number of samples" (float division)


class SpecError(ValueError):
    """A campaign spec is invalid; the message names the key and the allowed values."""


def case_key(case: Case) -> str:
    """Stable key of a case: 16 hex digits of SHA-256 over its sorted JSON."""
    text = json.dumps(case.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class CampaignCase:
    """One case of a campaign: its position, key, axis values and the Case record."""

    index: int
    key: str
    axes: Mapping[str, Any]
    case: Case


@dataclass
class CampaignSpec:
    """A parsed spec: name, axis names (columns), metrics and the cases in product order."""

    name: str
    description: str
    axes: tuple[str, ...]
    metrics: tuple[str, ...]
    cases: list[CampaignCase] = field(default_factory=list)
    variants: Mapping[str, tuple] = field(default_factory=dict)
    figures: tuple[str, ...] = ()
    estimator: str = "scenario"
    """The ``[fixed] estimator`` mode of every case (:data:`ESTIMATOR_MODES`)."""

    @property
    def cell_axes(self) -> tuple[str, ...]:
        """The axes that define a summary cell (every axis but ``seed``)."""
        return tuple(a for a in self.axes if a != "seed")


# ---------------------------------------------------------------------------------------------
def _where(key: str) -> str:
    return f"campaign spec: {key}"


def _list(key: str, value) -> list:
    if not isinstance(value, list) or not value:
        raise SpecError(f"{_where(key)} = {value!r}: a non-empty list of values is required")
    if len({json.dumps(v, sort_keys=True) for v in value}) != len(value):
        raise SpecError(f"{_where(key)} = {value!r}: values must be distinct")
    return value


def _table(key: str, value) -> dict:
    if not isinstance(value, dict):
        raise SpecError(f"{_where(key)}: a table is required, got {value!r}")
    return value


def _unknown(key: str, table: Mapping, allowed) -> None:
    extra = [k for k in table if k not in allowed]
    if extra:
        raise SpecError(f"{_where(key)}: unknown key(s) {extra}; allowed: {', '.join(allowed)}")


def _override_name(key: str, name) -> str:
    if not isinstance(name, str) or name.count(".") != 1 or "" in name.split("."):
        raise SpecError(f"{_where(key)}: {name!r} is not a 'component.variable' name")
    return name


def _override_value(key: str, value):
    if isinstance(value, bool | str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real) and math.isfinite(value):
        return float(value)
    raise SpecError(f"{_where(key)} = {value!r}: a finite number, a boolean or a string")


def _fmu_variant(key: str, value, variants: dict, base_dir: Path) -> str:
    """A variant given as a controller FMU path (relative to the spec's folder): registered
    under its modelIdentifier (its label in every table); returns that name."""
    path = Path(value)
    path = path if path.is_absolute() else Path(base_dir) / path
    try:
        path = controller_path(str(path)).resolve()
        ident = controller_label(str(path))
    except ControllerError as e:
        raise SpecError(f"{_where(key)}: {e}") from None
    if ident in variants and variants[ident][0] != str(path):
        raise SpecError(f"{_where(key)}: {value!r}: its modelIdentifier {ident!r} is already a "
                        "variant name")
    variants[ident] = (str(path), {}, ident)
    return ident


def _is_fmu(value) -> bool:
    return isinstance(value, str) and value.lower().endswith(".fmu")


def _axis_values(name: str, values: list, variants: dict[str, tuple],
                 base_dir: Path = Path()) -> list:
    key = f"axes.{name}"
    if name == "variant":
        values = [_fmu_variant(key, v, variants, base_dir) if _is_fmu(v) else v
                  for v in values]
        if len(set(values)) != len(values):
            raise SpecError(f"{_where(key)} = {values!r}: values must be distinct")
        for v in values:
            if v not in variants:
                raise SpecError(f"{_where(key)}: {v!r} is not a variant; choose from "
                                f"{', '.join(variants)} or give the path of a controller FMU")
        return values
    if name == "scenario":
        for v in values:
            if v not in SCENARIOS:
                raise SpecError(f"{_where(key)}: {v!r} is not a scenario; choose from "
                                f"{', '.join(SCENARIOS)}")
        return values
    return [QUANTITIES[name].check(_where(key), v, SpecError) for v in values]


def _seeds(value) -> list[int]:
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        if not 1 <= value <= 100_000:
            raise SpecError(f"{_where('axes.seed')} = {value!r}: a count in [1, 100000] or a "
                            "list of seeds")
        return list(range(int(value)))
    return [QUANTITIES["seed"].check(_where("axes.seed"), s, SpecError)
            for s in _list("axes.seed", value)]


def _variants(raw: Mapping, base_dir: Path = Path()) -> dict[str, tuple]:
    variants = dict(VARIANTS)
    for name, entry in _table("variants", raw).items():
        key = f"variants.{name}"
        entry = _table(key, entry)
        _unknown(key, entry, VARIANT_KEYS)
        if name in variants:
            raise SpecError(f"{_where(key)}: the name is already a variant")
        base = entry.get("base")
        if _is_fmu(base):
            base = _fmu_variant(key + ".base", base, variants, base_dir)
        if base not in variants:
            raise SpecError(f"{_where(key + '.base')} = {base!r}: choose from "
                            f"{', '.join(variants)}")
        kind, overrides, _ = variants[base]
        overrides = dict(overrides)
        for oname, value in _table(key + ".overrides", entry.get("overrides", {})).items():
            overrides[_override_name(key + ".overrides", oname)] = _override_value(
                f"{key}.overrides.{oname}", value)
        label = entry.get("label", name)
        if not isinstance(label, str):
            raise SpecError(f"{_where(key + '.label')} = {label!r}: a string is required")
        variants[name] = (kind, overrides, label)
    return variants


def _metrics(raw, probe: Case) -> tuple[str, ...]:
    known = list(lost_metrics(probe, 0.0))  # lost_control_time too
    if raw is None:
        return DEFAULT_METRICS
    for m in _list("campaign.metrics", raw):
        if m not in known:
            raise SpecError(f"{_where('campaign.metrics')}: {m!r} is not a metric; known: "
                            f"{', '.join(known)}")
    return tuple(raw)


def _figures(raw, swept: list[str]) -> tuple[str, ...]:
    kinds = tuple(_list("campaign.figures", raw)) if raw is not None else ()
    for k in kinds:
        if k not in FIGURE_KINDS:
            raise SpecError(f"{_where('campaign.figures')}: {k!r} is not a figure kind; known: "
                            f"{', '.join(FIGURE_KINDS)}")
        missing = [a for a in FIGURE_KINDS[k] if a not in swept]
        if missing:
            raise SpecError(f"{_where('campaign.figures')}: {k!r} needs the axes "
                            f"{', '.join(FIGURE_KINDS[k])} under [axes]; missing "
                            f"{', '.join(missing)}")
    return kinds


# ---------------------------------------------------------------------------------------------
def _sensor_periods(scenario: str, overrides: Mapping[str, Any], step: float) -> dict:
    params = scenario_parameters(scenario).get("sensor", {})
    out = {}
    for c in SENSOR_CHANNELS:
        period = float(overrides.get(f"sensor.period_{c}", params.get(f"period_{c}", 0.0)))
        out[c] = period if period > 0.0 else step
    return out


def _matched_estimator(scenario: str, ov: dict[str, Any]) -> None:
    """Add to `ov` the StateEstimator overrides matched to the case's sensor (module
    docstring); explicit ``estimator.*`` overrides already in `ov` are kept."""
    sensor = dict(SCENARIOS[scenario].settings.get("sensor", {}))
    for name, value in ov.items():
        component, _, variable = name.partition(".")
        if component == "sensor":
            sensor[variable] = Setting(value, "campaign case")
    acc = sensor.get("enable_acc_z")
    matched = matched_estimator(sensor, use_acc_z=bool(acc.value) if acc else False)
    for c in SENSOR_CHANNELS:
        floor = MATCHED_NOISE_FLOOR * NOISE_REFERENCE[c]
        if matched[f"noise_{c}"].value < floor:
            matched[f"noise_{c}"] = Setting(floor, "MATCHED_NOISE_FLOOR")
    for name, setting in matched.items():
        ov.setdefault(f"estimator.{name}", setting.value)


def _case_overrides(point: Mapping[str, Any], variant: tuple, fixed_overrides: Mapping,
                    step: float, estimator: str = "scenario") -> dict[str, Any]:
    """The component.variable overrides of one point of the product."""
    _, variant_overrides, _ = variant
    ov: dict[str, Any] = {**fixed_overrides, **variant_overrides}
    for name, value in point.items():
        if "." in name:
            ov[name] = value
    if "perturbation" in point:
        ov["plant.perturbation"] = point["perturbation"]
    if "noise_scale" in point:
        for c in SENSOR_CHANNELS:
            ov[f"sensor.noise_{c}"] = point["noise_scale"] * NOISE_REFERENCE[c]
    if "rate_limit" in point:
        ov["actuator.rate_limit"] = point["rate_limit"] * DEG
    if "servo_lag" in point:
        ov["actuator.time_constant"] = point["servo_lag"]
    if "delay" in point:
        periods = _sensor_periods(point["scenario"], ov, step)
        for c in SENSOR_CHANNELS:
            samples = point["delay"] / periods[c]
            whole = round(samples)
            if abs(samples - whole) > _WHOLE * max(1.0, samples):
                raise SpecError(
                    f"{_where('axes.delay')} = {point['delay']!r} s: not a whole number of "
                    f"samples of sensor channel {c!r} (period {periods[c]:g} s in scenario "
                    f"{point['scenario']!r}); use a multiple of {periods[c]:g} s")
            ov[f"sensor.delay_{c}"] = int(whole)
    if estimator == "matched":
        _matched_estimator(point["scenario"], ov)
    return ov


def parse_spec(data: Mapping[str, Any], name: str = "campaign",
               base_dir: str | os.PathLike = ".") -> CampaignSpec:
    """A spec from its parsed TOML (a dict); raises :class:`SpecError`. Relative controller
    FMU paths are relative to ``base_dir`` (:func:`load_spec`: the spec's folder)."""
    _unknown("top level", data, ("campaign", "fixed", "axes", "variants"))
    camp = _table("campaign", data.get("campaign", {}))
    _unknown("campaign", camp, CAMPAIGN_KEYS)
    name = camp.get("name", name)
    description = camp.get("description", "")
    for k, v in (("campaign.name", name), ("campaign.description", description)):
        if not isinstance(v, str):
            raise SpecError(f"{_where(k)} = {v!r}: a string is required")
    variants = _variants(data.get("variants", {}), Path(base_dir))
    fixed = _table("fixed", data.get("fixed", {}))
    _unknown("fixed", fixed, FIXED_KEYS)
    axes_raw = dict(_table("axes", data.get("axes", {})))
    override_axes = _table("axes.override", axes_raw.pop("override", {}))
    if "estimator" in axes_raw:
        raise SpecError(f"{_where('axes.estimator')}: give it under [fixed] (one front end per "
                        f"campaign, so that no cell mixes two): {', '.join(ESTIMATOR_MODES)}")
    _unknown("axes", axes_raw, (*AXIS_ORDER, "seed", "override"))

    fixed_overrides = {}
    for oname, value in _table("fixed.overrides", fixed.get("overrides", {})).items():
        fixed_overrides[_override_name("fixed.overrides", oname)] = _override_value(
            f"fixed.overrides.{oname}", value)
    settings = {
        "stop": fixed.get("stop", STOP), "step": fixed.get("step", STEP),
        "start": fixed.get("start", 0.0), "window_start": fixed.get("window_start", WINDOW_START),
        "step_time": fixed.get("step_time"), "feedforward": fixed.get("feedforward", True),
        "ordering": fixed.get("ordering", "gauss-seidel"),
    }
    for k in ("start", "window_start", "step_time"):
        if settings[k] is not None:
            QUANTITIES["time"].check(_where(f"fixed.{k}"), settings[k], SpecError)
    QUANTITIES["stop"].check(_where("fixed.stop"), settings["stop"], SpecError)
    QUANTITIES["step"].check(_where("fixed.step"), settings["step"], SpecError)
    if not isinstance(settings["feedforward"], bool):
        raise SpecError(f"{_where('fixed.feedforward')}: true or false")
    estimator = fixed.get("estimator", "scenario")
    if estimator not in ESTIMATOR_MODES:
        raise SpecError(f"{_where('fixed.estimator')} = {estimator!r}: choose from "
                        f"{', '.join(ESTIMATOR_MODES)}")

    # axes: each a list of values (a fixed single value may be given under [fixed])
    values: dict[str, list] = {}
    for axis in AXIS_ORDER:
        if axis in axes_raw:
            if axis in fixed:
                raise SpecError(f"{_where('fixed.' + axis)}: also given as an axis")
            values[axis] = _axis_values(axis, _list(f"axes.{axis}", axes_raw[axis]), variants,
                                        Path(base_dir))
        else:
            one = [fixed[axis]] if axis in fixed else (
                [_DEFAULTS[axis]] if axis in _DEFAULTS else [])
            if one:
                values[axis] = _axis_values(axis, one, variants, Path(base_dir))
    for oname, vals in override_axes.items():
        key = f"axes.override.{_override_name('axes.override', oname)}"
        vals = [_override_value(key, v) for v in _list(key, vals)]
        if any(isinstance(v, float) for v in vals):  # one column type: int+float -> float
            vals = [float(v) if not isinstance(v, bool | str) else v for v in vals]
        values[oname] = vals
    values["seed"] = _seeds(axes_raw.get("seed", 1))

    swept = [a for a in values if a in axes_raw or a in override_axes]
    columns = ("variant", "controller", "scenario", "angle", "hs",
               *(a for a in swept if a not in ("variant", "scenario", "angle", "hs", "seed")),
               "seed")
    try:  # validates the fixed settings together (window_start < stop, ...)
        probe = Case(controller="afontsmc", stop=float(settings["stop"]),
                     step=float(settings["step"]), start=float(settings["start"]),
                     window_start=float(settings["window_start"]),
                     step_time=settings["step_time"], ordering=settings["ordering"])
    except ValueError as e:
        raise SpecError(f"{_where('fixed')}: {e}") from None
    spec = CampaignSpec(name, description, columns, _metrics(camp.get("metrics"), probe),
                        variants=variants, figures=_figures(camp.get("figures"), swept),
                        estimator=estimator)
    names = list(values)
    seen: dict[str, int] = {}
    for combo in itertools.product(*(values[n] for n in names)):
        point = dict(zip(names, combo, strict=True))
        variant = variants[point["variant"]]
        try:
            case = Case(
                controller=variant[0], angle_deg=point["angle"], hs=point["hs"],
                seed=point["seed"], scenario=point["scenario"], tag=point["variant"],
                overrides=_case_overrides(point, variant, fixed_overrides, settings["step"],
                                          estimator),
                **{k: v for k, v in settings.items()},
            )
        except SpecError:
            raise
        except ValueError as e:
            raise SpecError(f"campaign spec: {e}") from None
        key = case_key(case)
        if key in seen:
            raise SpecError(f"campaign spec: cases {seen[key]} and {len(spec.cases)} are the "
                            f"same run ({case.describe()}); remove the duplicate axis value")
        seen[key] = len(spec.cases)
        axes = {"variant": point["variant"], "controller": controller_label(variant[0]),
                **{a: point[a] for a in columns if a not in ("variant", "controller")}}
        spec.cases.append(CampaignCase(len(spec.cases), key, axes, case))
    return spec


def load_spec(path: str | os.PathLike) -> CampaignSpec:
    """Read and parse a TOML spec file; errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise SpecError(f"campaign spec {path}: cannot read it ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"campaign spec {path}: not valid TOML ({e})") from None
    try:
        return parse_spec(data, name=path.stem, base_dir=path.parent)
    except SpecError as e:
        raise SpecError(f"{path}: {e}") from None
