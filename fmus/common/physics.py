"""The equations of hoverfmu, in one place.

Every simulator in the package (the three FMUs and the monolithic reference
solver in ``hoverfmu.cosim.hover.reference_solver``) evaluates these functions; nothing else
writes the model down again.  Pure Python (``math`` only) so that an FMU needs
no third-party package at run time.

Model (2-DOF vertical hover, Hassan & Taha 2017/2018, as used by the paper)::

    z'       = w
    phi'     = phi_dot
    w'       = g - kd1*|phi_dot|*w - kL*phi_dot**2
    phi_dot' = -kd3*w*phi_dot - kd2*|phi_dot|*phi_dot + tau

Conventions (see docs/conventions.md):

* ``tau`` is the flapping input already divided by the wing inertia I_F, i.e.
  an angular acceleration in rad/s^2.  This is how the authors' simulation
  code is written; the paper's eq. (Full_model_ESC) divides once more by I_F.
* ``z`` is positive downward: gravity enters ``w'`` with a plus sign and lift
  (``kL*phi_dot**2``) with a minus sign.
* ``|phi_dot|`` may be replaced by the smooth ``phi_dot*(2/pi)*atan(n*phi_dot)``
  (paper section IV) by passing ``smooth_n > 0``; ``smooth_n = 0`` is exact.
"""

from math import atan, ceil, cos, exp, expm1, isfinite, pi, sin, sqrt

G = 9.81
"""Gravitational acceleration used by the authors' code, m/s^2."""

MAX_SUBSTEPS = 1_000_000
"""Most RK4 substeps one communication step may take: a step that needs more is
refused, so that no call runs for minutes (1e6 substeps are about 2 s of C, 10 s of Python)."""

TWO_OVER_PI = 2.0 / pi


def abs_rate(phi_dot, smooth_n=0.0):
    """|phi_dot|, or its smooth approximation phi_dot*(2/pi)*atan(n*phi_dot).

    Parameters
    ----------
    phi_dot : float
        Flapping rate, rad/s.
    smooth_n : float
        0 for the exact absolute value; n > 0 for the paper's smoothing
        (n = 50 in section IV).
    """
    if smooth_n > 0.0:
        return phi_dot * TWO_OVER_PI * atan(smooth_n * phi_dot)
    return abs(phi_dot)


def plant_accelerations(w, phi_dot, tau, kd1, kL, kd2, kd3, g=G, smooth_n=0.0):
    """Right-hand side of the two dynamic equations of the plant.

    Parameters
    ----------
    w : float
        Vertical velocity, m/s (positive downward).
    phi_dot : float
        Flapping rate, rad/s.
    tau : float
        Flapping input divided by I_F, rad/s^2.
    kd1 : float
        Body drag coefficient, 1/rad.
    kL : float
        Lift coefficient, m/rad^2.
    kd2 : float
        Wing drag coefficient, 1/rad.
    kd3 : float
        Body-wing coupling coefficient, 1/m.
    g : float
        Gravitational acceleration, m/s^2.
    smooth_n : float
        See :func:`abs_rate`.

    Returns
    -------
    (w_dot, phi_ddot) : tuple of float
        Vertical acceleration in m/s^2 and flapping acceleration in rad/s^2.
    """
    a = abs_rate(phi_dot, smooth_n)
    w_dot = g - kd1 * a * w - kL * phi_dot * phi_dot
    phi_ddot = -kd3 * w * phi_dot - kd2 * a * phi_dot + tau
    return w_dot, phi_ddot


def lift_to_weight(phi_dot, kL, g=G):
    """Instantaneous lift-to-weight ratio L/(m g) = kL*phi_dot^2/g (dimensionless)."""
    return kL * phi_dot * phi_dot / g


def harmonic_input(t, tau, bias, amp_sin, amp_cos, omega):
    """Actuation tau + bias + amp_sin*sin(omega*t) + amp_cos*cos(omega*t), rad/s^2.

    The plant's total input, over a co-simulation step (the harmonic wiring) and,
    in Model Exchange, at the instant t.
    """
    return tau + bias + amp_sin * sin(omega * t) + amp_cos * cos(omega * t)


def substep_count(h, max_substep):
    """Number of equal RK4 substeps of at most ``max_substep`` that cover a step ``h`` (both in s).

    inf when the ratio overflows (as the C twin gives), which any bound then refuses.
    """
    ratio = h / max_substep - 1e-9
    return max(1, ceil(ratio)) if isfinite(ratio) else ratio


def integrate_plant(state, t, h, actuation, coefficients, max_substep, g=G, smooth_n=0.0):
    """Advance the plant over [t, t+h] with classical RK4 on equal substeps.

    The actuation is evaluated at every RK4 stage from its exact shape over the
    step, so a harmonic input is integrated continuously, not sampled.

    Parameters
    ----------
    state : tuple of float
        (z, phi, w, phi_dot) at time t.
    t, h : float
        Start time and length of the step, s.
    actuation : tuple of float
        (tau, bias, amp_sin, amp_cos, omega) as in :func:`harmonic_input`.
    coefficients : tuple of float
        (kd1, kL, kd2, kd3).
    max_substep : float
        Upper bound on the RK4 substep, s.  The step is split into
        ceil(h/max_substep) equal substeps.

    Returns
    -------
    tuple of float
        (z, phi, w, phi_dot) at time t + h.

    Notes
    -----
    RK4 is fourth order; with substeps of 1e-4 s the local error per flapping
    period is far below the 0.1 % closed-loop tolerance for every species
    (the fastest, hoverfly at 160 Hz, gets 62 substeps per period).
    """
    kd1, kL, kd2, kd3 = coefficients
    tau, bias, s_amp, c_amp, omega = actuation
    offset = tau + bias
    n = substep_count(h, max_substep)
    hs = h / n
    half = 0.5 * hs
    z, phi, w, pd = state
    f0 = offset + s_amp * sin(omega * t) + c_amp * cos(omega * t)
    for i in range(n):
        ti = t + i * hs
        fm = offset + s_amp * sin(omega * (ti + half)) + c_amp * cos(omega * (ti + half))
        f1 = offset + s_amp * sin(omega * (ti + hs)) + c_amp * cos(omega * (ti + hs))
        a1, b1 = plant_accelerations(w, pd, f0, kd1, kL, kd2, kd3, g, smooth_n)
        w2, p2 = w + half * a1, pd + half * b1
        a2, b2 = plant_accelerations(w2, p2, fm, kd1, kL, kd2, kd3, g, smooth_n)
        w3, p3 = w + half * a2, pd + half * b2
        a3, b3 = plant_accelerations(w3, p3, fm, kd1, kL, kd2, kd3, g, smooth_n)
        w4, p4 = w + hs * a3, pd + hs * b3
        a4, b4 = plant_accelerations(w4, p4, f1, kd1, kL, kd2, kd3, g, smooth_n)
        sixth = hs / 6.0
        z += sixth * (w + 2.0 * w2 + 2.0 * w3 + w4)
        phi += sixth * (pd + 2.0 * p2 + 2.0 * p3 + p4)
        w += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        pd += sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        f0 = f1
    return z, phi, w, pd


# --- Extremum-seeking controller (paper eq. 4-5, docs/conventions.md) ---
#
# The paper's loop is tau_hat' = K*J*a*Omega*cos(Omega*t).  The classical ES
# structure (Krstic & Wang 2000; MATLAB's Extremum Seeking Control block) adds,
# each off at 0 (the default, which is the paper's loop exactly):
#   washout   eta' = omega_h*(J - eta), and J - eta is demodulated instead of J;
#   low-pass  xi'  = omega_l*((J - eta)*a*Omega*cos(Omega*t + phase) - xi), tau_hat' = K*xi;
#   phase     of the demodulation relative to the dither.

ES_OBJECTIVES = ("z2", "wdot2", "external")
"""The ES objectives by name; the EsController's Integer parameter ``objective`` is their code 1, 2, 3."""


def es_objective(kind, z, w_dot, external):
    """The measured objective J: z^2 (m^2), w_dot^2 (m^2/s^4) or an external value (``kind``: a name of
    :data:`ES_OBJECTIVES`)."""
    if kind == "z2":
        return z * z
    if kind == "wdot2":
        return w_dot * w_dot
    return external


def es_actuation(t, tau_hat, a, omega):
    """ES actuation tau = tau_hat + a*Omega*cos(Omega*t), rad/s^2."""
    return tau_hat + a * omega * cos(omega * t)


def es_rates(t, J, tau_hat, eta, xi, K, a, omega, omega_h=0.0, omega_l=0.0, phase=0.0):
    """(tau_hat', eta', xi') of the ES controller, in rad/s^3, J's unit per s and rad/s^3 per unit of K.

    ``omega_h`` and ``omega_l`` (rad/s) switch the washout and the low-pass on
    when > 0; ``phase`` (rad) shifts the demodulation.
    """
    eta_rate = omega_h * (J - eta) if omega_h > 0.0 else 0.0
    if omega_l > 0.0:
        demodulated = (J - eta) * a * omega * cos(omega * t + phase)
        return K * xi, eta_rate, omega_l * (demodulated - xi)
    return K * (J - eta) * a * omega * cos(omega * t + phase), eta_rate, 0.0


def es_step(t, h, tau_hat, eta, xi, J, K, a, omega, omega_h=0.0, omega_l=0.0, phase=0.0):
    """The ES controller over [t, t+h] with J held: its states at t+h and its actuation over the step.

    Returns ((tau_hat, eta, xi) at t + h, (bias, amp_sin, amp_cos)) with the
    actuation tau(s) = bias + amp_sin*sin(Omega*s) + amp_cos*cos(Omega*s), rad/s^2.

    The washout state is exact with J held; the demodulated J - eta is held at
    its mid-step value.  The rest is then exact: tau_hat integrates
    K*(J - eta)*a*Omega*cos(Omega*s + phase) in closed form, or with the
    low-pass the exact response of xi (a harmonic part and a decaying
    transient), whose transient alone enters the actuation at its mid-step
    value, the one part of tau that is not a sum of sin and cos.  With every
    option off this is the exact integral of the paper's tau_hat' with J held.
    """
    if omega_h > 0.0:
        eta_end = J + (eta - J) * exp(-omega_h * h)
        held = (J - eta) * exp(-0.5 * omega_h * h)
    else:
        eta_end, held = eta, J - eta
    theta0, theta1 = omega * t + phase, omega * (t + h) + phase
    if omega_l > 0.0:
        c = held * a * omega * omega_l / (omega_l * omega_l + omega * omega)
        xi_forced0 = c * (omega_l * cos(theta0) + omega * sin(theta0))
        xi_forced1 = c * (omega_l * cos(theta1) + omega * sin(theta1))
        P0 = c * (omega_l * sin(theta0) - omega * cos(theta0)) / omega  # P' = the forced xi
        P1 = c * (omega_l * sin(theta1) - omega * cos(theta1)) / omega
        transient = xi - xi_forced0
        xi_end = xi_forced1 + transient * exp(-omega_l * h)
        tau_hat_end = tau_hat + K * (P1 - P0) - K * transient * expm1(-omega_l * h) / omega_l
        scale = K * c / omega
        bias = tau_hat - K * P0 - K * transient * expm1(-0.5 * omega_l * h) / omega_l
        amp_sin = scale * (omega_l * cos(phase) + omega * sin(phase))
        amp_cos = a * omega + scale * (omega_l * sin(phase) - omega * cos(phase))
        return (tau_hat_end, eta_end, xi_end), (bias, amp_sin, amp_cos)
    gain = K * held * a
    tau_hat_end = tau_hat + gain * (sin(theta1) - sin(theta0))
    return (tau_hat_end, eta_end, xi), (tau_hat - gain * sin(theta0), gain * cos(phase), a * omega + gain * sin(phase))


def trim_rate_amplitude(kL, g=G):
    """Flapping-rate amplitude sqrt(2 g / kL) whose mean-square lift balances weight, rad/s.

    With phi_dot = A*sin(Omega*t), mean(kL*phi_dot^2) = kL*A^2/2 = g.  Used as the
    ES amplitude ``a`` with K = 0 for the open loop (docs/conventions.md).
    """
    return sqrt(2.0 * g / kL)


# --- PID on the flapping amplitude (paper section III.C, docs/conventions.md) ---

def pid_amplitude(e, integral, e_dot, kp, ki, kd, U0=0.0):
    """Flapping amplitude U = U0 + kp*e + ki*int(e) + kd*de/dt, N*m."""
    return U0 + kp * e + ki * integral + kd * e_dot


def pid_filtered_rate(e, e_filtered, omega_d):
    """de/dt through a first-order filter, omega_d*(e - e_filtered), m/s.

    The filter state follows e_filtered' = omega_d*(e - e_filtered) (omega_d in rad/s): the
    derivative of e seen through omega_d/(s + omega_d), the PID blocks' filtered derivative
    (e.g. Astrom & Hagglund, Advanced PID Control, 2006, section 3.3).
    """
    return omega_d * (e - e_filtered)


def pid_actuation(t, U, I_F, omega):
    """PID actuation (U/I_F)*cos(Omega*t), rad/s^2."""
    return U / I_F * cos(omega * t)


def all_finite(values):
    """True when every value of the iterable is a finite float."""
    return all(isfinite(v) for v in values)
