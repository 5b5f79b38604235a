"""TransportDelay: the master's delay block as an FMU (algorithm in fmus/common/blocks.py)."""

from fmus.common import blocks
from fmus.common.fmi import HoverSlave, Var


class TransportDelay(HoverSlave):
    """Transport delay y(t) = u(t - delay), u linear between communication points and u(t < 0) = u(0).

    The sample of u taken at each fmi2DoStep is stored; the output at time t
    interpolates the stored samples and the current input at t - delay.
    """

    VARIABLES = (
        Var("delay", "parameter", 0.047, "s", "Transport delay (>= 0); the paper's largest is 0.047 s"),
        Var("u", "input", 0.0, None, "Signal in (any unit; y has the same)"),
        Var("y", "output", 0.0, None, "Delayed signal u(t - delay)"),
    )
    INTERNAL_STATE = ("_samples",)

    def validate(self):
        self.require(self.delay >= 0.0, f"delay = {self.delay!r} s must be >= 0")

    def initialize(self):
        self._samples = []  # [t_i, u_i] at earlier communication points

    def step(self, t, h):
        blocks.commit_sample(self._samples, t, self.u, self.delay)

    def update_outputs(self):
        self.y = blocks.delayed_value(self._samples, self.time, self.u, self.delay)
