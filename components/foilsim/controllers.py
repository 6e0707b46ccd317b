"""Sliding-mode controllers of the FSHC: TSMC, FOTSMC and AFONTSMC (paper Sec. 3, eqs 18-25, 34).

All three act on the nominal model (``foilsim.plant.nominal_model``, DESIGN section 3)

    x2_dot = f(x1, x2) + B(x1) u + d_w,      x1 = [z, theta], x2 = [z_dot, theta_dot],

with e1 = x1 - x_d, e1_dot = x2 - x_d_dot, sig^r(x) = |x|^r sign(x) (elementwise), r = p/q = 3/5,
and output the commanded flaps u = [cmd_fore, cmd_aft] [rad] (positive = more lift), the sliding
variable S = [s_z, s_theta] and a scalar gain (DESIGN section 7). Units: S_z in m/s (TSMC) or
m s^-alpha (fractional surfaces), S_theta in rad/s or rad s^-alpha; reaching gains in the units of
S per s. Signs: z DOWN, theta BOW UP (DESIGN section 2).

Common structure (one call per macro step h, sample n at t_n = t0 + n h). The controller asks
for the mean tracking-error acceleration a_n over [t_n, t_{n+1}] and inverts the nominal model:

    u_n = B^-1 (a_n + x_d_ddot - f - c d_hat)          (c = 0 for TSMC, 1 otherwise)

(this is the sign fix of eq 24: e1_ddot = x1_ddot - x_d_ddot, so u contains +B^-1 x_d_ddot).
Write S = J + Phi with J the velocity part and Phi = chi e1 + beta sigma(e1) (+ lambda d_hat),
sigma ~ sig^r the nonsingular terminal function (below). The target is a reaching law S_dot = R;
with V = R - Phi_dot (the demand), a_n is solved from it:

- TSMC (paper Sec. 4.2): J = e1_dot, R = -K1 sig_eps^m(S) - K2 sig^n(S) - K_sw sign(S),
  no d_hat (c = 0):  a_n = V_n = R_n - chi e1_dot - beta sigma'(e1) e1_dot.
- FOTSMC: J = D^(alpha-1) e1_dot (Grunwald-Letnikov fractional integral of order 1 - alpha),
  R = -K1 sig_eps^m(S) - K2 sig^n(S) - K tanh(S/eps) with a fixed K, d_hat fed forward:
      a_n = D^(1-alpha)[V]_n  (GL of order 1 - alpha, Riemann-Liouville form, see below).
- AFONTSMC (eqs 19, 21, 23-25): J as FOTSMC, Phi = chi e1 + beta sigma(e1) + lambda d_hat
  (eq 19), a_n = D^(1-alpha)[V]_n with
      R = -K1 sig_eps^m(S) - K2 sig^n(S) - K_hat tanh(S/eps)            (eq 21, in u_r eq 25)
          - (S - B phi) - K_hat Gamma S / (S^T S + eps_s^2)                 (the rest of eq 24)
      Gamma = k3 eps - |S| + 2 |P| |W| + mu |S| + lambda |g| |S|,  mu = 0.2785 (Lemma 3)
      V = R - chi e1_dot - beta sigma'(e1) e1_dot - lambda (d_hat_n - d_hat_{n-1})/h,
  phi the anti-windup state (eq 18) and K_hat the bounded adaptive gain (replacing eq 34). The
  regularised S^+ = S/(S^T S + eps_s^2) replaces S/(S^T S) (singular at S = 0).

Why a = D^(1-alpha)[V] is the CONSISTENT law (the question behind eqs 20 and 24). In continuous
time d/dt D^(alpha-1) e1_dot = D^alpha_RL e1_dot = D^(alpha-1) e1_ddot + e1_dot(0) t^-alpha /
Gamma(1 - alpha), so S_dot = R requires D^(alpha-1) e1_ddot = V (up to the initial-velocity term):
e1_ddot = D^(1-alpha)_RL V. With the GL operators this holds exactly in discrete time: the
backward difference of GL^(alpha-1)(e1_dot) is h GL^(alpha-1) of the acceleration sequence, and
GL^(1-alpha) inverts GL^(alpha-1) exactly, so a_n = GL^(1-alpha)[V_0..V_n] gives
S_{n+1} = S_n + h R_n whenever the model is exact (up to the sampled prediction of Phi). The
Riemann-Liouville form is required: the Caputo form GL^(1-alpha)[V - V_0] drops the constant part
of the demand, S_dot = R - V_0 for ever, and S stays at S(0) (the loop does not regulate). The
first output h^(alpha-1) V_0 is therefore not a spurious start-up spike but the exact demand that
moves S by h R_0 in one step. The initial-velocity term e1_dot(0) t^-alpha / Gamma(1 - alpha) is
not cancelled (that would need an h^-alpha e1_dot(0) kick); it decays and the feedback absorbs it.

Nonsingular terms. beta (p/q) |e1|^(p/q - 1) e1_dot (eqs 20, 24) is singular at e1 = 0, and
K1 sig^m(S) (0 < m < 1) has an infinite gain at S = 0, which makes the sampled loop chatter at
the sampling rate (D^(1-alpha) amplifies that period-2 cycle about (2/h)^(1-alpha) = 11 times at
5 ms). Both use :func:`regularised_sig`: sig^r outside a small zone, a C^1 odd cubic inside, so
sigma' is bounded and never divides by |e1|. beta sigma(e1) enters S and beta sigma'(e1) e1_dot,
its exact time derivative at t_n, enters V (no lagging backward difference).

Anti-windup (eq 18), driven by delta_u = applied - commanded flaps of the previous step (the
actuator's ``excess``), phi in flap space [rad], entering the sliding dynamics as B phi:

    active (|delta_u| > tau):  phi_dot = -k3 phi - nu phi + rho delta_u
                               nu = (|S^T D^(alpha-1)(B delta_u)| + rho^2/2 |delta_u|^2)
                                    / (|phi|^2 + eps_phi^2)    (only if ``normalisation``)
    inactive:                  phi_dot = -k3 phi   (``unsaturated='decay'``) or 0 ('hold').

Discretised exactly for the linear part and implicitly (frozen nu) for the nonlinear part, so it is
stable for every step. Adaptive gain (bounded replacement of eq 34, which has a strictly positive
right-hand side and grows without bound):

    K_hat_dot = gamma (|S| - sigma (K_hat - K_min)),  projected on [K_min, K_max]

(sigma-modification with leakage to K_min = the FOTSMC gain; exact exponential update per step,
then clipped). Every choice above is documented with its reason in docs/decisions.md.

Paper: Niu et al. (2025) Sec. 3.2-3.3 and 4.2; DESIGN.md section 7 lists the paper's defects.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from foilsim.fractional import GrunwaldLetnikov
from foilsim.pairs import fast_pair, sign
from foilsim.plant import NOMINAL, Coefficients, _flap_accelerations, _nominal_terms

__all__ = [
    "AdaptiveGains",
    "Afontsmc",
    "AntiWindupGains",
    "ControllerGains",
    "ControllerOutput",
    "FractionalGains",
    "Fotsmc",
    "Tsmc",
    "TsmcGains",
    "CONTROLLER_KINDS",
    "make_controller",
]

STATE_VERSION = 1
MEMORY_MODES = ("bounded", "full")
CONTROLLER_KINDS = ("tsmc", "fotsmc", "afontsmc")
MU_TANH = 0.2785
"""Constant of Lemma 3 (eq 22): 0 <= |x| - x tanh(x/eps) <= mu eps."""


# ------------------------------------------------------------------------------------------------
# validation helpers
# ------------------------------------------------------------------------------------------------
def _real(owner: str, name: str, value, lo=-math.inf, hi=math.inf, lo_open=False, unit=""):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a real number")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        left = "(" if lo_open else "["
        raise ValueError(
            f"{owner}.{name} = {value!r} {unit}: allowed range is {left}{lo:g}, {hi:g}]".replace(
                "  ", " "
            )
        )
    return v


def _pair(owner: str, name: str, value, lo=0.0, lo_open=True, unit=""):
    try:
        vals = tuple(value)
    except TypeError:
        raise ValueError(f"{owner}.{name} = {value!r}: need 2 values [z, theta]") from None
    if len(vals) != 2:
        raise ValueError(f"{owner}.{name} = {value!r}: need 2 values [z, theta]")
    for i, v in enumerate(vals):
        _real(owner, f"{name}[{i}]", v, lo=lo, lo_open=lo_open, unit=unit)
    return vals


def regularised_sig(e, r: float, e_c: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounded-slope sig^r, sigma(e) ~ sig^r(e) for 0 < r < 1, and its derivative sigma'(e).

    sigma(e) = sig^r(e) for |e| >= e_c; inside, the C^1 odd cubic e_c^r (a x + b x^3), x = e/e_c,
    a = (3 - r)/2, b = (r - 1)/2, which matches value and slope at |e| = e_c. sigma' is bounded by
    a e_c^(r-1) (its value at 0): beta sigma'(e1) e1_dot is never singular, and a reaching term
    K sigma(S) has a finite gain at S = 0, so it does not chatter at the sampling rate.

    Parameters
    ----------
    e : array_like
        Error [m or rad].
    r : float
        Exponent p/q in (0, 1).
    e_c : float
        Half-width of the regularised zone, > 0.

    Returns
    -------
    (sigma, dsigma) : ndarray, ndarray
    """
    e = np.asarray(e, dtype=float)
    ae = np.abs(e)
    outer = ae >= e_c
    x = np.where(outer, 0.0, e / e_c)
    a, b = 0.5 * (3.0 - r), 0.5 * (r - 1.0)
    sig_in = e_c**r * (a * x + b * x**3)
    dsig_in = e_c ** (r - 1.0) * (a + 3.0 * b * x * x)
    safe = np.where(outer, ae, 1.0)  # never evaluates |e|^(r-1) inside the zone
    sig_out = np.sign(e) * safe**r
    dsig_out = r * safe ** (r - 1.0)
    return np.where(outer, sig_out, sig_in), np.where(outer, dsig_out, dsig_in)


def _vec(owner: str, name: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (2,):
        raise ValueError(f"{owner}.step: {name} must hold 2 values, got shape {np.shape(value)}")
    for i in range(2):
        if not math.isfinite(v[i]):
            raise ValueError(f"{owner}.step: {name}[{i}] = {v[i]!r}: must be finite")
    return v


def _vec2(owner: str, name: str, value) -> tuple[float, float]:
    """:func:`_vec` as two Python floats (fast path: :func:`foilsim.pairs.fast_pair`)."""
    pair = fast_pair(value)
    if pair is not None:
        return pair
    a, b = _vec(owner, name, value).tolist()  # the checked path (raises with the message)
    return a, b


def _powers(values, exponent) -> list:
    """values ** exponent computed by numpy, as a list of floats.

    The per-step code works on Python floats but takes its powers from numpy: numpy's ``**``
    (vectorized pow; sqrt, square and reciprocal for the exponents 0.5, 2 and -1) rounds
    differently from ``math.pow`` in the last bit, and the results must not depend on it.
    """
    return (np.array(values) ** exponent).tolist()


class _RegularisedSig:
    """:func:`regularised_sig` of one (r, e_c) on two Python floats, the per-step form.

    The same floating-point operations as the array function (with its powers from numpy,
    :func:`_powers`), the constants e_c^r, e_c^(r-1), a, b computed once.
    """

    def __init__(self, r: float, e_c: float):
        self.r, self.e_c = r, e_c
        self.r1 = r - 1.0
        self.a, self.b = 0.5 * (3.0 - r), 0.5 * (r - 1.0)
        self.b3 = 3.0 * self.b
        self.c_sig = e_c**r
        self.c_dsig = e_c ** (r - 1.0)

    def pair(self, e0: float, e1: float, slope: bool = True):
        """(sigma(e0), sigma(e1), sigma'(e0), sigma'(e1)); the slopes are None if not slope."""
        ec = self.e_c
        ae0, ae1 = abs(e0), abs(e1)
        out0, out1 = ae0 >= ec, ae1 >= ec
        d0 = d1 = None
        if not (out0 and out1):  # the cubic inside the zone (x = 0 outside, as the array form)
            x0 = 0.0 if out0 else e0 / ec
            x1 = 0.0 if out1 else e1 / ec
            c0, c1 = _powers((x0, x1), 3)
            a, b, b3 = self.a, self.b, self.b3
            s0 = self.c_sig * (a * x0 + b * c0)
            s1 = self.c_sig * (a * x1 + b * c1)
            if slope:
                d0 = self.c_dsig * (a + b3 * x0 * x0)
                d1 = self.c_dsig * (a + b3 * x1 * x1)
        if out0 or out1:  # sig^r outside (|e| = 1 where unused, as the array form)
            safe = (ae0 if out0 else 1.0, ae1 if out1 else 1.0)
            p0, p1 = _powers(safe, self.r)
            if out0:
                s0 = sign(e0) * p0
            if out1:
                s1 = sign(e1) * p1
            if slope:
                q0, q1 = _powers(safe, self.r1)
                if out0:
                    d0 = self.r * q0
                if out1:
                    d1 = self.r * q1
        return s0, s1, d0, d1


def _floats(a) -> list:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


# ------------------------------------------------------------------------------------------------
# gains
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerGains:
    """Gains COMMON to the three controllers, used identically by all (DESIGN section 7).

    Attributes
    ----------
    chi : (float, float)
        Linear surface gain diag(chi_z, chi_theta) [1/s (TSMC), s^-alpha (fractional surfaces)].
        Default (2, 2): the fractional surface D^0.6 e = -chi e - beta sig^0.6(e) then brings a
        0.2 m heave offset into the 5 % band in 2.8 s, the paper's tracking convergence times
        2.6-3.3 s (docs/decisions.md). Allowed (0, inf).
    beta : float
        Terminal-term gain [m^(1-p/q)/s (heave)]. Default 0.5 (same reason). Allowed [0, inf).
    p, q : int
        Exponent p/q of the terminal term, odd, 0 < p < q < 2p. Default 3, 5 (paper Sec. 3.3).
    k1 : (float, float)
        Power reaching gains diag(k_a1, k_b1) [S^(1-m)/s]. Default (1.5, 1.5): the reaching phase
        from S(0) ~ 0.6 (0.2 m offset) lasts about 1 s (docs/decisions). Allowed (0, inf).
    k2 : (float, float)
        Second power reaching gains diag(k_a2, k_b2). Default (0.01, 0.01) (paper Sec. 4.2).
    m, n : float
        Exponents of the reaching law, 0 < m < 1 < n. Default 0.5, 1.2 (paper Sec. 4.2).
    eps : float
        Boundary layer of the reaching law [units of S]: tanh(S/eps), and the zone |S| < eps where
        sig^m(S) of K1 sig^m(S) is replaced by the C^1 cubic of :func:`regularised_sig` (sig^m has
        an infinite gain at S = 0, which makes the sampled loop chatter at the sampling rate,
        amplified about (2/h)^(1-alpha) = 11 times by D^(1-alpha) at 5 ms). Default 0.05: the
        slopes at S = 0, K_max/eps = 60 1/s and 1.25 K1 eps^(m-1) = 8.4 1/s, times h stay below
        0.35 at h = 5 ms (docs/decisions). Allowed (0, inf).
    terminal_eps : float
        e_c, half-width of the zone |e1| < e_c where sig^(p/q)(e1) is replaced by a C^1 cubic
        (:func:`regularised_sig`) [m or rad]. Default 1e-3: below the errors of interest
        (1 mm, 0.06 deg), it bounds the slope of the terminal term to 1.2 beta e_c^(p/q-1)
        = 9.5 1/s (docs/decisions). Allowed (0, inf).
    disturbance_bound : (float, float)
        W, bound of the lumped disturbance [m/s^2, rad/s^2] (paper's W, eqs 24, 34). Default
        (6, 0.3): above the peaks of dZ, dM at Hs = 1.5 m, 30-150 deg (5.6 m/s^2, 0.26 rad/s^2
        over 100 s, DESIGN section 4 wave model). Allowed (0, inf).
    """

    chi: tuple = (2.0, 2.0)
    beta: float = 0.5
    p: int = 3
    q: int = 5
    k1: tuple = (1.5, 1.5)
    k2: tuple = (0.01, 0.01)
    m: float = 0.5
    n: float = 1.2
    eps: float = 0.05
    terminal_eps: float = 1e-3
    disturbance_bound: tuple = (6.0, 0.3)

    def __post_init__(self):
        o = "ControllerGains"
        for name in ("chi", "k1", "disturbance_bound"):
            _pair(o, name, getattr(self, name))
        _pair(o, "k2", self.k2, lo=0.0, lo_open=False)
        _real(o, "beta", self.beta, lo=0.0)
        for name in ("p", "q"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1 or v % 2 == 0:
                raise ValueError(f"{o}.{name} = {v!r}: must be an odd positive integer")
        if not self.p < self.q < 2 * self.p:
            raise ValueError(
                f"{o}: p = {self.p}, q = {self.q}: need odd integers with 0 < p < q < 2p "
                "(paper Sec. 3.3)"
            )
        _real(o, "m", self.m, lo=0.0, hi=1.0, lo_open=True)
        if self.m >= 1.0:
            raise ValueError(f"{o}.m = {self.m!r}: allowed range is (0, 1)")
        _real(o, "n", self.n, lo=1.0, lo_open=True)
        _real(o, "eps", self.eps, lo=0.0, lo_open=True)
        _real(o, "terminal_eps", self.terminal_eps, lo=0.0, lo_open=True, unit="m or rad")

    @property
    def ratio(self) -> float:
        """p/q."""
        return self.p / self.q


@dataclass(frozen=True)
class TsmcGains:
    """TSMC-specific gains (paper Sec. 4.2 baseline).

    Attributes
    ----------
    switching_margin : float
        K_sw = switching_margin * W (per channel, W = ``ControllerGains.disturbance_bound``): the
        sign term must exceed the disturbance bound since TSMC has no disturbance compensation.
        Default 1.0 (W already lies above the measured peaks). Allowed [1, inf).
    """

    switching_margin: float = 1.0

    def __post_init__(self):
        _real("TsmcGains", "switching_margin", self.switching_margin, lo=1.0)


@dataclass(frozen=True)
class FractionalGains:
    """Gains of the fractional controllers (FOTSMC and AFONTSMC).

    Attributes
    ----------
    alpha : float
        Fractional order of the surface, 0 < alpha < 1. Default 0.6 (paper Sec. 4.2).
    k_tanh : float
        Fixed tanh reaching gain K of FOTSMC and lower bound / initial value K_min of AFONTSMC's
        K_hat [units of S per s]. Default 0.5: above the observer's estimation error in heave
        (about 0.2 m/s^2 RMS, paper Table 2), docs/decisions. Allowed (0, inf).
    """

    alpha: float = 0.6
    k_tanh: float = 0.5

    def __post_init__(self):
        a = _real("FractionalGains", "alpha", self.alpha, lo=0.0, hi=1.0, lo_open=True)
        if a >= 1.0:
            raise ValueError(f"FractionalGains.alpha = {self.alpha!r}: allowed range is (0, 1)")
        _real("FractionalGains", "k_tanh", self.k_tanh, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class AdaptiveGains:
    """AFONTSMC surface and adaptive-law gains (eqs 19, 24, bounded replacement of eq 34).

    Attributes
    ----------
    lam : float
        lambda, weight of d_hat in S (eq 19) [s]. Default 0.002: the paper gives none; on S = 0
        it shifts the error by about lambda d_hat / chi, so it is kept small (2 mm at 2 m/s^2),
        docs/decisions. Allowed [0, inf).
    gamma : float
        Adaptation rate [1/s per unit of S]. Default 10: with sigma, the time constant
        1/(gamma sigma) = 5 s (a few wave periods: K_hat follows the sea state, not single
        waves). Allowed (0, inf).
    sigma : float
        Leakage (sigma-modification) [units of S]. Default 0.02 = eps / (k_max - k_tanh): K_hat -
        K_min settles at |S|/sigma, so K_hat reaches k_max when |S| stays at the boundary layer
        eps. Allowed (0, inf).
    k_max : float
        Upper projection bound of K_hat. Default 3.0 (boundary-layer slope k_max/eps h = 0.3 at
        5 ms). Allowed (k_tanh, inf).
    robust_term : bool
        Include eq 24's S^+ K_hat Gamma term (regularised). Default True (paper).
    eps_s : float
        Regularisation of S^+ = S/(S^T S + eps_s^2) [units of S]. Default 0.2: the slope of the
        regularised term at S = 0, K_hat Gamma(0)/eps_s^2, then equals the tanh slope K_hat/eps
        (eps_s = sqrt(Gamma(0) eps)). Allowed (0, inf).
    observer_gain_norm : float
        |g| of the observer gain in eq 24 [1/s]. Default 12 (= |diag(10, 12)|, paper Table 2).
        Allowed [0, inf).
    """

    lam: float = 0.002
    gamma: float = 10.0
    sigma: float = 0.02
    k_max: float = 3.0
    robust_term: bool = True
    eps_s: float = 0.2
    observer_gain_norm: float = 12.0

    def __post_init__(self):
        o = "AdaptiveGains"
        _real(o, "lam", self.lam, lo=0.0)
        _real(o, "gamma", self.gamma, lo=0.0, lo_open=True)
        _real(o, "sigma", self.sigma, lo=0.0, lo_open=True)
        _real(o, "k_max", self.k_max, lo=0.0, lo_open=True)
        if not isinstance(self.robust_term, (bool, np.bool_)):
            raise ValueError(f"{o}.robust_term = {self.robust_term!r}: must be True or False")
        _real(o, "eps_s", self.eps_s, lo=0.0, lo_open=True)
        _real(o, "observer_gain_norm", self.observer_gain_norm, lo=0.0)


UNSATURATED_MODES = ("decay", "hold")


@dataclass(frozen=True)
class AntiWindupGains:
    """Anti-windup compensator of eq 18 (AFONTSMC).

    Attributes
    ----------
    enabled : bool
        False removes the compensator (phi = 0, the k3/rho path). Default True.
    k3 : float
        Decay rate [1/s], k3 > 1. Default 3 (paper Sec. 4.2). Also in eq 24's k3 eps.
    rho : float
        Gain of delta_u [1/s]. Default 10 (paper Sec. 4.2).
    p_diag : (float, float)
        P = diag(p1, p2) of the Lyapunov function (27), used as |P| in eq 24. Default
        (1/36, 1/18) (paper Sec. 4.2).
    tau : float
        Activation threshold on |delta_u| [rad] (the paper's |delta| > tau read as the excess:
        the applied angle itself is almost never below a small tau). Default 1e-3 rad.
    unsaturated : str
        'decay' (phi_dot = -k3 phi when inactive, default) or 'hold' (phi_dot = 0, literal
        eq 18). Decay: a held phi would leave a permanent bias B phi in the sliding dynamics.
    normalisation : bool
        Include eq 18's term -(|S^T D^(alpha-1)(B du)| + rho^2/2 du^T du)/|phi|^2 phi. Default
        False: by Young's inequality it makes d|phi|^2/dt <= (1 - 2 k3)|phi|^2 <= 0, so from
        phi(0) = 0 the compensator stays at 0 (inert); docs/decisions.
    eps_phi : float
        Regularisation of 1/|phi|^2 -> 1/(|phi|^2 + eps_phi^2) [rad]. Default 1e-3.
    """

    enabled: bool = True
    k3: float = 3.0
    rho: float = 10.0
    p_diag: tuple = (1.0 / 36.0, 1.0 / 18.0)
    tau: float = 1e-3
    unsaturated: str = "decay"
    normalisation: bool = False
    eps_phi: float = 1e-3

    def __post_init__(self):
        o = "AntiWindupGains"
        for name in ("enabled", "normalisation"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{o}.{name} = {getattr(self, name)!r}: must be True or False")
        _real(o, "k3", self.k3, lo=1.0, lo_open=True)
        _real(o, "rho", self.rho, lo=0.0, lo_open=True)
        _pair(o, "p_diag", self.p_diag)
        _real(o, "tau", self.tau, lo=0.0)
        if self.unsaturated not in UNSATURATED_MODES:
            raise ValueError(
                f"{o}.unsaturated = {self.unsaturated!r}: allowed values are {UNSATURATED_MODES}"
            )
        _real(o, "eps_phi", self.eps_phi, lo=0.0, lo_open=True)

    @property
    def p_norm(self) -> float:
        """Spectral norm |P| = max(p1, p2)."""
        return float(max(self.p_diag))


@dataclass(frozen=True)
class ControllerOutput:
    """Controller outputs at a communication point.

    Attributes
    ----------
    cmd : ndarray, shape (2,)
        Commanded flaps [cmd_fore, cmd_aft] [rad] (unsaturated; the actuator limits them).
    s : ndarray, shape (2,)
        Sliding variable [s_z, s_theta].
    gain_hat : float
        Gain of the tanh term: AFONTSMC's K_hat(t), FOTSMC's fixed K; 0 for TSMC (whose sign
        gain is per channel, K_sw = margin * W).
    """

    cmd: np.ndarray
    s: np.ndarray
    gain_hat: float


# ------------------------------------------------------------------------------------------------
# controllers
# ------------------------------------------------------------------------------------------------
def _check_step(owner: str, step) -> float:
    return _real(owner, "step", step, lo=0.0, lo_open=True, unit="s")


class _SlidingModeBase:
    """Shared machinery: inputs, nominal inversion, state bookkeeping.

    Attribute ``target_rate`` (ndarray (2,)) is the S_dot the last :meth:`step` demanded (the
    reaching law R with the controller's extra terms); a diagnostic recomputed at every step, not
    part of the state.
    """

    kind = "base"
    _uses_dhat = True

    def __init__(self, common: ControllerGains, step: float, coefficients: Coefficients):
        owner = type(self).__name__
        if not isinstance(common, ControllerGains):
            raise ValueError(f"{owner}: common must be ControllerGains, got {common!r}")
        if not isinstance(coefficients, Coefficients):
            raise ValueError(f"{owner}: coefficients must be Coefficients, got {coefficients!r}")
        self.common = common
        self.h = _check_step(owner, step)
        self.coefficients = coefficients
        self._chi = np.array(common.chi, dtype=float)
        self._k1 = np.array(common.k1, dtype=float)
        self._k2 = np.array(common.k2, dtype=float)
        self._w = np.array(common.disturbance_bound, dtype=float)
        # per-step constants as Python floats (same values as the arrays above)
        self._chi_f = tuple(self._chi.tolist())
        self._nk1_f = tuple((-self._k1).tolist())
        self._k2_f = tuple(self._k2.tolist())
        self._sig_key = None  # the ControllerGains the two _RegularisedSig below are built from
        self._flap_key = self._flap_acc = None  # coefficients -> their flap matrix

    # -- helpers -----------------------------------------------------------------------------
    def _inputs(self, x1, x2, xd, xd_dot, xd_ddot, d_hat, excess):
        """The seven inputs validated, each as a pair of Python floats."""
        o = type(self).__name__
        vals = (
            _vec2(o, "x1", x1),
            _vec2(o, "x2", x2),
            _vec2(o, "xd", xd),
            _vec2(o, "xd_dot", xd_dot),
            _vec2(o, "xd_ddot", xd_ddot),
            _vec2(o, "d_hat", d_hat),
            _vec2(o, "excess", excess),
        )
        if not abs(vals[0][1]) < 0.5 * math.pi:
            raise ValueError(
                f"{o}.step: x1[1] (theta) = {np.float64(vals[0][1])!r} rad: allowed range is "
                "(-pi/2, pi/2)"
            )
        return vals

    def _nominal(self, x1, x2):
        """Nominal model at (x1, x2) (pairs of floats): f0, f1 and B as an ndarray (2, 2)."""
        coeffs = self.coefficients
        if coeffs is not self._flap_key:
            self._flap_key, self._flap_acc = coeffs, _flap_accelerations(coeffs)
        f0, f1, b00, b01, b10, b11 = _nominal_terms(
            coeffs, self._flap_acc, x1[0], x1[1], x2[0], x2[1]
        )
        return f0, f1, np.array([[b00, b01], [b10, b11]])

    def _sigs(self):
        """(terminal, reaching) :class:`_RegularisedSig` of the current ``common`` gains."""
        c = self.common
        if c is not self._sig_key:
            self._sig_key = c
            self._sig_pair = (_RegularisedSig(c.ratio, c.terminal_eps), _RegularisedSig(c.m, c.eps))
        return self._sig_pair

    def _reaching_power(self, s0: float, s1: float) -> tuple[float, float]:
        """-K1 sig_eps^m(S) - K2 sig^n(S), per channel."""
        m0, m1, _, _ = self._sigs()[1].pair(s0, s1, slope=False)
        n0, n1 = _powers((abs(s0), abs(s1)), self.common.n)
        (nk10, nk11), (k20, k21) = self._nk1_f, self._k2_f
        return nk10 * m0 - k20 * (sign(s0) * n0), nk11 * m1 - k21 * (sign(s1) * n1)

    def _terminal(self, e0: float, e1: float, ed0: float, ed1: float):
        """beta sigma(e1) and its time derivative beta sigma'(e1) e1_dot (bounded), per channel:
        (term0, term1, rate0, rate1)."""
        beta = self.common.beta
        s0, s1, d0, d1 = self._sigs()[0].pair(e0, e1)
        return beta * s0, beta * s1, beta * d0 * ed0, beta * d1 * ed1

    def _command(self, x1, x2, a0, a1, xd_ddot, d_hat) -> np.ndarray:
        f0, f1, bmat = self._nominal(x1, x2)
        r0, r1 = a0 + xd_ddot[0] - f0, a1 + xd_ddot[1] - f1
        if self._uses_dhat:
            r0, r1 = r0 - d_hat[0], r1 - d_hat[1]
        return np.linalg.solve(bmat, np.array([r0, r1]))

    def _finish(self, cmd, s, gain) -> ControllerOutput:
        """The output; ``s`` is a fresh ndarray (2,) owned by the output."""
        c0, c1 = cmd.tolist()
        s0, s1 = s.tolist()
        if not (math.isfinite(c0) and math.isfinite(c1) and math.isfinite(s0)
                and math.isfinite(s1) and math.isfinite(gain)):
            raise ValueError(
                f"{type(self).__name__}.step: non-finite output at step {self._n} "
                f"(cmd={cmd.tolist()}, s={s.tolist()}, gain={gain!r}); inputs out of range"
            )
        return ControllerOutput(cmd=cmd, s=s, gain_hat=float(gain))

    def _base_state(self) -> dict:
        return {
            "format": f"foilsim.controllers.{type(self).__name__}",
            "version": STATE_VERSION,
            "n": int(self._n),
        }

    def _check_state(self, state: dict) -> None:
        fmt = f"foilsim.controllers.{type(self).__name__}"
        if not isinstance(state, dict) or state.get("format") != fmt:
            got = state.get("format") if isinstance(state, dict) else state
            raise ValueError(f"{type(self).__name__}.set_state: format {got!r}, expected {fmt!r}")
        if state.get("version") != STATE_VERSION:
            raise ValueError(
                f"{type(self).__name__}.set_state: version {state.get('version')!r}, "
                f"expected {STATE_VERSION}"
            )
        if int(state["n"]) < 0:
            raise ValueError(f"{type(self).__name__}.set_state: n = {state['n']!r} must be >= 0")

    @staticmethod
    def _arr(state: dict, key: str, owner: str) -> np.ndarray:
        a = np.array([float(v) for v in state[key]])
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{owner}.set_state: {key} = {state[key]!r}: need 2 finite values")
        return a

    def _base_reset(self) -> None:
        self._n = 0
        self.target_rate = np.zeros(2)

    def _base_set(self, state: dict) -> None:
        self._n = int(state["n"])


class Tsmc(_SlidingModeBase):
    """Integer-order fast terminal SMC with a sign reaching law (paper Sec. 4.2 "TSMC").

    S = e1_dot + chi e1 + beta sigma(e1);
    u = B^-1 (-f + x_d_ddot - chi e1_dot - beta sigma'(e1) e1_dot - K1 sig_eps^m(S)
              - K2 sig^n(S) - K_sw sign(S)),   K_sw = margin * W;   no disturbance compensation.

    Parameters
    ----------
    common : ControllerGains
        Common gains.
    tsmc : TsmcGains
        Switching margin.
    step : float
        Macro step h [s].
    memory : str
        Unused (no fractional operator); accepted for a uniform signature.
    coefficients : Coefficients
        Nominal model (default :data:`foilsim.plant.NOMINAL`).
    """

    kind = "tsmc"
    _uses_dhat = False

    def __init__(
        self,
        common: ControllerGains = ControllerGains(),
        tsmc: TsmcGains = TsmcGains(),
        step: float = 5e-3,
        memory: str = "bounded",
        coefficients: Coefficients = NOMINAL,
    ):
        super().__init__(common, step, coefficients)
        if not isinstance(tsmc, TsmcGains):
            raise ValueError(f"Tsmc: tsmc must be TsmcGains, got {tsmc!r}")
        if memory not in MEMORY_MODES:
            raise ValueError(f"Tsmc: memory = {memory!r}: allowed values are {MEMORY_MODES}")
        self.tsmc = tsmc
        self._k_sw = tsmc.switching_margin * self._w
        self._k_sw_f = tuple(self._k_sw.tolist())
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first call."""
        self._base_reset()

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, bit-exact)."""
        return self._base_state()

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        self._check_state(state)
        self._base_set(state)

    def step(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point (d_hat and excess are ignored).

        Parameters
        ----------
        x1, x2 : array_like, shape (2,)
            Measured [z, theta] (m, rad) and [z_dot, theta_dot] (m/s, rad/s).
        xd, xd_dot, xd_ddot : array_like, shape (2,)
            Reference and its first two derivatives.
        d_hat, excess : array_like, shape (2,)
            Ignored by TSMC (validated for finiteness only).

        Returns
        -------
        ControllerOutput
        """
        x1, x2, xd, xd_dot, xd_ddot, d_hat, _ = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        # per channel on Python floats, the same operations as the vector form
        # e1 = x1 - xd, e1_dot = x2 - xd_dot, S = e1_dot + chi e1 + term,
        # R = reaching power - K_sw sign(S), V = R - chi e1_dot - term_rate
        chi0, chi1 = self._chi_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        t0, t1, tr0, tr1 = self._terminal(e0, e1, ed0, ed1)
        s0, s1 = ed0 + chi0 * e0 + t0, ed1 + chi1 * e1 + t1
        p0, p1 = self._reaching_power(s0, s1)
        ksw0, ksw1 = self._k_sw_f
        r0, r1 = p0 - ksw0 * sign(s0), p1 - ksw1 * sign(s1)
        self.target_rate = np.array([r0, r1])
        cmd = self._command(x1, x2, r0 - chi0 * ed0 - tr0, r1 - chi1 * ed1 - tr1, xd_ddot, d_hat)
        out = self._finish(cmd, np.array([s0, s1]), 0.0)
        self._n += 1
        return out


class _FractionalBase(_SlidingModeBase):
    """Fractional surface J = D^(alpha-1) e1_dot and demand a = D^(1-alpha)_RL [V]."""

    def __init__(self, common, fractional, step, memory, coefficients):
        super().__init__(common, step, coefficients)
        owner = type(self).__name__
        if not isinstance(fractional, FractionalGains):
            raise ValueError(f"{owner}: fractional must be FractionalGains, got {fractional!r}")
        if memory not in MEMORY_MODES:
            raise ValueError(f"{owner}: memory = {memory!r}: allowed values are {MEMORY_MODES}")
        self.fractional = fractional
        self.memory = memory
        a = fractional.alpha
        # D^(alpha-1) e1_dot: fractional integral (integrates x itself; caputo flag irrelevant).
        self._surface_op = GrunwaldLetnikov(a - 1.0, self.h, channels=2, memory=memory)
        # D^(1-alpha) of the demand: Riemann-Liouville form (caputo=False), module docstring.
        self._demand_op = GrunwaldLetnikov(1.0 - a, self.h, channels=2, memory=memory,
                                           caputo=False)

    def _ops_reset(self):
        self._surface_op.reset()
        self._demand_op.reset()

    def _ops_state(self) -> dict:
        return {"surface_op": self._surface_op.get_state(),
                "demand_op": self._demand_op.get_state()}

    def _ops_set(self, state: dict) -> None:
        self._surface_op.set_state(state["surface_op"])
        self._demand_op.set_state(state["demand_op"])


class Fotsmc(_FractionalBase):
    """Fractional-order TSMC, fixed gains, d_hat fed forward, no anti-windup (paper Sec. 4.2).

    S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1);
    V = -K1 sig_eps^m(S) - K2 sig^n(S) - K tanh(S/eps) - chi e1_dot - beta sigma'(e1) e1_dot;
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V]).

    Parameters
    ----------
    common : ControllerGains
    fractional : FractionalGains
        alpha and the fixed tanh gain K = k_tanh.
    step : float
        Macro step h [s]; the fractional operators sample at it.
    memory : str
        'bounded' (default) or 'full' memory of the GL operators.
    coefficients : Coefficients
        Nominal model.
    """

    kind = "fotsmc"

    def __init__(
        self,
        common: ControllerGains = ControllerGains(),
        fractional: FractionalGains = FractionalGains(),
        step: float = 5e-3,
        memory: str = "bounded",
        coefficients: Coefficients = NOMINAL,
    ):
        super().__init__(common, fractional, step, memory, coefficients)
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first call (fractional memories cleared)."""
        self._base_reset()
        self._ops_reset()

    def get_state(self) -> dict:
        """Complete evolving state, both fractional memories included (JSON, bit-exact)."""
        st = self._base_state()
        st.update(self._ops_state())
        return st

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        self._check_state(state)
        self._ops_set(state)
        self._base_set(state)

    def step(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point (excess is ignored).

        Parameters as :meth:`Tsmc.step`; d_hat [m/s^2, rad/s^2] is fed forward.
        """
        x1, x2, xd, xd_dot, xd_ddot, d_hat, _ = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        # per channel on Python floats, the same operations as the vector form
        # S = D^(alpha-1) e1_dot + chi e1 + term, R = power - K tanh(S/eps), V = R - ...
        eps = self.common.eps
        chi0, chi1 = self._chi_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        t0, t1, tr0, tr1 = self._terminal(e0, e1, ed0, ed1)
        j0, j1 = self._surface_op.step([ed0, ed1]).tolist()
        s0, s1 = j0 + chi0 * e0 + t0, j1 + chi1 * e1 + t1
        k = self.fractional.k_tanh
        p0, p1 = self._reaching_power(s0, s1)
        th0, th1 = np.tanh(np.array([s0 / eps, s1 / eps])).tolist()
        r0, r1 = p0 - k * th0, p1 - k * th1
        self.target_rate = np.array([r0, r1])
        a0, a1 = self._demand_op.step([r0 - chi0 * ed0 - tr0, r1 - chi1 * ed1 - tr1]).tolist()
        cmd = self._command(x1, x2, a0, a1, xd_ddot, d_hat)
        out = self._finish(cmd, np.array([s0, s1]), k)
        self._n += 1
        return out


class Afontsmc(_FractionalBase):
    """Adaptive fractional-order nonsingular fast TSMC with anti-windup (paper eqs 18-25).

    S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1) + lambda d_hat                   (19)
    V = -K1 sig_eps^m(S) - K2 sig^n(S) - K_hat tanh(S/eps)                           (21, 25)
        - (S - B phi) - K_hat Gamma S/(S^T S + eps_s^2)                                (24)
        - chi e1_dot - beta sigma'(e1) e1_dot - lambda D_h d_hat                       (24)
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V])                              (23-25)

    phi: anti-windup state (eq 18) driven by the previous step's excess; K_hat: bounded adaptive
    gain (module docstring).

    Parameters
    ----------
    common : ControllerGains
    fractional : FractionalGains
        alpha; k_tanh = K_min and the initial K_hat.
    adaptive : AdaptiveGains
        lambda, adaptive law, S^+ term.
    antiwindup : AntiWindupGains
        Eq 18 compensator (``enabled=False`` removes it).
    step : float
        Macro step h [s].
    memory : str
        'bounded' (default) or 'full'.
    coefficients : Coefficients
        Nominal model.
    """

    kind = "afontsmc"

    def __init__(
        self,
        common: ControllerGains = ControllerGains(),
        fractional: FractionalGains = FractionalGains(),
        adaptive: AdaptiveGains = AdaptiveGains(),
        antiwindup: AntiWindupGains = AntiWindupGains(),
        step: float = 5e-3,
        memory: str = "bounded",
        coefficients: Coefficients = NOMINAL,
    ):
        super().__init__(common, fractional, step, memory, coefficients)
        if not isinstance(adaptive, AdaptiveGains):
            raise ValueError(f"Afontsmc: adaptive must be AdaptiveGains, got {adaptive!r}")
        if not isinstance(antiwindup, AntiWindupGains):
            raise ValueError(f"Afontsmc: antiwindup must be AntiWindupGains, got {antiwindup!r}")
        if not adaptive.k_max > fractional.k_tanh:
            raise ValueError(
                f"Afontsmc: AdaptiveGains.k_max = {adaptive.k_max!r} must exceed "
                f"FractionalGains.k_tanh = {fractional.k_tanh!r} (= K_min)"
            )
        self.adaptive = adaptive
        self.antiwindup = antiwindup
        aw = antiwindup
        # Gamma(S) = gamma0 + gamma1 |S|  (eq 24 bracket)
        self._gamma0 = aw.k3 * common.eps + 2.0 * aw.p_norm * float(np.linalg.norm(self._w))
        self._gamma1 = MU_TANH + adaptive.lam * adaptive.observer_gain_norm - 1.0
        self._k_decay = math.exp(-adaptive.gamma * adaptive.sigma * self.h)
        self._phi_decay = math.exp(-aw.k3 * self.h)
        self._phi_gain = aw.rho * (1.0 - self._phi_decay) / aw.k3
        self._norm_op = (
            GrunwaldLetnikov(fractional.alpha - 1.0, self.h, channels=2, memory=memory)
            if (aw.enabled and aw.normalisation)
            else None
        )
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state before the first call: K_hat = K_min, phi = 0, memories cleared."""
        self._base_reset()
        self._ops_reset()
        if self._norm_op is not None:
            self._norm_op.reset()
        self._k_hat = float(self.fractional.k_tanh)
        self._phi = np.zeros(2)
        self._dhat_prev = (0.0, 0.0)

    def get_state(self) -> dict:
        """Complete evolving state: K_hat, phi, previous samples, all fractional memories."""
        st = self._base_state()
        st.update(self._ops_state())
        st["k_hat"] = float(self._k_hat)
        st["phi"] = _floats(self._phi)
        st["dhat_prev"] = _floats(self._dhat_prev)
        st["norm_op"] = None if self._norm_op is None else self._norm_op.get_state()
        return st

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        self._check_state(state)
        if (state["norm_op"] is None) != (self._norm_op is None):
            raise ValueError(
                "Afontsmc.set_state: state and controller differ in AntiWindupGains.normalisation"
            )
        k_hat = float(state["k_hat"])
        if not (self.fractional.k_tanh <= k_hat <= self.adaptive.k_max):
            raise ValueError(
                f"Afontsmc.set_state: k_hat = {k_hat!r} outside [{self.fractional.k_tanh!r}, "
                f"{self.adaptive.k_max!r}]"
            )
        phi = self._arr(state, "phi", "Afontsmc")
        dhat_prev = self._arr(state, "dhat_prev", "Afontsmc")
        self._ops_set(state)
        if self._norm_op is not None:
            self._norm_op.set_state(state["norm_op"])
        self._base_set(state)
        self._k_hat = k_hat
        self._phi = phi
        self._dhat_prev = tuple(dhat_prev.tolist())

    @property
    def k_hat(self) -> float:
        """Current adaptive gain K_hat."""
        return self._k_hat

    @property
    def phi(self) -> np.ndarray:
        """Current anti-windup state phi [rad] (a copy)."""
        return self._phi.copy()

    # -- law -----------------------------------------------------------------------------------
    def _update_phi(self, s, excess, bmat) -> None:
        """Eq 18 over the step just ended; s ndarray (2,), excess a pair of floats."""
        aw = self.antiwindup
        if not aw.enabled:
            return
        ex = None
        i_bdu = None
        if self._norm_op is not None:
            ex = np.array(excess)
            i_bdu = self._norm_op.step(bmat @ ex)
        if self._n == 0:
            return  # no step has ended yet: the excess input carries no information
        e0, e1 = excess
        if e0 == 0.0 and e1 == 0.0:
            active = False  # |0| = 0 exactly
        else:
            if ex is None:
                ex = np.array(excess)
            active = math.sqrt(float(ex.dot(ex))) > aw.tau  # = np.linalg.norm(excess)
        if active:
            p0, p1 = self._phi.tolist()
            dec, gain = self._phi_decay, self._phi_gain
            phi = np.array([dec * p0 + gain * e0, dec * p1 + gain * e1])
            if aw.normalisation:
                c = abs(float(s @ i_bdu)) + 0.5 * aw.rho**2 * float(ex @ ex)
                nu = c / (float(self._phi @ self._phi) + aw.eps_phi**2)
                phi = phi / (1.0 + self.h * nu)
            self._phi = phi
        elif aw.unsaturated == "decay":
            self._phi = self._phi_decay * self._phi

    def _update_gain(self, s_norm: float) -> None:
        if self._n == 0:
            return
        ad = self.adaptive
        k_min = self.fractional.k_tanh
        target = k_min + s_norm / ad.sigma
        k = target + (self._k_hat - target) * self._k_decay
        self._k_hat = min(max(k, k_min), ad.k_max)

    def step(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point.

        Parameters as :meth:`Tsmc.step`; d_hat [m/s^2, rad/s^2] is fed forward and enters S;
        excess [rad] = applied - commanded flaps over the step just ended (actuator output),
        ignored at the first call.
        """
        x1, x2, xd, xd_dot, xd_ddot, d_hat, excess = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        # per channel on Python floats, the same operations as the vector form of the class
        # docstring; numpy where its rounding differs (powers, tanh, norms, B products, solve)
        ad = self.adaptive
        eps = self.common.eps
        lam, h = ad.lam, self.h
        chi0, chi1 = self._chi_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        t0, t1, tr0, tr1 = self._terminal(e0, e1, ed0, ed1)
        dh0, dh1 = d_hat
        pv0, pv1 = d_hat if self._n == 0 else self._dhat_prev
        dr0, dr1 = lam * (dh0 - pv0) / h, lam * (dh1 - pv1) / h
        j0, j1 = self._surface_op.step([ed0, ed1]).tolist()
        s0 = j0 + chi0 * e0 + t0 + lam * dh0
        s1 = j1 + chi1 * e1 + t1 + lam * dh1
        s = np.array([s0, s1])
        s_norm = math.sqrt(float(s.dot(s)))  # = np.linalg.norm(s)
        f0, f1, bmat = self._nominal(x1, x2)
        self._update_phi(s, excess, bmat)
        self._update_gain(s_norm)
        k = self._k_hat
        p0, p1 = self._reaching_power(s0, s1)
        th0, th1 = np.tanh(np.array([s0 / eps, s1 / eps])).tolist()
        bp0, bp1 = (bmat @ self._phi).tolist()
        r0 = p0 - k * th0 - s0 + bp0
        r1 = p1 - k * th1 - s1 + bp1
        if ad.robust_term:
            gamma = self._gamma0 + self._gamma1 * s_norm
            den = s_norm * s_norm + ad.eps_s**2
            if den == 0.0:
                den = np.float64(0.0)  # as the array form: inf/nan, caught by _finish
            kg = k * gamma
            r0, r1 = r0 - kg * s0 / den, r1 - kg * s1 / den
        self.target_rate = np.array([r0, r1])
        a0, a1 = self._demand_op.step(
            [r0 - chi0 * ed0 - tr0 - dr0, r1 - chi1 * ed1 - tr1 - dr1]
        ).tolist()
        rhs = np.array([a0 + xd_ddot[0] - f0 - dh0, a1 + xd_ddot[1] - f1 - dh1])
        cmd = np.linalg.solve(bmat, rhs)
        out = self._finish(cmd, s, k)
        self._dhat_prev = d_hat
        self._n += 1
        return out


def make_controller(
    kind: str,
    step: float = 5e-3,
    memory: str = "bounded",
    common: ControllerGains = ControllerGains(),
    tsmc: TsmcGains = TsmcGains(),
    fractional: FractionalGains = FractionalGains(),
    adaptive: AdaptiveGains = AdaptiveGains(),
    antiwindup: AntiWindupGains = AntiWindupGains(),
    coefficients: Coefficients = NOMINAL,
):
    """Build a controller by name ('tsmc' | 'fotsmc' | 'afontsmc'); unused gain groups ignored."""
    if kind == "tsmc":
        return Tsmc(common, tsmc, step, memory, coefficients)
    if kind == "fotsmc":
        return Fotsmc(common, fractional, step, memory, coefficients)
    if kind == "afontsmc":
        return Afontsmc(common, fractional, adaptive, antiwindup, step, memory, coefficients)
    raise ValueError(f"make_controller: kind = {kind!r}: allowed values are {CONTROLLER_KINDS}")

