"""Stability of the averaged systems (paper section IV, docs/conventions.md).

The time-periodic loop x' = Z(x) + Y(x)*Omega*cos(Omega*t) is replaced by its
variation-of-constants average

    x' = Z(x) + (1/4) [Y, [Y, Z]](x),     [A, B] = (dB/dx) A - (dA/dx) B,

computed symbolically with sympy after |phi_dot| is smoothed as
phi_dot*(2/pi)*atan(n*phi_dot), n = 50, then linearised; the eigenvalues of
the Jacobian are reported.

* ES (states z, phi, w, phi_dot, tau_hat): Z = (w, phi_dot, w', -kd3*w*phi_dot
  - kd2*|phi_dot|*phi_dot + tau_hat, 0), Y = (0, 0, 0, a, K*J*a), J = z^2 or
  w'^2, linearised at x = (0, 0, 0, 0, 0.1).
* ES with the controller's filters (``physics.es_rates``), phase 0:

  - washout omega_h > 0 adds the state eta: Z_eta = omega_h*(J - eta), Y_eta = 0,
    and J - eta replaces J in Y;
  - low-pass omega_l > 0 adds the state xi: Z_xi = -omega_l*xi,
    Y_xi = omega_l*(J - eta)*a, and tau_hat' = K*xi moves from Y into Z
    (Z_tau_hat = K*xi, Y_tau_hat = 0).

  Linearised at the same plant point and tau_hat = 0.1, with each filter
  state where its own averaged rate vanishes there (eta the averaged J, xi
  the averaged demodulated gradient).  Each filter brings its eigenvalue near
  -omega_h or -omega_l.  A phase that is a multiple of pi is the same loop
  with K*cos(phase); any other phase is **not covered**: the demodulation
  cos(Omega*t + phase) then has a sin(Omega*t) part, the loop has two
  oscillating vector fields, and its second-order average gains bracket
  terms between them that :func:`averaged_field` does not compute.

  For J = z^2 the second-order average has tau_hat' = 0 identically (and
  xi' = -omega_l*xi): z reaches Y only through two integrations, beyond the
  second-order bracket, so this average carries no gradient information; its
  eigenvalues are those of the plant's fast modes and of the filters, and
  they cannot say whether the loop hovers.  Only the simulation can.
* Open loop (z, phi, w, phi_dot): Y = (0, 0, 0, sqrt(2 g / kL)) (the trim
  flapping-rate amplitude), linearised at 0.
* PID (the paper's design path, docs/conventions.md): the average with
  input U, Y = (0, 0, 0, 1/I_F) and the factor U^2/(4 Omega_d^2), linearised at
  x = 0 and the trim amplitude U_trim, gives z(s)/U(s) = -b/(s^2 + a s); the
  PID U = kp*e + ki*int(e) + kd*de/dt with e = z - z_desired (the law the
  simulations use) closes it.  The authors' gain script uses
  Omega_d = 1.08 * 2*pi*f and, for hawkmoth, U_trim = 0.004242; other species'
  U_trim is found here by shooting on the periodic orbit (w = 0).
"""

from functools import lru_cache
from math import cos, pi, sin

import numpy as np
import sympy as sp

from hoverfmu.fmus.common.physics import G, trim_rate_amplitude
from hoverfmu.fmus.common.species import species_parameters

SMOOTHING_N = 50
ES_POINT_TAU_HAT = 0.1
DESIGN_OMEGA_FACTOR = 1.08
HAWKMOTH_CODE_U_TRIM = 0.004242
"""N*m; the trim amplitude in the authors' PID design script (docs/conventions.md)."""

z, phi, w, phi_dot, tau_hat, U = sp.symbols("z phi w phi_dot tau_hat U", real=True)
eta, xi = sp.symbols("eta xi", real=True)
_a, _K, _omega_h, _omega_l = sp.symbols("a K omega_h omega_l", real=True)


def lie_bracket(A, B, X):
    """[A, B] = (dB/dx) A - (dA/dx) B for column vector fields A, B over the states X."""
    return B.jacobian(X) * A - A.jacobian(X) * B


def averaged_field(Z, Y, X, scale=sp.Rational(1, 4)):
    """Z + scale*[Y, [Y, Z]]: the second-order variation-of-constants average."""
    return Z + scale * lie_bracket(Y, lie_bracket(Y, Z, X), X)


def _smooth_abs(x):
    return x * 2 / sp.pi * sp.atan(SMOOTHING_N * x)


def _plant_field(p):
    """(w', phi_dot' without input) of the smoothed plant, sympy expressions."""
    w_dot = G - p["kd1"] * _smooth_abs(phi_dot) * w - p["kL"] * phi_dot**2
    phi_ddot = -p["kd3"] * w * phi_dot - p["kd2"] * _smooth_abs(phi_dot) * phi_dot
    return w_dot, phi_ddot


def _eigenvalues(field, X, point):
    jacobian = np.array(field.jacobian(X).subs(point).evalf().tolist(), dtype=float)
    return np.linalg.eigvals(jacobian)


def dominant_pair(eigenvalues, tolerance=1e-9):
    """The two non-zero eigenvalues of largest magnitude, largest first (as the paper reports)."""
    nonzero = [e for e in eigenvalues if abs(e) > tolerance]
    ordered = sorted(nonzero, key=abs, reverse=True)
    return [complex(e) if abs(complex(e).imag) > tolerance else float(np.real(e)) for e in ordered[:2]]


def demodulation_sign(phase):
    """cos(phase) for a phase that is a multiple of pi (rad); NotImplementedError for any other.

    cos(Omega*t + k*pi) = (-1)^k cos(Omega*t): such a phase is the loop with K*(-1)^k.
    """
    if abs(sin(phase)) > 1e-12:
        raise NotImplementedError(f"the averaged ES system covers a demodulation phase of 0 or pi, not {phase!r} rad: "
                                  "any other phase adds a sin(Omega*t) vector field and brackets between the two")
    return 1.0 if cos(phase) > 0 else -1.0


def es_vector_fields(species, objective, washout=False, low_pass=False):
    """(states, Z, Y) of the ES loop x' = Z(x) + Y(x)*Omega*cos(Omega*t), symbolic in a, K, omega_h, omega_l.

    ``states`` are the sympy symbols (z, phi, w, phi_dot, tau_hat[, eta][, xi]);
    Z and Y are column matrices (module docstring for the equations).
    """
    p = species_parameters(species)
    w_dot, phi_ddot = _plant_field(p)
    J = z**2 if objective == "z2" else w_dot**2
    demodulated = J - eta if washout else J
    states = [z, phi, w, phi_dot, tau_hat]
    Z = [w, phi_dot, w_dot, phi_ddot + tau_hat, 0]
    Y = [0, 0, 0, _a, _K * demodulated * _a]
    if washout:
        states.append(eta)
        Z.append(_omega_h * (J - eta))
        Y.append(0)
    if low_pass:
        states.append(xi)
        Z.append(-_omega_l * xi)
        Y.append(_omega_l * demodulated * _a)
        Z[4], Y[4] = _K * xi, 0
    return tuple(states), sp.Matrix(Z), sp.Matrix(Y)


@lru_cache(maxsize=None)
def es_averaged_model(species, objective, washout=False, low_pass=False):
    """The averaged ES loop, symbolic in (a, K, omega_h, omega_l): (states, field(x, p), jacobian(x, p)).

    ``field`` and ``jacobian`` are numpy functions of the state list (in the
    order of ``states``, :func:`es_vector_fields`) and the parameter list
    [a (rad/s), K, omega_h (rad/s), omega_l (rad/s)].
    """
    states, Z, Y = es_vector_fields(species, objective, washout, low_pass)
    X = sp.Matrix(states)
    field = averaged_field(Z, Y, X)
    arguments = (list(states), [_a, _K, _omega_h, _omega_l])
    return states, sp.lambdify(arguments, list(field), "numpy"), sp.lambdify(arguments, field.jacobian(X), "numpy")


def es_point(species, objective, a=None, K=None, omega_h=0.0, omega_l=0.0, phase=0.0):
    """The linearisation point of :func:`es_eigenvalues`: the paper's (0, 0, 0, 0, 0.1), filter states
    where their averaged rates vanish.  A list in the order of the model's states.

    The averaged rates of eta and xi are affine in the filter states, so one
    Newton step from eta = xi = 0 solves them exactly.
    """
    states, field, jacobian = es_averaged_model(species, objective, omega_h > 0.0, omega_l > 0.0)
    parameters = _es_parameters(species, objective, a, K, omega_h, omega_l, phase)
    plant = [0.0, 0.0, 0.0, 0.0, ES_POINT_TAU_HAT]
    filters = slice(len(plant), len(states))
    if len(states) == len(plant):
        return plant
    start = plant + [0.0] * (len(states) - len(plant))
    rates = np.array(field(start, parameters), dtype=float)[filters]
    slopes = np.array(jacobian(start, parameters), dtype=float)[filters, filters]
    return plant + [float(v) for v in np.linalg.solve(slopes, -rates)]


def _es_parameters(species, objective, a, K, omega_h, omega_l, phase):
    p = species_parameters(species)
    a = p[f"a_{objective}"] if a is None else a
    K = p[f"K_{objective}"] if K is None else K
    return [float(a), float(K) * demodulation_sign(phase), float(omega_h), float(omega_l)]


def es_eigenvalues(species, objective, a=None, K=None, omega_h=0.0, omega_l=0.0, phase=0.0):
    """All eigenvalues (1/s) of the averaged ES loop at :func:`es_point`.

    ``a`` (rad/s) and ``K`` default to Table III's for the objective ("z2" or
    "wdot2"); ``omega_h``, ``omega_l`` (rad/s, 0 = off) add the washout and
    low-pass states; ``phase`` (rad) must be a multiple of pi (module docstring).
    """
    _, _, jacobian = es_averaged_model(species, objective, omega_h > 0.0, omega_l > 0.0)
    parameters = _es_parameters(species, objective, a, K, omega_h, omega_l, phase)
    point = es_point(species, objective, a, K, omega_h, omega_l, phase)
    return np.linalg.eigvals(np.array(jacobian(point, parameters), dtype=float))


def open_loop_eigenvalues(species):
    """All eigenvalues of the averaged open loop at the trim amplitude, at x = 0, 1/s."""
    p = species_parameters(species)
    X = sp.Matrix([z, phi, w, phi_dot])
    w_dot, phi_ddot = _plant_field(p)
    Z = sp.Matrix([w, phi_dot, w_dot, phi_ddot])
    Y = sp.Matrix([0, 0, 0, trim_rate_amplitude(p["kL"])])
    return _eigenvalues(averaged_field(Z, Y, X), X, {z: 0, phi: 0, w: 0, phi_dot: 0})


@lru_cache(maxsize=None)
def shooting_trim(species, omega_factor=1.0):
    """Flapping amplitude U (N*m) whose periodic orbit at w = 0 has zero mean w'.

    At w = 0 the flapping rate obeys phi_dot' = -kd2 |phi_dot| phi_dot + (U/I_F) cos(Omega t), which
    is odd in phi_dot while the forcing changes sign every half period, so its periodic orbit has
    phi_dot(t + T/2) = -phi_dot(t): the orbit's phi_dot(0) is the root of P(p) + p, P the flow over half a
    period (a secant search, started from the previous amplitude's orbit).  The mean of w' over one
    period of that orbit is then driven to zero by Brent's method.  Hawkmoth gives 0.0042482 N*m, the
    authors' 0.004242.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq, newton

    from hoverfmu.fmus.common import physics

    p = species_parameters(species)
    coefficients = (p["kd1"], p["kL"], p["kd2"], p["kd3"])
    omega = 2 * pi * p["f"] * omega_factor
    period = 2 * pi / omega
    orbit = {}  # amplitude of the last orbit found -> its phi_dot(0)

    def rhs(amplitude):
        def f(t, y):
            force = amplitude / p["I_F"] * np.cos(omega * t)
            w_dot, phi_ddot = physics.plant_accelerations(0.0, y[0], force, *coefficients)
            return [phi_ddot, w_dot]
        return f

    def mean_w_dot(amplitude):
        f = rhs(amplitude)
        scale = amplitude / (p["I_F"] * omega)  # the undamped rate amplitude
        start = next(iter(orbit.values()), 0.0) * amplitude / next(iter(orbit), amplitude)
        rate = newton(lambda p0: solve_ivp(f, (0, period / 2), [p0, 0.0], rtol=1e-11, atol=1e-12).y[0, -1] + p0,
                      start, x1=start + 1e-3 * scale, tol=1e-13 * scale, maxiter=50)
        orbit.clear()
        orbit[amplitude] = rate
        return solve_ivp(f, (0, period), [rate, 0.0], rtol=1e-11, atol=1e-12).y[1, -1] / period

    undamped = trim_rate_amplitude(p["kL"]) * omega * p["I_F"]
    return brentq(mean_w_dot, 0.5 * undamped, 2.0 * undamped, xtol=1e-12 * undamped)


def pid_design_model(species, omega_factor=DESIGN_OMEGA_FACTOR, U_trim=None):
    """The averaged, linearised plant of the PID design: (A, B, U_trim).

    A (4x4) and B (4x1) at x = 0 and U = U_trim; z(s)/U(s) = -b/(s^2 + a s)
    with a = -A[2, 2] and b = -B[2].  Hawkmoth defaults to the authors' U_trim.
    """
    p = species_parameters(species)
    if U_trim is None:
        U_trim = HAWKMOTH_CODE_U_TRIM if species == "hawkmoth" else shooting_trim(species)
    X = sp.Matrix([z, phi, w, phi_dot])
    w_dot, phi_ddot = _plant_field(p)
    Z = sp.Matrix([w, phi_dot, w_dot, phi_ddot])
    omega = 2 * pi * p["f"] * omega_factor
    field = averaged_field(Z, sp.Matrix([0, 0, 0, 1 / p["I_F"]]), X, U**2 / (4 * omega**2))
    point = {z: 0, phi: 0, w: 0, phi_dot: 0, U: U_trim}
    A = np.array(field.jacobian(X).subs(point).evalf().tolist(), dtype=float)
    B = np.array(field.diff(U).subs(point).evalf().tolist(), dtype=float).reshape(4, 1)
    return A, B, U_trim


def pid_eigenvalues(species, gains, sign=1.0, **design):
    """Eigenvalues of the averaged design model closed with U = sign*(kp*e + ki*int(e) + kd*de/dt).

    States (z, phi, w, phi_dot, int(e)); de/dt = w.  1/s.  sign = +1 is the
    law the simulations use; sign = -1 is the textbook negative feedback
    u = -C(s)*e applied to this plant, whose gain is negative.
    """
    A, B, _ = pid_design_model(species, **design)
    kp, ki, kd = (sign * g for g in gains)
    closed = np.zeros((5, 5))
    closed[:4, :4] = A
    closed[4, 0] = 1.0  # d/dt int(e) = e = z - z_desired
    feedback = np.zeros((1, 5))
    feedback[0, 0], feedback[0, 2], feedback[0, 4] = kp, kd, ki
    closed[:4, :] += B @ feedback
    return np.linalg.eigvals(closed)


def design_transfer_function(species, **design):
    """(b, a) of the design plant z(s)/U(s) = -b/(s^2 + a s), as python-control TransferFunction too."""
    import control

    A, B, _ = pid_design_model(species, **design)
    a, b = -A[2, 2], -B[2, 0]
    return b, a, control.tf([-b], [1.0, a, 0.0])
