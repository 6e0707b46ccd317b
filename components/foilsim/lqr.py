"""LQR baseline: linear state feedback with integral action on heave, on the nominal linear model.

A reference row for the sliding-mode controllers (the paper compares no linear baseline). The
design model is the loop the controller commands: the plant's linearization at trim
(``foilsim.plant.linearize``, docs/model.md section 3) in the measured coordinates xi = [z,
theta, z_dot, theta_dot] (the estimator's form, :func:`foilsim.estimator.linear_model`),

    xi_dot = A xi + B delta,    delta = [flap_fore, flap_aft] [rad] (the applied flaps),

sampled with the flaps held over the macro step h (zero-order hold, [F G; 0 I] = expm([A B; 0
0] h), :func:`foilsim.estimator.expm`), augmented with the integral of the heave error
(forward Euler, exactly what the law below does) and, when the controller is told a servo lag
T > 0 (``servo_time_constant``), with the servo per flap sampled exactly at h:

    e = xi - xi_d,   x_I,{n+1} = x_I,n + h e_z,n,
    ideal servo (T = 0, the paper):  delta_n = u_n,            s = [e, x_I]            (5 states)
    servo lag T > 0:  delta_{n+1} = a delta_n + (1 - a) u_n,   a = exp(-h/T),
                      e_{n+1} = F e_n + G delta_{n+1},         s = [e, x_I, d_f, d_a]  (7 states)

d = delta_n - u_ff, the flaps applied over the step just ended, as deviations from the
feed-forward below. The plant is driven by the flap the servo holds over the step, delta_{n+1}
(the loop's Gauss-Seidel order, ``foilsim.closed_loop``: the servo is stepped with the new
command before the plant advances), so F_s = [F 0 aG; h e_z' 1 0; 0 0 aI], G_s = [(1-a)G; 0;
(1-a)I]. Approximation: the servo moves continuously within the step; the design holds its
end-of-step angle over the step (ZOH of delta), as the co-simulation does.

Gains by Bryson's rule (docs/decisions.md, "LQR baseline"): every quantity that has a limit is
weighted by 1 / limit^2, per sample

    J = sum_n s_n' Q s_n + 2 s_n' N u_n + u_n' R u_n,
    Q = diag(1/e_z^2, 1/e_theta^2, 0, 0, 1/(e_z T_s)^2 [, 0, 0]),   R = diag(1/u_max^2, 1/u_max^2),

e_z, e_theta the largest acceptable heave and pitch errors, T_s the time over which an error
e_z may persist (so e_z T_s is the largest acceptable heave-error integral), u_max the flap
limit. When the controller is also told the servo's rate limit r_max > 0
(``servo_rate_limit``; only with T > 0), the flap rate over the step,

    (delta_{n+1} - delta_n) / h = c (u_n - delta_n),   c = (1 - a)/h,   y = C s + D u,
    C = [0 ... 0, -c I],  D = c I,  weight W = I / r_max^2:
    Q += C'WC,  R += D'WD,  N = C'WD   (N = 0 without a rate weight).

K = (R + G' P G)^-1 (G' P F + N') with P the stabilizing solution of the discrete algebraic
Riccati equation P = F'PF - (F'PG + N)(R + G'PG)^-1 (G'PF + N') + Q, computed once per design
(:func:`design`, cached) by the structure-preserving doubling algorithm (:func:`solve_dare`,
which removes N by the substitution u = v - R^-1 N' s).

Control law, per sample (no computational delay: the command of the sample acts over the next
step, as in the design model):

    u_ff = B2^-1 (x_d_ddot - A2 xi_d)           (A2, B2: the z_ddot, theta_ddot rows of A, B)
    u    = clip(u_ff - K s, -u_max, u_max),    then x_I <- x_I + h e_z,

xi_d = [z_ref, theta_ref, z_ref_dot, theta_ref_dot]: the nominal feed-forward that holds the
linear model on the reference; the integrator removes the steady heave error the +-10 %
coefficient perturbation leaves (docs/decisions.md). With T > 0 the controller carries a
replica of the servo it was told (a :class:`foilsim.actuator.FlapServo` with the lag, the rate
limit and u_max as position limit: the actuator's own equations), driven by its own commands:
delta_n is the replica's angle, stepped with u after the command. Information set: the states
and the references with their derivatives, as TSMC (the paper's baseline without disturbance
compensation): no observer estimate, no anti-windup input. The command is limited to the flap
bound of the design, u_max (an unbounded linear command is no flap angle; with the ideal servo
at the same limit the flaps are unchanged). Outputs: the commands [rad] and, in the slots of
the sliding variables, s_z = x_I [m s] and s_theta = 0.

Reproducibility: the design (expm, exp(-h/T), the doubling iteration, the small inverses) and
the law are plain Python float expressions or numpy ELEMENTWISE operations in an order fixed
here; no BLAS or LAPACK call reaches a gain or a command (scipy.linalg.solve_discrete_are is the
tests' oracle). Units SI, rad; signs as the plant (docs/model.md section 2): z positive DOWN,
theta BOW UP, flaps positive = more lift.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from foilsim.actuator import ActuatorParameters, FlapServo
from foilsim.declarations import parameter
from foilsim.estimator import _real, expm, linear_model
from foilsim.fractional import MEMORY_MODES
from foilsim.pairs import checked_pair, float_pairs
from foilsim.plant import NOMINAL, Coefficients

__all__ = ["Lqr", "LqrDesign", "LqrGains", "design", "solve_dare"]

COMPONENT = "Lqr"
STATE_VERSION = 2
MAX_DOUBLING = 60
"""Cap on the doubling iterations (quadratic convergence: about 10-20 are needed)."""
DARE_TOLERANCE = 1e-14
"""Relative change of P between two doubling iterations at convergence."""
_DEG = math.pi / 180.0
_RULE = "docs/decisions.md, 'LQR baseline' (Bryson's rule)"


@dataclass(frozen=True)
class LqrGains:
    """The Bryson maxima of the LQR design (module docstring; sources in docs/decisions.md).

    Attributes
    ----------
    max_error : (float, float)
        Largest acceptable heave [m] and pitch [rad] error. Default (0.076 m, 0.935 deg): the
        largest heave RMSE of paper Table 3 and pitch RMSE of paper Table 5 (both TSMC at 60
        deg), the errors of the paper's worst controller in the same sea (the robustness map's
        "stops working" threshold, docs/decisions.md).
    settle_time : float
        T_s [s]: the largest acceptable heave-error integral is max_error_z * T_s. Default 3.3 s,
        the paper's longest tracking convergence time (Sec. 4.2, TSMC case 2).
    max_flap : float
        u_max [rad], both flaps. Default 45 deg, the flap limit (paper Sec. 4.1).
    integral : bool
        Integral action on heave (default true); false: plain state feedback (4 states).
    servo_time_constant : float
        T [s], the lag of the servo the controller commands, put in the design model (two
        more states) and replicated at run time. Default 0, the ideal servo (the paper).
    servo_rate_limit : float
        r_max [rad/s], the rate limit of that servo: the flap rate weighted 1/r_max^2 and
        replicated. Default 0 = none (the paper). > 0 needs servo_time_constant > 0.
    """

    max_error: tuple = parameter((0.076, 0.935 * _DEG), ("m", "rad"), (1e-6, 10.0),
                                 "largest acceptable error (Bryson's rule)",
                                 "paper Tables 3 and 5, largest RMSE (TSMC, 60 deg); " + _RULE)
    settle_time: float = parameter(3.3, "s", (1e-3, 1e3), "T: largest acceptable heave-error "
                                   "integral = max_error_z * T (Bryson's rule)",
                                   "paper Sec. 4.2, longest convergence time; " + _RULE)
    max_flap: float = parameter(45.0 * _DEG, "rad", (1e-4, math.pi / 2), "largest acceptable "
                                "flap angle (Bryson's rule)", "paper Sec. 4.1 (+-45 deg); " + _RULE)
    integral: bool = parameter(True, "1", None, "integral action on heave (true) or plain "
                               "state feedback (false)", _RULE)
    servo_time_constant: float = parameter(0.0, "s", (0.0, 10.0), "lag of the servo the LQR "
                                           "commands (design model and replica); 0 = ideal",
                                           "the paper's ideal servo; " + _RULE)
    servo_rate_limit: float = parameter(0.0, "rad/s", (0.0, 100.0), "rate limit of the servo "
                                        "the LQR commands (Bryson weight and replica); 0 = none",
                                        "the paper's ideal servo; " + _RULE)

    def __post_init__(self):
        o = "LqrGains"
        for name, lo, hi in (("settle_time", 1e-3, 1e3), ("max_flap", 1e-4, math.pi / 2),
                             ("servo_time_constant", 0.0, 10.0),
                             ("servo_rate_limit", 0.0, 100.0)):
            v = getattr(self, name)
            if not _real(v) or not lo <= v <= hi:
                raise ValueError(f"{o}.{name} = {v!r}: allowed range is [{lo:g}, {hi:g}]")
        if self.servo_rate_limit > 0 and self.servo_time_constant == 0:
            raise ValueError(f"{o}.servo_rate_limit = {self.servo_rate_limit!r} rad/s with "
                             "servo_time_constant = 0: a rate weight needs the servo lag in the "
                             "design model (allowed: servo_rate_limit = 0, or "
                             "servo_time_constant in (0, 10] s)")
        try:
            ez, eth = self.max_error
        except (TypeError, ValueError):
            raise ValueError(f"{o}.max_error = {self.max_error!r}: need (heave [m], pitch "
                             "[rad])") from None
        for label, v in (("max_error_z", ez), ("max_error_theta", eth)):
            if not _real(v) or not 1e-6 <= v <= 10.0:
                raise ValueError(f"{o}.{label} = {v!r}: allowed range is [1e-06, 10]")
        if not isinstance(self.integral, (bool, np.bool_)):
            raise ValueError(f"{o}.integral = {self.integral!r}: must be true or false")

    def weights(self) -> tuple[tuple[float, ...], tuple[float, float]]:
        """(diag Q, diag R) of the position weights of the module docstring (Q of length 5, or
        4 without integral; the servo states and the rate weight: :func:`design`)."""
        ez, eth = (float(v) for v in self.max_error)
        q = (1.0 / (ez * ez), 1.0 / (eth * eth), 0.0, 0.0)
        if self.integral:
            ei = ez * float(self.settle_time)
            q += (1.0 / (ei * ei),)
        r = 1.0 / (float(self.max_flap) * float(self.max_flap))
        return q, (r, r)


# ---------------------------------------------------------------------------------------------
# fixed-order linear algebra on lists of rows (design time only)
# ---------------------------------------------------------------------------------------------
def _mm(a: list, b: list) -> list:
    """a b, each entry summed over j = 0, 1, ... in this order."""
    cols = len(b[0])
    out = []
    for row in a:
        line = []
        for c in range(cols):
            s = row[0] * b[0][c]
            for j in range(1, len(b)):
                s = s + row[j] * b[j][c]
            line.append(s)
        out.append(line)
    return out


def _t(a: list) -> list:
    return [list(col) for col in zip(*a, strict=True)]


def _add(a: list, b: list) -> list:
    return [[x + y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)]


def _eye(n: int) -> list:
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def _inv(a: list) -> list:
    """a^-1 by Gauss-Jordan elimination with partial pivoting (ValueError if singular)."""
    n = len(a)
    m = [list(row) + e for row, e in zip(a, _eye(n), strict=True)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        if m[p][c] == 0.0:
            raise ValueError(f"{COMPONENT}: singular matrix in the Riccati design")
        m[c], m[p] = m[p], m[c]
        piv = m[c][c]
        m[c] = [v / piv for v in m[c]]
        for r in range(n):
            if r != c and m[r][c] != 0.0:
                f = m[r][c]
                m[r] = [v - f * w for v, w in zip(m[r], m[c], strict=True)]
    return [row[n:] for row in m]


def _sym(a: list) -> list:
    n = len(a)
    return [[(a[i][j] + a[j][i]) * 0.5 for j in range(n)] for i in range(n)]


def _sub(a: list, b: list) -> list:
    return [[x - y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)]


def solve_dare(f: list, g: list, q: list, r: list, s: list | None = None) -> list:
    """Stabilizing P of P = F'PF - (F'PG + S)(R + G'PG)^-1 (G'PF + S') + Q (structure-preserving
    doubling).

    A cross weight S (cost 2 x'S u) is removed first by the substitution u = v - R^-1 S' x:
    F <- F - G R^-1 S', Q <- Q - S R^-1 S' (the same P; the gain of u is K_v + R^-1 S' =
    (R + G'PG)^-1 (G'PF + S')). S = None: no cross weight (no operation).

    A_0 = F, G_0 = G R^-1 G', H_0 = Q; with W = I + G_k H_k,
    A_{k+1} = A_k W^-1 A_k,  G_{k+1} = G_k + A_k W^-1 G_k A_k',  H_{k+1} = H_k + A_k' H_k W^-1 A_k;
    H_k -> P quadratically when (F, G) is stabilizable and (F, Q^1/2) detectable (Chu, Fan, Lin,
    Wang, "Structure-preserving algorithms for periodic discrete-time algebraic Riccati
    equations", Int. J. Control 77 (2004)). Lists of rows in, list of rows out; ValueError if
    not converged within MAX_DOUBLING iterations."""
    n, r_inv = len(f), _inv(r)
    if s is not None:
        rs = _mm(r_inv, _t(s))  # R^-1 S'
        f, q = _sub(f, _mm(g, rs)), _sub(q, _mm(s, rs))
    a_k, h_k = [list(row) for row in f], _sym(q)
    g_k = _sym(_mm(_mm(g, r_inv), _t(g)))
    for _ in range(MAX_DOUBLING):
        w_inv = _inv(_add(_eye(n), _mm(g_k, h_k)))
        wa = _mm(w_inv, a_k)
        h_new = _sym(_add(h_k, _mm(_mm(_t(a_k), h_k), wa)))
        g_k = _sym(_add(g_k, _mm(_mm(a_k, _mm(w_inv, g_k)), _t(a_k))))
        a_k = _mm(a_k, wa)
        scale = max(abs(v) for row in h_new for v in row)
        change = max(abs(x - y) for rn, ro in zip(h_new, h_k, strict=True)
                     for x, y in zip(rn, ro, strict=True))
        h_k = h_new
        if not math.isfinite(scale):
            break
        if change <= DARE_TOLERANCE * scale:
            return h_k
    raise ValueError(f"{COMPONENT}: the Riccati doubling iteration did not converge in "
                     f"{MAX_DOUBLING} iterations (check max_error, max_flap, settle_time)")


# ---------------------------------------------------------------------------------------------
# design
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LqrDesign:
    """The design of one (gains, step, coefficients): the sampled augmented model (F, G), the
    weights Q, R and the cross weight N (zeros without a rate weight), P, the gain K (2 x n,
    columns [e (4), x_I, d_fore, d_aft] as present: n = 4, 5, 6 or 7) and the feed-forward
    matrix C (2 x 6) with u_ff = C [z_ref, theta_ref, z_ref_dot, theta_ref_dot, z_ref_ddot,
    theta_ref_ddot]. Lists of rows."""

    f: tuple
    g: tuple
    q: tuple
    r: tuple
    p: tuple
    k: tuple
    feedforward: tuple
    cross: tuple = ()


def _sampled(a: np.ndarray, b: np.ndarray, h: float, integral: bool,
             lag: float) -> tuple[list, list]:
    """(F, G) of the module docstring; ``lag`` = a = exp(-h/T), or None (ideal servo)."""
    m = np.zeros((6, 6))
    m[:4, :4] = a
    m[:4, 4:] = b
    e = expm(m * h).tolist()
    f = [row[:4] for row in e[:4]]
    g = [row[4:] for row in e[:4]]
    if integral:  # x_I <- x_I + h e_z
        f = [row + [0.0] for row in f] + [[h, 0.0, 0.0, 0.0, 1.0]]
        g = g + [[0.0, 0.0]]
    if lag is not None:  # delta_{n+1} = a delta_n + (1 - a) u_n drives the plant over the step
        n, b1 = len(f), 1.0 - lag
        f = ([row + [lag * g0, lag * g1] for row, (g0, g1) in zip(f, g, strict=True)]
             + [[0.0] * n + [lag, 0.0], [0.0] * n + [0.0, lag]])
        g = [[b1 * g0, b1 * g1] for g0, g1 in g] + [[b1, 0.0], [0.0, b1]]
    return f, g


def _weights(gains: LqrGains, n: int, h: float, lag) -> tuple[list, list, list | None]:
    """Q (n x n), R (2 x 2) and N (n x 2, or None) of the module docstring."""
    qd, rd = gains.weights()
    qd = qd + (0.0,) * (n - len(qd))  # the servo states: no position weight
    q = [[qd[i] if i == j else 0.0 for j in range(n)] for i in range(n)]
    r = [[rd[0], 0.0], [0.0, rd[1]]]
    rate = float(gains.servo_rate_limit)
    if lag is None or rate == 0.0:
        return q, r, None
    c = (1.0 - lag) / h
    w = c * c / (rate * rate)  # C'WC, D'WD and C'WD per flap: c^2 W, c^2 W, -c^2 W
    nw = [[0.0, 0.0] for _ in range(n)]
    for i in range(2):
        q[n - 2 + i][n - 2 + i] += w
        r[i][i] += w
        nw[n - 2 + i][i] = -w
    return q, r, nw


@functools.lru_cache(maxsize=16)
def design(gains: LqrGains, step: float, coeffs: Coefficients = NOMINAL) -> LqrDesign:
    """The LQR design of the module docstring (a pure function of immutable arguments, cached:
    every run of a study builds the same controller)."""
    a, b = linear_model(coeffs)
    h, tau = float(step), float(gains.servo_time_constant)
    lag = math.exp(-h / tau) if tau > 0.0 else None
    f, g = _sampled(a, b, h, bool(gains.integral), lag)
    q, r, nw = _weights(gains, len(f), h, lag)
    p = solve_dare(f, g, q, r, nw)
    gtp = _mm(_t(g), p)
    gpf = _mm(gtp, f)
    if nw is not None:
        gpf = _add(gpf, _t(nw))
    k = _mm(_inv(_add(r, _mm(gtp, g))), gpf)
    a2, b2 = a.tolist()[2:], b.tolist()[2:]
    ff = _mm(_inv(b2), [[-v for v in row] + [1.0 if j == i else 0.0 for j in range(2)]
                        for i, row in enumerate(a2)])
    rows = lambda m: tuple(tuple(float(v) for v in row) for row in m)  # noqa: E731
    cross = nw if nw is not None else [[0.0, 0.0] for _ in f]
    return LqrDesign(rows(f), rows(g), rows(q), rows(r), rows(p), rows(k), rows(ff), rows(cross))


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------
class Lqr:
    """The LQR baseline of the module docstring, one :meth:`step_values` call per sample.

    Parameters
    ----------
    lqr : LqrGains
        The Bryson maxima and the servo the controller is told (defaults: docs/decisions.md,
        "LQR baseline"; the ideal servo).
    step : float
        Sample period h [s] (the macro step), finite and > 0.
    memory : str
        Unused (no fractional operator); accepted for the controllers' uniform signature.
    coefficients : Coefficients
        The design model's coefficients (default the nominal ones).
    """

    kind = "lqr"
    excess_source = "servo"
    """The excess input is not used (no anti-windup); named for the loop's uniform interface."""

    def __init__(self, lqr: LqrGains = LqrGains(), step: float = 5e-3, memory: str = "bounded",
                 coefficients: Coefficients = NOMINAL):
        if not isinstance(lqr, LqrGains):
            raise ValueError(f"{COMPONENT}: lqr must be LqrGains, got {lqr!r}")
        if not (_real(step) and step > 0):
            raise ValueError(f"{COMPONENT}: step = {step!r} s: must be finite and > 0")
        if memory not in MEMORY_MODES:
            raise ValueError(f"{COMPONENT}: memory = {memory!r}: allowed values are "
                             f"{MEMORY_MODES}")
        if not isinstance(coefficients, Coefficients):
            raise ValueError(f"{COMPONENT}: coefficients must be Coefficients, got "
                             f"{coefficients!r}")
        self.gains, self.h = lqr, float(step)
        self.design = design(lqr, self.h, coefficients)
        self._integral = bool(lqr.integral)
        self._limit = float(lqr.max_flap)
        self._servo = None  # the replica of the servo the design was told (T > 0)
        k = [list(row) for row in self.design.k]
        if lqr.servo_time_constant > 0.0:
            self._servo = FlapServo(ActuatorParameters(
                limit_fore=self._limit, limit_aft=self._limit,
                rate_limit=float(lqr.servo_rate_limit),
                time_constant=float(lqr.servo_time_constant)))
            self._kd = tuple(tuple(row[-2:]) for row in k)
            k = [row[:-2] for row in k]
        self._k = tuple(tuple(row) + (0.0,) * (5 - len(row)) for row in k)
        self._ff = self.design.feedforward
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first sample (x_I = 0, the replica's flaps at 0)."""
        self._n = 0
        self._xi = 0.0
        if self._servo is not None:
            self._servo.reset()

    @property
    def integral_state(self) -> float:
        """x_I, the integral of the heave error [m s]."""
        return self._xi

    @property
    def servo_flap(self) -> tuple[float, float] | None:
        """delta, the replica servo's angles (fore, aft) [rad]; None with the ideal servo."""
        return None if self._servo is None else self._servo.flap_values

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, floats round-trip exactly): the sample
        count, x_I and the replica servo's state (None with the ideal servo)."""
        servo = None if self._servo is None else self._servo.get_state()
        return {"format": "foilsim.lqr.Lqr", "version": STATE_VERSION, "n": self._n,
                "x_int": self._xi, "servo": servo}

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly (validated whole first)."""
        if not isinstance(state, dict) or state.get("format") != "foilsim.lqr.Lqr" or state.get(
                "version") != STATE_VERSION:
            raise ValueError(f"{COMPONENT}.set_state: state {state!r}: expected format "
                             f"'foilsim.lqr.Lqr', version {STATE_VERSION}")
        n, xi = state.get("n"), state.get("x_int")
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"{COMPONENT}.set_state: n = {n!r}: allowed range is whole "
                             "numbers >= 0")
        if not isinstance(xi, float) or not math.isfinite(xi):
            raise ValueError(f"{COMPONENT}.set_state: x_int = {xi!r}: must be a finite float")
        servo = self._checked_servo_state(state.get("servo", "missing"))
        self._n, self._xi = n, xi
        if servo is not None:
            self._servo.set_state(servo)

    def _checked_servo_state(self, servo):
        """The replica's state of a :meth:`get_state` dict, validated (ValueError)."""
        where = f"{COMPONENT}.set_state: servo = {servo!r}"
        if self._servo is None:
            if servo is not None:
                raise ValueError(f"{where}: must be null (the design has the ideal servo)")
            return None
        lim = self._limit
        if not isinstance(servo, dict) or set(servo) != {"flap", "position_limited",
                                                         "rate_limited"}:
            raise ValueError(f"{where}: expected the replica servo's state (flap, "
                             "position_limited, rate_limited)")
        flap = servo["flap"]
        if not (isinstance(flap, list) and len(flap) == 2 and all(
                isinstance(v, float) and math.isfinite(v) and abs(v) <= lim for v in flap)):
            raise ValueError(f"{where}: flap must be 2 floats within +-{lim!r} rad")
        for key in ("position_limited", "rate_limited"):
            flags = servo[key]
            if not (isinstance(flags, list) and len(flags) == 2
                    and all(isinstance(v, bool) for v in flags)):
                raise ValueError(f"{where}: {key} must be 2 booleans")
        return servo

    def step_values(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current sample (d_hat and excess are validated, not used).

        Parameters
        ----------
        x1, x2 : pairs
            [z, theta] (m, rad) and [z_dot, theta_dot] (m/s, rad/s).
        xd, xd_dot, xd_ddot : pairs
            Reference [z_ref, theta_ref] and its first two derivatives.

        Returns
        -------
        (cmd_fore, cmd_aft, x_I, 0.0, 0.0) : floats ([rad], [rad], [m s]).
        """
        vals = (x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
        if not float_pairs(vals):
            vals = tuple(checked_pair(f"{COMPONENT}.step", name, v) for name, v in zip(
                ("x1", "x2", "xd", "xd_dot", "xd_ddot", "d_hat", "excess"), vals, strict=True))
        (z, th), (zd, thd), (zr, thr), (zrd, thrd), (zrdd, thrdd) = vals[:5]
        e0, e1, e2, e3, xi = z - zr, th - thr, zd - zrd, thd - thrd, self._xi
        (c00, c01, c02, c03, c04, c05), (c10, c11, c12, c13, c14, c15) = self._ff
        (k00, k01, k02, k03, k04), (k10, k11, k12, k13, k14) = self._k
        uf0 = c00 * zr + c01 * thr + c02 * zrd + c03 * thrd + c04 * zrdd + c05 * thrdd
        uf1 = c10 * zr + c11 * thr + c12 * zrd + c13 * thrd + c14 * zrdd + c15 * thrdd
        fb0 = k00 * e0 + k01 * e1 + k02 * e2 + k03 * e3 + k04 * xi
        fb1 = k10 * e0 + k11 * e1 + k12 * e2 + k13 * e3 + k14 * xi
        servo = self._servo
        if servo is not None:  # d = delta - u_ff, the replica's flaps
            d0, d1 = servo.flap_values
            d0, d1 = d0 - uf0, d1 - uf1
            (k05, k06), (k15, k16) = self._kd
            fb0, fb1 = fb0 + (k05 * d0 + k06 * d1), fb1 + (k15 * d0 + k16 * d1)
        u0, u1 = uf0 - fb0, uf1 - fb1
        if not (math.isfinite(u0) and math.isfinite(u1)):
            raise ValueError(f"{COMPONENT}.step: non-finite command at sample {self._n} "
                             f"(cmd = [{u0!r}, {u1!r}]); inputs out of range")
        lim = self._limit  # the command is bounded by the flap the design allows
        u0, u1 = min(max(u0, -lim), lim), min(max(u1, -lim), lim)
        if self._integral:
            self._xi = xi + self.h * e0
        if servo is not None:  # the replica follows the command sent
            servo.step_values((u0, u1), self.h)
        self._n += 1
        return u0, u1, xi, 0.0, 0.0
