"""EsController: the natural extremum-seeking loop (equations in fmus/common/physics.py)."""

from math import pi

from ..common import physics
from ..common.fmi import HoverSlave, Var
from ..common.species import HAWKMOTH
from ..common.variables import State

H = HAWKMOTH
OBJECTIVES = physics.ES_OBJECTIVES  # the objective parameter's codes 1, 2, 3 (an Integer every FMI tool reads)
MEASURED = ("z", "w_dot", "J_in")  # the inputs J may come from


class EsController(HoverSlave):
    """Natural hovering extremum seeking: tau = tau_hat + a*Omega*cos(Omega*t), tau_hat' = K*J*a*Omega*cos(Omega*t).

    Optional washout (omega_h), low-pass (omega_l) and demodulation phase, all off by
    default.  In co-simulation the harmonic outputs describe the actuation over the
    coming step with J held at its (optionally extrapolated) value; the states
    integrate exactly over the step with the same J.  In Model Exchange they are the
    instantaneous actuation: tau_bias = tau_hat, tau_sin = 0, tau_cos = a*Omega.
    """

    VARIABLES = (
        Var("a", "parameter", H["a_z2"], "rad/s", "Dither amplitude a (flapping-rate amplitude)"),
        Var("K", "parameter", H["K_z2"], None,
            "Integrator gain K (1/(m2.s) for J=z^2, s3/m2 for J=wdot^2)"),
        Var("f", "parameter", H["f"], "Hz", "Flapping (dither) frequency, Omega = 2*pi*f", "> 0"),
        Var("objective", "parameter", 1, None,
            "Objective J: 1 = z^2 (input z), 2 = w_dot^2 (input w_dot), 3 = external (input J_in)", OBJECTIVES),
        Var("extrapolate", "parameter", True, None,
            "Hold J over a step at its mid-step value extrapolated from the last two samples"),
        Var("tau_hat0", "parameter", 0.0, "rad/s2", "Initial mean actuation estimate"),
        Var("omega_h", "parameter", 0.0, "rad/s",
            "Washout of J: eta' = omega_h*(J - eta), J - eta demodulated (0: off)", ">= 0"),
        Var("omega_l", "parameter", 0.0, "rad/s",
            "Low-pass of the gradient estimate: xi' = omega_l*(demodulated - xi), tau_hat' = K*xi (0: off)", ">= 0"),
        Var("phase", "parameter", 0.0, "rad", "Phase of the demodulation: cos(Omega*t + phase)"),
        Var("z", "input", 0.0, "m", "Measured altitude (objective 1, z^2)", derivatives=1),
        Var("w_dot", "input", 0.0, "m/s2", "Measured vertical acceleration (objective 2, w_dot^2)",
            derivatives=1),
        Var("J_in", "input", 0.0, None, "Externally measured objective (objective 3, external)", derivatives=1),
        Var("tau", "output", 0.0, "rad/s2", "Actuation at the current time (for a zero-order-hold wiring)",
            depends=("tau_hat",), derivatives=1),
        Var("tau_bias", "output", 0.0, "rad/s2", "Actuation over the coming step: constant part",
            depends=MEASURED + ("tau_hat",)),
        Var("tau_sin", "output", 0.0, "rad/s2", "Actuation over the coming step: sin(Omega*t) amplitude",
            depends=MEASURED),
        Var("tau_cos", "output", 0.0, "rad/s2", "Actuation over the coming step: cos(Omega*t) amplitude",
            depends=MEASURED),
        Var("tau_hat", "output", 0.0, "rad/s2", "Mean actuation estimate (integrator state)", derivatives=1),
        Var("J", "output", 0.0, None, "Objective measured at the current time", depends=MEASURED),
        Var("eta", "local", 0.0, None, "Washout state (J's unit; stays 0 with omega_h = 0)"),
        Var("xi", "local", 0.0, "rad/s3", "Low-passed gradient estimate, per unit of K (stays 0 with omega_l = 0)"),
    )
    STATES = (State("tau_hat", "rad/s3", MEASURED + ("eta", "xi")), State("eta", None, MEASURED + ("eta",)),
              State("xi", None, MEASURED + ("eta", "xi")))
    INTERNAL_STATE = ("_omega", "_J_previous", "_h_previous")

    def initialize(self):
        self.tau_hat, self.eta, self.xi = self.tau_hat0, 0.0, 0.0
        self._omega = 2.0 * pi * self.f
        self._J_previous = None
        self._h_previous = None

    def _measured_objective(self):
        J = physics.es_objective(OBJECTIVES[self.objective - 1], self.z, self.w_dot, self.J_in)
        self.require_finite(J=J)
        return J

    def _step_objective(self, J, h):
        """J held over a step of length h: the last sample, or its mid-step extrapolation."""
        if not self.extrapolate or self._J_previous is None:
            return J
        return J + (J - self._J_previous) * 0.5 * h / self._h_previous

    def _plan(self, t, h, J):
        return physics.es_step(t, h, self.tau_hat, self.eta, self.xi, self._step_objective(J, h), self.K,
                               self.a, self._omega, self.omega_h, self.omega_l, self.phase)

    def step(self, t, h):
        J = self._measured_objective()
        (self.tau_hat, self.eta, self.xi), _ = self._plan(t, h, J)
        self._J_previous, self._h_previous = J, h

    def update_outputs(self):
        t = self.time
        self.J = self._measured_objective()
        self.tau = physics.es_actuation(t, self.tau_hat, self.a, self._omega)
        # The coming step is assumed as long as the last one (fixed-step masters).
        _, (self.tau_bias, self.tau_sin, self.tau_cos) = self._plan(t, self._h_previous or 0.0, self.J)

    def state_values(self):
        return self.tau_hat, self.eta, self.xi
