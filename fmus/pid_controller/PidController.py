"""PidController: PID on the flapping amplitude (equations in fmus/common/physics.py)."""

from math import pi

from ..common import physics
from ..common.fmi import HoverSlave, Var
from ..common.species import HAWKMOTH
from ..common.variables import State

H = HAWKMOTH

SENSED = ("z", "z_dot", "e_integral", "e_filtered")  # what U depends on: the inputs, and the states (Model Exchange)
DERIVATIVE_FILTER = 1e4
"""omega_d, rad/s: the Model Exchange derivative filter's bandwidth, 30x the hawkmoth's 2f = 330 rad/s
lift ripple (docs/fmus.md has the accuracy it gives)."""
HAND_TUNED_GAINS = (3.66e-3, 2.936e-3, 2.00e-3)
"""Hawkmoth (kp, ki, kd) derived by hand in the paper (section III.C)."""


class PidController(HoverSlave):
    """PID on the flapping amplitude: U = U0 + kp*e + ki*int(e) + kd*de/dt, e = z - z_desired,
    tau = (U/I_F)*cos(Omega*t).

    de/dt comes from the sampled error (backward differences) or, with
    rate_input on, from a measured velocity z_dot.  With extrapolate on, U over
    the coming step is its mean under a quadratic extrapolation of e.  Model
    Exchange (native kind) has no samples: there de/dt is z_dot with rate_input
    on, else a filtered derivative omega_d*(e - e_filtered) with
    e_filtered' = omega_d*(e - e_filtered), as tools' PID blocks have it.
    """

    VARIABLES = (
        Var("kp", "parameter", HAND_TUNED_GAINS[0], "N", "Proportional gain (N.m of U per m of error)"),
        Var("ki", "parameter", HAND_TUNED_GAINS[1], "N/s", "Integral gain"),
        Var("kd", "parameter", HAND_TUNED_GAINS[2], "N.s", "Derivative gain"),
        Var("z_desired", "parameter", 0.1, "m", "Altitude set point"),
        Var("I_F", "parameter", H["I_F"], "kg.m2", "Wing flapping moment of inertia (actuation is U/I_F)", "> 0"),
        Var("f", "parameter", H["f"], "Hz", "Flapping frequency, Omega = 2*pi*f", "> 0"),
        Var("U0", "parameter", 0.0, "N.m", "Feed-forward flapping amplitude"),
        Var("extrapolate", "parameter", True, None,
            "Hold U over a step at its mean under a quadratic extrapolation of the error"),
        Var("rate_input", "parameter", False, None,
            "Take de/dt from the input z_dot (a velocity sensor) instead of differencing z"),
        Var("omega_d", "parameter", DERIVATIVE_FILTER, "rad/s",
            "Model Exchange without rate_input: bandwidth of the derivative filter, "
            "de/dt = omega_d*(e - e_filtered)", "> 0"),
        Var("z", "input", 0.0, "m", "Measured altitude", derivatives=1),
        Var("z_dot", "input", 0.0, "m/s", "Measured vertical velocity (used when rate_input is true)"),
        Var("tau", "output", 0.0, "rad/s2", "Actuation at the current time (for a zero-order-hold wiring)",
            depends=SENSED),
        Var("tau_bias", "output", 0.0, "rad/s2", "Actuation over the coming step: constant part (always 0)"),
        Var("tau_sin", "output", 0.0, "rad/s2", "Actuation over the coming step: sin(Omega*t) amplitude (always 0)"),
        Var("tau_cos", "output", 0.0, "rad/s2", "Actuation over the coming step: cos(Omega*t) amplitude, U/I_F",
            depends=SENSED),
        Var("U", "output", 0.0, "N.m", "Flapping amplitude at the current time", depends=SENSED),
        Var("e", "output", 0.0, "m", "Error z - z_desired", depends=("z",)),
        Var("e_integral", "output", 0.0, "m.s", "Integral of the error", derivatives=1),
        Var("e_filtered", "local", 0.0, "m", "Model Exchange: state of the derivative filter; Co-Simulation "
            "(de/dt from the samples): e"),
    )
    STATES = (State("e_integral", "m", ("z",)), State("e_filtered", "m/s", ("z", "e_filtered")))
    INTERNAL_STATE = ("_omega", "_e_history", "_rate_previous", "_h_previous")

    def initialize(self):
        self._omega = 2.0 * pi * self.f
        self.e_integral = 0.0
        self.e_filtered = self.z - self.z_desired
        self._e_history = []  # the last two sampled errors, newest first
        self._rate_previous = None  # the last measured z_dot (rate_input)
        self._h_previous = None

    def _error_polynomial(self):
        """e now and the local model e(t + s) ~ e + r*s + c*s^2/2 from the samples.

        Differencing: r and c from the last three samples of e (backward first
        and second differences).  rate_input: r = z_dot, c from its last two
        samples.  Terms without enough samples are 0.
        """
        e = self.z - self.z_desired
        h = self._h_previous or 0.0
        if self.rate_input:
            rate = self.z_dot
            c = (rate - self._rate_previous) / h if self._rate_previous is not None else 0.0
            return e, rate, c
        history = self._e_history
        d1 = (e - history[0]) / h if history else 0.0  # slope at t - h/2
        c = (d1 - (history[0] - history[1]) / h) / h if len(history) > 1 else 0.0
        return e, d1 + 0.5 * c * h, c

    def _means_over_step(self, h):
        """Mean of e, int(e) and de/dt over a coming step of length h."""
        e, rate, c = self._error_polynomial()
        if not self.extrapolate:
            return e, self.e_integral, rate
        e_mean = e + 0.5 * h * rate + c * h * h / 6.0
        integral_mean = self.e_integral + 0.5 * h * e + h * h * rate / 6.0
        return e_mean, integral_mean, rate + 0.5 * c * h

    def step(self, t, h):
        e_mean = self._means_over_step(h)[0]
        self.e_integral += h * e_mean
        self._e_history = [self.z - self.z_desired] + self._e_history[:1]
        self._rate_previous = self.z_dot
        self._h_previous = h

    def update_outputs(self):
        e, rate, _ = self._error_polynomial()
        self.e = self.e_filtered = e
        self.U = physics.pid_amplitude(e, self.e_integral, rate, self.kp, self.ki, self.kd, self.U0)
        self.tau = physics.pid_actuation(self.time, self.U, self.I_F, self._omega)
        e_mean, integral_mean, rate_mean = self._means_over_step(self._h_previous or 0.0)
        U_step = physics.pid_amplitude(e_mean, integral_mean, rate_mean, self.kp, self.ki, self.kd, self.U0)
        self.tau_bias, self.tau_sin, self.tau_cos = 0.0, 0.0, U_step / self.I_F

    def state_values(self):
        return (self.e_integral,)
