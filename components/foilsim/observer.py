"""Nonlinear disturbance observer with fractional-order terms (FNDOB) and its integer form (DOB).

Paper eqs (13)-(15), with the x_d_ddot term needed for tracking (docs/model.md section 6):

    e1     = x1 - x_d,          e1_dot = x2 - x_d_dot,          sig^r(x) = |x|^r sign(x)
    H      = e1_dot + lambda1 D^(alpha-1) sig^lambda2(e1)                              (13)
    d_hat  = L + g H                                                                   (14)
    L_dot  = -g [f_bar + B delta + L + g H + lambda1 D^alpha sig^lambda2(e1) - x_d_ddot]  (14)

x1 = [z, theta] (m, rad), x2 = [z_dot, theta_dot] (m/s, rad/s); f_bar(x1, x2) and B(x1) are the
NOMINAL model of ``foilsim.plant.nominal_model`` (x2_dot = f_bar + B delta + d_w); delta = APPLIED
flap angles [fore, aft] (rad); g = diag(g_z, g_theta) [1/s]; d_hat = [heave, pitch] estimate of
the lumped disturbance d_w [m/s^2, rad/s^2]. Signs as in docs/model.md section 2 (z down, bow up).
DOB = the same observer without the fractional terms (lambda1 = 0). Since H_dot = e1_ddot +
lambda1 D^alpha sig(e1), the estimation error obeys d_tilde_dot = -g d_tilde + d_w_dot (eq 15):
the fractional term cancels, so FNDOB and DOB coincide in continuous time.

Fractional operators (docs/model.md sections 5 and 7): s_n = sig^lambda2(e1(t_n)) sampled at the
macro step h, I_n = GL^(alpha-1)(s)_n (a fractional integral of s itself) and D_n = Caputo
GL^alpha(s)_n = GL^alpha(s - s_0)_n, two channels each, ``foilsim.fractional.GrunwaldLetnikov``
(bounded memory by default). The exact GL identity (I_{n+1} - I_n)/h = GL^alpha(s)_{n+1} then
gives (I_{n+1} - I_n)/h - D_{n+1} = s_0 h^-alpha sum_{j=0..n+1} w^(alpha)_j, which is the discrete
Riemann-Liouville initial-condition term s_0 t^-alpha / Gamma(1 - alpha): FNDOB and DOB differ
only through it (zero when e1(0) = 0) and through the bounded-memory approximation.

Discretisation of L (one call per communication point t_n = t0 + n h). Over [t_n, t_{n+1}] the
L-ODE is linear in L and is solved exactly (exponential integrator, pole exp(-g h), stable for
every g h > 0) with the measured H interpolated linearly between its two sampled values
(first-order hold) and the model terms m = f_bar + B delta - x_d_ddot held at their step mean
(trapezoid of the values at both ends; delta is the flap held over the step). In terms of d_hat:

    d_hat_{n+1} = a d_hat_n + (1 - a) [ (H_{n+1} - H_n)/h - (m_n + m_{n+1})/2 - lambda1 D_{n+1} ]
    a = exp(-g h),  L_{n+1} = d_hat_{n+1} - g H_{n+1}

i.e. d_hat is the exact zero-order-hold discretisation of the low pass d_hat_dot = g (d - d_hat)
driven by the step mean of the disturbance, because the plant satisfies exactly
(e1_dot_{n+1} - e1_dot_n)/h = mean over the step of (m + d_w): unit DC gain, and a step error
decays exactly as exp(-g t_n). (Holding H at one end instead leaves a gain mismatch g h vs
1 - exp(-g h), a bias of about (g h / 2) e1_ddot: 2.5-3 % of the acceleration at 5 ms.) With
``internal_step`` h/N (N sub-steps) the model terms are interpolated linearly and each sub-step
uses its own mean; N -> infinity is the exact solution with linear-in-time inputs, N = 1 (the
default) the formula above; they differ by O(g h^2 dm/dt).

Initialisation: the first call (n = 0, at t0) sets L_0 = -g H_0 so that d_hat(t0) = 0. One sample
carries no information on d_w (it needs a velocity difference), so zero is the neutral estimate;
L_0 = 0 would instead output a start-up kick g H_0 = g e1_dot(0) (+ the fractional part) that the
controller would feed forward. The flap argument of that first call is not used.

Arithmetic: per channel on Python floats in the written order (B delta as b00 d0 + b01 d1, etc.):
IEEE operations, the same bits on every machine. |e1|^lambda2 (``**`` on floats) and the constants
exp(-g tau), expm1 (``math``) come from the C library (libm), the one part that may differ
between machines in the last bit.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter
from foilsim.fractional import GrunwaldLetnikov
from foilsim.pairs import checked_pair, float_pairs
from foilsim.plant import NOMINAL, Coefficients, _flap_accelerations, _nominal_terms

__all__ = ["DisturbanceObserver", "ObserverParameters", "sig"]

STATE_FORMAT = "foilsim.observer.DisturbanceObserver"
STATE_VERSION = 1
MEMORY_MODES = ("bounded", "full")
_CHANNELS = ("z", "theta")


def _sig(x: float, r: float) -> float:
    """sig^r(x) of one float: copysign(|x|^r, x), 0 at x = 0 (the observer's per-step form)."""
    return math.copysign(abs(x) ** r, x) if x != 0.0 else 0.0


def sig(x, r: float) -> np.ndarray:
    """sig^r(x) = |x|^r sign(x), elementwise (continuous for r > 0; sig^r(0) = 0).

    Parameters
    ----------
    x : array_like
        Input.
    r : float
        Exponent, > 0.
    """
    x = np.asarray(x, dtype=float)
    r = float(r)
    return np.array([_sig(v, r) for v in x.reshape(-1).tolist()], dtype=float).reshape(x.shape)


def _real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"ObserverParameters.{name} = {value!r}: must be a real number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"ObserverParameters.{name} = {value!r}: must be finite")
    return value


@dataclass(frozen=True)
class ObserverParameters:
    """Parameters of the FNDOB / DOB (each declared once: unit, default, source).

    Attributes
    ----------
    g_z : float
        Observer gain of the heave channel [1/s]. Default 10 (paper Table 2, Sec. 4.1).
        Allowed (0, inf).
    g_theta : float
        Observer gain of the pitch channel [1/s]. Default 12 (paper Table 2). Allowed (0, inf).
    lambda1 : float
        Weight of the fractional term [-]. Default 0.1 (paper Sec. 4.1). Allowed [0, inf)
        (0 = DOB behaviour).
    lambda2 : float
        Exponent of sig^lambda2(e1) [-]. Default 0.2 (paper Sec. 4.1). Allowed (0, 1].
    alpha : float
        Fractional order [-]: D^(alpha-1) and D^alpha. Default 0.5 (paper Sec. 4.1). Allowed
        (0, 1) (paper Sec. 3.1).
    fractional : bool
        True = FNDOB (eqs 13-14); False = DOB, the same observer without the fractional terms
        (docs/model.md section 6). Default True.
    internal_step : float
        Integration step of L inside a macro step [s]; 0 (default) = one sub-step per macro step
        (docs/model.md section 6). When > 0 it must divide the macro step. Allowed [0, inf).
    memory : str
        Memory of the fractional operators, 'bounded' (default, docs/model.md section 5) or 'full'.
    coefficients : Coefficients
        Nominal model used for f_bar and B. Default :data:`foilsim.plant.NOMINAL` (docs/model.md
        section 3: the observer always uses the nominal values).
    """

    g_z: float = parameter(10.0, "1/s", (1e-6, 1e4), "observer gain, heave", "paper Table 2")
    g_theta: float = parameter(12.0, "1/s", (1e-6, 1e4), "observer gain, pitch",
                               "paper Table 2")
    lambda1: float = parameter(0.1, "1", (0.0, 1e3), "weight of the fractional term",
                               "paper Sec. 4.1")
    lambda2: float = parameter(0.2, "1", (0.0, 2.0), "power of sig^lambda2(e1)",
                               "paper Sec. 4.1")
    alpha: float = parameter(0.5, "1", (0.01, 0.99), "fractional order", "paper Sec. 4.1")
    fractional: bool = parameter(True, "1", None, "true = FNDOB, false = DOB (no fractional "
                                 "term)", "paper Sec. 4.1")
    internal_step: float = parameter(0.0, "s", (0.0, 1.0), "sub-step of the L integration; "
                                     "0 = one sub-step per sample")
    memory: str = "bounded"
    coefficients: Coefficients = NOMINAL

    def __post_init__(self):
        for name in ("g_z", "g_theta"):
            value = _real(name, getattr(self, name))
            if not value > 0.0:
                raise ValueError(
                    f"ObserverParameters.{name} = {value!r} 1/s: allowed range is (0, inf)"
                )
        if not _real("lambda1", self.lambda1) >= 0.0:
            raise ValueError(
                f"ObserverParameters.lambda1 = {self.lambda1!r}: allowed range is [0, inf)"
            )
        if not 0.0 < _real("lambda2", self.lambda2) <= 1.0:
            raise ValueError(
                f"ObserverParameters.lambda2 = {self.lambda2!r}: allowed range is (0, 1]"
            )
        if not 0.0 < _real("alpha", self.alpha) < 1.0:
            raise ValueError(f"ObserverParameters.alpha = {self.alpha!r}: allowed range is (0, 1)")
        if not isinstance(self.fractional, (bool, np.bool_)):
            raise ValueError(
                f"ObserverParameters.fractional = {self.fractional!r}: must be True (FNDOB) or "
                "False (DOB)"
            )
        if not _real("internal_step", self.internal_step) >= 0.0:
            raise ValueError(
                f"ObserverParameters.internal_step = {self.internal_step!r} s: allowed range is "
                "[0, inf) (0 = one sub-step per macro step)"
            )
        if self.memory not in MEMORY_MODES:
            raise ValueError(
                f"ObserverParameters.memory = {self.memory!r}: allowed values are {MEMORY_MODES}"
            )
        if not isinstance(self.coefficients, Coefficients):
            raise ValueError(
                f"ObserverParameters.coefficients = {self.coefficients!r}: must be a "
                "foilsim.plant.Coefficients"
            )

    @property
    def gains(self) -> np.ndarray:
        """diag(g) as the vector [g_z, g_theta] [1/s]."""
        return np.array([self.g_z, self.g_theta], dtype=float)


def _vector2(name: str, value, labels=("z", "theta")) -> tuple[float, float]:
    """An input pair of :meth:`DisturbanceObserver.step` as two Python floats, checked."""
    return checked_pair("DisturbanceObserver.step", name, value, labels)


class DisturbanceObserver:
    """FNDOB / DOB of paper eqs (13)-(14), one :meth:`step` per communication point.

    Parameters
    ----------
    params : ObserverParameters
        Gains, fractional settings, sub-steps, nominal model.
    step : float
        Macro (communication) step h [s], finite and > 0; the fractional operators sample at it.

    Notes
    -----
    Call :meth:`step` at t0, t0 + h, t0 + 2h, ... with the measurement at that point. The first
    call initialises (returns 0); each later call integrates L over the step just ended, with the
    applied flaps that were held over it. All evolving state (L, the last sampled H and model
    terms, both fractional operators, the call counter) is in :meth:`get_state`.
    """

    def __init__(self, params: ObserverParameters = ObserverParameters(), step: float = 5e-3):
        if not isinstance(params, ObserverParameters):
            raise ValueError(
                f"DisturbanceObserver: params must be ObserverParameters, got {params!r}"
            )
        if (
            isinstance(step, bool)
            or not isinstance(step, numbers.Real)
            or not (math.isfinite(step) and step > 0.0)
        ):
            raise ValueError(f"DisturbanceObserver: step = {step!r} s: must be finite and > 0")
        self.params = params
        self.h = float(step)
        if params.internal_step == 0.0:
            n_sub = 1
        else:
            n_sub = round(self.h / params.internal_step)
            if n_sub < 1 or abs(n_sub * params.internal_step - self.h) > 1e-9 * self.h:
                raise ValueError(
                    f"ObserverParameters.internal_step = {params.internal_step!r} s must divide "
                    f"the macro step {self.h!r} s into an integer number (>= 1) of sub-steps"
                )
        self.n_sub = int(n_sub)
        self._g = params.gains
        tau = self.h / self.n_sub
        # per-step constants as Python floats: g, -g, a = exp(-g tau), 1 - a = -expm1(-g tau)
        g = (params.g_z, params.g_theta)
        self._g_f = g
        self._ng_f = (-g[0], -g[1])
        self._a_f = (math.exp(-g[0] * tau), math.exp(-g[1] * tau))
        self._b_f = (-math.expm1(-g[0] * tau), -math.expm1(-g[1] * tau))
        self._flap_key = self._flap_acc = None  # coefficients -> their flap matrix
        self._fractional = bool(params.fractional)
        if self._fractional:
            self._integral = GrunwaldLetnikov(
                params.alpha - 1.0, self.h, channels=2, memory=params.memory, caputo=True
            )
            self._derivative = GrunwaldLetnikov(
                params.alpha, self.h, channels=2, memory=params.memory, caputo=True
            )
        else:
            self._integral = self._derivative = None
        self.reset()

    # -- state -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state before the first call."""
        self._k = 0
        self._L = (0.0, 0.0)  # pairs of Python floats; B_prev a 2x2 nested tuple of floats
        self._h_prev = (0.0, 0.0)
        self._f_prev = (0.0, 0.0)
        self._b_prev = ((0.0, 0.0), (0.0, 0.0))
        self._xdd_prev = (0.0, 0.0)
        if self._fractional:
            self._integral.reset()
            self._derivative.reset()

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable; floats round-trip exactly)."""
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "k": int(self._k),
            "L": list(self._L),
            "H_prev": list(self._h_prev),
            "f_prev": list(self._f_prev),
            "B_prev": [list(row) for row in self._b_prev],
            "xdd_prev": list(self._xdd_prev),
            "integral": self._integral.get_state() if self._fractional else None,
            "derivative": self._derivative.get_state() if self._fractional else None,
        }

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        if state.get("format") != STATE_FORMAT or state.get("version") != STATE_VERSION:
            raise ValueError(
                f"DisturbanceObserver.set_state: format/version {state.get('format')!r}/"
                f"{state.get('version')!r}, expected {STATE_FORMAT!r}/{STATE_VERSION}"
            )
        if (state["integral"] is None) == self._fractional:
            raise ValueError(
                "DisturbanceObserver.set_state: state is from a "
                f"{'DOB' if state['integral'] is None else 'FNDOB'} observer, this one is "
                f"{'FNDOB' if self._fractional else 'DOB'}"
            )
        k = int(state["k"])
        if k < 0:
            raise ValueError(f"DisturbanceObserver.set_state: k = {k!r}: must be >= 0")
        arrays = {}
        for key, shape in (
            ("L", (2,)),
            ("H_prev", (2,)),
            ("f_prev", (2,)),
            ("B_prev", (2, 2)),
            ("xdd_prev", (2,)),
        ):
            arr = np.array(state[key], dtype=float)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"DisturbanceObserver.set_state: {key} = {state[key]!r}: need finite values "
                    f"of shape {shape}"
                )
            arrays[key] = arr
        if self._fractional:
            self._integral.set_state(state["integral"])
            self._derivative.set_state(state["derivative"])
        self._k = k
        self._L = tuple(arrays["L"].tolist())
        self._h_prev = tuple(arrays["H_prev"].tolist())
        self._f_prev = tuple(arrays["f_prev"].tolist())
        (b00, b01), (b10, b11) = arrays["B_prev"].tolist()
        self._b_prev = ((b00, b01), (b10, b11))
        self._xdd_prev = tuple(arrays["xdd_prev"].tolist())

    @property
    def steps_taken(self) -> int:
        """Number of :meth:`step` calls since the last reset (0 = not initialised)."""
        return self._k

    @property
    def estimate(self) -> np.ndarray:
        """Latest estimate d_hat = L + g H [m/s^2, rad/s^2] (zeros before the first call)."""
        return np.array(self._L) + self._g * np.array(self._h_prev)

    # -- the observer ------------------------------------------------------------------------------
    def step(self, x1, x2, delta, xd, xd_dot, xd_ddot) -> np.ndarray:
        """Take the measurement at the new communication point and return d_hat there.

        :meth:`step_values` as a fresh ndarray (2,); parameters and errors there.
        """
        dh0, dh1 = self.step_values(x1, x2, delta, xd, xd_dot, xd_ddot)
        return np.array([dh0, dh1])

    def step_values(self, x1, x2, delta, xd, xd_dot, xd_ddot) -> tuple[float, float]:
        """Take the measurement at the new communication point and return d_hat there.

        Parameters
        ----------
        x1 : array_like, shape (2,)
            [z (m), theta (rad)] measured at the new point; |theta| < pi/2.
        x2 : array_like, shape (2,)
            [z_dot (m/s), theta_dot (rad/s)] at the new point.
        delta : array_like, shape (2,)
            Applied flaps [fore, aft] (rad) held over the step just ended (unused at the first
            call).
        xd, xd_dot, xd_ddot : array_like, shape (2,)
            Reference [z_d, theta_d] and its first two derivatives at the new point.

        Returns
        -------
        (float, float)
            d_hat = [heave (m/s^2), pitch (rad/s^2)] estimate of the lumped disturbance.

        Raises
        ------
        ValueError
            On a non-finite or mis-shaped input (named), |theta| >= pi/2, or a non-finite result.
        """
        if not float_pairs((x1, x2, delta, xd, xd_dot, xd_ddot)):  # else convert and check
            x1, x2, delta, xd, xd_dot, xd_ddot = self._checked(x1, x2, delta, xd, xd_dot,
                                                               xd_ddot)
        if not abs(x1[1]) < 0.5 * math.pi:
            raise ValueError(
                f"DisturbanceObserver.step: x1[1] (theta) = {np.float64(x1[1])!r} rad: allowed "
                "range is (-pi/2, pi/2) (nominal model divides by cos(theta))"
            )
        return self._estimate(x1, x2, delta, xd, xd_dot, xd_ddot)

    @staticmethod
    def _checked(x1, x2, delta, xd, xd_dot, xd_ddot):
        """The six inputs as pairs of Python floats, or a ValueError naming the bad one."""
        x1 = _vector2("x1", x1)
        x2 = _vector2("x2", x2, ("z_dot", "theta_dot"))
        delta = _vector2("delta", delta, ("flap_fore", "flap_aft"))
        xd = _vector2("xd", xd)
        xd_dot = _vector2("xd_dot", xd_dot, ("z_ref_dot", "theta_ref_dot"))
        xd_ddot = _vector2("xd_ddot", xd_ddot, ("z_ref_ddot", "theta_ref_ddot"))
        return x1, x2, delta, xd, xd_dot, xd_ddot

    def _estimate(self, x1, x2, delta, xd, xd_dot, xd_ddot) -> tuple[float, float]:
        """d_hat from checked inputs (pairs of finite floats, |theta| < pi/2)."""
        # per channel on Python floats, the vector form of the module docstring
        p = self.params
        g0, g1 = self._g_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        h0, h1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        fd0 = fd1 = 0.0
        if self._fractional:
            lam = p.lambda1
            lam2 = p.lambda2
            s0, s1 = _sig(e0, lam2), _sig(e1, lam2)  # sig^lambda2(e1)
            i0, i1 = self._integral.step2(s0, s1)
            h0, h1 = h0 + lam * i0, h1 + lam * i1
            q0, q1 = self._derivative.step2(s0, s1)
            fd0, fd1 = lam * q0, lam * q1
        coeffs = p.coefficients
        if coeffs is not self._flap_key:
            self._flap_key, self._flap_acc = coeffs, _flap_accelerations(coeffs)
        f0, f1, b00, b01, b10, b11 = _nominal_terms(
            coeffs, self._flap_acc, x1[0], x1[1], x2[0], x2[1]
        )
        b_new = ((b00, b01), (b10, b11))
        if self._k == 0:
            ng0, ng1 = self._ng_f
            l0, l1 = ng0 * h0, ng1 * h1
        else:
            # B_prev delta and B_new delta
            (pb00, pb01), (pb10, pb11) = self._b_prev
            u0, u1 = delta
            bp0, bp1 = pb00 * u0 + pb01 * u1, pb10 * u0 + pb11 * u1
            bn0, bn1 = b00 * u0 + b01 * u1, b10 * u0 + b11 * u1
            fp0, fp1 = self._f_prev
            xp0, xp1 = self._xdd_prev
            mp0, mp1 = fp0 + bp0 - xp0, fp1 + bp1 - xp1
            mn0, mn1 = f0 + bn0 - xd_ddot[0], f1 + bn1 - xd_ddot[1]
            hp0, hp1 = self._h_prev
            step = self.h
            sl0, sl1 = (h0 - hp0) / step, (h1 - hp1) / step
            l_0, l_1 = self._L
            d0, d1 = l_0 + g0 * hp0, l_1 + g1 * hp1
            a0, a1 = self._a_f
            c0, c1 = self._b_f
            n = self.n_sub
            for j in range(n):
                w = (j + 0.5) / n
                mm0 = mp0 + w * (mn0 - mp0)
                mm1 = mp1 + w * (mn1 - mp1)
                d0 = a0 * d0 + c0 * (sl0 - mm0 - fd0)
                d1 = a1 * d1 + c1 * (sl1 - mm1 - fd1)
            l0, l1 = d0 - g0 * h0, d1 - g1 * h1
        dh0, dh1 = l0 + g0 * h0, l1 + g1 * h1
        if not (math.isfinite(dh0) and math.isfinite(dh1)):
            raise ValueError(
                f"DisturbanceObserver.step: estimate became non-finite ({[dh0, dh1]}) at "
                f"step {self._k}; inputs out of range (x1={list(x1)}, x2={list(x2)}, "
                f"delta={list(delta)})"
            )
        self._L = (l0, l1)
        self._h_prev = (h0, h1)
        self._f_prev = (f0, f1)
        self._b_prev = b_new
        self._xdd_prev = xd_ddot
        self._k += 1
        return dh0, dh1
