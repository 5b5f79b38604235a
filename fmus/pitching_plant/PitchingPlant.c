/*
 * PitchingPlant.c: the native twin of PitchingPlant.py and of fmus/common/pitching.py (the
 * physics only; the FMI plumbing is fmus/c/).  Each function has the operations of its Python
 * twin in the same order, so both kinds compute the same numbers.  With pitch_free false the
 * plant is FlappingPlant's hv_integrate_plant, and theta, q and u stay 0.
 */

#include <math.h>

#include "native.h"
#include "physics.h"

typedef struct {
    double omega;
    HvCoefficients k;
    double tan_alpha, kx, l_lift; /* pitching.derived_coefficients */
    double h, mass_over_Iy;
} PlantState;

const size_t hv_model_state_size = sizeof(PlantState);

/* pitching.pitching_accelerations: y = (x, z, phi, theta, u, w, phi_dot, q), dy = its rates. */
static void rates(const double y[8], double tau, double stroke_mean, const PlantState *p, double g,
                  double smooth_n, double dy[8])
{
    double theta = y[3], u = y[4], w = y[5], pd = y[6], q = y[7];
    double c = cos(theta), s = sin(theta);
    double u_h = u * c - w * s - p->h * q, w_h = u * s + w * c;
    double a = hv_abs_rate(pd, smooth_n);
    double x_force = -p->k.kL * p->tan_alpha * pd * a - p->kx * a * u_h;
    double z_force = -p->k.kL * pd * pd - p->k.kd1 * a * w_h;
    double moment = -p->h * x_force - p->l_lift * sin(stroke_mean) * z_force;

    dy[0] = u;
    dy[1] = w;
    dy[2] = pd;
    dy[3] = q;
    dy[4] = x_force * c + z_force * s;
    dy[5] = g - x_force * s + z_force * c;
    dy[6] = -p->k.kd3 * w_h * pd - p->k.kd2 * a * pd - 2.0 * p->k.kd2 / p->l_lift * a * u_h + tau;
    dy[7] = p->mass_over_Iy * moment;
}

/* pitching.integrate_pitching */
static void integrate_pitching(double y[8], double t, double h_step, const HvActuation *act, double stroke_mean,
                               const PlantState *p, double n, double g, double smooth_n)
{
    double hs = h_step / n, half = 0.5 * hs, sixth, ti, f0, fm, f1;
    double k1[8], k2[8], k3[8], k4[8], tmp[8];
    double i;
    int j;

    for (i = 0; i < n; i++) {
        ti = t + i * hs;
        f0 = hv_harmonic_input(ti, act);
        fm = hv_harmonic_input(ti + half, act);
        f1 = hv_harmonic_input(ti + hs, act);
        rates(y, f0, stroke_mean, p, g, smooth_n, k1);
        for (j = 0; j < 8; j++)
            tmp[j] = y[j] + half * k1[j];
        rates(tmp, fm, stroke_mean, p, g, smooth_n, k2);
        for (j = 0; j < 8; j++)
            tmp[j] = y[j] + half * k2[j];
        rates(tmp, fm, stroke_mean, p, g, smooth_n, k3);
        for (j = 0; j < 8; j++)
            tmp[j] = y[j] + hs * k3[j];
        rates(tmp, f1, stroke_mean, p, g, smooth_n, k4);
        sixth = hs / 6.0;
        for (j = 0; j < 8; j++)
            y[j] = y[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

HvStatus hv_model_initialize(HvNative *m)
{
    PlantState *p = (PlantState *)m->internal;

    REAL(m, x) = 0.0;
    REAL(m, z) = REAL(m, z0);
    REAL(m, phi) = REAL(m, phi0);
    REAL(m, w) = REAL(m, w0);
    REAL(m, phi_dot) = REAL(m, phi_dot0);
    REAL(m, u) = BOOLEAN(m, pitch_free) ? REAL(m, u0) : 0.0;
    REAL(m, theta) = BOOLEAN(m, pitch_free) ? REAL(m, theta0) : 0.0;
    REAL(m, q) = BOOLEAN(m, pitch_free) ? REAL(m, q0) : 0.0;
    p->omega = 2.0 * HV_PI * REAL(m, f);
    p->k.kd1 = REAL(m, kd1);
    p->k.kL = REAL(m, kL);
    p->k.kd2 = REAL(m, kd2);
    p->k.kd3 = REAL(m, kd3);
    p->tan_alpha = REAL(m, tan_alpha);
    p->kx = REAL(m, kx);
    p->l_lift = REAL(m, l_lift);
    p->h = REAL(m, h);
    p->mass_over_Iy = REAL(m, m_over_I_y);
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
    u.tau_rate = 0.0; /* tau is held: the table declares no input derivative */
    return u;
}

static void load(const HvNative *m, double y[8])
{
    y[0] = REAL(m, x);
    y[1] = REAL(m, z);
    y[2] = REAL(m, phi);
    y[3] = REAL(m, theta);
    y[4] = REAL(m, u);
    y[5] = REAL(m, w);
    y[6] = REAL(m, phi_dot);
    y[7] = REAL(m, q);
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    PlantState *p = (PlantState *)m->internal;
    double n = hv_substep_count(h, REAL(m, max_substep)), state[4], y[8];
    HvActuation u = actuation(m);

    if (n > HV_MAX_SUBSTEPS)
        return hv_step_too_long(m->front, "a step of %.9g s needs %.0f RK4 substeps of at most max_substep = %.9g s; "
                            "at most %.0f are allowed per step", h, n, REAL(m, max_substep), HV_MAX_SUBSTEPS);
    if (!BOOLEAN(m, pitch_free)) {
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
    load(m, y);
    integrate_pitching(y, t, h, &u, REAL(m, stroke_mean), p, n, REAL(m, g), REAL(m, smooth_n));
    REAL(m, x) = y[0];
    REAL(m, z) = y[1];
    REAL(m, phi) = y[2];
    REAL(m, theta) = y[3];
    REAL(m, u) = y[4];
    REAL(m, w) = y[5];
    REAL(m, phi_dot) = y[6];
    REAL(m, q) = y[7];
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    PlantState *p = (PlantState *)m->internal;
    double phi_ddot, y[8], dy[8];

    if (BOOLEAN(m, pitch_free)) {
        load(m, y);
        rates(y, 0.0, REAL(m, stroke_mean), p, REAL(m, g), REAL(m, smooth_n), dy);
        REAL(m, w_dot) = dy[5];
    } else {
        hv_plant_accelerations(REAL(m, w), REAL(m, phi_dot), 0.0, &p->k, REAL(m, g), REAL(m, smooth_n),
                               &REAL(m, w_dot), &phi_ddot);
    }
    REAL(m, lift_to_weight) = hv_lift_to_weight(REAL(m, phi_dot), REAL(m, kL), REAL(m, g));
    return HV_OK;
}

/* Model Exchange: states (x, z, phi, theta, u, w, phi_dot, q); the inputs' instantaneous sum drives the flapping. */
void hv_model_derivatives(HvNative *m, double dx[])
{
    PlantState *p = (PlantState *)m->internal;
    HvActuation u = actuation(m);
    double y[8];

    if (!BOOLEAN(m, pitch_free)) {
        dx[0] = 0.0;
        dx[1] = REAL(m, w);
        dx[2] = REAL(m, phi_dot);
        dx[3] = 0.0;
        dx[4] = 0.0;
        hv_plant_accelerations(REAL(m, w), REAL(m, phi_dot), hv_harmonic_input(m->time, &u), &p->k, REAL(m, g),
                               REAL(m, smooth_n), &dx[5], &dx[6]);
        dx[7] = 0.0;
        return;
    }
    load(m, y);
    rates(y, hv_harmonic_input(m->time, &u), REAL(m, stroke_mean), p, REAL(m, g), REAL(m, smooth_n), dx);
}

/* The derivatives the table declares, all first ones of a state whose rate is a state:
   dx/dt = u, dz/dt = w, dtheta/dt = q, dphi/dt = phi_dot. */
HvStatus hv_model_output_derivative(HvNative *m, HvValueReference vr, int order, double *value)
{
    (void)order;
    *value = vr == VR_x ? REAL(m, u) : vr == VR_z ? REAL(m, w) : vr == VR_theta ? REAL(m, q) : REAL(m, phi_dot);
    return HV_OK;
}
