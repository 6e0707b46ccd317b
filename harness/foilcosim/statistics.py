"""Intervals of seed means and of paired differences: the statistics that decide claims.

A cell of a study (one controller, scenario, angle, ...) is run over seeds; the seed decides the
waves, the coefficient perturbation and the sensor noise, so two controllers run on the same seed
meet the same sea and the same noise. Two summaries (docs/decisions.md, "Statistics that decide"):

- :func:`mean_interval`: the mean of a cell over its seeds and its two-sided Student-t interval,
  mean +- t_{1-a/2, n-1} s / sqrt(n), s the sample standard deviation (n - 1 in the denominator);
- :func:`paired_difference`: the same interval for the per-seed differences a_i - b_i over the
  seeds both cells have (finite values in both), so the seed-to-seed spread that both share (a
  rough sea is rough for every controller) cancels.

A claim "a is smaller than b" is decided by :func:`verdict`: 'a < b' if the whole interval of
a - b is below 0, 'a > b' if above, 'undecided' if it contains 0 or fewer than 2 pairs exist.
Non-finite values (a run that lost control has NaN metrics) are left out and counted apart.

:func:`family_level` is the Bonferroni level 1 - (1 - LEVEL)/m at which a claim over m cells
tests each cell's FALSE side (any cell FALSE makes the claim FALSE: a union of m tests).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from scipy.stats import t as student_t

__all__ = ["LEVEL", "Interval", "family_level", "mean_interval", "paired_difference",
           "verdict"]

LEVEL = 0.95
"""Two-sided confidence level of every interval in the tables and claims."""


@dataclass(frozen=True)
class Interval:
    """Mean of n finite values and its two-sided ``level`` interval [low, high].

    ``low`` = ``high`` = NaN when n < 2 (no spread to estimate); ``dropped`` counts the
    non-finite values left out.
    """

    mean: float
    low: float
    high: float
    n: int
    dropped: int = 0
    level: float = LEVEL

    @property
    def half_width(self) -> float:
        return 0.5 * (self.high - self.low)

    @property
    def relative_half_width(self) -> float:
        """Half-width / |mean| (NaN for a zero or undefined mean)."""
        return self.half_width / abs(self.mean) if self.mean else math.nan

    def excludes_zero(self) -> bool:
        return self.n >= 2 and (self.low > 0.0 or self.high < 0.0)

    def text(self, scale: float = 1.0, digits: int = 3) -> str:
        """'mean [low, high]' with each number times ``scale`` to ``digits`` significant digits."""
        if self.n == 0:
            return "-"
        m = f"{self.mean * scale:.{digits}g}"
        if self.n < 2:
            return f"{m} (n=1)"
        return f"{m} [{self.low * scale:.{digits}g}, {self.high * scale:.{digits}g}]"


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise ValueError(f"statistics: level = {level!r}: allowed range is (0, 1)")


def family_level(m: int, level: float = LEVEL) -> float:
    """Bonferroni level 1 - (1 - level)/m of each of m tests whose union decides one statement.

    A claim over m cells is FALSE if any cell's interval lies above 0: m two-sided tests at this
    level keep the chance of a FALSE by chance at most 1 - level under any dependence between
    the cells (they share seeds). m = 1 gives ``level``; m must be an integer >= 1.
    """
    _check_level(level)
    if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1:
        raise ValueError(f"statistics: family size m = {m!r}: allowed is an integer >= 1")
    return 1.0 - (1.0 - level) / m


def mean_interval(values: Iterable[float], level: float = LEVEL) -> Interval:
    """Student-t interval of the mean of the finite ``values`` (NaN and inf left out)."""
    _check_level(level)
    raw = [float(v) for v in values]
    x = [v for v in raw if math.isfinite(v)]
    n, dropped = len(x), len(raw) - len(x)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0, dropped, level)
    mean = math.fsum(x) / n
    if n < 2:
        return Interval(mean, math.nan, math.nan, 1, dropped, level)
    s = math.sqrt(math.fsum((v - mean) ** 2 for v in x) / (n - 1))
    half = float(student_t.ppf(0.5 + 0.5 * level, n - 1)) * s / math.sqrt(n)
    return Interval(mean, mean - half, mean + half, n, dropped, level)


def paired_difference(a: Mapping, b: Mapping, level: float = LEVEL) -> Interval:
    """Interval of mean(a[k] - b[k]) over the keys (seeds) of both with finite values in both.

    ``dropped`` counts the common keys left out because a value was not finite; keys in only
    one mapping are not pairs and are not counted.
    """
    common = [k for k in a if k in b]
    diffs = [float(a[k]) - float(b[k]) for k in common]
    return mean_interval(diffs, level)


def verdict(diff: Interval) -> str:
    """'a < b', 'a > b' or 'undecided' from the interval of a - b (see the module docstring)."""
    if not diff.excludes_zero():
        return "undecided"
    return "a < b" if diff.high < 0.0 else "a > b"
