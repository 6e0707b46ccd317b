"""Tests of foilsim.reference: regulation and the tanh steps of paper Sec. 4.2 cases 1-2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from foilsim.reference import HeightReference, ReferenceParameters, tanh_step

CASE1 = ReferenceParameters(mode="tanh_step")  # z_d = 0.1 tanh((t - 30)/0.1), paper case 1
CASE2 = ReferenceParameters(mode="tanh_step", z_step_time=50.0)


def test_regulation_is_all_zero():
    ref = HeightReference()
    for t in (0.0, 29.95, 30.0, 30.05, 1e6):
        for arr in ref.evaluate(t):
            assert arr.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("params,t0", [(CASE1, 30.0), (CASE2, 50.0)])
def test_values_at_the_step_centre(params, t0):
    r, rd, rdd = HeightReference(params).evaluate(t0)
    assert r.tolist() == [0.0, 0.0]
    # r_dot(t0) = A / width = 1 m/s, r_ddot(t0) = 0, exactly (sech(0) = 1, tanh(0) = 0).
    assert rd.tolist() == [1.0, 0.0]
    assert rdd.tolist() == [0.0, 0.0]


def test_limits_far_from_the_step():
    ref = HeightReference(CASE1)
    before, after = ref.evaluate(0.0), ref.evaluate(100.0)
    # 300 widths away tanh is 1 to machine precision and sech^2 ~ 4 exp(-600): below any double
    # that matters (tolerance 1e-15 m = rounding of 0.1).
    assert before[0][0] == pytest.approx(-0.1, abs=1e-15)
    assert after[0][0] == pytest.approx(0.1, abs=1e-15)
    for arr in (before[1], before[2], after[1], after[2]):
        assert np.all(np.abs(arr) < 1e-200)
    # No overflow at huge |t - t0| (cosh would overflow); derivatives underflow to 0.
    far = ref.evaluate(1e9)
    assert far[0][0] == 0.1 and far[1][0] == 0.0 and far[2][0] == 0.0


@pytest.mark.parametrize(
    "amp,t0,width,offset",
    [(0.1, 30.0, 0.1, 0.0), (-0.25, 2.0, 0.7, 0.3), (0.05, -1.0, 3.0, -0.2)],
)
def test_derivatives_match_finite_differences(amp, t0, width, offset):
    d = 1e-4 * width
    worst = 0.0
    for t in np.linspace(t0 - 4 * width, t0 + 4 * width, 81):
        r, rd, rdd = tanh_step(t, amp, t0, width, offset)
        rp, rdp, _ = tanh_step(t + d, amp, t0, width, offset)
        rm, rdm, _ = tanh_step(t - d, amp, t0, width, offset)
        # Central differences: truncation d^2/6 |r'''| ~ 1e-8 * 2|A|/width^k, rounding
        # eps |r| / d ~ 1e-12 relative: a 1e-6 relative band (to the peak of each derivative)
        # is safely above both and far below any error in the formulas.
        worst = max(worst, abs((rp - rm) / (2 * d) - rd) / (abs(amp) / width))
        worst = max(worst, abs((rdp - rdm) / (2 * d) - rdd) / (abs(amp) / width**2))
    assert worst < 1e-6


def test_theta_channel_and_offsets():
    p = ReferenceParameters(
        mode="tanh_step",
        z_amplitude=-0.1,
        z_offset=0.05,
        theta_amplitude=0.02,
        theta_step_time=5.0,
        theta_width=0.5,
        theta_offset=0.01,
    )
    ref = HeightReference(p)
    r, rd, rdd = ref.evaluate(5.0)
    assert r[1] == 0.01 and rd[1] == pytest.approx(0.04, rel=1e-15) and rdd[1] == 0.0
    r, _, _ = ref.evaluate(0.0)
    # z = offset + A tanh(-300): -0.1 m amplitude = going UP (z down) after the step.
    assert r[0] == pytest.approx(0.15, abs=1e-15)
    r, _, _ = ref.evaluate(60.0)
    assert r[0] == pytest.approx(-0.05, abs=1e-15)
    assert r[1] == pytest.approx(0.03, abs=1e-15)


def test_case1_positive_amplitude_goes_deeper():
    r_before, _, _ = HeightReference(CASE1).evaluate(29.0)
    r_after, _, _ = HeightReference(CASE1).evaluate(31.0)
    # z is DOWN: after the step the reference is 0.2 m deeper than before (tanh(10) = 1 - 4e-9).
    assert r_after[0] - r_before[0] == pytest.approx(0.2, rel=1e-7)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"mode": "ramp"}, "mode"),
        ({"z_width": 0.0}, "z_width"),
        ({"z_width": -0.1}, "z_width"),
        ({"theta_width": 0.0}, "theta_width"),
        ({"z_amplitude": math.nan}, "z_amplitude"),
        ({"z_step_time": math.inf}, "z_step_time"),
        ({"theta_offset": "x"}, "theta_offset"),
        ({"theta_amplitude": 1.0, "theta_offset": 0.6}, "theta_amplitude"),
    ],
)
def test_invalid_parameters(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ReferenceParameters(**kwargs)


@pytest.mark.parametrize("t", [math.nan, math.inf])
def test_invalid_time(t):
    with pytest.raises(ValueError, match="t = "):
        HeightReference(CASE1).evaluate(t)


def test_no_evolving_state():
    ref = HeightReference(CASE1)
    assert ref.get_state() == {}
    ref.set_state({})
    ref.reset()
    with pytest.raises(ValueError, match="empty"):
        ref.set_state({"k": 1})
