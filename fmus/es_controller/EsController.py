"""EsController: the natural extremum-seeking loop (equations in fmus/common/physics.py)."""

from math import pi

from fmus.common import physics
from fmus.common.fmi import HoverSlave, Var
from fmus.common.species import HAWKMOTH

H = HAWKMOTH
OBJECTIVES = ("z2", "wdot2", "external")


class EsController(HoverSlave):
    """Natural hovering extremum seeking: tau = tau_hat + a*Omega*cos(Omega*t), tau_hat' = K*J*a*Omega*cos(Omega*t).

    The harmonic outputs describe the exact actuation over the coming step with J
    held at its (optionally extrapolated) value; tau_hat integrates the
    demodulation exactly over the step with the same J.
    """

    VARIABLES = (
        Var("a", "parameter", H["a_z2"], "rad/s", "Dither amplitude a (flapping-rate amplitude)"),
        Var("K", "parameter", H["K_z2"], None, "Integrator gain K (1/(m2.s) for J=z^2, s3/m2 for J=wdot^2)"),
        Var("f", "parameter", H["f"], "Hz", "Flapping (dither) frequency, Omega = 2*pi*f"),
        Var("objective", "parameter", "z2", None, "Objective J: 'z2' (input z), 'wdot2' (input w_dot) or 'external' (input J_in)"),
        Var("extrapolate", "parameter", True, None, "Hold J over a step at its mid-step value extrapolated from the last two samples"),
        Var("tau_hat0", "parameter", 0.0, "rad/s2", "Initial mean actuation estimate"),
        Var("z", "input", 0.0, "m", "Measured altitude (objective 'z2')"),
        Var("w_dot", "input", 0.0, "m/s2", "Measured vertical acceleration (objective 'wdot2')"),
        Var("J_in", "input", 0.0, None, "Externally measured objective (objective 'external')"),
        Var("tau", "output", 0.0, "rad/s2", "Actuation at the current time (for a zero-order-hold wiring)"),
        Var("tau_bias", "output", 0.0, "rad/s2", "Exact actuation over the coming step: constant part"),
        Var("tau_sin", "output", 0.0, "rad/s2", "Exact actuation over the coming step: sin(Omega*t) amplitude"),
        Var("tau_cos", "output", 0.0, "rad/s2", "Exact actuation over the coming step: cos(Omega*t) amplitude"),
        Var("tau_hat", "output", 0.0, "rad/s2", "Mean actuation estimate (integrator state)"),
        Var("J", "output", 0.0, None, "Objective measured at the current time"),
    )
    INTERNAL_STATE = ("_omega", "_J_previous", "_h_previous")

    def validate(self):
        self.require(self.f > 0.0, f"f = {self.f!r} Hz must be > 0")
        self.require(self.objective in OBJECTIVES,
                     f"objective = {self.objective!r} must be one of {', '.join(OBJECTIVES)}")

    def initialize(self):
        self.tau_hat = self.tau_hat0
        self._omega = 2.0 * pi * self.f
        self._J_previous = None
        self._h_previous = None

    def _measured_objective(self):
        J = physics.es_objective(self.objective, self.z, self.w_dot, self.J_in)
        self.require_finite(J=J)
        return J

    def _step_objective(self, J, h):
        """J held over a step of length h: the last sample, or its mid-step extrapolation."""
        if not self.extrapolate or self._J_previous is None:
            return J
        return J + (J - self._J_previous) * 0.5 * h / self._h_previous

    def step(self, t, h):
        J = self._measured_objective()
        J_step = self._step_objective(J, h)
        self.tau_hat = physics.es_tau_hat_step(t, h, self.tau_hat, J_step, self.K, self.a, self._omega)
        self._J_previous, self._h_previous = J, h

    def update_outputs(self):
        t = self.time
        self.J = self._measured_objective()
        # The coming step is assumed as long as the last one (fixed-step masters).
        J_step = self._step_objective(self.J, self._h_previous or 0.0)
        self.tau = physics.es_torque(t, self.tau_hat, self.a, self._omega)
        self.tau_bias, self.tau_sin, self.tau_cos = physics.es_harmonics(
            t, self.tau_hat, J_step, self.K, self.a, self._omega)

    def state_values(self):
        return (self.tau_hat,)
