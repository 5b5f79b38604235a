/*
 * PidController.c: the native twin of PidController.py (the physics only;
 * the FMI plumbing is fmus/c/).  Equations in fmus/c/physics.c.
 */

#include "native.h"
#include "physics.h"

typedef struct {
    double omega;
    double e_history[2];   /* the last sampled errors, newest first */
    int n_history;
    double rate_previous;  /* the last measured z_dot (rate_input) */
    int has_rate_previous;
    double h_previous;     /* 0 before the first step */
} PidState;

const size_t hv_model_state_size = sizeof(PidState);

HvStatus hv_model_initialize(HvNative *m)
{
    PidState *p = (PidState *)m->internal;

    p->omega = 2.0 * HV_PI * REAL(m, f);
    REAL(m, e_integral) = 0.0;
    REAL(m, e_filtered) = REAL(m, z) - REAL(m, z_desired);
    p->n_history = 0;
    p->has_rate_previous = 0;
    p->h_previous = 0.0;
    return HV_OK;
}

/* e now and the local model e(t + s) ~ e + r*s + c*s^2/2 from the samples (PidController.py). */
static void error_polynomial(const HvNative *m, double *e, double *rate, double *c)
{
    const PidState *p = (const PidState *)m->internal;
    double h = p->h_previous, d1;

    *e = REAL(m, z) - REAL(m, z_desired);
    if (BOOLEAN(m, rate_input)) {
        *rate = REAL(m, z_dot);
        *c = p->has_rate_previous ? (*rate - p->rate_previous) / h : 0.0;
        return;
    }
    d1 = p->n_history > 0 ? (*e - p->e_history[0]) / h : 0.0;
    *c = p->n_history > 1 ? (d1 - (p->e_history[0] - p->e_history[1]) / h) / h : 0.0;
    *rate = d1 + 0.5 * *c * h;
}

/* Mean of e, int(e) and de/dt over a coming step of length h. */
static void means_over_step(const HvNative *m, double h, double *e_mean, double *integral_mean, double *rate_mean)
{
    double e, rate, c;

    error_polynomial(m, &e, &rate, &c);
    if (!BOOLEAN(m, extrapolate)) {
        *e_mean = e;
        *integral_mean = REAL(m, e_integral);
        *rate_mean = rate;
        return;
    }
    *e_mean = e + 0.5 * h * rate + c * h * h / 6.0;
    *integral_mean = REAL(m, e_integral) + 0.5 * h * e + h * h * rate / 6.0;
    *rate_mean = rate + 0.5 * c * h;
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    PidState *p = (PidState *)m->internal;
    double e_mean, integral_mean, rate_mean;

    (void)t;
    means_over_step(m, h, &e_mean, &integral_mean, &rate_mean);
    if (INPUT_RATE(m, z) != 0.0) /* z linear over the step (fmi2SetRealInputDerivatives): e's exact mean */
        e_mean = REAL(m, z) - REAL(m, z_desired) + INPUT_RATE(m, z) * (0.5 * h);
    REAL(m, e_integral) += h * e_mean;
    p->e_history[1] = p->e_history[0];
    p->e_history[0] = REAL(m, z) - REAL(m, z_desired);
    if (p->n_history < 2)
        p->n_history++;
    p->rate_previous = REAL(m, z_dot);
    p->has_rate_previous = 1;
    p->h_previous = h;
    return HV_OK;
}

static double amplitude(const HvNative *m, double e, double integral, double rate)
{
    return hv_pid_amplitude(e, integral, rate, REAL(m, kp), REAL(m, ki), REAL(m, kd), REAL(m, U0));
}

HvStatus hv_model_outputs(HvNative *m)
{
    PidState *p = (PidState *)m->internal;
    double e, rate, c, e_mean, integral_mean, rate_mean;

    if (m->type == HV_MODEL_EXCHANGE) { /* instantaneous: de/dt is z_dot, or the filtered derivative */
        e = REAL(m, z) - REAL(m, z_desired);
        rate = BOOLEAN(m, rate_input) ? REAL(m, z_dot) : hv_pid_filtered_rate(e, REAL(m, e_filtered), REAL(m, omega_d));
        REAL(m, e) = e;
        REAL(m, U) = amplitude(m, e, REAL(m, e_integral), rate);
        REAL(m, tau) = hv_pid_actuation(m->time, REAL(m, U), REAL(m, I_F), p->omega);
        REAL(m, tau_bias) = 0.0;
        REAL(m, tau_sin) = 0.0;
        REAL(m, tau_cos) = REAL(m, U) / REAL(m, I_F);
        return HV_OK;
    }
    error_polynomial(m, &e, &rate, &c);
    REAL(m, e) = REAL(m, e_filtered) = e;
    REAL(m, U) = amplitude(m, e, REAL(m, e_integral), rate);
    REAL(m, tau) = hv_pid_actuation(m->time, REAL(m, U), REAL(m, I_F), p->omega);
    means_over_step(m, p->h_previous, &e_mean, &integral_mean, &rate_mean);
    REAL(m, tau_bias) = 0.0;
    REAL(m, tau_sin) = 0.0;
    REAL(m, tau_cos) = amplitude(m, e_mean, integral_mean, rate_mean) / REAL(m, I_F);
    return HV_OK;
}

void hv_model_derivatives(HvNative *m, double dx[])
{
    double e = REAL(m, z) - REAL(m, z_desired);

    dx[0] = e; /* d/dt int(e) = e */
    dx[1] = hv_pid_filtered_rate(e, REAL(m, e_filtered), REAL(m, omega_d));
}

/* The derivative the table declares: d(e_integral)/dt = e = z - z_desired at m->time. */
HvStatus hv_model_output_derivative(HvNative *m, HvValueReference vr, int order, double *value)
{
    (void)vr;
    (void)order;
    *value = REAL(m, z) - REAL(m, z_desired);
    return HV_OK;
}
