/*
 * native.c: the back end of the native FMUs (see native.h): storage of the
 * variables, the Co-Simulation step and Model Exchange around the model's
 * physics, the FMU states (copies and serialization of everything the
 * model holds), the undoing of a failed FMI 3.0 step and FMI 3.0's initial
 * values in Initialization Mode.  Version-neutral: the front's types only.
 */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "native.h"
#include "physics.h"

/* ---- storage ------------------------------------------------------------------ */

static char *copy_string(const char *text)
{
    char *copy = (char *)malloc(strlen(text) + 1);

    if (copy != NULL)
        strcpy(copy, text);
    return copy;
}

static void free_strings(char *s[])
{
    size_t k;

    for (k = 0; k < HV_N_VARIABLES; k++) {
        free(s[k]);
        s[k] = NULL;
    }
}

/* Start values from the table; 0 when out of memory. */
static int load_starts(HvNative *m)
{
    size_t k;

    for (k = 0; k < HV_N_VARIABLES; k++) {
        const HvVariable *v = &hv_model_info.variables[k];
        m->r[k] = v->type == HV_REAL ? v->start : 0.0;
        m->i[k] = v->type == HV_INTEGER ? (HvInteger)v->start : 0;
        m->b[k] = v->type == HV_BOOLEAN ? v->start != 0.0 : 0;
        if (v->type == HV_STRING && (m->s[k] = copy_string(v->start_string)) == NULL)
            return 0;
    }
    memset(m->input_rate, 0, sizeof m->input_rate);
    m->time = 0.0;
    m->initialized = 0;
    m->samples.start = m->samples.length = 0;
    if (hv_model_state_size)
        memset(m->internal, 0, hv_model_state_size);
    return 1;
}

int hv_samples_push(HvNative *m, double t, double u)
{
    HvSamples *p = &m->samples;

    if (p->start + p->length + 2 > p->capacity) {
        if (p->start > 0) { /* reuse the dropped front before growing */
            memmove(p->data, p->data + p->start, p->length * sizeof *p->data);
            p->moved += p->start;
            p->start = 0;
        }
        if (p->length + 2 > p->capacity) {
            size_t capacity = p->capacity ? 2 * p->capacity : 64;
            double *grown = (double *)realloc(p->data, capacity * sizeof *grown);
            if (grown == NULL)
                return 0;
            p->data = grown;
            p->capacity = capacity;
        }
    }
    p->data[p->start + p->length] = t;
    p->data[p->start + p->length + 1] = u;
    p->length += 2;
    return 1;
}

void hv_samples_drop(HvNative *m, size_t n)
{
    m->samples.start += 2 * n;
    m->samples.length -= 2 * n;
}

/* What a step changes: the Reals (states and outputs), the time, the internal block and the samples'
   window.  A step pushes one pair and drops some from the front; the data of the old window stays where
   it was, or was moved to the front (samples.moved), so the window's bounds undo it. */
struct HvUndo {
    double r[HV_N_VARIABLES];
    double time;
    size_t start, length, moved;
    void *internal;
};

static HvUndo *new_undo(void)
{
    HvUndo *u = (HvUndo *)calloc(1, sizeof *u);

    if (u != NULL && hv_model_state_size && (u->internal = malloc(hv_model_state_size)) == NULL) {
        free(u);
        return NULL;
    }
    return u;
}

static void free_undo(HvUndo *u)
{
    if (u != NULL)
        free(u->internal);
    free(u);
}

static void remember(HvNative *m)
{
    HvUndo *u = m->undo;

    memcpy(u->r, m->r, sizeof u->r);
    u->time = m->time;
    u->start = m->samples.start;
    u->length = m->samples.length;
    u->moved = m->samples.moved;
    if (hv_model_state_size)
        memcpy(u->internal, m->internal, hv_model_state_size);
}

static void undo(HvNative *m)
{
    const HvUndo *u = m->undo;

    memcpy(m->r, u->r, sizeof m->r);
    m->time = u->time;
    m->samples.start = u->start - (m->samples.moved - u->moved);
    m->samples.length = u->length;
    if (hv_model_state_size)
        memcpy(m->internal, u->internal, hv_model_state_size);
}

static void *instantiate(HvInstance *front, HvInterface type, const char *resource_dir, char *why, size_t size)
{
    HvNative *m = (HvNative *)calloc(1, sizeof *m);

    (void)resource_dir;
    (void)why;
    (void)size;
    if (m == NULL)
        return NULL;
    m->front = front;
    m->type = type;
    m->internal = hv_model_state_size ? calloc(1, hv_model_state_size) : NULL;
    m->undo = new_undo();
    if ((hv_model_state_size && m->internal == NULL) || m->undo == NULL || !load_starts(m)) {
        free_strings(m->s);
        free(m->internal);
        free_undo(m->undo);
        free(m);
        return NULL;
    }
    return m;
}

static void free_instance(void *model)
{
    HvNative *m = (HvNative *)model;

    free_strings(m->s);
    free(m->internal);
    free(m->samples.data);
    free_undo(m->undo);
    free(m);
}

static HvStatus setup_experiment(void *model, double start_time)
{
    ((HvNative *)model)->time = start_time;
    return HV_OK;
}

static HvStatus enter_initialization(void *model)
{
    (void)model;
    return HV_OK;
}

/* The model's outputs at m->time, every Real output checked: a non-finite one is an error, never a value
   (the twin of variables.py output_error). */
static HvStatus outputs(HvNative *m)
{
    HvStatus status = hv_model_outputs(m);
    size_t k;

    for (k = 0; status == HV_OK && k < HV_N_VARIABLES; k++) {
        const HvVariable *v = &hv_model_info.variables[k];
        if (v->type == HV_REAL && v->causality == HV_OUTPUT && !hv_finite(m->r[k])) {
            char number[40];
            status = hv_log_error(m->front, "%s = %s is not finite at t = %.9g s", v->name,
                                  hv_short_real(m->r[k], number, sizeof number), m->time);
        }
    }
    return status;
}

static HvStatus exit_initialization(void *model)
{
    HvNative *m = (HvNative *)model;
    HvStatus status = hv_model_initialize(m);

    if (status != HV_OK)
        return status;
    m->initialized = 1;
    return outputs(m);
}

static HvStatus terminate(void *model)
{
    (void)model;
    return HV_OK;
}

static HvStatus reset(void *model)
{
    HvNative *m = (HvNative *)model;

    free_strings(m->s);
    return load_starts(m) ? HV_OK : hv_log_error(m->front, "%s: out of memory", hv_function(m->front));
}

static int is_derivative(HvValueReference vr)
{
    size_t k;

    for (k = 0; k < hv_model_info.n_states; k++)
        if (hv_model_info.derivatives[k] == vr)
            return 1;
    return 0;
}

static void store_derivatives(HvNative *m)
{
    double dx[HV_N_STATES + 1];
    size_t k;

    hv_model_derivatives(m, dx);
    for (k = 0; k < hv_model_info.n_states; k++)
        m->r[hv_model_info.derivatives[k]] = dx[k];
}

static HvStatus get(void *model, HvType type, const HvValueReference vr[], size_t nvr, void *values)
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < nvr; k++) {
        switch (type) {
        case HV_REAL:
            if (m->initialized && is_derivative(vr[k]))
                store_derivatives(m);
            ((double *)values)[k] = m->r[vr[k]];
            break;
        case HV_INTEGER: ((HvInteger *)values)[k] = m->i[vr[k]]; break;
        case HV_BOOLEAN: ((HvBoolean *)values)[k] = m->b[vr[k]]; break;
        default: ((const char **)values)[k] = m->s[vr[k]]; break;
        }
    }
    return HV_OK;
}

static HvStatus set(void *model, HvType type, const HvValueReference vr[], size_t nvr, const void *values)
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < nvr; k++) {
        switch (type) {
        case HV_REAL: m->r[vr[k]] = ((const double *)values)[k]; break;
        case HV_INTEGER: m->i[vr[k]] = ((const HvInteger *)values)[k]; break;
        case HV_BOOLEAN: m->b[vr[k]] = ((const HvBoolean *)values)[k]; break;
        default: {
            char *copy = copy_string(((const char *const *)values)[k]);
            if (copy == NULL)
                return hv_log_error(m->front, "out of memory");
            free(m->s[vr[k]]);
            m->s[vr[k]] = copy;
        }
        }
    }
    return m->initialized ? outputs(m) : HV_OK;
}

static HvStatus check_states(HvNative *m)
{
    size_t k;

    for (k = 0; k < hv_model_info.n_states; k++)
        if (!hv_finite(m->r[hv_model_info.states[k]]))
            return hv_log_error(m->front, "state became non-finite at t = %.9g s", m->time);
    return HV_OK;
}

static HvStatus do_step(void *model, double t, double h, int keep_on_failure)
{
    HvNative *m = (HvNative *)model;
    HvStatus status;

    if (keep_on_failure)
        remember(m);
    status = hv_model_step(m, t, h);
    memset(m->input_rate, 0, sizeof m->input_rate); /* set for this step only (FMI 2.0 section 4.2.1) */
    if (status == HV_OK) {
        m->time = t + h;
        status = check_states(m);
        if (status == HV_OK)
            status = outputs(m);
    }
    if (status != HV_OK && keep_on_failure)
        undo(m);
    return status;
}

/* ---- Co-Simulation's input and output derivatives ------------------------------------ */

static HvStatus set_input_derivatives(void *model, const HvValueReference vr[], size_t nvr, const double value[])
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < nvr; k++)
        m->input_rate[vr[k]] = value[k];
    return HV_OK;
}

#if HV_MAX_OUTPUT_DERIVATIVE_ORDER > 0
static HvStatus get_output_derivatives(void *model, const HvValueReference vr[], size_t nvr, const HvInteger order[],
                                       double value[])
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < nvr; k++) {
        HvStatus status = hv_model_output_derivative(m, vr[k], order[k], &value[k]);
        char number[40];
        if (status != HV_OK)
            return status;
        if (!hv_finite(value[k]))
            return hv_log_error(m->front, "%s: the derivative of order %d of %s = %s is not finite at t = %.9g s",
                                hv_function(m->front), (int)order[k], hv_model_info.variables[vr[k]].name,
                                hv_short_real(value[k], number, sizeof number), m->time);
    }
    return HV_OK;
}
#else /* the table declares no output derivative: the front refuses every request as "not provided" */
#define get_output_derivatives NULL
#endif

/* FMI 3.0's Initialization Mode: what the end of the initialization will compute, from the parameters
   and inputs set so far (hv_model_initialize depends on nothing else, so it can run again there). */
static HvStatus initial_values(void *model)
{
    HvNative *m = (HvNative *)model;
    HvStatus status = hv_model_initialize(m);

    if (status == HV_OK)
        status = outputs(m);
    if (status == HV_OK && hv_model_info.n_states > 0)
        store_derivatives(m);
    return status;
}

/* ---- FMU states ---------------------------------------------------------------- */

typedef struct {
    HvNative copy; /* r, i, b, time, initialized; s, internal and samples owned */
} Snapshot;

/* Deep copy of everything the model holds from source into target (whose own
   strings, internal block and samples are released first); 0 when out of memory. */
static int copy_model(HvNative *target, const HvNative *source)
{
    size_t k;
    char *strings[HV_N_VARIABLES];
    void *internal = NULL;
    double *samples = NULL;

    memset(strings, 0, sizeof strings);
    for (k = 0; k < HV_N_VARIABLES; k++)
        if (source->s[k] != NULL && (strings[k] = copy_string(source->s[k])) == NULL)
            goto failed;
    if (hv_model_state_size) {
        internal = malloc(hv_model_state_size);
        if (internal == NULL)
            goto failed;
        memcpy(internal, source->internal, hv_model_state_size);
    }
    if (source->samples.length) {
        samples = (double *)malloc(source->samples.length * sizeof *samples);
        if (samples == NULL)
            goto failed;
        memcpy(samples, source->samples.data + source->samples.start, source->samples.length * sizeof *samples);
    }
    free_strings(target->s);
    free(target->internal);
    free(target->samples.data);
    memcpy(target->r, source->r, sizeof target->r);
    memcpy(target->i, source->i, sizeof target->i);
    memcpy(target->b, source->b, sizeof target->b);
    memcpy(target->s, strings, sizeof strings);
    target->time = source->time;
    target->initialized = source->initialized;
    target->internal = internal;
    target->samples.data = samples;
    target->samples.start = 0;
    target->samples.length = target->samples.capacity = source->samples.length;
    return 1;
failed:
    free_strings(strings);
    free(internal);
    return 0;
}

static HvStatus save(void *model, void **snapshot)
{
    HvNative *m = (HvNative *)model;
    Snapshot *p = (Snapshot *)calloc(1, sizeof *p);

    if (p == NULL || !copy_model(&p->copy, m)) {
        free(p);
        return hv_log_error(m->front, "%s: out of memory", hv_function(m->front));
    }
    *snapshot = p;
    return HV_OK;
}

static HvStatus restore(void *model, void *snapshot)
{
    HvNative *m = (HvNative *)model;

    if (!copy_model(m, &((Snapshot *)snapshot)->copy))
        return hv_log_error(m->front, "%s: out of memory", hv_function(m->front));
    return HV_OK;
}

static void discard(void *model, void *snapshot)
{
    Snapshot *p = (Snapshot *)snapshot;

    (void)model;
    free_strings(p->copy.s);
    free(p->copy.internal);
    free(p->copy.samples.data);
    free(p);
}

/* Layout: r, i, b arrays, time, initialized, internal block, then per string its
   length (size_t, (size_t)-1 for none) and bytes, then the samples' count and values. */
static size_t serialized_size(const HvNative *m)
{
    size_t size = sizeof m->r + sizeof m->i + sizeof m->b + sizeof m->time + sizeof m->initialized
                  + hv_model_state_size + sizeof(size_t) * (HV_N_VARIABLES + 1) + m->samples.length * sizeof(double);
    size_t k;

    for (k = 0; k < HV_N_VARIABLES; k++)
        size += m->s[k] != NULL ? strlen(m->s[k]) : 0;
    return size;
}

#define PUT(p, what, n) (memcpy(p, what, n), p += (n))

static HvStatus serialize(void *model, void *snapshot, unsigned char **bytes, size_t *size)
{
    const HvNative *m = &((Snapshot *)snapshot)->copy;
    unsigned char *p;
    size_t k, length;

    *size = serialized_size(m);
    *bytes = p = (unsigned char *)malloc(*size);
    if (p == NULL)
        return hv_log_error(((HvNative *)model)->front, "%s: out of memory", hv_function(((HvNative *)model)->front));
    PUT(p, m->r, sizeof m->r);
    PUT(p, m->i, sizeof m->i);
    PUT(p, m->b, sizeof m->b);
    PUT(p, &m->time, sizeof m->time);
    PUT(p, &m->initialized, sizeof m->initialized);
    if (hv_model_state_size)
        PUT(p, m->internal, hv_model_state_size);
    for (k = 0; k < HV_N_VARIABLES; k++) {
        length = m->s[k] != NULL ? strlen(m->s[k]) : (size_t)-1;
        PUT(p, &length, sizeof length);
        if (m->s[k] != NULL)
            PUT(p, m->s[k], length);
    }
    length = m->samples.length;
    PUT(p, &length, sizeof length);
    if (length)
        PUT(p, m->samples.data + m->samples.start, length * sizeof(double));
    return HV_OK;
}

/* Read n bytes into what, if that many are left. */
static int take(const unsigned char **p, const unsigned char *end, void *what, size_t n)
{
    if ((size_t)(end - *p) < n)
        return 0;
    memcpy(what, *p, n);
    *p += n;
    return 1;
}

static HvStatus deserialize(void *model, const unsigned char *bytes, size_t size, void **snapshot)
{
    HvNative *m = (HvNative *)model;
    const unsigned char *p = bytes, *end = bytes + size;
    Snapshot *s = (Snapshot *)calloc(1, sizeof *s);
    size_t k, length;
    int ok;

    if (s == NULL)
        return hv_log_error(m->front, "%s: out of memory", hv_function(m->front));
    s->copy.internal = hv_model_state_size ? malloc(hv_model_state_size) : NULL;
    ok = (!hv_model_state_size || s->copy.internal != NULL)
         && take(&p, end, s->copy.r, sizeof s->copy.r) && take(&p, end, s->copy.i, sizeof s->copy.i)
         && take(&p, end, s->copy.b, sizeof s->copy.b) && take(&p, end, &s->copy.time, sizeof s->copy.time)
         && take(&p, end, &s->copy.initialized, sizeof s->copy.initialized)
         && (!hv_model_state_size || take(&p, end, s->copy.internal, hv_model_state_size));
    for (k = 0; ok && k < HV_N_VARIABLES; k++) {
        ok = take(&p, end, &length, sizeof length);
        if (ok && length != (size_t)-1) {
            ok = length <= (size_t)(end - p) && (s->copy.s[k] = (char *)malloc(length + 1)) != NULL;
            if (ok) {
                memcpy(s->copy.s[k], p, length);
                s->copy.s[k][length] = '\0';
                p += length;
            }
        }
    }
    ok = ok && take(&p, end, &length, sizeof length) && length % 2 == 0 && length / 2 <= HV_MAX_DELAY_SAMPLES + 1
         && length * sizeof(double) == (size_t)(end - p);
    if (ok && length) {
        s->copy.samples.data = (double *)malloc(length * sizeof(double));
        ok = s->copy.samples.data != NULL && take(&p, end, s->copy.samples.data, length * sizeof(double));
        s->copy.samples.length = s->copy.samples.capacity = length;
    }
    if (!ok) {
        discard(model, s);
        return hv_log_error(m->front, "%s: the state's bytes do not fit this model", hv_function(m->front));
    }
    *snapshot = s;
    return HV_OK;
}

/* ---- Model Exchange ------------------------------------------------------------- */

static HvStatus set_time(void *model, double t)
{
    HvNative *m = (HvNative *)model;

    m->time = t;
    return m->initialized ? outputs(m) : HV_OK;
}

static HvStatus set_states(void *model, const double x[])
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < hv_model_info.n_states; k++)
        m->r[hv_model_info.states[k]] = x[k];
    return outputs(m);
}

static HvStatus get_states(void *model, double x[])
{
    HvNative *m = (HvNative *)model;
    size_t k;

    for (k = 0; k < hv_model_info.n_states; k++)
        x[k] = m->r[hv_model_info.states[k]];
    return HV_OK;
}

static HvStatus get_derivatives(void *model, double dx[])
{
    HvNative *m = (HvNative *)model;
    size_t k;

    hv_model_derivatives(m, dx);
    for (k = 0; k < hv_model_info.n_states; k++)
        if (!hv_finite(dx[k]))
            return hv_log_error(m->front, "%s: der(%s) became non-finite at t = %.9g s", hv_function(m->front),
                                hv_model_info.variables[hv_model_info.states[k]].name, m->time);
    return HV_OK;
}

const HvBackend hv_backend = {
    instantiate, free_instance, setup_experiment, enter_initialization, exit_initialization, terminate, reset,
    get, set, do_step, save, restore, discard, serialize, deserialize,
    set_time, set_states, get_states, get_derivatives, initial_values, set_input_derivatives, get_output_derivatives,
};
