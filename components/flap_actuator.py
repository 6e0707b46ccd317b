"""FlapActuator FMU: saturating fore/aft flap servo (paper eq 17; optional rate limit and lag).

Thin adapter over ``foilsim.actuator``. With the defaults (no lag, no rate limit) the servo is
ideal: applied = sat(commanded) at the same instant, so the outputs have direct feedthrough from
the commands (declared in ModelStructure; ``refresh_outputs`` recomputes them when a read follows a
new command). With a lag or a rate limit the outputs are the servo state, advanced in doStep with
the command held over the step. Two excesses for the anti-windup compensator (paper eq 18; the
controller's ``antiwindup_excess`` chooses one): ``excess`` = applied - commanded (servo lag, rate
and position limit) and ``limit_excess`` = sat(commanded) - commanded (position saturation only,
eqs 17-18), both relative to the command the outputs were computed with.
"""

import math
import struct

from fmu_base import FoilSlave, Var, declared_values, declared_variables

from foilsim.actuator import ActuatorParameters, FlapServo

CMDS = ("cmd_fore", "cmd_aft")
LIVE = ("flap_fore", "flap_aft", "excess_fore", "excess_aft", "limit_excess_fore",
        "limit_excess_aft", "saturated_fore", "saturated_aft")


class FlapActuator(FoilSlave):
    DESCRIPTION = "Saturating fore/aft flap servo with optional rate limit and first-order lag."
    DEFAULT_EXPERIMENT = (0.0, 2.0, 0.005)  # the span of examples/flap_commands.csv
    VARIABLES = (
        Var("cmd_fore", "input", 0.0, "rad", "commanded fore flap angle", low=-10.0, high=10.0),
        Var("cmd_aft", "input", 0.0, "rad", "commanded aft flap angle", low=-10.0, high=10.0),
        Var("flap_fore", "output", 0.0, "rad", "applied fore flap angle", depends=CMDS[:1]),
        Var("flap_aft", "output", 0.0, "rad", "applied aft flap angle", depends=CMDS[1:]),
        Var("excess_fore", "output", 0.0, "rad", "applied - commanded, fore (delta_u)",
            depends=CMDS[:1]),
        Var("excess_aft", "output", 0.0, "rad", "applied - commanded, aft (delta_u)",
            depends=CMDS[1:]),
        Var("limit_excess_fore", "output", 0.0, "rad", "sat(commanded) - commanded, fore "
            "(position-saturation excess, eqs 17-18)", depends=CMDS[:1]),
        Var("limit_excess_aft", "output", 0.0, "rad", "sat(commanded) - commanded, aft "
            "(position-saturation excess, eqs 17-18)", depends=CMDS[1:]),
        Var("saturated_fore", "output", False, description="fore flap at a position or rate "
            "limit", depends=CMDS[:1]),
        Var("saturated_aft", "output", False, description="aft flap at a position or rate limit",
            depends=CMDS[1:]),
        *declared_variables(ActuatorParameters, "foilsim.actuator.ActuatorParameters"),
    )

    def build(self):
        self._live_key = self._held = None
        self.core = FlapServo(ActuatorParameters(**declared_values(self, ActuatorParameters)))
        self._publish(self.core.evaluate_values(self._cmd()))

    def _cmd(self):
        return (self.cmd_fore, self.cmd_aft)

    def advance(self, time, n_sub):
        cmd, core = self._cmd(), self.core
        # step_values + saturated: the floats and flags of core.step's ActuatorOutputs
        self.flap_fore, self.flap_aft, self.excess_fore, self.excess_aft = core.step_values(
            cmd, n_sub * self.internal_step_size)
        self.limit_excess_fore, self.limit_excess_aft = core.limit_excess_values(cmd)
        self.saturated_fore, self.saturated_aft = core.saturated
        # ideal servo: step(cmd) gives evaluate(cmd) (foilsim.actuator), so the published
        # outputs are those of the held command (its key is made at the next refresh)
        self._held, self._live_key = cmd, None

    def _publish(self, values):
        """The outputs from the core's ``evaluate_values`` (floats and flags, in LIVE order)."""
        (self.flap_fore, self.flap_aft, self.excess_fore, self.excess_aft, self.limit_excess_fore,
         self.limit_excess_aft, self.saturated_fore, self.saturated_aft) = values

    def refresh_outputs(self):
        # Ideal servo: outputs follow the current command, re-evaluated only when it changed
        # (key: the exact bits, since -0.0 == 0.0). Before initialization, or with a non-finite
        # command (rejected at the next doStep), the last published values stay: a getter
        # must never raise (pythonfmu would turn it into fmi2Fatal).
        if self._core_built and self.core.feedthrough:
            cmd = self._cmd()
            key = struct.pack("<2d", *cmd)
            if self._live_key is None and self._held is not None:
                self._live_key = struct.pack("<2d", *self._held)
            if key != self._live_key and all(map(math.isfinite, cmd)):
                self._publish(self.core.evaluate_values(cmd))
                self._live_key = key

    def core_state(self):
        return self.core.get_state()

    def restore_core_state(self, state):
        self.core.set_state(state)
        self._live_key = self._held = None
