/*
 * LightSensor.c: the native twin of LightSensor.py.  light_intensity is
 * fmus/common/light.py's law with the operations in the same order, so that
 * both kinds give the same bits (tests/test_light.py): the softened inverse
 * square I = P/(4*pi*((z - z_light)^2 + r0^2)), W/m^2.  No state.
 */

#include "native.h"
#include "physics.h"

const size_t hv_model_state_size = 0;

static double light_intensity(double z, double z_light, double power, double r0)
{
    double d = z - z_light;
    return power / (4.0 * HV_PI * (d * d + r0 * r0));
}

HvStatus hv_model_initialize(HvNative *m)
{
    (void)m;
    return HV_OK;
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    (void)m;
    (void)t;
    (void)h;
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    REAL(m, intensity) = light_intensity(REAL(m, z), REAL(m, z_light), REAL(m, P), REAL(m, r0));
    return HV_OK;
}

void hv_model_derivatives(HvNative *m, double dx[])
{
    (void)m;
    (void)dx; /* no continuous state */
}
