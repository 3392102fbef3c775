"""A first-order lag for testing the importer with an FMU we did not compile.

    dy/dt = (K*u - y) / tau

integrated *exactly* over each communication step, so the importer's tests
can compare with the closed form y(t+h) = K*u + (y(t) - K*u) * exp(-h/tau).
It also counts steps (Integer), can be paused (Boolean), carries a label
(String), logs one message per step, and ends the run with a Discard once
`steps` reaches `max_steps`, as an FMU reaching a terminal event would.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu import Boolean, Integer, Real, String


class FirstOrder(Fmi2Slave):
    author = "wheelbot fmi-import tests"
    description = "First-order lag dy/dt = (K*u - y)/tau, exact per step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.tau = 0.5
        self.K = 2.0
        self.u = 1.0
        self.y = 0.0
        self.steps = 0
        self.max_steps = 1000
        self.enabled = True
        self.label = "first-order"
        self.register_variable(Real("tau", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed,
                                    description="time constant [s]"))
        self.register_variable(Real("K", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable,
                                    description="gain"))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Boolean("enabled", causality=Fmi2Causality.input))
        self.register_variable(Integer("max_steps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(String("label", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if self.steps >= self.max_steps:
            self.log(f"max_steps reached at t={current_time}")
            return False
        if self.enabled:
            target = self.K * self.u
            self.y = target + (self.y - target) * math.exp(-step_size / self.tau)
        self.steps += 1
        self.log(f"{self.label}: step {self.steps} to t={current_time + step_size:.3f}")
        return True
