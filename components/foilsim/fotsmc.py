"""FOTSMC, the paper's fractional comparison controller, stated precisely: two variants.

The paper (Niu et al. 2025, Sec. 4.2) names its second controller "FOTSMC without saturation
compensation" and credits AFONTSMC's lead over it to "its proficient saturation compensation
mechanism"; it gives no formula. Two readings (docs/model.md section 12), selected by
``FotsmcGains.variant``:

variant 0, fixed-gain fractional TSMC (default, the reading used so far):

    S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1)        [m s^-alpha, rad s^-alpha]
    V = -K1 sig_eps^m(S) - K2 sig^n(S) - K tanh(S/eps) - chi e1_dot - beta sigma'(e1) e1_dot
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V]),     K = ``FractionalGains.k_tanh`` fixed;

  no lambda d_hat in S, no S^+ term, no adaptation, no anti-windup.

variant 1, "AFONTSMC without saturation compensation": the AFONTSMC law of
``foilsim.afontsmc`` with the anti-windup compensator removed (phi = 0, eq 18 off) and everything
else identical: lambda d_hat in S (eq 19), the -(S) and S^+ K_hat Gamma terms of eq 24, the
adaptive gain K_hat, the same ``AdaptiveGains``. With this variant the FOTSMC / AFONTSMC
difference is the compensator alone, the paper's explanation of its own result.

Both feed the disturbance estimate forward (the - d_hat of u; ``ControllerGains.feedforward =
False`` removes it). ``gain_hat`` is the fixed K (variant 0) or K_hat
(variant 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from foilsim.afontsmc import (
    AdaptiveGains,
    Afontsmc,
    AntiWindupGains,
    FractionalGains,
    _FractionalBase,
)
from foilsim.declarations import parameter
from foilsim.plant import NOMINAL, Coefficients
from foilsim.sliding_mode import DEFAULT_COMMON, ControllerGains

__all__ = ["FOTSMC_VARIANTS", "Fotsmc", "FotsmcGains"]

FOTSMC_VARIANTS = ("fixed_gain", "afontsmc_without_compensator")
"""Index = ``FotsmcGains.variant``: 0 fixed-gain FOTSMC (default), 1 AFONTSMC minus eq 18."""

_DEFAULT_FRACTIONAL = FractionalGains()
_DEFAULT_ADAPTIVE = AdaptiveGains()
_NO_COMPENSATOR = AntiWindupGains(enabled=False)


@dataclass(frozen=True)
class FotsmcGains:
    """Which FOTSMC (paper Sec. 4.2 "FOTSMC without saturation compensation").

    Attributes
    ----------
    variant : int
        0 = fixed-gain fractional TSMC (default), 1 = AFONTSMC without its anti-windup
        compensator (everything else identical). Allowed {0, 1}.
    """

    variant: int = parameter(0, "1", (0, 1), "0 = fixed-gain fractional TSMC, 1 = AFONTSMC "
                             "without its anti-windup compensator (everything else identical)",
                             "paper Sec. 4.2; docs/decisions.md")

    def __post_init__(self):
        v = self.variant
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v not in (0, 1):
            raise ValueError(
                f"FotsmcGains.variant = {v!r}: allowed values are 0 (fixed-gain FOTSMC) and 1 "
                "(AFONTSMC without saturation compensation)"
            )


_DEFAULT_FOTSMC = FotsmcGains()


class Fotsmc(_FractionalBase):
    """Fractional-order TSMC without saturation compensation (paper Sec. 4.2), two variants.

    variant 0: S = D^(alpha-1) e1_dot + chi e1 + beta sigma(e1);
    V = -K1 sig_eps^m(S) - K2 sig^n(S) - K tanh(S/eps) - chi e1_dot - beta sigma'(e1) e1_dot;
    u = B^-1 (-f - d_hat + x_d_ddot + D^(1-alpha)[V]).

    variant 1: :class:`foilsim.afontsmc.Afontsmc` with ``AntiWindupGains(enabled=False)``
    (module docstring); the state is the inner controller's.

    Parameters
    ----------
    common : ControllerGains
    fractional : FractionalGains
        alpha and the fixed tanh gain K = k_tanh (variant 1: K_min and the initial K_hat).
    step : float
        Macro step h [s]; the fractional operators sample at it.
    memory : str
        'bounded' (default) or 'full' memory of the GL operators.
    coefficients : Coefficients
        Nominal model.
    fotsmc : FotsmcGains
        The variant. Default 0.
    adaptive : AdaptiveGains
        Surface and adaptive-law gains of variant 1 (ignored by variant 0).
    """

    kind = "fotsmc"

    def __init__(
        self,
        common: ControllerGains = DEFAULT_COMMON,
        fractional: FractionalGains = _DEFAULT_FRACTIONAL,
        step: float = 5e-3,
        memory: str = "bounded",
        coefficients: Coefficients = NOMINAL,
        fotsmc: FotsmcGains = _DEFAULT_FOTSMC,
        adaptive: AdaptiveGains = _DEFAULT_ADAPTIVE,
    ):
        super().__init__(common, fractional, step, memory, coefficients)
        if not isinstance(fotsmc, FotsmcGains):
            raise ValueError(f"Fotsmc: fotsmc must be FotsmcGains, got {fotsmc!r}")
        self.fotsmc = fotsmc
        self.variant = int(fotsmc.variant)
        self.adaptive = adaptive
        self._inner = None
        if self.variant == 1:
            self._inner = Afontsmc(common, fractional, adaptive, _NO_COMPENSATOR, step, memory,
                                   coefficients)
        self.reset()

    def reset(self) -> None:
        """Back to the state before the first call (fractional memories cleared)."""
        self._base_reset()
        self._ops_reset()
        if self._inner is not None:
            self._inner.reset()

    @property
    def k_hat(self) -> float:
        """The tanh gain: fixed K (variant 0) or the adaptive K_hat (variant 1)."""
        if self._inner is not None:
            return self._inner.k_hat
        return float(self.fractional.k_tanh)

    def get_state(self) -> dict:
        """Complete evolving state, fractional memories included (JSON, bit-exact)."""
        st = self._base_state()
        st["variant"] = self.variant
        if self._inner is not None:
            st["afontsmc"] = self._inner.get_state()
        else:
            st.update(self._ops_state())
        return st

    def set_state(self, state: dict) -> None:
        """Restore a state from :meth:`get_state` bit-exactly."""
        self._check_state(state)
        if state.get("variant") != self.variant:
            raise ValueError(
                f"Fotsmc.set_state: state of variant {state.get('variant')!r}, controller is "
                f"variant {self.variant}"
            )
        if self._inner is not None:
            self._inner.set_state(state["afontsmc"])
        else:
            self._ops_set(state)
        self._base_set(state)

    def step_values(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Command at the current communication point: (cmd_fore, cmd_aft, s_z, s_theta, gain).

        Parameters as :meth:`foilsim.tsmc.Tsmc.step`; d_hat [m/s^2, rad/s^2] is fed forward
        (and enters S in variant 1); excess is ignored by variant 0 and has no effect in
        variant 1 (its compensator is off).
        """
        if self._inner is not None:
            out = self._inner.step_values(x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)
            self._target = self._inner._target
            self._n += 1
            return out
        return self._step_plain(x1, x2, xd, xd_dot, xd_ddot, d_hat, excess)

    def _step_plain(self, x1, x2, xd, xd_dot, xd_ddot, d_hat=(0.0, 0.0), excess=(0.0, 0.0)):
        """Variant 0 (the fixed-gain law of the class docstring); excess is ignored."""
        x1, x2, xd, xd_dot, xd_ddot, d_hat, _ = self._inputs(
            x1, x2, xd, xd_dot, xd_ddot, d_hat, excess
        )
        # per channel on Python floats, the same operations as the vector form
        # S = D^(alpha-1) e1_dot + chi e1 + term, R = power - K tanh(S/eps), V = R - ...
        eps0, eps1 = self.common.eps_pair  # boundary layer per channel (zone_rule)
        chi0, chi1 = self._chi_f
        e0, e1 = x1[0] - xd[0], x1[1] - xd[1]
        ed0, ed1 = x2[0] - xd_dot[0], x2[1] - xd_dot[1]
        t0, t1, tr0, tr1 = self._terminal(e0, e1, ed0, ed1)
        j0, j1 = self._surface_op.step2(ed0, ed1)
        s0, s1 = j0 + chi0 * e0 + t0, j1 + chi1 * e1 + t1
        k = self.fractional.k_tanh
        p0, p1 = self._reaching_power(s0, s1)
        th0, th1 = self._tanh(s0 / eps0, s1 / eps1)
        r0, r1 = p0 - k * th0, p1 - k * th1
        self._target = (r0, r1)
        a0, a1 = self._demand_op.step2(r0 - chi0 * ed0 - tr0, r1 - chi1 * ed1 - tr1)
        cmd = self._command(x1, x2, a0, a1, xd_ddot, d_hat)
        out = self._finish(cmd, (s0, s1), k)
        self._n += 1
        return out

