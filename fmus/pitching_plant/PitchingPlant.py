"""PitchingPlant: the longitudinal hovering insect, pitch free or held (equations in fmus/common/pitching.py)."""

from math import pi

from ..common import physics, pitching
from ..common.fmi import HoverSlave, Var
from ..common.species import HAWKMOTH
from ..common.variables import State

H = HAWKMOTH
DERIVED = pitching.derived_coefficients(H["kd1"], H["kL"], H["R_mm"] * 1e-3, H["r1"], H["r2"])
"""(tan_alpha, kx, l_lift) of the hawkmoth from the paper's Table I (R, r1, r2) and the authors' kd1, kL."""
ACTUATION = ("tau", "tau_bias", "tau_sin", "tau_cos")
RATES = ("theta", "u", "w", "phi_dot", "q")  # the states the accelerations depend on (Model Exchange)


class PitchingPlant(HoverSlave):
    """Longitudinal hover of a flapping insect (x, z, u, w, q, theta and the flapping angle; z down).

    With ``pitch_free`` false, theta, q and u are held at 0 and the plant is FlappingPlant exactly.
    Actuation as FlappingPlant's, plus the mean stroke angle ``stroke_mean`` (held over the step),
    which moves the lift's line of action fore and aft of the centre of mass.
    """

    VARIABLES = (
        Var("kd1", "parameter", H["kd1"], "1/rad", "Body drag coefficient kd1 (as FlappingPlant)", ">= 0"),
        Var("kL", "parameter", H["kL"], "m/rad2", "Lift coefficient kL (lift per unit mass kL*phi_dot^2)", "> 0"),
        Var("kd2", "parameter", H["kd2"], "1/rad", "Wing drag coefficient kd2 (as FlappingPlant)", ">= 0"),
        Var("kd3", "parameter", H["kd3"], "1/m", "Body-wing coupling coefficient kd3", ">= 0"),
        Var("f", "parameter", H["f"], "Hz", "Flapping frequency of the harmonic inputs tau_sin, tau_cos", "> 0"),
        Var("g", "parameter", physics.G, "m/s2", "Gravitational acceleration", "> 0"),
        Var("tan_alpha", "parameter", DERIVED[0], None,
            "tan of the mean angle of attack, (kL/kd1)*r1/(R*r2^2) (README: from Table I and II)", ">= 0"),
        Var("kx", "parameter", DERIVED[1], "1/rad", "Horizontal drag coefficient 2*kd1*tan_alpha^2 (README)", ">= 0"),
        Var("l_lift", "parameter", DERIVED[2], "m", "Lift centroid on the span, I31/I21 (README)", "> 0"),
        Var("m_over_I_y", "parameter", 0.0, "1/m2",
            "Mass over the body's pitch moment of inertia; 0: no published I_y here, the body does not turn", ">= 0"),
        Var("h", "parameter", 0.0, "m",
            "Height of the wing hinge above the centre of mass (no published value here: set it)"),
        Var("pitch_free", "parameter", False, None, "false: theta, q, u held at 0 (the 2-DOF FlappingPlant)"),
        Var("z0", "parameter", 0.0, "m", "Initial altitude z (positive downward)"),
        Var("phi0", "parameter", 0.0, "rad", "Initial flapping angle"),
        Var("w0", "parameter", 0.2, "m/s", "Initial vertical velocity (the paper's disturbance)"),
        Var("phi_dot0", "parameter", 0.0, "rad/s", "Initial flapping rate"),
        Var("u0", "parameter", 0.0, "m/s", "Initial horizontal velocity (pitch_free only)"),
        Var("theta0", "parameter", 0.0, "rad", "Initial pitch angle, nose up (pitch_free only)"),
        Var("q0", "parameter", 0.0, "rad/s", "Initial pitch rate (pitch_free only)"),
        Var("smooth_n", "parameter", 0.0, None,
            "0: exact abs(phi_dot); n > 0: smooth phi_dot*(2/pi)*atan(n*phi_dot)", ">= 0"),
        Var("max_substep", "parameter", 1e-4, "s", "Largest internal RK4 substep (co-simulation)", "> 0"),
        Var("tau", "input", 0.0, "rad/s2", "Generic actuation (torque / I_F), held over the step"),
        Var("tau_bias", "input", 0.0, "rad/s2", "Harmonic actuation: constant part over the step"),
        Var("tau_sin", "input", 0.0, "rad/s2", "Harmonic actuation: amplitude of sin(2*pi*f*t)"),
        Var("tau_cos", "input", 0.0, "rad/s2", "Harmonic actuation: amplitude of cos(2*pi*f*t)"),
        Var("stroke_mean", "input", 0.0, "rad", "Mean stroke angle (pitch control), held over the step"),
        Var("x", "output", 0.0, "m", "Horizontal position (forward)", derivatives=1),
        Var("z", "output", 0.0, "m", "Altitude (positive downward)", derivatives=1),
        Var("u", "output", 0.0, "m/s", "Horizontal velocity (forward)"),
        Var("w", "output", 0.2, "m/s", "Vertical velocity (positive downward)"),
        Var("q", "output", 0.0, "rad/s", "Pitch rate (nose up)"),
        Var("theta", "output", 0.0, "rad", "Pitch angle (nose up)", derivatives=1),
        Var("phi", "output", 0.0, "rad", "Flapping angle", derivatives=1),
        Var("phi_dot", "output", 0.0, "rad/s", "Flapping rate"),
        Var("w_dot", "output", 0.0, "m/s2", "Vertical acceleration at the current time",
            depends=RATES),
        Var("lift_to_weight", "output", 0.0, None, "Instantaneous lift-to-weight ratio kL*phi_dot^2/g",
            depends=("phi_dot",)),
    )
    STATES = (State("x", "m/s", ("u",)), State("z", "m/s", ("w",)), State("phi", "rad/s", ("phi_dot",)),
              State("theta", "rad/s", ("q",)), State("u", "m/s2", RATES), State("w", "m/s2", RATES),
              State("phi_dot", "rad/s2", RATES + ACTUATION),
              State("q", "rad/s2", RATES + ("stroke_mean",)))
    INTERNAL_STATE = ("_omega", "_coefficients", "_k", "_geometry")

    def initialize(self):
        self.x, self.z, self.phi, self.w, self.phi_dot = 0.0, self.z0, self.phi0, self.w0, self.phi_dot0
        self.u, self.theta, self.q = (self.u0, self.theta0, self.q0) if self.pitch_free else (0.0, 0.0, 0.0)
        self._omega = 2.0 * pi * self.f
        self._coefficients = (self.kd1, self.kL, self.kd2, self.kd3)
        self._k = self._coefficients + (self.tan_alpha, self.kx, self.l_lift)
        self._geometry = (self.h, self.m_over_I_y)

    def step(self, t, h):
        n = physics.substep_count(h, self.max_substep)
        self.require(n <= physics.MAX_SUBSTEPS,
                     f"a step of {h:.9g} s needs {n} RK4 substeps of at most max_substep = {self.max_substep:.9g} s; "
                     f"at most {physics.MAX_SUBSTEPS} are allowed per step")
        actuation = (self.tau, self.tau_bias, self.tau_sin, self.tau_cos, self._omega)
        if not self.pitch_free:
            self.z, self.phi, self.w, self.phi_dot = physics.integrate_plant(
                (self.z, self.phi, self.w, self.phi_dot), t, h, actuation, self._coefficients,
                self.max_substep, self.g, self.smooth_n)
            return
        (self.x, self.z, self.phi, self.theta, self.u, self.w, self.phi_dot, self.q) = pitching.integrate_pitching(
            self.state_values(), t, h, actuation, self.stroke_mean, self._k, self._geometry, self.max_substep,
            self.g, self.smooth_n)

    def update_outputs(self):
        if self.pitch_free:
            self.w_dot = pitching.pitching_accelerations(
                (self.theta, self.u, self.w, self.phi_dot, self.q), 0.0, self.stroke_mean, self._k,
                self._geometry, self.g, self.smooth_n)[1]
        else:
            self.w_dot = physics.plant_accelerations(
                self.w, self.phi_dot, 0.0, *self._coefficients, self.g, self.smooth_n)[0]
        self.lift_to_weight = physics.lift_to_weight(self.phi_dot, self.kL, self.g)

    def state_values(self):
        return self.x, self.z, self.phi, self.theta, self.u, self.w, self.phi_dot, self.q
