/*
 * fmi2.c: the FMI 2.0 functions of every hoverfmu FMU of FMI 2.0, a thin
 * layer over the version-neutral core (core.h, front.c).
 *
 * What is FMI 2.0's own is here: the function signatures, the states each
 * function is allowed in (FMI 2.0 sections 3.2.3 and 4.2.4), the resource
 * location as a file URI, the logger (a variadic fmi2CallbackLogger that
 * receives the text as its format), and the Co-Simulation status queries.
 * The table of what each function checks is docs/fmi-calls.md.
 */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core.h"
#include "fmi2Functions.h"

/* The core's neutral types are FMI 2.0's own on every platform. */
typedef char hv_check_value_reference[sizeof(fmi2ValueReference) == sizeof(HvValueReference) ? 1 : -1];
typedef char hv_check_integer[sizeof(fmi2Integer) == sizeof(HvInteger) ? 1 : -1];
typedef char hv_check_boolean[sizeof(fmi2Boolean) == sizeof(HvBoolean) ? 1 : -1];

/* The text goes to the logger as its format with every '%' doubled and no
   arguments: a logger that formats prints it unchanged, one that cannot read
   variadic arguments (a plain ctypes callback) still gets all of it. */
static void deliver(const void *target, const char *instance, HvStatus status, const char *category,
                    const char *text)
{
    const fmi2CallbackFunctions *to = (const fmi2CallbackFunctions *)target;
    char buffer[2048], *format = buffer;
    size_t length = strlen(text), percents = 0, i, j;

    if (to == NULL || to->logger == NULL)
        return;
    for (i = 0; i < length; i++)
        percents += text[i] == '%';
    if (length + percents + 1 > sizeof buffer) {
        format = (char *)malloc(length + percents + 1);
        if (format == NULL) {
            to->logger(to->componentEnvironment, instance, (fmi2Status)status, category,
                       "(no memory for the message)");
            return;
        }
    }
    for (i = j = 0; i <= length; i++) {
        format[j++] = text[i];
        if (text[i] == '%')
            format[j++] = '%';
    }
    to->logger(to->componentEnvironment, instance, (fmi2Status)status, category, format);
    if (format != buffer)
        free(format);
}

static const HvApi api = {
    2,
    { "instantiated", "initialization mode", "step complete", "event mode", "continuous-time mode", "terminated",
      "error", "fatal" },
    { "a Real", "an Integer", "a Boolean", "a String" }, /* FMI 2.0 has no other type */
    "vr", "nvr", "value",
    deliver,
};

#define READABLE (HV_INITIALIZATION_MODE | HV_INITIALIZED | HV_TERMINATED | HV_ERROR_STATE)
#define SETTABLE_REAL (HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_INITIALIZED)
#define SETTABLE_OTHER (HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_STEP_COMPLETE | HV_EVENT_MODE)
#define STATUS_STATES (HV_STEP_COMPLETE | HV_TERMINATED | HV_ERROR_STATE)

#define BEGIN(function, allowed, interface) \
    HvStatus status_; \
    HvInstance *s = hv_enter(c, function, allowed, interface, &status_); \
    if (s == NULL) \
        return (fmi2Status)status_

/* ---- resource location ------------------------------------------------------ */

static char tolower_ascii(char c) { return c >= 'A' && c <= 'Z' ? (char)(c - 'A' + 'a') : c; }

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Decode a file URI (RFC 8089: file:///p, file://localhost/p, file:/p; Windows
   file:///C:/p and file://server/share) into a path; on failure the reason. */
static int resource_path(const char *uri, char *path, size_t size, char *why, size_t why_size)
{
    const char *p;
    size_t n = 0;

    if (uri == NULL) {
        snprintf(why, why_size, "fmuResourceLocation is NULL");
        return 0;
    }
    if (strlen(uri) < 5 || !(tolower_ascii(uri[0]) == 'f' && tolower_ascii(uri[1]) == 'i'
                             && tolower_ascii(uri[2]) == 'l' && tolower_ascii(uri[3]) == 'e' && uri[4] == ':')) {
        snprintf(why, why_size, "fmuResourceLocation '%.300s' is not a file URI", uri);
        return 0;
    }
    p = uri + 5;
    if (p[0] == '/' && p[1] == '/') {
        const char *host = p + 2, *end = strchr(host, '/');
        size_t host_length = end != NULL ? (size_t)(end - host) : strlen(host);
        if (host_length == 0 || (host_length == 9 && strncmp(host, "localhost", 9) == 0))
            p = end;
        else {
#ifdef _WIN32
            path[n++] = '\\'; /* UNC: \\server\share... */
            path[n++] = '\\';
            p = host;
#else
            snprintf(why, why_size, "fmuResourceLocation '%.300s' names another host", uri);
            return 0;
#endif
        }
        if (p == NULL) {
            snprintf(why, why_size, "fmuResourceLocation '%.300s' has no path", uri);
            return 0;
        }
    } else if (p[0] != '/') {
        snprintf(why, why_size, "fmuResourceLocation '%.300s' has no absolute path", uri);
        return 0;
    }
#ifdef _WIN32
    if (p[0] == '/' && p[1] != '\0' && p[2] == ':') /* /C:/dir -> C:/dir */
        p++;
#endif
    for (; *p != '\0'; p++) {
        char c = *p;
        if (c == '%') {
            int high = hex_value(p[1]), low = high < 0 ? -1 : hex_value(p[2]);
            if (low < 0 || (high == 0 && low == 0)) {
                snprintf(why, why_size, "fmuResourceLocation '%.300s' has an invalid percent-encoding", uri);
                return 0;
            }
            c = (char)(high * 16 + low);
            p += 2;
        } else if (c == '?' || c == '#') {
            break; /* query and fragment are not part of the path */
        }
        if (n + 2 >= size) {
            snprintf(why, why_size, "fmuResourceLocation is too long");
            return 0;
        }
        path[n++] = c;
    }
    while (n > 1 && (path[n - 1] == '/' || path[n - 1] == '\\'))
        n--;
    path[n] = '\0';
    if (!hv_valid_utf8(path)) {
        snprintf(why, why_size, "fmuResourceLocation '%.300s' does not decode to UTF-8", uri);
        return 0;
    }
    return 1; /* the back end checks that it is its folder */
}

/* ---- life cycle ---------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    return (fmi2Status)hv_set_debug_logging(c, "fmi2SetDebugLogging", HV_ALIVE, loggingOn != fmi2False, nCategories,
                                            categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    static const char function[] = "fmi2Instantiate";
    char why[1200], path[4096];
    fmi2CallbackFunctions *callbacks;

    (void)visible;
    if (functions == NULL || functions->logger == NULL)
        return NULL; /* nowhere to say why */
    if (!hv_instance_name_ok(&api, functions, function, instanceName))
        return NULL;
    if (fmuType != fmi2CoSimulation && !(fmuType == fmi2ModelExchange && hv_model_info.model_exchange)) {
        hv_refuse_instantiation(&api, functions, function, instanceName, fmuType == fmi2ModelExchange
                                ? "this FMU offers Co-Simulation only (fmuType is fmi2ModelExchange)"
                                : "fmuType is neither fmi2ModelExchange nor fmi2CoSimulation");
        return NULL;
    }
    if (!hv_token_ok(&api, functions, function, instanceName, fmuGUID, "fmuGUID"))
        return NULL;
    if (hv_model_info.needs_resources && !resource_path(fmuResourceLocation, path, sizeof path, why, sizeof why)) {
        hv_refuse_instantiation(&api, functions, function, instanceName, why);
        return NULL;
    }
    callbacks = (fmi2CallbackFunctions *)malloc(sizeof *callbacks);
    if (callbacks == NULL) {
        hv_refuse_instantiation(&api, functions, function, instanceName, "out of memory");
        return NULL;
    }
    *callbacks = *functions;
    return hv_create(&api, callbacks, callbacks, function, instanceName,
                     fmuType == fmi2CoSimulation ? HV_CO_SIMULATION : HV_MODEL_EXCHANGE,
                     hv_model_info.needs_resources ? path : NULL, loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component c) { hv_free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    HvExperiment experiment;

    experiment.tolerance_defined = toleranceDefined != fmi2False;
    experiment.tolerance = tolerance;
    experiment.start_time = startTime;
    experiment.stop_defined = stopTimeDefined != fmi2False;
    experiment.stop_time = stopTime;
    return (fmi2Status)hv_setup_experiment(c, "fmi2SetupExperiment", HV_INSTANTIATED, &experiment);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return (fmi2Status)hv_enter_initialization(c, "fmi2EnterInitializationMode", HV_INSTANTIATED, NULL);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return (fmi2Status)hv_exit_initialization(c, "fmi2ExitInitializationMode", HV_INITIALIZATION_MODE);
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)hv_terminate(c, "fmi2Terminate", HV_INITIALIZED); }

fmi2Status fmi2Reset(fmi2Component c) { return (fmi2Status)hv_reset(c, "fmi2Reset", HV_ALIVE); }

/* ---- variables ---------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return (fmi2Status)hv_get(c, "fmi2GetReal", READABLE, HV_REAL, vr, nvr, value, nvr);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return (fmi2Status)hv_get(c, "fmi2GetInteger", READABLE, HV_INTEGER, vr, nvr, value, nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return (fmi2Status)hv_get(c, "fmi2GetBoolean", READABLE, HV_BOOLEAN, vr, nvr, value, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    return (fmi2Status)hv_get(c, "fmi2GetString", READABLE, HV_STRING, vr, nvr, (void *)value, nvr);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return (fmi2Status)hv_set(c, "fmi2SetReal", SETTABLE_REAL, HV_REAL, vr, nvr, value, nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return (fmi2Status)hv_set(c, "fmi2SetInteger", SETTABLE_OTHER, HV_INTEGER, vr, nvr, value, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return (fmi2Status)hv_set(c, "fmi2SetBoolean", SETTABLE_OTHER, HV_BOOLEAN, vr, nvr, value, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return (fmi2Status)hv_set(c, "fmi2SetString", SETTABLE_OTHER, HV_STRING, vr, nvr, (const void *)value, nvr);
}

/* ---- FMU state ------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hv_get_fmu_state(c, "fmi2GetFMUstate", HV_ALIVE, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    return (fmi2Status)hv_set_fmu_state(c, "fmi2SetFMUstate", HV_ALIVE, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hv_free_fmu_state(c, "fmi2FreeFMUstate", HV_ALIVE, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    return (fmi2Status)hv_serialized_size(c, "fmi2SerializedFMUstateSize", HV_ALIVE, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    return (fmi2Status)hv_serialize(c, "fmi2SerializeFMUstate", HV_ALIVE, FMUstate, (unsigned char *)serializedState,
                                    size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    return (fmi2Status)hv_deserialize(c, "fmi2DeSerializeFMUstate", HV_ALIVE, (const unsigned char *)serializedState,
                                      size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    BEGIN("fmi2GetDirectionalDerivative", READABLE, HV_EITHER_INTERFACE);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return (fmi2Status)hv_refuse(s, "fmi2GetDirectionalDerivative",
                                 "not provided (providesDirectionalDerivative is false)");
}

/* ---- Co-Simulation ------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    return (fmi2Status)hv_set_input_derivatives(c, "fmi2SetRealInputDerivatives",
                                                HV_INSTANTIATED | HV_INITIALIZATION_MODE | HV_STEP_COMPLETE, vr, nvr,
                                                order, value);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    return (fmi2Status)hv_get_output_derivatives(c, "fmi2GetRealOutputDerivatives",
                                                 HV_STEP_COMPLETE | HV_TERMINATED | HV_ERROR_STATE, vr, nvr, order,
                                                 value, nvr);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)hv_do_step(c, "fmi2DoStep", HV_STEP_COMPLETE, currentCommunicationPoint, communicationStepSize,
                                  0, NULL, NULL);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    BEGIN("fmi2CancelStep", HV_ALIVE, HV_CS_ONLY);
    return (fmi2Status)hv_refuse(s, "fmi2CancelStep", "no step is in progress (fmi2DoStep never returns fmi2Pending)");
}

static const char *const status_kinds[] = { "fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime",
                                            "fmi2Terminated" };

/* The checks common to the fmi2Get*Status functions: NULL if the call was refused. */
static HvInstance *status_query(fmi2Component c, const char *function, int kind, const void *value,
                                HvStatus *status)
{
    HvInstance *s = hv_enter(c, function, STATUS_STATES, HV_CS_ONLY, status);

    if (s == NULL)
        return NULL;
    if (value == NULL) {
        *status = hv_refuse(s, function, "value is NULL");
        return NULL;
    }
    if (kind < (int)fmi2DoStepStatus || kind > (int)fmi2Terminated) {
        *status = hv_refuse(s, function, "%d is not an fmi2StatusKind", kind);
        return NULL;
    }
    return s;
}

/* fmi2Discard, with the reason, for a status this FMU does not have (FMI 2.0 section 4.2.3). */
static fmi2Status unavailable(HvInstance *s, const char *function, fmi2StatusKind kind)
{
    if (kind == fmi2DoStepStatus || kind == fmi2PendingStatus)
        hv_log(s, HV_DISCARD, "%s: %s is not available: fmi2DoStep runs synchronously and never returns "
               "fmi2Pending", function, status_kinds[kind]);
    else
        hv_log(s, HV_DISCARD, "%s: %s is not a status this function reports", function, status_kinds[kind]);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    HvStatus status;
    HvInstance *instance = status_query(c, "fmi2GetStatus", (int)s, value, &status);

    return instance == NULL ? (fmi2Status)status : unavailable(instance, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    HvStatus status;
    HvInstance *instance = status_query(c, "fmi2GetRealStatus", (int)s, value, &status);

    if (instance == NULL)
        return (fmi2Status)status;
    if (s != fmi2LastSuccessfulTime)
        return unavailable(instance, "fmi2GetRealStatus", s);
    *value = hv_time(instance);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    HvStatus status;
    HvInstance *instance = status_query(c, "fmi2GetIntegerStatus", (int)s, value, &status);

    return instance == NULL ? (fmi2Status)status : unavailable(instance, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    HvStatus status;
    HvInstance *instance = status_query(c, "fmi2GetBooleanStatus", (int)s, value, &status);

    if (instance == NULL)
        return (fmi2Status)status;
    if (s != fmi2Terminated)
        return unavailable(instance, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the FMU never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    HvStatus status;
    HvInstance *instance = status_query(c, "fmi2GetStringStatus", (int)s, value, &status);

    return instance == NULL ? (fmi2Status)status : unavailable(instance, "fmi2GetStringStatus", s);
}

/* ---- Model Exchange ------------------------------------------------------------------------ */

#define ME_READABLE (HV_EVENT_MODE | HV_CONTINUOUS_TIME_MODE | HV_TERMINATED | HV_ERROR_STATE)

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return (fmi2Status)hv_enter_mode(c, "fmi2EnterEventMode", HV_EVENT_MODE | HV_CONTINUOUS_TIME_MODE, HV_EVENT_MODE);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    BEGIN("fmi2NewDiscreteStates", HV_EVENT_MODE, HV_ME_ONLY);
    if (eventInfo == NULL)
        return (fmi2Status)hv_refuse(s, "fmi2NewDiscreteStates", "eventInfo is NULL");
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return (fmi2Status)hv_enter_mode(c, "fmi2EnterContinuousTimeMode", HV_EVENT_MODE, HV_CONTINUOUS_TIME_MODE);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    const char *null_argument = enterEventMode == NULL ? "enterEventMode"
                                : terminateSimulation == NULL ? "terminateSimulation" : NULL;
    HvStatus status = hv_completed_integrator_step(c, "fmi2CompletedIntegratorStep", HV_CONTINUOUS_TIME_MODE,
                                                   null_argument);

    (void)noSetFMUStatePriorToCurrentPoint;
    if (status != HV_OK)
        return (fmi2Status)status;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    return (fmi2Status)hv_set_time(c, "fmi2SetTime", HV_EVENT_MODE | HV_CONTINUOUS_TIME_MODE, time);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    return (fmi2Status)hv_set_states(c, "fmi2SetContinuousStates", HV_CONTINUOUS_TIME_MODE, x, nx);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    return (fmi2Status)hv_get_states(c, "fmi2GetContinuousStates", HV_INITIALIZATION_MODE | ME_READABLE, x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    return (fmi2Status)hv_get_derivatives(c, "fmi2GetDerivatives", ME_READABLE, derivatives, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    return (fmi2Status)hv_get_nominals(c, "fmi2GetNominalsOfContinuousStates", HV_INSTANTIATED | ME_READABLE,
                                       x_nominal, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators;
    return (fmi2Status)hv_get_event_indicators(c, "fmi2GetEventIndicators", HV_INITIALIZATION_MODE | ME_READABLE, ni);
}
