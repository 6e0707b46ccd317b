"""DisturbanceObserver FMU: fractional nonlinear disturbance observer FNDOB, or DOB (eqs 13-15).

Thin adapter over ``foilsim.observer`` (docs/model.md section 6). Each doStep takes one sample of
the measurement, the reference and the APPLIED flaps (held over the step just ended) and outputs the
estimate of the lumped disturbance d_w = x2_dot - f_bar - B delta (nominal model). The fractional
memories D^(alpha-1) and D^alpha of sig^lambda2(e1) sample at the communication step (fixed by
the first doStep) and are part of the FMU state. The first sample initialises: d_hat = 0.
"""

from fmu_base import SampledSlave, Var, declared_values, declared_variables

from foilsim.observer import DisturbanceObserver as Observer
from foilsim.observer import ObserverParameters

MEASUREMENTS = (("z", "m"), ("theta", "rad"), ("z_dot", "m/s"), ("theta_dot", "rad/s"))
REFERENCES = (
    ("z_ref", "m"), ("z_ref_dot", "m/s"), ("z_ref_ddot", "m/s2"),
    ("theta_ref", "rad"), ("theta_ref_dot", "rad/s"), ("theta_ref_ddot", "rad/s2"),
)
BIG = 1e6  # inputs beyond this are not physical for the craft: rejected as out of range
WHERE = "foilsim.observer.ObserverParameters"
# FMU parameters declared on ObserverParameters (its memory becomes the bool full_memory; its
# coefficients are always the nominal ones, not a parameter)
GAINS = ("g_z", "g_theta", "lambda1", "lambda2", "alpha", "fractional")


class DisturbanceObserver(SampledSlave):
    DESCRIPTION = (
        "Nonlinear disturbance observer with fractional-order terms (FNDOB) or without (DOB), "
        "Niu et al. 2025 eqs 13-15, on the nominal FSHC model."
    )
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.005)
    VARIABLES = (
        *(Var(n, "input", 0.0, u, f"measured {n}", low=-BIG, high=BIG) for n, u in MEASUREMENTS),
        Var("flap_fore", "input", 0.0, "rad", "applied fore flap angle", low=-10.0, high=10.0),
        Var("flap_aft", "input", 0.0, "rad", "applied aft flap angle", low=-10.0, high=10.0),
        *(Var(n, "input", 0.0, u, f"reference {n}", low=-BIG, high=BIG) for n, u in REFERENCES),
        Var("dhat_z", "output", 0.0, "m/s2", "estimated lumped disturbance, heave channel"),
        Var("dhat_theta", "output", 0.0, "rad/s2", "estimated lumped disturbance, pitch channel"),
        *declared_variables(ObserverParameters, WHERE, GAINS),
        Var("full_memory", "parameter", False, description="true = full-memory GL (reference, "
            "O(n) per step); false = bounded memory", source="docs/model.md section 5"),
        *declared_variables(ObserverParameters, WHERE, ("internal_step",)),
    )

    def configure(self):
        return ObserverParameters(
            **declared_values(self, ObserverParameters, (*GAINS, "internal_step")),
            memory="full" if self.full_memory else "bounded",
        )

    def make_core(self, step):
        return Observer(self.config, step)

    def sample(self):
        v = self.__dict__
        self.dhat_z, self.dhat_theta = self.core.step_values(  # Python floats
            (v["z"], v["theta"]), (v["z_dot"], v["theta_dot"]), (v["flap_fore"], v["flap_aft"]),
            (v["z_ref"], v["theta_ref"]), (v["z_ref_dot"], v["theta_ref_dot"]),
            (v["z_ref_ddot"], v["theta_ref_ddot"]),
        )
