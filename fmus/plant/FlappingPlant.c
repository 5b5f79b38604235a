/*
 * FlappingPlant.c: the native twin of FlappingPlant.py (the physics only;
 * the FMI plumbing is fmus/c/).  Equations in fmus/c/physics.c.
 */

#include "native.h"
#include "physics.h"

typedef struct {
    double omega;
    HvCoefficients k;
} PlantState;

const size_t hv_model_state_size = sizeof(PlantState);

HvStatus hv_model_initialize(HvNative *m)
{
    PlantState *p = (PlantState *)m->internal;

    REAL(m, z) = REAL(m, z0);
    REAL(m, phi) = REAL(m, phi0);
    REAL(m, w) = REAL(m, w0);
    REAL(m, phi_dot) = REAL(m, phi_dot0);
    p->omega = 2.0 * HV_PI * REAL(m, f);
    p->k.kd1 = REAL(m, kd1);
    p->k.kL = REAL(m, kL);
    p->k.kd2 = REAL(m, kd2);
    p->k.kd3 = REAL(m, kd3);
    return HV_OK;
}

static HvActuation actuation(const HvNative *m)
{
    HvActuation u;

    u.tau = REAL(m, tau);
    u.bias = REAL(m, tau_bias);
    u.amp_sin = REAL(m, tau_sin);
    u.amp_cos = REAL(m, tau_cos);
    u.omega = ((const PlantState *)m->internal)->omega;
    u.tau_rate = INPUT_RATE(m, tau);
    return u;
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    PlantState *p = (PlantState *)m->internal;
    double n = hv_substep_count(h, REAL(m, max_substep)), state[4];
    HvActuation u = actuation(m);

    if (n > HV_MAX_SUBSTEPS)
        return hv_step_too_long(m->front, "a step of %.9g s needs %.0f RK4 substeps of at most max_substep = %.9g s; "
                            "at most %.0f are allowed per step", h, n, REAL(m, max_substep), HV_MAX_SUBSTEPS);
    state[0] = REAL(m, z);
    state[1] = REAL(m, phi);
    state[2] = REAL(m, w);
    state[3] = REAL(m, phi_dot);
    hv_integrate_plant(state, t, h, &u, &p->k, n, REAL(m, g), REAL(m, smooth_n));
    REAL(m, z) = state[0];
    REAL(m, phi) = state[1];
    REAL(m, w) = state[2];
    REAL(m, phi_dot) = state[3];
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    PlantState *p = (PlantState *)m->internal;
    double phi_ddot;

    hv_plant_accelerations(REAL(m, w), REAL(m, phi_dot), 0.0, &p->k, REAL(m, g), REAL(m, smooth_n),
                           &REAL(m, w_dot), &phi_ddot);
    REAL(m, lift_to_weight) = hv_lift_to_weight(REAL(m, phi_dot), REAL(m, kL), REAL(m, g));
    return HV_OK;
}

/* The derivatives the table declares: dz/dt = w, d2z/dt2 = dw/dt = w_dot (which no input changes),
   dphi/dt = phi_dot; hv_model_outputs has computed w_dot at m->time. */
HvStatus hv_model_output_derivative(HvNative *m, HvValueReference vr, int order, double *value)
{
    if (vr == VR_z)
        *value = order == 1 ? REAL(m, w) : REAL(m, w_dot);
    else if (vr == VR_w)
        *value = REAL(m, w_dot);
    else
        *value = REAL(m, phi_dot); /* VR_phi */
    return HV_OK;
}

/* Model Exchange: the inputs' instantaneous sum drives the flapping. */
void hv_model_derivatives(HvNative *m, double dx[])
{
    PlantState *p = (PlantState *)m->internal;
    HvActuation u = actuation(m);

    dx[0] = REAL(m, w);
    dx[1] = REAL(m, phi_dot);
    hv_plant_accelerations(REAL(m, w), REAL(m, phi_dot), hv_harmonic_input(m->time, &u), &p->k, REAL(m, g),
                           REAL(m, smooth_n), &dx[2], &dx[3]);
}
