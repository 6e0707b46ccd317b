"""The metrics of one FMI run: :mod:`foilsim.metrics` on the standard system's records.

Every metric is defined once, in :mod:`foilsim.metrics` (name, unit, definition); this module
only says which recorded columns they read (:data:`SYSTEM_SIGNALS`, the closed-loop system of
:mod:`foilcosim.system`, plus a case's extra observers and what its controller sees) and which
windows and bands a :class:`~foilcosim.studies.cases.Case` asks for (:func:`case_settings`).
The streaming observer (:class:`foilcosim.observers.RunningMetrics`) uses the same two.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from foilcosim.observers import SYSTEM_SIGNALS
from foilcosim.studies.cases import Case, ControllerView
from foilcosim.studies.parameters import (
    TRACKING_AMPLITUDE,
    TRACKING_BAND_FRACTION,
    TRACKING_BANDS,
    TRACKING_WIDTH,
)
from foilsim.metrics import (
    MetricSettings,
    Signals,
    batch_metrics,
    convergence_time,
    lost_control_metrics,
    metric_names,
)

__all__ = [
    "SYSTEM_SIGNALS", "case_metrics", "case_settings", "case_signals", "convergence_time",
    "lost_metrics", "nan_metrics", "reaching_time", "rms", "settling_time",
]

REACH_DELAY = 3 * TRACKING_WIDTH
"""[s] the reaching time counts from t_s + 3 w = t_s + 0.3 s (the tanh reference has done
99.5 % of its step, so a sample before the craft has moved does not count)."""
TRACK_DELAY = 5.0
"""[s] ``track_rmse`` is over t >= t_s + 5 s (after the transient of the step)."""


def case_signals(case: Case, view: ControllerView | None = None,
                 signals: Signals = SYSTEM_SIGNALS) -> Signals:
    """The columns a case's metrics read: ``signals`` plus its extra observers (and, with a
    ``view``, what its controller sees)."""
    extra = tuple((n, f"{n}.dhat_z", f"{n}.dhat_theta") for n, _ in case.extra_observers)
    seen = {} if view is None else {"seen_z": view.z, "seen_theta": view.theta}
    return dataclasses.replace(signals, observers=signals.observers + extra, **seen)


def case_settings(case: Case, view: ControllerView | None = None) -> MetricSettings:
    """The windows and bands of a case: t >= window_start; tracking bands a fraction of the
    0.2 m step (:data:`~foilcosim.studies.parameters.TRACKING_BANDS`)."""
    height = 2 * TRACKING_AMPLITUDE
    return MetricSettings(
        window_start=case.window_start, step_time=case.step_time,
        settle_bands={k: f * height for k, f in TRACKING_BANDS.items()},
        reach_band=TRACKING_BAND_FRACTION * height, reach_delay=REACH_DELAY,
        track_delay=TRACK_DELAY,
        zone_thresholds=None if view is None else (view.terminal_eps, view.eps))


def case_metrics(case: Case, data: Mapping[str, np.ndarray],
                 view: ControllerView | None = None) -> dict[str, float]:
    """The metrics of one recorded run (:data:`foilsim.metrics.METRICS`; the zone fractions
    with a ``view``, the tracking ones for a tracking case). Errors are those of the TRUE
    states (plant outputs), whatever the controller sees."""
    return batch_metrics(data, case_settings(case, view), case_signals(case, view))


def nan_metrics(case: Case) -> dict[str, float]:
    """Every metric name of a case's runs, NaN (a failed run)."""
    observers = ["obs", *(n for n, _ in case.extra_observers)]
    return dict.fromkeys(metric_names(observers, case.step_time is not None), math.nan)


def lost_metrics(case: Case, time: float) -> dict[str, float]:
    """A run that lost control at ``time`` [s]: NaN metrics and ``lost_control_time``."""
    return lost_control_metrics(list(nan_metrics(case)), time)


# --- the tracking metrics on one error signal (figures, tests) -------------------------------
def rms(x: np.ndarray) -> float:
    """Root mean square sqrt(mean(x^2)) (paper eq 38, E_RMSE), an exactly rounded sum; NaN for
    an empty array."""
    x = np.asarray(x, dtype=float)
    return math.sqrt(math.fsum((x * x).tolist()) / x.size) if x.size else math.nan


def _error_metrics(t, e, t_step: float, **settings) -> dict[str, float]:
    t = np.asarray(t, dtype=float)
    zero = np.zeros_like(t)
    data = {"time": t, "z": np.asarray(e, dtype=float), "z_ref": zero, "theta": zero,
            "theta_ref": zero, "flap_fore": zero, "flap_aft": zero}
    return batch_metrics(data, MetricSettings(window_start=float(t[0]), step_time=t_step,
                                              **settings), Signals(observers=()))


def settling_time(t: np.ndarray, e: np.ndarray, t_step: float, band: float) -> float:
    """Time from `t_step` until |e| stays <= band to the end of the record [s] (NaN: never);
    ``settle_time`` of :mod:`foilsim.metrics` on one error signal."""
    return _error_metrics(t, e, t_step, settle_bands={"s": band})["s"]


def reaching_time(t: np.ndarray, e: np.ndarray, t_step: float, band: float,
                  delay: float = REACH_DELAY) -> float:
    """``reach_time`` of :mod:`foilsim.metrics` on one error signal [s] (NaN: never)."""
    return _error_metrics(t, e, t_step, reach_band=band, reach_delay=delay)["reach_time"]

