"""TSMC, the paper's integer-order baseline: full-order continuous law (default) or first-order.

The paper (Niu et al. 2025, Sec. 4.2) compares its controller with a "full-order fast terminal
SMC (TSMC)" and gives no formula. Full-order terminal sliding mode is the design of Feng, Yu and
Han, "On nonsingular terminal sliding-mode control of nonlinear systems", Automatica 49(6) (2013)
1715-1722, and Feng, Han and Yu, "Chattering free full-order sliding-mode control", Automatica 50
(2014) 1310-1314 (docs/model.md section 12): the surface contains the highest derivative of the
error, and the discontinuous term is integrated, so the control itself is continuous. Two
variants, selected by ``TsmcGains.variant``:

variant 0, full order, continuous control (default), per channel i = z, theta:

    s    = e1_ddot + c2 sigma_a2(e1_dot) + c1 sigma_a1(e1)                       [m/s^2, rad/s^2]
    u    = B^-1 (-f + x_d_ddot - c2 sigma_a2(e1_dot) - c1 sigma_a1(e1) + v)
    v_dot = -K_v sign(s),   K_v = switching_margin * rate_bound   (rate_bound >= |d_w_dot|)

With the model exact up to d_w, e1_ddot = -c2 sigma_a2(e1_dot) - c1 sigma_a1(e1) + v + d_w, so
s = v + d_w and s_dot = -K_v sign(s) + d_w_dot: s reaches 0 in finite time when K_v exceeds
|d_w_dot| (Feng et al. 2014 write v_dot = -(k_d + k_T + eta) sign(s) with a low-pass u_n_dot + T
u_n = v; here T = 0, so k_T = 0, k_d = the bound of |d_w_dot| and eta = K_v - max |d_w_dot| > 0).
On s = 0 the error obeys e1_ddot + c2 sig^a2(e1_dot) + c1 sig^a1(e1) = 0, finite-time stable
for a1 = a2 / (2 - a2), 0 < a2 < 1, c1, c2 > 0 (Feng et al. 2014's exponent condition for n = 2):
V = c1 |e1|^(1+a1)/(1+a1) + e1_dot^2/2 has V_dot = -c2 |e1_dot|^(1+a2) <= 0 (asymptotic by
LaSalle), and with that a1 the system is homogeneous of negative degree, hence finite-time stable
(Bhat and Bernstein, Math. Control Signals Systems 17 (2005)); inside the regularisation zones
it is linear with the poles below. v is the integral of a sign: u is continuous, its per-step
change is bounded by h K_v |B^-1|.

Sampled at h the sign law ends in a period-2 cycle of v (s_{n+1} ~ s_n - h K_v sign(s_n)): |s|
stays below h K_v and its mean anywhere in (-h K_v/2, h K_v/2), so the error can rest at an offset
up to h K_v / (2 lambda_s lambda_r) (0.65 mm in heave, 0.0022 deg in pitch at 5 ms; measured in
calm water 0.75 mm and 0.0023 deg) and the flaps move by h K_v |B^-1| every step (about 12 deg/s
RMS in calm water against more than 1000 deg/s for the first-order sign law).

Where e1_ddot comes from (the ports give e1 and e1_dot only). The model form f + B u_prev -
x_d_ddot has no d_w in it: s would be v plus a model error, blind to the disturbance the law
exists to reject. So s uses the MEASURED acceleration, the backward difference of the sampled
velocity error: e1_ddot_n ~ (e1_dot_n - e1_dot_{n-1}) / h, the mean error acceleration over the
step just ended (delay h/2, no algebraic loop: it uses past and present samples only). At the
first call there is no previous sample: e1_ddot_0 = 0 and v is not updated (v_0 = 0).

Gains: a2 = p/q (the common terminal exponent, 3/5), a1 = a2/(2 - a2) = 3/7; sigma_r is sig^r
regularised inside a zone (:func:`foilsim.sliding_mode.regularised_sig`, as every power of the
three controllers), zone e_c = ``terminal_eps_pair`` (per channel) for e1 and
e_c,dot = min(lambda_s, lambda_r) e_c for e1_dot (the position zone seen along the slow linear
mode). c1, c2 are NOT free: inside the zones the full-order loop has the same linear poles as
the first-order design with the same common gains, -lambda_s and -lambda_r, with

    lambda_s = chi + beta sigma'_{p/q}(0) = chi + 1.2 beta e_c^(p/q - 1)   (sliding line S = 0)
    lambda_r = K1 sigma'_m(0) = 1.25 K1 eps^(m - 1)                         (linear reaching)

(per channel, with that channel's e_c and eps, ``ControllerGains.zone_rule``)
    c2 sigma'_a2(0) = lambda_s + lambda_r,   c1 sigma'_a1(0) = lambda_s lambda_r,

sigma'_r(0) = (3 - r)/2 e_zone^(r - 1). Defaults: lambda_s = 11.51 1/s, lambda_r = 8.385 1/s,
c1 = 1.449 m^(4/7)/s^2 (rad^(4/7)/s^2 in pitch), c2 = 2.449 m^(2/5) s^(-7/5) (rad^(2/5) s^(-7/5)),
zone_edot = 8.385e-3 m/s (rad/s). K_v: rate_bound =
(25 m/s^3, 1.5 rad/s^3), above the largest |dZ_dot|, |dM_dot| of the wave forcing over 100 s at Hs
1.5 m, 30-150 deg, seed 0 (23.4 m/s^3, 1.34 rad/s^3), the rule that set W (docs/decisions.md).

variant 1, first order, sign reaching law (the earlier reading of "TSMC"):

    S = e1_dot + chi e1 + beta sigma(e1)                                         [m/s, rad/s]
    u = B^-1 (-f + x_d_ddot - chi e1_dot - beta sigma'(e1) e1_dot - K1 sig_eps^m(S)
              - K2 sig^n(S) - K_sw sign(S)),   K_sw = switching_margin * W.

Neither variant uses the disturbance estimate or the anti-windup signal (paper Sec. 4.2: TSMC
has no disturbance compensation and no saturation compensation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foilsim.declarations import parameter
from foilsim.pairs import sign
from foilsim.plant import NOMINAL, Coefficients
from foilsim.sliding_mode import (
    DEFAULT_COMMON,
    MEMORY_MODES,
    ControllerGains,
    _pair,
    _real,
    _RegularisedSig,
    _SlidingModeBase,
)

__all__ = ["TSMC_VARIANTS", "Tsmc", "TsmcGains", "full_order_constants"]

TSMC_VARIANTS = ("full_order", "first_order")
"""Index = ``TsmcGains.variant``: 0 full-order continuous (default), 1 first-order sign law."""


@dataclass(frozen=True)
class TsmcGains:
    """TSMC-specific gains (paper Sec. 4.2 baseline; docs/model.md section 7).

    Attributes
    ----------
    variant : int
        0 = full-order surface with continuous control (Feng, Han, Yu 2014; default), 1 =
        first-order surface with a sign reaching law. Allowed {0, 1}.
    switching_margin : float
        Multiplies the bound of the switched term: K_v = margin * rate_bound (variant 0), K_sw =
        margin * W (variant 1, W = ``ControllerGains.disturbance_bound``). Default 1.0: both
        bounds already lie above the measured peaks. Allowed [1, inf).
    rate_bound : (float, float)
        Bound of the disturbance rate |d_w_dot| [m/s^3, rad/s^3] (Feng's k_d; the paper's W_bar of
        Assumption 2), variant 0. Default (25, 1.5): above the peaks of dZ_dot, dM_dot at Hs =
        1.5 m, 30-150 deg (23.4 m/s^3, 1.34 rad/s^3 over 100 s), docs/decisions.md. Allowed
        (0, inf).
    """

    variant: int = parameter(0, "1", (0, 1), "0 = full-order surface with continuous control "
                             "(Feng, Han, Yu 2014), 1 = first-order surface with a sign "
                             "reaching law", "docs/model.md section 7")
    switching_margin: float = parameter(1.0, "1", (1.0, 100.0), "multiplies the bound of the "
                                        "switched term: K_v = margin rate_bound (variant 0), "
                                        "K_sw = margin W (variant 1)", "docs/decisions.md")
    rate_bound: tuple = parameter((25.0, 1.5), ("m/s3", "rad/s3"), (1e-6, 1e4),
                                  "bound of the disturbance rate |d_w_dot| (variant 0; Feng's "
                                  "k_d, the paper's W_bar of Assumption 2)", "docs/decisions.md")

    def __post_init__(self):
        v = self.variant
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v not in (0, 1):
            raise ValueError(
                f"TsmcGains.variant = {v!r}: allowed values are 0 (full order, continuous) and "
                "1 (first order, sign law)"
            )
        _real("TsmcGains", "switching_margin", self.switching_margin, lo=1.0)
        _pair("TsmcGains", "rate_bound", self.rate_bound, unit="m/s^3 or rad/s^3")


def _zone_slope(r: float, zone: float) -> float:
    """sigma_r'(0) = (3 - r)/2 zone^(r - 1), the slope of the regularised sig^r at 0."""
    return 0.5 * (3.0 - r) * zone ** (r - 1.0)


def full_order_constants(common: ControllerGains = DEFAULT_COMMON) -> dict:
    """Gains of the full-order surface derived from the common gains (module docstring).

    Returns
    -------
    dict
        a1, a2 (exponents), lambda_s, lambda_r ((z, theta) pairs, 1/s: the matched linear poles),
        zone_e ((z, theta) e_c [m, rad], ``ControllerGains.terminal_eps_pair``), zone_edot
        ((z, theta) [m/s, rad/s]), c1, c2 ((z, theta)).
    """
    a2 = common.ratio
    a1 = a2 / (2.0 - a2)
    e_c = common.terminal_eps_pair  # per channel (ControllerGains.zone_rule)
    lam_s = tuple(chi + common.beta * _zone_slope(common.ratio, ec)
                  for chi, ec in zip(common.chi, e_c, strict=True))
    lam_r = tuple(k1 * _zone_slope(common.m, ep)
                  for k1, ep in zip(common.k1, common.eps_pair, strict=True))
    zone_edot = tuple(min(ls, lr) * ec for ls, lr, ec in zip(lam_s, lam_r, e_c, strict=True))
    c1 = tuple(ls * lr / _zone_slope(a1, ec) for ls, lr, ec in zip(lam_s, lam_r, e_c, strict=True))
    c2 = tuple((ls + lr) / _zone_slope(a2, zd)
               for ls, lr, zd in zip(lam_s, lam_r, zone_edot, strict=True))
    return {"a1": a1, "a2": a2, "lambda_s": lam_s, "lambda_r": lam_r, "zone_e": e_c,
            "zone_edot": zone_edot, "c1": c1, "c2": c2}


class Tsmc(_SlidingModeBase):
    """Integer-order fast terminal SMC (paper Sec. 4.2 "TSMC"), two variants (module docstring).

    variant 0 (default): s = e1_ddot + c2 sigma_a2(e1_dot) + c1 sigma_a1(e1), e1_ddot the
    backward difference of the sampled e1_dot; v_n = v_{n-1} - h K_v sign(s_n);
    u = B^-1 (-f + x_d_ddot - c2 sigma_a2(e1_dot) - c1 sigma_a1(e1) + v).

    variant 1: S = e1_dot + chi e1 + beta sigma(e1);
    u = B^-1 (-f + x_d_ddot - chi e1_dot - beta sigma'(e1) e1_dot - K1 sig_eps^m(S)
              - K2 sig^n(S) - K_sw sign(S)),   K_sw = margin * W.

    No disturbance compensation in either.

    Parameters
    ----------
    common : ControllerGains
        Common gains.
    tsmc : TsmcGains
        Variant, switching margin, disturbance-rate bound.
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
        common: ControllerGains = DEFAULT_COMMON,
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
        self.variant = int(tsmc.variant)
        self._k_sw = tsmc.switching_margin * self._w
        self._k_sw_f = tuple(self._k_sw.tolist())
        self._k_v_f = tuple(float(tsmc.switching_margin * b) for b in tsmc.rate_bound)
        fo = self.constants = full_order_constants(common)
        self._c1_f, self._c2_f = fo["c1"], fo["c2"]
        self._sig_a1 = tuple(_RegularisedSig(fo["a1"], ze) for ze in fo["zone_e"])
        self._sig_a2 = tuple(_RegularisedSig(fo["a2"], zd) for zd in fo["zone_edot"])
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first call (v = 0, no previous velocity sample)."""
        self._base_reset()
        self._v = (0.0, 0.0)
        self._ed_prev = (0.0, 0.0)

    @property
    def v(self) -> np.ndarray:
        """Integrated switching term v [m/s^2, rad/s^2] (variant 0; zeros for variant 1)."""
        return np.array(self._v)

    def get_state(self) -> dict:
        """Complete evolving state (JSON-serialisable, bit-exact)."""
        st = self._base_state()
        st["variant"] = self.variant
        st["v"] = [float(x) for x in self._v]
        st["ed_prev"] = [float(x) for x in self._ed_prev]
        return st

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        self._check_state(state)
        if state.get("variant") != self.variant:
            raise ValueError(
                f"Tsmc.set_state: state of variant {state.get('variant')!r}, controller is "
                f"variant {self.variant}"
            )
        v = self._arr(state, "v", "Tsmc")
        ed_prev = self._arr(state, "ed_prev", "Tsmc")
        self._base_set(state)
        self._v = tuple(v.tolist())
        self._ed_prev = tuple(ed_prev.tolist())

    def step_values(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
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
        (cmd_fore, cmd_aft, s_z, s_theta, gain) : floats
            [rad], s: m/s^2, rad/s^2 (variant 0) or m/s, rad/s (variant 1); gain 0
            (:meth:`step` returns them as a ControllerOutput).
        """
        x1, x2, xd, xd_dot, xd_ddot, d_hat, _ = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        if self.variant == 0:
            out = self._step_full_order(x1, x2, xd, xd_dot, xd_ddot, d_hat)
        else:
            out = self._step_first_order(x1, x2, xd, xd_dot, xd_ddot, d_hat)
        self._n += 1
        return out

    def _step_full_order(self, x1, x2, xd, xd_dot, xd_ddot, d_hat):
        h = self.h
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        first = self._n == 0
        if first:
            edd0 = edd1 = 0.0
        else:
            edd0 = (ed0 - self._ed_prev[0]) / h
            edd1 = (ed1 - self._ed_prev[1]) / h
        p0, p1, q0, q1 = self._surface_sigs(e0, e1, ed0, ed1)
        (c10, c11), (c20, c21) = self._c1_f, self._c2_f
        g0, g1 = c20 * q0 + c10 * p0, c21 * q1 + c11 * p1  # the surface's state terms
        s0, s1 = edd0 + g0, edd1 + g1
        v0, v1 = self._v
        if not first:
            kv0, kv1 = self._k_v_f
            v0, v1 = v0 - h * kv0 * sign(s0), v1 - h * kv1 * sign(s1)
        self._target = (s0 - v0, s1 - v1)  # the error acceleration not explained
        cmd = self._command(x1, x2, v0 - g0, v1 - g1, xd_ddot, d_hat)
        out = self._finish(cmd, (s0, s1), 0.0)
        self._v = (v0, v1)
        self._ed_prev = (ed0, ed1)
        return out

    def _surface_sigs(self, e0, e1, ed0, ed1):
        """sigma_a1(e1) and sigma_a2(e1_dot) per channel: (p0, p1, q0, q1)."""
        (sa10, sa11), (sa20, sa21) = self._sig_a1, self._sig_a2
        return sa10.value(e0), sa11.value(e1), sa20.value(ed0), sa21.value(ed1)

    def _step_first_order(self, x1, x2, xd, xd_dot, xd_ddot, d_hat):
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
        self._target = (r0, r1)
        cmd = self._command(x1, x2, r0 - chi0 * ed0 - tr0, r1 - chi1 * ed1 - tr1, xd_ddot, d_hat)
        return self._finish(cmd, (s0, s1), 0.0)

