"""foilsim.metrics: the one definition of the run metrics, against closed forms.

Tolerances: the sums are exactly rounded (math.fsum), so what is left is the rounding of the
inputs (numpy's sin, the elementwise products) and of one division and one sqrt: a few ulp,
checked at 1e-14 relative unless a test says otherwise. Streaming and batch forms share one
accumulator and cut the record at the same samples, so they are compared bit for bit.
"""

import math

import numpy as np
import pytest

from foilsim.metrics import (
    BLOCK,
    IN_PROCESS,
    METRICS,
    MetricAccumulator,
    MetricSettings,
    Signals,
    batch_metrics,
    convergence_time,
    lost_control_metrics,
    metric_names,
)

H = 0.005
ULP = 1e-14  # a few roundings of inputs and results (module docstring)


def _record(t, **signals):
    zero = np.zeros_like(t)
    data = {k: zero for k in ("z", "z_ref", "theta", "theta_ref", "flap_fore", "flap_aft",
                              "cmd_fore", "cmd_aft", "dist_z", "dist_theta", "dhat_z",
                              "dhat_theta", "s_z", "s_theta")}
    data.update(time=t, **signals)
    return data


def test_rmse_of_a_sine_over_whole_periods():
    # N samples per period, P periods: sum over the grid of sin^2 = N P / 2 exactly (discrete
    # orthogonality), sum |sin| = P * 2 cot(pi / N) (N even): the closed forms of the sampled
    # sine, not of the continuous one, so only round-off separates them.
    n_per, periods, a = 400, 30, 0.03
    t = np.arange(n_per * periods) * H
    z = a * np.sin(2 * math.pi * np.arange(t.size) / n_per)
    m = batch_metrics(_record(t, z=z, theta=np.full_like(t, 0.01)), MetricSettings())
    assert m["n_samples"] == t.size
    assert m["heave_rmse"] == pytest.approx(a / math.sqrt(2.0), rel=ULP)
    assert m["heave_mean_abs"] == pytest.approx(a * 2 / n_per / math.tan(math.pi / n_per),
                                                rel=ULP)
    # constant pitch error of 0.01 rad: RMSE = mean |e| = 0.01 * 180/pi deg
    assert m["pitch_rmse"] == pytest.approx(0.01 * 180 / math.pi, rel=ULP)
    assert m["pitch_mean_abs"] == pytest.approx(0.01 * 180 / math.pi, rel=ULP)


def test_flap_metrics_of_a_ramp_and_the_limited_fraction():
    # flap = r t: rate r exactly (differences of a ramp, rounded once: 1e-12 relative as the
    # ramp's values are ~1e2 larger than its steps); RMS of r t over t_k = k h, k = 0..N-1 is
    # r h sqrt((N-1)(2N-1)/6)
    n, r = 2001, math.radians(2.0)
    t = np.arange(n) * H
    flap = r * t
    cmd = np.where(np.arange(n) % 4 == 0, flap + 1e-3, flap)  # every 4th sample limited
    m = batch_metrics(_record(t, flap_fore=flap, flap_aft=-flap, cmd_fore=cmd, cmd_aft=-flap),
                      MetricSettings())
    assert m["flap_fore_rate_rms"] == pytest.approx(2.0, rel=1e-12)
    assert m["flap_rate_rms"] == pytest.approx(2.0, rel=1e-12)
    rms = 2.0 * H * math.sqrt((n - 1) * (2 * n - 1) / 6)
    assert m["flap_fore_rms"] == pytest.approx(rms, rel=ULP)
    assert m["flap_aft_max"] == m["flap_max"] == pytest.approx(2.0 * (n - 1) * H, rel=ULP)
    assert m["limited_fraction"] == 501 / 2001  # counts: exact
    assert math.isnan(m["sat_fore"])  # no saturated flag recorded


def test_the_window_counts_samples_from_window_start_and_rates_within_it():
    t = np.arange(1000) * H
    flap = np.where(t < 2.0, 1.0, 0.0)  # a jump before the window: not a rate in it
    m = batch_metrics(_record(t, flap_fore=flap, z=np.where(t >= 2.0, 0.1, 5.0)),
                      MetricSettings(window_start=2.0))
    assert m["n_samples"] == 600
    assert m["heave_rmse"] == 0.1 and m["flap_fore_rate_rms"] == 0.0


def test_tracking_metrics_of_an_exponential_recovery():
    # e = 0.2 exp(-(t - ts)/tau) after the step: |e| <= b from t - ts = tau ln(0.2/b) on; the
    # first sample at or after the crossing is within one step above it
    ts, tau = 3.0, 0.7
    t = np.arange(0, 4001) * H
    e = np.where(t >= ts, 0.2 * np.exp(-(t - ts) / tau), 0.0)
    s = MetricSettings(step_time=ts, settle_bands={"a": 0.01, "b": 0.004}, reach_band=0.01,
                       reach_delay=0.3, track_delay=5.0)
    m = batch_metrics(_record(t, z=e), s)
    for name, band in (("a", 0.01), ("b", 0.004)):
        exact = tau * math.log(0.2 / band)
        assert exact <= m[name] < exact + H + 1e-12, name
    assert m["reach_time"] == m["a"]  # the first entry into the band is the last one here
    assert m["peak_error"] == 0.2
    late = e[t >= ts + 5.0 - 1e-9]
    assert m["track_rmse"] == pytest.approx(math.sqrt(np.mean(late * late)), rel=1e-12)


def test_convergence_time_is_inf_when_outside_at_the_end():
    t = np.arange(0, 1001) * H
    assert convergence_time(t, np.full_like(t, 1.0), 0.0, 1.0, 0.2) == math.inf
    assert convergence_time(t, np.zeros_like(t), 0.0, 1.0, 0.2) == 0.0


def test_streaming_blocks_give_the_bits_of_the_batch_form():
    # a record longer than 2 blocks, fed sample-sized chunks of BLOCK as the observer does
    rng = np.random.default_rng(1)
    n = 2 * BLOCK + 123
    t = np.arange(n) * H
    data = _record(t, **{k: rng.standard_normal(n) for k in (
        "z", "theta", "flap_fore", "flap_aft", "dhat_z", "dist_z", "s_z")})
    s = MetricSettings(window_start=1.0, step_time=12.0, settle_bands={"settle_time": 3.0})
    whole = batch_metrics(data, s)
    roles = {r: data[c] for r, c in IN_PROCESS.columns().items() if c in data}
    acc = MetricAccumulator(s, tuple(roles), ("obs",))
    for i in range(0, n, BLOCK):
        acc.add({r: v[i:i + BLOCK] for r, v in roles.items()})
    got = acc.result()
    assert {k: repr(v) for k, v in got.items()} == {k: repr(v) for k, v in whole.items()}
    # deterministic: a second evaluation gives the same bytes
    assert repr(batch_metrics(data, s)) == repr(whole)


def test_names_units_and_the_signal_mapping():
    m = batch_metrics(_record(np.arange(10) * H), MetricSettings())
    assert set(m) == set(metric_names(("obs",), tracking=False, zones=False))
    assert all(name in METRICS for name in m)
    # a custom mapping: the metrics read the columns it names, nothing hard-coded
    sig = Signals(time="T", z="Z", z_ref="R", theta="P", theta_ref="Q", flap_fore="F",
                  flap_aft="A", cmd_fore=None, cmd_aft=None, dist_z=None, dist_theta=None,
                  observers=(), s_z=None, s_theta=None)
    t = np.arange(100) * H
    data = {"T": t, "Z": np.full_like(t, 0.3), "R": np.full_like(t, 0.1), "P": t * 0,
            "Q": t * 0, "F": t * 0, "A": t * 0}
    got = batch_metrics(data, MetricSettings(), sig)
    assert got["heave_rmse"] == pytest.approx(0.2, rel=ULP)
    assert math.isnan(got["limited_fraction"])
    with pytest.raises(ValueError, match="not recorded"):
        batch_metrics({"T": t}, MetricSettings(), sig)
    assert IN_PROCESS.z == "z"
    # a structured array (a CSV record read back) gives the same bits as the dict of columns
    rec = np.zeros(t.size, dtype=[(k, "f8") for k in data])
    for k, v in data.items():
        rec[k] = v
    assert repr(batch_metrics(rec, MetricSettings(), sig)) == repr(got)


def test_lost_control_metrics_are_nan_with_the_time():
    names = metric_names(("obs",))
    m = lost_control_metrics(names, 12.5)
    assert m["lost_control_time"] == 12.5
    assert all(math.isnan(m[k]) for k in names)
