"""Tests of foilsim.fractional: closed forms, bounded vs full memory, identities, state, errors.

References: docs/model.md section 5 (closed forms and the discrete identity).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import binom, erfcx, gamma

from foilsim.fractional import (
    WINDOW,
    GrunwaldLetnikov,
    gl_reference,
    gl_weights,
    soe_tail,
)

ROOT = Path(__file__).resolve().parents[2]
ORDERS = (-0.9, -0.4, 0.5, 0.9)
MEMORIES = ("bounded", "full")


def run(op, x):
    """Step op through the samples x (rows = samples); return the outputs as an array."""
    return np.array([op.step(v) for v in x])


def direct_gl(x, order, h, caputo=True):
    """The GL definition written out: y_n = h^-g sum_{j<=n} w_j xs_{n-j} (O(n^2))."""
    x = np.asarray(x, dtype=float)
    xs = x - x[0] if (order > 0 and caputo) else x
    w = gl_weights(order, len(x))
    return np.array([w[: n + 1] @ xs[n::-1] for n in range(len(x))]) * h ** (-order)


# ------------------------------------------------------------------ weights and reference
def test_weights_are_signed_binomials():
    # w_j = (-1)^j binom(g, j); the recurrence has a few ulp of rounding per step
    j = np.arange(60)
    for g in (-0.9, -0.4, 0.5, 0.9, -1.5):
        assert np.allclose(gl_weights(g, 60), (-1.0) ** j * binom(g, j), rtol=1e-13, atol=0)


@pytest.mark.parametrize("caputo", [True, False])
@pytest.mark.parametrize("order", ORDERS)
def test_gl_reference_matches_direct_sum(order, caputo):
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal((400, 2)), axis=0) + 3.0
    ref = gl_reference(x, order, 0.01, caputo=caputo)
    for c in range(2):
        want = direct_gl(x[:, c], order, 0.01, caputo=caputo)
        # FFT rounding: a few eps relative to the largest output
        assert np.max(np.abs(ref[:, c] - want)) <= 1e-12 * np.max(np.abs(want))
    assert gl_reference(x[:, 0], order, 0.01, caputo=caputo).shape == (400,)


def test_soe_tail_weights_match_exact_weights():
    # long-double recurrence is the truth; design target 1e-10 relative on every lag <= 1e6
    lags = np.unique(np.geomspace(WINDOW + 1, 1e6, 400).astype(np.int64))
    for beta in (-0.999, -0.9, -0.5, -0.1, -0.001):
        d, coef = soe_tail(beta, WINDOW)
        f = np.empty(lags[-1] + 1, dtype=np.longdouble)
        f[0] = 1.0
        f[1:] = 1 - (np.longdouble(beta) + 1) / np.arange(1, lags[-1] + 1, dtype=np.longdouble)
        exact = np.cumprod(f)[lags].astype(float)
        approx = np.exp(np.outer(lags - WINDOW - 1, np.log1p(-d))) @ coef
        assert np.max(np.abs(approx / exact - 1)) < 1e-10
    assert coef.size * 8 + (WINDOW + 1) * 8 <= 1100  # about 1 KB of state per channel


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("memory", MEMORIES)
@pytest.mark.parametrize(
    ("a", "k"), [(0.5, 1), (0.5, 2), (0.9, 1), (0.3, 2), (-0.4, 1), (-0.5, 2), (-0.9, 1)]
)
def test_power_law_closed_form(a, k, memory):
    # D^a t^k = Gamma(k+1)/Gamma(k+1-a) t^(k-a); a < 0 is the integral I^-a
    h, t_end = 1e-3, 1.0
    n = round(t_end / h)
    op = GrunwaldLetnikov(a, h, memory=memory)
    y = run(op, [(i * h) ** k for i in range(n + 1)])
    exact = gamma(k + 1) / gamma(k + 1 - a) * t_end ** (k - a)
    # GL is first order: leading relative error |a (k - a)| h / (2 t) <= 0.75 h here
    assert abs(y[-1] / exact - 1) <= h


@pytest.mark.parametrize("b", [0.1, 0.4, 0.9])
def test_integral_of_constant(b):
    # I^b c = c t^b / Gamma(1 + b); discrete sum = c h^b Gamma(n+1+b)/(Gamma(1+b) Gamma(n+1))
    h, c, n = 1e-3, 2.5, 2000
    y = run(GrunwaldLetnikov(-b, h), [c] * (n + 1))
    t = np.arange(n + 1) * h
    discrete = c * h**b * np.exp(
        np.array([math.lgamma(m + 1 + b) - math.lgamma(1 + b) - math.lgamma(m + 1)
                  for m in range(n + 1)])
    )
    # the discrete closed form is exact up to rounding of the long sums and lgamma
    assert np.allclose(y, discrete, rtol=1e-11, atol=0)
    # continuous limit: first order, relative error b (1 + b) h / (2 t) <= h / t
    assert abs(y[-1] / (c * t[-1] ** b / gamma(1 + b)) - 1) <= h / t[-1]


@pytest.mark.parametrize("memory", MEMORIES)
def test_caputo_and_riemann_liouville_of_constant(memory):
    h, c, n = 1e-3, 1.7, 1000
    cap = run(GrunwaldLetnikov(0.6, h, memory=memory), [c] * (n + 1))
    assert np.all(cap == 0.0)  # Caputo derivative of a constant, exactly (x - x0 == 0)
    rl = run(GrunwaldLetnikov(0.6, h, memory=memory, caputo=False), [c] * (n + 1))
    # RL: D^a c = c t^-a / Gamma(1 - a); first order, rel. error a (1 - a) h / (2 t) <= h
    assert abs(rl[-1] / (c * (n * h) ** -0.6 / gamma(0.4)) - 1) <= h


def mittag_leffler_gl(a, h, t_end=2.0):
    """Solve Caputo D^a y = -y, y(0) = 1 by the implicit GL scheme built on the operator.

    y_n solves h^-a (y_n - y_0) + H_n = -y_n with H_n the history part, H_n = peek(y_0).
    """
    n = round(t_end / h)
    op = GrunwaldLetnikov(a, h)
    y = np.empty(n + 1)
    y[0] = 1.0
    op.step(y[0])
    for i in range(1, n + 1):
        hist = op.peek(y[0])
        y[i] = (h**-a * y[0] - hist) / (h**-a + 1.0)
        assert abs(op.step(y[i]) + y[i]) < 1e-9  # the operator reproduces the equation
    t = np.arange(n + 1) * h
    if a == 0.5:
        exact = erfcx(np.sqrt(t))  # E_1/2(-sqrt t) = exp(t) erfc(sqrt t)
    else:
        z = -(t**a)
        exact = sum(z**k / gamma(a * k + 1) for k in range(120))  # |z| <= 1.75: converged
    return t, y - exact


@pytest.mark.parametrize("a", [0.5, 0.8])
def test_mittag_leffler_relaxation(a):
    # y = E_a(-t^a). The start is singular (y ~ 1 - t^a / Gamma(1 + a)): the error is O(h^a) at
    # the first samples and O(h) at fixed t > 0 (measured at h = 1e-3: 3.9e-4 (a = .5) and
    # 2.0e-4 (a = .8) for t >= 0.1, 4.1e-3 and 3.0e-4 overall).
    t, err = mittag_leffler_gl(a, 1e-3)
    assert np.max(np.abs(err[t >= 0.1])) <= 1e-3
    assert np.max(np.abs(err)) <= 1e-2
    t2, err2 = mittag_leffler_gl(a, 2e-3)
    # first order at fixed t: the error halves with h (measured ratio 2.00)
    assert err2[500] / err[1000] == pytest.approx(2.0, abs=0.05)


@pytest.mark.parametrize(("a", "k"), [(0.5, 2), (0.9, 1), (-0.4, 1), (-0.9, 2)])
def test_first_order_convergence(a, k):
    errors = []
    for h in (1 / 100, 1 / 200, 1 / 400, 1 / 800):
        n = round(1 / h)
        y = run(GrunwaldLetnikov(a, h), [(i * h) ** k for i in range(n + 1)])
        errors.append(abs(y[-1] - gamma(k + 1) / gamma(k + 1 - a)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # first order: error ratio 2 as h halves (O(h^2) terms shift it by < 2 % here)
    assert np.all(np.abs(ratios - 2.0) < 0.05), ratios


# ------------------------------------------------------------------ bounded vs full
@pytest.mark.parametrize("order", ORDERS)
def test_bounded_matches_full_long_run(order):
    # channel 0: smooth sin(t) + t; channel 1: random walk; n = 2e5, h = 1 ms (t = 200 s)
    h, n = 1e-3, 200_000
    t = np.arange(n) * h
    x = np.column_stack([np.sin(t) + t, np.cumsum(np.random.default_rng(7).standard_normal(n))])
    op = GrunwaldLetnikov(order, h, channels=2)
    y = run(op, x)
    ref = gl_reference(x, order, h)
    err = np.max(np.abs(y - ref), axis=0) / np.max(np.abs(ref), axis=0)
    # the bounded memory's stated accuracy is 1e-8; the SOE tail weights are exact to 1e-10
    # (measured ~1e-12 here)
    assert np.all(err <= 1e-9), err


@pytest.mark.parametrize("caputo", [True, False])
@pytest.mark.parametrize("order", [-0.9, -0.4, -0.05, 0.05, 0.5, 0.9, 0.99])
def test_bounded_matches_full_stepping(order, caputo):
    h, n = 0.01, 600
    x = np.cumsum(np.random.default_rng(3).standard_normal(n)) + 1.0
    yb = run(GrunwaldLetnikov(order, h, caputo=caputo), x)
    yf = run(GrunwaldLetnikov(order, h, memory="full", caputo=caputo), x)
    scale = np.max(np.abs(yf))
    # inside the exact window only rounding differs (coefficients pre-scaled by h^-g)
    assert np.max(np.abs(yb[: WINDOW] - yf[: WINDOW])) <= 1e-14 * scale
    assert np.max(np.abs(yb - yf)) <= 1e-10 * scale  # SOE tail exact to 1e-10
    # full memory is the GL definition itself
    assert np.max(np.abs(yf - direct_gl(x, order, h, caputo))) <= 1e-13 * scale


@settings(max_examples=30, deadline=None)
@given(
    order=st.floats(-0.98, 0.98).filter(lambda g: abs(g) > 1e-3),
    seed=st.integers(0, 2**32 - 1),
    h=st.sampled_from([1e-3, 5e-3, 0.1]),
)
def test_property_bounded_equals_full(order, seed, h):
    x = np.random.default_rng(seed).standard_normal(120).cumsum()
    yb = run(GrunwaldLetnikov(order, h), x)
    yf = gl_reference(x, order, h)
    # SOE tail exact to 1e-10 relative per weight for every order in (-1, 1)
    assert np.max(np.abs(yb - yf)) <= 1e-10 * np.max(np.abs(yf))


@pytest.mark.parametrize("memory", MEMORIES)
def test_channels_are_independent(memory):
    rng = np.random.default_rng(5)
    x = rng.standard_normal((300, 3)).cumsum(axis=0)
    y = run(GrunwaldLetnikov(0.7, 0.01, channels=3, memory=memory), x)
    for c in range(3):
        yc = run(GrunwaldLetnikov(0.7, 0.01, memory=memory), x[:, c])
        # every channel is summed on its own in the same order: the same bits
        assert np.array_equal(y[:, c], yc)


# ------------------------------------------------------------------ the summation order
def _pairwise(t):
    """The order of foilsim.fractional's module docstring, transcribed (numpy's pairwise sum)."""
    n = len(t)
    if n < 8:
        r = -0.0
        for v in t:
            r += v
        return r
    if n <= 128:
        r = list(t[:8])
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += t[i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for v in t[i:]:
            res += v
        return res
    m = n // 2
    m -= m % 8
    return _pairwise(t[:m]) + _pairwise(t[m:])


@pytest.mark.parametrize("channels", [1, 2, 3])
def test_weighted_sum_is_the_documented_order(channels):
    # bit for bit: the order is part of the specification (same bits on every machine)
    from foilsim.fractional import _weighted_sum

    rng = np.random.default_rng(channels)
    for n in (1, 5, 8, 9, 20, 128, 134, 135, 300, 1000, 4097):
        values = rng.normal(size=(n, channels)) * 10.0 ** rng.uniform(-8, 8, size=(n, channels))
        w = rng.normal(size=n)
        y = _weighted_sum(w, values.T, np.zeros((channels, n + 3)))
        for c in range(channels):
            prod = [a * b for a, b in zip(values[:, c].tolist(), w.tolist(), strict=True)]
            assert float(y[c]) == _pairwise(prod), (n, c)


@pytest.mark.parametrize("memory", MEMORIES)
@pytest.mark.parametrize("order", ORDERS)
def test_step2_is_step(order, memory):
    # step2 is the same step on two floats (a thin entry): identical bits and state
    rng = np.random.default_rng(8)
    x = rng.standard_normal((200, 2)).cumsum(axis=0)
    a = GrunwaldLetnikov(order, 0.005, channels=2, memory=memory)
    b = GrunwaldLetnikov(order, 0.005, channels=2, memory=memory)
    for v in x.tolist():
        assert a.step2(*v) == tuple(b.step(v).tolist())
    assert a.get_state() == b.get_state()


# ------------------------------------------------------------------ discrete identity
@pytest.mark.parametrize("memory", MEMORIES)
@pytest.mark.parametrize("g", [0.3, 0.5, 0.9])
def test_discrete_identity(g, memory):
    # (1 - z)^g (1 - z)^-g = 1: GL^g(GL^-g x) = x and GL^-g(GL^g x) = x (RL derivative)
    h, n = 1e-3, 4000
    x = np.random.default_rng(11).standard_normal(n).cumsum()
    integ = GrunwaldLetnikov(-g, h, memory=memory)
    deriv = GrunwaldLetnikov(g, h, memory=memory, caputo=False)
    back = run(deriv, run(integ, x))
    # full: rounding of n-term sums; bounded: plus the 1e-10 SOE weight error
    tol = 1e-12 if memory == "full" else 1e-10
    assert np.max(np.abs(back - x)) <= tol * np.max(np.abs(x))
    integ2 = GrunwaldLetnikov(-g, h, memory=memory)
    deriv2 = GrunwaldLetnikov(g, h, memory=memory, caputo=False)
    back2 = run(integ2, run(deriv2, x))
    assert np.max(np.abs(back2 - x)) <= tol * np.max(np.abs(x))


def test_caputo_first_output_is_zero():
    for memory in MEMORIES:
        op = GrunwaldLetnikov(0.5, 1e-3, channels=2, memory=memory)
        assert np.all(op.step([3.0, -4.0]) == 0.0)
        assert GrunwaldLetnikov(0.5, 1e-3, memory=memory).step(7.0) == 0.0


# ------------------------------------------------------------------ state
@pytest.mark.parametrize("caputo", [True, False])
@pytest.mark.parametrize("channels", [1, 2])
@pytest.mark.parametrize("order", [-0.6, 0.4])
@pytest.mark.parametrize("memory", MEMORIES)
def test_state_round_trip_is_bit_exact(memory, order, channels, caputo):
    rng = np.random.default_rng(2)
    x = rng.standard_normal((900, channels)).cumsum(axis=0)
    if channels == 1:
        x = x[:, 0]
    a = GrunwaldLetnikov(order, 0.002, channels=channels, memory=memory, caputo=caputo)
    run(a, x[:500])
    state = a.get_state()
    text = json.dumps(state)
    ya = run(a, x[500:])
    b = GrunwaldLetnikov(order, 0.002, channels=channels, memory=memory, caputo=caputo)
    b.set_state(json.loads(text))
    assert b.n == 500
    assert json.dumps(b.get_state()) == text
    yb = run(b, x[500:])
    assert np.array_equal(ya, yb)  # bit-identical continuation
    assert json.dumps(a.get_state()) == json.dumps(b.get_state())
    a.set_state(state)  # restoring onto itself, then continuing, gives the same outputs again
    assert np.array_equal(run(a, x[500:]), ya)
    a.reset()
    fresh = GrunwaldLetnikov(order, 0.002, channels=channels, memory=memory, caputo=caputo)
    assert json.dumps(a.get_state()) == json.dumps(fresh.get_state())
    assert np.array_equal(run(a, x[:50]), run(fresh, x[:50]))


def test_state_is_plain_json_and_bounded_size_is_fixed():
    op = GrunwaldLetnikov(-0.5, 1e-3)
    x = np.sin(np.arange(100_000) * 1e-3)
    run(op, x[:1000])
    nbytes_1e3, json_1e3 = op.state_nbytes, len(json.dumps(op.get_state()))
    run(op, x[1000:])
    assert op.n == 100_000
    assert op.state_nbytes == nbytes_1e3  # same bytes at n = 1e3 and 1e5
    assert nbytes_1e3 <= 1200  # about 1 KB per channel
    assert len(json.dumps(op.get_state())) < 2 * json_1e3  # JSON size bounded too (repr digits)
    state = op.get_state()
    assert {"format", "version", "memory", "order", "step", "channels", "n", "x0",
            "window", "modes"} <= set(state)
    full = GrunwaldLetnikov(-0.5, 1e-3, memory="full")
    run(full, x[:1000])
    assert full.state_nbytes == 8 + 8 + 1000 * 8  # count, x0, history grows


def test_peek_does_not_advance():
    for memory in MEMORIES:
        op = GrunwaldLetnikov(0.7, 0.01, memory=memory)
        run(op, np.arange(40.0) ** 1.5)
        before = json.dumps(op.get_state())
        p = op.peek(3.0)
        assert json.dumps(op.get_state()) == before
        assert op.step(3.0) == p


def test_return_types():
    op = GrunwaldLetnikov(0.5, 0.01)
    assert type(op.step(1.0)) is float
    assert type(op.step(np.float64(2.0))) is float
    y = op.step(np.array([3.0]))
    assert isinstance(y, np.ndarray) and y.shape == (1,)
    y2 = GrunwaldLetnikov(0.5, 0.01, channels=2).step([1.0, 2.0])
    assert isinstance(y2, np.ndarray) and y2.shape == (2,)
    full = GrunwaldLetnikov(-0.5, 0.01, memory="full")
    assert type(full.step(1.0)) is float


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"order": 1.0}, r"order .*\(-1, 1\), got 1\.0"),
        ({"order": -1.0}, r"order .*\(-1, 1\), got -1\.0"),
        ({"order": 1.5}, r"order .*got 1\.5"),
        ({"order": float("nan")}, r"order must be finite.*nan"),
        ({"order": float("inf")}, r"order must be finite.*inf"),
        ({"order": 0.0}, r"order = 0 is the identity"),
        ({"order": "0.5"}, r"order must be a real number"),
        ({"order": True}, r"order must be a real number"),
        ({"step": 0.0}, r"step must be finite and > 0.*got 0\.0"),
        ({"step": -1e-3}, r"step .*> 0.*-0\.001"),
        ({"step": float("nan")}, r"step .*nan"),
        ({"step": float("inf")}, r"step .*inf"),
        ({"channels": 0}, r"channels must be a positive int.*got 0"),
        ({"channels": -2}, r"channels .*-2"),
        ({"channels": 1.5}, r"channels .*1\.5"),
        ({"channels": True}, r"channels .*True"),
        ({"memory": "short"}, r"memory must be one of \('bounded', 'full'\), got 'short'"),
        ({"caputo": "yes"}, r"caputo must be a bool"),
    ],
)
def test_constructor_errors(kwargs, match):
    args = {"order": 0.5, "step": 1e-3} | kwargs
    with pytest.raises(ValueError, match=match):
        GrunwaldLetnikov(**args)


@pytest.mark.parametrize("memory", MEMORIES)
def test_input_errors(memory):
    two = GrunwaldLetnikov(0.5, 1e-3, channels=2, memory=memory)
    with pytest.raises(ValueError, match=r"2 channel value\(s\).*got shape \(\)"):
        two.step(1.0)
    with pytest.raises(ValueError, match=r"got shape \(3,\)"):
        two.step([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"x\[1\] = nan is not finite \(channel 1\)"):
        two.step([0.0, float("nan")])
    with pytest.raises(ValueError, match=r"x\[0\] = inf"):
        two.step([float("inf"), 0.0])
    one = GrunwaldLetnikov(0.5, 1e-3, memory=memory)
    with pytest.raises(ValueError, match=r"got shape \(2,\)"):
        one.step([1.0, 2.0])
    with pytest.raises(ValueError, match=r"x\[0\] = -inf is not finite"):
        one.step(float("-inf"))
    with pytest.raises(ValueError, match=r"x\[0\] = nan"):
        one.peek(float("nan"))
    with pytest.raises(ValueError, match=r"x must be numeric"):
        one.step("a")
    assert one.n == 0 and two.n == 0  # rejected samples are not consumed


def test_set_state_errors():
    op = GrunwaldLetnikov(0.5, 1e-3, channels=2)
    run(op, np.ones((40, 2)))
    good = op.get_state()

    def bad(**change):
        return good | change

    cases = [
        (bad(version=2), r"state\['version'\] = 2 does not match"),
        (bad(format="other"), r"state\['format'\]"),
        (bad(memory="full"), r"state\['memory'\] = 'full'"),
        (bad(order=0.6), r"state\['order'\] = 0\.6"),
        (bad(step=2e-3), r"state\['step'\]"),
        (bad(channels=1), r"state\['channels'\]"),
        (bad(caputo=False), r"state\['caputo'\]"),
        (bad(soe={"window": 8}), r"state\['soe'\]"),
        (bad(n=-1), r"state\['n'\] must be an int >= 0"),
        (bad(n=1.5), r"state\['n'\]"),
        (bad(window=good["window"][:-1]), r"state\['window'\] has shape \(16, 2\), expected"),
        (bad(modes=[row[:1] for row in good["modes"]]), r"state\['modes'\] has shape"),
        (bad(x0=[1.0]), r"state\['x0'\] has shape \(1,\)"),
        (bad(x0=[1.0, float("nan")]), r"state\['x0'\] contains non-finite"),
        ({k: v for k, v in good.items() if k != "modes"}, r"state\['modes'\] missing"),
        ([1, 2], r"state must be a dict"),
    ]
    for state, match in cases:
        with pytest.raises(ValueError, match=match):
            op.set_state(state)
    assert op.get_state() == good  # a rejected state leaves the operator unchanged
    full = GrunwaldLetnikov(0.5, 1e-3, channels=2, memory="full")
    with pytest.raises(ValueError, match=r"state\['memory'\] = 'bounded'"):
        full.set_state(good)
    fs = full.get_state()
    with pytest.raises(ValueError, match=r"state\['history'\] has shape"):
        full.set_state(fs | {"n": 3})


def test_soe_tail_rejects_derivative_orders():
    with pytest.raises(ValueError, match=r"beta must be in \(-1, 0\), got 0\.5"):
        soe_tail(0.5)


def test_gl_reference_errors():
    with pytest.raises(ValueError, match="order"):
        gl_reference([1.0, 2.0], 0.0, 1e-3)
    with pytest.raises(ValueError, match="non-finite"):
        gl_reference([1.0, float("nan")], 0.5, 1e-3)


# ------------------------------------------------------------------ bench smoke run
def test_bench_quick_runs():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "fractional.py"), "--quick"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASS" in proc.stdout and "state bytes equal at every n: True" in proc.stdout
