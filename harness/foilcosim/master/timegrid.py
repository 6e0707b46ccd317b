"""The master's integer time base: t_k = t0 + k h with integer k, never accumulated.

A run to t_stop takes n = round((t_stop - t0)/h) steps and requires
|n h - (t_stop - t0)| <= TIME_TOLERANCE max(|t_stop - t0|, h). Times in s.
"""

from __future__ import annotations

import math
import numbers

from .errors import ConfigurationError

__all__ = ["TIME_TOLERANCE", "steps_between", "check_step_size", "check_start_time"]

TIME_TOLERANCE = 1e-9
"""Relative tolerance of the stop time against t0 + n h (see :func:`steps_between`)."""


def steps_between(start_time: float, stop_time: float, step_size: float) -> int:
    """Number of macro steps n with t0 + n h = t_stop.

    Parameters
    ----------
    start_time, stop_time, step_size : float
        [s]; ``step_size > 0``.

    Returns
    -------
    int
        n = round((t_stop - t0)/h).

    Raises
    ------
    ConfigurationError
        If t_stop < t0 or t_stop - t0 is not n h within ``TIME_TOLERANCE`` relative.
    """
    span = stop_time - start_time
    if not (math.isfinite(span) and span >= 0):
        raise ConfigurationError(
            f"stop time {stop_time!r} s: must be finite and >= the start time {start_time!r} s"
        )
    n = round(span / step_size)
    if abs(n * step_size - span) > TIME_TOLERANCE * max(abs(span), step_size):
        raise ConfigurationError(
            f"stop time {stop_time!r} s: stop - start = {span!r} s is not an integer multiple of "
            f"the step {step_size!r} s (nearest: {n} steps = {start_time + n * step_size!r} s; "
            f"relative tolerance {TIME_TOLERANCE})"
        )
    return n


def check_step_size(h) -> float:
    """The macro step `h` [s] as a float; ConfigurationError unless a positive finite number
    (None: neither MasterOptions.step_size nor the SSD's OSP baseStepSize is set)."""
    if h is None:
        raise ConfigurationError(
            "step size: neither MasterOptions.step_size nor the SSD's OSP baseStepSize is set"
        )
    if isinstance(h, bool) or not isinstance(h, numbers.Real) or not (
        math.isfinite(h) and h > 0
    ):
        raise ConfigurationError(f"step size {h!r}: a positive finite number of s is required")
    return float(h)


def check_start_time(t0) -> float:
    """The start time `t0` [s] as a float; ConfigurationError unless a finite number."""
    if isinstance(t0, bool) or not isinstance(t0, numbers.Real) or not math.isfinite(t0):
        raise ConfigurationError(f"start time {t0!r}: a finite number of s is required")
    return float(t0)
