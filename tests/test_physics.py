"""The equations in fmus/common/physics.py against hand-computed values."""

from math import cos, pi, sin, sqrt

import pytest
from scipy.integrate import quad, solve_ivp

from fmus.common import physics

# hawkmoth, authors' code values
KD1, KL, KD2, KD3 = 0.0353739, 0.000621676, 0.33915, 16.5766


def test_accelerations_by_hand():
    # w = 0.2, phi_dot = 100, tau = 500:
    # w' = 9.81 - 0.0353739*100*0.2 - 0.000621676*1e4 = 9.81 - 0.707478 - 6.21676
    # phi_dot' = -16.5766*0.2*100 - 0.33915*100*100 + 500 = -331.532 - 3391.5 + 500
    w_dot, phi_ddot = physics.plant_accelerations(0.2, 100.0, 500.0, KD1, KL, KD2, KD3)
    assert w_dot == pytest.approx(2.885762, abs=1e-12)
    assert phi_ddot == pytest.approx(-3223.032, abs=1e-9)


def test_negative_rate_uses_absolute_value():
    # phi_dot = -50: |phi_dot| = 50; w' = 9.81 - kd1*50*0 - kL*2500; phi_dot' = +kd2*50*50 (drag opposes motion)
    w_dot, phi_ddot = physics.plant_accelerations(0.0, -50.0, 0.0, KD1, KL, KD2, KD3)
    assert w_dot == pytest.approx(9.81 - KL * 2500, abs=1e-12)
    assert phi_ddot == pytest.approx(KD2 * 2500, abs=1e-9)


def test_smoothing_approaches_absolute_value():
    # (2/pi)*atan(50*10) = 0.998727 -> |10| ~ 9.98727
    assert physics.abs_rate(10.0, 50.0) == pytest.approx(10.0 * 2 / pi * 1.5687963, rel=1e-6)
    assert physics.abs_rate(-3.0, 0.0) == 3.0


def test_lift_to_weight_at_trim():
    amplitude = physics.trim_rate_amplitude(KL)
    assert amplitude == pytest.approx(sqrt(2 * 9.81 / KL))
    # mean of kL*(A sin)^2/g over a period is 1
    mean = quad(lambda t: physics.lift_to_weight(amplitude * sin(t), KL), 0, 2 * pi)[0] / (2 * pi)
    assert mean == pytest.approx(1.0, rel=1e-12)


def test_es_harmonics_describe_the_exact_actuation():
    t0, h, tau_hat, J, K, a, omega = 0.3, 0.002, 12.0, 0.004, 1e4, 180.0, 2 * pi * 26.3
    bias, s_amp, c_amp = physics.es_harmonics(t0, tau_hat, J, K, a, omega)
    for s in (t0, t0 + h / 3, t0 + h):
        exact = physics.es_torque(s, physics.es_tau_hat_step(t0, s - t0, tau_hat, J, K, a, omega), a, omega)
        assert bias + s_amp * sin(omega * s) + c_amp * cos(omega * s) == pytest.approx(exact, rel=1e-12)


def test_tau_hat_step_is_the_integral_of_its_rate():
    t0, h, J, K, a, omega = 1.1, 0.004, 0.01, 1e4, 180.0, 2 * pi * 26.3
    integral = quad(lambda t: physics.es_tau_hat_rate(t, J, K, a, omega), t0, t0 + h, epsabs=1e-13)[0]
    assert physics.es_tau_hat_step(t0, h, 5.0, J, K, a, omega) - 5.0 == pytest.approx(integral, rel=1e-10)


def test_pid_law():
    assert physics.pid_amplitude(0.1, 0.5, -0.2, 2.0, 3.0, 4.0, 0.01) == pytest.approx(0.01 + 0.2 + 1.5 - 0.8)
    assert physics.pid_torque(0.0, 2e-3, 1e-7, 1.0) == pytest.approx(2e4)


def _scipy_plant(state, t, h, actuation, coefficients):
    tau, bias, s_amp, c_amp, omega = actuation

    def rhs(time, y):
        force = physics.harmonic_input(time, tau, bias, s_amp, c_amp, omega)
        w_dot, phi_ddot = physics.plant_accelerations(y[2], y[3], force, *coefficients)
        return [y[2], y[3], w_dot, phi_ddot]
    return solve_ivp(rhs, (t, t + h), state, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]


def test_rk4_matches_scipy_and_is_fourth_order():
    state, t, h = (0.0, 0.0, 0.2, 0.0), 0.0, 0.04
    actuation = (0.0, 50.0, 0.0, 180.0 * 2 * pi * 26.3, 2 * pi * 26.3)
    exact = _scipy_plant(state, t, h, actuation, (KD1, KL, KD2, KD3))
    errors = []
    for substep in (1e-3, 5e-4):
        y = physics.integrate_plant(state, t, h, actuation, (KD1, KL, KD2, KD3), substep)
        errors.append(abs(y[3] - exact[3]))
    assert errors[1] < 2e-3
    # halving the substep divides the error by ~2^4 = 16 for a 4th-order method
    assert 10 < errors[0] / errors[1] < 24


def test_free_fall_is_exact():
    # no flapping: phi_dot stays 0, w' = g, z = w0 t + g t^2/2
    z, phi, w, pd = physics.integrate_plant((0.0, 0.0, 0.2, 0.0), 0.0, 0.5, (0, 0, 0, 0, 1.0),
                                            (KD1, KL, KD2, KD3), 1e-4)
    assert z == pytest.approx(0.2 * 0.5 + 0.5 * 9.81 * 0.25, abs=1e-12)
    assert w == pytest.approx(0.2 + 9.81 * 0.5, abs=1e-12)
    assert pd == 0.0
