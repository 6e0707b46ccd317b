"""MockFailer: y = u latched at each step; at current_time >= fail_time it logs an error and
returns False from do_step (pythonfmu reports fmi2Discard). With fail_in_init it raises in
exit_initialization_mode instead (pythonfmu logs the exception and reports an error status)."""

from hmock_common import set_dependencies
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class MockFailer(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.fail_time = 1e9
        self.fail_in_init = False
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(
            Real("fail_time", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        )
        self.register_variable(
            Boolean("fail_in_init", causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed)
        )

    def exit_initialization_mode(self):
        if self.fail_in_init:
            raise RuntimeError("MockFailer: deliberate failure in initialization")

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time - 1e-9 * step_size:
            self.log(f"MockFailer: deliberate failure at t={current_time!r}", Fmi2Status.error)
            return False
        self.y = self.u
        return True

    def to_xml(self, model_options=dict()):  # noqa: B006 - pythonfmu's signature
        return set_dependencies(super().to_xml(model_options), self, {"y": []})
