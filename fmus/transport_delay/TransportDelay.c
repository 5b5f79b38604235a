/*
 * TransportDelay.c: the native twin of TransportDelay.py; the algorithm is
 * fmus/common/blocks.py's delayed_value and commit_sample, step for step.
 * The samples (t_i, u_i) at earlier communication points are m->samples.
 */

#include "native.h"

const size_t hv_model_state_size = 0;

HvStatus hv_model_initialize(HvNative *m)
{
    (void)m;
    return HV_OK;
}

/* u(t - delay) from the stored samples and the current value u = u(t). */
static double delayed_value(const HvNative *m, double t, double u, double delay)
{
    size_t n = HV_SAMPLE_COUNT(m), i;
    double s;

    if (delay == 0.0 || n == 0)
        return u;
    s = t - delay;
    if (s <= HV_SAMPLE_T(m, 0))
        return HV_SAMPLE_U(m, 0);
    for (i = 0; i < n; i++) {
        double t1 = i + 1 < n ? HV_SAMPLE_T(m, i + 1) : t, u1 = i + 1 < n ? HV_SAMPLE_U(m, i + 1) : u;
        if (s < t1) {
            double t0 = HV_SAMPLE_T(m, i), u0 = HV_SAMPLE_U(m, i);
            return u0 + (s - t0) / (t1 - t0) * (u1 - u0);
        }
    }
    return u;
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    double delay = REAL(m, delay), cut = t - delay;
    size_t drop = 0;

    if (!hv_samples_push(m, t, REAL(m, u)))
        return hv_log_error(m->front, "out of memory for the delay's samples");
    while (drop + 1 < HV_SAMPLE_COUNT(m) && HV_SAMPLE_T(m, drop + 1) <= cut)
        drop++;
    if (drop)
        hv_samples_drop(m, drop);
    if (HV_SAMPLE_COUNT(m) > HV_MAX_DELAY_SAMPLES)
        return hv_log_error(m->front, "a delay of %.9g s at steps of %.9g s needs more than %d stored samples",
                            delay, h, HV_MAX_DELAY_SAMPLES);
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    REAL(m, y) = delayed_value(m, m->time, REAL(m, u), REAL(m, delay));
    return HV_OK;
}

void hv_model_derivatives(HvNative *m, double dx[])
{
    (void)m;
    (void)dx; /* no continuous state */
}
