"""FlappingPlant: the 2-DOF hovering insect (equations in fmus/common/physics.py)."""

from math import pi

from ..common import physics
from ..common.fmi import HoverSlave, Var
from ..common.species import HAWKMOTH
from ..common.variables import State

H = HAWKMOTH
RATES = ("w", "phi_dot")  # the states w_dot depends on (Model Exchange)
ACTUATION = ("tau", "tau_bias", "tau_sin", "tau_cos")


class FlappingPlant(HoverSlave):
    """Vertical hover of a flapping insect or hummingbird (2-DOF, z positive downward).

    Actuation: tau + tau_bias + tau_sin*sin(2*pi*f*t) + tau_cos*cos(2*pi*f*t), over each
    co-simulation step integrated continuously by RK4 on substeps of at most max_substep;
    in Model Exchange the same sum of the inputs' instantaneous values.
    """

    VARIABLES = (
        Var("kd1", "parameter", H["kd1"], "1/rad",
            "Body drag coefficient kd1 in w' = g - kd1*abs(phi_dot)*w - kL*phi_dot^2", ">= 0"),
        Var("kL", "parameter", H["kL"], "m/rad2", "Lift coefficient kL (lift per unit mass kL*phi_dot^2)", "> 0"),
        Var("kd2", "parameter", H["kd2"], "1/rad",
            "Wing drag coefficient kd2 in phi_dot' = -kd3*w*phi_dot - kd2*abs(phi_dot)*phi_dot + tau", ">= 0"),
        Var("kd3", "parameter", H["kd3"], "1/m", "Body-wing coupling coefficient kd3", ">= 0"),
        Var("f", "parameter", H["f"], "Hz", "Flapping frequency of the harmonic inputs tau_sin, tau_cos", "> 0"),
        Var("g", "parameter", physics.G, "m/s2", "Gravitational acceleration (lift_to_weight divides by it)", "> 0"),
        Var("z0", "parameter", 0.0, "m", "Initial altitude z (positive downward)"),
        Var("phi0", "parameter", 0.0, "rad", "Initial flapping angle"),
        Var("w0", "parameter", 0.2, "m/s", "Initial vertical velocity (the paper's disturbance)"),
        Var("phi_dot0", "parameter", 0.0, "rad/s", "Initial flapping rate"),
        Var("smooth_n", "parameter", 0.0, None,
            "0: exact abs(phi_dot); n > 0: smooth phi_dot*(2/pi)*atan(n*phi_dot)", ">= 0"),
        Var("max_substep", "parameter", 1e-4, "s", "Largest internal RK4 substep (co-simulation)", "> 0"),
        Var("tau", "input", 0.0, "rad/s2", "Generic actuation (torque / I_F), held over the step "
            "(linear with fmi2SetRealInputDerivatives)", derivatives=1),
        Var("tau_bias", "input", 0.0, "rad/s2", "Harmonic actuation: constant part over the step"),
        Var("tau_sin", "input", 0.0, "rad/s2", "Harmonic actuation: amplitude of sin(2*pi*f*t)"),
        Var("tau_cos", "input", 0.0, "rad/s2", "Harmonic actuation: amplitude of cos(2*pi*f*t)"),
        Var("z", "output", 0.0, "m", "Altitude (positive downward)", derivatives=2),
        Var("w", "output", 0.2, "m/s", "Vertical velocity (positive downward)", derivatives=1),
        Var("phi", "output", 0.0, "rad", "Flapping angle", derivatives=1),
        Var("phi_dot", "output", 0.0, "rad/s", "Flapping rate"),
        Var("w_dot", "output", 0.0, "m/s2", "Vertical acceleration at the current time", depends=RATES),
        Var("lift_to_weight", "output", 0.0, None, "Instantaneous lift-to-weight ratio kL*phi_dot^2/g",
            depends=("phi_dot",)),
    )
    STATES = (State("z", "m/s", ("w",)), State("phi", "rad/s", ("phi_dot",)), State("w", "m/s2", RATES),
              State("phi_dot", "rad/s2", RATES + ACTUATION))
    INTERNAL_STATE = ("_omega", "_coefficients")

    def initialize(self):
        self.z, self.phi, self.w, self.phi_dot = self.z0, self.phi0, self.w0, self.phi_dot0
        self._omega = 2.0 * pi * self.f
        self._coefficients = (self.kd1, self.kL, self.kd2, self.kd3)

    def step(self, t, h):
        n = physics.substep_count(h, self.max_substep)
        self.require(n <= physics.MAX_SUBSTEPS,
                     f"a step of {h:.9g} s needs {n} RK4 substeps of at most max_substep = {self.max_substep:.9g} s; "
                     f"at most {physics.MAX_SUBSTEPS} are allowed per step")
        actuation = (self.tau, self.tau_bias, self.tau_sin, self.tau_cos, self._omega)
        self.z, self.phi, self.w, self.phi_dot = physics.integrate_plant(
            (self.z, self.phi, self.w, self.phi_dot), t, h, actuation, self._coefficients,
            self.max_substep, self.g, self.smooth_n)

    def update_outputs(self):
        self.w_dot = physics.plant_accelerations(
            self.w, self.phi_dot, 0.0, *self._coefficients, self.g, self.smooth_n)[0]
        self.lift_to_weight = physics.lift_to_weight(self.phi_dot, self.kL, self.g)

    def state_values(self):
        return self.z, self.phi, self.w, self.phi_dot
