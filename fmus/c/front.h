/*
 * front.h: the FMI front that every hoverfmu FMU exports, of either kind and
 * either FMI version, as the back ends see it: version-neutral types.
 *
 * front.c, front_checks.c and front_state.c are the core, written once for
 * FMI 2.0 and FMI 3.0: the registry of live instances, the life-cycle state
 * machine, status and logging (front.c); the checks of every argument (value
 * references and types, causality and variability of what is set, values,
 * the GUID or instantiation token, names: front_checks.c; times: front.c;
 * FMU state pointers: front_state.c); FMU-state snapshots and their
 * serialization (front_state.c).
 * Two thin API layers call it: fmi2.c (the fmi2* functions) and fmi3.c (the
 * fmi3* functions, native kind only); an FMU carries one of them.  Only
 * calls that pass reach the back end, which runs the model:
 *   native.c            the model in C (Co-Simulation and Model Exchange);
 *   pythonfmu_backend.c pythonfmu's binary, which runs the model in Python
 *                       (FMI 2.0 only).
 * The variable table comes from the model's Python VARIABLES, generated
 * into model_interface.c by hoverfmu's build (fmus/interface_c.py).
 *
 * Portable C99 (GCC, Clang, MinGW, MSVC); the few system calls are in
 * platform.c.
 */

#ifndef HOVERFMU_FRONT_H
#define HOVERFMU_FRONT_H

#include <stddef.h>

#include "visibility.h"

/* ---- neutral types ------------------------------------------------------------ */

/* The statuses of both versions: fmi2Status and fmi3Status have these values. */
typedef enum { HV_OK = 0, HV_WARNING = 1, HV_DISCARD = 2, HV_ERROR = 3, HV_FATAL = 4 } HvStatus;
/* The interface of an instance, numbered as fmi2Type (fmi2ModelExchange, fmi2CoSimulation). */
typedef enum { HV_MODEL_EXCHANGE = 0, HV_CO_SIMULATION = 1 } HvInterface;
typedef unsigned int HvValueReference; /* fmi2ValueReference, fmi3ValueReference (uint32_t) */
typedef int HvInteger;                 /* fmi2Integer, fmi3Int32 */
typedef int HvBoolean;                 /* 0 or 1 (fmi2Boolean; fmi3.c converts fmi3Boolean) */

/* ---- the variable table (generated from VARIABLES) ----------------------- */

/* The four types of the table (FMI 2.0 Real, Integer, Boolean, String; FMI 3.0 Float64, Int32,
   Boolean, String), then the other FMI 3.0 types: no variable has one, so the front refuses every
   value reference given to their getters and setters. */
typedef enum {
    HV_REAL, HV_INTEGER, HV_BOOLEAN, HV_STRING,
    HV_FLOAT32, HV_INT8, HV_UINT8, HV_INT16, HV_UINT16, HV_UINT32, HV_INT64, HV_UINT64, HV_BINARY, HV_CLOCK,
    HV_N_TYPES
} HvType;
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
    int derivative_order;           /* Co-Simulation: an output's highest time derivative the back end gives;
                                       an input's 1 when the back end follows its derivative over a step (Var's
                                       derivatives in fmus/common/variables.py; 0 for the pythonfmu kind) */
} HvVariable;

typedef struct {
    const char *name;               /* modelName and modelIdentifier */
    const char *guid;               /* FMI 2.0 guid, FMI 3.0 instantiationToken */
    size_t n_variables;
    const HvVariable *variables;    /* indexed by value reference */
    size_t n_states;                /* continuous states (Model Exchange) */
    const HvValueReference *states;
    const HvValueReference *derivatives;
    int model_exchange;             /* the FMU offers Model Exchange */
    int needs_resources;            /* the back end reads the FMU's resources folder */
} HvModelInfo;
/* FMI 3.0 declares the independent variable `time` with value reference n_variables, after every
   variable of the table, so that each keeps its FMI 2.0 value reference. */

HV_INTERNAL extern const HvModelInfo hv_model_info; /* model_interface.c */

/* ---- life-cycle states (FMI 2.0 sections 3.2.3 and 4.2.4; FMI 3.0 sections 2.3, 3.2, 4.2) ---- */

typedef enum {
    HV_INSTANTIATED = 1 << 0,
    HV_INITIALIZATION_MODE = 1 << 1,
    HV_STEP_COMPLETE = 1 << 2,      /* Co-Simulation, initialized: FMI 2.0 step complete, FMI 3.0 Step Mode */
    HV_EVENT_MODE = 1 << 3,         /* Model Exchange */
    HV_CONTINUOUS_TIME_MODE = 1 << 4,
    HV_TERMINATED = 1 << 5,
    HV_ERROR_STATE = 1 << 6,              /* after an error (FMI 3.0: Terminated by fmi3Error) */
    HV_FATAL_STATE = 1 << 7
} HvState;

typedef struct HvInstance HvInstance;

/* ---- the back end ---------------------------------------------------------- */

/* Every function returns HV_OK, or HV_ERROR / HV_FATAL after logging the
   reason with hv_log_error (during an FMI 3.0 step that reports HV_DISCARD,
   see hv_log_error).  Values arrive checked: known value references of the
   right type, settable now, finite Reals within their constraints, valid
   UTF-8 strings among the allowed choices, Booleans 0 or 1. */
typedef struct {
    /* A new model; resource_dir is the resources folder as a path (NULL when the
       model needs none).  On failure return NULL with the reason in why. */
    void *(*instantiate)(HvInstance *front, HvInterface type, const char *resource_dir, char *why, size_t why_size);
    void (*free_instance)(void *model);
    HvStatus (*setup_experiment)(void *model, double start_time);
    HvStatus (*enter_initialization)(void *model);
    HvStatus (*exit_initialization)(void *model);
    HvStatus (*terminate)(void *model);
    HvStatus (*reset)(void *model);
    /* values: double, HvInteger, HvBoolean or const char * arrays */
    HvStatus (*get)(void *model, HvType type, const HvValueReference vr[], size_t nvr, void *values);
    HvStatus (*set)(void *model, HvType type, const HvValueReference vr[], size_t nvr, const void *values);
    /* Advance over [t, t + h].  keep_on_failure: a step that fails leaves the model as it was before it
       (FMI 3.0's fmi3Discard); else as the failure left it (FMI 2.0's fmi2Error). */
    HvStatus (*do_step)(void *model, double t, double h, int keep_on_failure);
    /* FMU states: opaque snapshots of the model; serialized bytes are malloc'd */
    HvStatus (*save)(void *model, void **snapshot);
    HvStatus (*restore)(void *model, void *snapshot);
    void (*discard)(void *model, void *snapshot);
    HvStatus (*serialize)(void *model, void *snapshot, unsigned char **bytes, size_t *size);
    HvStatus (*deserialize)(void *model, const unsigned char *bytes, size_t size, void **snapshot);
    /* Model Exchange (NULL in a back end without it) */
    HvStatus (*set_time)(void *model, double t);
    HvStatus (*set_states)(void *model, const double x[]);
    HvStatus (*get_states)(void *model, double x[]);
    HvStatus (*get_derivatives)(void *model, double dx[]);
    /* FMI 3.0's Initialization Mode: compute the initial values (outputs, states, derivatives) from the
       parameters and inputs set so far, so that getters return them (NULL: getters return what is stored) */
    HvStatus (*initial_values)(void *model);
    /* Co-Simulation's derivatives, for value references whose derivative_order allows them (NULL in a back end
       whose table declares none): the first derivatives of Real inputs for the next step only (FMI 2.0
       section 4.2.1), and the order[k]-th time derivative of output vr[k] at the current communication point */
    HvStatus (*set_input_derivatives)(void *model, const HvValueReference vr[], size_t nvr, const double value[]);
    HvStatus (*get_output_derivatives)(void *model, const HvValueReference vr[], size_t nvr, const HvInteger order[],
                                       double value[]);
} HvBackend;

HV_INTERNAL extern const HvBackend hv_backend; /* native.c or pythonfmu_backend.c */

/* ---- services of the front for the back ends ------------------------------ */

/* Log a message as text (printf-style arguments) through the importer's
   logger, as its FMI version and the logging settings allow (FMI 2.0:
   warnings and errors always, other statuses only with logging on; FMI 3.0:
   the enabled categories).  The text is prefixed "<model> '<instance>': ". */
HV_INTERNAL void hv_log(HvInstance *front, HvStatus status, const char *format, ...);
/* Log an error and return its status: HV_ERROR, except inside an FMI 3.0
   fmi3DoStep, where a step that cannot be completed is HV_DISCARD (the step
   is undone and the importer told to terminate). */
HV_INTERNAL HvStatus hv_log_error(HvInstance *front, const char *format, ...);
/* hv_log_error for a step too long to compute: inside fmi3DoStep an
   importer may retry a shorter one (terminateSimulation stays false). */
HV_INTERNAL HvStatus hv_step_too_long(HvInstance *front, const char *format, ...);
/* Pass a finished message on unchanged (pythonfmu's messages carry their own prefix). */
HV_INTERNAL void hv_pass_on(HvInstance *front, HvStatus status, const char *category, const char *text);
HV_INTERNAL const char *hv_instance_name(const HvInstance *front);
/* The name of the FMI function in progress ("fmi2Reset", "fmi3Reset"), for messages. */
HV_INTERNAL const char *hv_function(const HvInstance *front);
/* FMI 2.0 instances: the importer's fmi2CallbackFunctions (NULL for FMI 3.0). */
HV_INTERNAL const void *hv_fmi2_callbacks(const HvInstance *front);
/* The shortest "%g" text that reads back as value ("nan", "inf", "-inf"), as
   fmus/common/variables.py short_real: both kinds word their messages alike. */
HV_INTERNAL const char *hv_short_real(double value, char *out, size_t size);

#endif
