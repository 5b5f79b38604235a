/*
 * physics.h: the equations of fmus/common/physics.py in C, for the native FMUs.
 *
 * Each function is the twin of the Python function of the same name, with the
 * operations in the same order, so that both kinds of FMU compute the same
 * numbers (tests/test_native.py runs them side by side: the same trajectory
 * to 1e-10 relative over 1 s, every species, controller and objective).
 * Units as there: rad/s^2 for every flapping input (torque / I_F).
 */

#ifndef HOVERFMU_PHYSICS_H
#define HOVERFMU_PHYSICS_H
#include "visibility.h"

#define HV_PI 3.141592653589793 /* math.pi */

typedef struct {
    double kd1, kL, kd2, kd3;
} HvCoefficients;

typedef struct {
    double tau, bias, amp_sin, amp_cos, omega; /* tau + bias + amp_sin*sin(omega t) + amp_cos*cos(omega t) */
    double tau_rate; /* hv_integrate_plant: tau + tau_rate * (t - t0) over a step from t0 (the input's derivative
                        set by fmi2SetRealInputDerivatives); 0 holds tau, with the same operations as without it */
} HvActuation;

HV_INTERNAL double hv_abs_rate(double phi_dot, double smooth_n);
HV_INTERNAL void hv_plant_accelerations(double w, double phi_dot, double tau, const HvCoefficients *k, double g,
                            double smooth_n, double *w_dot, double *phi_ddot);
HV_INTERNAL double hv_lift_to_weight(double phi_dot, double kL, double g);
HV_INTERNAL double hv_harmonic_input(double t, const HvActuation *u);
/* Substeps of at most max_substep for a step h, as a double (it may be huge). */
HV_INTERNAL double hv_substep_count(double h, double max_substep);
/* state = (z, phi, w, phi_dot), advanced from t to t + h in place; n substeps. */
HV_INTERNAL void hv_integrate_plant(double state[4], double t, double h, const HvActuation *u, const HvCoefficients *k,
                        double n, double g, double smooth_n);

typedef enum { HV_OBJECTIVE_Z2, HV_OBJECTIVE_WDOT2, HV_OBJECTIVE_EXTERNAL } HvObjective;

typedef struct {
    double K, a, omega, omega_h, omega_l, phase;
} HvEsGains;

HV_INTERNAL double hv_es_objective(HvObjective kind, double z, double w_dot, double external);
HV_INTERNAL double hv_es_actuation(double t, double tau_hat, double a, double omega);
/* rates[3] = (tau_hat', eta', xi') */
HV_INTERNAL void hv_es_rates(double t, double J, double tau_hat, double eta, double xi, const HvEsGains *p, double rates[3]);
/* states[3] = (tau_hat, eta, xi) advanced over [t, t+h] with J held; actuation[3] = (bias, amp_sin, amp_cos). */
HV_INTERNAL void hv_es_step(double t, double h, double states[3], double J, const HvEsGains *p, double actuation[3]);

HV_INTERNAL double hv_pid_amplitude(double e, double integral, double e_dot, double kp, double ki, double kd, double U0);
HV_INTERNAL double hv_pid_filtered_rate(double e, double e_filtered, double omega_d);
HV_INTERNAL double hv_pid_actuation(double t, double U, double I_F, double omega);

HV_INTERNAL int hv_finite(double x);

#endif
