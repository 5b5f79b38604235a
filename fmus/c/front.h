/*
 * front.h: the FMI 2.0 front that every hoverfmu FMU exports, of either kind.
 *
 * front.c implements the FMI 2.0 functions once: the life-cycle state
 * machine, the checks of every argument (value references and types,
 * causality and variability of what is set, values, times, GUID, fmuType,
 * resource location, names, FMU state pointers), status and logging.  Only
 * calls that pass reach the back end, which runs the model:
 *   native.c            the model in C (Co-Simulation and Model Exchange);
 *   pythonfmu_backend.c pythonfmu's binary, which runs the model in Python.
 * The variable table comes from the model's Python VARIABLES, generated
 * into model_interface.c by hoverfmu's build (fmus/interface_c.py).
 *
 * Portable C99 (GCC, Clang, MinGW, MSVC); the few system calls are in
 * platform.c.
 */

#ifndef HOVERFMU_FRONT_H
#define HOVERFMU_FRONT_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "visibility.h"

/* ---- the variable table (generated from VARIABLES) ----------------------- */

typedef enum { HV_REAL, HV_INTEGER, HV_BOOLEAN, HV_STRING } HvType;
typedef enum { HV_PARAMETER, HV_INPUT, HV_OUTPUT, HV_LOCAL } HvCausality;
typedef enum { HV_CHECK_NONE, HV_CHECK_POSITIVE, HV_CHECK_NONNEGATIVE, HV_CHECK_CHOICE } HvCheck;

typedef struct {
    const char *name;
    const char *unit;               /* "" when it has none */
    HvType type;
    HvCausality causality;
    HvCheck check;                  /* parameters only */
    const char *const *choices;     /* HV_CHECK_CHOICE: NULL-terminated */
    double start;                   /* Real, Integer and Boolean start values */
    const char *start_string;       /* String start value, else NULL */
} HvVariable;

typedef struct {
    const char *name;               /* modelName and modelIdentifier */
    const char *guid;
    size_t n_variables;
    const HvVariable *variables;    /* indexed by value reference */
    size_t n_states;                /* continuous states (Model Exchange) */
    const fmi2ValueReference *states;
    const fmi2ValueReference *derivatives;
    int model_exchange;             /* the FMU offers Model Exchange */
    int needs_resources;            /* the back end reads the FMU's resources folder */
} HvModelInfo;

HV_INTERNAL extern const HvModelInfo hv_model_info; /* model_interface.c */

/* ---- life-cycle states (FMI 2.0 sections 3.2.3 and 4.2.4) ----------------- */

typedef enum {
    HV_INSTANTIATED = 1 << 0,
    HV_INITIALIZATION_MODE = 1 << 1,
    HV_STEP_COMPLETE = 1 << 2,      /* Co-Simulation, initialized */
    HV_EVENT_MODE = 1 << 3,         /* Model Exchange */
    HV_CONTINUOUS_TIME_MODE = 1 << 4,
    HV_TERMINATED = 1 << 5,
    HV_ERROR = 1 << 6,
    HV_FATAL = 1 << 7
} HvState;

typedef struct HvInstance HvInstance;

/* ---- the back end ---------------------------------------------------------- */

/* Every function returns fmi2OK, or fmi2Error / fmi2Fatal after logging the
   reason with hv_log_error.  Values arrive checked: known value references of
   the right type, settable now, finite Reals within their constraints, valid
   UTF-8 strings among the allowed choices. */
typedef struct {
    /* A new model; resource_dir is the decoded resources folder (NULL when the
       model needs none).  On failure return NULL with the reason in why. */
    void *(*instantiate)(HvInstance *front, fmi2Type type, const char *resource_dir,
                         char *why, size_t why_size);
    void (*free_instance)(void *model);
    fmi2Status (*setup_experiment)(void *model, fmi2Real start_time);
    fmi2Status (*enter_initialization)(void *model);
    fmi2Status (*exit_initialization)(void *model);
    fmi2Status (*terminate)(void *model);
    fmi2Status (*reset)(void *model);
    fmi2Status (*get)(void *model, HvType type, const fmi2ValueReference vr[], size_t nvr, void *values);
    fmi2Status (*set)(void *model, HvType type, const fmi2ValueReference vr[], size_t nvr,
                      const void *values);
    fmi2Status (*do_step)(void *model, fmi2Real t, fmi2Real h);
    /* FMU states: opaque snapshots of the model; serialized bytes are malloc'd */
    fmi2Status (*save)(void *model, void **snapshot);
    fmi2Status (*restore)(void *model, void *snapshot);
    void (*discard)(void *model, void *snapshot);
    fmi2Status (*serialize)(void *model, void *snapshot, unsigned char **bytes, size_t *size);
    fmi2Status (*deserialize)(void *model, const unsigned char *bytes, size_t size, void **snapshot);
    /* Model Exchange (NULL in a back end without it) */
    fmi2Status (*set_time)(void *model, fmi2Real t);
    fmi2Status (*set_states)(void *model, const fmi2Real x[]);
    fmi2Status (*get_states)(void *model, fmi2Real x[]);
    fmi2Status (*get_derivatives)(void *model, fmi2Real dx[]);
} HvBackend;

HV_INTERNAL extern const HvBackend hv_backend; /* native.c or pythonfmu_backend.c */

/* ---- services of the front for the back ends ------------------------------ */

/* Log a message as text (printf-style arguments) through the importer's
   logger: warnings and errors always, other statuses only with logging on.
   The text is prefixed "<model> '<instance>': ". */
HV_INTERNAL void hv_log(HvInstance *front, fmi2Status status, const char *format, ...);
/* hv_log with fmi2Error; returns fmi2Error. */
HV_INTERNAL fmi2Status hv_log_error(HvInstance *front, const char *format, ...);
/* Pass a finished message on unchanged (pythonfmu's messages carry their own prefix). */
HV_INTERNAL void hv_pass_on(HvInstance *front, fmi2Status status, const char *category, const char *text);
HV_INTERNAL const char *hv_instance_name(const HvInstance *front);
HV_INTERNAL const fmi2CallbackFunctions *hv_callbacks(const HvInstance *front);
HV_INTERNAL int hv_logging_on(const HvInstance *front);
/* The shortest "%g" text that reads back as value ("nan", "inf", "-inf"), as
   fmus/common/variables.py short_real: both kinds word their messages alike. */
HV_INTERNAL const char *hv_short_real(double value, char *out, size_t size);

#endif
