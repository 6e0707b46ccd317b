"""MockGain: y = gain * u, computed from the current input (direct feedthrough y <- u)."""

from hmock_common import set_dependencies
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class MockGain(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.gain = 2.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(
            Real("y", causality=Fmi2Causality.output, getter=lambda: self.gain * self.u)
        )
        self.register_variable(
            Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        return set_dependencies(super().to_xml(model_options), self, {"y": ["u"]})
