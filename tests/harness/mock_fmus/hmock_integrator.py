"""MockIntegrator: x_{k+1} = x_k + h u_k (forward Euler, input held); no direct feedthrough.

Also latches an Integer input m and a Boolean input b into m_seen, b_seen at each step.
"""

from hmock_common import set_dependencies
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class MockIntegrator(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.m = 0
        self.b = False
        self.x0 = 0.0
        self.x = 0.0
        self.m_seen = 0
        self.b_seen = False
        inp, out = Fmi2Causality.input, Fmi2Causality.output
        discrete = Fmi2Variability.discrete
        self.register_variable(Real("u", causality=inp))
        self.register_variable(Integer("m", causality=inp, variability=discrete))
        self.register_variable(Boolean("b", causality=inp, variability=discrete))
        self.register_variable(Real("x", causality=out))
        self.register_variable(Integer("m_seen", causality=out, variability=discrete))
        self.register_variable(Boolean("b_seen", causality=out, variability=discrete))
        self.register_variable(
            Real("x0", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        self.x = self.x + step_size * self.u
        self.m_seen = self.m
        self.b_seen = self.b
        return True

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        root = super().to_xml(model_options)
        return set_dependencies(root, self, {"x": [], "m_seen": [], "b_seen": []})
