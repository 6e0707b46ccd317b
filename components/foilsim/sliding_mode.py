"""Common parts of the sliding-mode controllers (TSMC, FOTSMC, AFONTSMC): gains, helpers, base.

The controllers act on the nominal model (``foilsim.plant.nominal_model``, docs/model.md
section 3)

    x2_dot = f(x1, x2) + B(x1) u + d_w,      x1 = [z, theta], x2 = [z_dot, theta_dot],

with e1 = x1 - x_d, e1_dot = x2 - x_d_dot, sig^r(x) = |x|^r sign(x) (elementwise). This module
holds what all of them share: input validation, the regularised power :func:`regularised_sig`,
the common gains :class:`ControllerGains` (docs/model.md section 7, docs/decisions.md), the output
record :class:`ControllerOutput` and the base class :class:`_SlidingModeBase` (nominal inversion
u = B^-1 (...), reaching-law powers, state bookkeeping). Signs: z DOWN, theta BOW UP
(docs/model.md section 2). The laws themselves are in ``foilsim.tsmc``, ``foilsim.fotsmc`` and
``foilsim.afontsmc``; ``foilsim.controllers`` re-exports everything and builds controllers by name.

Arithmetic (the same in every controller): per channel on Python floats, in the order the
expressions are written; 2x2 products as b00*u0 + b01*u1, the inversion by Cramer's rule
(``foilsim.pairs.solve2``), x^3 as (x*x)*x. These are IEEE operations and give the same bits on
every machine. The powers |x|^r (``**`` on floats) and tanh (``math.tanh``) come from the C
library (libm) and are the one part that may differ between machines in the last bit.
"""

from __future__ import annotations

import math
import numbers
import sys
from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter
from foilsim.pairs import checked_pair, float_pairs, solve2
from foilsim.plant import Coefficients, _flap_accelerations, _nominal_terms

__all__ = [
    "ControllerGains",
    "ControllerOutput",
    "MEMORY_MODES",
    "MU_TANH",
    "STATE_VERSION",
    "ZONE_RULES",
    "regularised_sig",
]

STATE_VERSION = 2
"""Version of the controllers' state dictionaries (2: full-order TSMC and FOTSMC variants)."""
MEMORY_MODES = ("bounded", "full")
ZONE_RULES = ("shared", "terminal", "all")
"""Values of ``ControllerGains.zone_rule``: which pitch zones are the heave zones scaled by
``pitch_zone_scale`` (none, the terminal zone e_c, or e_c and the boundary layer eps)."""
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
    Elementwise through :class:`_RegularisedSig` (the controllers' per-step form).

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
    sig = _RegularisedSig(float(r), float(e_c))
    values = [sig.value_slope(v) for v in e.reshape(-1).tolist()]
    sigma = np.array([v[0] for v in values], dtype=float).reshape(e.shape)
    dsigma = np.array([v[1] for v in values], dtype=float).reshape(e.shape)
    return sigma, dsigma


class _RegularisedSig:
    """sigma and sigma' of :func:`regularised_sig` for one (r, e_c), on Python floats.

    Outside the zone sigma = copysign(|e|^r, e) and sigma' = r |e|^r / |e| (one libm pow);
    inside, with x = e / e_c, sigma = e_c^r (a x + b (x x) x) and sigma' = e_c^(r-1) (a + 3 b x x);
    the constants e_c^r, e_c^(r-1), a, b, 3b computed once.
    """

    def __init__(self, r: float, e_c: float):
        self.r, self.e_c = r, e_c
        self.a, self.b = 0.5 * (3.0 - r), 0.5 * (r - 1.0)
        self.b3 = 3.0 * self.b
        self.c_sig = e_c**r
        self.c_dsig = e_c ** (r - 1.0)

    def value(self, e: float) -> float:
        """sigma(e)."""
        ae = abs(e)
        if ae >= self.e_c:
            return _copysign(ae**self.r, e)
        x = e / self.e_c
        return self.c_sig * (self.a * x + self.b * (x * x * x))

    def value_slope(self, e: float) -> tuple[float, float]:
        """(sigma(e), sigma'(e))."""
        ae = abs(e)
        if ae >= self.e_c:
            p = ae**self.r
            return _copysign(p, e), self.r * p / ae
        x = e / self.e_c
        return (self.c_sig * (self.a * x + self.b * (x * x * x)),
                self.c_dsig * (self.a + self.b3 * (x * x)))


_copysign = math.copysign


def _floats(a) -> list:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


# ------------------------------------------------------------------------------------------------
# gains
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerGains:
    """Gains COMMON to the three controllers, used identically by all (docs/model.md section 7).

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
        0.35 at h = 5 ms (docs/decisions). Allowed (0, inf). Heave channel; the pitch channel's
        by ``zone_rule`` (:attr:`eps_pair`).
    terminal_eps : float
        e_c, half-width of the zone |e1| < e_c where sig^(p/q)(e1) is replaced by a C^1 cubic
        (:func:`regularised_sig`) [m or rad]. Default 1e-3: below the errors of interest
        (1 mm, 0.06 deg), it bounds the slope of the terminal term to 1.2 beta e_c^(p/q-1)
        = 9.5 1/s (docs/decisions). Allowed (0, inf). Heave channel; the pitch channel's by
        ``zone_rule`` (:attr:`terminal_eps_pair`).
    disturbance_bound : (float, float)
        W, bound of the lumped disturbance [m/s^2, rad/s^2] (paper's W, eqs 24, 34). Default
        (6, 0.3): above the peaks of dZ, dM at Hs = 1.5 m, 30-150 deg (5.6 m/s^2, 0.26 rad/s^2
        over 100 s, docs/model.md section 4 wave model). Allowed (0, inf).
    zone_rule : str
        Which zones the pitch channel scales by ``pitch_zone_scale`` (the heave channel always
        uses ``eps`` [m s^-alpha or m/s] and ``terminal_eps`` [m]): 'shared' (default: pitch
        uses the same numbers, in rad), 'terminal' (pitch e_c = terminal_eps * scale [rad]) or
        'all' (also the pitch boundary layer eps_theta = eps * scale). One rule for the three
        controllers (:attr:`eps_pair`, :attr:`terminal_eps_pair`; docs/decisions.md).
    pitch_zone_scale : float
        c [rad/m], pitch zone = heave zone * c under ``zone_rule`` 'terminal' or 'all'. Default
        1/13.24 = 0.0755: the pitch angle that moves the fore foil (13.24 m forward of the CG,
        the larger lever arm, ``foilsim.waves.SeaState.x_fore``) vertically by 1 m, so a pitch
        error inside its zone moves no foil by more than the heave zone (docs/decisions.md).
        Allowed (0, 100].
    feedforward : bool
        Observer feed-forward: the command u = B^-1 (a + x_d_ddot - f - c d_hat) with c = 1
        (True, default: FOTSMC and AFONTSMC, paper eqs 23-25) or c = 0 (False: the observer
        estimate is removed from the command, the "observer feed-forward" step of the ablation
        ladder, docs/decisions.md). AFONTSMC's lambda d_hat in S (eq 19, ``AdaptiveGains.lam``)
        is not affected; TSMC never feeds d_hat forward (c = 0 whatever this is). Allowed
        {True, False}.
    """

    chi: tuple = parameter((2.0, 2.0), "1/s", (1e-3, 1e3), "linear surface gain diag(chi_z, "
                           "chi_theta) [1/s (TSMC), s^-alpha (fractional surfaces)]",
                           "docs/decisions.md")
    beta: float = parameter(0.5, "1", (0.0, 1e3), "terminal-term gain [m^(1-p/q)/s (heave)]",
                            "docs/decisions.md")
    p: int = parameter(3, "1", (1, 99), "numerator of the terminal exponent p/q, odd, "
                       "0 < p < q < 2p", "paper Sec. 3.3")
    q: int = parameter(5, "1", (1, 99), "denominator of the terminal exponent p/q, odd, "
                       "0 < p < q < 2p", "paper Sec. 3.3")
    k1: tuple = parameter((1.5, 1.5), "1", (1e-6, 1e3), "power reaching gains diag(k_a1, "
                          "k_b1) [S^(1-m)/s]", "docs/decisions.md")
    k2: tuple = parameter((0.01, 0.01), "1", (0.0, 1e3), "second power reaching gains "
                          "diag(k_a2, k_b2)", "paper Sec. 4.2")
    m: float = parameter(0.5, "1", (0.0, 1.0), "exponent m of the reaching law, 0 < m < 1",
                         "paper Sec. 4.2")
    n: float = parameter(1.2, "1", (1.0, 10.0), "exponent n of the reaching law, n > 1",
                         "paper Sec. 4.2")
    eps: float = parameter(0.05, "1", (1e-9, 1e3), "boundary layer of the reaching law "
                           "[units of S]: tanh(S/eps), and the zone |S| < eps where sig^m(S) "
                           "is a C^1 cubic", "docs/decisions.md")
    terminal_eps: float = parameter(1e-3, "1", (1e-9, 1.0), "e_c [m or rad], half-width of "
                                    "the zone |e1| < e_c where sig^(p/q)(e1) is a C^1 cubic",
                                    "docs/decisions.md")
    disturbance_bound: tuple = parameter((6.0, 0.3), ("m/s2", "rad/s2"), (1e-6, 1e3),
                                         "W, bound of the lumped disturbance",
                                         "paper eqs 24, 34; docs/model.md section 4")
    zone_rule: str = parameter("shared", "1", None, "pitch zones: shared (the heave numbers), "
                               "terminal (pitch e_c = terminal_eps * pitch_zone_scale) or all "
                               "(also pitch eps = eps * pitch_zone_scale)", "docs/decisions.md",
                               choices=ZONE_RULES)
    pitch_zone_scale: float = parameter(1.0 / 13.24, "rad/m", (1e-6, 100.0), "c, pitch "
                                        "zone = heave zone * c under zone_rule terminal or all",
                                        "craft geometry: 1 / (fore foil lever arm 13.24 m); "
                                        "docs/decisions.md")
    feedforward: bool = parameter(True, "1", None, "observer feed-forward: u = B^-1 (a + "
                                  "x_d_ddot - f - c d_hat) with c = 1 (true) or c = 0 (false)",
                                  "paper eqs 23-25")

    def __post_init__(self):
        o = "ControllerGains"
        if not isinstance(self.feedforward, (bool, np.bool_)):
            raise ValueError(f"{o}.feedforward = {self.feedforward!r}: must be True or False")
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
        if self.zone_rule not in ZONE_RULES:
            raise ValueError(f"{o}.zone_rule = {self.zone_rule!r}: allowed values are {ZONE_RULES}")
        _real(o, "pitch_zone_scale", self.pitch_zone_scale, lo=0.0, hi=100.0, lo_open=True,
              unit="rad/m")
        for name, (_, pitch) in (("eps", self.eps_pair), ("terminal_eps", self.terminal_eps_pair)):
            if not (math.isfinite(pitch) and pitch >= sys.float_info.min):
                raise ValueError(
                    f"{o}: pitch {name} = {getattr(self, name)!r} * pitch_zone_scale = {pitch!r} "
                    "must be a positive normal float; choose a larger pitch_zone_scale"
                )

    @property
    def ratio(self) -> float:
        """p/q."""
        return self.p / self.q

    @property
    def eps_pair(self) -> tuple[float, float]:
        """Boundary layer per channel (heave [units of S_z], pitch [units of S_theta]):
        (eps, eps) or, with ``zone_rule`` 'all', (eps, eps * pitch_zone_scale)."""
        if self.zone_rule == "all":
            return self.eps, self.eps * self.pitch_zone_scale
        return self.eps, self.eps

    @property
    def terminal_eps_pair(self) -> tuple[float, float]:
        """Terminal zone e_c per channel (heave [m], pitch [rad]): (terminal_eps, terminal_eps)
        or, with ``zone_rule`` 'terminal' or 'all', (terminal_eps, terminal_eps *
        pitch_zone_scale)."""
        if self.zone_rule in ("terminal", "all"):
            return self.terminal_eps, self.terminal_eps * self.pitch_zone_scale
        return self.terminal_eps, self.terminal_eps


DEFAULT_COMMON = ControllerGains()
"""The default common gains (one instance, the default argument of every controller)."""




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

    Subclasses implement :meth:`step_values` (the law on Python floats, returning
    (cmd_fore, cmd_aft, s_z, s_theta, gain)); :meth:`step` wraps it in a
    :class:`ControllerOutput`. Arithmetic as the module docstring states.
    """

    kind = "base"
    _uses_dhat = True
    excess_source = "servo"
    """Which actuator excess the ``excess`` input must carry: 'servo' (applied - commanded) or
    'position' (sat(commanded) - commanded); only AFONTSMC uses it (``AntiWindupGains.excess``),
    the others ignore the input."""

    def __init__(self, common: ControllerGains, step: float, coefficients: Coefficients):
        owner = type(self).__name__
        if not isinstance(common, ControllerGains):
            raise ValueError(f"{owner}: common must be ControllerGains, got {common!r}")
        if not isinstance(coefficients, Coefficients):
            raise ValueError(f"{owner}: coefficients must be Coefficients, got {coefficients!r}")
        self.common = common
        self.h = _check_step(owner, step)
        self._where = f"{owner}.step"  # names the component in solve2's error
        self.coefficients = coefficients
        self._chi = np.array(common.chi, dtype=float)
        self._k1 = np.array(common.k1, dtype=float)
        self._k2 = np.array(common.k2, dtype=float)
        self._w = np.array(common.disturbance_bound, dtype=float)
        # per-step constants as Python floats (same values as the arrays above)
        self._chi_f = tuple(self._chi.tolist())
        self._nk1_f = tuple((-self._k1).tolist())
        self._k2_f = tuple(self._k2.tolist())
        self._sig_key = None  # the ControllerGains the two _RegularisedSig are built from
        self._flap_key = self._flap_acc = None  # coefficients -> their flap matrix

    # -- helpers -----------------------------------------------------------------------------
    @property
    def target_rate(self) -> np.ndarray:
        """S_dot demanded by the last step [units of S per s] (a diagnostic, not state)."""
        return np.array(self._target)

    @target_rate.setter
    def target_rate(self, value) -> None:
        t0, t1 = np.asarray(value, dtype=float).tolist()
        self._target = (t0, t1)

    def step(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point (:meth:`step_values` as a
        :class:`ControllerOutput`: cmd and s as fresh ndarrays (2,))."""
        c0, c1, s0, s1, gain = self.step_values(x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
        return ControllerOutput(cmd=np.array([c0, c1]), s=np.array([s0, s1]), gain_hat=gain)

    def _inputs(self, x1, x2, xd, xd_dot, xd_ddot, d_hat, excess):
        """The seven inputs validated, each as a pair of Python floats."""
        o = type(self).__name__
        vals = (x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
        if float_pairs(vals):  # the common case: already pairs of finite floats
            if not abs(x1[1]) < 0.5 * math.pi:
                raise ValueError(
                    f"{o}.step: x1[1] (theta) = {np.float64(x1[1])!r} rad: allowed range is "
                    "(-pi/2, pi/2)"
                )
            return vals
        where = f"{o}.step"
        vals = tuple(checked_pair(where, name, v) for name, v in zip(
            ("x1", "x2", "xd", "xd_dot", "xd_ddot", "d_hat", "excess"), vals, strict=True))
        if not abs(vals[0][1]) < 0.5 * math.pi:
            raise ValueError(
                f"{o}.step: x1[1] (theta) = {np.float64(vals[0][1])!r} rad: allowed range is "
                "(-pi/2, pi/2)"
            )
        return vals

    def _nominal(self, x1, x2):
        """Nominal model at (x1, x2) (pairs of floats): f0, f1 and B = (B00, B01, B10, B11)."""
        coeffs = self.coefficients
        if coeffs is not self._flap_key:
            self._flap_key, self._flap_acc = coeffs, _flap_accelerations(coeffs)
        f0, f1, b00, b01, b10, b11 = _nominal_terms(
            coeffs, self._flap_acc, x1[0], x1[1], x2[0], x2[1]
        )
        return f0, f1, (b00, b01, b10, b11)

    def _sigs(self):
        """((terminal_z, terminal_theta), (reaching_z, reaching_theta)) :class:`_RegularisedSig`
        of the current ``common`` gains, per channel (zones ``terminal_eps_pair``,
        ``eps_pair``)."""
        c = self.common
        if c is not self._sig_key:
            self._sig_key = c
            (ec0, ec1), (ep0, ep1) = c.terminal_eps_pair, c.eps_pair
            self._sig_pair = ((_RegularisedSig(c.ratio, ec0), _RegularisedSig(c.ratio, ec1)),
                              (_RegularisedSig(c.m, ep0), _RegularisedSig(c.m, ep1)))
        return self._sig_pair

    def _reaching_power(self, s0: float, s1: float) -> tuple[float, float]:
        """-K1 sig_eps^m(S) - K2 sig^n(S), per channel."""
        sig0, sig1 = self._sigs()[1]
        n = self.common.n
        (nk10, nk11), (k20, k21) = self._nk1_f, self._k2_f
        return (nk10 * sig0.value(s0) - k20 * _copysign(abs(s0) ** n, s0),
                nk11 * sig1.value(s1) - k21 * _copysign(abs(s1) ** n, s1))

    def _terminal(self, e0: float, e1: float, ed0: float, ed1: float):
        """beta sigma(e1) and its time derivative beta sigma'(e1) e1_dot (bounded), per channel
        (zone e_c per channel): (term0, term1, rate0, rate1)."""
        beta = self.common.beta
        sig0, sig1 = self._sigs()[0]
        s0, d0 = sig0.value_slope(e0)
        s1, d1 = sig1.value_slope(e1)
        return beta * s0, beta * s1, beta * d0 * ed0, beta * d1 * ed1

    def _command(self, x1, x2, a0, a1, xd_ddot, d_hat) -> tuple[float, float]:
        """u = B^-1 (a + x_d_ddot - f - c d_hat) (``foilsim.pairs.solve2``)."""
        f0, f1, bmat = self._nominal(x1, x2)
        r0, r1 = a0 + xd_ddot[0] - f0, a1 + xd_ddot[1] - f1
        if self._uses_dhat and self.common.feedforward:
            r0, r1 = r0 - d_hat[0], r1 - d_hat[1]
        return solve2(self._where, *bmat, r0, r1)

    def _finish(self, cmd, s, gain) -> tuple:
        """(cmd0, cmd1, s0, s1, gain) as Python floats, checked finite."""
        c0, c1 = cmd
        s0, s1 = s
        if not (math.isfinite(c0) and math.isfinite(c1) and math.isfinite(s0)
                and math.isfinite(s1) and math.isfinite(gain)):
            raise ValueError(
                f"{type(self).__name__}.step: non-finite output at step {self._n} "
                f"(cmd={[float(c0), float(c1)]}, s={[float(s0), float(s1)]}, gain={gain!r}); "
                "inputs out of range"
            )
        return float(c0), float(c1), float(s0), float(s1), float(gain)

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
        self._target = (0.0, 0.0)

    def _base_set(self, state: dict) -> None:
        self._n = int(state["n"])


