"""foilsim.exact2: Python-float forms with numpy's rounding, checked bit for bit.

Every comparison is exact (==): the claim is bit-identity with numpy on this machine (the module
falls back to calling numpy where its import-time check fails, and then these tests compare
numpy with itself).
"""

import math
from fractions import Fraction

import numpy as np
import pytest

from foilsim import exact2


def _fma_reference(a, b, c):
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    try:
        return float(exact)
    except OverflowError:  # beyond the float range: IEEE rounds to inf
        return math.inf if exact > 0 else -math.inf


def test_fma_is_correctly_rounded_on_random_and_cancelling_inputs():
    rng = np.random.default_rng(1)
    vals = rng.normal(size=(20000, 3)) * rng.choice([1e-200, 1e-8, 1.0, 1e8, 1e200],
                                                    size=(20000, 3))
    for a, b, c in vals.tolist():
        assert exact2.fma(a, b, c) == _fma_reference(a, b, c), (a, b, c)
    for _ in range(5000):  # c close to -a b: the hard cases of an emulated fma
        a, b = rng.normal(size=2).tolist()
        c = -(a * b) * (1.0 + rng.normal() * 1e-15)
        assert exact2.fma(a, b, c) == _fma_reference(a, b, c), (a, b, c)


def test_fma_special_values():
    assert exact2.fma(0.0, 5.0, -0.0) == 0.0 and math.copysign(1, exact2.fma(0.0, 5.0, -0.0)) > 0
    assert math.copysign(1, exact2.fma(-0.0, 5.0, -0.0)) < 0
    assert exact2.fma(1e300, 1e300, 1.0) == math.inf
    assert math.isnan(exact2.fma(math.inf, 0.0, 1.0))
    assert exact2.fma(1e-300, 1e-300, 1.0) == 1.0
    assert exact2.fma(1e-200, 1e-200, 0.0) == _fma_reference(1e-200, 1e-200, 0.0)


def test_linear_algebra_matches_numpy_bit_for_bit():
    rng = np.random.default_rng(2)
    for _ in range(5000):
        b = rng.normal(size=(2, 2)) * rng.choice([1e-3, 1.0, 60.0])
        u = rng.normal(size=2) * rng.choice([1e-4, 1.0, 30.0])
        args = (*b.ravel().tolist(), *u.tolist())
        assert exact2.matvec(*args) == tuple(np.matmul(b, u).tolist())
        assert exact2.dot(*u.tolist()) == float(u.dot(u))
        assert exact2.solve(*args) == tuple(np.linalg.solve(b, u).tolist())


def test_solve_raises_like_numpy_on_a_singular_matrix():
    with pytest.raises(np.linalg.LinAlgError):
        exact2.solve(1.0, 2.0, 2.0, 4.0, 1.0, 1.0)
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(np.array([[1.0, 2.0], [2.0, 4.0]]), np.array([1.0, 1.0]))


@pytest.mark.parametrize("exponents", [(0.6, 0.6, -0.4, -0.4), (0.5, 0.5, 1.2, 1.2), (3, 3),
                                       (2.0, -1.0, 0.2, 0.5)])
def test_powers_match_numpy_scalar_exponent_powers(exponents):
    rng = np.random.default_rng(3)
    p = exact2.Powers(exponents)
    x = np.abs(rng.normal(size=(3000, len(exponents)))) * rng.choice([1e-3, 1.0, 30.0],
                                                                     size=(3000, 1))
    for row in x.tolist():
        want = [(np.array([v]) ** e).tolist()[0] for v, e in zip(row, exponents, strict=True)]
        assert p.of(*row) == want


def test_the_import_time_check_passed_here():
    # on this project's machines numpy rounds as the module states; if this fails the module
    # still gives numpy's bits (it calls numpy), only slower
    assert exact2.EXACT
