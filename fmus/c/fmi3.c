/*
 * fmi3.c: the FMI 3.0 functions of every hoverfmu FMU of FMI 3.0 (native
 * kind), a thin layer over the version-neutral core (core.h, front.c) that
 * also serves FMI 2.0 (fmi2.c).
 *
 * What is FMI 3.0's own is here: every fmi3* function of the standard's
 * headers; the states each one is allowed in (FMI 3.0 sections 2.3, 3.2 and
 * 4.2; an instance that returned fmi3Error is in the state 'error', which
 * allows what Terminated allows: the getters, the FMU-state functions,
 * fmi3SetDebugLogging, fmi3Reset and fmi3FreeInstance); the resource
 * location as a native path; the logger (fmi3LogMessageCallback, called only
 * for the enabled categories, '#' escaped); fmi3Boolean (C99 bool) values;
 * and fmi3DoStep's report: a step that cannot be completed is undone and
 * answers fmi3Discard with terminateSimulation (the importer may instead
 * retry a shorter step when the step was too long to compute).  What the FMU
 * does not have (Scheduled Execution, Event Mode in Co-Simulation, clocks,
 * structural parameters, directional and adjoint derivatives, per-element
 * dependencies, output derivatives, variables of the types other than
 * Float64, Int32, Boolean and String) is refused with a message, as its
 * capability flags say.  The table of what each function checks is
 * docs/fmi-calls.md.
 */

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"
#include "fmi3Functions.h"

/* The core's neutral types hold FMI 3.0's on every platform this is built for. */
typedef char hv_check_value_reference[sizeof(fmi3ValueReference) == sizeof(HvValueReference) ? 1 : -1];
typedef char hv_check_int32[sizeof(fmi3Int32) == sizeof(HvInteger) ? 1 : -1];

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Target;

/* FMI 3.0 lets a message name a variable as #<value reference>#, so a '#' of the text is doubled. */
static void deliver(const void *target, const char *instance, HvStatus status, const char *category,
                    const char *text)
{
    const Target *to = (const Target *)target;
    char buffer[2048], *escaped = buffer;
    size_t length = strlen(text), hashes = 0, i, j;

    (void)instance; /* the environment identifies the instance */
    if (to == NULL || to->log_message == NULL)
        return;
    for (i = 0; i < length; i++)
        hashes += text[i] == '#';
    if (hashes == 0) {
        to->log_message(to->environment, (fmi3Status)status, category, text);
        return;
    }
    if (length + hashes + 1 > sizeof buffer && (escaped = (char *)malloc(length + hashes + 1)) == NULL) {
        to->log_message(to->environment, (fmi3Status)status, category, "(no memory for the message)");
        return;
    }
    for (i = j = 0; i <= length; i++) {
        escaped[j++] = text[i];
        if (text[i] == '#')
            escaped[j++] = '#';
    }
    to->log_message(to->environment, (fmi3Status)status, category, escaped);
    if (escaped != buffer)
        free(escaped);
}

static const HvApi api = {
    3,
    { "Instantiated", "Initialization Mode", "Step Mode", "Event Mode", "Continuous-Time Mode", "Terminated",
      "error", "fatal" },
    { "a Float64", "an Int32", "a Boolean", "a String", "a Float32", "an Int8", "a UInt8", "an Int16", "a UInt16",
      "a UInt32", "an Int64", "a UInt64", "a Binary", "a Clock" },
    "valueReferences", "nValueReferences", "values",
    deliver,
};

/* The states of the tables (docs/fmi-calls.md). */
#define AFTER_START (HV_INITIALIZATION_MODE | HV_INITIALIZED | HV_TERMINATED | HV_ERROR_STATE)
#define READABLE (HV_INSTANTIATED | AFTER_START)                              /* fmi3Get{VariableType} */
#define SETTABLE_FLOAT64 (HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_INITIALIZED)
#define SETTABLE_OTHER (HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_STEP_COMPLETE | HV_EVENT_MODE)
#define ME_READABLE (HV_INITIALIZATION_MODE | HV_EVENT_MODE | HV_CONTINUOUS_TIME_MODE | HV_TERMINATED | HV_ERROR_STATE)

#define BEGIN(function, allowed, interface) \
    HvStatus status_; \
    HvInstance *s = hv_enter(instance, function, allowed, interface, &status_); \
    if (s == NULL) \
        return (fmi3Status)status_

/* ---- instantiation ------------------------------------------------------------------------ */

/* A resource path as FMI 3.0 passes it: an absolute native path with a trailing separator (section
   2.3.1); NULL when the importer cannot provide one.  The trailing separators go. */
static int resource_path(const char *given, char *path, size_t size, char *why, size_t why_size)
{
    size_t n;

    if (given == NULL) {
        snprintf(why, why_size, "resourcePath is NULL, but the FMU needs its resources folder");
        return 0;
    }
    n = strlen(given);
    if (n + 1 > size) {
        snprintf(why, why_size, "resourcePath is too long");
        return 0;
    }
    if (!hv_valid_utf8(given)) {
        snprintf(why, why_size, "resourcePath is not valid UTF-8");
        return 0;
    }
    memcpy(path, given, n + 1);
    while (n > 1 && (path[n - 1] == '/' || path[n - 1] == '\\'))
        path[--n] = '\0';
    return 1;
}

/* The checks and the creation shared by both interfaces; extra: a check of the interface's own
   arguments that failed (its message), else NULL. */
static fmi3Instance instantiate(const char *function, HvInterface type, fmi3String instanceName,
                                fmi3String instantiationToken, fmi3String resourcePath, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage,
                                const char *extra)
{
    char why[1200], path[4096];
    Target given, *target;
    const Target *logger = loggingOn ? &given : NULL; /* with logging off the logger must not be called */

    given.environment = environment;
    given.log_message = logMessage;
    if (!hv_instance_name_ok(&api, logger, function, instanceName))
        return NULL;
    if (type == HV_MODEL_EXCHANGE && !hv_model_info.model_exchange) {
        hv_refuse_instantiation(&api, logger, function, instanceName,
                                "this FMU offers Co-Simulation only (its model description has no <ModelExchange>)");
        return NULL;
    }
    if (!hv_token_ok(&api, logger, function, instanceName, instantiationToken, "instantiationToken"))
        return NULL;
    if (extra != NULL) {
        hv_refuse_instantiation(&api, logger, function, instanceName, extra);
        return NULL;
    }
    if (hv_model_info.needs_resources && !resource_path(resourcePath, path, sizeof path, why, sizeof why)) {
        hv_refuse_instantiation(&api, logger, function, instanceName, why);
        return NULL;
    }
    target = (Target *)malloc(sizeof *target);
    if (target == NULL) {
        hv_refuse_instantiation(&api, logger, function, instanceName, "out of memory");
        return NULL;
    }
    *target = given;
    return hv_create(&api, target, NULL, function, instanceName, type, hv_model_info.needs_resources ? path : NULL,
                     loggingOn);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", HV_MODEL_EXCHANGE, instanceName, instantiationToken,
                       resourcePath, loggingOn, instanceEnvironment, logMessage, NULL);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    const char *extra = NULL;

    (void)visible;
    (void)earlyReturnAllowed; /* the FMU never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* nor calls it: providesIntermediateUpdate is false */
    if (eventModeUsed)
        extra = "eventModeUsed is true, but the FMU has no Event Mode in Co-Simulation (hasEventMode is false)";
    else if (nRequiredIntermediateVariables > 0)
        extra = "requiredIntermediateVariables must be empty: the FMU provides no intermediate update "
                "(providesIntermediateUpdate is false)";
    return instantiate("fmi3InstantiateCoSimulation", HV_CO_SIMULATION, instanceName, instantiationToken,
                       resourcePath, loggingOn, instanceEnvironment, logMessage, extra);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    Target given;

    (void)instantiationToken; (void)resourcePath; (void)visible; (void)clockUpdate; (void)lockPreemption;
    (void)unlockPreemption;
    given.environment = instanceEnvironment;
    given.log_message = logMessage;
    hv_refuse_instantiation(&api, loggingOn ? &given : NULL, "fmi3InstantiateScheduledExecution",
                            instanceName != NULL && hv_valid_utf8(instanceName) ? instanceName : "?",
                            "this FMU offers no Scheduled Execution (its model description has no "
                            "<ScheduledExecution>)");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { hv_free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    return (fmi3Status)hv_set_debug_logging(instance, "fmi3SetDebugLogging", HV_ALIVE, loggingOn, nCategories,
                                            categories);
}

/* ---- life cycle ------------------------------------------------------------------------------ */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    HvExperiment experiment;

    experiment.tolerance_defined = toleranceDefined;
    experiment.tolerance = tolerance;
    experiment.start_time = startTime;
    experiment.stop_defined = stopTimeDefined;
    experiment.stop_time = stopTime;
    return (fmi3Status)hv_enter_initialization(instance, "fmi3EnterInitializationMode", HV_INSTANTIATED, &experiment);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    return (fmi3Status)hv_exit_initialization(instance, "fmi3ExitInitializationMode", HV_INITIALIZATION_MODE);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterEventMode", HV_ALIVE, HV_EITHER_INTERFACE);
    if (hv_interface(s) == HV_CO_SIMULATION)
        return (fmi3Status)hv_refuse(s, "fmi3EnterEventMode",
                                     "the FMU has no Event Mode in Co-Simulation (hasEventMode is false)");
    return (fmi3Status)hv_enter_mode(instance, "fmi3EnterEventMode", HV_CONTINUOUS_TIME_MODE, HV_EVENT_MODE);
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    return (fmi3Status)hv_terminate(instance, "fmi3Terminate", HV_INITIALIZED);
}

fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)hv_reset(instance, "fmi3Reset", HV_ALIVE); }

/* ---- variables ---------------------------------------------------------------------------------- */

#define GETTER(Name, ctype, hvtype)                                                                         \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],             \
                             size_t nValueReferences, ctype values[], size_t nValues)                       \
    {                                                                                                       \
        return (fmi3Status)hv_get(instance, "fmi3Get" #Name, READABLE, hvtype,                              \
                                  (const HvValueReference *)valueReferences, nValueReferences, (void *)values, \
                                  nValues);                                                                 \
    }

#define SETTER(Name, ctype, hvtype, allowed)                                                                \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],             \
                             size_t nValueReferences, const ctype values[], size_t nValues)                 \
    {                                                                                                       \
        return (fmi3Status)hv_set(instance, "fmi3Set" #Name, allowed, hvtype,                               \
                                  (const HvValueReference *)valueReferences, nValueReferences,              \
                                  (const void *)values, nValues);                                           \
    }

GETTER(Float64, fmi3Float64, HV_REAL)
GETTER(Int32, fmi3Int32, HV_INTEGER)
GETTER(String, fmi3String, HV_STRING)
GETTER(Float32, fmi3Float32, HV_FLOAT32)
GETTER(Int8, fmi3Int8, HV_INT8)
GETTER(UInt8, fmi3UInt8, HV_UINT8)
GETTER(Int16, fmi3Int16, HV_INT16)
GETTER(UInt16, fmi3UInt16, HV_UINT16)
GETTER(UInt32, fmi3UInt32, HV_UINT32)
GETTER(Int64, fmi3Int64, HV_INT64)
GETTER(UInt64, fmi3UInt64, HV_UINT64)

SETTER(Float64, fmi3Float64, HV_REAL, SETTABLE_FLOAT64)
SETTER(Int32, fmi3Int32, HV_INTEGER, SETTABLE_OTHER)
SETTER(String, fmi3String, HV_STRING, SETTABLE_OTHER)
SETTER(Float32, fmi3Float32, HV_FLOAT32, SETTABLE_FLOAT64)
SETTER(Int8, fmi3Int8, HV_INT8, SETTABLE_OTHER)
SETTER(UInt8, fmi3UInt8, HV_UINT8, SETTABLE_OTHER)
SETTER(Int16, fmi3Int16, HV_INT16, SETTABLE_OTHER)
SETTER(UInt16, fmi3UInt16, HV_UINT16, SETTABLE_OTHER)
SETTER(UInt32, fmi3UInt32, HV_UINT32, SETTABLE_OTHER)
SETTER(Int64, fmi3Int64, HV_INT64, SETTABLE_OTHER)
SETTER(UInt64, fmi3UInt64, HV_UINT64, SETTABLE_OTHER)

/* Booleans: the core's are int, fmi3Boolean is bool; converted through a buffer (on the stack up to 64). */
enum { BOOLEANS_ON_STACK = 64 };

static HvBoolean *boolean_buffer(fmi3Instance instance, const char *function, size_t n, HvBoolean *stack,
                                 HvStatus *status)
{
    HvBoolean *buffer = n <= BOOLEANS_ON_STACK ? stack : (HvBoolean *)malloc(n * sizeof *buffer);

    if (buffer == NULL) {
        HvInstance *s = hv_enter(instance, function, HV_ALIVE, HV_EITHER_INTERFACE, status);
        if (s != NULL)
            *status = hv_refuse(s, function, "out of memory");
    }
    return buffer;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues)
{
    HvBoolean stack[BOOLEANS_ON_STACK] = { 0 }, *buffer = stack; /* read only once filled */
    HvStatus status = HV_OK;
    size_t i;

    if (values != NULL && nValues == nValueReferences
        && (buffer = boolean_buffer(instance, "fmi3GetBoolean", nValues, stack, &status)) == NULL)
        return (fmi3Status)status;
    status = hv_get(instance, "fmi3GetBoolean", READABLE, HV_BOOLEAN, (const HvValueReference *)valueReferences,
                    nValueReferences, values != NULL ? (void *)buffer : NULL, nValues);
    if (status <= HV_WARNING && values != NULL)
        for (i = 0; i < nValues; i++)
            values[i] = buffer[i] != 0;
    if (buffer != stack)
        free(buffer);
    return (fmi3Status)status;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues)
{
    HvBoolean stack[BOOLEANS_ON_STACK] = { 0 }, *buffer = stack; /* read only once filled */
    HvStatus status = HV_OK;
    size_t i;

    if (values != NULL && nValues == nValueReferences) { /* else the core refuses without reading */
        if ((buffer = boolean_buffer(instance, "fmi3SetBoolean", nValues, stack, &status)) == NULL)
            return (fmi3Status)status;
        for (i = 0; i < nValues; i++)
            buffer[i] = values[i] ? 1 : 0;
    }
    status = hv_set(instance, "fmi3SetBoolean", SETTABLE_OTHER, HV_BOOLEAN, (const HvValueReference *)valueReferences,
                    nValueReferences, values != NULL ? (const void *)buffer : NULL, nValues);
    if (buffer != stack)
        free(buffer);
    return (fmi3Status)status;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes; /* no variable is a Binary: every value reference is refused */
    return (fmi3Status)hv_get(instance, "fmi3GetBinary", READABLE, HV_BINARY, (const HvValueReference *)valueReferences,
                              nValueReferences, (void *)values, nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return (fmi3Status)hv_set(instance, "fmi3SetBinary", SETTABLE_OTHER, HV_BINARY,
                              (const HvValueReference *)valueReferences, nValueReferences, (const void *)values,
                              nValues);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    return (fmi3Status)hv_get(instance, "fmi3GetClock", READABLE, HV_CLOCK, (const HvValueReference *)valueReferences,
                              nValueReferences, (void *)values, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    return (fmi3Status)hv_set(instance, "fmi3SetClock", SETTABLE_OTHER, HV_CLOCK,
                              (const HvValueReference *)valueReferences, nValueReferences, (const void *)values,
                              nValueReferences);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    BEGIN("fmi3GetNumberOfVariableDependencies", HV_ALIVE, HV_EITHER_INTERFACE);
    (void)valueReference; (void)nDependencies;
    return (fmi3Status)hv_refuse(s, "fmi3GetNumberOfVariableDependencies", "not provided "
                                 "(providesPerElementDependencies is false; the ModelStructure declares the dependencies)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    BEGIN("fmi3GetVariableDependencies", HV_ALIVE, HV_EITHER_INTERFACE);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return (fmi3Status)hv_refuse(s, "fmi3GetVariableDependencies", "not provided "
                                 "(providesPerElementDependencies is false; the ModelStructure declares the dependencies)");
}

/* ---- FMU state -------------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)hv_get_fmu_state(instance, "fmi3GetFMUState", HV_ALIVE, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    return (fmi3Status)hv_set_fmu_state(instance, "fmi3SetFMUState", HV_ALIVE, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    return (fmi3Status)hv_free_fmu_state(instance, "fmi3FreeFMUState", HV_ALIVE, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    return (fmi3Status)hv_serialized_size(instance, "fmi3SerializedFMUStateSize", HV_ALIVE, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    return (fmi3Status)hv_serialize(instance, "fmi3SerializeFMUState", HV_ALIVE, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    return (fmi3Status)hv_deserialize(instance, "fmi3DeserializeFMUState", HV_ALIVE, serializedState, size, FMUState);
}

/* ---- what the FMU does not provide --------------------------------------------------------------------- */

#define DERIVATIVE_STATES (HV_INITIALIZATION_MODE | HV_INITIALIZED | HV_TERMINATED | HV_ERROR_STATE)

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetDirectionalDerivative", DERIVATIVE_STATES, HV_EITHER_INTERFACE);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)hv_refuse(s, "fmi3GetDirectionalDerivative",
                                 "not provided (providesDirectionalDerivatives is false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    BEGIN("fmi3GetAdjointDerivative", DERIVATIVE_STATES, HV_EITHER_INTERFACE);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    return (fmi3Status)hv_refuse(s, "fmi3GetAdjointDerivative", "not provided (providesAdjointDerivatives is false)");
}

#define NO_STRUCTURAL_PARAMETERS "the FMU has no structural parameters, so no Configuration Mode"

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterConfigurationMode", HV_ALIVE, HV_EITHER_INTERFACE);
    return (fmi3Status)hv_refuse(s, "fmi3EnterConfigurationMode", NO_STRUCTURAL_PARAMETERS);
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    BEGIN("fmi3ExitConfigurationMode", HV_ALIVE, HV_EITHER_INTERFACE);
    return (fmi3Status)hv_refuse(s, "fmi3ExitConfigurationMode", NO_STRUCTURAL_PARAMETERS);
}

#define NO_CLOCKS(function)                                                                              \
    BEGIN(function, HV_ALIVE, HV_EITHER_INTERFACE);                                                      \
    (void)valueReferences;                                                                               \
    return (fmi3Status)hv_refuse(s, function, "the FMU has no clocks (nValueReferences = %lu)",          \
                                 (unsigned long)nValueReferences)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    (void)intervals; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)shifts;
    NO_CLOCKS("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)intervals;
    NO_CLOCKS("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)shifts;
    NO_CLOCKS("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)counters; (void)resolutions;
    NO_CLOCKS("fmi3SetShiftFraction");
}

/* In Event Mode "ignored" when providesEvaluateDiscreteStates is false (section 2.3.6): nothing to do. */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    BEGIN("fmi3EvaluateDiscreteStates", HV_EVENT_MODE, HV_EITHER_INTERFACE);
    (void)s;
    return fmi3OK;
}

/* ---- Model Exchange ---------------------------------------------------------------------------------------- */

static int pointers_given(HvInstance *s, const char *function, const char *const names[], void *const pointers[],
                          size_t n, HvStatus *status)
{
    size_t i;

    for (i = 0; i < n; i++)
        if (pointers[i] == NULL) {
            *status = hv_refuse(s, function, "%s is NULL", names[i]);
            return 0;
        }
    return 1;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    static const char *const names[] = { "discreteStatesNeedUpdate", "terminateSimulation",
                                         "nominalsOfContinuousStatesChanged", "valuesOfContinuousStatesChanged",
                                         "nextEventTimeDefined", "nextEventTime" };
    void *pointers[6];
    HvStatus status;
    BEGIN("fmi3UpdateDiscreteStates", HV_EVENT_MODE, HV_ME_ONLY);
    pointers[0] = discreteStatesNeedUpdate; pointers[1] = terminateSimulation;
    pointers[2] = nominalsOfContinuousStatesChanged; pointers[3] = valuesOfContinuousStatesChanged;
    pointers[4] = nextEventTimeDefined; pointers[5] = nextEventTime;
    if (!pointers_given(s, "fmi3UpdateDiscreteStates", names, pointers, 6, &status))
        return (fmi3Status)status;
    *discreteStatesNeedUpdate = fmi3False; /* no discrete states, no time events */
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return (fmi3Status)hv_enter_mode(instance, "fmi3EnterContinuousTimeMode", HV_EVENT_MODE, HV_CONTINUOUS_TIME_MODE);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    const char *null_argument = enterEventMode == NULL ? "enterEventMode"
                                : terminateSimulation == NULL ? "terminateSimulation" : NULL;
    HvStatus status = hv_completed_integrator_step(instance, "fmi3CompletedIntegratorStep", HV_CONTINUOUS_TIME_MODE,
                                                   null_argument);

    (void)noSetFMUStatePriorToCurrentPoint;
    if (status != HV_OK)
        return (fmi3Status)status;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    return (fmi3Status)hv_set_time(instance, "fmi3SetTime", HV_CONTINUOUS_TIME_MODE, time);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    return (fmi3Status)hv_set_states(instance, "fmi3SetContinuousStates", HV_CONTINUOUS_TIME_MODE, continuousStates,
                                     nContinuousStates);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    return (fmi3Status)hv_get_derivatives(instance, "fmi3GetContinuousStateDerivatives", ME_READABLE, derivatives,
                                          nContinuousStates);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators;
    return (fmi3Status)hv_get_event_indicators(instance, "fmi3GetEventIndicators", ME_READABLE, nEventIndicators);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    return (fmi3Status)hv_get_states(instance, "fmi3GetContinuousStates", ME_READABLE, continuousStates,
                                     nContinuousStates);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{
    return (fmi3Status)hv_get_nominals(instance, "fmi3GetNominalsOfContinuousStates", ME_READABLE, nominals,
                                       nContinuousStates);
}

static fmi3Status count(fmi3Instance instance, const char *function, size_t *out, size_t value)
{
    BEGIN(function, HV_ALIVE, HV_ME_ONLY);
    if (out == NULL)
        return (fmi3Status)hv_refuse(s, function, "the pointer for the number is NULL");
    *out = value;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    return count(instance, "fmi3GetNumberOfEventIndicators", nEventIndicators, 0);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    return count(instance, "fmi3GetNumberOfContinuousStates", nContinuousStates, hv_model_info.n_states);
}

/* ---- Co-Simulation ------------------------------------------------------------------------------------------ */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    BEGIN("fmi3EnterStepMode", HV_ALIVE, HV_CS_ONLY);
    return (fmi3Status)hv_refuse(s, "fmi3EnterStepMode", "the FMU has no Event Mode in Co-Simulation (hasEventMode is "
                                 "false): fmi3ExitInitializationMode enters Step Mode");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    return (fmi3Status)hv_get_output_derivatives(instance, "fmi3GetOutputDerivatives",
                                                 HV_STEP_COMPLETE | HV_TERMINATED | HV_ERROR_STATE, valueReferences,
                                                 nValueReferences, (const HvInteger *)orders, values, nValues);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    const char *null_argument = eventHandlingNeeded == NULL ? "eventHandlingNeeded"
                                : terminateSimulation == NULL ? "terminateSimulation"
                                : earlyReturn == NULL ? "earlyReturn"
                                : lastSuccessfulTime == NULL ? "lastSuccessfulTime" : NULL;
    int retry_shorter = 0;
    HvStatus status;

    (void)noSetFMUStatePriorToCurrentPoint;
    status = hv_do_step(instance, "fmi3DoStep", HV_STEP_COMPLETE, currentCommunicationPoint, communicationStepSize, 1,
                        &retry_shorter, null_argument);
    if (null_argument != NULL)
        return (fmi3Status)status;
    *eventHandlingNeeded = fmi3False; /* no events, no early return (earlyReturnAllowed or not) */
    *earlyReturn = fmi3False;
    /* done: where the step ended, t + h (the FMU's time, the same sum); not done: where it started, and after a
       step that could not be completed (fmi3Discard, undone) the importer is asked to stop, unless a shorter
       step may succeed */
    *lastSuccessfulTime = status <= HV_WARNING ? currentCommunicationPoint + communicationStepSize
                                               : currentCommunicationPoint;
    *terminateSimulation = status == HV_DISCARD && !retry_shorter;
    return (fmi3Status)status;
}

/* ---- Scheduled Execution ------------------------------------------------------------------------------------- */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    BEGIN("fmi3ActivateModelPartition", HV_ALIVE, HV_EITHER_INTERFACE);
    (void)clockReference; (void)activationTime;
    return (fmi3Status)hv_refuse(s, "fmi3ActivateModelPartition",
                                 "the instance is a %s one, not Scheduled Execution (the FMU offers none)",
                                 hv_interface(s) == HV_CO_SIMULATION ? "Co-Simulation" : "Model Exchange");
}
