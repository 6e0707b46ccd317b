"""Regression of the in-process closed loop: trajectories pinned on this code, with tolerances.

Each case runs :func:`foilsim.closed_loop.run_closed_loop` for 1.5 s (300 macro steps) and
compares every recorded signal, sampled every :data:`STRIDE` steps, with the values stored in
``tests/data/closed_loop_regression.json``. The cases: the three controllers and their variants
in the 'paper' scenario (ideal servo and sensor), the unfiltered physical loop (rate-limited
lagging servo, noisy sampled sensor) and the filtered one (plus the state estimator and the
per-channel terminal zone; with an accelerometer for AFONTSMC); their values are written here
so that the pin does not move with ``foilcosim.scenarios``; a tracking step with a full-memory
DOB loop, a low flap limit (saturation: the anti-windup path) and eq 18's normalisation term.

Tolerance: |got - stored| <= RTOL * max|stored signal|, RTOL = 1e-9. The arithmetic is IEEE in our
order on every machine (docs/decisions.md, "Reproducibility"); only the C library's
transcendental functions (sin, cos, pow, exp, tanh) may round differently, by about one ulp.
A perturbation of that size (z0 moved by 1e-15 m) moves these 1.5 s trajectories by at most
4e-12 of their peak (measured on every case), so 1e-9 leaves a margin of 250 over rounding, while
a change of the physics as small as 1e-6 of the coefficients fails
(:func:`test_the_tolerance_sees_a_change_of_physics`).

The metric pins (:func:`test_metrics_of_long_runs`) hold 20 s runs of the 'paper' scenario at the
level of the metrics (relative :data:`METRIC_RTOL`). Rewrite the data after an intended change of
the results with ``.venv/bin/python tests/unit/test_closed_loop_regression.py --write`` and say
why in the commit.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from foilsim.closed_loop import RESULT_KEYS, LoopOptions, metrics, run_closed_loop
from foilsim.controllers import AntiWindupGains, FotsmcGains, TsmcGains
from foilsim.estimator import EstimatorParameters
from foilsim.reference import ReferenceParameters
from foilsim.sensor import SensorParameters

DATA = Path(__file__).resolve().parents[1] / "data" / "closed_loop_regression.json"
STOP = 1.5
STRIDE = 20
RTOL = 1e-9
LONG_STOP = 20.0
METRIC_WINDOW = 10.0
METRIC_RTOL = 1e-6
DEG = math.pi / 180.0

PHYSICAL_SENSOR = {
    "noise_z": 0.01, "quant_z": 0.01, "period_z": 0.05, "delay_z": 1,
    "noise_theta": 0.05 * DEG, "quant_theta": 0.01 * DEG, "period_theta": 0.01,
    "noise_z_dot": 0.01, "period_z_dot": 0.01,
    "noise_theta_dot": 0.0707 * DEG, "bias_theta_dot": 10.0 / 3600.0 * DEG,
    "quant_theta_dot": 0.01 * DEG, "period_theta_dot": 0.01,
}
"""The 'physical' sensor of docs/scenarios.md, fixed here for the pin."""


def _physical(opt: LoopOptions) -> LoopOptions:
    sensor = SensorParameters.from_flat({**opt.sensor.flat(), **PHYSICAL_SENSOR})
    return replace(opt, rate_limit=30.0 * DEG, time_constant=0.05, sensor=sensor)


def _filtered(opt: LoopOptions, accel: bool = False) -> LoopOptions:
    """The physical loop with the estimator (its defaults are the physical sensor's noise and
    schedule) and the terminal zone rule; ``accel``: the acc_z channel at 100 Hz too."""
    opt = _physical(opt)
    if accel:
        opt = replace(opt, sensor=SensorParameters.from_flat(
            {**opt.sensor.flat(), "enable_acc_z": True, "period_acc_z": 0.01}))
    common = replace(opt.common, zone_rule="terminal")
    return replace(opt, common=common, estimator=EstimatorParameters(
        enabled=True, use_acc_z=accel, noise_acc_z=opt.sensor.acc_z_noise_std))


def cases() -> dict[str, LoopOptions]:
    """name -> LoopOptions of every pinned run."""
    base = LoopOptions(stop_time=STOP)
    controllers = {
        "tsmc_full": replace(base, controller="tsmc", tsmc=TsmcGains(variant=0)),
        "tsmc_first": replace(base, controller="tsmc", tsmc=TsmcGains(variant=1)),
        "fotsmc_fixed": replace(base, controller="fotsmc", fotsmc=FotsmcGains(variant=0)),
        "fotsmc_nocomp": replace(base, controller="fotsmc", fotsmc=FotsmcGains(variant=1)),
        "afontsmc": replace(base, controller="afontsmc"),
    }
    out = {}
    for name, opt in controllers.items():
        out[f"paper/{name}"] = opt
        out[f"physical/{name}"] = _physical(opt)
        out[f"filtered/{name}"] = _filtered(opt)
    out["filtered_accel/afontsmc"] = _filtered(controllers["afontsmc"], accel=True)
    step = ReferenceParameters(mode="tanh_step", z_step_time=0.5, theta_amplitude=0.01,
                               theta_step_time=0.7)
    for kind in ("tsmc", "fotsmc", "afontsmc"):
        out[f"step_full_dob/{kind}"] = replace(base, controller=kind, reference=step,
                                               memory="full", observer_fractional=False)
    low = replace(base, flap_limit=2.0 * DEG, z0=0.1, theta0=0.01)
    out["saturated/afontsmc"] = replace(low, controller="afontsmc")
    out["saturated/afontsmc_hold"] = replace(
        low, controller="afontsmc", antiwindup=AntiWindupGains(unsaturated="hold"))
    out["saturated/afontsmc_norm"] = replace(
        low, controller="afontsmc", antiwindup=AntiWindupGains(normalisation=True))
    out["saturated/fotsmc_fixed"] = replace(low, controller="fotsmc")
    out["saturated/tsmc_full"] = replace(low, controller="tsmc")
    return out


def long_cases() -> dict[str, LoopOptions]:
    """name -> LoopOptions of the metric pins (the 'paper' scenario, 20 s)."""
    base = LoopOptions(stop_time=LONG_STOP)
    return {kind: replace(base, controller=kind) for kind in ("tsmc", "fotsmc", "afontsmc")}


def sampled(result: dict) -> dict[str, list[float]]:
    """key -> the signal at steps 0, STRIDE, 2 STRIDE, ... (Python floats)."""
    return {k: np.asarray(result[k], dtype=float)[::STRIDE].tolist() for k in RESULT_KEYS}


def long_metrics(result: dict) -> dict[str, float]:
    """The finite metrics of a long run over t >= LONG_STOP - METRIC_WINDOW."""
    values = metrics(result, t_start=LONG_STOP - METRIC_WINDOW)
    return {k: float(v) for k, v in values.items()
            if isinstance(v, (int, float)) and math.isfinite(v)}


def _stored() -> dict:
    return json.loads(DATA.read_text())


def worst_difference(got: dict, expected: dict) -> tuple[float, str]:
    """(largest |got - expected| / (RTOL * peak |expected|), its key): <= 1 passes."""
    worst = (0.0, "")
    for key, ref in expected.items():
        ref_a, got_a = np.asarray(ref), np.asarray(got[key])
        if ref_a.shape != got_a.shape:
            return math.inf, key
        allowed = RTOL * max(float(np.max(np.abs(ref_a))), 1e-300)
        err = float(np.max(np.abs(got_a - ref_a))) / allowed
        if not err <= worst[0]:  # NaN counts as the worst
            worst = (err if err == err else math.inf, key)
    return worst


@pytest.mark.parametrize("name", sorted(cases()))
def test_trajectory_matches_the_pin(name):
    got = sampled(run_closed_loop(cases()[name]))
    ratio, key = worst_difference(got, _stored()["cases"][name])
    assert ratio <= 1.0, (
        f"{name}: {key} differs from the pin by {ratio:.3g} x the tolerance "
        f"(RTOL {RTOL:g} of its peak); if the change is intended, rewrite the data (module "
        f"docstring)")


@pytest.mark.parametrize("name", sorted(long_cases()))
def test_metrics_of_long_runs(name):
    got = long_metrics(run_closed_loop(long_cases()[name]))
    expected = _stored()["long"][name]
    assert set(got) == set(expected)
    for key, ref in expected.items():
        assert got[key] == pytest.approx(ref, rel=METRIC_RTOL, abs=1e-12), key


def test_the_pin_covers_every_case_and_signal():
    stored = _stored()
    assert set(stored["cases"]) == set(cases())
    assert set(stored["long"]) == set(long_cases())
    for values in stored["cases"].values():
        assert set(values) == set(RESULT_KEYS)


def test_the_tolerance_sees_a_change_of_physics():
    """Moving the coefficient perturbation from 10 % to 10.00001 % (each true coefficient
    changes by at most 1e-6 of itself) exceeds the tolerance: the pin tells a change of physics
    from a change of rounding."""
    name = "paper/afontsmc"
    opt = cases()[name]
    changed = replace(opt, perturbation=opt.perturbation * (1.0 + 1e-5))
    ratio, _ = worst_difference(sampled(run_closed_loop(changed)), _stored()["cases"][name])
    assert ratio > 10.0


def test_two_runs_give_identical_bytes():
    opt = cases()["physical/afontsmc"]
    a, b = run_closed_loop(opt), run_closed_loop(opt)
    for key in RESULT_KEYS:
        assert np.asarray(a[key]).tobytes() == np.asarray(b[key]).tobytes(), key


def _write() -> None:
    data = {
        "stop_time": STOP, "stride": STRIDE, "long_stop": LONG_STOP,
        "metric_window": METRIC_WINDOW,
        "long": {name: long_metrics(run_closed_loop(opt)) for name, opt in long_cases().items()},
    }
    rows = ",\n".join(f"  {json.dumps(name)}: {json.dumps(sampled(run_closed_loop(opt)))}"
                      for name, opt in sorted(cases().items()))
    head = json.dumps(data, sort_keys=True)[:-1]  # one line per case, for readable diffs
    DATA.write_text(f'{head}, "cases": {{\n{rows}\n}}}}\n')
    print(f"wrote {DATA} ({len(cases())} trajectories, {len(long_cases())} metric pins)")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit(f"usage: .venv/bin/python {__file__} --write")
    _write()
