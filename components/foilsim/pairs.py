"""(heave, pitch) and (fore, aft) pairs as two Python floats: the hot-path helpers of the core.

Every component works on 2-channel signals; numpy on 2-element arrays costs about 1 us per
operation, so the per-step code extracts the pair as Python floats. :func:`fast_pair` accepts
the common exact types (tuple/list of two finite floats, a float64 array of shape (2,)) and
returns None for anything else, so that the caller falls back to its own checked conversion,
which raises with the caller's message (component, argument, channel).

The arithmetic on pairs is plain Python float expressions in a written order (2x2 products
b00*u0 + b01*u1, :func:`solve2`): IEEE operations, the same bits on every machine.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["checked_pair", "fast_pair", "float_pairs", "sign", "solve2"]


def fast_pair(value) -> tuple[float, float] | None:
    """The two finite floats of ``value``, or None when the checked path must decide.

    x - x == 0.0 exactly for a finite float and is NaN for inf and NaN: the finiteness test
    without a function call (the hot path calls this 16 times per macro step).
    """
    t = type(value)
    if t is tuple or t is list:
        if len(value) == 2:
            a, b = value
            if type(a) is float and type(b) is float and a - a == 0.0 and b - b == 0.0:
                return (a, b) if t is list else value
    elif t is np.ndarray and value.shape == (2,) and value.dtype == np.float64:
        a, b = value.tolist()
        if a - a == 0.0 and b - b == 0.0:
            return a, b
    return None


def checked_pair(where: str, name: str, value, labels=None) -> tuple[float, float]:
    """The two finite floats of ``value``: :func:`fast_pair`, else the checked conversion, whose
    ValueError names ``where`` (e.g. ``'DisturbanceObserver.step'``), the argument and, with
    ``labels`` (the two channel names), the channel."""
    pair = fast_pair(value)
    if pair is not None:
        return pair
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (2,):
        held = f" {list(labels)}" if labels else ""
        raise ValueError(f"{where}: {name} must hold 2 values{held}, got shape {np.shape(value)}")
    for i in range(2):
        if not math.isfinite(v[i]):
            channel = f" ({labels[i]})" if labels else ""
            raise ValueError(f"{where}: {name}[{i}]{channel} = {v[i]!r}: must be finite")
    a, b = v.tolist()
    return a, b


def float_pairs(values) -> bool:
    """True when every item of ``values`` is a tuple of two finite Python floats (the per-step
    inputs of the in-process loop: they need no conversion)."""
    for v in values:
        if type(v) is not tuple or len(v) != 2:
            return False
        a, b = v
        if type(a) is not float or type(b) is not float or a - a != 0.0 or b - b != 0.0:
            return False
    return True


def sign(x: float) -> float:
    """np.sign of one float (sign(-0.0) = 0.0, NaN stays NaN)."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


SINGULAR_RATIO = 1e-12
"""solve2 rejects B when |det B| <= SINGULAR_RATIO (|b00 b11| + |b01 b10|): the determinant is
then lost in the rounding of its two products (relative error about 1e-16 / SINGULAR_RATIO)."""


def solve2(where: str, b00: float, b01: float, b10: float, b11: float, r0: float,
           r1: float) -> tuple[float, float]:
    """x = B^-1 r for B = [[b00, b01], [b10, b11]] by Cramer's rule, in this order:

        det = b00 b11 - b01 b10,   x0 = (b11 r0 - b01 r1) / det,   x1 = (b00 r1 - b10 r0) / det.

    Raises ValueError naming ``where`` (e.g. ``'Tsmc.step'``) when B is singular or so
    ill-conditioned that det is rounding noise (:data:`SINGULAR_RATIO`), or not finite.
    """
    p, q = b00 * b11, b01 * b10
    det = p - q
    if not abs(det) > SINGULAR_RATIO * (abs(p) + abs(q)):  # also catches NaN
        raise ValueError(
            f"{where}: the nominal flap matrix B = [[{b00!r}, {b01!r}], [{b10!r}, {b11!r}]] is "
            f"singular or ill-conditioned (det = {det!r}): the flap command cannot be solved "
            "for; check the nominal coefficients (a6, a7, b6, b7)"
        )
    return (b11 * r0 - b01 * r1) / det, (b00 * r1 - b10 * r0) / det
