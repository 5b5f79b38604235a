/*
 * native.h: the native back end (native.c) and what each native model
 * implements in its own file (fmus/<model>/<Name>.c: the physics only).
 *
 * The model's variables live in arrays indexed by value reference
 * (model_interface.h names them VR_<name>); REAL(m, name) and friends read
 * and write them.  Its internal state (what is not an FMI variable) is a
 * struct of the model's own, hv_model_state_size bytes at m->internal, plus
 * at most one growable list of numbers, m->samples.  native.c copies and
 * serializes both for the FMU states, and undoes a failed FMI 3.0 step, so
 * a model has no state code at all.  A model reports a failure with
 * hv_log_error (hv_step_too_long for a step it refuses as too long).
 */

#ifndef HOVERFMU_NATIVE_H
#define HOVERFMU_NATIVE_H

#include "front.h"
#include "model_interface.h"
#include "visibility.h"

typedef struct {
    double *data;   /* data[start .. start + length) in use */
    size_t start, length, capacity;
    size_t moved;   /* how far the data has been moved to the front, in total (to undo a step) */
} HvSamples;

typedef struct HvUndo HvUndo; /* native.c: what a step changes, to undo it */

typedef struct {
    HvInstance *front;
    HvInterface type;       /* HV_MODEL_EXCHANGE or HV_CO_SIMULATION */
    double r[HV_N_VARIABLES];
    double input_rate[HV_N_VARIABLES]; /* an input's derivative for the next step (fmi2SetRealInputDerivatives),
                                          0 after every step: not part of the FMU state */
    HvInteger i[HV_N_VARIABLES];
    HvBoolean b[HV_N_VARIABLES];
    char *s[HV_N_VARIABLES];
    double time;
    int initialized;
    void *internal;
    HvSamples samples;
    HvUndo *undo;
} HvNative;

#define REAL(m, name) ((m)->r[VR_##name])
#define INPUT_RATE(m, name) ((m)->input_rate[VR_##name])
#define INTEGER(m, name) ((m)->i[VR_##name])
#define BOOLEAN(m, name) ((m)->b[VR_##name])
#define STRING(m, name) ((m)->s[VR_##name])

/* ---- implemented by each model -------------------------------------------- */

HV_INTERNAL extern const size_t hv_model_state_size;
/* End of the initialization: set the internal state from the parameters. */
HV_INTERNAL HvStatus hv_model_initialize(HvNative *m);
/* Co-Simulation: advance over [t, t + h]. */
HV_INTERNAL HvStatus hv_model_step(HvNative *m, double t, double h);
/* The outputs at m->time (Co-Simulation: for the coming step; Model Exchange: instantaneous). */
HV_INTERNAL HvStatus hv_model_outputs(HvNative *m);
/* Model Exchange: the derivatives of the states (hv_model_info.states) at m->time. */
HV_INTERNAL void hv_model_derivatives(HvNative *m, double dx[]);
/* Co-Simulation: the order-th time derivative of output vr at m->time into *value, for the outputs and orders
   the table declares (Var's derivatives; the front refuses any other); only a model whose table declares some
   (HV_MAX_OUTPUT_DERIVATIVE_ORDER > 0) defines it. */
HV_INTERNAL HvStatus hv_model_output_derivative(HvNative *m, HvValueReference vr, int order, double *value);

/* ---- services of native.c for the models ----------------------------------- */

/* Append (t, u) to m->samples; 0 when out of memory. */
HV_INTERNAL int hv_samples_push(HvNative *m, double t, double u);
/* Drop the first n pairs. */
HV_INTERNAL void hv_samples_drop(HvNative *m, size_t n);
#define HV_SAMPLE_T(m, k) ((m)->samples.data[(m)->samples.start + 2 * (k)])
#define HV_SAMPLE_U(m, k) ((m)->samples.data[(m)->samples.start + 2 * (k) + 1])
#define HV_SAMPLE_COUNT(m) ((m)->samples.length / 2)

#endif
