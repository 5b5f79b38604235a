/*
 * pythonfmu_backend.c: the pythonfmu kind's back end (see pythonfmu.h).
 *
 * The front hands on only checked calls, so pythonfmu's binary sees valid
 * ones.  Its statuses are translated: a call during which the model logged
 * an error, or that pythonfmu answered with fmi2Discard, is fmi2Error; after
 * fmi2Fatal (pythonfmu has then released its Python model) the real
 * instance is never called again, not even freed, since that would release
 * the model a second time and crash the host.
 *
 * pythonfmu is always instantiated with logging on (it drops every message
 * otherwise); the front filters by the importer's flag, letting warnings
 * and errors through in any case.
 *
 * pythonfmu's fmi2Instantiate releases a reference to the loader module's
 * globals that it does not own, and the model's constructor gives one back
 * (see LOADER in fmus/build.py): two instantiations in that window at once,
 * from two threads, free the globals (the next instance of the FMU then
 * fails with "module has no attribute").  So instantiations take turns; a
 * caller that holds the GIL lets it go while it waits, else the one inside
 * could never finish.
 */

#define _GNU_SOURCE

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "fmi2Functions.h"
#include "front.h"
#include "model_interface.h"
#include "platform.h"
#include "pythonfmu.h"

static struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetStringTYPE *GetString;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetStringTYPE *SetString;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2DoStepTYPE *DoStep;
} real;

#define ENTRY(name) { "fmi2" #name, &real.name }
static const struct { const char *symbol; void *slot; } symbols[] = {
    ENTRY(Instantiate), ENTRY(FreeInstance), ENTRY(SetupExperiment), ENTRY(EnterInitializationMode),
    ENTRY(ExitInitializationMode), ENTRY(Terminate), ENTRY(Reset), ENTRY(GetReal), ENTRY(GetInteger),
    ENTRY(GetBoolean), ENTRY(GetString), ENTRY(SetReal), ENTRY(SetInteger), ENTRY(SetBoolean),
    ENTRY(SetString), ENTRY(GetFMUstate), ENTRY(SetFMUstate), ENTRY(FreeFMUstate),
    ENTRY(SerializedFMUstateSize), ENTRY(SerializeFMUstate), ENTRY(DeSerializeFMUstate), ENTRY(DoStep),
};
#undef ENTRY

static void *real_library = NULL;

/* The Python C API functions the turn-taking needs (the process has Python once the binary is loaded). */
static struct {
    int (*is_initialized)(void);
    int (*holds_gil)(void);
    void *(*release_gil)(void);
    void (*take_gil)(void *);
} python;
static pthread_mutex_t instantiating = PTHREAD_MUTEX_INITIALIZER;

static void find_python_api(void)
{
    static const char *const names[] = { "Py_IsInitialized", "PyGILState_Check", "PyEval_SaveThread",
                                         "PyEval_RestoreThread" };
    void *slots[4];
    size_t i;

    for (i = 0; i < 4; i++)
        slots[i] = dlsym(RTLD_DEFAULT, names[i]);
    memcpy(&python.is_initialized, &slots[0], sizeof slots[0]); /* POSIX: object and function pointers */
    memcpy(&python.holds_gil, &slots[1], sizeof slots[1]);
    memcpy(&python.release_gil, &slots[2], sizeof slots[2]);
    memcpy(&python.take_gil, &slots[3], sizeof slots[3]);
}

static void begin_instantiation(void)
{
    void *thread_state;

    if (pthread_mutex_trylock(&instantiating) == 0)
        return;
    if (python.is_initialized != NULL && python.holds_gil != NULL && python.release_gil != NULL
        && python.take_gil != NULL && python.is_initialized() && python.holds_gil()) {
        thread_state = python.release_gil();
        pthread_mutex_lock(&instantiating);
        python.take_gil(thread_state);
    } else {
        pthread_mutex_lock(&instantiating);
    }
}

static void end_instantiation(void) { pthread_mutex_unlock(&instantiating); }

/* dlopen the real binary and resolve every function; on failure the reason. */
static int open_real(char *why, size_t size)
{
    char path[4096];
    size_t i;
    int host_python;

    if (!hv_path_beside(path, sizeof path, 0, HV_PYTHONFMU_SUFFIX ".so")) {
        snprintf(why, size, "%s", path);
        return 0;
    }
    if (!hv_prepare_python(&host_python, why, size))
        return 0;
    real_library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real_library == NULL) {
        const char *error = dlerror();
        snprintf(why, size, "cannot load pythonfmu's binary: %s", error != NULL ? error : path);
        return 0;
    }
    for (i = 0; i < sizeof symbols / sizeof symbols[0]; i++) {
        void *address = dlsym(real_library, symbols[i].symbol);
        if (address == NULL) {
            snprintf(why, size, "%s lacks %s", path, symbols[i].symbol);
            dlclose(real_library);
            real_library = NULL;
            return 0;
        }
        memcpy(symbols[i].slot, &address, sizeof address);
    }
    hv_exit_cleanup_init(real_library, host_python);
    find_python_api();
    return 1;
}

/* Load once (a failure is retried at the next fmi2Instantiate). */
static int load_real(char *why, size_t size)
{
    int ok;

    hv_lock();
    ok = real_library != NULL || open_real(why, size);
    hv_unlock();
    return ok;
}

typedef struct {
    HvInstance *front;
    fmi2Component component;      /* pythonfmu's instance */
    fmi2CallbackFunctions own;    /* given to pythonfmu, which keeps a pointer to it */
    int error_logged;             /* an error message during the current call */
    int fatal;
} Forward;

/* The logger pythonfmu calls.  pythonfmu passes the finished message as the
   format string with no arguments, so it is used as text, never formatted. */
static void relay(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status, fmi2String category,
                  fmi2String message, ...)
{
    Forward *f = (Forward *)env;

    (void)instanceName;
    if (f == NULL || message == NULL)
        return;
    if (status >= fmi2Error)
        f->error_logged = 1;
    hv_pass_on(f->front, (HvStatus)status, category, message);
}

static Forward *start(void *model)
{
    Forward *f = (Forward *)model;

    f->error_logged = 0;
    return f;
}

static HvStatus translate(Forward *f, fmi2Status status, const char *function)
{
    if (status == fmi2Fatal) {
        f->fatal = 1;
        return HV_FATAL;
    }
    if (status == fmi2Discard || status == fmi2Error || f->error_logged) {
        if (!f->error_logged)
            hv_log(f->front, HV_ERROR, "%s: the Python model could not complete the call", function);
        return HV_ERROR;
    }
    return status == fmi2Warning ? HV_WARNING : HV_OK;
}

#define CALL(f, function, call) (f->fatal ? HV_FATAL : translate(f, call, function))

/* The first size - 1 bytes of a file (NUL-terminated), or 0 if it cannot be read. */
static int read_start(const char *path, char *text, size_t size)
{
    FILE *file = fopen(path, "rb");
    size_t n;

    if (file == NULL)
        return 0;
    n = fread(text, 1, size - 1, file);
    fclose(file);
    text[n] = '\0';
    return 1;
}

/* Whether resource_dir is this FMU's resources folder, else the reason: pythonfmu
   would run whatever model its slavemodule.txt names behind this FMU's variable
   table.  The model description beside the folder (FMI 2.0 places the folder
   in the unzipped FMU) must carry this GUID; without one, slavemodule.txt must
   name a module of this model. */
static int own_resources(const char *resource_dir, char *why, size_t size)
{
    enum { START = 65536 }; /* the guid attribute is in the root element, near the start */
    size_t n = strlen(hv_model_info.guid);
    char path[4200], module[256];
    char *text = (char *)malloc(START);

    if (text == NULL) {
        snprintf(why, size, "out of memory");
        return 0;
    }
    snprintf(path, sizeof path, "%s/../modelDescription.xml", resource_dir);
    if (read_start(path, text, START)) {
        const char *guid = strstr(text, "guid=\"");
        int same = guid != NULL && strncmp(guid + 6, hv_model_info.guid, n) == 0 && guid[6 + n] == '"';

        free(text);
        if (!same)
            snprintf(why, size, "%.600s is the resources folder of another FMU (its modelDescription.xml does "
                     "not have guid \"%s\")", resource_dir, hv_model_info.guid);
        return same;
    }
    free(text);
    snprintf(path, sizeof path, "%s/slavemodule.txt", resource_dir);
    n = strlen(hv_model_info.name);
    if (read_start(path, module, sizeof module) && strncmp(module, hv_model_info.name, n) == 0 && module[n] == '_')
        return 1;
    snprintf(why, size, "%.600s/slavemodule.txt does not name a module of %s: fmuResourceLocation is not the "
             "resources folder of this FMU", resource_dir, hv_model_info.name);
    return 0;
}

static void *instantiate(HvInstance *front, HvInterface type, const char *resource_dir, char *why, size_t size)
{
    char module[4200];
    struct stat info;
    Forward *f;

    (void)type; /* the front let through Co-Simulation only */
    if (!load_real(why, size))
        return NULL;
    if (strstr(resource_dir, "%20") != NULL) { /* pythonfmu would read it as a space */
        snprintf(why, size, "the FMU's folder %.600s contains '%%20', which pythonfmu 0.7 cannot load: "
                 "unzip it elsewhere, or use the native kind", resource_dir);
        return NULL;
    }
    snprintf(module, sizeof module, "%s/slavemodule.txt", resource_dir);
    if (stat(module, &info) != 0 || !S_ISREG(info.st_mode)) {
        snprintf(why, size, "%.600s/slavemodule.txt does not exist: fmuResourceLocation is not the resources "
                 "folder of this FMU", resource_dir);
        return NULL;
    }
    if (!own_resources(resource_dir, why, size))
        return NULL;
    f = (Forward *)calloc(1, sizeof *f);
    if (f == NULL) {
        snprintf(why, size, "out of memory");
        return NULL;
    }
    f->front = front;
    f->own = *(const fmi2CallbackFunctions *)hv_fmi2_callbacks(front); /* an FMI 2.0 instance */
    f->own.logger = relay;
    f->own.componentEnvironment = f;
    f->own.stepFinished = NULL;
    begin_instantiation();
    f->component = real.Instantiate(hv_instance_name(front), fmi2CoSimulation, hv_model_info.guid, resource_dir,
                                    &f->own, fmi2False, fmi2True);
    end_instantiation();
    if (f->component == NULL) {
        snprintf(why, size, "pythonfmu could not create the Python model (see its message above)");
        free(f);
        return NULL;
    }
    hv_count_instance(+1, 0);
    return f;
}

static void free_instance(void *model)
{
    Forward *f = (Forward *)model;
    int fatal = f->fatal;

    if (!fatal)
        real.FreeInstance(f->component);
    free(f);
    hv_count_instance(-1, fatal);
}

static HvStatus setup_experiment(void *model, double start_time)
{
    Forward *f = start(model);
    return CALL(f, "fmi2SetupExperiment",
                real.SetupExperiment(f->component, fmi2False, 0.0, start_time, fmi2False, 0.0));
}

static HvStatus enter_initialization(void *model)
{
    Forward *f = start(model);
    return CALL(f, "fmi2EnterInitializationMode", real.EnterInitializationMode(f->component));
}

static HvStatus exit_initialization(void *model)
{
    Forward *f = start(model);
    return CALL(f, "fmi2ExitInitializationMode", real.ExitInitializationMode(f->component));
}

static HvStatus terminate(void *model)
{
    Forward *f = start(model);
    return CALL(f, "fmi2Terminate", real.Terminate(f->component));
}

static HvStatus reset(void *model)
{
    Forward *f = start(model);
    return CALL(f, "fmi2Reset", real.Reset(f->component));
}

static HvStatus get(void *model, HvType type, const HvValueReference vr[], size_t nvr, void *values)
{
    Forward *f = start(model);

    switch (type) {
    case HV_REAL: return CALL(f, "fmi2GetReal", real.GetReal(f->component, vr, nvr, (fmi2Real *)values));
    case HV_INTEGER: return CALL(f, "fmi2GetInteger", real.GetInteger(f->component, vr, nvr, (fmi2Integer *)values));
    case HV_BOOLEAN: return CALL(f, "fmi2GetBoolean", real.GetBoolean(f->component, vr, nvr, (fmi2Boolean *)values));
    default: return CALL(f, "fmi2GetString", real.GetString(f->component, vr, nvr, (fmi2String *)values));
    }
}

static HvStatus set(void *model, HvType type, const HvValueReference vr[], size_t nvr, const void *values)
{
    Forward *f = start(model);

    switch (type) {
    case HV_REAL: return CALL(f, "fmi2SetReal", real.SetReal(f->component, vr, nvr, (const fmi2Real *)values));
    case HV_INTEGER:
        return CALL(f, "fmi2SetInteger", real.SetInteger(f->component, vr, nvr, (const fmi2Integer *)values));
    case HV_BOOLEAN:
        return CALL(f, "fmi2SetBoolean", real.SetBoolean(f->component, vr, nvr, (const fmi2Boolean *)values));
    default: return CALL(f, "fmi2SetString", real.SetString(f->component, vr, nvr, (const fmi2String *)values));
    }
}

static HvStatus do_step(void *model, double t, double h, int keep_on_failure)
{
    Forward *f = start(model);

    (void)keep_on_failure; /* FMI 2.0 only: never asked */
    return CALL(f, "fmi2DoStep", real.DoStep(f->component, t, h, fmi2True));
}

static HvStatus save(void *model, void **snapshot)
{
    Forward *f = start(model);
    fmi2FMUstate state = NULL;
    HvStatus status = CALL(f, "fmi2GetFMUstate", real.GetFMUstate(f->component, &state));

    *snapshot = state;
    return status;
}

static HvStatus restore(void *model, void *snapshot)
{
    Forward *f = start(model);
    return CALL(f, "fmi2SetFMUstate", real.SetFMUstate(f->component, snapshot));
}

static void discard(void *model, void *snapshot)
{
    Forward *f = start(model);
    fmi2FMUstate state = snapshot;

    if (!f->fatal && state != NULL)
        real.FreeFMUstate(f->component, &state);
}

static HvStatus serialize(void *model, void *snapshot, unsigned char **bytes, size_t *size)
{
    Forward *f = start(model);
    HvStatus status = CALL(f, "fmi2SerializedFMUstateSize",
                             real.SerializedFMUstateSize(f->component, snapshot, size));

    if (status != HV_OK)
        return status;
    *bytes = (unsigned char *)malloc(*size ? *size : 1);
    if (*bytes == NULL)
        return hv_log_error(f->front, "fmi2SerializeFMUstate: out of memory");
    status = CALL(f, "fmi2SerializeFMUstate", real.SerializeFMUstate(f->component, snapshot, (fmi2Byte *)*bytes, *size));
    if (status != HV_OK) {
        free(*bytes);
        *bytes = NULL;
    }
    return status;
}

static HvStatus deserialize(void *model, const unsigned char *bytes, size_t size, void **snapshot)
{
    Forward *f = start(model);
    fmi2FMUstate state = NULL;
    HvStatus status = CALL(f, "fmi2DeSerializeFMUstate",
                             real.DeSerializeFMUstate(f->component, (const fmi2Byte *)bytes, size, &state));

    *snapshot = state;
    return status;
}

const HvBackend hv_backend = {
    instantiate, free_instance, setup_experiment, enter_initialization, exit_initialization, terminate, reset,
    get, set, do_step, save, restore, discard, serialize, deserialize,
    NULL, NULL, NULL, NULL, NULL, NULL, NULL, /* no derivatives: pythonfmu has no API for them */
};
