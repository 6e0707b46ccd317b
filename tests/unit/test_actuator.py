"""Tests of foilsim.actuator: saturation (paper eq 17), rate limit, servo lag, state, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from foilsim.actuator import ActuatorParameters, FlapServo

DEG = math.pi / 180.0
LIM = 45.0 * DEG

finite_cmd = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)


def test_defaults_are_the_paper_limits_and_ideal():
    p = ActuatorParameters()
    assert p.limit_fore == p.limit_aft == LIM
    assert p.rate_limit == 0.0 and p.time_constant == 0.0
    assert FlapServo(p).feedthrough
    assert not FlapServo(ActuatorParameters(rate_limit=1.0)).feedthrough
    assert not FlapServo(ActuatorParameters(time_constant=0.05)).feedthrough


@given(cmd=st.tuples(st.floats(-LIM, LIM), st.floats(-LIM, LIM)))
@settings(max_examples=60, deadline=None)
def test_identity_inside_the_limits(cmd):
    servo = FlapServo()
    out = servo.step(cmd, 5e-3)
    # Exact: inside the limits the ideal servo passes the command through untouched.
    assert out.flap.tolist() == list(cmd)
    assert out.excess.tolist() == [0.0, 0.0]
    assert out.saturated == (False, False)
    ev = FlapServo().evaluate(cmd)
    assert ev.flap.tolist() == list(cmd)


@given(cmd=st.tuples(finite_cmd, finite_cmd))
@settings(max_examples=60, deadline=None)
def test_saturation_value_excess_sign_and_size(cmd):
    servo = FlapServo(ActuatorParameters(limit_fore=10 * DEG, limit_aft=5 * DEG))
    lim = np.array([10 * DEG, 5 * DEG])
    out = servo.step(cmd, 5e-3)
    c = np.array(cmd)
    expected = np.clip(c, -lim, lim)
    assert out.flap.tolist() == expected.tolist()  # eq 17 exactly
    beyond = np.abs(c) > lim
    for i in range(2):
        assert out.saturated[i] == bool(beyond[i])
        assert out.position_limited[i] == bool(beyond[i])
        if beyond[i]:
            # excess = sat(u) - u opposes the command and has size |u| - limit (rounding only).
            assert np.sign(out.excess[i]) == -np.sign(c[i])
            assert abs(out.excess[i]) == pytest.approx(abs(c[i]) - lim[i], rel=1e-12, abs=1e-15)
        else:
            assert out.excess[i] == 0.0


@given(
    cmds=st.lists(st.tuples(finite_cmd, finite_cmd), min_size=1, max_size=40),
    rate=st.sampled_from([0.0, 0.5, 2.0]),
    tau=st.sampled_from([0.0, 0.02, 0.3]),
    h=st.sampled_from([1e-3, 5e-3, 0.05]),
)
@settings(max_examples=80, deadline=None)
def test_never_beyond_limits_and_rate_bound(cmds, rate, tau, h):
    p = ActuatorParameters(
        limit_fore=20 * DEG, limit_aft=30 * DEG, rate_limit=rate, time_constant=tau
    )
    servo = FlapServo(p)
    lim = p.limits
    prev = servo.flap
    for c in cmds:
        out = servo.step(c, h)
        assert np.all(np.abs(out.flap) <= lim)  # exact: np.clip never overshoots
        if rate > 0.0:
            # tiny = a few ulps of the angle: the move is computed as prev + clip(y - prev).
            assert np.all(np.abs(out.flap - prev) <= rate * h + 1e-15)
        np.testing.assert_array_equal(out.excess, out.flap - np.array(c))
        prev = out.flap


def test_rate_limit_gives_the_exact_ramp():
    rate, h = 1.0, 5e-3
    servo = FlapServo(ActuatorParameters(rate_limit=rate))
    target = 0.1
    angles = [servo.step((target, -target), h) for _ in range(30)]
    n_ramp = round(target / (rate * h))  # 20 steps of 5 mrad
    for k, out in enumerate(angles[: n_ramp - 1], start=1):
        # Ramp k*r*h accumulated by additions: rounding of a few ulps of 0.1 rad.
        assert out.flap[0] == pytest.approx(k * rate * h, abs=1e-15)
        assert out.flap[1] == pytest.approx(-k * rate * h, abs=1e-15)
        assert out.rate_limited == (True, True) and out.saturated == (True, True)
        assert out.excess[0] == pytest.approx(k * rate * h - target, abs=1e-15)
    final = angles[-1]
    assert final.flap.tolist() == [target, -target]
    assert final.saturated == (False, False)


def test_lag_step_response_matches_closed_form():
    tau, h, c = 0.05, 1e-3, 0.2
    servo = FlapServo(ActuatorParameters(time_constant=tau))
    for k in range(1, 301):
        out = servo.step((c, -c), h)
        expected = c * (1.0 - math.exp(-k * h / tau))
        # Exact discretisation: the only error is rounding accumulated over k products.
        assert out.flap[0] == pytest.approx(expected, rel=1e-12, abs=1e-16)
        assert out.flap[1] == pytest.approx(-expected, rel=1e-12, abs=1e-16)
        assert out.saturated == (False, False)
    # The step size does not matter for an exact discretisation: 300 x 1 ms == 60 x 5 ms.
    servo5 = FlapServo(ActuatorParameters(time_constant=tau))
    for _ in range(60):
        out5 = servo5.step((c, -c), 5e-3)
    np.testing.assert_allclose(out5.flap, out.flap, rtol=1e-12)


def test_lag_into_the_stop_flags_position_limit():
    servo = FlapServo(ActuatorParameters(limit_fore=5 * DEG, limit_aft=5 * DEG, time_constant=0.1))
    outs = [servo.step((20 * DEG, 0.0), 5e-3) for _ in range(200)]
    assert max(abs(o.flap[0]) for o in outs) == 5 * DEG
    assert outs[-1].position_limited == (True, False)
    assert outs[-1].excess[0] == pytest.approx(-15 * DEG, rel=1e-12)
    # The lag state is the clipped angle: commanding back inside moves away from the stop at
    # once (no hidden wind-up in the servo).
    back = servo.step((0.0, 0.0), 5e-3)
    assert back.flap[0] < 5 * DEG and back.position_limited == (False, False)


def test_evaluate_without_feedthrough_returns_state():
    servo = FlapServo(ActuatorParameters(time_constant=0.1))
    servo.step((0.3, 0.0), 0.05)
    before = servo.get_state()
    ev = servo.evaluate((0.5, 0.1))
    assert servo.get_state() == before
    np.testing.assert_array_equal(ev.flap, servo.flap)
    np.testing.assert_array_equal(ev.excess, servo.flap - np.array([0.5, 0.1]))


def test_ideal_evaluate_equals_step():
    servo = FlapServo()
    for cmd in ((0.1, -0.2), (1.2, -3.0), (-0.9, 0.0)):
        ev = servo.evaluate(cmd)
        st_ = servo.step(cmd, 5e-3)
        np.testing.assert_array_equal(ev.flap, st_.flap)
        np.testing.assert_array_equal(ev.excess, st_.excess)
        assert ev.saturated == st_.saturated


def test_state_round_trip_is_bit_exact():
    p = ActuatorParameters(limit_fore=8 * DEG, rate_limit=0.7, time_constant=0.03)
    rng = np.random.default_rng(4)
    cmds = rng.uniform(-0.4, 0.4, size=(120, 2))
    a = FlapServo(p)
    for c in cmds[:60]:
        a.step(c, 5e-3)
    b = FlapServo(p)
    b.set_state(json.loads(json.dumps(a.get_state())))
    for c in cmds[60:]:
        oa, ob = a.step(c, 5e-3), b.step(c, 5e-3)
        assert oa.flap.tolist() == ob.flap.tolist()
        assert oa.saturated == ob.saturated
    a.reset()
    assert a.get_state() == FlapServo(p).get_state()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("index,name", [(0, "cmd_fore"), (1, "cmd_aft")])
def test_non_finite_command_names_the_flap(bad, index, name):
    cmd = [0.0, 0.0]
    cmd[index] = bad
    servo = FlapServo()
    with pytest.raises(ValueError, match=name):
        servo.step(cmd, 5e-3)
    with pytest.raises(ValueError, match=name):
        servo.evaluate(cmd)
    assert servo.flap.tolist() == [0.0, 0.0]  # state untouched


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"limit_fore": 0.0}, "limit_fore"),
        ({"limit_aft": -0.1}, "limit_aft"),
        ({"limit_fore": 2.0}, "limit_fore"),
        ({"limit_aft": math.nan}, "limit_aft"),
        ({"rate_limit": -1.0}, "rate_limit"),
        ({"rate_limit": math.inf}, "rate_limit"),
        ({"time_constant": -0.01}, "time_constant"),
        ({"time_constant": "fast"}, "time_constant"),
    ],
)
def test_bad_parameters_name_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ActuatorParameters(**kwargs)


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan])
def test_bad_step_length(h):
    with pytest.raises(ValueError, match="h = "):
        FlapServo().step((0.0, 0.0), h)


def test_bad_initial_and_shape():
    with pytest.raises(ValueError, match="flap_aft"):
        FlapServo(initial=(0.0, 1.0))
    with pytest.raises(ValueError, match="2 values"):
        FlapServo().step((0.0, 0.0, 0.0), 5e-3)


@pytest.mark.parametrize("rate_limit, time_constant", [(0.0, 0.0), (0.5, 0.0), (0.0, 0.05),
                                                       (0.5, 0.05)])
def test_step_values_and_saturated_equal_step(rate_limit, time_constant):
    """The FMU's path (step_values + saturated) gives step()'s outputs bit for bit."""
    params = ActuatorParameters(limit_fore=0.2, limit_aft=0.3, rate_limit=rate_limit,
                                time_constant=time_constant)
    a, b = FlapServo(params), FlapServo(params)
    rng = np.random.default_rng(7)
    for cmd in rng.uniform(-0.6, 0.6, size=(300, 2)):
        out = a.step(cmd, 0.005)
        f0, f1, e0, e1 = b.step_values(cmd, 0.005)
        assert (f0, f1) == tuple(out.flap.tolist()) and (e0, e1) == tuple(out.excess.tolist())
        assert b.saturated == out.saturated


@pytest.mark.parametrize("params", [ActuatorParameters(limit_fore=0.1, limit_aft=0.2),
                                    ActuatorParameters(limit_fore=0.1, rate_limit=1.0,
                                                       time_constant=0.05)])
def test_evaluate_values_are_the_evaluate_outputs(params):
    """The float form (the FMU's live outputs) gives the same numbers and flags as evaluate."""
    servo = FlapServo(params)
    for cmd in ((0.05, -0.3), (0.3, 0.1), (-0.5, 0.25)):
        servo.step(cmd, 0.005)
        out = servo.evaluate(cmd)
        expected = (*out.flap.tolist(), *out.excess.tolist(), *out.limit_excess.tolist(),
                    *out.saturated)
        assert servo.evaluate_values(cmd) == expected
