"""MockCounter: y = offset + increment * k after k steps; no direct feedthrough.

Also outputs the step count n (Integer), the current_time of the last doStep (last_time, -1
before the first step) and the parameter enabled (Boolean flag). Parameters of every type so
that the harness tests can check typed overrides.
"""

from hmock_common import set_dependencies
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class MockCounter(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.offset = 0.0
        self.increment = 1
        self.enabled = True
        self.label = "counter"
        self.k = 0
        self.y = 0.0
        self.n = 0
        self.last_time = -1.0
        self.flag = True
        out, par = Fmi2Causality.output, Fmi2Causality.parameter
        fixed, discrete = Fmi2Variability.fixed, Fmi2Variability.discrete
        self.register_variable(Real("y", causality=out))
        self.register_variable(Integer("n", causality=out, variability=discrete))
        self.register_variable(Real("last_time", causality=out))
        self.register_variable(Boolean("flag", causality=out, variability=discrete))
        self.register_variable(Real("offset", causality=par, variability=fixed))
        self.register_variable(Integer("increment", causality=par, variability=fixed))
        self.register_variable(Boolean("enabled", causality=par, variability=fixed))
        self.register_variable(String("label", causality=par, variability=fixed))

    def _update(self):
        self.y = self.offset + self.increment * self.k if self.enabled else 0.0
        self.n = self.k
        self.flag = self.enabled

    def exit_initialization_mode(self):
        self._update()

    def do_step(self, current_time, step_size):
        self.k += 1
        self.last_time = current_time
        self._update()
        return True

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        root = super().to_xml(model_options)
        return set_dependencies(root, self, {"y": [], "n": [], "last_time": [], "flag": []})
