/*
 * compiled_loop.c: the master's fixed-step loop (hoverfmu.cosim.master.execution._loop) in C.
 *
 * The same FMI calls on the same instances, with the same arguments, in the
 * same order: for each communication point k, the exchange (get and set calls
 * of FMI 2.0 or 3.0 whose values live in one row of doubles, converted to and
 * from the FMU's types as hoverfmu.cosim.master.slave.FmuSlave.prepared_exchange
 * converts them), the record of the row, the bounds check, then the step of
 * every FMU from t = k*h (first saving every FMU's state when a discarded step
 * can be retried).  Python builds the plan (hoverfmu.cosim.master.compiled)
 * and turns what this returns into the run's outcome, so messages and statuses
 * stay those of the Python loop; a step that did not simply complete (a
 * Discard, a request to end, an early return, Event Mode) returns STEP_FAILED
 * and Python completes it (hoverfmu.cosim.master.step_recovery), then calls
 * this again from the next point.  Used for systems without function blocks and
 * String connections (those run in Python).
 *
 * hv_master_adaptive runs the adaptive loop of the extrapolation estimate
 * (hoverfmu.cosim.master.execution.AdaptiveLoop) on the same plan: steps
 * landing on the recorded grid, the inputs set to their extrapolated means,
 * the residual and the next step, with the same operations as the Python code.
 *
 * Also here, for any FMI 2.0 instance: hv_fmi2_log, the logger callback that
 * formats an FMU's printf-style message (ctypes cannot take C varargs) and
 * passes it on to the instance's own Python log function.
 */

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "hv_master_codes.h" /* generated from the Python tables: enum Type, EXACT_LIMIT, FMI_*, enum Stop */

#if defined(_WIN32)
#define HV_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define HV_EXPORT __attribute__((visibility("default"))) /* compiled with -fvisibility=hidden */
#else
#define HV_EXPORT
#endif

/* fmi2Get/Set<type>(c, vr, nvr, values) and fmi3Get/Set<type>(c, vr, nvr, values, nValues) */
typedef int (*Fmi2Values)(void *component, const unsigned int *vr, size_t nvr, void *values);
typedef int (*Fmi3Values)(void *component, const unsigned int *vr, size_t nvr, void *values, size_t n_values);
typedef int (*Fmi2Step)(void *component, double t, double h, int no_set_prior);
typedef int (*Fmi3Step)(void *component, double t, double h, bool no_set_prior, bool *event_handling_needed,
                        bool *terminate, bool *early_return, double *last_successful_time);

typedef int (*GetState)(void *component, void **state); /* fmi2GetFMUstate, fmi3GetFMUState */
/* fmi2GetRealOutputDerivatives, fmi2SetRealInputDerivatives (c, vr, nvr, order, value) and
   fmi3GetOutputDerivatives (c, vr, nvr, orders, values, nValues) */
typedef int (*Fmi2Derivatives)(void *component, const unsigned int *vr, size_t nvr, const int *order, double *value);
typedef int (*Fmi3Derivatives)(void *component, const unsigned int *vr, size_t nvr, const int *order, double *value,
                               size_t n_values);

typedef void (*AnyFunction)(void); /* any of the above, as stored in a plan */

/* A failed call's result: its status when above Warning, else ERROR_LOGGED + its status (OK or Warning, but
   an error was logged, or a step ended the simulation, returned early or needs Event Mode); fmi_status
   gives the status back. */
#define ERROR_LOGGED 1000
static int failed(int s) { return s > FMI_WARNING ? s : ERROR_LOGGED + s; }
static int fmi_status(int result) { return result >= ERROR_LOGGED ? result - ERROR_LOGGED : result; }

typedef struct {
    AnyFunction function;
    void *component;
    const unsigned int *vr;
    size_t n;
    void *values;             /* what the FMU reads or writes: the row segment (F64) or a buffer of its type */
    double *row;              /* the row segment */
    const double *const *gather; /* a set: the row's values copied to the segment first (NULL: none) */
    int fmi;                  /* 2 or 3 */
    int set;                  /* 1: a set, 0: a get */
    int type;                 /* enum Type: how the FMU's buffer holds the values */
    int check_finite;         /* a get: every value read must be finite */
    const int *logged_errors; /* the instance's count of errors logged */
} Call;

typedef struct {
    AnyFunction function;
    void *component;
    int fmi;
    int event_mode;           /* FMI 3.0 instantiated with eventModeUsed: eventHandlingNeeded counts */
    const int *logged_errors;
    AnyFunction get_state;    /* when the plan saves states */
    void **state;             /* where the instance's saved state is */
} Step;

/* A derivative call (hoverfmu.cosim.master.slave.FmuSlave.prepared_derivatives): a get of output derivatives
   (fmi 2 or 3) or a set of input derivatives (fmi 2), its values in a buffer of doubles. */
typedef struct {
    AnyFunction function;
    void *component;
    const unsigned int *vr;
    size_t n;
    const int *order;
    double *values;
    int fmi;
    const int *logged_errors;
} DerivativeCall;

typedef struct {
    size_t index; /* into the row */
    double bound;
} Bound;

typedef struct {
    const Call *calls;
    size_t n_calls;
    const Step *steps;
    size_t n_fmus;
    const double *row;
    size_t width;
    const Bound *bounds;
    size_t n_bounds;
    double h;
    long n_steps;
    long every;          /* record every n-th point */
    long progress_every; /* return to report progress when k reaches a multiple (0: never) */
    double *records;     /* room for n_steps / every + 1 rows */
    double *pending;     /* one row: the last point when decimation skipped it */
    int save_states;     /* save every FMU's state before the steps of a point */
    /* out: what a failed step said (FMI 3.0), the value a get rejected */
    int terminate;
    int early_return;
    int event_handling_needed;
    double last_successful_time;
    size_t element;
} Plan;

static void to_row(int type, const void *buffer, double *row, size_t n)
{
    size_t i;

    for (i = 0; i < n; i++)
        switch (type) {
        case F32: row[i] = ((const float *)buffer)[i]; break;
        case I8: row[i] = ((const int8_t *)buffer)[i]; break;
        case U8: row[i] = ((const uint8_t *)buffer)[i]; break;
        case I16: row[i] = ((const int16_t *)buffer)[i]; break;
        case U16: row[i] = ((const uint16_t *)buffer)[i]; break;
        case I32: row[i] = ((const int32_t *)buffer)[i]; break;
        case U32: row[i] = ((const uint32_t *)buffer)[i]; break;
        case I64: row[i] = (double)((const int64_t *)buffer)[i]; break;
        case U64: row[i] = (double)((const uint64_t *)buffer)[i]; break;
        case BOOL_INT: row[i] = ((const int *)buffer)[i] ? 1.0 : 0.0; break;
        case BOOL_C: row[i] = ((const bool *)buffer)[i] ? 1.0 : 0.0; break;
        }
}

static void from_row(int type, const double *row, void *buffer, size_t n)
{
    size_t i;

    for (i = 0; i < n; i++)
        switch (type) {
        case F32: ((float *)buffer)[i] = (float)row[i]; break;
        case I8: ((int8_t *)buffer)[i] = (int8_t)row[i]; break;
        case U8: ((uint8_t *)buffer)[i] = (uint8_t)row[i]; break;
        case I16: ((int16_t *)buffer)[i] = (int16_t)row[i]; break;
        case U16: ((uint16_t *)buffer)[i] = (uint16_t)row[i]; break;
        case I32: ((int32_t *)buffer)[i] = (int32_t)row[i]; break;
        case U32: ((uint32_t *)buffer)[i] = (uint32_t)row[i]; break;
        case I64: ((int64_t *)buffer)[i] = (int64_t)row[i]; break;
        case U64: ((uint64_t *)buffer)[i] = (uint64_t)row[i]; break;
        case BOOL_INT: ((int *)buffer)[i] = row[i] != 0.0; break;
        case BOOL_C: ((bool *)buffer)[i] = row[i] != 0.0; break;
        }
}

/* The first Int64 or UInt64 value of a get's buffer beyond 2^53, or n. */
static size_t inexact(const Call *c)
{
    size_t i;

    for (i = 0; i < c->n; i++) {
        if (c->type == I64) {
            int64_t v = ((const int64_t *)c->values)[i];
            if (v > (int64_t)EXACT_LIMIT || v < -(int64_t)EXACT_LIMIT)
                return i;
        } else if (((const uint64_t *)c->values)[i] > (uint64_t)EXACT_LIMIT)
            return i;
    }
    return c->n;
}

/* One call of the exchange: 0, failed(its status), or -1 - i when the get's value i cannot be used. */
static int exchange(const Call *c)
{
    int s;
    size_t i;

    if (c->set) {
        if (c->gather)
            for (i = 0; i < c->n; i++)
                c->row[i] = *c->gather[i];
        if (c->type != F64)
            from_row(c->type, c->row, c->values, c->n);
    }
    s = c->fmi == 3 ? ((Fmi3Values)c->function)(c->component, c->vr, c->n, c->values, c->n)
                    : ((Fmi2Values)c->function)(c->component, c->vr, c->n, c->values);
    if (s > FMI_WARNING || *c->logged_errors)
        return failed(s);
    if (!c->set) {
        if (c->type != F64) {
            if (c->type == I64 || c->type == U64) {
                i = inexact(c);
                if (i < c->n)
                    return -1 - (int)i;
            }
            to_row(c->type, c->values, c->row, c->n);
        }
        if (c->check_finite)
            for (i = 0; i < c->n; i++)
                if (!isfinite(c->row[i]))
                    return -1 - (int)i;
    }
    return 0;
}

/* One FMU's step from t: 0, or failed(its status) when it is above Warning, an error was logged or the step
   ended the simulation, returned early or needs Event Mode. */
static int step(const Step *st, double t, double h, Plan *p)
{
    int s;

    if (st->fmi == 2) {
        s = ((Fmi2Step)st->function)(st->component, t, h, 1);
        return s > FMI_WARNING || *st->logged_errors ? failed(s) : 0;
    } else {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        s = ((Fmi3Step)st->function)(st->component, t, h, true, &event, &terminate, &early, &last);
        if (s > FMI_WARNING || *st->logged_errors || terminate || early || (event && st->event_mode)) {
            p->terminate = terminate;
            p->early_return = early;
            p->event_handling_needed = event;
            p->last_successful_time = last;
            return failed(s);
        }
        return 0;
    }
}

/* fmi2CallbackLogger: componentEnvironment is an HvLogTarget. */
typedef struct {
    void (*log)(void *unused, int status, const char *category, const char *message);
} HvLogTarget;

HV_EXPORT void hv_fmi2_log(void *environment, const char *instance, int status, const char *category,
                           const char *format, ...)
{
    char message[2048];
    va_list arguments;
    const HvLogTarget *target = (const HvLogTarget *)environment;

    (void)instance;
    va_start(arguments, format);
    vsnprintf(message, sizeof message, format ? format : "", arguments);
    va_end(arguments);
    if (target && target->log)
        target->log(NULL, status, category, message);
}

/* The exchange of a point: 0, or EXCHANGE_FAILED / VALUE_REJECTED with *which and *status (or p->element). */
static int exchange_all(Plan *p, size_t *which, int *status)
{
    size_t i;

    for (i = 0; i < p->n_calls; i++) {
        int s = exchange(&p->calls[i]);
        if (s != 0) {
            *which = i;
            if (s < 0) {
                p->element = (size_t)(-1 - s);
                return VALUE_REJECTED;
            }
            *status = fmi_status(s);
            return EXCHANGE_FAILED;
        }
    }
    return 0;
}

/* The row recorded as point K: every p->every-th into records, else held as pending (decimation). */
static void observe(Plan *p, long K, size_t *n_recorded, long *pending_k)
{
    if (K % p->every == 0) {
        memcpy(p->records + *n_recorded * p->width, p->row, p->width * sizeof(double));
        (*n_recorded)++;
        *pending_k = -1;
    } else {
        memcpy(p->pending, p->row, p->width * sizeof(double));
        *pending_k = K;
    }
}

/* 0, or BOUND with *which the first bounded value beyond its bound (also NaN). */
static int check_bounds(const Plan *p, size_t *which)
{
    size_t i;

    for (i = 0; i < p->n_bounds; i++)
        if (!(fabs(p->row[p->bounds[i].index]) <= p->bounds[i].bound)) {
            *which = i;
            return BOUND;
        }
    return 0;
}

/* Every FMU's step from t over h: 0, or STEP_FAILED with *which and *status. */
static int step_all(Plan *p, double t, double h, size_t *which, int *status)
{
    size_t i;

    for (i = 0; i < p->n_fmus; i++) {
        int s = step(&p->steps[i], t, h, p);
        if (s != 0) {
            *which = i;
            *status = fmi_status(s);
            return STEP_FAILED;
        }
    }
    return 0;
}

/* Run from point *k on.  *n_recorded rows are in records, *pending_k is the
   point held in pending (-1: none); *which and *status name a failure. */
HV_EXPORT int hv_master_run(Plan *p, long *k, size_t *n_recorded, long *pending_k, size_t *which, int *status)
{
    long K = *k;

    for (;;) {
        double t = (double)K * p->h;
        size_t i;
        int s;

        *k = K;
        if ((s = exchange_all(p, which, status)) != 0)
            return s;
        observe(p, K, n_recorded, pending_k);
        if ((s = check_bounds(p, which)) != 0)
            return s;
        if (K == p->n_steps)
            return DONE;
        if (p->save_states)
            for (i = 0; i < p->n_fmus; i++) {
                const Step *st = &p->steps[i];
                s = ((GetState)st->get_state)(st->component, st->state);
                if (s > FMI_WARNING || *st->logged_errors) {
                    *which = i;
                    *status = s;
                    return SAVE_FAILED;
                }
            }
        if ((s = step_all(p, t, p->h, which, status)) != 0)
            return s;
        K++;
        if (p->progress_every > 0 && K % p->progress_every == 0) {
            *k = K;
            return PROGRESS;
        }
    }
}

/*
 * The adaptive loop (hoverfmu.cosim.master.execution.AdaptiveLoop, the extrapolation estimate) in C: the same
 * floating-point operations in the same order as the Python code (hoverfmu.cosim.master.step_control:
 * landing_step, InputExtrapolation, StepControl.next_step), so the two give the same bits.  Its constants come
 * from Python in the Adaptive structure; its state stays there between the calls (a return for progress).
 */
typedef struct {
    const Call *holds;         /* one set per extrapolated group: its means, written to the call's row first */
    const size_t *group_sizes; /* the sources of each group */
    size_t n_groups;
    const size_t *sources;     /* the row index of each extrapolated source, group after group */
    size_t n_sources;
    long order;                /* 1 or 2 */
    double tolerance, power, safety, fac_min, fac_max;
    double smallest, largest;  /* the step's bounds, s */
    double grid_step;
    long n_points;
    double landing_slack, landed_within, residual_floor; /* 1 - 1e-12, 1e-9, 1e-12 */
    double *kept;              /* the sources at the kept points, oldest first: (order + 1) rows of n_sources */
    double *magnitude;         /* each source's largest magnitude so far */
    double *mean, *predicted;  /* n_sources each */
    /* the loop's state */
    int started, n_kept, has_prediction, landed;
    double times[3];
    double t, h, taken;        /* where the loop is, the next step's length, the step being taken */
    long point;
    long accepted;
    double smallest_step, largest_step;
    /* the derivatives (InputExtrapolation._derivatives; n_gets 0: none) */
    const DerivativeCall *gets;  /* one per source FMU: its outputs' derivatives into rates */
    size_t n_gets;
    const double *rates;
    const long *first, *second;  /* per source: the index into rates of its first and second derivative, or -1 */
    const int *interpolated;     /* per source: its target follows the first derivative (its value at t_k set) */
    const size_t *derived;       /* the sources with a first derivative */
    size_t n_derived;
    const DerivativeCall *sets;  /* one per group with interpolated inputs, after the means' sets */
    size_t n_sets;
    const long *rate_from;       /* per value the sets pass, set after set: its index into rates */
} Adaptive;

/* Python's max(a, b) and min(a, b) of floats: the first argument unless the second compares beyond it. */
static double py_max(double a, double b) { return b > a ? b : a; }
static double py_min(double a, double b) { return b < a ? b : a; }

/* step_control.landing_step */
static double landing_step(const Adaptive *a, double h, double t, double next_point)
{
    double remaining = next_point - t, n = ceil(remaining / h * a->landing_slack);

    return remaining / (n < 1 ? 1.0 : n);
}

/* InputExtrapolation.record: keep the sources' values at the point t. */
static void record_sources(Adaptive *a, const double *row, double t)
{
    size_t i, n = a->n_sources;
    double *values;

    if (a->n_kept == a->order + 1) { /* the oldest point goes */
        memmove(a->kept, a->kept + n, (size_t)a->order * n * sizeof(double));
        memmove(a->times, a->times + 1, (size_t)a->order * sizeof(double));
        a->n_kept--;
    }
    values = a->kept + (size_t)a->n_kept * n;
    for (i = 0; i < n; i++) {
        values[i] = row[a->sources[i]];
        a->magnitude[i] = py_max(a->magnitude[i], fabs(values[i]));
    }
    a->times[a->n_kept++] = t;
}

/* InputExtrapolation._mean_and_end: each source's polynomial's mean over [t, t + h] and its value at t + h. */
static void mean_and_end(Adaptive *a, double h)
{
    size_t i, n = a->n_sources;
    const double *u = a->kept + (size_t)(a->n_kept - 1) * n, *y, *w;
    double c, b, d, dd, m1, m2, e2, t0;

    if (a->n_kept < 2) {
        memcpy(a->mean, u, n * sizeof(double));
        memcpy(a->predicted, u, n * sizeof(double));
        return;
    }
    c = a->times[a->n_kept - 1];
    b = a->times[a->n_kept - 2];
    y = u - n;
    if (a->n_kept < 3) {
        for (i = 0; i < n; i++) {
            d = (u[i] - y[i]) / (c - b);
            a->mean[i] = u[i] + d * (h / 2);
            a->predicted[i] = u[i] + d * h;
        }
        return;
    }
    t0 = a->times[a->n_kept - 3];
    w = y - n;
    m1 = h / 2;
    m2 = h * h / 3 + (c - b) * h / 2;
    e2 = h * (h + c - b);
    for (i = 0; i < n; i++) {
        d = (u[i] - y[i]) / (c - b);
        dd = (d - (y[i] - w[i]) / (b - t0)) / (c - t0);
        a->mean[i] = u[i] + d * m1 + dd * m2;
        a->predicted[i] = u[i] + d * h + dd * e2;
    }
}

/* A derivative call: 0, or failed(its status) when it is above Warning or an error was logged. */
static int derivative_call(const DerivativeCall *c)
{
    int s = c->fmi == 3 ? ((Fmi3Derivatives)c->function)(c->component, c->vr, c->n, c->order, c->values, c->n)
                        : ((Fmi2Derivatives)c->function)(c->component, c->vr, c->n, c->order, c->values);

    if (s > FMI_WARNING || *c->logged_errors)
        return failed(s);
    return 0;
}

/* InputExtrapolation._with_derivatives: the derived sources' mean and end from their Taylor polynomial. */
static void with_derivatives(Adaptive *a, double h)
{
    size_t k, n = a->n_sources;
    const double *u = a->kept + (size_t)(a->n_kept - 1) * n, *before = u - n;
    int two = a->order == 2 && a->n_kept > 1;
    double dt = two ? a->times[a->n_kept - 1] - a->times[a->n_kept - 2] : 0.0;

    for (k = 0; k < a->n_derived; k++) {
        size_t i = a->derived[k];
        double x = u[i], d1 = a->rates[a->first[i]], c;
        c = a->order < 2 ? 0.0 : a->second[i] >= 0 ? a->rates[a->second[i]] / 2
            : two ? (before[i] - x + d1 * dt) / (dt * dt) : 0.0;
        if (a->interpolated[i]) {
            a->mean[i] = x;
            a->predicted[i] = x + d1 * h;
        } else {
            a->mean[i] = x + d1 * (h / 2) + c * (h * h / 3);
            a->predicted[i] = x + d1 * h + c * (h * h);
        }
    }
}

/* InputExtrapolation.hold: set every extrapolated input to its mean over the step of h (the derivatives first
   read, the interpolated inputs' derivatives set after).  0, or EXCHANGE_FAILED with *which the call (counted
   after the exchange's calls: the means' sets, the gets, the derivatives' sets). */
static int hold(const Plan *p, Adaptive *a, double h, size_t *which, int *status)
{
    size_t g, j, k, start = 0;
    int s;

    if (a->n_groups == 0) {
        a->has_prediction = 0;
        return 0;
    }
    for (k = 0; k < a->n_gets; k++)
        if ((s = derivative_call(&a->gets[k])) != 0) {
            *which = p->n_calls + a->n_groups + k;
            *status = fmi_status(s);
            return EXCHANGE_FAILED;
        }
    mean_and_end(a, h);
    if (a->n_derived)
        with_derivatives(a, h);
    a->has_prediction = 1;
    for (g = 0; g < a->n_groups; g++) {
        const Call *c = &a->holds[g];
        for (j = 0; j < a->group_sizes[g]; j++)
            c->row[j] = a->mean[start + j];
        start += a->group_sizes[g];
        s = exchange(c);
        if (s != 0) {
            *which = p->n_calls + g;
            *status = fmi_status(s);
            return EXCHANGE_FAILED;
        }
    }
    for (k = 0, start = 0; k < a->n_sets; k++) {
        const DerivativeCall *c = &a->sets[k];
        for (j = 0; j < c->n; j++)
            c->values[j] = a->rates[a->rate_from[start + j]];
        start += c->n;
        if ((s = derivative_call(c)) != 0) {
            *which = p->n_calls + a->n_groups + a->n_gets + k;
            *status = fmi_status(s);
            return EXCHANGE_FAILED;
        }
    }
    return 0;
}

/* InputExtrapolation.residual */
static double residual(const Adaptive *a, const double *row)
{
    size_t i;
    double worst = 0.0;

    if (!a->has_prediction || a->n_sources == 0)
        return 0.0;
    for (i = 0; i < a->n_sources; i++) {
        double x = row[a->sources[i]];
        double scale = py_max(py_max(a->magnitude[i], fabs(x)), a->residual_floor);
        double r = fabs(x - a->predicted[i]) / scale;
        worst = i == 0 ? r : py_max(worst, r);
    }
    return worst;
}

/* StepControl.next_step */
static double next_step(const Adaptive *a, double h, double error)
{
    double factor;

    if (error <= 0 || !isfinite(error))
        factor = error <= 0 ? a->fac_max : a->fac_min;
    else
        factor = py_min(a->fac_max, py_max(a->fac_min, a->safety * pow(error, -1.0 / a->power)));
    return h * factor;
}

/* AdaptiveLoop._at_point: record the row when on the grid, check the bounds. */
static int at_point(Plan *p, Adaptive *a, int on_grid, size_t *n_recorded, long *pending_k, size_t *which)
{
    a->landed = on_grid;
    if (on_grid)
        observe(p, a->point, n_recorded, pending_k);
    return check_bounds(p, which);
}

/* AdaptiveLoop._extrapolate: one step of h with the inputs' extrapolated means, then the exchange; the next
   step's proposal from the prediction's residual in *proposal.  0 or why it stopped. */
static int extrapolated_step(Plan *p, Adaptive *a, double h, double *proposal, size_t *which, int *status)
{
    int s, predicting = a->n_kept > 1;
    double error = 0.0;

    a->taken = h;
    if ((s = hold(p, a, h, which, status)) != 0)
        return s;
    if ((s = step_all(p, a->t, h, which, status)) != 0)
        return s;
    a->t += h;
    if ((s = exchange_all(p, which, status)) != 0)
        return s;
    if (predicting)
        error = residual(a, p->row) / a->tolerance;
    record_sources(a, p->row, a->t);
    a->accepted++;
    a->smallest_step = py_min(a->smallest_step, h);
    a->largest_step = py_max(a->largest_step, h);
    *proposal = predicting ? next_step(a, h, error) : h;
    return 0;
}

/* Run the adaptive loop on from where it stopped (a->started 0: from t = 0).  *n_recorded, *pending_k, *which
   and *status as hv_master_run's; where it is (t, point, step h, statistics) in a. */
HV_EXPORT int hv_master_adaptive(Plan *p, Adaptive *a, size_t *n_recorded, long *pending_k, size_t *which,
                                 int *status)
{
    int s;

    if (!a->started) {
        a->started = 1;
        if ((s = exchange_all(p, which, status)) != 0)
            return s;
        record_sources(a, p->row, 0.0);
        if ((s = at_point(p, a, 1, n_recorded, pending_k, which)) != 0)
            return s;
    }
    while (a->point < a->n_points) {
        double next_point = (double)(a->point + 1) * a->grid_step, proposal = 0.0;
        double taken = landing_step(a, a->h, a->t, next_point);
        int landed;

        if ((s = extrapolated_step(p, a, taken, &proposal, which, status)) != 0)
            return s;
        if (taken < a->h * a->landing_slack && proposal > taken) /* shortened to land on the grid: keep h */
            proposal = py_max(proposal, a->h);
        a->h = py_min(py_max(proposal, a->smallest), a->largest);
        landed = fabs(a->t - next_point) <= a->landed_within * a->grid_step;
        if (landed) {
            a->t = next_point;
            a->point++;
        }
        if ((s = at_point(p, a, landed, n_recorded, pending_k, which)) != 0)
            return s;
        if (landed && p->progress_every > 0 && a->point % p->progress_every == 0)
            return PROGRESS;
    }
    return DONE;
}
