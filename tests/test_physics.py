"""The equations in fmus/common/physics.py against hand-computed values."""

from math import cos, pi, sin, sqrt

import pytest
from scipy.integrate import quad, solve_ivp

from hoverfmu.fmus.common import physics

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


ES = dict(K=1e4, a=180.0, omega=2 * pi * 26.3)


def _actuation_at(s, actuation, omega):
    bias, s_amp, c_amp = actuation
    return bias + s_amp * sin(omega * s) + c_amp * cos(omega * s)


def test_es_step_without_filters_is_the_exact_integral_with_j_held():
    t0, h, tau_hat, J = 0.3, 0.002, 12.0, 0.004
    (tau_end, eta, xi), actuation = physics.es_step(t0, h, tau_hat, 0.0, 0.0, J, **ES)
    rate = lambda t: physics.es_rates(t, J, 0.0, 0.0, 0.0, **ES)[0]  # noqa: E731
    assert tau_end - tau_hat == pytest.approx(quad(rate, t0, t0 + h, epsabs=1e-13)[0], rel=1e-10)
    assert (eta, xi) == (0.0, 0.0)
    for s in (t0, t0 + h / 3, t0 + h):  # the harmonic outputs are the actuation over the whole step
        (tau_s, _, _), _ = physics.es_step(t0, s - t0, tau_hat, 0.0, 0.0, J, **ES)
        exact = physics.es_actuation(s, tau_s, ES["a"], ES["omega"])
        assert _actuation_at(s, actuation, ES["omega"]) == pytest.approx(exact, rel=1e-12)


def _filters_ode(t0, h, state, J, held, omega_h, omega_l, phase):
    """The controller's ODEs with J held and J - eta held at ``held``, by DOP853."""
    def rhs(t, y):
        demodulated = held * ES["a"] * ES["omega"] * cos(ES["omega"] * t + phase)
        return [ES["K"] * y[2], omega_h * (J - y[1]), omega_l * (demodulated - y[2])]
    return solve_ivp(rhs, (t0, t0 + h), state, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)


def test_es_step_with_washout_low_pass_and_phase_is_exact_for_its_held_signal():
    from math import exp

    t0, h, state, J = 0.7, 0.004, (3.0, 0.001, 0.5), 0.003
    omega_h, omega_l, phase = 20.0, 300.0, 0.4
    (tau_end, eta_end, xi_end), actuation = physics.es_step(t0, h, *state, J, **ES, omega_h=omega_h,
                                                            omega_l=omega_l, phase=phase)
    held = (J - state[1]) * exp(-0.5 * omega_h * h)
    ode = _filters_ode(t0, h, state, J, held, omega_h, omega_l, phase)
    assert [tau_end, eta_end, xi_end] == pytest.approx(list(ode.y[:, -1]), rel=1e-9, abs=1e-12)
    # at mid-step the one part that is not a sum of sin and cos sits at its own value: exact there
    mid = t0 + h / 2
    exact = physics.es_actuation(mid, ode.sol(mid)[0], ES["a"], ES["omega"])
    assert _actuation_at(mid, actuation, ES["omega"]) == pytest.approx(exact, rel=1e-9)


def test_es_step_converges_to_the_filtered_loop_at_second_order():
    """Many short steps against the ODE where eta is not held: the error falls as h^2."""
    omega_h, omega_l, phase, J = 40.0, 200.0, 0.3, 0.002

    def stepped(h, t_end=0.2):
        states, t = (1.0, 0.0, 0.0), 0.0
        for _ in range(round(t_end / h)):
            states, _ = physics.es_step(t, h, *states, J, **ES, omega_h=omega_h, omega_l=omega_l, phase=phase)
            t += h
        return states[0]

    def rhs(t, y):
        rates = physics.es_rates(t, J, *y, **ES, omega_h=omega_h, omega_l=omega_l, phase=phase)
        return list(rates)
    exact = solve_ivp(rhs, (0, 0.2), [1.0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-13).y[0, -1]
    errors = [abs(stepped(h) - exact) for h in (4e-3, 2e-3)]
    assert 3.0 < errors[0] / errors[1] < 5.0


def test_pid_law():
    assert physics.pid_amplitude(0.1, 0.5, -0.2, 2.0, 3.0, 4.0, 0.01) == pytest.approx(0.01 + 0.2 + 1.5 - 0.8)
    assert physics.pid_actuation(0.0, 2e-3, 1e-7, 1.0) == pytest.approx(2e4)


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
