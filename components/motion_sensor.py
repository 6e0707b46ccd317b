"""MotionSensor FMU: what the craft's height and motion sensors report of z, theta and their rates.

Thin adapter over ``foilsim.sensor`` (equations, units and signs there; the values of the
``physical`` scenario and their sources in docs/scenarios.md). Inputs: the plant's true z,
theta, z_dot, theta_dot; outputs the measured values ``<name>_meas``, wired to the observer's and
the controller's inputs of the same base names. Per channel: white noise (std), constant bias,
quantization, sample-and-hold at a sampling period (0 = every communication step, else a whole
multiple of it), transport delay in whole samples; one seeded noise generator. Optional fifth
channel (``enable_acc_z``, default off): input ``z_ddot`` (the plant's true vertical
acceleration, m/s2, down positive), output ``acc_z_meas`` with the same stages and its own noise
generator (0 while the channel is off; the four channels above do not change when it is on).

A sampled component like the observer and the controllers (docs/decisions.md, "Motion sensor"):
each doStep takes one sample of the inputs present when it is called and sets the outputs, so in
the Gauss-Seidel order reference -> plant -> sensor -> observer -> controller -> actuator the
observer and the controller see the measurement of the plant state at the end of the same macro
step. No direct feedthrough is declared (the outputs change only in doStep); before the first
doStep the outputs are 0. With the defaults (everything off) the outputs are the inputs, bit for
bit. The noise generator's state is part of the FMU state.
"""

from fmu_base import SampledSlave, Var

from foilsim.sensor import ACC_Z_BIAS, ACC_Z_NOISE, CHANNELS, UNITS, SensorParameters
from foilsim.sensor import MotionSensor as Sensor

SOURCE = "docs/scenarios.md (default: the paper's exact states)"
BIG = 1e6  # inputs beyond this are not physical for the craft: rejected as out of range
# per channel: (largest noise std / quantization step, largest |bias|) in the channel's unit
SPANS = {"z": (10.0, 10.0), "theta": (1.0, 1.0), "z_dot": (10.0, 10.0), "theta_dot": (10.0, 10.0),
         "acc_z": (100.0, 100.0)}
ACC_SOURCE = "docs/scenarios.md, Kongsberg Seatex MRU acceleration accuracy [M1]"


def _channel_variables(c, u, noise=0.0, bias=0.0, source=SOURCE):
    top, bias_top = SPANS[c]
    return [
        Var(f"noise_{c}", "parameter", noise, u, f"std of the white noise on {c}, per sample",
            low=0.0, high=top, source=source),
        Var(f"bias_{c}", "parameter", bias, u, f"constant bias of {c}", low=-bias_top,
            high=bias_top, source=source),
        Var(f"quant_{c}", "parameter", 0.0, u, f"quantization step of {c}; 0 = none",
            low=0.0, high=top, source=SOURCE),
        Var(f"period_{c}", "parameter", 0.0, "s", f"sampling period of {c}; 0 = every "
            "communication step, else a whole multiple of it", low=0.0, high=10.0,
            source=SOURCE),
        Var(f"delay_{c}", "parameter", 0, "1", f"transport delay of {c} in whole samples",
            low=0, high=10_000, source=SOURCE),
    ]


class MotionSensor(SampledSlave):
    DESCRIPTION = (
        "Motion sensor of the FSHC: noise, bias, quantization, sample-and-hold and transport "
        "delay on the measured heave, pitch and their rates (default: exact pass-through)."
    )
    DEFAULT_EXPERIMENT = (0.0, 1.0, 0.005)
    VARIABLES = (
        *(Var(c, "input", 0.0, u, f"true {c} (plant output)", low=-BIG, high=BIG)
          for c, u in zip(CHANNELS, UNITS, strict=True)),
        *(Var(f"{c}_meas", "output", 0.0, u, f"measured {c}")
          for c, u in zip(CHANNELS, UNITS, strict=True)),
        *(v for c, u in zip(CHANNELS, UNITS, strict=True) for v in _channel_variables(c, u)),
        Var("seed", "parameter", 0, "1", "seed of the noise generator (numpy PCG64)", low=0,
            high=2**31 - 1, source=SOURCE),
        Var("z_ddot", "input", 0.0, "m/s2", "true vertical acceleration, positive down (plant "
            "output)", low=-BIG, high=BIG),
        Var("acc_z_meas", "output", 0.0, "m/s2", "measured vertical acceleration (0 while "
            "enable_acc_z is off)"),
        Var("enable_acc_z", "parameter", False, "1", "the vertical-acceleration channel acc_z "
            "is on", source=SOURCE),
        *_channel_variables("acc_z", "m/s2", ACC_Z_NOISE, ACC_Z_BIAS, ACC_SOURCE),
    )

    def configure(self):
        return SensorParameters.from_flat(
            {name: getattr(self, name) for name in SensorParameters().flat()}
        )

    def make_core(self, step):
        return Sensor(self.config, step)

    def sample(self):
        v = self.__dict__  # Python floats in, Python floats out (foilsim.sensor)
        self.z_meas, self.theta_meas, self.z_dot_meas, self.theta_dot_meas = self.core.step(
            (v["z"], v["theta"], v["z_dot"], v["theta_dot"]))
        self.acc_z_meas = self.core.step_acc_z(v["z_ddot"])
