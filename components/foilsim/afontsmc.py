"""AFONTSMC, the paper's controller (eqs 18-25, 34), and the fractional machinery it shares.

Fractional surface J = D^(alpha-1) e1_dot (Grunwald-Letnikov fractional integral of order
1 - alpha) and demand a = D^(1-alpha)_RL [V] (Riemann-Liouville form), both sampled at the macro
step h (``foilsim.controllers`` module docstring: why this is the consistent law). Per channel:

    S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1) + lambda d_hat                   (19)
    R = -K1 sig_eps^m(S) - K2 sig^n(S) - K_hat tanh(S/eps)                           (21, 25)
        - (S - B phi) - K_hat Gamma S / (S^T S + eps_s^2)                             (24)
    V = R - chi e1_dot - beta sigma'(e1) e1_dot - lambda (d_hat_n - d_hat_{n-1})/h    (24)
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V])                              (23-25)

(the - d_hat of u only with ``ControllerGains.feedforward``, the default; lambda d_hat in S
always; the lambda difference term of V only with ``AdaptiveGains.dhat_rate``, the default: it is
the derivative of S's lambda d_hat, eq 20, which eq 24 leaves to the robust term), with phi the
anti-windup state (eq 18, :class:`AntiWindupGains`) and K_hat the bounded adaptive gain
(sigma-modification replacing eq 34, :class:`AdaptiveGains`). Units: S_z in m s^-alpha, S_theta in
rad s^-alpha (D^(alpha-1) of a velocity), K_hat in units of S per second (m s^-(1+alpha) in heave,
rad s^-(1+alpha) in pitch: the paper's one scalar gain serves both channels). docs/model.md
section 7 and docs/decisions.md give every choice with its reason. Arithmetic on Python floats as
``foilsim.sliding_mode`` states (|S| = sqrt(S0 S0 + S1 S1), tanh from ``math.tanh``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter
from foilsim.fractional import GrunwaldLetnikov
from foilsim.pairs import solve2
from foilsim.plant import NOMINAL, Coefficients
from foilsim.sliding_mode import (
    DEFAULT_COMMON,
    MEMORY_MODES,
    MU_TANH,
    ControllerGains,
    _floats,
    _pair,
    _real,
    _SlidingModeBase,
)

__all__ = [
    "AdaptiveGains", "Afontsmc", "AntiWindupGains", "EXCESS_SOURCES", "FractionalGains",
    "UNSATURATED_MODES",
]

MIN_REGULARISATION = 1e-150
"""Smallest eps_s and eps_phi: their square (>= 1e-300) is a positive normal float, so the
regularised denominators S^T S + eps_s^2 and |phi|^2 + eps_phi^2 are > 0 for every S, phi."""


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

    alpha: float = parameter(0.6, "1", (0.01, 0.99), "fractional order of the surface, "
                             "0 < alpha < 1", "paper Sec. 4.2")
    k_tanh: float = parameter(0.5, "1", (1e-6, 1e3), "fixed tanh reaching gain K of FOTSMC, "
                              "lower bound and initial value K_min of AFONTSMC's K_hat [units "
                              "of S per s]", "docs/decisions.md")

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
        (eps_s = sqrt(Gamma(0) eps)). Allowed [1e-150, inf): eps_s^2 stays a positive normal
        float, so the denominator S^T S + eps_s^2 is never zero.
    observer_gain_norm : float
        |g| of the observer gain in eq 24 [1/s]. Default 12 (= |diag(10, 12)|, paper Table 2).
        Allowed [0, inf).
    dhat_rate : bool
        Include -lambda (d_hat_n - d_hat_{n-1})/h in the demand V. Default True: S holds
        lambda d_hat (eq 19), so S_dot holds lambda d_hat_dot (eq 20) and S_dot = R needs it
        cancelled; eq 24 has no such term (it bounds lambda g d_tilde by the robust term's
        lambda |g| |S| instead). False = eq 24 literally (docs/decisions.md).
    """

    lam: float = parameter(0.002, "s", (0.0, 1.0), "lambda, weight of d_hat in S", "eq 19; "
                           "docs/decisions.md")
    gamma: float = parameter(10.0, "1", (1e-6, 1e4), "adaptation rate of K_hat [1/s per unit "
                             "of S]", "docs/decisions.md")
    sigma: float = parameter(0.02, "1", (1e-9, 1e3), "leakage (sigma-modification) of K_hat "
                             "[units of S]", "docs/decisions.md")
    k_max: float = parameter(3.0, "1", (1e-6, 1e3), "upper projection bound of K_hat",
                             "docs/decisions.md")
    robust_term: bool = parameter(True, "1", None, "include eq 24's S^+ K_hat Gamma term "
                                  "(regularised)", "eq 24")
    eps_s: float = parameter(0.2, "1", (1e-9, 1e3), "regularisation of S^+ = S/(S^T S + "
                             "eps_s^2) [units of S]", "docs/decisions.md")
    observer_gain_norm: float = parameter(12.0, "1/s", (0.0, 1e4), "|g| of the observer gain "
                                          "in eq 24", "paper Table 2 (|diag(10, 12)|)")
    dhat_rate: bool = parameter(True, "1", None, "include -lambda (d_hat_n - d_hat_{n-1})/h in "
                                "the demand (the derivative of lambda d_hat in S, eqs 19-20); "
                                "false = eq 24 literally", "eqs 19-20, 24; docs/decisions.md",
                                name="dhat_rate_term")

    def __post_init__(self):
        o = "AdaptiveGains"
        _real(o, "lam", self.lam, lo=0.0)
        _real(o, "gamma", self.gamma, lo=0.0, lo_open=True)
        _real(o, "sigma", self.sigma, lo=0.0, lo_open=True)
        _real(o, "k_max", self.k_max, lo=0.0, lo_open=True)
        for name in ("robust_term", "dhat_rate"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{o}.{name} = {getattr(self, name)!r}: must be True or False")
        _real(o, "eps_s", self.eps_s, lo=MIN_REGULARISATION)
        _real(o, "observer_gain_norm", self.observer_gain_norm, lo=0.0)


UNSATURATED_MODES = ("decay", "hold")
EXCESS_SOURCES = ("servo", "position")
"""Values of ``AntiWindupGains.excess``: the servo excess applied - commanded, or the
position-saturation excess sat(commanded) - commanded (``foilsim.actuator``)."""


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
        Regularisation of 1/|phi|^2 -> 1/(|phi|^2 + eps_phi^2) [rad]. Default 1e-3. Allowed
        [1e-150, inf): the denominator is never zero.
    excess : str
        Which excess delta_u the compensator gets (the caller passes it as ``excess``, read from
        :attr:`Afontsmc.excess_source`): 'position' (default: sat(commanded) - commanded, the
        position saturation of eqs 17-18 only) or 'servo' (applied - commanded of the servo:
        its lag and rate limit count as saturation too). Equal with the ideal servo.
    """

    enabled: bool = parameter(True, "1", None, "false removes the compensator (phi = 0, the "
                              "k3/rho path)", "eq 18", name="antiwindup")
    k3: float = parameter(3.0, "1/s", (1.0, 1e3), "decay rate of phi, k3 > 1 (also eq 24's "
                          "k3 eps)", "paper Sec. 4.2")
    rho: float = parameter(10.0, "1/s", (1e-6, 1e4), "gain of delta_u", "paper Sec. 4.2")
    p_diag: tuple = parameter((1.0 / 36.0, 1.0 / 18.0), "1", (1e-9, 1e3), "P = diag(p1, p2) "
                              "of the Lyapunov function (27), |P| in eq 24", "paper Sec. 4.2")
    tau: float = parameter(1e-3, "rad", (0.0, 1.0), "activation threshold on |delta_u| (the "
                           "excess applied - commanded)", "docs/decisions.md")
    unsaturated: str = parameter("decay", "1", None, "phi when inactive: decay (phi_dot = -k3 "
                                 "phi) or hold (phi_dot = 0, literal eq 18)", "eq 18",
                                 choices=UNSATURATED_MODES)
    normalisation: bool = parameter(False, "1", None, "include eq 18's term -(|S^T "
                                    "D^(alpha-1)(B du)| + rho^2/2 du^T du)/|phi|^2 phi",
                                    "docs/decisions.md")
    eps_phi: float = parameter(1e-3, "rad", (1e-9, 1.0), "regularisation of 1/|phi|^2 -> "
                               "1/(|phi|^2 + eps_phi^2)", "docs/decisions.md")
    excess: str = parameter("position", "1", None, "excess fed to the compensator: position "
                            "(default: sat(commanded) - commanded, eqs 17-18) or servo (applied "
                            "- commanded, also the servo's lag and rate-limit error)",
                            "eqs 17-18; docs/decisions.md", choices=EXCESS_SOURCES,
                            name="antiwindup_excess")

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
        _real(o, "eps_phi", self.eps_phi, lo=MIN_REGULARISATION)
        if self.excess not in EXCESS_SOURCES:
            raise ValueError(
                f"{o}.excess = {self.excess!r}: allowed values are {EXCESS_SOURCES}"
            )

    @property
    def p_norm(self) -> float:
        """Spectral norm |P| = max(p1, p2)."""
        return float(max(self.p_diag))



_DEFAULT_FRACTIONAL = FractionalGains()
_DEFAULT_ADAPTIVE = AdaptiveGains()
_DEFAULT_ANTIWINDUP = AntiWindupGains()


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

    @staticmethod
    def _tanh(x0: float, x1: float) -> tuple[float, float]:
        """tanh of the pair (x0, x1) (math.tanh: libm)."""
        return math.tanh(x0), math.tanh(x1)

    def _ops_reset(self):
        self._surface_op.reset()
        self._demand_op.reset()

    def _ops_state(self) -> dict:
        return {"surface_op": self._surface_op.get_state(),
                "demand_op": self._demand_op.get_state()}

    def _ops_set(self, state: dict) -> None:
        self._surface_op.set_state(state["surface_op"])
        self._demand_op.set_state(state["demand_op"])



class Afontsmc(_FractionalBase):
    """Adaptive fractional-order nonsingular fast TSMC with anti-windup (paper eqs 18-25).

    S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1) + lambda d_hat                   (19)
    V = -K1 sig_eps^m(S) - K2 sig^n(S) - K_hat tanh(S/eps)                           (21, 25)
        - (S - B phi) - K_hat Gamma S/(S^T S + eps_s^2)                                (24)
        - chi e1_dot - beta sigma'(e1) e1_dot - lambda D_h d_hat                       (24)
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V])                              (23-25)

    phi: anti-windup state (eq 18) driven by the previous step's excess (the servo's or the
    position-saturation excess, ``AntiWindupGains.excess``); K_hat: bounded adaptive gain
    (module docstring). The lambda D_h d_hat term only with ``AdaptiveGains.dhat_rate``.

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
        common: ControllerGains = DEFAULT_COMMON,
        fractional: FractionalGains = _DEFAULT_FRACTIONAL,
        adaptive: AdaptiveGains = _DEFAULT_ADAPTIVE,
        antiwindup: AntiWindupGains = _DEFAULT_ANTIWINDUP,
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
        self.excess_source = antiwindup.excess
        aw = antiwindup
        # Gamma(S) = gamma0 + gamma1 |S|  (eq 24 bracket); Gamma is one scalar for both channels,
        # so its k3 eps is the paper's scalar eps, the heave boundary layer, under every zone_rule
        w0, w1 = common.disturbance_bound
        self._gamma0 = aw.k3 * common.eps + 2.0 * aw.p_norm * math.sqrt(w0 * w0 + w1 * w1)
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
        self._phi = (0.0, 0.0)  # Python floats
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
        self._phi = tuple(phi.tolist())
        self._dhat_prev = tuple(dhat_prev.tolist())

    @property
    def k_hat(self) -> float:
        """Current adaptive gain K_hat."""
        return self._k_hat

    @property
    def phi(self) -> np.ndarray:
        """Current anti-windup state phi [rad] (a copy)."""
        return np.array(self._phi)

    # -- law -----------------------------------------------------------------------------------
    def _update_phi(self, s, excess, bmat) -> None:
        """Eq 18 over the step just ended; s and excess pairs of floats, bmat (B00, B01, B10,
        B11)."""
        aw = self.antiwindup
        if not aw.enabled:
            return
        e0, e1 = excess
        i_bdu = None
        if self._norm_op is not None:
            b00, b01, b10, b11 = bmat
            i_bdu = self._norm_op.step2(b00 * e0 + b01 * e1, b10 * e0 + b11 * e1)
        if self._n == 0:
            return  # no step has ended yet: the excess input carries no information
        e_sq = e0 * e0 + e1 * e1
        active = math.sqrt(e_sq) > aw.tau  # |excess|
        p0, p1 = self._phi
        if active:
            dec, gain = self._phi_decay, self._phi_gain
            n0, n1 = dec * p0 + gain * e0, dec * p1 + gain * e1
            if aw.normalisation:
                c = abs(s[0] * i_bdu[0] + s[1] * i_bdu[1]) + 0.5 * aw.rho**2 * e_sq
                nu = c / ((p0 * p0 + p1 * p1) + aw.eps_phi**2)  # > 0: MIN_REGULARISATION
                den = 1.0 + self.h * nu
                n0, n1 = n0 / den, n1 / den
            self._phi = (n0, n1)
        elif aw.unsaturated == "decay":
            dec = self._phi_decay
            self._phi = (dec * p0, dec * p1)

    def _update_gain(self, s_norm: float) -> None:
        if self._n == 0:
            return
        ad = self.adaptive
        k_min = self.fractional.k_tanh
        target = k_min + s_norm / ad.sigma
        k = target + (self._k_hat - target) * self._k_decay
        self._k_hat = min(max(k, k_min), ad.k_max)

    def step_values(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point: (cmd_fore, cmd_aft, s_z, s_theta, K_hat).

        Parameters as :meth:`Tsmc.step`; d_hat [m/s^2, rad/s^2] is fed forward and enters S;
        excess [rad] = the actuator's excess of the step just ended, the one
        ``AntiWindupGains.excess`` names (:attr:`excess_source`: servo applied - commanded, or
        position sat(commanded) - commanded), ignored at the first call.
        """
        x1, x2, xd, xd_dot, xd_ddot, d_hat, excess = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        # per channel on Python floats, the vector form of the class docstring
        ad = self.adaptive
        eps0, eps1 = self.common.eps_pair  # boundary layer per channel (zone_rule)
        lam, h = ad.lam, self.h
        chi0, chi1 = self._chi_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        t0, t1, tr0, tr1 = self._terminal(e0, e1, ed0, ed1)
        dh0, dh1 = d_hat
        if ad.dhat_rate:  # lambda D_h d_hat, the derivative of S's lambda d_hat
            pv0, pv1 = d_hat if self._n == 0 else self._dhat_prev
            dr0, dr1 = lam * (dh0 - pv0) / h, lam * (dh1 - pv1) / h
        else:  # eq 24 literally
            dr0 = dr1 = 0.0
        j0, j1 = self._surface_op.step2(ed0, ed1)
        s0 = j0 + chi0 * e0 + t0 + lam * dh0
        s1 = j1 + chi1 * e1 + t1 + lam * dh1
        s_sq = s0 * s0 + s1 * s1
        s_norm = math.sqrt(s_sq)  # |S|
        f0, f1, bmat = self._nominal(x1, x2)
        self._update_phi((s0, s1), excess, bmat)
        self._update_gain(s_norm)
        k = self._k_hat
        p0, p1 = self._reaching_power(s0, s1)
        th0, th1 = self._tanh(s0 / eps0, s1 / eps1)
        b00, b01, b10, b11 = bmat
        ph0, ph1 = self._phi
        bp0, bp1 = b00 * ph0 + b01 * ph1, b10 * ph0 + b11 * ph1  # B phi
        r0 = p0 - k * th0 - s0 + bp0
        r1 = p1 - k * th1 - s1 + bp1
        if ad.robust_term:
            gamma = self._gamma0 + self._gamma1 * s_norm
            den = s_sq + ad.eps_s**2  # >= eps_s^2 > 0 (MIN_REGULARISATION)
            kg = k * gamma
            r0, r1 = r0 - kg * s0 / den, r1 - kg * s1 / den
        self._target = (r0, r1)
        a0, a1 = self._demand_op.step2(r0 - chi0 * ed0 - tr0 - dr0, r1 - chi1 * ed1 - tr1 - dr1)
        r0, r1 = a0 + xd_ddot[0] - f0, a1 + xd_ddot[1] - f1
        if self.common.feedforward:  # - d_hat in u (eqs 23-25); lambda d_hat in S stays
            r0, r1 = r0 - dh0, r1 - dh1
        cmd = solve2(self._where, b00, b01, b10, b11, r0, r1)
        out = self._finish(cmd, (s0, s1), k)
        self._dhat_prev = d_hat
        self._n += 1
        return out


