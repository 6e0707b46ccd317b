"""2x2 linear algebra and powers on Python floats, rounded exactly as numpy does them here.

The per-step code of the observer and the controllers works on Python floats (numpy costs about
1 us per call on 2-element arrays), but its results must stay bit-identical to the numpy forms
they replace. IEEE doubles give the same bits for the same operations in the same order, so each
function below performs the operations of the numpy call it stands for, in its order:

- ``np.matmul(B, u)`` (2x2 by 2, OpenBLAS dgemv): y_i = fma(B_i0, u_0, B_i1 u_1), one fused
  multiply-add (:func:`matvec`); ``v.dot(v)`` of a pair: fma(v_1, v_1, v_0 v_0) (:func:`dot`).
- ``np.linalg.solve(A, r)`` (2x2, LAPACK dgesv as OpenBLAS computes it: getf2 with partial
  pivoting, then two triangular solves): pivot row p = the larger |A_i0| (the first on a tie),
  l = A_q0 * (1 / A_p0), u = A_q1 - l A_p1, y = fma(-r_p, l, r_q), x_1 = y / u,
  x_0 = fma(-x_1, A_p1, r_p) / A_p0 (:func:`solve`).
- ``x ** e`` / ``np.power(x, e)`` with a scalar exponent: numpy's scalar fast paths (e = 2:
  x*x, 0.5: sqrt, -1: 1/x) where numpy takes them, else numpy's own pow, which differs from the C
  library's pow in the last bit; :class:`Powers` takes all the powers of one step in ONE numpy
  call with an array of exponents (elementwise, the same pow per element).

fma(a, b, c) = a b + c rounded once (Python 3.11 has no math.fma): Dekker's exact product
(Veltkamp split) and exact sums give a b + c = s + v + w exactly (w the error of v = t + e);
when w = 0 the one rounding of s + v is the correctly rounded result; otherwise r = s + v is,
unless the remainder q + w is within a hair of half an ulp of r; only then (rare: ties, zero
results, overflow) is the exact rational sum rounded by Python's correctly rounded integer
division.

Every function is checked against numpy once, at import, on fixed random inputs
(:func:`_self_check`); where numpy rounds differently (another BLAS, CPU or numpy version), the
module falls back to calling numpy, so the results are numpy's bits on every machine.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["EXACT", "Powers", "dot", "fma", "matvec", "solve"]

_SPLIT = 134217729.0  # 2^27 + 1 (Veltkamp)
_TINY = 2.0**-900  # below it Dekker's error term may underflow: exact path


def _fma_exact(a: float, b: float, c: float) -> float:
    try:
        na, da = a.as_integer_ratio()
        nb, db = b.as_integer_ratio()
        nc, dc = c.as_integer_ratio()
    except (OverflowError, ValueError):  # inf or nan: IEEE propagation as the unfused form
        return a * b + c
    num = na * nb * dc + nc * da * db
    if num == 0:
        return a * b + c  # exact zero: the signed-zero rule of a * b + c
    try:
        return num / (da * db * dc)  # int / int: correctly rounded
    except OverflowError:
        return math.inf if num > 0 else -math.inf


def fma(a: float, b: float, c: float) -> float:
    """a * b + c with one rounding (IEEE fused multiply-add)."""
    p = a * b
    if not (_TINY < abs(p) < 1e300):
        if a == 0.0 or b == 0.0:
            return p + c  # the product is an exact (signed) zero: one rounding of the sum
        return _fma_exact(a, b, c)
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl  # p + e == a b exactly
    s = p + c
    bv = s - p
    t = (p - (s - bv)) + (c - bv)  # s + t == p + c exactly
    v = t + e
    bw = v - t
    w = (t - (v - bw)) + (e - bw)  # t + e == v + w exactly
    if s - s == 0.0:  # s finite
        if w == 0.0:
            return s + v  # the exact value s + v, rounded once
        r = s + v
        br = r - s
        q = (s - (r - br)) + (v - br)  # s + v == r + q exactly, so a b + c == r + q + w
        if r != 0.0:
            # r is the rounding of r + q + w unless q + w reaches half the gap to r's
            # neighbour on its side (the gap below a power of two is half the one above)
            m = q + w
            half = 0.5 * math.ulp(r)
            if (m > 0.0) != (r > 0.0) and abs(math.frexp(r)[0]) == 0.5:
                half *= 0.5
            if abs(m) < 0.9999999 * half:
                return r
    return _fma_exact(a, b, c)


def matvec(b00: float, b01: float, b10: float, b11: float, u0: float, u1: float):
    """``np.matmul(B, u)`` for B = [[b00, b01], [b10, b11]], u = [u0, u1]: (y0, y1)."""
    if EXACT:
        return fma(b00, u0, b01 * u1), fma(b10, u0, b11 * u1)
    return tuple(np.matmul(np.array([[b00, b01], [b10, b11]]), np.array([u0, u1])).tolist())


def dot(v0: float, v1: float) -> float:
    """``v.dot(v)`` for v = [v0, v1] (the square of np.linalg.norm(v))."""
    if EXACT:
        return fma(v1, v1, v0 * v0)
    v = np.array([v0, v1])
    return float(v.dot(v))


def solve(a00: float, a01: float, a10: float, a11: float, r0: float, r1: float):
    """``np.linalg.solve([[a00, a01], [a10, a11]], [r0, r1])``: (x0, x1).

    Raises numpy.linalg.LinAlgError('Singular matrix') where numpy does (an exactly zero pivot).
    """
    if not EXACT:
        x = np.linalg.solve(np.array([[a00, a01], [a10, a11]]), np.array([r0, r1]))
        return tuple(x.tolist())
    if abs(a10) > abs(a00):  # partial pivoting (row swap)
        a00, a01, a10, a11, r0, r1 = a10, a11, a00, a01, r1, r0
    if a00 == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    lower = a10 * (1.0 / a00)
    upper = a11 - lower * a01
    if upper == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    x1 = fma(-r0, lower, r1) / upper
    return fma(-x1, a01, r0) / a00, x1


class Powers:
    """Several ``x ** e`` (scalar exponents, numpy's rounding) in one numpy call.

    Built for a fixed tuple of exponents; :meth:`of` takes as many non-negative bases and returns
    the list of powers, each equal to ``np.array([x]) ** e``: numpy's scalar fast paths (see
    :data:`_FAST`) in Python, the others in one ``np.power`` with an array of exponents into
    preallocated arrays.
    """

    def __init__(self, exponents):
        self.exponents = tuple(float(e) for e in exponents)
        fast = _FAST if EXACT else {}
        self._fast = [fast.get(e) for e in self.exponents]
        self._slow = [i for i, f in enumerate(self._fast) if f is None]
        slow_exp = [self.exponents[i] for i in self._slow]
        self._exp = np.array(slow_exp, dtype=float)
        self._base = np.zeros(len(slow_exp))
        self._out = np.zeros(len(slow_exp))
        self._plain = not EXACT
        if not self._plain and len(slow_exp) == len(self.exponents) in (2, 3, 4):
            # no fast path: the bases go straight into the one call
            self.of = {2: self._of2, 3: self._of3, 4: self._of4}[len(slow_exp)]

    def _of2(self, x0, x1) -> list:
        base = self._base
        base[0], base[1] = x0, x1
        return np.power(base, self._exp, self._out).tolist()

    def _of3(self, x0, x1, x2) -> list:
        base = self._base
        base[0], base[1], base[2] = x0, x1, x2
        return np.power(base, self._exp, self._out).tolist()

    def _of4(self, x0, x1, x2, x3) -> list:
        base = self._base
        base[0], base[1], base[2], base[3] = x0, x1, x2, x3
        return np.power(base, self._exp, self._out).tolist()

    def of(self, *bases) -> list:
        """[bases[i] ** exponents[i]] with numpy's rounding."""
        if self._plain:
            return [(np.array([x]) ** e).tolist()[0] for x, e in zip(bases, self.exponents,
                                                                     strict=True)]
        out = [0.0] * len(bases)
        slow = self._slow
        if slow:
            base = self._base
            for j, i in enumerate(slow):
                base[j] = bases[i]
            for j, v in enumerate(np.power(base, self._exp, self._out).tolist()):
                out[slow[j]] = v
        for i, f in enumerate(self._fast):
            if f is not None:
                out[i] = f(bases[i])
        return out


def _reciprocal(x: float) -> float:
    if x == 0.0:
        return math.copysign(math.inf, x)
    return 1.0 / x


_FAST = {2.0: lambda x: x * x, 0.5: math.sqrt, -1.0: _reciprocal}
"""numpy's scalar-exponent fast paths of ``power`` (numpy 2.x: square, sqrt, reciprocal)."""

EXACT = True
"""False when the self-check found numpy rounding differently: every function calls numpy."""


def _self_check() -> bool:
    rng = np.random.default_rng(20261216)
    m = rng.normal(size=(256, 2, 2)) * rng.choice([1e-3, 1.0, 50.0], size=(256, 1, 1))
    v = rng.normal(size=(256, 2)) * rng.choice([1e-4, 1.0, 30.0], size=(256, 1))
    for b, u in zip(m, v, strict=True):
        b00, b01, b10, b11 = b.ravel().tolist()
        u0, u1 = u.tolist()
        if matvec(b00, b01, b10, b11, u0, u1) != tuple(np.matmul(b, u).tolist()):
            return False
        if dot(u0, u1) != float(u.dot(u)):
            return False
        if solve(b00, b01, b10, b11, u0, u1) != tuple(np.linalg.solve(b, u).tolist()):
            return False
    x = np.abs(v.ravel())
    for e in (*_FAST, 3.0, 0.6, 1.2):
        if _FAST.get(e) is not None:
            if [_FAST[e](t) for t in x.tolist()] != (x**e).tolist():
                return False
        elif np.power(x, np.full(x.size, e)).tolist() != (x**e).tolist():
            return False
    return True


EXACT = _self_check()
