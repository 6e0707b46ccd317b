"""The observer, the three controllers, the actuator and the state estimator give the same bits
whatever numpy and OpenBLAS pick for the CPU.

Their per-step arithmetic is Python float expressions in a fixed order, numpy elementwise
operations and numpy's pairwise sum (the GL operators), none of which depends on the CPU
features numpy or OpenBLAS dispatch on. Each case below runs a chain observer -> controller ->
actuator on a fixed input sequence (a logistic map: only IEEE multiplications and subtractions,
no libm) in a fresh interpreter under the default environment and the settings of
tests/cpu_kernels.py that change numpy's and OpenBLAS's kernels, and the sha256 of every output
(float.hex) must be equal.
The C library's pow/tanh/exp are the same library in every run here; across machines they are
the one part that may differ (docs/decisions.md).
"""

from __future__ import annotations

import json

import pytest
from cpu_kernels import other_environments, run_under

SCRIPT = r'''
import hashlib, json, sys
from foilsim.actuator import ActuatorParameters, FlapServo
from foilsim.afontsmc import AntiWindupGains
from foilsim.controllers import FotsmcGains, TsmcGains, make_controller
from foilsim.observer import DisturbanceObserver, ObserverParameters

H = 5e-3
N = 300
CASES = {
    "tsmc0": dict(kind="tsmc"),
    "tsmc1": dict(kind="tsmc", tsmc=TsmcGains(variant=1)),
    "fotsmc0": dict(kind="fotsmc"),
    "fotsmc1": dict(kind="fotsmc", fotsmc=FotsmcGains(variant=1)),
    "afontsmc": dict(kind="afontsmc"),
    "afontsmc_norm": dict(kind="afontsmc", antiwindup=AntiWindupGains(normalisation=True)),
}


def inputs():
    """(x1, x2, xd, xd_dot, xd_ddot) per step from two logistic maps (IEEE * and - only)."""
    a, b = 0.3141, 0.2718
    for _ in range(N):
        a = 3.9 * a * (1.0 - a)
        b = 3.7 * b * (1.0 - b)
        yield ((0.4 * a - 0.2, 0.04 * b - 0.02), (1.0 * b - 0.5, 0.1 * a - 0.05),
               (0.01 * a, 0.0), (0.0, 0.001 * b), (0.05 * b - 0.025, 0.0))


def run(memory, fractional, case):
    obs = DisturbanceObserver(ObserverParameters(fractional=fractional, memory=memory), H)
    args = dict(case)
    ctrl = make_controller(args.pop("kind"), H, memory, **args)
    servo = FlapServo(ActuatorParameters(limit_fore=0.2, limit_aft=0.2, rate_limit=2.0,
                                         time_constant=0.02))
    flap, excess = (0.0, 0.0), (0.0, 0.0)
    out = []
    for x1, x2, xd, xd_dot, xd_ddot in inputs():
        d_hat = obs.step_values(x1, x2, flap, xd, xd_dot, xd_ddot)
        c0, c1, s0, s1, gain = ctrl.step_values(x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
        f0, f1, e0, e1 = servo.step_values((c0, c1), H)
        flap, excess = (f0, f1), (e0, e1)
        out.extend((*d_hat, c0, c1, s0, s1, gain, f0, f1, e0, e1))
    return hashlib.sha256(" ".join(v.hex() for v in out).encode()).hexdigest()


def run_estimator():
    """The state estimator (periodic steady-state gains computed at construction) on the
    physical sensor's schedule: its estimates and innovations."""
    from foilsim.estimator import EstimatorParameters, StateEstimator

    est = StateEstimator(EstimatorParameters(enabled=True), H)
    out = []
    for x1, x2, xd, _, xd_ddot in inputs():
        out.extend(est.step((*x1, *x2), xd_ddot))
    return hashlib.sha256(" ".join(float(v).hex() for v in out).encode()).hexdigest()


result = {"estimator": run_estimator()}
for memory in ("bounded", "full"):
    for fractional in (True, False):
        for name, case in CASES.items():
            result[f"{memory}/{'fndob' if fractional else 'dob'}/{name}"] = run(
                memory, fractional, case)
json.dump(result, sys.stdout)
'''


def _digests(extra: dict) -> dict:
    return json.loads(run_under(SCRIPT, extra))


@pytest.fixture(scope="module")
def reference():
    return _digests({})


@pytest.mark.parametrize("name", other_environments())
def test_same_bits_under_other_numpy_and_openblas_kernels(reference, name):
    got = _digests(other_environments()[name])
    differ = sorted(k for k in reference if got.get(k) != reference[k])
    assert not differ, f"{name}: {len(differ)} of {len(reference)} cases differ: {differ}"


def test_two_runs_give_identical_bytes(reference):
    assert len(reference) == 25
    assert _digests({}) == reference
