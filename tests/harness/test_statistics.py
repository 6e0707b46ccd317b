"""foilcosim.statistics: intervals against closed forms and published t quantiles."""

import math

import pytest

from foilcosim.statistics import (
    LEVEL,
    Interval,
    family_level,
    mean_interval,
    paired_difference,
    verdict,
)

# t_{0.975, nu} from published tables (4 decimals): nu = 1, 4, 9
T975 = {1: 12.7062, 4: 2.7764, 9: 2.2622}


def test_two_values_closed_form():
    iv = mean_interval([0.0, 2.0])
    # mean 1, s = sqrt(2), half = t_{0.975,1} s / sqrt(2) = t: table value to 4 decimals
    assert iv.mean == 1.0 and iv.n == 2
    assert iv.half_width == pytest.approx(T975[1], abs=1e-4)


@pytest.mark.parametrize("n", [5, 10])
def test_half_width_uses_sample_std(n):
    x = [float(i) for i in range(n)]
    s = math.sqrt(sum((v - (n - 1) / 2) ** 2 for v in x) / (n - 1))
    iv = mean_interval(x)
    assert iv.half_width == pytest.approx(T975[n - 1] * s / math.sqrt(n), rel=1e-4)


def test_non_finite_dropped_and_counted():
    iv = mean_interval([1.0, math.nan, 3.0, math.inf])
    assert (iv.n, iv.dropped, iv.mean) == (2, 2, 2.0)
    assert math.isnan(mean_interval([math.nan]).mean)
    one = mean_interval([4.0])
    assert one.n == 1 and math.isnan(one.low) and one.text() == "4 (n=1)"


def test_paired_difference_cancels_common_spread():
    a = {0: 1.0, 1: 10.0, 2: 100.0}
    b = {0: 2.0, 1: 11.0, 2: 101.0, 3: 5.0}  # seed 3 has no pair
    d = paired_difference(a, b)
    assert d.n == 3 and d.mean == -1.0 and d.half_width == 0.0
    # zero spread: the interval is the point -1 and excludes 0
    assert verdict(d) == "a < b"
    assert verdict(paired_difference(b, a)) == "a > b"


def test_undecided_when_zero_inside_or_too_few():
    assert verdict(paired_difference({0: 1.0, 1: 3.0}, {0: 2.0, 1: 2.0})) == "undecided"
    assert verdict(paired_difference({0: 1.0}, {0: 2.0})) == "undecided"
    assert verdict(Interval(math.nan, math.nan, math.nan, 0)) == "undecided"


def test_bad_level_is_named():
    with pytest.raises(ValueError, match="level = 1.5"):
        mean_interval([1.0, 2.0], level=1.5)


def test_family_level_is_bonferroni():
    assert family_level(1) == LEVEL
    # 1 - 0.95 is not 0.05 in binary: equal to rounding
    assert family_level(12) == pytest.approx(1.0 - 0.05 / 12, rel=1e-15)
    assert family_level(4, level=0.9) == pytest.approx(0.975)
    for bad in (0, -3, 2.0, True, "6", None):
        with pytest.raises(ValueError, match=f"family size m = {bad!r}: allowed is an integer"):
            family_level(bad)
    with pytest.raises(ValueError, match="level = 1.5"):
        family_level(2, level=1.5)
