/*
 * compiled_loop.c: the master's fixed-step loop (hoverfmu.cosim.master.execution._loop) in C.
 *
 * The same FMI calls on the same instances, with the same arguments, in the
 * same order: for each communication point k, the exchange (fmi2GetReal and
 * fmi2SetReal calls whose values live in one row), the record of the row,
 * the bounds check, then fmi2DoStep of every FMU from t = k*h.  Python builds
 * the plan (hoverfmu.cosim.master.compiled) and turns what this returns into
 * the run's outcome, so messages and statuses stay those of the Python loop.
 * Used only for systems without function blocks (those run in Python).
 */

#include <math.h>
#include <stddef.h>
#include <string.h>

#if defined(_WIN32)
#define HV_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define HV_EXPORT __attribute__((visibility("default"))) /* compiled with -fvisibility=hidden */
#else
#define HV_EXPORT
#endif

typedef int (*RealCall)(void *component, const unsigned int *vr, size_t nvr, double *value);
typedef int (*StepCall)(void *component, double t, double h, int no_set_prior);

typedef struct {
    RealCall function;
    void *component;
    const unsigned int *vr;
    size_t n;
    double *values;
} Call;

typedef struct {
    StepCall function;
    void *component;
} Step;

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
    long every;         /* record every n-th point */
    long progress_every; /* return to report progress when k reaches a multiple (0: never) */
    double *records;    /* room for n_steps / every + 1 rows */
    double *pending;    /* one row: the last point when decimation skipped it */
} Plan;

enum { DONE = 0, BOUND = 1, EXCHANGE_FAILED = 2, STEP_FAILED = 3, PROGRESS = 4 };

/* Run from point *k on.  *n_recorded rows are in records, *pending_k is the
   point held in pending (-1: none); *which and *status name a failure. */
HV_EXPORT int hv_master_run(const Plan *p, long *k, size_t *n_recorded, long *pending_k, size_t *which,
                            int *status)
{
    long K = *k;

    for (;;) {
        double t = (double)K * p->h;
        size_t i;

        for (i = 0; i < p->n_calls; i++) {
            const Call *c = &p->calls[i];
            int s = c->function(c->component, c->vr, c->n, c->values);
            if (s > 1) {
                *k = K;
                *which = i;
                *status = s;
                return EXCHANGE_FAILED;
            }
        }
        if (K % p->every == 0) {
            memcpy(p->records + *n_recorded * p->width, p->row, p->width * sizeof(double));
            (*n_recorded)++;
            *pending_k = -1;
        } else {
            memcpy(p->pending, p->row, p->width * sizeof(double));
            *pending_k = K;
        }
        for (i = 0; i < p->n_bounds; i++)
            if (!(fabs(p->row[p->bounds[i].index]) <= p->bounds[i].bound)) { /* also NaN */
                *k = K;
                *which = i;
                return BOUND;
            }
        if (K == p->n_steps) {
            *k = K;
            return DONE;
        }
        for (i = 0; i < p->n_fmus; i++) {
            int s = p->steps[i].function(p->steps[i].component, t, p->h, 1);
            if (s > 1) {
                *k = K;
                *which = i;
                *status = s;
                return STEP_FAILED;
            }
        }
        K++;
        if (p->progress_every > 0 && K % p->progress_every == 0) {
            *k = K;
            return PROGRESS;
        }
    }
}
