"""State estimator: a periodic steady-state Kalman filter between the motion sensor and the loop.

Model (NOMINAL coefficients, linearized at trim, :func:`linear_model`). The plant's linearization
(``foilsim.plant.linearize``, docs/model.md section 3) is x_dot = A x + B u with x = [z, theta, w,
q] and u = [flap_fore, flap_aft] [rad]. The estimator works in the measured coordinates

    xi = T x = [z, theta, z_dot, theta_dot],   z_dot = w - U theta,  theta_dot = q

(the linear kinematics of paper eq 7 at trim), so xi_dot = T A T^-1 xi + T B u. Two random-walk
disturbance accelerations d = [d_z, d_theta] [m/s^2, rad/s^2] are added to the z_ddot and
theta_ddot rows (the lumped disturbance d_w of paper eq 10 on the linear model):

    xi_dot = A_xi xi + B_xi u + E d,    d_dot = white noise,    s = [xi, d]

(6 states; 7 with the accelerometer bias b below).

Discretization at the macro step h, flaps held over the step (zero-order hold, the APPLIED flaps
of the step just ended are the known input): [F G; 0 I] = expm([A_s B_s; 0 0] h), computed by
:func:`expm` (Taylor + scaling and squaring in our own products, no BLAS). Process noise: only
the disturbances (and b) walk, Q = diag(0, 0, 0, 0, q_z^2 h, q_theta^2 h) per step, q = the std
of the change of d over 1 s (``disturbance_walk``; the tuning rule in docs/decisions.md, "State
estimator").

Measurements follow ``foilsim.sensor.MotionSensor`` exactly: channel i (z, theta, z_dot,
theta_dot) takes a sample every m_i = T_i / h host ticks (ticks k = 0, m_i, 2 m_i, ...) and
publishes it d_i samples later (its delay), holding between samples. For a channel with d_i > 0
the state holds d_i registers r_i,1..r_i,d_i, the channel's true value at its last d_i sample
ticks before now (r_i,1 newest): after a sample tick the transition shifts them, r_i,1 <- xi_i;
the published sample is y_i = r_i,d_i + v_i. For d_i = 0, y_i = xi_i + v_i. The measurement
variance is R_i = sigma_i^2 + Q_i^2 / 12 (white noise plus uniform quantization error). Optional
vertical accelerometer acc_z = z_ddot [m/s^2], positive DOWN (row 3 of the model plus d_z and
B u) read with a bias b [m/s^2] (positive: reads more downward acceleration), every m_acc ticks,
no delay:

    y_acc = A_xi[2] xi + d_z + B_xi[2] u + b + v_acc,    b_dot = white noise,

b one more state (index 6, before the registers; only with ``use_acc_z``), a random walk whose
change over 1 s has the std ``bias_walk_acc_z`` (Q_bb = bias_walk_acc_z^2 h per step; the value
and its source in docs/decisions.md, "State estimator"). Its estimate starts at 0 (the data
sheet gives a magnitude, not a sign). b and d_z are told apart because d_z moves z and z_dot and
b does not: b is the slow difference between the measured acceleration and the derivative of
the measured z_dot.

Per host tick k (the k-th call of :meth:`StateEstimator.step`, synchronous with the sensor's tick
k): k = 0 initializes s = [y_m, 0, 0] (and b = 0) and every register to its channel's
measurement (the sensor assumes the craft in its state at t0 before the first sample); k >= 1
predicts s = F s + G u, then for each channel that publishes a NEW sample at tick k
(k % m_i == 0), in the order z, theta, z_dot, theta_dot, acc_z: s += K_(k mod P),i (y_i - H_i s)
(sequential scalar updates; H_acc s summed left to right in the order of y_acc above). The gains
K are those of the periodic steady state of the Riccati recursion over the schedule's period P =
lcm(m_i) host ticks, computed once at construction (:func:`periodic_gains`). Channels that do
not publish at tick k are not used: their held value carries no new information.

Reproducibility: every operation whose result reaches a gain or an estimate is a plain Python
float expression or a numpy ELEMENTWISE + - * / in an order fixed here (products by
:func:`matmul`); no BLAS, no numpy transcendental ufunc.

Units SI, rad; signs as the plant (docs/model.md section 2): z positive DOWN, theta BOW UP.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np

from foilsim.declarations import parameter
from foilsim.plant import NOMINAL, Coefficients, linearize
from foilsim.sensor import ACC_Z_ACCURACY, ticks_per_sample

__all__ = [
    "CHANNELS", "EstimatorParameters", "StateEstimator", "design", "expm", "linear_model", "matmul",
    "periodic_gains",
]

COMPONENT = "StateEstimator"
CHANNELS = ("z", "theta", "z_dot", "theta_dot", "acc_z")
"""Measurement channels, in the order of the sequential updates and of the innovations."""
UNITS = ("m", "rad", "m/s", "rad/s", "m/s2")
N_BASE = 6
"""xi (4) and d (2): the states without the accelerometer bias and the delay registers."""
BIAS = N_BASE
"""Index of the accelerometer bias b in the state (with ``use_acc_z``; the registers follow)."""
BIAS_PRIOR_STD = ACC_Z_ACCURACY
"""Std of b [m/s^2] at the start of the Riccati recursion: the data sheet's whole acceleration
accuracy (foilsim.sensor.ACC_Z_ACCURACY); the other states start at variance 1."""
PERIOD_TOLERANCE = 1e-9
"""Relative tolerance of T_i / h being a whole number (as ``foilsim.sensor``)."""
MAX_SCHEDULE = 10_000
"""Largest schedule period P [host ticks] (one gain set per phase)."""
MAX_RICCATI_STEPS = 400_000
"""Cap on the Riccati recursion's steps before :class:`ValueError` (non-convergence)."""

_DEG = math.pi / 180.0
_SRC = "docs/scenarios.md, physical scenario (foilcosim.scenarios)"
_TUNE = "docs/decisions.md, 'State estimator' (tuned on estimation error)"


@dataclass(frozen=True)
class EstimatorParameters:
    """Parameters of the estimator (module docstring). Default: off (pass-through, as the ideal
    sensor); the noise defaults are the ``physical`` sensor's."""

    enabled: bool = parameter(False, "1", None, "true = Kalman filter, false (default, the "
                              "paper's exact states) = exact pass-through of the measured inputs",
                              "docs/decisions.md, 'State estimator'")
    noise_z: float = parameter(0.01, "m", (0.0, 10.0), "noise std of the z samples", _SRC)
    quant_z: float = parameter(0.01, "m", (0.0, 10.0), "quantization step of z", _SRC)
    period_z: float = parameter(0.05, "s", (0.0, 10.0), "sampling period of z (0 = every "
                                "step)", _SRC)
    delay_z: int = parameter(1, "1", (0, 10), "delay of z in whole samples", _SRC)
    noise_theta: float = parameter(0.05 * _DEG, "rad", (0.0, 1.0), "noise std of theta", _SRC)
    quant_theta: float = parameter(0.01 * _DEG, "rad", (0.0, 1.0), "quantization of theta", _SRC)
    period_theta: float = parameter(0.01, "s", (0.0, 10.0), "sampling period of theta", _SRC)
    delay_theta: int = parameter(0, "1", (0, 10), "delay of theta in whole samples", _SRC)
    noise_z_dot: float = parameter(0.01, "m/s", (0.0, 10.0), "noise std of z_dot", _SRC)
    quant_z_dot: float = parameter(0.0, "m/s", (0.0, 10.0), "quantization of z_dot", _SRC)
    period_z_dot: float = parameter(0.01, "s", (0.0, 10.0), "sampling period of z_dot", _SRC)
    delay_z_dot: int = parameter(0, "1", (0, 10), "delay of z_dot in whole samples", _SRC)
    noise_theta_dot: float = parameter(0.0707 * _DEG, "rad/s", (0.0, 10.0),
                                       "noise std of theta_dot", _SRC)
    quant_theta_dot: float = parameter(0.01 * _DEG, "rad/s", (0.0, 10.0),
                                       "quantization of theta_dot", _SRC)
    period_theta_dot: float = parameter(0.01, "s", (0.0, 10.0), "sampling period of "
                                        "theta_dot", _SRC)
    delay_theta_dot: int = parameter(0, "1", (0, 10), "delay of theta_dot in samples", _SRC)
    use_acc_z: bool = parameter(False, "1", None, "use the vertical acceleration input "
                                "acc_z_meas (z_ddot, down positive)", "issue: optional channel")
    noise_acc_z: float = parameter(0.01, "m/s2", (0.0, 100.0), "noise std of acc_z",
                                   "docs/scenarios.md: MRU acceleration accuracy 0.01 m/s2")
    period_acc_z: float = parameter(0.01, "s", (0.0, 10.0), "sampling period of acc_z",
                                    "docs/scenarios.md: 100 Hz MRU output")
    bias_walk_acc_z: float = parameter(2e-3, "m/s2", (1e-9, 1.0), "std of the random-walk "
                                       "change of the accelerometer bias over 1 s (with "
                                       "use_acc_z)", _TUNE)
    disturbance_walk: tuple = parameter((0.5, 0.05), ("m/s2", "rad/s2"), (1e-6, 1e4),
                                        "std of the random-walk change of the disturbance "
                                        "over 1 s", _TUNE)
    riccati_tolerance: float = parameter(1e-12, "1", (1e-15, 1e-3), "relative change of the "
                                         "covariance over one schedule period at convergence",
                                         "docs/decisions.md")

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            what = f"{COMPONENT}: {f.name} = {v!r}"
            if f.name in ("enabled", "use_acc_z"):
                if not isinstance(v, (bool, np.bool_)):
                    raise ValueError(f"{what}: must be true or false")
            elif f.name.startswith("delay_"):
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= 10:
                    raise ValueError(f"{what}: must be a whole number of samples in [0, 10]")
            elif f.name == "disturbance_walk":
                if len(v) != 2 or not all(_real(x) and 1e-6 <= x <= 1e4 for x in v):
                    raise ValueError(f"{what}: needs (heave [m/s2], pitch [rad/s2]) in "
                                     "[1e-6, 1e4]")
            elif f.name == "bias_walk_acc_z":
                if not _real(v) or not 1e-9 <= v <= 1.0:
                    raise ValueError(f"{what} m/s2: allowed range is [1e-9, 1]")
            elif not _real(v) or v < 0.0:
                raise ValueError(f"{what}: must be a finite number >= 0")
        if not 1e-15 <= self.riccati_tolerance <= 1e-3:
            raise ValueError(f"{COMPONENT}: riccati_tolerance = {self.riccati_tolerance!r}: "
                             "allowed range is [1e-15, 1e-3]")
        for c in CHANNELS:
            if c == "acc_z" and not self.use_acc_z:
                continue
            if self.variance(c) <= 0.0:
                raise ValueError(f"{COMPONENT}: noise_{c} and quant_{c} are both 0: the filter "
                                 f"needs a measurement variance > 0 (noise_{c} in (0, inf))")

    def variance(self, channel: str) -> float:
        """R_i = sigma_i^2 + Q_i^2 / 12 in the channel's unit squared."""
        s = getattr(self, f"noise_{channel}")
        q = getattr(self, f"quant_{channel}", 0.0)
        return s * s + q * q / 12.0

    def period(self, channel: str) -> float:
        return getattr(self, f"period_{channel}")

    def delay(self, channel: str) -> int:
        return 0 if channel == "acc_z" else int(getattr(self, f"delay_{channel}"))


def _real(v) -> bool:
    return (not isinstance(v, bool) and isinstance(v, (int, float, np.floating, np.integer))
            and math.isfinite(v))


# ---------------------------------------------------------------------------------------------
# fixed-order linear algebra
# ---------------------------------------------------------------------------------------------
def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a b as sum_j a[:, j] b[j, :], j = 0, 1, ... in this order (elementwise ops only)."""
    out = a[:, 0:1] * b[0:1, :]
    for j in range(1, a.shape[1]):
        out = out + a[:, j:j + 1] * b[j:j + 1, :]
    return out


def expm(m: np.ndarray, order: int = 16) -> np.ndarray:
    """exp(m) by scaling and squaring: Taylor series of order ``order`` of m / 2^s, squared s
    times, with 2^s the smallest power with max-row-sum norm of m / 2^s <= 1/2 (truncation
    error <= 0.5^17 / 17! relative, below double rounding). Products by :func:`matmul`."""
    norm = max((sum(abs(v) for v in row) for row in m.tolist()), default=0.0)
    s = 0
    while norm > 0.5:
        norm *= 0.5
        s += 1
    a = m * (0.5 ** s)
    n = m.shape[0]
    eye = np.zeros((n, n))
    eye[range(n), range(n)] = 1.0
    result, term = eye.copy(), eye
    for i in range(1, order + 1):
        term = matmul(term, a) / float(i)
        result = result + term
    for _ in range(s):
        result = matmul(result, result)
    return result


def linear_model(coeffs: Coefficients = NOMINAL) -> tuple[np.ndarray, np.ndarray]:
    """(A_xi, B_xi) of xi_dot = A_xi xi + B_xi u, xi = [z, theta, z_dot, theta_dot].

    The plant's linearization at trim (:func:`foilsim.plant.linearize`, x = [z, theta, w, q])
    in the coordinates xi = T x, w = z_dot + U theta: rows z_ddot = w_dot - U q and
    theta_ddot = q_dot, the input rows unchanged."""
    ax, b = linearize(coeffs)
    u = coeffs.speed
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    for r in (2, 3):  # x = T^-1 xi: z, theta, w = z_dot + U theta, q
        row = ax[r].tolist()
        a[r] = [row[0], row[1] + u * row[2], row[2], row[3]]
    a[2, 3] -= u  # z_ddot = w_dot - U theta_dot
    return a, b


def discretize(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) of the 6-state model s = [xi, d] (module docstring), zero-order hold on u."""
    m = np.zeros((N_BASE + 2, N_BASE + 2))
    m[:4, :4] = a
    m[2, 4] = m[3, 5] = 1.0  # E: d adds to z_ddot and theta_ddot
    m[:4, N_BASE:] = b
    e = expm(m * h)
    return e[:N_BASE, :N_BASE].copy(), e[:N_BASE, N_BASE:].copy()


# ---------------------------------------------------------------------------------------------
# schedule and periodic steady-state gains
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Schedule:
    """Which channel publishes when: m_i [ticks], d_i [samples], the register index of each
    channel's published value, the period P = lcm(m_i) [ticks], the number of states before
    the registers (N_BASE, + 1 for the accelerometer bias)."""

    ticks: tuple[int, ...]
    delays: tuple[int, ...]
    used: tuple[bool, ...]
    registers: tuple[int, ...]  # first register state of channel i (-1: none)
    n: int
    period: int
    base: int

    @classmethod
    def of(cls, p: EstimatorParameters, step: float) -> Schedule:
        ticks = tuple(ticks_per_sample(p.period(c), step, c, COMPONENT) for c in CHANNELS)
        delays = tuple(p.delay(c) for c in CHANNELS)
        used = (True, True, True, True, bool(p.use_acc_z))
        base = N_BASE + 1 if p.use_acc_z else N_BASE
        regs, n = [], base
        for d in delays:
            regs.append(n if d else -1)
            n += d
        period = 1
        for m, u in zip(ticks, used, strict=True):
            if u:
                period = period * m // math.gcd(period, m)
        if period > MAX_SCHEDULE:
            raise ValueError(f"{COMPONENT}: the sampling periods {ticks} (host ticks) repeat "
                             f"every {period} ticks; at most {MAX_SCHEDULE} are allowed")
        return cls(ticks, delays, used, tuple(regs), n, period, base)

    def publishes(self, k: int) -> tuple[int, ...]:
        """Channels with a new sample at tick k >= 1."""
        return tuple(i for i in range(5) if self.used[i] and k % self.ticks[i] == 0)

    def shifts(self, k: int) -> tuple[int, ...]:
        """Channels whose registers shift in the transition into tick k (k - 1 a sample tick)."""
        return tuple(i for i in range(4) if self.delays[i] and (k - 1) % self.ticks[i] == 0)


def _transition(f6: np.ndarray, sched: Schedule, k: int) -> np.ndarray:
    n = sched.n
    f = np.zeros((n, n))
    f[:N_BASE, :N_BASE] = f6
    if sched.base > N_BASE:
        f[BIAS, BIAS] = 1.0  # the bias walks
    shifting = sched.shifts(k)
    for i in range(4):
        r, d = sched.registers[i], sched.delays[i]
        for j in range(d):
            if i in shifting:
                f[r + j, i if j == 0 else r + j - 1] = 1.0
            else:
                f[r + j, r + j] = 1.0
    return f


def _observation(sched: Schedule, a: np.ndarray, i: int) -> np.ndarray:
    """H_i (length n): the state combination that channel i measures."""
    h = np.zeros(sched.n)
    if i == 4:
        h[:4] = a[2]
        h[4] = 1.0
        if sched.base > N_BASE:
            h[BIAS] = 1.0
    elif sched.delays[i]:
        h[sched.registers[i] + sched.delays[i] - 1] = 1.0
    else:
        h[i] = 1.0
    return h


@dataclass(frozen=True)
class PhaseGains:
    """Per phase p = k mod P: the channels updated and their gains; prior and posterior P."""

    channels: tuple[int, ...]
    gains: tuple[tuple[float, ...], ...]
    prior: np.ndarray
    posterior: np.ndarray


def _update(p: np.ndarray, h: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Scalar measurement update: K = P H / (H P H + R), P <- P - K (P H)^T, symmetrized."""
    ph = p[:, 0] * h[0]
    for j in range(1, h.size):
        ph = ph + p[:, j] * h[j]
    s = ph[0] * h[0]
    for j in range(1, h.size):
        s = s + ph[j] * h[j]
    s = float(s) + r
    k = ph / s
    p = p - k[:, None] * ph[None, :]
    return k, (p + p.T) * 0.5


def periodic_gains(f6: np.ndarray, a: np.ndarray, p: EstimatorParameters, sched: Schedule,
                   step: float) -> tuple[PhaseGains, ...]:
    """Iterate the Riccati recursion over the schedule until the posterior covariance at phase 0
    changes by <= riccati_tolerance * max|P| over one period (and, with the accelerometer bias,
    its variance by <= riccati_tolerance of itself: it is about 1e-3 of max|P|, and with a slow
    bias walk its mode is the slowest); then the gains of one more period. The recursion
    starts at P = I, the bias's variance at BIAS_PRIOR_STD^2. ValueError if not converged
    within MAX_RICCATI_STEPS steps."""
    n, period = sched.n, sched.period
    q = np.zeros((n, n))
    q[4, 4] = p.disturbance_walk[0] * p.disturbance_walk[0] * step
    q[5, 5] = p.disturbance_walk[1] * p.disturbance_walk[1] * step
    bias = sched.base > N_BASE
    if bias:
        q[BIAS, BIAS] = p.bias_walk_acc_z * p.bias_walk_acc_z * step
    trans = [_transition(f6, sched, k) for k in range(period)]  # index k mod P
    obs = [_observation(sched, a, i) for i in range(5)]
    var = [p.variance(c) if sched.used[i] else 0.0 for i, c in enumerate(CHANNELS)]
    pub = [sched.publishes(k if k else period) for k in range(period)]
    cov = np.zeros((n, n))
    for i in range(n):
        cov[i, i] = 1.0
    if bias:
        cov[BIAS, BIAS] = BIAS_PRIOR_STD * BIAS_PRIOR_STD
    last, k = None, 0
    while True:
        out = []
        for j in range(1, period + 1):
            ph = j % period
            f = trans[ph]
            cov = matmul(matmul(f, cov), f.T) + q
            prior, gains = cov, []
            for i in pub[ph]:
                g, cov = _update(cov, obs[i], var[i])
                gains.append(tuple(float(x) for x in g))
            out.append((ph, PhaseGains(pub[ph], tuple(gains), prior, cov)))
        k += period
        if last is not None:
            scale = float(np.abs(cov).max())
            done = float(np.abs(cov - last).max()) <= p.riccati_tolerance * scale
            if bias:
                done = done and (abs(float(cov[BIAS, BIAS] - last[BIAS, BIAS]))
                                 <= p.riccati_tolerance * float(cov[BIAS, BIAS]))
            if done:
                return tuple(g for _, g in sorted(out, key=lambda item: item[0]))
        if k >= MAX_RICCATI_STEPS:
            raise ValueError(f"{COMPONENT}: the Riccati recursion did not converge to "
                             f"riccati_tolerance = {p.riccati_tolerance!r} within "
                             f"{MAX_RICCATI_STEPS} steps (check disturbance_walk and the noise)")
        last = cov


@functools.lru_cache(maxsize=16)
def design(params: EstimatorParameters, step: float, coeffs: Coefficients = NOMINAL) -> tuple:
    """(A, B, F, G, phase gains) of the filter: :func:`linear_model`, :func:`discretize`,
    :func:`periodic_gains`. A pure function of its (immutable) arguments, so it is computed once
    per process for each distinct design (the Riccati recursion costs a few hundred ms; every
    run of a study builds the same filter); the arrays are returned read-only."""
    sched = Schedule.of(params, step)
    a, b = linear_model(coeffs)
    f, g = discretize(a, b, step)
    phases = periodic_gains(f, a, params, sched, step)
    for m in (a, b, f, g, *(x for ph in phases for x in (ph.prior, ph.posterior))):
        m.setflags(write=False)
    return a, b, f, g, phases


# ---------------------------------------------------------------------------------------------
# the estimator
# ---------------------------------------------------------------------------------------------
class StateEstimator:
    """The filter of the module docstring, one call of :meth:`step` per host tick.

    Parameters
    ----------
    params : EstimatorParameters
    step : float
        Host step h [s] (the sensor's and the loop's macro step), finite and > 0.
    coeffs : Coefficients
        The model's coefficients (default the nominal ones, as the observer and controllers).
    """

    def __init__(self, params: EstimatorParameters = EstimatorParameters(), step: float = 5e-3,
                 coeffs: Coefficients = NOMINAL):
        if not isinstance(params, EstimatorParameters):
            raise ValueError(f"{COMPONENT}: params must be EstimatorParameters, got {params!r}")
        if not (_real(step) and step > 0):
            raise ValueError(f"{COMPONENT}: host step h = {step!r} s: must be finite and > 0")
        self.params, self.step_size = params, float(step)
        # disabled: a pass-through, no schedule (its periods need not fit the host step)
        self.schedule = sched = Schedule.of(params, self.step_size) if params.enabled else None
        self.n = sched.n if params.enabled else N_BASE
        self._bias = params.enabled and params.use_acc_z
        if params.enabled:
            self.a, self.b, self.f, self.g, self.phases = design(params, self.step_size, coeffs)
            self._rows = tuple(tuple(float(v) for v in self.f[r]) + tuple(
                float(v) for v in self.g[r]) for r in range(4))
            self._acc = tuple(float(v) for v in self.a[2]) + tuple(float(v) for v in self.b[2])
            self._traces = tuple(float(sum(ph.posterior[i, i] for i in range(self.n)))
                                 for ph in self.phases)
            self._plan = tuple(
                (sched.shifts(k if k else sched.period), tuple(zip(ph.channels, ph.gains,
                                                                    strict=True)))
                for k, ph in enumerate(self.phases))
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first tick."""
        self._k = 0
        self._x = [0.0] * self.n
        self._innov = [0.0] * 5

    # -- outputs -----------------------------------------------------------------------------------
    @property
    def innovations(self) -> tuple[float, ...]:
        """y_i - H_i s of the last update of each channel (z, theta, z_dot, theta_dot, acc_z)."""
        return tuple(self._innov)

    @property
    def covariance_trace(self) -> float:
        """Trace of the periodic steady-state posterior covariance at the current phase (mixed
        units, as the state); 0 when disabled or before the first tick."""
        if not self.params.enabled or self._k == 0:
            return 0.0
        return self._traces[(self._k - 1) % self.schedule.period]

    @property
    def estimate(self) -> tuple[float, ...]:
        """(z, theta, z_dot, theta_dot, d_z, d_theta) of the last tick."""
        return tuple(self._x[:N_BASE])

    @property
    def acc_bias(self) -> float:
        """Estimated accelerometer bias b [m/s^2] of the last tick (0 without ``use_acc_z``)."""
        return self._x[BIAS] if self._bias else 0.0

    # -- state -------------------------------------------------------------------------------------
    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, floats round-trip exactly)."""
        return {"tick": self._k, "x": list(self._x), "innovations": list(self._innov)}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly (validated whole first)."""
        try:
            tick, x, innov = state["tick"], state["x"], state["innovations"]
        except (KeyError, TypeError) as exc:
            raise ValueError(f"{COMPONENT}.set_state: malformed state ({exc!r}); keys tick, x, "
                             "innovations") from None
        if isinstance(tick, bool) or not isinstance(tick, int) or tick < 0:
            raise ValueError(f"{COMPONENT}.set_state: tick = {tick!r}: allowed range is "
                             "whole numbers >= 0")
        for name, values, size in (("x", x, self.n), ("innovations", innov, 5)):
            if not isinstance(values, list) or len(values) != size or not all(
                    isinstance(v, float) and math.isfinite(v) for v in values):
                raise ValueError(f"{COMPONENT}.set_state: {name} = {values!r}: needs {size} "
                                 "finite floats")
        self._k, self._x, self._innov = tick, list(x), list(innov)

    # -- evaluation --------------------------------------------------------------------------------
    def step(self, meas, flaps, acc_z: float = 0.0) -> tuple[float, ...]:
        """One host tick.

        Parameters
        ----------
        meas : 4 floats
            The sensor's outputs (z [m], theta [rad], z_dot [m/s], theta_dot [rad/s]) at tick k.
        flaps : 2 floats
            APPLIED (fore, aft) flap angles [rad] held over the step that ends at tick k.
        acc_z : float
            Measured z_ddot [m/s^2], down positive (used only with ``use_acc_z``).

        Returns
        -------
        (z, theta, z_dot, theta_dot, d_z, d_theta) : estimates at tick k (SI, rad); disabled:
        the measured inputs themselves and d = 0.
        """
        m0, m1, m2, m3 = meas
        if not self.params.enabled:
            self._k += 1
            return m0, m1, m2, m3, 0.0, 0.0
        u0, u1 = flaps
        if not math.isfinite(m0 + m1 + m2 + m3 + u0 + u1 + acc_z):
            self._bad(meas, flaps, acc_z)
        k, x = self._k, self._x
        if k == 0:
            self._init(m0, m1, m2, m3)
            self._k = 1
            return tuple(self._x[:N_BASE])
        shifts, updates = self._plan[k % self.schedule.period]
        new = [_sum_row(row, x, u0, u1) for row in self._rows]
        new += x[4:N_BASE]
        new += x[N_BASE:]
        sched = self.schedule
        for i in shifts:
            r, d = sched.registers[i], sched.delays[i]
            for j in range(d - 1, 0, -1):
                new[r + j] = x[r + j - 1]
            new[r] = x[i]
        y = (m0, m1, m2, m3, acc_z)
        for i, gain in updates:
            if i == 4:
                c = self._acc
                pred = (c[0] * new[0] + c[1] * new[1] + c[2] * new[2] + c[3] * new[3] + new[4]
                        + c[4] * u0 + c[5] * u1 + new[BIAS])
            elif sched.delays[i]:
                pred = new[sched.registers[i] + sched.delays[i] - 1]
            else:
                pred = new[i]
            e = y[i] - pred
            self._innov[i] = e
            new = [v + g * e for v, g in zip(new, gain, strict=True)]
        self._x = new
        self._k = k + 1
        return new[0], new[1], new[2], new[3], new[4], new[5]

    def _init(self, m0, m1, m2, m3) -> None:
        x = [m0, m1, m2, m3, 0.0, 0.0] + [0.0] * (self.n - N_BASE)
        for i in range(4):
            r = self.schedule.registers[i]
            for j in range(self.schedule.delays[i]):
                x[r + j] = (m0, m1, m2, m3)[i]
        self._x = x

    def _bad(self, meas, flaps, acc_z) -> None:
        names = ("z_meas", "theta_meas", "z_dot_meas", "theta_dot_meas", "flap_fore",
                 "flap_aft", "acc_z_meas")
        for name, v in zip(names, (*meas, *flaps, acc_z), strict=True):
            if not math.isfinite(v):
                raise ValueError(f"{COMPONENT}.step: input {name} = {v!r}: must be finite")


def _sum_row(row: tuple, x: list, u0: float, u1: float) -> float:
    """row . [x0..x5, u0, u1] summed left to right (the transition of one xi component)."""
    return (row[0] * x[0] + row[1] * x[1] + row[2] * x[2] + row[3] * x[3] + row[4] * x[4]
            + row[5] * x[5] + row[6] * u0 + row[7] * u1)
