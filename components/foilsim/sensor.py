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

Optional fifth channel ``acc_z`` (:class:`VerticalAccelerometer`, off by default): the measured
true vertical acceleration z_ddot [m/s^2, positive DOWN, the plant's output ``z_ddot``], with the
same four stages and its own parameters (``enable_acc_z``, ``noise_acc_z``, ``bias_acc_z``,
``quant_acc_z``, ``period_acc_z``, ``delay_acc_z``; defaults of noise and bias from the Kongsberg
MRU data sheet, docs/scenarios.md). It draws from its own generator (spawn key 3), one standard
normal per sample it takes, so enabling it leaves the four channels above bit-identical. It is
stepped by :meth:`MotionSensor.step_acc_z`, once per host tick beside :meth:`MotionSensor.step`.

No filter or estimator is modelled before the controller (docs/scenarios.md, "Filtering"): the
sources found describe the sensor suites of FSHC autopilots but not their filters, and the
heave-rate channel z_dot stands for the output of whatever fusion the craft uses.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["ACC_Z_ACCURACY", "ACC_Z_BIAS", "ACC_Z_NOISE", "CHANNELS", "UNITS", "MotionSensor",
           "SensorParameters", "VerticalAccelerometer"]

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

ACC_Z_ACCURACY = 0.01
"""Acceleration accuracy of the Kongsberg Seatex MRU 5 / E / H [m/s^2] (docs/scenarios.md [M1])."""
ACC_Z_NOISE = ACC_Z_ACCURACY / math.sqrt(2.0)
"""Default white-noise std of acc_z [m/s^2]: the data sheet's one accuracy figure split equally
into a white and a constant part whose root-sum-square is that figure (docs/scenarios.md)."""
ACC_Z_BIAS = ACC_Z_ACCURACY / math.sqrt(2.0)
"""Default constant bias of acc_z [m/s^2] (positive: reads more downward acceleration)."""

_ACC_FLAT = (("enable", "acc_z_enabled"), ("noise", "acc_z_noise_std"), ("bias", "acc_z_bias"),
             ("quant", "acc_z_quantization"), ("period", "acc_z_sample_period"),
             ("delay", "acc_z_delay"))
"""Flat names ``<short>_acc_z`` of the acc_z channel's fields."""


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
    acc_z_enabled : bool
        The optional vertical-acceleration channel acc_z is on. Default False.
    acc_z_noise_std, acc_z_bias, acc_z_quantization, acc_z_sample_period, acc_z_delay
        Its sigma [m/s^2] (default :data:`ACC_Z_NOISE`), b [m/s^2] (default :data:`ACC_Z_BIAS`),
        Q [m/s^2], T [s] and d [samples] (default 0), ranges as the four channels'. Its noise
        generator is ``SeedSequence(seed, spawn_key=(3,))``.
    """

    noise_std: tuple = (0.0, 0.0, 0.0, 0.0)
    bias: tuple = (0.0, 0.0, 0.0, 0.0)
    quantization: tuple = (0.0, 0.0, 0.0, 0.0)
    sample_period: tuple = (0.0, 0.0, 0.0, 0.0)
    delay: tuple = (0, 0, 0, 0)
    seed: int = 0
    acc_z_enabled: bool = False
    acc_z_noise_std: float = ACC_Z_NOISE
    acc_z_bias: float = ACC_Z_BIAS
    acc_z_quantization: float = 0.0
    acc_z_sample_period: float = 0.0
    acc_z_delay: int = 0

    def __post_init__(self):
        set_ = object.__setattr__
        for f in fields(self):
            if f.name == "seed" or f.name.startswith("acc_z"):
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
        self._check_acc_z()

    def _check_acc_z(self) -> None:
        set_ = object.__setattr__
        on = self.acc_z_enabled
        if not isinstance(on, (bool, np.bool_)) and on not in (0, 1):
            raise ValueError(f"{COMPONENT}: enable_acc_z = {on!r}: must be a boolean")
        set_(self, "acc_z_enabled", bool(on))
        for short, attr, low in (("noise", "acc_z_noise_std", 0.0), ("bias", "acc_z_bias", None),
                                 ("quant", "acc_z_quantization", 0.0),
                                 ("period", "acc_z_sample_period", 0.0)):
            v = getattr(self, attr)
            unit = "s" if short == "period" else "m/s^2"
            what = f"{COMPONENT}: {short}_acc_z = {v!r} {unit}"
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"{what}: must be a real number")
            if not math.isfinite(v) or (low is not None and v < low):
                raise ValueError(f"{what}: allowed range is "
                                 f"{'(-inf, inf)' if low is None else '[0, inf)'}")
            set_(self, attr, float(v))
        d = self.acc_z_delay
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or not 0 <= d <= MAX_DELAY:
            raise ValueError(f"{COMPONENT}: delay_acc_z = {d!r} samples: allowed range is "
                             f"[0, {MAX_DELAY}] (whole samples)")
        set_(self, "acc_z_delay", int(d))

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
        for short, attr in _ACC_FLAT:
            out[f"{short}_acc_z"] = getattr(self, attr)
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
        kwargs.update({attr: merged[f"{short}_acc_z"] for short, attr in _ACC_FLAT})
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
        self._acc = VerticalAccelerometer(params, self.step_size) if params.acc_z_enabled else None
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
        self._rng = _generator(self.params.seed, 2)
        if self._acc is not None:
            self._acc.reset()

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable; floats and the generator round-trip)."""
        state = {
            "tick": self._k,
            "buffers": [[float(v) for v in line] for line in self._lines],
            "rng": _rng_state(self._rng),
        }
        if self._acc is not None:
            state["acc_z"] = self._acc.get_state()
        return state

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        try:
            tick = int(state["tick"])
            buffers = [[float(v) for v in line] for line in state["buffers"]]
            bg = _bit_generator(state["rng"])
            acc = state["acc_z"] if self._acc is not None else None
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
        if acc is not None:
            self._acc.set_state(acc)  # validates before anything of this sensor changes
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
                _push(line, _sample(values[i], p.bias[i], p.noise_std[i],
                                    None if noise is None else noise[i], p.quantization[i],
                                    CHANNELS[i], UNITS[i]))
            out.append(line[0])
        self._k = k + 1
        return out[0], out[1], out[2], out[3]

    def step_acc_z(self, z_ddot: float) -> float:
        """One host tick of the acc_z channel: the measured z_ddot [m/s^2, down positive].

        Call once per host tick, beside :meth:`step`. Returns 0.0 (the channel is absent)
        when ``acc_z_enabled`` is False; see :class:`VerticalAccelerometer`.
        """
        return 0.0 if self._acc is None else self._acc.step(z_ddot)


def _sample(s, bias, std, n, quant, channel, unit):
    """Stages 2-3 of the module docstring for one sample s: bias, noise std * n, quantization.

    Stages that are off (0, or n None) are skipped, not evaluated with zero.
    """
    if not math.isfinite(s):
        raise ValueError(f"{COMPONENT}.step: input {channel} = {s!r} {unit}: must be finite")
    if bias:
        s = s + bias
    if n is not None and std:
        s = s + std * n
    if quant:
        r = s / quant
        if not math.isfinite(r):
            raise ValueError(
                f"{COMPONENT}.step: {channel} = {s!r} {unit} over the quantization step "
                f"quant_{channel} = {quant!r} is not finite"
            )
        s = round(r) * quant
    return s


def _push(line: deque, s: float) -> None:
    """Stage 4: sample s into the delay line (the first sample fills it: the output before d
    samples exist is the first one)."""
    if not line:
        line.extend([s] * line.maxlen)
    else:
        line.append(s)


def _generator(seed: int, key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key,))))


def _rng_state(rng: np.random.Generator) -> dict:
    bg = rng.bit_generator.state
    return {
        "state": format(bg["state"]["state"], "x"),
        "inc": format(bg["state"]["inc"], "x"),
        "has_uint32": int(bg["has_uint32"]),
        "uinteger": int(bg["uinteger"]),
    }


def _bit_generator(rng: dict) -> dict:
    return {
        "bit_generator": "PCG64",
        "state": {"state": int(rng["state"], 16), "inc": int(rng["inc"], 16)},
        "has_uint32": int(rng["has_uint32"]),
        "uinteger": int(rng["uinteger"]),
    }


class VerticalAccelerometer:
    """The acc_z channel: the stages 1-4 of the module docstring on the true z_ddot [m/s^2].

    Sample-and-hold at T = m h, s_j = z_ddot(t_k) + b + sigma n_j with n_j ~ N(0, 1) from its
    own PCG64 generator ``SeedSequence(seed, spawn_key=(3,))`` (one draw per sample taken, none
    when sigma = 0), quantization Q, delay of d samples (the first sample before d exist).
    Parameters from ``SensorParameters.acc_z_*``; one :meth:`step` per host tick.
    """

    def __init__(self, params: SensorParameters, step: float):
        self.params = params
        self._m = ticks_per_sample(params.acc_z_sample_period, step, "acc_z")
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first tick."""
        self._k = 0
        self._line = deque(maxlen=self.params.acc_z_delay + 1)
        self._rng = _generator(self.params.seed, 3)

    def get_state(self) -> dict:
        """Tick counter, ring buffer and generator state (JSON-serialisable)."""
        return {"tick": self._k, "buffer": [float(v) for v in self._line],
                "rng": _rng_state(self._rng)}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly (ValueError if malformed)."""
        try:
            tick = int(state["tick"])
            line = [float(v) for v in state["buffer"]]
            bg = _bit_generator(state["rng"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{COMPONENT}.set_state: malformed acc_z state ({exc!r})") from None
        d = self.params.acc_z_delay
        if tick < 0 or len(line) > d + 1 or (tick > 0) != bool(line):
            raise ValueError(
                f"{COMPONENT}.set_state: acc_z tick = {tick!r} with a buffer of {len(line)} "
                f"samples; allowed tick >= 0 and 1..{d + 1} samples after the first tick "
                f"(delay_acc_z = {d})"
            )
        self._k = tick
        self._line = deque(line, maxlen=d + 1)
        self._rng.bit_generator.state = bg

    def step(self, z_ddot: float) -> float:
        """One host tick: sample z_ddot if due; return the held, delayed measurement."""
        k, p, line = self._k, self.params, self._line
        if k % self._m == 0:
            n = float(self._rng.standard_normal()) if p.acc_z_noise_std else None
            _push(line, _sample(float(z_ddot), p.acc_z_bias, p.acc_z_noise_std, n,
                                p.acc_z_quantization, "acc_z", "m/s^2"))
        self._k = k + 1
        return line[0]
