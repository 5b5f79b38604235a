/*
 * EsController.c: the native twin of EsController.py (the physics only;
 * the FMI plumbing is fmus/c/).  Equations in fmus/c/physics.c.
 */

#include <math.h>

#include "native.h"
#include "physics.h"

typedef struct {
    HvObjective objective;
    HvEsGains gains;
    double J_previous, h_previous;
    int has_previous; /* J_previous and h_previous hold the last step's */
} EsState;

const size_t hv_model_state_size = sizeof(EsState);

HvStatus hv_model_initialize(HvNative *m)
{
    EsState *p = (EsState *)m->internal;

    REAL(m, tau_hat) = REAL(m, tau_hat0);
    REAL(m, eta) = 0.0;
    REAL(m, xi) = 0.0;
    p->objective = INTEGER(m, objective) == 1 ? HV_OBJECTIVE_Z2
                   : INTEGER(m, objective) == 2 ? HV_OBJECTIVE_WDOT2 : HV_OBJECTIVE_EXTERNAL; /* the codes 1..3 */
    p->gains.K = REAL(m, K);
    p->gains.a = REAL(m, a);
    p->gains.omega = 2.0 * HV_PI * REAL(m, f);
    p->gains.omega_h = REAL(m, omega_h);
    p->gains.omega_l = REAL(m, omega_l);
    p->gains.phase = REAL(m, phase);
    p->has_previous = 0;
    return HV_OK;
}

static HvStatus measured_objective(HvNative *m, double *J)
{
    char text[40];

    *J = hv_es_objective(((EsState *)m->internal)->objective, REAL(m, z), REAL(m, w_dot), REAL(m, J_in));
    if (!hv_finite(*J))
        return hv_log_error(m->front, "J = %s is not finite", hv_short_real(*J, text, sizeof text));
    return HV_OK;
}

/* J held over a step of length h: at the inputs' mid-step values when their derivatives are set
   (fmi2SetRealInputDerivatives: z, w_dot and J_in linear over the step), else the last sample, or its
   mid-step extrapolation. */
static double step_objective(const HvNative *m, double J, double h)
{
    const EsState *p = (const EsState *)m->internal;

    if (INPUT_RATE(m, z) != 0.0 || INPUT_RATE(m, w_dot) != 0.0 || INPUT_RATE(m, J_in) != 0.0)
        return hv_es_objective(p->objective, REAL(m, z) + INPUT_RATE(m, z) * (0.5 * h),
                               REAL(m, w_dot) + INPUT_RATE(m, w_dot) * (0.5 * h),
                               REAL(m, J_in) + INPUT_RATE(m, J_in) * (0.5 * h));
    if (!BOOLEAN(m, extrapolate) || !p->has_previous)
        return J;
    return J + (J - p->J_previous) * 0.5 * h / p->h_previous;
}

static void es_states(const HvNative *m, double states[3])
{
    states[0] = REAL(m, tau_hat);
    states[1] = REAL(m, eta);
    states[2] = REAL(m, xi);
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    EsState *p = (EsState *)m->internal;
    double J, states[3], actuation[3];
    HvStatus status = measured_objective(m, &J);

    if (status != HV_OK)
        return status;
    es_states(m, states);
    hv_es_step(t, h, states, step_objective(m, J, h), &p->gains, actuation);
    REAL(m, tau_hat) = states[0];
    REAL(m, eta) = states[1];
    REAL(m, xi) = states[2];
    p->J_previous = J;
    p->h_previous = h;
    p->has_previous = 1;
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    EsState *p = (EsState *)m->internal;
    double J, states[3], actuation[3], t = m->time;
    HvStatus status = measured_objective(m, &J);

    if (status != HV_OK)
        return status;
    REAL(m, J) = J;
    REAL(m, tau) = hv_es_actuation(t, REAL(m, tau_hat), p->gains.a, p->gains.omega);
    if (m->type == HV_MODEL_EXCHANGE) { /* the instantaneous actuation */
        REAL(m, tau_bias) = REAL(m, tau_hat);
        REAL(m, tau_sin) = 0.0;
        REAL(m, tau_cos) = p->gains.a * p->gains.omega;
        return HV_OK;
    }
    /* The coming step is assumed as long as the last one (fixed-step masters). */
    es_states(m, states);
    {
        double h = p->has_previous ? p->h_previous : 0.0;
        hv_es_step(t, h, states, step_objective(m, J, h), &p->gains, actuation);
    }
    REAL(m, tau_bias) = actuation[0];
    REAL(m, tau_sin) = actuation[1];
    REAL(m, tau_cos) = actuation[2];
    return HV_OK;
}

void hv_model_derivatives(HvNative *m, double dx[])
{
    EsState *p = (EsState *)m->internal;
    double J = hv_es_objective(p->objective, REAL(m, z), REAL(m, w_dot), REAL(m, J_in));

    hv_es_rates(m->time, J, REAL(m, tau_hat), REAL(m, eta), REAL(m, xi), &p->gains, dx);
}

/* The derivatives the table declares, of the model's equations at m->time with J measured now:
   d(tau_hat)/dt = the integrator's rate (hv_es_rates), d(tau)/dt = d(tau_hat)/dt - a*Omega^2*sin(Omega*t). */
HvStatus hv_model_output_derivative(HvNative *m, HvValueReference vr, int order, double *value)
{
    EsState *p = (EsState *)m->internal;
    double J, rates[3];
    HvStatus status = measured_objective(m, &J);

    (void)order;
    if (status != HV_OK)
        return status;
    hv_es_rates(m->time, J, REAL(m, tau_hat), REAL(m, eta), REAL(m, xi), &p->gains, rates);
    *value = vr == VR_tau_hat ? rates[0]
             : rates[0] - p->gains.a * p->gains.omega * p->gains.omega * sin(p->gains.omega * m->time);
    return HV_OK;
}
