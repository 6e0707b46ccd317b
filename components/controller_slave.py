"""Shared FMU adapter of the three controllers (TSMC, FOTSMC, AFONTSMC): one port interface.

The three controller FMUs have identical ports, so a system swaps one for another by changing
only the component's source (docs/model.md section 1):

    inputs  z, theta, z_dot, theta_dot, z_ref, z_ref_dot, z_ref_ddot, theta_ref, theta_ref_dot,
            theta_ref_ddot, dhat_z, dhat_theta, excess_fore, excess_aft, limit_excess_fore,
            limit_excess_aft
    outputs cmd_fore, cmd_aft [rad] (unsaturated commands), s_z, s_theta (sliding variables),
            gain_hat (tanh gain: K_hat of AFONTSMC, fixed K of FOTSMC, 0 for TSMC)

A controller ignores the inputs it does not use; AFONTSMC's anti-windup reads
excess_* (the servo's applied - commanded) or limit_excess_* (sat(commanded) - commanded), as its
parameter ``antiwindup_excess`` says. Parameters are generated from the field
declarations of the core gain dataclasses of ``foilsim.controllers`` (default, unit, range,
description and source declared once, there, with :func:`foilsim.declarations.parameter`): a
scalar field keeps its name (or its declared ``name``), a (heave, pitch) pair becomes
``<name>_z`` and ``<name>_theta``, a str field with ``choices`` an Integer index. The ranges
are generous envelopes around the paper's gains (at least 100 times beyond them) that keep
the commands finite; the core's own open bounds (e.g. n > 1) are checked after them. The
common gains have the same names in all three FMUs.
"""

from __future__ import annotations

from fmu_base import SampledSlave, Var, declared_values, declared_variables

from foilsim.controllers import (
    AdaptiveGains,
    AntiWindupGains,
    ControllerGains,
    FotsmcGains,
    FractionalGains,
    LqrGains,
    TsmcGains,
)

INPUTS = (
    ("z", "m"), ("theta", "rad"), ("z_dot", "m/s"), ("theta_dot", "rad/s"),
    ("z_ref", "m"), ("z_ref_dot", "m/s"), ("z_ref_ddot", "m/s2"),
    ("theta_ref", "rad"), ("theta_ref_dot", "rad/s"), ("theta_ref_ddot", "rad/s2"),
    ("dhat_z", "m/s2"), ("dhat_theta", "rad/s2"),
    ("excess_fore", "rad"), ("excess_aft", "rad"),
    ("limit_excess_fore", "rad"), ("limit_excess_aft", "rad"),
)
COMMANDS = (
    ("cmd_fore", "rad", "commanded fore flap angle (before saturation)"),
    ("cmd_aft", "rad", "commanded aft flap angle (before saturation)"),
)
# Sliding variables and gain, with their SI units worked out from the laws (docs/model.md
# section 7): TSMC's full-order s = e_ddot + ... is an acceleration (its first-order variant's
# S = e_dot + ... a velocity); the fractional S = D^(alpha-1) e_dot + ... is a velocity
# integrated to order 1 - alpha, m s^-alpha, and the tanh gain is in units of S per second.
TSMC_OUTPUTS = COMMANDS + (
    ("s_z", "m/s2", "sliding variable, heave channel (m/s with variant = 1, first order)"),
    ("s_theta", "rad/s2", "sliding variable, pitch channel (rad/s with variant = 1)"),
    ("gain_hat", "1", "always 0: TSMC has no tanh gain (its switched gains are per channel)"),
)
FRACTIONAL_OUTPUTS = COMMANDS + (
    ("s_z", "m/s^alpha", "sliding variable, heave channel [m s^-alpha, alpha = fractional order]"),
    ("s_theta", "rad/s^alpha", "sliding variable, pitch channel [rad s^-alpha]"),
    ("gain_hat", "m/s^(1+alpha)", "gain of the tanh reaching term (K_hat for AFONTSMC), units of "
     "S per second: m s^-(1+alpha) on heave, the same number in rad s^-(1+alpha) on pitch"),
)
# The LQR baseline fills the slots of the sliding variables with its integrator state.
LQR_OUTPUTS = COMMANDS + (
    ("s_z", "m.s", "x_I, integral of the heave error z - z_ref (integral action on heave)"),
    ("s_theta", "1", "always 0: the LQR baseline integrates the heave error only"),
    ("gain_hat", "1", "always 0: the LQR baseline has no tanh gain"),
)
OUTPUTS = FRACTIONAL_OUTPUTS  # the port names are the same for every controller
BIG = 1e6  # inputs beyond this are not physical for the craft
_SERVO = ("excess_fore", "excess_aft")  # the excess inputs of each AntiWindupGains.excess
_POSITION = ("limit_excess_fore", "limit_excess_aft")

def gain_variables(cls) -> tuple[Var, ...]:
    """FMU parameters of one gain dataclass, from its field declarations."""
    return declared_variables(cls, f"foilsim.controllers.{cls.__name__}")


def gains_from(slave, cls):
    """Build the gain dataclass from the slave's parameter attributes."""
    return cls(**declared_values(slave, cls))


def controller_variables(groups, outputs=FRACTIONAL_OUTPUTS, memory=True) -> tuple[Var, ...]:
    """Ports + the parameters of every gain group (``groups``: (dataclass, keyword) pairs);
    ``outputs``: :data:`TSMC_OUTPUTS`, :data:`FRACTIONAL_OUTPUTS` or :data:`LQR_OUTPUTS` (same
    names, units differ); ``memory``: with the ``full_memory`` parameter (fractional laws)."""
    ports = tuple(Var(n, "input", 0.0, u, f"input {n}", low=-BIG, high=BIG) for n, u in INPUTS)
    ports += tuple(Var(n, "output", 0.0, u, d) for n, u, d in outputs)
    params = tuple(v for cls, _ in groups for v in gain_variables(cls))
    full = Var("full_memory", "parameter", False,
                 description="true = full-memory GL (reference, O(n) per step); false = bounded",
                 source="docs/model.md section 5")
    return ports + params + ((full,) if memory else ())


class ControllerSlave(SampledSlave):
    """Base of the controller FMUs: set ``CORE`` (class) and ``GROUPS`` ((dataclass, kw) pairs)."""

    CORE = None
    GROUPS: tuple = ()
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.005)

    def configure(self):
        return {kw: gains_from(self, cls) for cls, kw in self.GROUPS}

    def make_core(self, step):
        full = getattr(self, "full_memory", False)  # absent without a fractional memory
        return self.CORE(**self.config, step=step, memory="full" if full else "bounded")

    def sample(self):
        v = self.__dict__
        ef, ea = _POSITION if self.core.excess_source == "position" else _SERVO
        c0, c1, s0, s1, gain = self.CORE.step_values(  # Python floats, checked finite
            self.core,
            (v["z"], v["theta"]), (v["z_dot"], v["theta_dot"]),
            (v["z_ref"], v["theta_ref"]), (v["z_ref_dot"], v["theta_ref_dot"]),
            (v["z_ref_ddot"], v["theta_ref_ddot"]), (v["dhat_z"], v["dhat_theta"]),
            (v[ef], v[ea]),
        )
        self.cmd_fore, self.cmd_aft, self.s_z, self.s_theta, self.gain_hat = c0, c1, s0, s1, gain


COMMON = ((ControllerGains, "common"),)
TSMC_GROUPS = COMMON + ((TsmcGains, "tsmc"),)
FOTSMC_GROUPS = COMMON + (
    (FotsmcGains, "fotsmc"), (FractionalGains, "fractional"), (AdaptiveGains, "adaptive"),
)
LQR_GROUPS = ((LqrGains, "lqr"),)
AFONTSMC_GROUPS = COMMON + (
    (FractionalGains, "fractional"), (AdaptiveGains, "adaptive"), (AntiWindupGains, "antiwindup"),
)
