"""HydrofoilPlant FMU: FSHC heave/pitch dynamics in irregular waves (paper eqs 7-12, Sec. 4.1).

Thin adapter over ``foilsim.plant`` and ``foilsim.waves`` (docs/model.md sections 3-4): flaps in,
motion, the true vertical acceleration z_ddot and the true lumped disturbance out. Axes: z DOWN,
theta BOW UP; flaps positive = more lift. The flap inputs are held over each communication step
(zero-order hold); the model is integrated with fixed-step RK4 at ``internal_step`` inside the
step.
"""

import math
from dataclasses import replace

from fmu_base import FoilSlave, Var

from foilsim.plant import NOMINAL, PlantLimits, craft_in_sea
from foilsim.waves import SeaState

DEG = math.pi / 180.0
OUTPUTS = (
    ("z", "m", "heave displacement of the CG, positive down"),
    ("theta", "rad", "pitch angle, positive bow up"),
    ("z_dot", "m/s", "heave rate dz/dt (earth frame)"),
    ("theta_dot", "rad/s", "pitch rate dtheta/dt"),
    ("w", "m/s", "body heave velocity, positive down"),
    ("q", "rad/s", "body pitch rate"),
    ("dist_z", "m/s2", "true lumped disturbance, heave channel: x2_dot - f_bar - B u"),
    ("dist_theta", "rad/s2", "true lumped disturbance, pitch channel"),
    ("wave_elevation", "m", "wave elevation at the CG, positive up"),
    ("z_ddot", "m/s2", "true vertical acceleration d2z/dt2 of the CG, positive down"),
)


class HydrofoilPlant(FoilSlave):
    DESCRIPTION = (
        "Fully submerged hydrofoil craft, longitudinal (heave/pitch) dynamics in a long-crested "
        "ITTC irregular sea with +-perturbation of the coefficients (Niu et al. 2025, eqs 7-12)."
    )
    # Open loop the craft is unstable (+0.825 1/s): 3 s shows the divergence starting in waves
    # while staying inside the physical envelope.
    DEFAULT_EXPERIMENT = (0.0, 3.0, 0.005)
    INTERNAL_STEP = "internal_step"
    VARIABLES = (
        Var("flap_fore", "input", 0.0, "rad", "applied fore (bow) flap angle, + = more lift",
            low=-math.pi / 2, high=math.pi / 2),
        Var("flap_aft", "input", 0.0, "rad", "applied aft flap angle, + = more lift",
            low=-math.pi / 2, high=math.pi / 2),
        *(Var(name, "output", 0.0, unit, text) for name, unit, text in OUTPUTS),
        Var("significant_wave_height", "parameter", 1.5, "m", "Hs of the ITTC spectrum; 0 = calm",
            low=0.0, high=15.0, source="paper Sec. 4.1"),
        Var("encounter_angle", "parameter", 60 * DEG, "rad",
            "wave encounter angle chi: 0 following, 90 deg beam, 180 deg head (Fossen)",
            low=0.0, high=2 * math.pi, source="paper Sec. 4.1"),
        Var("speed", "parameter", NOMINAL.speed, "m/s", "forward speed U", low=0.1, high=60.0,
            source="paper Sec. 4"),
        Var("seed", "parameter", 0, "1", "seed of wave phases/frequencies and perturbation",
            low=0, high=2**31 - 1, source="docs/model.md section 4"),
        Var("n_waves", "parameter", 100, "1", "number of wave components", low=1, high=5000,
            source="docs/model.md section 4"),
        Var("omega_min", "parameter", 0.3, "rad/s", "lowest wave frequency", low=1e-3,
            high=10.0, source="docs/model.md section 4"),
        Var("omega_max", "parameter", 3.0, "rad/s", "highest wave frequency", low=1e-3,
            high=20.0, source="docs/model.md section 4"),
        Var("foil_depth", "parameter", 2.5, "m", "foil submergence at trim; broaching below it",
            low=0.1, high=20.0, source="docs/model.md section 4"),
        Var("perturbation", "parameter", 0.10, "1",
            "relative +- perturbation of every coefficient (0 = nominal plant)", low=0.0,
            high=0.5, source="paper Sec. 4.1"),
        Var("b2", "parameter", NOMINAL.b2, "1/s", "pitch damping from heave velocity (omitted "
            "by the paper)", low=-100.0, high=100.0, source="docs/model.md section 3 (assumption)"),
        Var("b7", "parameter", NOMINAL.b7, "1/s2", "aft flap pitch effectiveness (omitted by "
            "the paper)", low=-100.0, high=100.0, source="docs/model.md section 3 (assumption)"),
        Var("moment_scale", "parameter", 1.0, "1", "SENSITIVITY only: factor on the wave pitch "
            "moment dM (dZ unchanged); 1 = the model", low=0.0, high=100.0,
            source="docs/model.md section 4 (pitch-disturbance sensitivity)"),
        Var("z0", "parameter", 0.0, "m", "initial heave", low=-2.0, high=2.0),
        Var("theta0", "parameter", 0.0, "rad", "initial pitch (initial z_dot = 0)",
            low=-0.3, high=0.3),
        Var("max_pitch", "parameter", 30 * DEG, "rad", "pitch beyond which the run stops",
            low=0.01, high=math.pi / 2),
        Var("internal_step", "parameter", 1e-3, "s", "fixed RK4 step", low=1e-6, high=0.1,
            source="docs/model.md section 8"),
    )

    def build(self):
        sea = SeaState(
            significant_wave_height=self.significant_wave_height,
            encounter_angle=self.encounter_angle, speed=self.speed, n_waves=self.n_waves,
            omega_min=self.omega_min, omega_max=self.omega_max, seed=self.seed,
            foil_depth=self.foil_depth, moment_scale=self.moment_scale,
        )
        self.core = craft_in_sea(
            sea, replace(NOMINAL, speed=self.speed, b2=self.b2, b7=self.b7),
            perturbation=self.perturbation, internal_step=self.internal_step, z0=self.z0,
            theta0=self.theta0, start_time=self._run["t0"],
            limits=PlantLimits(foil_depth=self.foil_depth, max_pitch=self.max_pitch),
        )
        self._publish()

    def advance(self, time, n_sub):
        self.core.advance((self.flap_fore, self.flap_aft), n_sub)
        self._publish()

    def _publish(self):
        (self.z, self.theta, self.z_dot, self.theta_dot, self.w, self.dist_z, self.dist_theta,
         self.wave_elevation, self.z_ddot) = self.core.output_values(
            (self.flap_fore, self.flap_aft))
        self.q = self.theta_dot  # body pitch rate = dtheta/dt (foilsim.plant.PlantModel.outputs)

    def core_state(self):
        return self.core.get_state()

    def restore_core_state(self, state):
        self.core.set_state(state)
