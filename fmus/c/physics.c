/*
 * physics.c: see physics.h.  Keep every expression in the order of
 * fmus/common/physics.py (and compile without floating-point contraction).
 */

#include <math.h>

#include "physics.h"

#define TWO_OVER_PI (2.0 / HV_PI)

int hv_finite(double x) { return x == x && x <= 1.7976931348623157e308 && x >= -1.7976931348623157e308; }

double hv_abs_rate(double phi_dot, double smooth_n)
{
    if (smooth_n > 0.0)
        return phi_dot * TWO_OVER_PI * atan(smooth_n * phi_dot);
    return fabs(phi_dot);
}

void hv_plant_accelerations(double w, double phi_dot, double tau, const HvCoefficients *k, double g,
                            double smooth_n, double *w_dot, double *phi_ddot)
{
    double a = hv_abs_rate(phi_dot, smooth_n);

    *w_dot = g - k->kd1 * a * w - k->kL * phi_dot * phi_dot;
    *phi_ddot = -k->kd3 * w * phi_dot - k->kd2 * a * phi_dot + tau;
}

double hv_lift_to_weight(double phi_dot, double kL, double g) { return kL * phi_dot * phi_dot / g; }

double hv_harmonic_input(double t, const HvActuation *u)
{
    return u->tau + u->bias + u->amp_sin * sin(u->omega * t) + u->amp_cos * cos(u->omega * t);
}

double hv_substep_count(double h, double max_substep)
{
    double n = ceil(h / max_substep - 1e-9);
    return n > 1.0 ? n : 1.0;
}

void hv_integrate_plant(double state[4], double t, double h, const HvActuation *u, const HvCoefficients *k,
                        double n, double g, double smooth_n)
{
    const double offset = u->tau + u->bias, s_amp = u->amp_sin, c_amp = u->amp_cos, omega = u->omega;
    const double hs = h / n, half = 0.5 * hs;
    double z = state[0], phi = state[1], w = state[2], pd = state[3];
    const double rate = u->tau_rate;
    double f0 = offset + s_amp * sin(omega * t) + c_amp * cos(omega * t);
    long i, count = (long)n;

    for (i = 0; i < count; i++) {
        double ti = t + (double)i * hs;
        double fm = offset + s_amp * sin(omega * (ti + half)) + c_amp * cos(omega * (ti + half));
        double f1 = offset + s_amp * sin(omega * (ti + hs)) + c_amp * cos(omega * (ti + hs));
        double a1, b1, a2, b2, a3, b3, a4, b4, w2, p2, w3, p3, w4, p4, sixth;

        if (rate != 0.0) { /* tau linear over the step; without a rate not even + 0.0 (bits as before) */
            fm += rate * (ti + half - t);
            f1 += rate * (ti + hs - t);
        }
        hv_plant_accelerations(w, pd, f0, k, g, smooth_n, &a1, &b1);
        w2 = w + half * a1;
        p2 = pd + half * b1;
        hv_plant_accelerations(w2, p2, fm, k, g, smooth_n, &a2, &b2);
        w3 = w + half * a2;
        p3 = pd + half * b2;
        hv_plant_accelerations(w3, p3, fm, k, g, smooth_n, &a3, &b3);
        w4 = w + hs * a3;
        p4 = pd + hs * b3;
        hv_plant_accelerations(w4, p4, f1, k, g, smooth_n, &a4, &b4);
        sixth = hs / 6.0;
        z += sixth * (w + 2.0 * w2 + 2.0 * w3 + w4);
        phi += sixth * (pd + 2.0 * p2 + 2.0 * p3 + p4);
        w += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        pd += sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        f0 = f1;
    }
    state[0] = z;
    state[1] = phi;
    state[2] = w;
    state[3] = pd;
}

double hv_es_objective(HvObjective kind, double z, double w_dot, double external)
{
    if (kind == HV_OBJECTIVE_Z2)
        return z * z;
    if (kind == HV_OBJECTIVE_WDOT2)
        return w_dot * w_dot;
    return external;
}

double hv_es_actuation(double t, double tau_hat, double a, double omega)
{
    return tau_hat + a * omega * cos(omega * t);
}

void hv_es_rates(double t, double J, double tau_hat, double eta, double xi, const HvEsGains *p, double rates[3])
{
    double eta_rate = p->omega_h > 0.0 ? p->omega_h * (J - eta) : 0.0;

    (void)tau_hat;
    if (p->omega_l > 0.0) {
        double demodulated = (J - eta) * p->a * p->omega * cos(p->omega * t + p->phase);
        rates[0] = p->K * xi;
        rates[1] = eta_rate;
        rates[2] = p->omega_l * (demodulated - xi);
        return;
    }
    rates[0] = p->K * (J - eta) * p->a * p->omega * cos(p->omega * t + p->phase);
    rates[1] = eta_rate;
    rates[2] = 0.0;
}

void hv_es_step(double t, double h, double states[3], double J, const HvEsGains *p, double actuation[3])
{
    const double tau_hat = states[0], eta = states[1], xi = states[2];
    const double K = p->K, a = p->a, omega = p->omega, omega_h = p->omega_h, omega_l = p->omega_l, phase = p->phase;
    double eta_end, held, theta0, theta1, gain;

    if (omega_h > 0.0) {
        eta_end = J + (eta - J) * exp(-omega_h * h);
        held = (J - eta) * exp(-0.5 * omega_h * h);
    } else {
        eta_end = eta;
        held = J - eta;
    }
    theta0 = omega * t + phase;
    theta1 = omega * (t + h) + phase;
    if (omega_l > 0.0) {
        double c = held * a * omega * omega_l / (omega_l * omega_l + omega * omega);
        double xi_forced0 = c * (omega_l * cos(theta0) + omega * sin(theta0));
        double xi_forced1 = c * (omega_l * cos(theta1) + omega * sin(theta1));
        double P0 = c * (omega_l * sin(theta0) - omega * cos(theta0)) / omega;
        double P1 = c * (omega_l * sin(theta1) - omega * cos(theta1)) / omega;
        double transient = xi - xi_forced0;
        double scale = K * c / omega;

        states[0] = tau_hat + K * (P1 - P0) - K * transient * expm1(-omega_l * h) / omega_l;
        states[1] = eta_end;
        states[2] = xi_forced1 + transient * exp(-omega_l * h);
        actuation[0] = tau_hat - K * P0 - K * transient * expm1(-0.5 * omega_l * h) / omega_l;
        actuation[1] = scale * (omega_l * cos(phase) + omega * sin(phase));
        actuation[2] = a * omega + scale * (omega_l * sin(phase) - omega * cos(phase));
        return;
    }
    gain = K * held * a;
    states[0] = tau_hat + gain * (sin(theta1) - sin(theta0));
    states[1] = eta_end;
    states[2] = xi;
    actuation[0] = tau_hat - gain * sin(theta0);
    actuation[1] = gain * cos(phase);
    actuation[2] = a * omega + gain * sin(phase);
}

double hv_pid_amplitude(double e, double integral, double e_dot, double kp, double ki, double kd, double U0)
{
    return U0 + kp * e + ki * integral + kd * e_dot;
}

double hv_pid_filtered_rate(double e, double e_filtered, double omega_d) { return omega_d * (e - e_filtered); }

double hv_pid_actuation(double t, double U, double I_F, double omega) { return U / I_F * cos(omega * t); }
