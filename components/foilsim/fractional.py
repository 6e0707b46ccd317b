"""Fixed-step Grunwald-Letnikov fractional operators, full and bounded memory.

(docs/model.md section 5.)

Every fractional term of the observer (paper eqs (13)-(14): D^alpha and D^(alpha-1)) and of the
controllers (eqs (19)-(20): D^(alpha-1), D^(1-alpha)) is one online, causal operator of signed order
g in (-1, 1) on a signal sampled at a fixed step h [s]:

    y_n = h^-g * sum_{j=0..n} w_j xs_{n-j},    w_0 = 1,  w_j = w_{j-1} (1 - (g + 1)/j)

(w_j = (-1)^j binom(g, j), the Grunwald-Letnikov weights). g < 0 is a fractional integral of order
|g| (the paper's D^(alpha-1) is ``order = alpha - 1``), g > 0 a fractional derivative. Units: y has
the unit of x times s^-g.

- ``xs = x - x_0`` for a Caputo derivative (g > 0, ``caputo=True``, the default), so the first
  output is 0 and a constant input gives 0; ``xs = x`` for a Riemann-Liouville derivative
  (``caputo=False``) and for every integral (g < 0 integrates x itself).
- ``memory="full"``: the reference, the exact sum over the whole history (O(n) work per step,
  memory grows without bound). This is what FOMCON, FOTF and FractionalDiffEq.jl compute.
- ``memory="bounded"`` (default): an exact window of the last ``WINDOW`` samples plus a
  sum-of-exponentials (SOE) tail; O(1) work per step and a state of fixed size (about 1 KB per
  channel). Accuracy: relative error of the tail weights < 1e-10 for every lag up to 1e8 steps;
  measured max|y_bounded - y_full| / max|y_full| <= 1.0e-10 for n <= 1e6 (bench/fractional.py).

Bounded tail. For j >= 1 and beta in (-1, 0), with mu = -beta (Beta-function identity):

    w^beta_j = (sin(pi mu)/pi) * integral_0^1 s^(j + mu - 1) (1 - s)^(-mu) ds

The substitution s = exp(-e^x) and the trapezoid rule with step DX on x_k = X_HI - k DX turn it into
w^beta_j ~= sum_k a_k s_k^j, a_k = (sin(pi mu)/pi) DX e^(x_k) (1 - s_k)^(-mu) s_k^mu (exponentially
accurate: the integrand is analytic in the strip |Im x| < pi/2). The nodes below X_LO have
1 - s_k < 6e-19, so s_k^j = 1 to 6e-11 for j <= 1e8: they are lumped into one accumulator with
s = 1 whose coefficient is their (geometric) sum. Each mode is a first-order recursion on the
value u_n that enters the tail, z_k <- z_k - d_k z_k + u_n (d_k = 1 - s_k kept exactly, not
rounded through s_k), and the tail over lags j >= J is sum_k a_k s_k^J z_k.

- Integral (g < 0): beta = g; lags 0..L exact (window rows xs_n..xs_{n-L}), tail j >= J = L + 1
  fed with u_n = xs_{n-L-1}.
- Derivative (g > 0): w^g_j = v_j - v_{j-1} with v = w^(g-1) (order g - 1 in (-1, 0)), so by
  summation by parts sum_{j>=L} w^g_j xs_{n-j} = -v_{L-1} xs_{n-L} + sum_{j>=L} v_j (xs_{n-j} -
  xs_{n-j-1}): lags 0..L-1 exact, row xs_{n-L} with weight -v_{L-1}, tail j >= J = L fitted to v
  (positive, slowly decaying weights) and fed with u_n = xs_{n-L} - xs_{n-L-1}. This avoids the
  cancellation of the direct form (sum_j w^g_j = 0, so on a drifting input the tail is a small
  difference of large terms, which would amplify the weight error by |x| / |h^g y|, about 1e3 on
  sin(t) + t over 1e6 steps of 1 ms).

Summation order (the same on every machine). Each output is sum_r K_r S_r over the rows r of the
state (window rows, then the modes; bounded memory) or over the history (full memory), per
channel: the products K_r S_r are formed elementwise (exactly rounded), written channel by
channel into a contiguous buffer, and summed by numpy's ``add.reduce`` along that contiguous axis,
which is numpy's pairwise summation: n < 8 terms one after the other; n <= 128 terms in eight
interleaved partial sums r_0..r_7 (r_i = t_i + t_(i+8) + ...) combined as ((r_0 + r_1) + (r_2 +
r_3)) + ((r_4 + r_5) + (r_6 + r_7)), then the remaining n mod 8 terms in order; longer sums split
at m = floor(n/2) rounded down to a multiple of 8 and add the two halves' sums. Only additions and
multiplications, in an order fixed by that code (no BLAS, whose order depends on the kernel
chosen for the CPU): tests/unit/test_fractional.py checks it against a Python transcription.
The SOE coefficients are computed with ``math.exp``/``math.expm1``/``**`` on Python floats (the C
library's functions, the one part that may differ between machines).

References: Jiang, Zhang, Zhang, Zhang 2017, "Fast evaluation of the Caputo fractional derivative
and its applications to fractional diffusion equations"; Baffet and Hesthaven 2017, "A kernel
compression scheme for fractional differential equations". Parameter choices and their measured
accuracy: docs/decisions.md ("fractional" section).
"""

from __future__ import annotations

import functools
import math
import numbers

import numpy as np

__all__ = [
    "DX",
    "MEMORY_MODES",
    "STATE_FORMAT",
    "STATE_VERSION",
    "WINDOW",
    "X_HI",
    "X_LO",
    "GrunwaldLetnikov",
    "gl_reference",
    "gl_weights",
    "soe_tail",
]

# --- accuracy parameters of the bounded memory (decisions: docs/decisions.md, "fractional") ---
#: Exact window length L [samples]; default 16. The tail error does not depend on L (measured for
#: L = 8..32), so it is chosen small: the window costs state, the SOE covers any lag > L.
WINDOW = 16
#: Trapezoid step in x = log(-log s) [-]; default 0.375: tail-weight error <= 8e-11 for all
#: orders (0.4: 4e-10, 0.35: 1.2e-11 with 9 more modes).
DX = 0.375
#: Largest node x [-]; default 1.0: faster modes have s^(L+1) < 1e-18 relative to w_(L+1).
X_HI = 1.0
#: Smallest explicit node x [-]; default -42.0: lower nodes are lumped at s = 1, exact to
#: (j e^X_LO)^(2-mu) relative (mu = -beta), i.e. < 1e-12 for lags j <= 1e8 steps.
X_LO = -42.0

STATE_FORMAT = "foilsim.fractional.GrunwaldLetnikov"
STATE_VERSION = 1
MEMORY_MODES = ("bounded", "full")

_NAME = "GrunwaldLetnikov"


def _check_order(order, name="order"):
    if isinstance(order, bool) or not isinstance(order, numbers.Real):
        raise ValueError(f"{_NAME}: {name} must be a real number in (-1, 1), got {order!r}")
    order = float(order)
    if not math.isfinite(order) or not -1.0 < order < 1.0:
        raise ValueError(f"{_NAME}: {name} must be finite and in (-1, 1), got {order!r}")
    if order == 0.0:
        raise ValueError(
            f"{_NAME}: {name} = 0 is the identity operator, meaningless here; "
            f"allowed: -1 < {name} < 0 (integral) or 0 < {name} < 1 (derivative)"
        )
    return order


def _check_step(step):
    if isinstance(step, bool) or not isinstance(step, numbers.Real):
        raise ValueError(f"{_NAME}: step must be a real number > 0 [s], got {step!r}")
    step = float(step)
    if not math.isfinite(step) or step <= 0.0:
        raise ValueError(f"{_NAME}: step must be finite and > 0 [s], got {step!r}")
    return step


def _check_channels(channels):
    if isinstance(channels, bool) or not isinstance(channels, numbers.Integral) or channels < 1:
        raise ValueError(f"{_NAME}: channels must be a positive int (>= 1), got {channels!r}")
    return int(channels)


def gl_weights(order, n):
    """Grunwald-Letnikov weights of a signed order.

    Parameters
    ----------
    order : float
        Signed order g; any real number is accepted here (g - 1 is used for derivatives).
    n : int
        Number of weights.

    Returns
    -------
    ndarray, shape (n,)
        w_0..w_{n-1} with w_0 = 1, w_j = w_{j-1} (1 - (g + 1)/j), i.e. (-1)^j binom(g, j).
    """
    order = float(order)
    n = int(n)
    if n <= 0:
        return np.zeros(0)
    f = np.empty(n)
    f[0] = 1.0
    f[1:] = 1.0 - (order + 1.0) / np.arange(1, n, dtype=float)
    return np.cumprod(f)


@functools.lru_cache(maxsize=64)
def _soe_cached(beta, window):
    mu = -beta
    c = math.sin(math.pi * mu) / math.pi
    k = int(round((X_HI - X_LO) / DX))
    d, coef = [], []
    for i in range(k + 1):
        x = X_HI - DX * i
        e = math.exp(x)
        dk = -math.expm1(-e)  # 1 - s_k, exact to rounding even when s_k rounds to 1
        d.append(dk)
        # a_k s_k^(L+1) with s_k^p = exp(-p e^x_k)
        coef.append(c * DX * e * dk ** (-mu) * math.exp(-(window + 1 + mu) * e))
    # nodes x_m = X_LO - m DX, m >= 1: a_m = c DX e^((1-mu) x_m) (1 + O(e^x_m)), s_m = 1
    x_last = X_HI - DX * k
    lump = c * DX * math.exp((1.0 - mu) * (x_last - DX)) / (-math.expm1(-(1.0 - mu) * DX))
    d = np.array([*d, 0.0])
    coef = np.array([*coef, lump])
    d.setflags(write=False)
    coef.setflags(write=False)
    return d, coef


def soe_tail(beta, window=WINDOW):
    """Sum-of-exponentials tail of the GL weights of an integral order.

    Parameters
    ----------
    beta : float
        Order in (-1, 0) (an integral order).
    window : int
        Window length L; the tail covers lags j > L.

    Returns
    -------
    d : ndarray, shape (p,)
        Mode decay per step, d_k = 1 - s_k (the last mode, d = 0, is the lumped accumulator).
    coef : ndarray, shape (p,)
        c_k = a_k s_k^(L+1), so that sum_{j>L} w^beta_j u_{n-j} ~= sum_k c_k z_k where, at step
        n and before the output, z_k <- (1 - d_k) z_k + u_{n-L-1}
        (z_k = sum_{i>=0} s_k^i u_{n-L-1-i}).
    """
    beta = float(beta)
    if not -1.0 < beta < 0.0:
        raise ValueError(f"soe_tail: beta must be in (-1, 0), got {beta!r}")
    return _soe_cached(beta, int(window))


def gl_reference(x, order, step, caputo=True):
    """Full-memory GL of a whole sampled signal by FFT convolution (offline O(n log n) reference).

    Parameters
    ----------
    x : array_like, shape (n,) or (n, channels)
        Samples x_0..x_{n-1}.
    order, step, caputo
        As for :class:`GrunwaldLetnikov`.

    Returns
    -------
    ndarray, same shape as x
        y_0..y_{n-1} of the full-memory operator.

    Notes
    -----
    Derivatives are convolved in the exact difference form GL^g x = GL^(g-1)(x_m - x_{m-1})
    (x_{-1} = 0), whose positive weights keep the FFT rounding relative to |y| even when the
    direct sum cancels (drifting inputs).
    """
    from scipy.signal import fftconvolve

    order = _check_order(order)
    step = _check_step(step)
    x = np.asarray(x, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"gl_reference: x must have 1 or 2 dimensions, got shape {x.shape}")
    squeeze = x.ndim == 1
    if squeeze:
        x = x[:, None]
    n = x.shape[0]
    if n == 0:
        return np.zeros_like(x[:, 0] if squeeze else x)
    if not np.all(np.isfinite(x)):
        raise ValueError("gl_reference: x contains non-finite values")
    if order > 0:
        xs = x - x[0] if caputo else x
        u = np.diff(xs, axis=0, prepend=0.0)
        w = gl_weights(order - 1.0, n)
    else:
        u = x
        w = gl_weights(order, n)
    y = fftconvolve(w[:, None], u, axes=0)[:n] * step ** (-order)
    return y[:, 0] if squeeze else y


def _weighted_sum(weights, values, buf):
    """sum_r weights[..., r] values[c, r] for each channel c: ndarray (channels,).

    values (channels, n), any strides; weights (channels, n) or (n,); buf (channels, >= n)
    C-contiguous scratch. The products go into contiguous rows of buf, each row is summed by
    ``np.add.reduce`` along it: numpy's pairwise summation, the order of the module docstring
    (tests/unit/test_fractional.py checks it).
    """
    prod = buf[:, : values.shape[1]]
    np.multiply(values, weights, prod)
    return np.add.reduce(prod, axis=1)


class GrunwaldLetnikov:
    """Online fixed-step Grunwald-Letnikov operator of signed order in (-1, 1).

    Parameters
    ----------
    order : float
        Signed order g in (-1, 1), g != 0; g < 0 is a fractional integral of order -g.
    step : float
        Sampling step h [s], > 0.
    channels : int
        Number of independent signals processed together (vectorized), >= 1.
    memory : {"bounded", "full"}
        "bounded": exact window + sum-of-exponentials tail, O(1) per step, fixed state size.
        "full": exact GL over the whole history (reference).
    caputo : bool
        For derivatives: True = Caputo (GL of x - x_0), False = Riemann-Liouville (GL of x).
        Ignored for integrals (they integrate x itself).

    Notes
    -----
    ``step(x)`` returns a float when ``channels == 1`` and x is a scalar, else an ndarray of shape
    (channels,). The state (count n, x_0, window, modes or history) is one JSON-serialisable
    structure: ``set_state(get_state())`` restores it bit for bit.
    """

    def __init__(self, order, step, channels=1, memory="bounded", caputo=True):
        self.order = _check_order(order)
        self.step_size = _check_step(step)
        self.channels = _check_channels(channels)
        if not isinstance(memory, str) or memory not in MEMORY_MODES:
            raise ValueError(f"{_NAME}: memory must be one of {MEMORY_MODES}, got {memory!r}")
        self.memory = memory
        if not isinstance(caputo, bool | np.bool_):
            raise ValueError(f"{_NAME}: caputo must be a bool, got {caputo!r}")
        self.caputo = bool(caputo)
        self._shifted = self.order > 0 and self.caputo
        self._bounded = memory == "bounded"
        self._scale = self.step_size ** (-self.order)
        self._derivative = self.order > 0
        if memory == "bounded":
            L = WINDOW
            w = gl_weights(self.order, L + 1)
            if self._derivative:
                # tail lags j >= L in difference form; row L holds xs_{n-L} with weight -v_{L-1}
                beta = self.order - 1.0
                d, coef = soe_tail(beta, L - 1)
                row_l = -gl_weights(beta, L)[L - 1]
            else:
                # tail lags j >= L + 1; row L holds xs_{n-L} with its own weight w_L
                d, coef = soe_tail(self.order, L)
                row_l = w[L]
            # S rows: [0:L] xs_n..xs_{n-L+1}, [L] xs_{n-L}, [L+1:] the SOE modes z_k
            # the weights of the state's rows, one row per channel (the layout of the products)
            k = self._scale * np.concatenate([w[:L], [row_l], coef])
            self._K = np.repeat(k[None, :], self.channels, axis=0)
            self._nmodes = coef.size
            self._nrows = L + 1 + coef.size
            # per mode and channel (a full array: the product then needs no broadcasting)
            self._d = np.repeat(d[:, None], self.channels, axis=1)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Forget all history: back to the state before the first sample."""
        self._n = 0
        self._x0 = np.zeros(self.channels)
        self._x0l = self._x0.tolist()
        if self.memory == "bounded":
            # the state (rows, channels): rows 0..L the window xs_n..xs_{n-L}, then the SOE modes
            # z_k; row-major, so the modes of all channels are one contiguous block
            self._S = np.zeros((self._nrows, self.channels))
            S = self._S
            L = WINDOW
            self._win_dst = S[1 : L + 1]
            self._win_src = S[0:L]
            self._row_l = S[L : L + 1]
            self._row_l1 = S[L - 1 : L]
            self._z = S[L + 1 :]
            self._tmp = np.zeros_like(self._z)
            self._inc = np.zeros_like(self._row_l)
            u = self._inc if self._derivative else self._row_l  # the row that enters the modes
            if self.channels == 2:
                # z += u with each row's two float64 viewed as one complex128: complex addition
                # is the two float additions (the same bits), and u broadcasts as a scalar,
                # about 6 times faster than adding a (1, 2) row
                self._zc = self._z.view(np.complex128)[:, 0]
                self._uc = u.view(np.complex128).reshape(())
            else:
                self._zc, self._uc = self._z, u
            self._prod = np.zeros((self.channels, self._nrows))  # the products, channel-major
        else:
            self._cap = 0
            self._hist = np.zeros((self.channels, 0))
            self._wrev = np.zeros(0)
            self._grow(1024)

    def _grow(self, need):
        cap = max(self._cap, 1)
        while cap < need:
            cap *= 2
        if cap == self._cap:
            return
        hist = np.zeros((self.channels, cap))  # channel-major: xs_0..xs_{cap-1} per channel
        hist[:, : self._n] = self._hist[:, : self._n]
        self._hist = hist
        self._cap = cap
        # reversed weights: wrev[cap-1-j] = w_j, so xs_0..xs_n (columns 0..n of the history) meet
        # w_n..w_0 in the contiguous slice wrev[cap-1-n:]
        self._wrev = gl_weights(self.order, cap)[::-1].copy()
        self._prod = np.zeros((self.channels, cap))

    @property
    def n(self):
        """Number of samples consumed so far (int)."""
        return self._n

    @property
    def state_nbytes(self):
        """Bytes of numeric state: count n, x_0 and window + modes (bounded) or history (full)."""
        base = 8 + self._x0.nbytes
        if self.memory == "bounded":
            return base + self._S.nbytes
        return base + self._n * self.channels * 8

    def _config(self):
        cfg = {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "memory": self.memory,
            "order": self.order,
            "step": self.step_size,
            "channels": self.channels,
            "caputo": self.caputo,
        }
        if self.memory == "bounded":
            cfg["soe"] = {"window": WINDOW, "dx": DX, "x_hi": X_HI, "x_lo": X_LO}
        return cfg

    def get_state(self):
        """Return the whole evolving state as a plain JSON-serialisable dict.

        Returns
        -------
        dict
            Configuration (format, version, memory, order, step, channels, caputo and, for
            bounded memory, the SOE parameters) plus ``n``, ``x0`` and either ``window``
            (WINDOW + 1 rows: xs_n..xs_{n-WINDOW}) and ``modes`` (bounded) or ``history`` (full:
            xs_0..xs_{n-1}); every array is a list of rows, each row a list of channel values.
        """
        state = self._config()
        state["n"] = self._n
        state["x0"] = self._x0.tolist()
        if self.memory == "bounded":
            state["window"] = self._S[: WINDOW + 1].tolist()
            state["modes"] = self._S[WINDOW + 1 :].tolist()
        else:
            state["history"] = self._hist[:, : self._n].T.tolist()
        return state

    def set_state(self, state):
        """Restore a state returned by :meth:`get_state` (bit-exact continuation).

        Parameters
        ----------
        state : dict
            As returned by :meth:`get_state`, possibly after a JSON round trip.

        Raises
        ------
        ValueError
            If the state's format, version, memory mode, configuration or array shapes do not
            match this operator; the operator is left unchanged then.
        """
        if not isinstance(state, dict):
            raise ValueError(
                f"{_NAME}.set_state: state must be a dict, got {type(state).__name__}"
            )
        for key, want in self._config().items():
            got = state.get(key, "<missing>")
            if got != want or type(got) is not type(want):
                raise ValueError(
                    f"{_NAME}.set_state: state[{key!r}] = {got!r} does not match this "
                    f"operator (expected {want!r})"
                )
        n = state.get("n")
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"{_NAME}.set_state: state['n'] must be an int >= 0, got {n!r}")
        c = self.channels
        x0 = self._array(state, "x0", (c,))
        if self.memory == "bounded":
            window = self._array(state, "window", (WINDOW + 1, c))
            modes = self._array(state, "modes", (self._nmodes, c))
            self._S[: WINDOW + 1] = window
            self._S[WINDOW + 1 :] = modes
        else:
            hist = self._array(state, "history", (n, c))
            self._n = 0
            self._grow(n + 1)
            self._hist[:, :n] = hist.T
            self._hist[:, n:] = 0.0
        self._x0 = x0
        self._x0l = x0.tolist()
        self._n = n

    @staticmethod
    def _array(state, key, shape):
        try:
            a = np.array(state[key], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(
                f"{_NAME}.set_state: state[{key!r}] missing or not numeric ({exc})"
            ) from None
        if a.size == 0 and int(np.prod(shape)) == 0:
            a = a.reshape(shape)
        if a.shape != shape:
            raise ValueError(
                f"{_NAME}.set_state: state[{key!r}] has shape {a.shape}, expected {shape}"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{_NAME}.set_state: state[{key!r}] contains non-finite values")
        return a

    # ------------------------------------------------------------------ stepping
    def _coerce(self, x):
        """One sample as a list of ``channels`` finite Python floats, and whether x was a scalar.

        The common per-step input (a list/tuple of floats, a float64 array of shape (channels,),
        a float for one channel) passes without numpy; anything else is converted, or rejected
        with a ValueError naming the channel.
        """
        t = type(x)
        if (t is list or t is tuple) and len(x) == self.channels:
            for v in x:
                if type(v) is not float or v - v != 0.0:  # v - v == 0.0 iff v finite
                    break
            else:
                return x, False
        if self.channels == 1 and isinstance(x, numbers.Real) and not isinstance(x, bool):
            xf = float(x)
            if not math.isfinite(xf):
                raise ValueError(f"{_NAME}: x[0] = {xf!r} is not finite (channel 0)")
            return [xf], True
        try:
            xa = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{_NAME}: x must be numeric, got {x!r}") from None
        scalar = xa.ndim == 0 and self.channels == 1
        if scalar:
            xa = xa.reshape(1)
        if xa.shape != (self.channels,):
            raise ValueError(
                f"{_NAME}: x must be a scalar or have {self.channels} channel value(s) "
                f"(shape ({self.channels},)), got shape {xa.shape}"
            )
        values = xa.tolist()
        for i, v in enumerate(values):
            if not math.isfinite(v):
                raise ValueError(f"{_NAME}: x[{i}] = {v!r} is not finite (channel {i})")
        return values, scalar

    def _shifted_sample(self, values):
        """xs_n (``values`` itself, or values - x_0) and the x_0 it implies (x_n at the first
        sample)."""
        x0 = values if self._n == 0 else self._x0l
        if not self._shifted:
            return values, x0
        if self.channels == 2:
            (a, b), (c, d) = values, x0
            return (a - c, b - d), x0
        return [v - c for v, c in zip(values, x0, strict=True)], x0

    def _bounded_output(self, xs):
        """The one bounded-memory step: advance the modes and the window by xs = xs_n (a sequence
        of ``channels`` floats), then y_n = sum_r K_r S_r (module docstring: the order)."""
        z = self._z
        if self._derivative:
            # increment xs_{n-L} - xs_{n-L-1} enters the modes (rows L-1, L before the shift)
            np.subtract(self._row_l1, self._row_l, self._inc)
        # else row L, xs_{n-L-1} before the shift, enters the modes
        np.multiply(self._d, z, self._tmp)
        np.subtract(z, self._tmp, z)  # (1 - d_k) z_k with d_k exact, even when 1 - d_k rounds to 1
        np.add(self._zc, self._uc, self._zc)  # z_k += u
        self._win_dst[...] = self._win_src  # numpy copies overlapping slices correctly
        S = self._S
        if self.channels == 2:
            S[0, 0], S[0, 1] = xs
        else:
            S[0] = xs
        return _weighted_sum(self._K, S.T, self._prod)

    def _full_output(self, xs):
        """y_n = h^-g sum_{j=0..n} w_j xs_{n-j} over the whole history (xs_n written at row n)."""
        n = self._n
        self._grow(n + 1)
        self._hist[:, n] = xs
        w = self._wrev[self._cap - n - 1 :]
        return _weighted_sum(w, self._hist[:, : n + 1], self._prod) * self._scale

    def _advance(self, values, scalar=False):
        """Consume one checked sample (``channels`` finite floats): y_n."""
        xs, x0 = self._shifted_sample(values)
        y = self._bounded_output(xs) if self._bounded else self._full_output(xs)
        if self._n == 0:
            self._x0l = [float(v) for v in x0]
            self._x0 = np.array(self._x0l)
        self._n += 1
        return float(y[0]) if scalar else y

    def step(self, x):
        """Consume sample x_n and return y_n.

        Parameters
        ----------
        x : float or array_like, shape (channels,)
            The sample (finite).

        Returns
        -------
        float or ndarray, shape (channels,)
            y_n; a float when ``channels == 1`` and x is a scalar.
        """
        values, scalar = self._coerce(x)
        return self._advance(values, scalar)

    def step2(self, a: float, b: float) -> tuple[float, float]:
        """:meth:`step` of a two-channel operator on two Python floats, y_n as two floats (the
        per-step form of the controllers and the observer; finite floats skip the conversion)."""
        if type(a) is float and type(b) is float and a - a == 0.0 and b - b == 0.0 \
                and self.channels == 2:
            y0, y1 = self._advance((a, b)).tolist()
        else:
            y0, y1 = self.step([a, b]).tolist()
        return y0, y1

    def peek(self, x):
        """Return the y_n that ``step(x)`` would return, without consuming the sample.

        For implicit schemes: y_n is affine in x_n with slope ``step**-order``.
        """
        values, scalar = self._coerce(x)
        xs, _ = self._shifted_sample(values)
        if self._bounded:
            saved = self._S.copy()
            y = self._bounded_output(xs)
            self._S[...] = saved
        else:
            y = self._full_output(xs)
            self._hist[:, self._n] = 0.0
        return float(y[0]) if scalar else y

    def __repr__(self):
        return (
            f"{_NAME}(order={self.order!r}, step={self.step_size!r}, channels={self.channels}, "
            f"memory={self.memory!r}, caputo={self.caputo!r})"
        )
