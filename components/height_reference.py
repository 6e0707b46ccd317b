"""HeightReference FMU: desired heave/pitch with analytic derivatives (paper Sec. 4.2 cases 1-2).

Thin adapter over ``foilsim.reference``. mode 0 = regulation (all zero, paper Secs 4.1-4.2),
mode 1 = tanh step z_ref = z_offset + z_amplitude tanh((t - z_step_time)/z_width) (paper cases 1-2:
amplitude 0.1 m, step at 30 s or 50 s, width 0.1 s), and the same form for theta. z is DOWN:
a positive amplitude moves the craft deeper. After doStep the outputs hold the values at the end
of the step, t0 + n h (integer time).
"""

from fmu_base import FoilSlave, Var, declared_values, declared_variables

from foilsim.reference import HeightReference as Reference
from foilsim.reference import ReferenceParameters

OUTPUTS = (
    ("z_ref", "m"), ("z_ref_dot", "m/s"), ("z_ref_ddot", "m/s2"),
    ("theta_ref", "rad"), ("theta_ref_dot", "rad/s"), ("theta_ref_ddot", "rad/s2"),
)


class HeightReference(FoilSlave):
    DESCRIPTION = "Heave/pitch reference: regulation or tanh steps, with analytic derivatives."
    DEFAULT_EXPERIMENT = (0.0, 40.0, 0.005)
    VARIABLES = (
        *(Var(name, "output", 0.0, unit, f"reference {name}") for name, unit in OUTPUTS),
        # start 0 = the closed-loop archives' value: hosts that ignore SSP parameter bindings
        # run the same scenario (docs/model.md section 10)
        *declared_variables(ReferenceParameters, "foilsim.reference.ReferenceParameters"),
    )

    def build(self):
        self.core = Reference(ReferenceParameters(**declared_values(self, ReferenceParameters)))
        self._publish(self._run["t0"])

    def advance(self, time, n_sub):
        self._publish(self.time_after(n_sub))

    def _publish(self, t):
        (self.z_ref, self.theta_ref), (self.z_ref_dot, self.theta_ref_dot), (
            self.z_ref_ddot, self.theta_ref_ddot) = self.core.evaluate_values(t)  # floats

    def core_state(self):
        return self.core.get_state()

    def restore_core_state(self, state):
        self.core.set_state(state)
