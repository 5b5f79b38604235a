"""Monolithic reference solver: the same closed loop as one ODE, solved by scipy.

The plant and controller equations are those of ``fmus.common.physics`` (the
ones the FMUs run); the parameters come from :func:`cosim.scenario.resolve`,
so a reference and a co-simulation of one scenario differ only in how they
are integrated.  States: (z, phi, w, phi_dot, x5) with x5 = tau_hat for ES and
open loop, x5 = int(e) dt for PID.

Continuous-time semantics, against which the co-simulation is judged:

* ES: tau = tau_hat + a*Omega*cos(Omega*t), tau_hat' = K*J*a*Omega*cos(Omega*t),
  J = z(t - d)^2 or w_dot(t - d)^2 (reference-notes section 1).
* PID: U = U0 + kp*e + ki*int(e) + kd*de/dt with e = z(t - d) - z_desired and
  de/dt = w(t - d) exactly; tau = (U/I_F)*cos(Omega*t) (reference-notes section 2).
* A delay d > 0 is solved by the method of steps: the horizon is cut into
  chunks of length d and the delayed state is read from the previous chunk's
  dense output; before t = 0 the history is the initial state.
* No noise: the reference is deterministic.

Solver: ``scipy.integrate.solve_ivp`` with DOP853, rtol 1e-10, atol 1e-10
and a maximum step of 1/8 of the flapping period, unless told otherwise.
"""

import time
from math import pi

import numpy as np
from scipy.integrate import solve_ivp

from cosim.execution import RunResult, step_count
from cosim.scenario import Z_BOUND, feedback_variable, resolve, trace_columns
from fmus.common import physics

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-10


class _Loop:
    """Right-hand side and outputs of one scenario's closed loop."""

    def __init__(self, scenario):
        plant, controller = resolve(scenario)
        self.kind = "pid" if scenario.controller == "pid" else "es"
        self.coefficients = (plant["kd1"], plant["kL"], plant["kd2"], plant["kd3"])
        self.g, self.smooth_n, self.kL = plant["g"], plant["smooth_n"], plant["kL"]
        self.omega = 2.0 * pi * plant["f"]
        self.controller = controller
        self.c_omega = 2.0 * pi * controller["f"]
        self.objective = controller.get("objective", "z2")
        self.feedback = feedback_variable(scenario)
        self.y0 = np.array([plant["z0"], plant["phi0"], plant["w0"], plant["phi_dot0"],
                            controller.get("tau_hat0", 0.0)], dtype=float)
        self.delay = float(scenario.delay)
        self.history = None  # callable t -> state, for t - delay

    def delayed(self, t, y):
        """State at t - delay (the initial state before t = 0)."""
        if self.delay == 0.0:
            return y
        s = t - self.delay
        return self.y0 if s <= 0.0 else self.history(s)

    def torque(self, t, y, past):
        c = self.controller
        if self.kind == "es":
            return physics.es_torque(t, y[4], c["a"], self.c_omega)
        U = self.amplitude(y, past)
        return physics.pid_torque(t, U, c["I_F"], self.c_omega)

    def amplitude(self, y, past):
        c = self.controller
        return physics.pid_amplitude(past[0] - c["z_desired"], y[4], past[2],
                                     c["kp"], c["ki"], c["kd"], c["U0"])

    def vertical_acceleration(self, y):
        """w' of a state (it does not depend on the flapping input)."""
        return physics.plant_accelerations(y[2], y[3], 0.0, *self.coefficients, self.g, self.smooth_n)[0]

    def sensed(self, past):
        """The value delivered to the controller's feedback input, from the state at t - delay:
        z, w_dot, or for the lift objective J = (L/(m g) - 1)^2 itself."""
        if self.feedback == "z":
            return past[0]
        if self.feedback == "w_dot":
            return self.vertical_acceleration(past)
        return (physics.lift_to_weight(past[3], self.kL, self.g) - 1.0) ** 2

    def objective_value(self, past):
        value = self.sensed(past)
        return physics.es_objective(self.objective, value, value, value)

    def rhs(self, t, y):
        past = self.delayed(t, y)
        tau = self.torque(t, y, past)
        w_dot, phi_ddot = physics.plant_accelerations(y[2], y[3], tau, *self.coefficients,
                                                      self.g, self.smooth_n)
        if self.kind == "es":
            c = self.controller
            rate = physics.es_tau_hat_rate(t, self.objective_value(past), c["K"], c["a"], self.c_omega)
        else:
            rate = past[0] - self.controller["z_desired"]
        return (y[2], y[3], w_dot, phi_ddot, rate)

    def outputs(self, t, y):
        """One trace row (without time) in the order of ``trace_columns``."""
        past = self.delayed(t, y)
        tau = self.torque(t, y, past)
        l2w = physics.lift_to_weight(y[3], self.kL, self.g)
        plant = (y[0], y[2], y[1], y[3], self.vertical_acceleration(y), l2w)
        if self.kind == "es":
            return plant + (tau, y[4], self.objective_value(past), self.sensed(past))
        U = self.amplitude(y, past)
        return plant + (tau, U, past[0] - self.controller["z_desired"], past[0])


def reference_solve(scenario, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, method="DOP853", max_step=None):
    """Solve a scenario's closed loop monolithically; return a :class:`RunResult`.

    The trace is sampled at the scenario's communication points
    t_k = k*step (every ``record_every``-th), with the same columns as the
    co-simulation.  ``status`` is ``"diverged"`` when the solver fails or z
    leaves the master's bound.
    """
    started = time.perf_counter()
    loop = _Loop(scenario)
    n_steps = step_count(scenario.t_end, scenario.step)
    grid = np.arange(0, n_steps + 1, scenario.record_every) * scenario.step
    if grid[-1] < scenario.t_end - 1e-12:
        grid = np.append(grid, scenario.t_end)
    grid[-1] = scenario.t_end
    if max_step is None:
        max_step = default_max_step(loop.omega / (2.0 * pi))
    edges = _chunk_edges(scenario.t_end, loop.delay)
    y = loop.y0
    rows, status, message = [], "ok", ""
    for t0, t1 in zip(edges[:-1], edges[1:]):
        inside = grid[(grid >= t0) & ((grid < t1) | (t1 == edges[-1]))]
        solution = solve_ivp(loop.rhs, (t0, t1), y, method=method, rtol=rtol, atol=atol,
                             max_step=max_step, dense_output=loop.delay > 0 or len(inside) > 0)
        if not solution.success or not np.all(np.isfinite(solution.y[:, -1])):
            status, message = "diverged", f"reference solver failed at t = {solution.t[-1]:.6g} s: {solution.message}"
            break
        if len(inside):
            states = solution.sol(inside)
            rows.extend((t,) + tuple(loop.outputs(t, states[:, i])) for i, t in enumerate(inside))
        loop.history = solution.sol
        y = solution.y[:, -1]
        if np.max(np.abs(solution.y[0])) > Z_BOUND:
            status, message = "diverged", f"z left its bound of {Z_BOUND:g} m before t = {t1:.6g} s"
            break
    columns = ["time"] + list(trace_columns(scenario))
    data = np.array(rows, dtype=float).reshape(-1, len(columns))
    return RunResult(columns, data, status, message, len(data), time.perf_counter() - started)


def default_max_step(frequency):
    """The solver's largest step: 1/8 of the flapping period, s (``frequency`` in Hz)."""
    return 1.0 / (8.0 * frequency)


def _chunk_edges(t_end, delay):
    """Chunk boundaries 0, d, 2d, ..., t_end (one chunk without delay)."""
    if delay <= 0.0 or delay >= t_end:
        return [0.0, t_end]
    n = int(t_end // delay)
    edges = [i * delay for i in range(n + 1)]
    if t_end - edges[-1] > 1e-12:
        edges.append(t_end)
    else:
        edges[-1] = t_end
    return edges
