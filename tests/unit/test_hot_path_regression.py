"""Bit-identity of the in-process closed loop: trajectories pinned against main 0fb4e53.

The hot-path optimisation of ``foilsim`` (issue 12) must not change one bit of the results. Each
case below runs :func:`foilsim.closed_loop.run_closed_loop` for 1.5 s (300 macro steps) and
compares every recorded signal with the fingerprint stored in
``tests/data/hot_path_fingerprints.json``: the sha256 of the signal's float64 bytes
(little-endian) and a few sampled values, which make a failure readable (they show how far the
trajectory moved). The fingerprints were generated from commit 0fb4e53 (before the
optimisation) with

    PYTHONPATH=<checkout of 0fb4e53>/components .venv/bin/python \
        tests/unit/test_hot_path_regression.py --write

The cases: the three controllers and their variants (TSMC full/first order, FOTSMC fixed gain /
AFONTSMC without compensator, AFONTSMC) in the 'paper' scenario (ideal servo and sensor) and
the 'physical' one (rate-limited lagging servo, noisy sampled sensor; its values are copied from
``foilcosim.scenarios`` so that this pin does not move with them), plus a tracking step with a
full-memory DOB loop, a low flap limit (saturation: the anti-windup path) and eq 18's
normalisation term. The comparison is exact (no tolerance): the claim is bit-identity.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from foilsim.closed_loop import RESULT_KEYS, LoopOptions, run_closed_loop
from foilsim.controllers import AntiWindupGains, FotsmcGains, TsmcGains
from foilsim.reference import ReferenceParameters
from foilsim.sensor import SensorParameters

DATA = Path(__file__).resolve().parents[1] / "data" / "hot_path_fingerprints.json"
STOP = 1.5
SAMPLES = (1, 10, 100, 300)
DEG = math.pi / 180.0

# 'physical' scenario of foilcosim.scenarios at 0fb4e53 (copied: the pin must not move with it)
_PHYSICAL_SENSOR = {
    "noise_z": 0.01, "quant_z": 0.01, "period_z": 0.05, "delay_z": 1,
    "noise_theta": 0.05 * DEG, "quant_theta": 0.01 * DEG, "period_theta": 0.01,
    "noise_z_dot": 0.01, "period_z_dot": 0.01,
    "noise_theta_dot": 0.0707 * DEG, "bias_theta_dot": 10.0 / 3600.0 * DEG,
    "quant_theta_dot": 0.01 * DEG, "period_theta_dot": 0.01,
}


def _physical(opt: LoopOptions) -> LoopOptions:
    sensor = SensorParameters.from_flat({**opt.sensor.flat(), **_PHYSICAL_SENSOR})
    return replace(opt, rate_limit=30.0 * DEG, time_constant=0.05, sensor=sensor)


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


def fingerprint(result: dict) -> dict:
    """key -> {"sha256": hex digest of the float64 LE bytes, "samples": [values at SAMPLES]}."""
    out = {}
    for key in RESULT_KEYS:
        a = np.ascontiguousarray(result[key], dtype="<f8")
        out[key] = {
            "sha256": hashlib.sha256(a.tobytes()).hexdigest(),
            "samples": [float(a[i]) for i in SAMPLES],
        }
    return out


def _stored() -> dict:
    return json.loads(DATA.read_text())


@pytest.mark.parametrize("name", sorted(cases()))
def test_trajectory_is_bit_identical_to_0fb4e53(name):
    expected = _stored()["cases"][name]
    got = fingerprint(run_closed_loop(cases()[name]))
    bad = [k for k in RESULT_KEYS if got[k]["sha256"] != expected[k]["sha256"]]
    if bad:
        k = bad[0]
        diff = max(abs(a - b) for a, b in zip(got[k]["samples"], expected[k]["samples"],
                                              strict=True))
        pytest.fail(
            f"{name}: {len(bad)} signal(s) differ from 0fb4e53 ({bad}); first: {k}, max "
            f"|diff| at the sampled steps {SAMPLES} = {diff!r}, got {got[k]['samples']}, "
            f"expected {expected[k]['samples']}"
        )


def test_fingerprints_cover_every_case_and_signal():
    stored = _stored()
    assert set(stored["cases"]) == set(cases())
    for fp in stored["cases"].values():
        assert set(fp) == set(RESULT_KEYS)


def test_fingerprint_detects_a_one_ulp_change():
    res = run_closed_loop(cases()["paper/afontsmc"])
    fp = fingerprint(res)
    res["z"][150] = np.nextafter(res["z"][150], np.inf)
    assert fingerprint(res)["z"]["sha256"] != fp["z"]["sha256"]


def _write() -> None:
    import foilsim

    data = {
        "generated_from": "0fb4e53 (main before the hot-path work, issue 12)",
        "source": str(Path(foilsim.__file__).resolve().parent),
        "stop_time": STOP,
        "samples": list(SAMPLES),
        "cases": {name: fingerprint(run_closed_loop(opt)) for name, opt in cases().items()},
    }
    DATA.parent.mkdir(exist_ok=True)
    cases_json = ",\n".join(f"  {json.dumps(name)}: {json.dumps(fp, sort_keys=True)}"
                             for name, fp in sorted(data.pop("cases").items()))
    head = json.dumps(data, sort_keys=True)[:-1]  # one line per case, for readable diffs
    DATA.write_text(f'{head}, "cases": {{\n{cases_json}\n}}}}\n')
    print(f"wrote {DATA} ({len(cases())} cases) from {data['source']}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        _write()
    else:
        raise SystemExit("usage: PYTHONPATH=<tree>/components python " + __file__ + " --write")
