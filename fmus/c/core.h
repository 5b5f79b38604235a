/*
 * core.h: the version-neutral core of the front (front.c, front_checks.c,
 * front_state.c) as the two API layers see it, fmi2.c and fmi3.c.
 *
 * A layer turns each FMI function into one call of the core: it names the
 * function (for messages), says in which states the function is allowed
 * (FMI 2.0 and FMI 3.0 allow some functions in different states) and which
 * interface it belongs to, and converts the few types that differ (fmi3Boolean,
 * the out-arguments of fmi3DoStep).  Every call first finds the instance
 * among the live ones (a pointer this library never handed out, or one
 * already freed, is refused without being read), then checks the interface,
 * the state and every argument before anything changes.  A refused call
 * returns HV_ERROR with a one-line message naming the function and the cause,
 * and leaves the instance in the state 'error'.
 */

#ifndef HOVERFMU_CORE_H
#define HOVERFMU_CORE_H

#include <stddef.h>

#include "front.h"
#include "visibility.h"

/* Deliver a finished message to the importer: target is the layer's copy of
   its callbacks (hv_create's log_target). */
typedef void HvDeliver(const void *target, const char *instance, HvStatus status, const char *category,
                       const char *text);

/* What differs between FMI 2.0 and FMI 3.0 beyond the functions themselves. */
typedef struct {
    int version;                          /* 2 or 3 */
    const char *state_names[8];           /* by bit of HvState: 'step complete' or 'Step Mode' */
    const char *type_names[HV_N_TYPES];   /* 'Real' or 'Float64' */
    const char *vr_name, *nvr_name, *values_name; /* the argument names of the getters and setters */
    HvDeliver *deliver;
} HvApi;

/* The groups of states the tables of docs/fmi-calls.md use. */
#define HV_ALIVE (HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_STEP_COMPLETE | HV_EVENT_MODE \
                  | HV_CONTINUOUS_TIME_MODE | HV_TERMINATED | HV_ERROR_STATE)
#define HV_INITIALIZED (HV_STEP_COMPLETE | HV_EVENT_MODE | HV_CONTINUOUS_TIME_MODE)

/* Which interface a function belongs to: both, Co-Simulation or Model Exchange only. */
typedef enum { HV_EITHER_INTERFACE, HV_CS_ONLY, HV_ME_ONLY } HvFunctionInterface;

/* ---- instances -------------------------------------------------------------------------------- */

/* The instance behind an importer's handle if it is live, its interface is the function's and its
   state one of allowed (HV_FATAL_STATE in allowed: also after fmi2Fatal); else NULL with the answer in
   *status (logged, unless there is no instance to log through). */
HV_INTERNAL HvInstance *hv_enter(void *handle, const char *function, int allowed, HvFunctionInterface interface,
                                 HvStatus *status);
/* Refuse the call: log "<function>: <cause>" as an error, enter the state 'error', return HV_ERROR. */
HV_INTERNAL HvStatus hv_refuse(HvInstance *s, const char *function, const char *format, ...);
/* Leave with status: an error puts the instance into the state 'error', fatal into 'fatal'. */
HV_INTERNAL HvStatus hv_finish(HvInstance *s, HvStatus status);

/* Log why an instantiation failed, before there is an instance (target: as for hv_create). */
HV_INTERNAL void hv_refuse_instantiation(const HvApi *api, const void *target, const char *function,
                                         const char *name, const char *why);
/* The checks every instantiation makes, in order: instanceName not NULL, valid UTF-8, not empty nor
   white space only;
   the token (token_name: "fmuGUID" or "instantiationToken") this FMU's.  0 and the message logged
   when one fails. */
HV_INTERNAL int hv_instance_name_ok(const HvApi *api, const void *target, const char *function, const char *name);
HV_INTERNAL int hv_token_ok(const HvApi *api, const void *target, const char *function, const char *name,
                            const char *token, const char *token_name);
/* A new instance in the state instantiated: the back end's model for resource_dir (a path or NULL).
   log_target: the layer's malloc'd copy of the importer's logging callbacks (the instance owns and
   frees it).  fmi2_callbacks: FMI 2.0's fmi2CallbackFunctions inside it (else NULL).  NULL and the
   message logged on failure (log_target then freed). */
HV_INTERNAL HvInstance *hv_create(const HvApi *api, void *log_target, const void *fmi2_callbacks,
                                  const char *function, const char *name, HvInterface type,
                                  const char *resource_dir, int logging_on);
HV_INTERNAL void hv_free(void *handle);

HV_INTERNAL HvInterface hv_interface(const HvInstance *s);
HV_INTERNAL HvState hv_state(const HvInstance *s);
HV_INTERNAL double hv_time(const HvInstance *s);
HV_INTERNAL int hv_valid_utf8(const char *text);
HV_INTERNAL int hv_finite_number(double x);

/* ---- the functions of both versions ----------------------------------------------------------- */

HV_INTERNAL HvStatus hv_set_debug_logging(void *handle, const char *function, int allowed, int logging_on,
                                          size_t n_categories, const char *const categories[]);
/* FMI 2.0's fmi2SetupExperiment; FMI 3.0's fmi3EnterInitializationMode does its checks with
   hv_enter_initialization (experiment not NULL). */
typedef struct {
    int tolerance_defined;
    double tolerance, start_time;
    int stop_defined;
    double stop_time;
} HvExperiment;
HV_INTERNAL HvStatus hv_setup_experiment(void *handle, const char *function, int allowed,
                                         const HvExperiment *experiment);
HV_INTERNAL HvStatus hv_enter_initialization(void *handle, const char *function, int allowed,
                                             const HvExperiment *experiment);
HV_INTERNAL HvStatus hv_exit_initialization(void *handle, const char *function, int allowed);
HV_INTERNAL HvStatus hv_terminate(void *handle, const char *function, int allowed);
HV_INTERNAL HvStatus hv_reset(void *handle, const char *function, int allowed);

/* Getters and setters of type (values as for HvBackend.get).  n_values: the length of values
   (FMI 3.0's nValues; FMI 2.0: nvr), which must be nvr, since every variable is a scalar. */
HV_INTERNAL HvStatus hv_get(void *handle, const char *function, int allowed, HvType type,
                            const HvValueReference vr[], size_t nvr, void *values, size_t n_values);
HV_INTERNAL HvStatus hv_set(void *handle, const char *function, int allowed, HvType type,
                            const HvValueReference vr[], size_t nvr, const void *values, size_t n_values);

/* Co-Simulation's input derivatives (FMI 2.0's fmi2SetRealInputDerivatives) and output derivatives
   (fmi2GetRealOutputDerivatives, fmi3GetOutputDerivatives: n_values as for hv_get), checked against the
   table's derivative_order (front.h); a model that declares none refuses every non-empty call as "not
   provided". */
HV_INTERNAL HvStatus hv_set_input_derivatives(void *handle, const char *function, int allowed,
                                              const HvValueReference vr[], size_t nvr, const HvInteger order[],
                                              const double value[]);
HV_INTERNAL HvStatus hv_get_output_derivatives(void *handle, const char *function, int allowed,
                                               const HvValueReference vr[], size_t nvr, const HvInteger order[],
                                               double value[], size_t n_values);

/* FMU states */
HV_INTERNAL HvStatus hv_get_fmu_state(void *handle, const char *function, int allowed, void **state);
HV_INTERNAL HvStatus hv_set_fmu_state(void *handle, const char *function, int allowed, void *state);
HV_INTERNAL HvStatus hv_free_fmu_state(void *handle, const char *function, int allowed, void **state);
HV_INTERNAL HvStatus hv_serialized_size(void *handle, const char *function, int allowed, void *state,
                                        size_t *size);
HV_INTERNAL HvStatus hv_serialize(void *handle, const char *function, int allowed, void *state,
                                  unsigned char bytes[], size_t size);
HV_INTERNAL HvStatus hv_deserialize(void *handle, const char *function, int allowed, const unsigned char bytes[],
                                    size_t size, void **state);

/* Co-Simulation: a step from t to t + h.  FMI 2.0 (keep_on_failure 0): a failure is HV_ERROR.
   FMI 3.0 (1): a step that cannot be completed is undone and answers HV_DISCARD, the instance staying
   where it was; *retry_shorter tells whether a shorter step may succeed (it was too long to compute).
   null_argument: the name of an out-argument the layer found NULL (refused before the step), else NULL. */
HV_INTERNAL HvStatus hv_do_step(void *handle, const char *function, int allowed, double t, double h,
                                int keep_on_failure, int *retry_shorter, const char *null_argument);

/* Model Exchange.  Entering Event Mode, a completed integrator step and the end of the initialization
   set how far back hv_set_time may go: not before the start time, the last event or the completed
   integrator step before the last (FMI 2.0 section 3.2.2, FMI 3.0 section 3.2.1).  null_argument: as for
   hv_do_step. */
HV_INTERNAL HvStatus hv_enter_mode(void *handle, const char *function, int allowed, HvState mode);
HV_INTERNAL HvStatus hv_completed_integrator_step(void *handle, const char *function, int allowed,
                                                  const char *null_argument);
HV_INTERNAL HvStatus hv_set_time(void *handle, const char *function, int allowed, double time);
HV_INTERNAL HvStatus hv_set_states(void *handle, const char *function, int allowed, const double x[], size_t nx);
HV_INTERNAL HvStatus hv_get_states(void *handle, const char *function, int allowed, double x[], size_t nx);
HV_INTERNAL HvStatus hv_get_derivatives(void *handle, const char *function, int allowed, double dx[], size_t nx);
HV_INTERNAL HvStatus hv_get_nominals(void *handle, const char *function, int allowed, double x[], size_t nx);
HV_INTERNAL HvStatus hv_get_event_indicators(void *handle, const char *function, int allowed, size_t ni);

#endif
