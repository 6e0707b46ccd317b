"""Sliding-mode controllers of the FSHC: TSMC, FOTSMC and AFONTSMC (paper Sec. 3, eqs 18-25, 34).

This module is the public entry point: it re-exports the controllers and their gains from the
modules that hold them, one concept each,

    foilsim.sliding_mode   common gains, regularised powers, the shared base class
    foilsim.tsmc           TSMC: full-order continuous law (default) and first-order sign law
    foilsim.fotsmc         FOTSMC: fixed-gain law (default) and AFONTSMC without compensator
    foilsim.afontsmc       AFONTSMC: fractional surface, adaptive gain, anti-windup (eq 18)

and builds a controller by name (:func:`make_controller`). The text below states the common
structure and the fractional law; each module's docstring states its own law.

All three act on the nominal model (``foilsim.plant.nominal_model``, docs/model.md section 3)

    x2_dot = f(x1, x2) + B(x1) u + d_w,      x1 = [z, theta], x2 = [z_dot, theta_dot],

with e1 = x1 - x_d, e1_dot = x2 - x_d_dot, sig^r(x) = |x|^r sign(x) (elementwise), r = p/q = 3/5,
and output the commanded flaps u = [cmd_fore, cmd_aft] [rad] (positive = more lift), the sliding
variable S = [s_z, s_theta] and a scalar gain (docs/model.md section 7). Units: S_z in m/s^2
(full-order TSMC), m/s (first-order TSMC) or m s^-alpha (fractional surfaces), S_theta in rad/s^2,
rad/s or rad s^-alpha; reaching gains in the units of S per s. Signs: z DOWN, theta BOW UP
(docs/model.md section 2).

Common structure (one call per macro step h, sample n at t_n = t0 + n h). The controller asks
for the mean tracking-error acceleration a_n over [t_n, t_{n+1}] and inverts the nominal model:

    u_n = B^-1 (a_n + x_d_ddot - f - c d_hat)          (c = 0 for TSMC, 1 otherwise)

(this is the sign fix of eq 24: e1_ddot = x1_ddot - x_d_ddot, so u contains +B^-1 x_d_ddot).
Write S = J + Phi with J the velocity part and Phi = chi e1 + beta sigma(e1) (+ lambda d_hat),
sigma ~ sig^r the nonsingular terminal function (below). The target is a reaching law S_dot = R;
with V = R - Phi_dot (the demand), a_n is solved from it:

- first-order TSMC (``TsmcGains.variant = 1``; the full-order default is in ``foilsim.tsmc``):
  J = e1_dot, R = -K1 sig_eps^m(S) - K2 sig^n(S) - K_sw sign(S),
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

Paper: Niu et al. (2025) Sec. 3.2-3.3 and 4.2; docs/model.md section 7 lists the paper's defects.
"""

from __future__ import annotations

from foilsim.afontsmc import (
    UNSATURATED_MODES,
    AdaptiveGains,
    Afontsmc,
    AntiWindupGains,
    FractionalGains,
)
from foilsim.fotsmc import FOTSMC_VARIANTS, Fotsmc, FotsmcGains
from foilsim.lqr import Lqr, LqrGains
from foilsim.plant import NOMINAL, Coefficients
from foilsim.sliding_mode import (
    DEFAULT_COMMON,
    MEMORY_MODES,
    MU_TANH,
    STATE_VERSION,
    ControllerGains,
    ControllerOutput,
    regularised_sig,
)
from foilsim.tsmc import TSMC_VARIANTS, Tsmc, TsmcGains, full_order_constants

__all__ = [
    "AdaptiveGains",
    "Afontsmc",
    "AntiWindupGains",
    "ControllerGains",
    "ControllerOutput",
    "FractionalGains",
    "Fotsmc",
    "FotsmcGains",
    "Lqr",
    "LqrGains",
    "Tsmc",
    "TsmcGains",
    "CONTROLLER_KINDS",
    "FOTSMC_VARIANTS",
    "MEMORY_MODES",
    "MU_TANH",
    "STATE_VERSION",
    "TSMC_VARIANTS",
    "UNSATURATED_MODES",
    "full_order_constants",
    "make_controller",
    "regularised_sig",
]

CONTROLLER_KINDS = ("tsmc", "fotsmc", "afontsmc", "lqr")
"""The controllers by name: the paper's three sliding-mode controllers and the LQR baseline
(``foilsim.lqr``, a linear reference row beside them)."""

_DEFAULT_TSMC = TsmcGains()
_DEFAULT_FRACTIONAL = FractionalGains()
_DEFAULT_ADAPTIVE = AdaptiveGains()
_DEFAULT_ANTIWINDUP = AntiWindupGains()
_DEFAULT_FOTSMC = FotsmcGains()
_DEFAULT_LQR = LqrGains()


def make_controller(
    kind: str,
    step: float = 5e-3,
    memory: str = "bounded",
    common: ControllerGains = DEFAULT_COMMON,
    tsmc: TsmcGains = _DEFAULT_TSMC,
    fractional: FractionalGains = _DEFAULT_FRACTIONAL,
    adaptive: AdaptiveGains = _DEFAULT_ADAPTIVE,
    antiwindup: AntiWindupGains = _DEFAULT_ANTIWINDUP,
    coefficients: Coefficients = NOMINAL,
    fotsmc: FotsmcGains = _DEFAULT_FOTSMC,
    lqr: LqrGains = _DEFAULT_LQR,
):
    """Build a controller by name ('tsmc' | 'fotsmc' | 'afontsmc' | 'lqr'); unused gain groups
    ignored (the LQR baseline reads ``lqr`` only).

    The variants: ``tsmc.variant`` (0 full order, 1 first order), ``fotsmc.variant`` (0 fixed
    gain, 1 AFONTSMC without compensator, which uses ``adaptive``).
    """
    if kind == "tsmc":
        return Tsmc(common, tsmc, step, memory, coefficients)
    if kind == "fotsmc":
        return Fotsmc(common, fractional, step, memory, coefficients, fotsmc, adaptive)
    if kind == "afontsmc":
        return Afontsmc(common, fractional, adaptive, antiwindup, step, memory, coefficients)
    if kind == "lqr":
        return Lqr(lqr, step, memory, coefficients)
    raise ValueError(f"make_controller: kind = {kind!r}: allowed values are {CONTROLLER_KINDS}")
