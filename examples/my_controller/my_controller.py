"""A controller of your own for the foilcosim benchmark: a template (stock pythonfmu).

Build it (one command, from the repository root) and compare it with ours:

    .venv/bin/pythonfmu build -f examples/my_controller/my_controller.py -d build/
    .venv/bin/foilcosim compare-controllers --quick --controllers tsmc build/MyController.fmu --out results/mine

The port contract (docs/controllers.md): outputs ``cmd_fore``, ``cmd_aft``, the commanded flap
angles [rad]; inputs any subset of the standard ones (those below, delete the ones you do not
use; the harness connects those you declare and says which it left unconnected). Units are
ours: m, rad, s.

The law here (replace it with yours): state feedback on the heave and pitch errors plus the
cancellation of the observer's disturbance estimate,

    u = G [z - z_ref, theta - theta_ref, z_dot - z_ref_dot, theta_dot - theta_ref_dot]
        - B^-1 [dhat_z, dhat_theta]

with G = -B^-1 (F + [Kp Kd]) the feedback-linearising PD on the nominal linear model (Kp = 25
1/s2, Kd = 10 1/s on both channels, closed-loop poles at -5 1/s) and B the flap input matrix
of the heave and pitch accelerations (``foilsim.plant.linearize``, rows 3-4).
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

STANDARD_INPUTS = (
    "z", "theta", "z_dot", "theta_dot",                          # states [m, rad, m/s, rad/s]
    "z_ref", "z_ref_dot", "z_ref_ddot",                          # heave reference [m, m/s, m/s2]
    "theta_ref", "theta_ref_dot", "theta_ref_ddot",              # pitch reference [rad, ...]
    "dhat_z", "dhat_theta",                                      # disturbances [m/s2, rad/s2]
)
# Not here: excess_fore, excess_aft (servo: applied - commanded [rad]) and limit_excess_fore,
# limit_excess_aft (sat(commanded) - commanded [rad]). The actuator computes them from the
# commands in the same step, and stock pythonfmu declares every output as depending on every
# input, so with them the loop would be algebraic (the harness refuses it). An FMU that
# declares its commands independent of them (ModelStructure dependencies) may read them.
GAINS = ((0.070194, -6.522914, -0.006129, -0.361778),   # G, fore row
         (0.33461, -2.835357, 0.067657, -0.242741))     # G, aft row
B_INV = ((-0.00242879, 0.14614151), (-0.01390966, -0.16957532))


class MyController(Fmi2Slave):
    """Fore and aft flap commands from the states, the reference and the disturbance estimate."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in STANDARD_INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.cmd_fore = self.cmd_aft = 0.0
        for name in ("cmd_fore", "cmd_aft"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self.feedforward = 1.0  # 1: cancel the disturbance estimate, 0: feedback only
        self.register_variable(Real("feedforward", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        e = (self.z - self.z_ref, self.theta - self.theta_ref,
             self.z_dot - self.z_ref_dot, self.theta_dot - self.theta_ref_dot)
        d = (self.dhat_z, self.dhat_theta)
        u = [sum(g * x for g, x in zip(row, e)) - self.feedforward * (b[0] * d[0] + b[1] * d[1])
             for row, b in zip(GAINS, B_INV)]
        self.cmd_fore, self.cmd_aft = u
        return True
