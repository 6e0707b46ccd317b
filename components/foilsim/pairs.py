"""(heave, pitch) and (fore, aft) pairs as two Python floats: the hot-path helpers of the core.

Every component works on 2-channel signals; numpy on 2-element arrays costs about 1 us per
operation, so the per-step code extracts the pair as Python floats. :func:`fast_pair` accepts
the common exact types (tuple/list of two finite floats, a float64 array of shape (2,)) and
returns None for anything else, so that the caller falls back to its own checked conversion,
which raises with the caller's message (component, argument, channel).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["fast_pair", "sign"]


def fast_pair(value) -> tuple[float, float] | None:
    """The two finite floats of ``value``, or None when the checked path must decide."""
    t = type(value)
    if t is tuple or t is list:
        if len(value) == 2:
            a, b = value
            if type(a) is float and type(b) is float and math.isfinite(a) and math.isfinite(b):
                return a, b
    elif t is np.ndarray and value.shape == (2,) and value.dtype == np.float64:
        a, b = value.tolist()
        if math.isfinite(a) and math.isfinite(b):
            return a, b
    return None


def sign(x: float) -> float:
    """np.sign of one float (sign(-0.0) = 0.0, NaN stays NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x
