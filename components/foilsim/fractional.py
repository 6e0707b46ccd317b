"""Fixed-step Grunwald-Letnikov fractional operators (DESIGN section 5).

TEMPORARY first version: ``memory="bounded"`` currently runs the full-memory algorithm; the
sum-of-exponentials tail follows. The public API below is final.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["GrunwaldLetnikov", "gl_weights", "gl_reference"]

STATE_FORMAT = "foilsim.fractional.GrunwaldLetnikov"
STATE_VERSION = 1
MEMORY_MODES = ("bounded", "full")


def _check_order(order):
    if isinstance(order, bool) or not isinstance(order, numbers.Real):
        raise ValueError(f"GrunwaldLetnikov: order must be a real number in (-1, 1), got {order!r}")
    order = float(order)
    if not math.isfinite(order) or not -1.0 < order < 1.0:
        raise ValueError(f"GrunwaldLetnikov: order must be finite and in (-1, 1), got {order!r}")
    if order == 0.0:
        raise ValueError(
            "GrunwaldLetnikov: order 0 is the identity operator, meaningless here; "
            "allowed: -1 < order < 0 (integral) or 0 < order < 1 (derivative)"
        )
    return order


def _check_step(step):
    if isinstance(step, bool) or not isinstance(step, numbers.Real):
        raise ValueError(f"GrunwaldLetnikov: step must be a real number > 0 [s], got {step!r}")
    step = float(step)
    if not math.isfinite(step) or step <= 0.0:
        raise ValueError(f"GrunwaldLetnikov: step must be finite and > 0 [s], got {step!r}")
    return step


def gl_weights(order, n):
    """First ``n`` Grunwald-Letnikov weights w_0..w_{n-1} of signed order ``order``.

    w_0 = 1, w_j = w_{j-1} (1 - (order + 1)/j), i.e. w_j = (-1)^j binom(order, j).
    """
    order = _check_order(order)
    n = int(n)
    if n <= 0:
        return np.zeros(0)
    f = np.empty(n)
    f[0] = 1.0
    j = np.arange(1, n, dtype=float)
    f[1:] = 1.0 - (order + 1.0) / j
    return np.cumprod(f)


def gl_reference(x, order, step, caputo=True):
    """Full-memory GL of a whole sampled signal, by FFT convolution (offline reference)."""
    from scipy.signal import fftconvolve

    order = _check_order(order)
    step = _check_step(step)
    x = np.asarray(x, dtype=float)
    squeeze = x.ndim == 1
    if squeeze:
        x = x[:, None]
    n = x.shape[0]
    xs = x - x[0] if (order > 0 and caputo and n) else x
    y = fftconvolve(gl_weights(order, n)[:, None], xs, axes=0)[:n] * step ** (-order)
    return y[:, 0] if squeeze else y


class GrunwaldLetnikov:
    """Online fixed-step Grunwald-Letnikov operator of signed order in (-1, 1)."""

    def __init__(self, order, step, channels=1, memory="bounded", caputo=True):
        self.order = _check_order(order)
        self.step_size = _check_step(step)
        if (
            isinstance(channels, bool)
            or not isinstance(channels, numbers.Integral)
            or channels < 1
        ):
            raise ValueError(
                f"GrunwaldLetnikov: channels must be a positive int, got {channels!r}"
            )
        self.channels = int(channels)
        if memory not in MEMORY_MODES:
            raise ValueError(
                f"GrunwaldLetnikov: memory must be one of {MEMORY_MODES}, got {memory!r}"
            )
        self.memory = memory
        self.caputo = bool(caputo)
        self._shifted = self.order > 0 and self.caputo
        self._scale = self.step_size ** (-self.order)
        self.reset()

    def reset(self):
        self._n = 0
        self._x0 = np.zeros(self.channels)
        self._cap = 1024
        self._hist = np.zeros((self._cap, self.channels))
        self._wrev = gl_weights(self.order, self._cap)[::-1].copy()

    def _grow(self, need):
        cap = self._cap
        while cap < need:
            cap *= 2
        hist = np.zeros((cap, self.channels))
        hist[: self._n] = self._hist[: self._n]
        self._hist = hist
        self._cap = cap
        self._wrev = gl_weights(self.order, cap)[::-1].copy()

    def _coerce(self, x):
        scalar = np.ndim(x) == 0
        xa = np.asarray(x, dtype=float).reshape(-1)
        if xa.shape[0] != self.channels:
            raise ValueError(
                f"GrunwaldLetnikov: x must have {self.channels} channel value(s), "
                f"got shape {np.shape(x)}"
            )
        if not np.all(np.isfinite(xa)):
            bad = int(np.flatnonzero(~np.isfinite(xa))[0])
            raise ValueError(
                f"GrunwaldLetnikov: x[{bad}] = {xa[bad]!r} is not finite (channel {bad})"
            )
        return xa, scalar and self.channels == 1

    def _output(self, xs):
        n = self._n
        if n + 1 > self._cap:
            self._grow(n + 1)
        past = self._wrev[self._cap - n - 1 : self._cap - 1] @ self._hist[:n] if n else 0.0
        return self._scale * (xs + past)

    def step(self, x):
        """Feed sample x_n, return y_n."""
        xa, scalar = self._coerce(x)
        if self._n == 0:
            self._x0 = xa.copy()
        xs = xa - self._x0 if self._shifted else xa.copy()
        y = self._output(xs)
        self._hist[self._n] = xs
        self._n += 1
        return float(y[0]) if scalar else y

    def get_state(self):
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "memory": self.memory,
            "order": self.order,
            "step": self.step_size,
            "channels": self.channels,
            "caputo": self.caputo,
            "n": self._n,
            "x0": [float(v) for v in self._x0],
            "history": self._hist[: self._n].tolist(),
        }

    def set_state(self, state):
        n = int(state["n"])
        self.reset()
        self._grow(n + 1)
        self._x0 = np.array(state["x0"], dtype=float)
        self._hist[:n] = np.array(state["history"], dtype=float).reshape(n, self.channels)
        self._n = n
