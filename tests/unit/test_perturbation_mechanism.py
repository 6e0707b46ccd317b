"""Why TSMC's runs in 'physical' move with a 1e-12 m z0 (docs/decisions.md, "Why TSMC's runs
move in physical"): below one quantum of the pitch-rate sensor (0.01 deg/s) the difference of two
runs is not measured, and in TSMC's loop it grows like the open-loop craft's divergent heave
mode (+0.85 1/s at seed 0) until a quantized sample or the sign TSMC integrates differs; without
that quantizer, and in FOTSMC's loop (its disturbance observer), it stays at 1e-12 m.

In-process runs (foilsim.closed_loop), 'physical' by foilcosim.scenarios.loop_options, seed 0
(plant and sensor noise), 60 deg, Hs 1.5 m, 20 s: each pair differs only in plant.z0 (0, 1e-12 m).
"""

import dataclasses
import math

import numpy as np
import pytest

from foilcosim.scenarios import loop_options
from foilsim.closed_loop import run_closed_loop
from foilsim.plant import NOMINAL, linearize, perturbed_coefficients

STOP = 20.0  # [s]: seed 0's runs part at 18.485 s
Z0 = 1e-12  # [m], the perturbation study's z0
MEASURED = ("z_meas", "theta_meas", "z_dot_meas", "theta_dot_meas")  # SensorParameters order


def _pair(controller="tsmc", sensor=None):
    def run(z0):
        params = {"plant": {"seed": 0, "z0": z0}, "sensor": {"seed": 0, **(sensor or {})}}
        base = dataclasses.replace(loop_options("physical"), controller=controller,
                                   stop_time=STOP)
        return run_closed_loop(loop_options("physical", base, params))
    return run(0.0), run(Z0), loop_options("physical").sensor.quantization


@pytest.fixture(scope="module")
def tsmc_pair():
    return _pair()


def _first(mask):
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _peak(r, key, lo, hi):
    """max |a - b| of ``key`` over lo <= t < hi."""
    a, b = r[0], r[1]
    m = (a["time"] >= lo) & (a["time"] < hi)
    return float(np.abs(a[key][m] - b[key][m]).max())


def test_tsmc_difference_grows_at_the_open_loop_rate_with_no_decision_changed(tsmc_pair):
    a, b, quant = tsmc_pair
    channels = [c for c, q in zip(MEASURED, quant, strict=True) if q]
    k_q = _first(np.logical_or.reduce([a[c] != b[c] for c in channels]))
    k_s = _first((np.sign(a["s_z"]) != np.sign(b["s_z"]))
                 | (np.sign(a["s_theta"]) != np.sign(b["s_theta"])))
    assert k_q is not None and k_s is not None and k_s > k_q  # seed 0: 18.485 s, then 18.695 s
    # up to t* every quantized sample and every sign(s) is the same in both runs, yet |delta z|
    # grew from 1e-12 m by more than 1e6 (9.0e-6 m just before t*): no discrete decision did it
    assert abs(a["z"][k_q - 1] - b["z"][k_q - 1]) > 1e6 * Z0
    # smooth growth between 4 and 15 s at about the open-loop divergent pole (0.848 1/s at seed
    # 0; the fitted rate over seeds 0-2 is 0.74-0.96 1/s around poles 0.79-0.86 1/s, the closed
    # loop's start and the wave forcing bend it): within 0.6-1.3 1/s
    pole = max(np.linalg.eigvals(linearize(perturbed_coefficients(NOMINAL, 0.10, 0))[0]).real)
    rate = math.log(_peak(tsmc_pair, "z", 14.0, 15.0) / _peak(tsmc_pair, "z", 4.0, 5.0)) / 10.0
    assert 0.6 < rate < 1.3 and 0.8 < pole < 0.9


def test_tsmc_runs_part_at_one_quantized_sample(tsmc_pair):
    a, b, quant = tsmc_pair
    quanta = dict(zip(MEASURED, quant, strict=True))
    k_q = _first(np.logical_or.reduce([a[c] != b[c] for c, q in quanta.items() if q]))
    channel = next(c for c, q in quanta.items() if q and a[c][k_q] != b[c][k_q])
    true = channel.removesuffix("_meas")
    # the sample differs by whole quanta (one: 0.01 deg of theta at seed 0) while the true
    # state differs by less than 1 % of a quantum (4.9e-7 rad against 1.7e-4 rad)
    levels = abs(a[channel][k_q] - b[channel][k_q]) / quanta[channel]
    assert levels >= 1.0 - 1e-9 and abs(levels - round(levels)) < 1e-6
    assert abs(a[true][k_q] - b[true][k_q]) < 0.01 * quanta[channel]
    # in that one step TSMC's pitch surface difference jumps by > 100x (8.4e-7 -> 8.4e-4)
    d = np.abs(a["s_theta"] - b["s_theta"])
    assert d[k_q] > 100.0 * d[k_q - 1]


def test_without_the_pitch_rate_quantizer_the_difference_stays_at_1e12():
    # TSMC with quant_theta_dot = 0: |delta z| <= 3e-12 m over 20 s (growth <= 0.1 1/s over
    # seeds 0-2 at 30 s); 1e-11 leaves a factor 3 and is 1e6 below the quantized run's 9e-6
    a, b, _ = _pair(sensor={"quant_theta_dot": 0.0})
    assert np.abs(a["z"] - b["z"]).max() < 1e-11


def test_fotsmc_holds_the_difference_with_the_quantizers_on():
    # FOTSMC's disturbance observer feeds back what TSMC's integrated sign cannot: |delta z|
    # stays at the initial 1e-12 m (growth 0.00 1/s over seeds 0-2)
    a, b, _ = _pair(controller="fotsmc")
    assert np.abs(a["z"] - b["z"]).max() < 1e-11
