"""Metrics of one closed-loop run: the single definition used by every runner.

The in-process loop (:func:`foilsim.closed_loop.metrics`), the FMI master's streaming observer
(``foilcosim.observers.RunningMetrics``), the studies and the campaigns
(``foilcosim.studies.case_metrics``) all compute their metrics here, through one accumulator,
:class:`MetricAccumulator`, fed with blocks of samples:

- batch (:func:`batch_metrics`): a whole record, cut into blocks of :data:`BLOCK` samples from
  its first sample;
- streaming: the observer buffers :data:`BLOCK` samples and feeds each full buffer (and the
  last partial one), so its memory does not depend on the run length.

Both cut the record at the same sample indices, so they give the same bits. A block's sums are
:func:`math.fsum` (exactly rounded, independent of order and of the CPU); the block sums are
added in block order. Everything else is numpy ELEMENTWISE arithmetic (- * / abs, exactly
rounded on any SIMD), comparisons and max, so a metric's bits depend on its inputs only.

Signals (true states, never the measured ones) are read by ROLE through a :class:`Signals`
mapping role -> record column; :data:`IN_PROCESS` names the columns of
:func:`foilsim.closed_loop.run_closed_loop`, the FMI side passes its system's names.

Window: t >= window_start (``n`` samples, times compared with :data:`TIME_TOL`). Errors
e_z = z - z_ref [m], e_theta = (theta - theta_ref) * 180/pi [deg]. The catalogue
:data:`METRICS` gives every metric's name, unit and definition; paper eq (38) is
E_RMSE = sqrt(mean(e^2)), E_avg = mean(|e|).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BLOCK", "IN_PROCESS", "METRICS", "TIME_TOL", "MetricAccumulator", "MetricSettings",
    "Signals", "batch_metrics", "convergence_time", "lost_control_metrics", "metric_names",
]

BLOCK = 4096
"""Samples per accumulator block (streaming buffer size; batch records are cut the same way)."""
TIME_TOL = 1e-9
"""[s] tolerance of every window comparison t >= t_w (sample times are k h, h >= 1e-6 s)."""
LIMITED_TOL = 1e-12
"""[rad] |cmd - flap| above this counts as limited (the servo did not apply the command)."""
RAD2DEG = 180.0 / math.pi

METRICS: dict[str, tuple[str, str]] = {
    "heave_rmse": ("m", "sqrt(mean(e_z^2)) over the window (paper eq 38, E_RMSE)"),
    "heave_mean_abs": ("m", "mean(|e_z|) over the window (paper eq 38, E_avg)"),
    "pitch_rmse": ("deg", "sqrt(mean(e_theta^2)) over the window (paper eq 38)"),
    "pitch_mean_abs": ("deg", "mean(|e_theta|) over the window (paper eq 38)"),
    "flap_fore_rms": ("deg", "sqrt(mean(delta_fore^2)), applied fore flap, over the window"),
    "flap_aft_rms": ("deg", "sqrt(mean(delta_aft^2)), applied aft flap, over the window"),
    "flap_fore_max": ("deg", "max |delta_fore| over the window"),
    "flap_aft_max": ("deg", "max |delta_aft| over the window"),
    "flap_max": ("deg", "max of flap_fore_max and flap_aft_max"),
    "flap_fore_rate_rms": ("deg/s", "sqrt(mean(r^2)), r = (delta_{k+1} - delta_k)/h over the "
                           "n - 1 pairs of consecutive window samples (chattering measure)"),
    "flap_aft_rate_rms": ("deg/s", "as flap_fore_rate_rms, aft flap"),
    "flap_rate_rms": ("deg/s", "RMS flap rate over both flaps (the 2 (n - 1) rates)"),
    "sat_fore": ("1", "fraction of window samples with the actuator's saturated_fore flag set"),
    "sat_aft": ("1", "fraction of window samples with the actuator's saturated_aft flag set"),
    "limited_fraction": ("1", "fraction of window samples where |cmd - flap| > 1e-12 rad on "
                         "either flap (the servo did not apply the command)"),
    "n_samples": ("1", "number n of samples in the window"),
    "obs_force_rmse": ("m/s2", "sqrt(mean((dist_z - dhat_z)^2)) of the in-loop observer"),
    "obs_force_mean_abs": ("m/s2", "mean(|dist_z - dhat_z|) of the in-loop observer"),
    "obs_moment_rmse": ("rad/s2", "sqrt(mean((dist_theta - dhat_theta)^2)), in-loop observer"),
    "obs_moment_mean_abs": ("rad/s2", "mean(|dist_theta - dhat_theta|), in-loop observer"),
    "est_z_rmse": ("m", "sqrt(mean((z_seen - z)^2)): error of the heave the observer and the "
                   "controller read (estimate, measurement or, ideal, the true state)"),
    "est_theta_rmse": ("deg", "as est_z_rmse, pitch"),
    "est_z_dot_rmse": ("m/s", "as est_z_rmse, heave rate z_dot"),
    "est_theta_dot_rmse": ("deg/s", "as est_z_rmse, pitch rate"),
    "zone_ec_z": ("1", "fraction of window samples with |e1_z| < e_c of the heave channel (e1 = "
                  "what the controller sees - reference): the terminal term acts linearly"),
    "zone_ec_theta": ("1", "as zone_ec_z, pitch channel"),
    "zone_eps_z": ("1", "fraction of window samples with |s_z| < the heave eps (reaching law "
                   "linear)"),
    "zone_eps_theta": ("1", "as zone_eps_z, pitch channel"),
    "settle_time": ("s", "tracking: time after t_s from which |e_z| <= 5 % of the step height "
                    "holds to the end (NaN: outside at the end; 0: never outside)"),
    "settle_time_2pct": ("s", "as settle_time, band 2 % of the step height"),
    "reach_time": ("s", "tracking: 0 if |e_z| <= band on [t_s, t_s + delay]; else time after "
                   "t_s of the first sample at or after t_s + delay with |e_z| <= band"),
    "track_rmse": ("m", "tracking: sqrt(mean(e_z^2)) over t >= t_s + track_delay"),
    "peak_error": ("m", "tracking: max |e_z| over t >= t_s"),
    "lost_control_time": ("s", "time at which the plant left its envelope (PlantDiverged.time); "
                          "only lost runs have it"),
}
"""name -> (unit, definition) of every metric."""
_OBSERVER_METRICS = ("force_rmse", "force_mean_abs", "moment_rmse", "moment_mean_abs")
_TRACKING_METRICS = ("reach_time", "track_rmse", "peak_error")
_ESTIMATED = ("z", "theta", "z_dot", "theta_dot")
"""The states whose estimation error est_<state>_rmse is (angles in deg)."""
_REQUIRED = ("time", "z", "z_ref", "theta", "theta_ref", "flap_fore", "flap_aft")


@dataclass(frozen=True)
class Signals:
    """Record column of each role the metrics read (None: not recorded, its metrics are NaN).

    ``observers``: (metric prefix, dhat_z column, dhat_theta column) per disturbance observer;
    prefix 'obs' is the in-loop one. ``seen_z``, ``seen_theta``: what the controller sees (the
    zone fractions); ``s_z``, ``s_theta``: its sliding variables; ``est_*``: the four states the
    observer and the controller read, against the true ``z``, ``theta``, ``z_dot``,
    ``theta_dot`` (the est_*_rmse metrics).
    """

    time: str = "time"
    z: str = "z"
    z_ref: str = "z_ref"
    theta: str = "theta"
    theta_ref: str = "theta_ref"
    flap_fore: str = "flap_fore"
    flap_aft: str = "flap_aft"
    cmd_fore: str | None = "cmd_fore"
    cmd_aft: str | None = "cmd_aft"
    saturated_fore: str | None = None
    saturated_aft: str | None = None
    dist_z: str | None = "dist_z"
    dist_theta: str | None = "dist_theta"
    observers: tuple = (("obs", "dhat_z", "dhat_theta"),)
    seen_z: str | None = None
    seen_theta: str | None = None
    s_z: str | None = "s_z"
    s_theta: str | None = "s_theta"
    z_dot: str | None = "z_dot"
    theta_dot: str | None = "theta_dot"
    est_z: str | None = "z_est"
    est_theta: str | None = "theta_est"
    est_z_dot: str | None = "z_dot_est"
    est_theta_dot: str | None = "theta_dot_est"

    def columns(self) -> dict[str, str | None]:
        """role -> column name of every role (observer roles are '<prefix>.dhat_z', ...)."""
        out = {k: getattr(self, k) for k in (
            "time", "z", "z_ref", "theta", "theta_ref", "flap_fore", "flap_aft", "cmd_fore",
            "cmd_aft", "saturated_fore", "saturated_aft", "dist_z", "dist_theta", "seen_z",
            "seen_theta", "s_z", "s_theta", "z_dot", "theta_dot",
            *(f"est_{c}" for c in _ESTIMATED))}
        for prefix, dz, dt in self.observers:
            out[f"{prefix}.dhat_z"], out[f"{prefix}.dhat_theta"] = dz, dt
        return out


IN_PROCESS = Signals()
"""The columns of :func:`foilsim.closed_loop.run_closed_loop` (its :data:`RESULT_KEYS`)."""


@dataclass(frozen=True)
class MetricSettings:
    """Windows and bands of the metrics (each: unit, meaning).

    Attributes
    ----------
    window_start : float
        [s] the metric window is t >= window_start.
    step_time : float or None
        [s] tracking: time t_s of the reference step; None = regulation (no tracking metrics).
    settle_bands : mapping
        Settling-time metric name -> band on |e_z| [m].
    reach_band : float
        [m] band of ``reach_time``.
    reach_delay : float
        [s] the reaching time counts from t_s + reach_delay.
    track_delay : float
        [s] ``track_rmse`` is over t >= t_s + track_delay.
    zone_thresholds : tuple or None
        ((e_c heave [m], e_c pitch [rad]), (eps heave, eps pitch) [units of S]) of the
        controller, per channel (``ControllerGains.terminal_eps_pair``, ``eps_pair``): the zone
        fractions; None = not computed.
    """

    window_start: float = 0.0
    step_time: float | None = None
    settle_bands: Mapping[str, float] = field(default_factory=dict)
    reach_band: float = 0.01
    reach_delay: float = 0.3
    track_delay: float = 5.0
    zone_thresholds: tuple | None = None


def _fsum(x: np.ndarray) -> float:
    return math.fsum(x.tolist())


def _ratio(num: float, den: int) -> float:
    return num / den if den else math.nan


def _root(num: float, den: int) -> float:
    return math.sqrt(num / den) if den else math.nan


class _Settling:
    """Last entry into |e| <= band, over the samples fed (block by block), lasting to the end."""

    def __init__(self, band: float):
        self.band = band
        self.seen = False           # any sample fed
        self.outside_seen = False
        self.pending = False        # the last sample fed was outside
        self.t_enter = math.nan     # time of the sample after the last outside one

    def add(self, t: np.ndarray, e: np.ndarray) -> None:
        if t.size == 0:
            return
        self.seen = True
        idx = np.flatnonzero(np.abs(e) > self.band)
        if idx.size:
            self.outside_seen = True
            last = int(idx[-1])
            self.pending = last == t.size - 1
            if not self.pending:
                self.t_enter = float(t[last + 1])
        elif self.pending:
            self.t_enter, self.pending = float(t[0]), False

    def value(self, t0: float) -> float:
        """t_enter - t0; 0 if never outside; inf if outside at the end; NaN if no sample."""
        if not self.seen:
            return math.nan
        if self.pending:
            return math.inf
        return 0.0 if not self.outside_seen else self.t_enter - t0


class MetricAccumulator:
    """The metrics of :data:`METRICS`, accumulated over blocks of consecutive samples.

    Feed every sample of the record, in time order, from its first (the tracking metrics look
    before the window): ``add({role: 1-D array})`` with the roles of ``roles`` (the roles whose
    column is recorded), then :meth:`result`.
    """

    def __init__(self, settings: MetricSettings, roles: Sequence[str],
                 observers: Sequence[str] = ("obs",)):
        missing = [r for r in _REQUIRED if r not in roles]
        if missing:
            raise ValueError(f"metrics: signals {missing} are not recorded")
        self.settings = settings
        self.roles = frozenset(roles)
        self.observers = tuple(p for p in observers
                               if {f"{p}.dhat_z", f"{p}.dhat_theta", "dist_z",
                                   "dist_theta"} <= self.roles)
        self._all_observers = tuple(observers)
        self.sums: dict[str, float] = {}
        self.counts: dict[str, int] = {}
        self.maxima: dict[str, float] = {}
        self.t_first = self.h = None
        self._prev_flap = None        # last window sample of each flap [deg]
        s = settings
        self._settling = ({name: _Settling(b) for name, b in s.settle_bands.items()}
                          if s.step_time is not None else {})
        self._during_any, self._during_ok, self._reach = False, True, math.nan

    def _sum(self, key: str, x: np.ndarray) -> None:
        self.sums[key] = self.sums.get(key, 0.0) + _fsum(x)

    def _count(self, key: str, mask: np.ndarray) -> None:
        self.counts[key] = self.counts.get(key, 0) + int(np.count_nonzero(mask))

    def _max(self, key: str, x: np.ndarray) -> None:
        if x.size:
            self.maxima[key] = max(self.maxima.get(key, 0.0), float(np.max(x)))

    def add(self, block: Mapping[str, np.ndarray]) -> None:
        """Feed the next consecutive samples (every array the same length)."""
        t = np.asarray(block["time"], dtype=float)
        if t.size == 0:
            return
        if self.t_first is None:
            self.t_first = float(t[0])
            if t.size > 1:
                self.h = float(t[1]) - self.t_first
        elif self.h is None:
            self.h = float(t[0]) - self.t_first
        ez = block["z"] - block["z_ref"]
        if self.settings.step_time is not None:
            self._tracking(t, ez)
        w = t >= self.settings.window_start - TIME_TOL
        if not w.any():
            return
        self._count("n", w)
        ezw = ez[w]
        etw = (block["theta"][w] - block["theta_ref"][w]) * RAD2DEG
        for key, e in (("heave", ezw), ("pitch", etw)):
            self._sum(f"{key}2", e * e)
            self._sum(f"{key}1", np.abs(e))
        self._flaps(block, w)
        self._observers(block, w)
        self._estimates(block, w)
        if self.settings.zone_thresholds is not None:
            self._zones(block, w)

    def _flaps(self, block, w) -> None:
        flaps = [block[f"flap_{side}"][w] * RAD2DEG for side in ("fore", "aft")]
        prev = self._prev_flap
        for side, f in zip(("fore", "aft"), flaps, strict=True):
            self._sum(f"flap_{side}2", f * f)
            self._max(f"flap_{side}", np.abs(f))
            if self.roles >= {f"saturated_{side}"}:
                self._count(f"sat_{side}", block[f"saturated_{side}"][w] != 0.0)
        # rates over consecutive window samples: the block's first one pairs with the last
        # window sample of the previous block
        n_rates = flaps[0].size - (prev is None)
        if n_rates > 0:
            for j, (side, f) in enumerate(zip(("fore", "aft"), flaps, strict=True)):
                seq = f if prev is None else np.concatenate(([prev[j]], f))
                r = (seq[1:] - seq[:-1]) / self.h
                self._sum(f"rate_{side}2", r * r)
            self.counts["rate"] = self.counts.get("rate", 0) + n_rates
        self._prev_flap = (float(flaps[0][-1]), float(flaps[1][-1]))
        if self.roles >= {"cmd_fore", "cmd_aft"}:
            limited = np.zeros(int(np.count_nonzero(w)), dtype=bool)
            for side in ("fore", "aft"):
                limited |= np.abs(block[f"cmd_{side}"][w] - block[f"flap_{side}"][w]) > (
                    LIMITED_TOL)
            self._count("limited", limited)

    def _observers(self, block, w) -> None:
        for p in self.observers:
            for label, dist in (("force", "z"), ("moment", "theta")):
                e = block[f"dist_{dist}"][w] - block[f"{p}.dhat_{dist}"][w]
                self._sum(f"{p}.{label}2", e * e)
                self._sum(f"{p}.{label}1", np.abs(e))

    def _estimates(self, block, w) -> None:
        for c in _ESTIMATED:
            if {c, f"est_{c}"} <= self.roles:
                e = block[f"est_{c}"][w] - block[c][w]
                if c.startswith("theta"):
                    e = e * RAD2DEG
                self._sum(f"est_{c}2", e * e)

    def _zones(self, block, w) -> None:
        ec, eps = self.settings.zone_thresholds
        for i, (chan, ref) in enumerate((("z", "z_ref"), ("theta", "theta_ref"))):
            if f"seen_{chan}" in self.roles:
                e = block[f"seen_{chan}"][w] - block[ref][w]
                self._count(f"zone_ec_{chan}", np.abs(e) < ec[i])
            if f"s_{chan}" in self.roles:
                self._count(f"zone_eps_{chan}", np.abs(block[f"s_{chan}"][w]) < eps[i])

    def _tracking(self, t: np.ndarray, ez: np.ndarray) -> None:
        s = self.settings
        ts = s.step_time
        after = t >= ts - TIME_TOL
        for settling in self._settling.values():
            settling.add(t[after], ez[after])
        self._max("peak", np.abs(ez[after]))
        inside = np.abs(ez) <= s.reach_band
        during = after & (t <= ts + s.reach_delay + TIME_TOL)
        if during.any():
            self._during_any = True
            self._during_ok = self._during_ok and bool(np.all(inside[during]))
        if math.isnan(self._reach):
            idx = np.flatnonzero((t >= ts + s.reach_delay - TIME_TOL) & inside)
            if idx.size:
                self._reach = float(t[idx[0]]) - ts
        post = t >= ts + s.track_delay - TIME_TOL
        self._sum("track2", ez[post] * ez[post])
        self._count("track", post)

    def result(self) -> dict[str, float]:
        """Every metric of :func:`metric_names` for these settings (NaN where undefined)."""
        n = self.counts.get("n", 0)
        s, c = self.sums, self.counts
        m = {"heave_rmse": _root(s.get("heave2", 0.0), n),
             "heave_mean_abs": _ratio(s.get("heave1", 0.0), n),
             "pitch_rmse": _root(s.get("pitch2", 0.0), n),
             "pitch_mean_abs": _ratio(s.get("pitch1", 0.0), n)}
        nr = c.get("rate", 0)
        for side in ("fore", "aft"):
            m[f"flap_{side}_rms"] = _root(s.get(f"flap_{side}2", 0.0), n)
            m[f"flap_{side}_max"] = self.maxima.get(f"flap_{side}", math.nan)
            m[f"flap_{side}_rate_rms"] = _root(s.get(f"rate_{side}2", 0.0), nr)
            m[f"sat_{side}"] = (_ratio(c.get(f"sat_{side}", 0), n)
                                if f"saturated_{side}" in self.roles else math.nan)
        m["flap_max"] = max(m["flap_fore_max"], m["flap_aft_max"]) if n else math.nan
        m["flap_rate_rms"] = _root(s.get("rate_fore2", 0.0) + s.get("rate_aft2", 0.0), 2 * nr)
        m["limited_fraction"] = (_ratio(c.get("limited", 0), n)
                                 if {"cmd_fore", "cmd_aft"} <= self.roles else math.nan)
        m["n_samples"] = float(n)
        for p in self._all_observers:
            found = p in self.observers
            for label in ("force", "moment"):
                m[f"{p}_{label}_rmse"] = _root(s.get(f"{p}.{label}2", 0.0), n) if found else (
                    math.nan)
                m[f"{p}_{label}_mean_abs"] = (_ratio(s.get(f"{p}.{label}1", 0.0), n) if found
                                              else math.nan)
        for state in _ESTIMATED:
            m[f"est_{state}_rmse"] = (_root(s.get(f"est_{state}2", 0.0), n)
                                      if {state, f"est_{state}"} <= self.roles else math.nan)
        if self.settings.zone_thresholds is not None:
            for zone in ("ec", "eps"):
                for chan in ("z", "theta"):
                    role = f"seen_{chan}" if zone == "ec" else f"s_{chan}"
                    m[f"zone_{zone}_{chan}"] = (_ratio(c.get(f"zone_{zone}_{chan}", 0), n)
                                                if role in self.roles else math.nan)
        if self.settings.step_time is not None:
            self._tracking_result(m)
        return m

    def _tracking_result(self, m: dict) -> None:
        ts = self.settings.step_time
        for name, settling in self._settling.items():
            v = settling.value(ts)
            m[name] = v if math.isfinite(v) else math.nan
        m["reach_time"] = 0.0 if (self._during_any and self._during_ok) else self._reach
        m["track_rmse"] = _root(self.sums.get("track2", 0.0), self.counts.get("track", 0))
        m["peak_error"] = self.maxima.get("peak", math.nan)


def _roles(signals: Signals, data) -> dict[str, str]:
    """role -> column of the roles whose column ``data`` has (a mapping or a structured array)."""
    available = set(data.dtype.names) if hasattr(data, "dtype") else set(data)
    return {r: c for r, c in signals.columns().items() if c is not None and c in available}


def batch_metrics(data: Mapping[str, np.ndarray], settings: MetricSettings,
                  signals: Signals = IN_PROCESS) -> dict[str, float]:
    """The metrics of a whole record (``data``: column -> array, or a structured array such as
    ``foilcosim.observers.read_csv`` gives), fed to one accumulator in :data:`BLOCK` blocks."""
    roles = _roles(signals, data)
    acc = MetricAccumulator(settings, tuple(roles), [p for p, _, _ in signals.observers])
    cols = {r: np.asarray(data[c], dtype=float) for r, c in roles.items()}
    n = cols["time"].shape[0]
    for i in range(0, n, BLOCK):
        acc.add({r: a[i:i + BLOCK] for r, a in cols.items()})
    return acc.result()


def metric_names(observers: Sequence[str] = ("obs",), tracking: bool = False,
                 zones: bool = True) -> list[str]:
    """The names :class:`MetricAccumulator` returns for these settings (catalogue order)."""
    skip = set() if zones else {k for k in METRICS if k.startswith("zone_")}
    if not tracking:
        skip |= {"settle_time", "settle_time_2pct", *_TRACKING_METRICS}
    skip |= {"lost_control_time", *(f"obs_{k}" for k in _OBSERVER_METRICS)}
    names = [k for k in METRICS if k not in skip]
    for p in observers:
        names += [f"{p}_{k}" for k in _OBSERVER_METRICS]
    return names


def lost_control_metrics(names: Sequence[str], time: float) -> dict[str, float]:
    """A lost run's metrics: NaN for ``names`` and ``lost_control_time`` = time [s]."""
    return {**dict.fromkeys(names, math.nan), "lost_control_time": float(time)}


def convergence_time(time, y, y_final: float, t_step: float, step_height: float,
                     band: float = 0.05) -> float:
    """Settling time of a step response: from t_step to the last entry into the band.

    The band is |y - y_final| <= band * |step_height| (default 5 % of the step height, e.g.
    0.01 m for the paper's 0.2 m tanh step from -0.1 to +0.1 m). Returns t_c - t_step, where t_c
    is the earliest sample time >= t_step after which y stays in the band up to the end of the
    record; inf if y is outside the band at the last sample; 0 if it never leaves the band.

    Parameters
    ----------
    time, y : array_like
        Sampled response.
    y_final : float
        Value after the step (the reference's final value).
    t_step : float
        Step time (centre of the tanh step) [s].
    step_height : float
        Height of the step (2 A for A tanh(.)), nonzero.
    band : float
        Relative band, in (0, 1).
    """
    if not (math.isfinite(step_height) and step_height != 0.0):
        raise ValueError(f"convergence_time: step_height = {step_height!r}: must be nonzero")
    if not 0.0 < band < 1.0:
        raise ValueError(f"convergence_time: band = {band!r}: allowed range is (0, 1)")
    t = np.asarray(time, dtype=float)
    e = np.asarray(y, dtype=float) - y_final
    after = t >= t_step - TIME_TOL
    settling = _Settling(band * abs(step_height))
    settling.add(t[after], e[after])
    return math.inf if not settling.seen else settling.value(t_step)
