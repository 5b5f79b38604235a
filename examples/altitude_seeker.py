"""A user's own extremum-seeking controller, written with pythonfmu as anyone would (nothing of hoverfmu inside).

    u = theta + a*Omega*cos(Omega*t),   theta' = K * altitude^2 * a*Omega*cos(Omega*t)

integrated over each step in closed form with the altitude held at the step's start.  Its names are its
own: input ``altitude``, output ``u``; parameters ``dither`` (a), ``gain`` (K), ``frequency`` (f) and the
Boolean ``adapt`` (false: theta held).  examples/user_controller.py builds it and puts it in the loop.
"""

from math import cos, pi, sin

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class AltitudeSeeker(Fmi2Slave):
    author = "A. User"
    description = "Extremum seeking on the squared altitude"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.altitude = 0.0
        self.dither, self.gain, self.frequency = 180.0, 10000.0, 26.3
        self.adapt = True
        self.theta = 0.0
        self.u = 0.0
        self.register_variable(Real("altitude", causality=Fmi2Causality.input))
        for name in ("dither", "gain", "frequency"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Boolean("adapt", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Real("theta", causality=Fmi2Causality.output))
        self.register_variable(Real("u", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.u = self.theta + self.dither * self._omega()  # at t = 0: cos(0) = 1

    def _omega(self):
        return 2.0 * pi * self.frequency

    def do_step(self, current_time, step_size):
        w, t1 = self._omega(), current_time + step_size
        if self.adapt:
            self.theta += self.gain * self.altitude ** 2 * self.dither * (sin(w * t1) - sin(w * current_time))
        self.u = self.theta + self.dither * w * cos(w * t1)
        return True
