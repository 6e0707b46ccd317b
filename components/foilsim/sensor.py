"""Motion sensor of the FSHC: the measured y_m from the true y = (z, theta, z_dot, theta_dot).

What the controllers and the observer see is not the plant state but what the craft's motion
sensors report: a height sensor (sonar, radar or laser altimeter) for the heave z, an attitude
sensor (inclinometer / AHRS) for the pitch theta, and rate sensors (rate gyro; heave rate from the
height sensor fused with a vertical accelerometer) for z_dot and theta_dot. This module models,
per channel i in (z, theta, z_dot, theta_dot), in this order (docs/scenarios.md gives the values
of the ``physical`` scenario and their sources):

1. sample-and-hold at the channel's sampling period T_i = m_i h (m_i >= 1 whole host steps h):
   a new sample is taken at host ticks k = 0, m_i, 2 m_i, ...; between samples the output holds;
2. the raw sample  s_i,j = y_i(t_k) + b_i + sigma_i n_i,j  with a constant bias b_i and white
   Gaussian noise, n_i,j ~ N(0, 1) independent per sample and channel (seeded generator);
3. quantization  q_i,j = Q_i round(s_i,j / Q_i)  (round half to even; Q_i = 0: none), the
   resolution of the sensor's digital output;
4. transport delay of d_i whole samples (a ring buffer):  y_m,i = q_i,j-d_i  while sample j is
   the latest one. Before d_i samples exist the output is the first sample q_i,0 (the sensor was
   running before t0 with the craft in its initial state).

Units: z [m], theta [rad], z_dot [m/s], theta_dot [rad/s]; bias, noise std and quantization step
in the channel's unit; sampling period [s]; delay in samples (time delay d_i T_i). Signs as the
plant (docs/model.md section 2): z positive DOWN, theta positive BOW UP. A positive bias reads
the craft deeper / more bow-up than it is.

Host tick: one call of :meth:`MotionSensor.step` (one sample of the sensor FMU, one macro step
of the closed loop). The sensor keeps no clock: tick k is the k-th call, whatever its time stamp.

Pass-through guarantee: with zero noise, bias, quantization and delay and T_i = h (the defaults)
:meth:`MotionSensor.step` returns its input floats unchanged (no arithmetic at all), so adding
the sensor to a loop changes no result bit (tests/unit/test_sensor.py, tests/system). Stages
that are off are skipped, not evaluated with zero (y + 0.0 would turn -0.0 into +0.0). The noise
generator is drawn only when some sigma_i > 0: one standard normal 4-vector per tick at which
any channel samples, so the noise of a channel does not depend on the other channels' settings.

State (:meth:`MotionSensor.get_state`): the tick counter, per channel the ring buffer of the last
d_i + 1 quantized samples, and the noise generator's bit_generator state (PCG64), all
JSON-serialisable; set_state restores it bit for bit.

No filter or estimator is modelled before the controller (docs/scenarios.md, "Filtering"): the
sources found describe the sensor suites of FSHC autopilots but not their filters, and the
heave-rate channel z_dot stands for the output of whatever fusion the craft uses.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["CHANNELS", "UNITS", "MotionSensor", "SensorParameters"]

CHANNELS = ("z", "theta", "z_dot", "theta_dot")
"""Order of the four measured channels in every tuple of this module."""

UNITS = ("m", "rad", "m/s", "rad/s")
"""Units of the channels (and of their noise std, bias and quantization step)."""

COMPONENT = "MotionSensor"
PERIOD_TOLERANCE = 1e-9
"""Relative tolerance of T_i / h being a whole number (as the FMU's fixed-step guard)."""

MAX_DELAY = 10_000
"""Largest delay [samples]; a longer ring buffer is not a motion sensor any more."""

_FLAT = (("noise", "noise_std"), ("bias", "bias"), ("quant", "quantization"),
         ("period", "sample_period"), ("delay", "delay"))


def _four(name: str, value, integer: bool = False) -> tuple:
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(
            f"{COMPONENT}: {name} = {value!r}: needs 4 values, one per channel {CHANNELS}"
        ) from None
    if len(items) != 4:
        raise ValueError(
            f"{COMPONENT}: {name} = {value!r}: needs 4 values, one per channel {CHANNELS}"
        )
    out = []
    for channel, unit, v in zip(CHANNELS, UNITS, items, strict=True):
        what = f"{COMPONENT}: {name}_{channel} = {v!r}"
        if integer:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"{what}: must be a whole number of samples in [0, {MAX_DELAY}]")
            out.append(int(v))
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"{what}: must be a real number ({unit})")
            if not math.isfinite(v):
                raise ValueError(f"{what} {unit}: must be finite")
            out.append(float(v))
    return tuple(out)


@dataclass(frozen=True)
class SensorParameters:
    """Parameters of the motion sensor, one value per channel (z, theta, z_dot, theta_dot).

    Attributes
    ----------
    noise_std : 4 floats
        sigma_i, standard deviation of the white measurement noise per sample, channel unit
        (m, rad, m/s, rad/s). Default 0 (paper: exact states). Allowed [0, inf).
    bias : 4 floats
        b_i, constant offset (calibration / mounting error), channel unit. Default 0. Any finite.
    quantization : 4 floats
        Q_i, resolution of the digital output, channel unit; 0 = none. Default 0. Allowed [0, inf).
    sample_period : 4 floats
        T_i [s], update period of the channel; 0 = every host step. Default 0. Must be 0 or a
        whole multiple (>= 1) of the host step (checked by :class:`MotionSensor`).
    delay : 4 ints
        d_i, transport delay in whole samples of the channel (time delay d_i T_i). Default 0.
        Allowed [0, 10000].
    seed : int
        Seed of the noise generator (numpy PCG64 of ``SeedSequence(seed, spawn_key=(2,))``,
        independent of the plant's streams of the same seed). Default 0. Allowed [0, 2**63 - 1].
    """

    noise_std: tuple = (0.0, 0.0, 0.0, 0.0)
    bias: tuple = (0.0, 0.0, 0.0, 0.0)
    quantization: tuple = (0.0, 0.0, 0.0, 0.0)
    sample_period: tuple = (0.0, 0.0, 0.0, 0.0)
    delay: tuple = (0, 0, 0, 0)
    seed: int = 0

    def __post_init__(self):
        set_ = object.__setattr__
        for f in fields(self):
            if f.name == "seed":
                continue
            set_(self, f.name, _four(f.name, getattr(self, f.name), integer=f.name == "delay"))
        for name, low in (("noise_std", 0.0), ("quantization", 0.0), ("sample_period", 0.0)):
            for channel, unit, v in zip(CHANNELS, UNITS, getattr(self, name), strict=True):
                if v < low:
                    u = "s" if name == "sample_period" else unit
                    raise ValueError(
                        f"{COMPONENT}: {name}_{channel} = {v!r} {u}: allowed range is [0, inf)"
                    )
        for channel, v in zip(CHANNELS, self.delay, strict=True):
            if not 0 <= v <= MAX_DELAY:
                raise ValueError(
                    f"{COMPONENT}: delay_{channel} = {v!r} samples: allowed range is "
                    f"[0, {MAX_DELAY}]"
                )
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
            0 <= seed <= 2**63 - 1
        ):
            raise ValueError(f"{COMPONENT}: seed = {seed!r}: allowed range is [0, 2**63 - 1]")
        set_(self, "seed", int(seed))

    @property
    def ideal(self) -> bool:
        """True when every stage is off: the sensor passes its input through unchanged."""
        return (
            not any(self.noise_std) and not any(self.bias) and not any(self.quantization)
            and not any(self.delay) and not any(self.sample_period)
        )

    # -- flat names (the FMU's parameters, the scenarios' overrides) ------------------------------
    def flat(self) -> dict:
        """{'noise_z': ..., 'bias_theta': ..., 'period_z_dot': ..., 'delay_z': ..., 'seed': ...}."""
        out = {}
        for short, attr in _FLAT:
            for channel, v in zip(CHANNELS, getattr(self, attr), strict=True):
                out[f"{short}_{channel}"] = v
        out["seed"] = self.seed
        return out

    @classmethod
    def from_flat(cls, values: dict) -> SensorParameters:
        """Parameters from flat names (:meth:`flat`); missing names keep their defaults."""
        known = cls().flat()
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ValueError(f"{COMPONENT}: unknown parameters {unknown}; known: {sorted(known)}")
        merged = {**known, **values}
        kwargs = {
            attr: tuple(merged[f"{short}_{c}"] for c in CHANNELS) for short, attr in _FLAT
        }
        return cls(seed=merged["seed"], **kwargs)


def ticks_per_sample(period: float, step: float, channel: str, where: str = COMPONENT) -> int:
    """Sampling period in whole host steps (1 for period 0); ValueError naming ``where``."""
    if period == 0.0:
        return 1
    ratio = period / step
    m = round(ratio)
    if m < 1 or abs(ratio - m) > PERIOD_TOLERANCE * max(m, 1):
        raise ValueError(
            f"{where}: period_{channel} = {period!r} s: must be 0 (every host step) or a "
            f"whole multiple >= 1 of the host step {step!r} s (ratio {ratio!r})"
        )
    return m


class MotionSensor:
    """The sensor of the module docstring, sampled once per host step.

    Parameters
    ----------
    params : SensorParameters
    step : float
        Host step h [s] (the loop's macro step, the FMU's communication step), finite and > 0.
    """

    def __init__(self, params: SensorParameters = SensorParameters(), step: float = 5e-3):
        if not isinstance(params, SensorParameters):
            raise ValueError(f"{COMPONENT}: params must be SensorParameters, got {params!r}")
        if isinstance(step, bool) or not (
            isinstance(step, (int, float)) and math.isfinite(step) and step > 0
        ):
            raise ValueError(f"{COMPONENT}: host step h = {step!r} s: must be finite and > 0")
        self.params = params
        self.step_size = float(step)
        self._m = tuple(
            ticks_per_sample(p, self.step_size, c)
            for p, c in zip(params.sample_period, CHANNELS, strict=True)
        )
        self._ideal = params.ideal or (
            not any(params.noise_std) and not any(params.bias)
            and not any(params.quantization) and not any(params.delay)
            and all(m == 1 for m in self._m)
        )
        self._noisy = any(params.noise_std)
        self.reset()

    @property
    def ideal(self) -> bool:
        """True when :meth:`step` returns its input unchanged."""
        return self._ideal

    @property
    def sample_ticks(self) -> tuple[int, ...]:
        """m_i: sampling period of each channel in host steps."""
        return self._m

    # -- state -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state before the first tick (empty buffers, generator from the seed)."""
        self._k = 0
        self._lines = [deque(maxlen=d + 1) for d in self.params.delay]
        # spawn key 2: independent of the plant's wave draws (default_rng(seed)) and coefficient
        # perturbation (spawn key 1) when a study gives all three the same seed
        self._rng = np.random.Generator(np.random.PCG64(
            np.random.SeedSequence(self.params.seed, spawn_key=(2,))))

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable; floats and the generator round-trip)."""
        bg = self._rng.bit_generator.state
        return {
            "tick": self._k,
            "buffers": [[float(v) for v in line] for line in self._lines],
            "rng": {
                "state": format(bg["state"]["state"], "x"),
                "inc": format(bg["state"]["inc"], "x"),
                "has_uint32": int(bg["has_uint32"]),
                "uinteger": int(bg["uinteger"]),
            },
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        try:
            tick = int(state["tick"])
            buffers = [[float(v) for v in line] for line in state["buffers"]]
            rng = state["rng"]
            bg = {
                "bit_generator": "PCG64",
                "state": {"state": int(rng["state"], 16), "inc": int(rng["inc"], 16)},
                "has_uint32": int(rng["has_uint32"]),
                "uinteger": int(rng["uinteger"]),
            }
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{COMPONENT}.set_state: malformed state ({exc!r})") from None
        if tick < 0 or len(buffers) != 4:
            raise ValueError(
                f"{COMPONENT}.set_state: tick = {tick!r} must be >= 0 and buffers must hold 4 "
                f"channels, got {len(buffers)}"
            )
        for line, d, c in zip(buffers, self.params.delay, CHANNELS, strict=True):
            if len(line) > d + 1 or (tick > 0 and not line and not self._ideal):
                raise ValueError(
                    f"{COMPONENT}.set_state: buffer of {c} holds {len(line)} samples; allowed "
                    f"1..{d + 1} after the first tick (delay_{c} = {d}; none if ideal)"
                )
        self._k = tick
        self._lines = [deque(line, maxlen=d + 1) for line, d in
                       zip(buffers, self.params.delay, strict=True)]
        self._rng.bit_generator.state = bg

    # -- evaluation ------------------------------------------------------------------------------
    def step(self, y) -> tuple[float, float, float, float]:
        """One host tick: take the samples due now from the true ``y``; return the measurement.

        Parameters
        ----------
        y : sequence of 4 floats
            True (z [m], theta [rad], z_dot [m/s], theta_dot [rad/s]) at this tick.

        Returns
        -------
        tuple of 4 floats
            Measured (z, theta, z_dot, theta_dot), same units. With :attr:`ideal` these are
            the input objects themselves.
        """
        if self._ideal:
            self._k += 1
            y0, y1, y2, y3 = y
            return y0, y1, y2, y3
        values = tuple(y)
        if len(values) != 4:
            raise ValueError(
                f"{COMPONENT}.step: y must hold 4 values {CHANNELS}, got {len(values)}"
            )
        k = self._k
        p = self.params
        due = [k % m == 0 for m in self._m]
        noise = self._rng.standard_normal(4).tolist() if self._noisy and any(due) else None
        out = []
        for i in range(4):
            line = self._lines[i]
            if due[i]:
                s = values[i]
                if not math.isfinite(s):
                    raise ValueError(
                        f"{COMPONENT}.step: input {CHANNELS[i]} = {s!r} {UNITS[i]}: must be finite"
                    )
                if p.bias[i]:
                    s = s + p.bias[i]
                if noise is not None and p.noise_std[i]:
                    s = s + p.noise_std[i] * noise[i]
                q = p.quantization[i]
                if q:
                    r = s / q
                    if not math.isfinite(r):
                        raise ValueError(
                            f"{COMPONENT}.step: {CHANNELS[i]} = {s!r} {UNITS[i]} over the "
                            f"quantization step quant_{CHANNELS[i]} = {q!r} is not finite"
                        )
                    s = round(r) * q
                if not line:
                    line.extend([s] * line.maxlen)
                else:
                    line.append(s)
            out.append(line[0])
        self._k = k + 1
        return out[0], out[1], out[2], out[3]
