"""Nonlinear disturbance observer with fractional-order terms (FNDOB) and its integer form (DOB).

Paper eqs (13)-(15), with the x_d_ddot term needed for tracking (DESIGN section 6):

    e1     = x1 - x_d,          e1_dot = x2 - x_d_dot,          sig^r(x) = |x|^r sign(x)
    H      = e1_dot + lambda1 D^(alpha-1) sig^lambda2(e1)                              (13)
    d_hat  = L + g H                                                                   (14)
    L_dot  = -g [f_bar + B delta + L + g H + lambda1 D^alpha sig^lambda2(e1) - x_d_ddot]  (14)

x1 = [z, theta] (m, rad), x2 = [z_dot, theta_dot] (m/s, rad/s); f_bar(x1, x2) and B(x1) are the
NOMINAL model of ``foilsim.plant.nominal_model`` (x2_dot = f_bar + B delta + d_w); delta = APPLIED
flap angles [fore, aft] (rad); g = diag(g_z, g_theta) [1/s]; d_hat = [heave, pitch] estimate of
the lumped disturbance d_w [m/s^2, rad/s^2]. Signs as in DESIGN section 2 (z down, bow up).
DOB = the same observer without the fractional terms (lambda1 = 0). Since H_dot = e1_ddot +
lambda1 D^alpha sig(e1), the estimation error obeys d_tilde_dot = -g d_tilde + d_w_dot (eq 15):
the fractional term cancels, so FNDOB and DOB coincide in continuous time.

Fractional operators (DESIGN sections 5 and 7): s_n = sig^lambda2(e1(t_n)) sampled at the macro
step h, I_n = GL^(alpha-1)(s)_n (a fractional integral of s itself) and D_n = Caputo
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
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from foilsim.fractional import GrunwaldLetnikov
from foilsim.plant import NOMINAL, Coefficients, nominal_model

__all__ = ["DisturbanceObserver", "ObserverParameters", "sig"]

STATE_FORMAT = "foilsim.observer.DisturbanceObserver"
STATE_VERSION = 1
MEMORY_MODES = ("bounded", "full")
_CHANNELS = ("z", "theta")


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
    return np.sign(x) * np.abs(x) ** r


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
        (DESIGN section 6). Default True.
    internal_step : float
        Integration step of L inside a macro step [s]; 0 (default) = one sub-step per macro step
        (DESIGN section 6). When > 0 it must divide the macro step. Allowed [0, inf).
    memory : str
        Memory of the fractional operators, 'bounded' (default, DESIGN section 5) or 'full'.
    coefficients : Coefficients
        Nominal model used for f_bar and B. Default :data:`foilsim.plant.NOMINAL` (DESIGN
        section 3: the observer always uses the nominal values).
    """

    g_z: float = 10.0
    g_theta: float = 12.0
    lambda1: float = 0.1
    lambda2: float = 0.2
    alpha: float = 0.5
    fractional: bool = True
    internal_step: float = 0.0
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


def _vector(name: str, value, labels=("z", "theta")) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (2,):
        raise ValueError(
            f"DisturbanceObserver.step: {name} must hold 2 values {list(labels)}, got shape "
            f"{np.shape(value)}"
        )
    for i in range(2):
        if not math.isfinite(v[i]):
            raise ValueError(
                f"DisturbanceObserver.step: {name}[{i}] ({labels[i]}) = {v[i]!r}: must be finite"
            )
    return v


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
        self._a = np.exp(-self._g * tau)
        self._b = -np.expm1(-self._g * tau)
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
        self._L = np.zeros(2)
        self._h_prev = np.zeros(2)
        self._f_prev = np.zeros(2)
        self._b_prev = np.zeros((2, 2))
        self._xdd_prev = np.zeros(2)
        if self._fractional:
            self._integral.reset()
            self._derivative.reset()

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable; floats round-trip exactly)."""
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "k": int(self._k),
            "L": self._L.tolist(),
            "H_prev": self._h_prev.tolist(),
            "f_prev": self._f_prev.tolist(),
            "B_prev": self._b_prev.tolist(),
            "xdd_prev": self._xdd_prev.tolist(),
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
        self._L = arrays["L"]
        self._h_prev = arrays["H_prev"]
        self._f_prev = arrays["f_prev"]
        self._b_prev = arrays["B_prev"]
        self._xdd_prev = arrays["xdd_prev"]

    @property
    def steps_taken(self) -> int:
        """Number of :meth:`step` calls since the last reset (0 = not initialised)."""
        return self._k

    @property
    def estimate(self) -> np.ndarray:
        """Latest estimate d_hat = L + g H [m/s^2, rad/s^2] (zeros before the first call)."""
        return self._L + self._g * self._h_prev

    # -- the observer ------------------------------------------------------------------------------
    def step(self, x1, x2, delta, xd, xd_dot, xd_ddot) -> np.ndarray:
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
        ndarray, shape (2,)
            d_hat = [heave (m/s^2), pitch (rad/s^2)] estimate of the lumped disturbance.

        Raises
        ------
        ValueError
            On a non-finite or mis-shaped input (named), |theta| >= pi/2, or a non-finite result.
        """
        x1 = _vector("x1", x1)
        x2 = _vector("x2", x2, ("z_dot", "theta_dot"))
        delta = _vector("delta", delta, ("flap_fore", "flap_aft"))
        xd = _vector("xd", xd)
        xd_dot = _vector("xd_dot", xd_dot, ("z_ref_dot", "theta_ref_dot"))
        xd_ddot = _vector("xd_ddot", xd_ddot, ("z_ref_ddot", "theta_ref_ddot"))
        if not abs(x1[1]) < 0.5 * math.pi:
            raise ValueError(
                f"DisturbanceObserver.step: x1[1] (theta) = {x1[1]!r} rad: allowed range is "
                "(-pi/2, pi/2) (nominal model divides by cos(theta))"
            )
        p = self.params
        g = self._g
        e1 = x1 - xd
        h_new = x2 - xd_dot
        frac_d = np.zeros(2)
        if self._fractional:
            s = sig(e1, p.lambda2)
            h_new = h_new + p.lambda1 * self._integral.step(s)
            frac_d = p.lambda1 * self._derivative.step(s)
        f_new, b_new = nominal_model(x1, x2, p.coefficients)
        if self._k == 0:
            l_new = -g * h_new
        else:
            m_prev = self._f_prev + self._b_prev @ delta - self._xdd_prev
            m_new = f_new + b_new @ delta - xd_ddot
            slope = (h_new - self._h_prev) / self.h
            d = self._L + g * self._h_prev
            n = self.n_sub
            for j in range(n):
                m_mean = m_prev + ((j + 0.5) / n) * (m_new - m_prev)
                d = self._a * d + self._b * (slope - m_mean - frac_d)
            l_new = d - g * h_new
        d_hat = l_new + g * h_new
        if not np.all(np.isfinite(d_hat)):
            raise ValueError(
                f"DisturbanceObserver.step: estimate became non-finite ({d_hat.tolist()}) at "
                f"step {self._k}; inputs out of range (x1={x1.tolist()}, x2={x2.tolist()}, "
                f"delta={delta.tolist()})"
            )
        self._L = l_new
        self._h_prev = h_new
        self._f_prev = f_new
        self._b_prev = b_new
        self._xdd_prev = xd_ddot
        self._k += 1
        return d_hat
