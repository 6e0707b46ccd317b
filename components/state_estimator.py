"""StateEstimator FMU: periodic steady-state Kalman filter of z, theta, z_dot, theta_dot.

Thin adapter over ``foilsim.estimator`` (model, schedule, equations, units and signs there; the
tuning rule in docs/decisions.md, "State estimator"). Inputs: the MotionSensor's outputs
``<name>_meas``, the APPLIED flaps held over the step just ended, optionally a measured vertical
acceleration ``acc_z_meas`` (z_ddot, down positive; used only with ``use_acc_z``). Outputs: the
estimates ``z``, ``theta``, ``z_dot``, ``theta_dot`` (the base names the observer and the
controllers read), the disturbance estimates ``d_z``, ``d_theta``, the accelerometer bias
estimate ``b_acc_z`` (0 without ``use_acc_z``), the last innovation of each channel and the trace
of the steady-state covariance.

A sampled component like the sensor: each doStep is one host tick, synchronous with the sensor's
tick of the same macro step (Gauss-Seidel order sensor -> estimator); no direct feedthrough;
outputs 0 before the first doStep. ``enabled = false``: the outputs are the measured inputs, bit
for bit.
"""

from fmu_base import SampledSlave, Var, declared_values, declared_variables

from foilsim.estimator import CHANNELS, UNITS, EstimatorParameters
from foilsim.estimator import StateEstimator as Estimator

BIG = 1e6  # inputs beyond this are not physical for the craft: rejected as out of range
WHERE = "foilsim.estimator.EstimatorParameters"
STATES = CHANNELS[:4]


class StateEstimator(SampledSlave):
    DESCRIPTION = (
        "Kalman filter of heave, pitch and their rates on the nominal linear FSHC model, with "
        "two random-walk disturbances (and the accelerometer's bias), following the motion "
        "sensor's sampling and latency."
    )
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.005)
    VARIABLES = (
        *(Var(f"{c}_meas", "input", 0.0, u, f"measured {c} (MotionSensor output)", low=-BIG,
              high=BIG) for c, u in zip(STATES, UNITS, strict=False)),
        Var("flap_fore", "input", 0.0, "rad", "applied fore flap angle", low=-10.0, high=10.0),
        Var("flap_aft", "input", 0.0, "rad", "applied aft flap angle", low=-10.0, high=10.0),
        Var("acc_z_meas", "input", 0.0, "m/s2", "measured z_ddot, down positive (used only "
            "with use_acc_z)", low=-BIG, high=BIG),
        *(Var(c, "output", 0.0, u, f"estimated {c}") for c, u in zip(STATES, UNITS,
                                                                      strict=False)),
        Var("d_z", "output", 0.0, "m/s2", "estimated disturbance acceleration, heave"),
        Var("d_theta", "output", 0.0, "rad/s2", "estimated disturbance acceleration, pitch"),
        Var("b_acc_z", "output", 0.0, "m/s2", "estimated bias of acc_z_meas (0 without "
            "use_acc_z)"),
        *(Var(f"innovation_{c}", "output", 0.0, u, f"innovation of the last {c} update")
          for c, u in zip(CHANNELS, UNITS, strict=True)),
        Var("covariance_trace", "output", 0.0, "1", "trace of the steady-state posterior "
            "covariance (mixed units of the state)"),
        *declared_variables(EstimatorParameters, WHERE),
    )

    def configure(self):
        return EstimatorParameters(**declared_values(self, EstimatorParameters))

    def make_core(self, step):
        return Estimator(self.config, step)

    def sample(self):
        v = self.__dict__  # Python floats in, Python floats out (foilsim.estimator)
        core = self.core
        self.z, self.theta, self.z_dot, self.theta_dot, d_z, d_theta = core.step(
            (v["z_meas"], v["theta_meas"], v["z_dot_meas"], v["theta_dot_meas"]),
            (v["flap_fore"], v["flap_aft"]), v["acc_z_meas"])
        if not core.params.enabled:  # pass-through: d, innovations, bias and trace stay 0
            return
        self.d_z, self.d_theta = d_z, d_theta
        (self.innovation_z, self.innovation_theta, self.innovation_z_dot,
         self.innovation_theta_dot, self.innovation_acc_z) = core.innovations
        self.b_acc_z = core.acc_bias
        self.covariance_trace = core.covariance_trace
