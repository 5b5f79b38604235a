"""TransportDelay: the master's delay block as an FMU (algorithm in fmus/common/blocks.py)."""

from ..common import blocks
from ..common.fmi import HoverSlave, Var


class TransportDelay(HoverSlave):
    """Transport delay y(t) = u(t - delay), u linear between communication points and u(t < 0) = u(0).

    The sample of u taken at each fmi2DoStep is stored; the output at time t
    interpolates the stored samples and the current input at t - delay.
    """

    VARIABLES = (
        Var("delay", "parameter", 0.047, "s", "Transport delay (>= 0); the paper's largest is 0.047 s", ">= 0"),
        Var("u", "input", 0.0, None, "Signal in (any unit; y has the same)"),
        Var("y", "output", 0.0, None, "Delayed signal u(t - delay)", depends=("u",)),
    )
    INTERNAL_STATE = ("_samples",)

    def initialize(self):
        self._samples = []  # [t_i, u_i] at earlier communication points

    def step(self, t, h):
        blocks.commit_sample(self._samples, t, self.u, self.delay)
        self.require(len(self._samples) <= blocks.MAX_DELAY_SAMPLES,
                     f"a delay of {self.delay:.9g} s at steps of {h:.9g} s needs more than "
                     f"{blocks.MAX_DELAY_SAMPLES} stored samples")

    def update_outputs(self):
        self.y = blocks.delayed_value(self._samples, self.time, self.u, self.delay)
