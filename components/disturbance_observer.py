"""DisturbanceObserver FMU: fractional nonlinear disturbance observer FNDOB, or DOB (eqs 13-15).

Thin adapter over ``foilsim.observer`` (docs/model.md section 6). Each doStep takes one sample of
the measurement, the reference and the APPLIED flaps (held over the step just ended) and outputs the
estimate of the lumped disturbance d_w = x2_dot - f_bar - B delta (nominal model). The fractional
memories D^(alpha-1) and D^alpha of sig^lambda2(e1) sample at the communication step (fixed by
the first doStep) and are part of the FMU state. The first sample initialises: d_hat = 0.
"""

from fmu_base import SampledSlave, Var

from foilsim.observer import DisturbanceObserver as Observer
from foilsim.observer import ObserverParameters

MEASUREMENTS = (("z", "m"), ("theta", "rad"), ("z_dot", "m/s"), ("theta_dot", "rad/s"))
REFERENCES = (
    ("z_ref", "m"), ("z_ref_dot", "m/s"), ("z_ref_ddot", "m/s2"),
    ("theta_ref", "rad"), ("theta_ref_dot", "rad/s"), ("theta_ref_ddot", "rad/s2"),
)
BIG = 1e6  # inputs beyond this are not physical for the craft: rejected as out of range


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
        Var("g_z", "parameter", 10.0, "1/s", "observer gain, heave", low=1e-6, high=1e4,
            source="paper Table 2"),
        Var("g_theta", "parameter", 12.0, "1/s", "observer gain, pitch", low=1e-6, high=1e4,
            source="paper Table 2"),
        Var("lambda1", "parameter", 0.1, "1", "weight of the fractional term", low=0.0,
            high=1e3, source="paper Sec. 4.1"),
        Var("lambda2", "parameter", 0.2, "1", "power of sig^lambda2(e1)", low=0.0, high=2.0,
            source="paper Sec. 4.1"),
        Var("alpha", "parameter", 0.5, "1", "fractional order", low=0.01, high=0.99,
            source="paper Sec. 4.1"),
        Var("fractional", "parameter", True, description="true = FNDOB, false = DOB (no "
            "fractional term)", source="paper Sec. 4.1"),
        Var("full_memory", "parameter", False, description="true = full-memory GL (reference, "
            "O(n) per step); false = bounded memory", source="docs/model.md section 5"),
        Var("internal_step", "parameter", 0.0, "s", "sub-step of the L integration; 0 = one "
            "sub-step per sample", low=0.0, high=1.0),
    )

    def configure(self):
        return ObserverParameters(
            g_z=self.g_z, g_theta=self.g_theta, lambda1=self.lambda1, lambda2=self.lambda2,
            alpha=self.alpha, fractional=self.fractional, internal_step=self.internal_step,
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
