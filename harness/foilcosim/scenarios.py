"""Named scenarios: parameter overrides of the closed loop on top of the system defaults.

``paper``: the paper's literal settings (ideal flap servo, +-45 deg position limit, exact states).
No overrides: the FMUs' defaults and :data:`foilcosim.system.SYSTEM_DEFAULTS` are the paper.

``physical``: the loop a real FSHC autopilot has. A flap slew-rate limit and a first-order servo
lag; on the measured z, theta, z_dot, theta_dot the noise, resolution, update rate and latency of
real height sensors and motion reference units; a state estimator (the StateEstimator FMU, a
Kalman filter told the sensor's noise and schedule) between the sensor and the observer and
controllers; the controllers' pitch terminal zone in pitch units (``zone_rule`` 'terminal'); the
LQR baseline's design told the servo it commands (``servo_time_constant``, ``servo_rate_limit``).
Every value cites its source below and in docs/scenarios.md (which also says plainly where no
source was found and why the value was chosen). The values were fixed before any controller was
run with them and are the same for all three controllers.

``physical-unfiltered``: ``physical`` without the estimator: raw sensor samples go to the observer
and the controllers. Kept to show what the front end does; its runs are chaotic (the report's
perturbation study).

``physical-accel``: ``physical`` with a vertical accelerometer (the MRU's heave acceleration) added
to the sensor and used by the estimator.

Use: ``scenario_parameters(name)`` -> component -> {parameter: value} (SI units, rad; a choice as
its FMU Integer index), the form of ``foilcosim.system.closed_loop(parameters=...)`` (which also
takes ``scenario=name``); :func:`loop_options` applies a scenario to the in-process loop's
``LoopOptions``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from foilsim.sliding_mode import ZONE_RULES

__all__ = [
    "SCENARIOS", "Scenario", "Setting", "loop_options", "matched_estimator", "scenario_names",
    "scenario_parameters",
]

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Setting:
    """One parameter override: its value (SI, rad) and where the value comes from."""

    value: float | int
    source: str


@dataclass(frozen=True)
class Scenario:
    """A named set of overrides: component -> {parameter: Setting}."""

    name: str
    description: str
    settings: Mapping[str, Mapping[str, Setting]] = field(default_factory=dict)

    def parameters(self) -> dict[str, dict[str, object]]:
        """component -> {parameter: value} (a fresh copy)."""
        return {comp: {p: s.value for p, s in values.items()}
                for comp, values in self.settings.items()}


_HEIGHT = ("height sensor (ultrasonic/laser altimeter): docs/scenarios.md, 'Height sensor'")
_MRU = "motion reference unit: docs/scenarios.md, 'Attitude and rate sensors'"
_SERVO = "flap servo: docs/scenarios.md, 'Flap servo' (no hydrofoil source found)"
_ESTIMATOR = "docs/decisions.md, 'State estimator'"
_ZONES = ("docs/decisions.md, 'Boundary layers and terminal zones per channel' (rule fixed from "
          "the craft geometry before any run)")

SERVO = {
    "rate_limit": Setting(30.0 * DEG, f"{_SERVO}: middle of the 20-40 deg/s range"),
    "time_constant": Setting(0.05, f"{_SERVO}: about 3 Hz servo bandwidth"),
}
SENSOR = {
    "noise_z": Setting(0.01, f"{_HEIGHT}: US-015 0.3 cm + 1 %, LIDAR-Lite 2.5 cm, "
                       "Terabee repeatability 5 mm"),
    "quant_z": Setting(0.01, f"{_HEIGHT}: 1 cm resolution (Seeed ultrasonic, LIDAR-Lite)"),
    "period_z": Setting(0.05, f"{_HEIGHT}: ultrasonic cycle >= 50 ms (Seeed)"),
    "delay_z": Setting(1, f"{_HEIGHT}: a ping's range is known at the end of its cycle"),
    "noise_theta": Setting(0.05 * DEG, f"{_MRU}: Kongsberg MRU E/H roll/pitch 0.05 deg"),
    "quant_theta": Setting(0.01 * DEG, f"{_MRU}: XG6000 angle resolution 0.01 deg"),
    "period_theta": Setting(0.01, f"{_MRU}: 100 Hz output (MRU 5, XG6000)"),
    "noise_z_dot": Setting(0.01, f"{_MRU}: no source; MRU acceleration accuracy "
                           "0.01 m/s2 over about 1 s"),
    "period_z_dot": Setting(0.01, f"{_MRU}: 100 Hz output (MRU 5, XG6000)"),
    "noise_theta_dot": Setting(0.0707 * DEG, f"{_MRU}: MTi-300 gyro 0.01 deg/s/sqrt(Hz)"
                               " over a 50 Hz band"),
    "bias_theta_dot": Setting(10.0 / 3600.0 * DEG, f"{_MRU}: MTi-300 in-run bias "
                              "stability 10 deg/h"),
    "quant_theta_dot": Setting(0.01 * DEG, f"{_MRU}: XG6000 rate resolution 0.01 deg/s"),
    "period_theta_dot": Setting(0.01, f"{_MRU}: 100 Hz output (MRU 5, XG6000)"),
}
ACCELEROMETER = {
    "enable_acc_z": Setting(True, f"{_MRU}: the MRU's heave acceleration output"),
    "period_acc_z": Setting(0.01, f"{_MRU}: 100 Hz output (MRU 5, XG6000)"),
}
"""The sensor's acc_z channel on (noise and bias: the MotionSensor defaults, Kongsberg MRU)."""
_TOLD = "(the LQR design is told the servo it commands)"
CONTROLLER = {
    "zone_rule": Setting(ZONE_RULES.index("terminal"), "zone_rule = 'terminal': pitch e_c = "
                         f"terminal_eps x pitch_zone_scale; {_ZONES}"),
    "servo_time_constant": Setting(SERVO["time_constant"].value,
                                   f"= actuator.time_constant {_TOLD}"),
    "servo_rate_limit": Setting(SERVO["rate_limit"].value, f"= actuator.rate_limit {_TOLD}"),
}
"""The per-channel zone rule of the sliding-mode laws (its FMU Integer index into
``foilsim.sliding_mode.ZONE_RULES``) and the servo the LQR baseline's design is told
(``foilsim.lqr.LqrGains``); each applies to the controllers that declare it."""


def matched_estimator(sensor: Mapping[str, Setting], use_acc_z: bool = False) -> dict:
    """The StateEstimator settings told the sensor's noise and schedule: each of its channel
    parameters (noise_*, quant_*, period_*, delay_*, noise_acc_z, period_acc_z) equal to the
    sensor's value in ``sensor`` (else the MotionSensor default), the filter on."""
    from foilsim.declarations import external_names
    from foilsim.estimator import EstimatorParameters
    from foilsim.sensor import SensorParameters

    defaults = SensorParameters().flat()
    out = {"enabled": Setting(True, f"the filter on; tuning: {_ESTIMATOR}")}
    for name in external_names(EstimatorParameters):
        if name in defaults and name != "seed":
            given = sensor.get(name)
            value = given.value if given is not None else defaults[name]
            out[name] = Setting(value, f"= sensor.{name} (the estimator is told the sensor's "
                                "noise and schedule)")
    if use_acc_z:
        out["use_acc_z"] = Setting(True, "= sensor.enable_acc_z (the estimator uses the "
                                   "sensor's acc_z channel)")
    return out


def _physical(name: str, description: str, estimator: bool, accel: bool) -> Scenario:
    sensor = {**SENSOR, **(ACCELEROMETER if accel else {})}
    settings = {"actuator": SERVO, "sensor": sensor, "controller": CONTROLLER}
    if estimator:
        settings["estimator"] = matched_estimator(sensor, use_acc_z=accel)
    return Scenario(name=name, description=description, settings=settings)


_PHYSICAL_TEXT = (
    "Flap servo with a 30 deg/s rate limit and a 0.05 s lag; height sensor at 20 Hz with 1 cm "
    "noise, 1 cm resolution and one sample of latency; attitude and rates at 100 Hz with "
    "motion-reference-unit noise (docs/scenarios.md); pitch terminal zone in pitch units"
)
PHYSICAL = _physical("physical", f"{_PHYSICAL_TEXT}; a Kalman state estimator between the "
                     "sensor and the observer/controllers.", True, False)
PHYSICAL_UNFILTERED = _physical(
    "physical-unfiltered", f"{_PHYSICAL_TEXT}; NO estimator: raw samples to the observer and "
    "the controllers.", False, False)
PHYSICAL_ACCEL = _physical(
    "physical-accel", f"{_PHYSICAL_TEXT}; the estimator also uses a vertical accelerometer "
    "(MRU heave acceleration, 100 Hz).", True, True)

SCENARIOS: dict[str, Scenario] = {
    "paper": Scenario(
        name="paper",
        description="The paper's literal settings: ideal servo, +-45 deg, exact states.",
    ),
    "physical": PHYSICAL,
    "physical-unfiltered": PHYSICAL_UNFILTERED,
    "physical-accel": PHYSICAL_ACCEL,
}
"""The named scenarios, 'paper' first (the default everywhere)."""


def scenario_names() -> tuple[str, ...]:
    return tuple(SCENARIOS)


def _scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise ValueError(
            f"scenario {name!r} is unknown: choose one of {', '.join(SCENARIOS)}"
        )
    return SCENARIOS[name]


def scenario_parameters(name: str) -> dict[str, dict[str, object]]:
    """Component -> {parameter: value} overrides of scenario ``name`` (one of SCENARIOS)."""
    return _scenario(name).parameters()


_GROUPS = ("common", "tsmc", "fractional", "adaptive", "antiwindup", "fotsmc", "lqr")
"""The controller gain groups of ``LoopOptions`` (one dataclass each)."""


def _replace_external(obj, values: dict, what: str):
    """``obj`` (a declared dataclass) with the external (FMU) names in ``values`` replaced;
    the names used are removed from ``values``."""
    from foilsim.declarations import external_names, from_external, to_external

    names = set(external_names(type(obj))) & set(values)
    if not names:
        return obj
    merged = {**to_external(obj), **{n: values.pop(n) for n in names}}
    try:
        return type(obj)(**from_external(type(obj), merged))
    except ValueError as e:
        raise ValueError(f"{what}: {e}") from None


_PLANT_FIELDS = ("significant_wave_height", "encounter_angle", "seed", "n_waves", "perturbation",
                 "moment_scale", "z0", "theta0")
"""HydrofoilPlant parameters that are ``LoopOptions`` fields of the same name and unit."""


def loop_options(name: str, options=None, parameters: Mapping[str, Mapping] | None = None):
    """``LoopOptions`` of the in-process loop with scenario ``name`` applied, then
    ``parameters`` (component -> {FMU parameter: value}, e.g. a case's values and overrides).

    The plant's parameters of :data:`_PLANT_FIELDS` map to the ``LoopOptions`` fields of the
    same name, the reference's to ``LoopOptions.reference``, the actuator's to ``rate_limit`` /
    ``time_constant`` (and ``limit_fore`` / ``limit_aft`` to ``flap_limit`` when both are
    equal), the sensor's to ``LoopOptions.sensor``, the estimator's to
    ``LoopOptions.estimator`` and the controller's (FMU names) to the gain group that declares
    them; other components or parameters have no in-process counterpart and raise ValueError.
    """
    from foilsim.closed_loop import LoopOptions
    from foilsim.sensor import SensorParameters

    opt = LoopOptions() if options is None else options
    params = scenario_parameters(name)
    for comp, values in (parameters or {}).items():
        params.setdefault(comp, {}).update(values)
    changes: dict[str, object] = {}
    plant = dict(params.pop("plant", {}))
    for key in _PLANT_FIELDS:
        if key in plant:
            changes[key] = plant.pop(key)
    reference = dict(params.pop("reference", {}))
    changes["reference"] = _replace_external(opt.reference, reference, f"scenario {name!r}")
    act = dict(params.pop("actuator", {}))
    for key in ("rate_limit", "time_constant"):
        if key in act:
            changes[key] = float(act.pop(key))
    if "limit_fore" in act or "limit_aft" in act:
        fore, aft = act.pop("limit_fore", opt.flap_limit), act.pop("limit_aft", opt.flap_limit)
        if fore != aft:
            raise ValueError(f"scenario {name!r}: the in-process loop needs equal flap limits")
        changes["flap_limit"] = float(fore)
    if act:
        raise ValueError(f"scenario {name!r}: actuator parameters {sorted(act)} have no "
                         "in-process counterpart")
    sensor = params.pop("sensor", None)
    if sensor:
        changes["sensor"] = SensorParameters.from_flat({**opt.sensor.flat(), **sensor})
    estimator = dict(params.pop("estimator", {}))
    changes["estimator"] = _replace_external(opt.estimator, estimator, f"scenario {name!r}")
    controller = dict(params.pop("controller", {}))
    for group in _GROUPS:
        changes[group] = _replace_external(getattr(opt, group), controller,
                                           f"scenario {name!r}")
    for comp, left in (("plant", plant), ("reference", reference), ("estimator", estimator),
                       ("controller", controller)):
        if left:
            raise ValueError(f"scenario {name!r}: {comp} parameters {sorted(left)} have no "
                             "in-process counterpart")
    if params:
        raise ValueError(f"scenario {name!r}: components {sorted(params)} have no in-process "
                         "counterpart in LoopOptions")
    return dataclasses.replace(opt, **changes)
