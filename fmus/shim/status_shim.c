/*
 * status_shim.c: an FMI 2.0 co-simulation binary placed in front of
 * pythonfmu 0.7's binary, so that a call which logged an error returns
 * fmi2Error.
 *
 * Why: pythonfmu's binary can only return fmi2OK, fmi2Discard (do_step
 * returned False) or fmi2Fatal (a Python exception, after which it has
 * already released the Python model).  The hoverfmu models therefore never
 * raise; they log an fmi2Error message and return normally.  This shim
 *   - loads the real binary, <own name without .so>_pythonfmu.so, from its
 *     own directory and forwards every FMI function to it;
 *   - always instantiates it with loggingOn = fmi2True (pythonfmu drops every
 *     message otherwise) and filters by the importer's flag itself, letting
 *     warnings and errors through in any case;
 *   - passes pythonfmu's messages on as text (pythonfmu gives the finished
 *     message as the format string; see shim_logger and pass_on);
 *   - turns fmi2OK/fmi2Warning/fmi2Discard into fmi2Error when an error was
 *     logged during the call;
 *   - after fmi2Fatal never calls into the real instance again (freeing it
 *     would release the Python model a second time and crash the process);
 *   - in a process without Python (a native C/C++ host), first loads
 *     libpython with RTLD_GLOBAL and sets PYTHONHOME, so that pythonfmu's
 *     binary, which does not link libpython, can start the interpreter
 *     itself (see prepare_python).
 *
 * Build: cc -std=c99 -Wall -Wextra -O2 -shared -fPIC -I<fmpy>/c-code
 *           -o status_shim.so status_shim.c -ldl
 */

#define _GNU_SOURCE /* dladdr */

#ifdef FMI2_FUNCTION_PREFIX
#error "the shim is a shared object: its FMI functions must not be prefixed"
#endif

#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define ERROR_CATEGORY "logStatusError" /* one of pythonfmu's LogCategories */

/* ---- messages ---------------------------------------------------------- */

/* Pass finished text to an importer's logger.  The text is given as the
   format string with every '%' doubled and no arguments: an importer that
   formats (C code, fmpy's logger proxy) prints it unchanged, and one that
   cannot read variadic arguments (a plain ctypes logger) still receives the
   whole message.  "%s" plus the text as an argument would lose it there. */
static void pass_on(const fmi2CallbackFunctions *to, fmi2String instanceName,
                    fmi2Status status, fmi2String category, const char *text)
{
    size_t length, percents = 0, i, j;
    char *format;

    for (length = 0; text[length] != '\0'; length++)
        percents += text[length] == '%';
    if (percents == 0) {
        to->logger(to->componentEnvironment, instanceName, status, category, text);
        return;
    }
    format = malloc(length + percents + 1);
    if (format == NULL) {
        to->logger(to->componentEnvironment, instanceName, status, category,
                   "status shim: no memory to pass on a message");
        return;
    }
    for (i = j = 0; i <= length; i++) {
        format[j++] = text[i];
        if (text[i] == '%')
            format[j++] = '%';
    }
    to->logger(to->componentEnvironment, instanceName, status, category, format);
    free(format);
}

/* ---- the real binary ---------------------------------------------------- */

/* The real binary's FMI functions, looked up once by load_real(). */
static struct {
    fmi2SetDebugLoggingTYPE *SetDebugLogging;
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
    fmi2GetDirectionalDerivativeTYPE *GetDirectionalDerivative;
    fmi2SetRealInputDerivativesTYPE *SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE *GetRealOutputDerivatives;
    fmi2DoStepTYPE *DoStep;
    fmi2CancelStepTYPE *CancelStep;
    fmi2GetStatusTYPE *GetStatus;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2GetIntegerStatusTYPE *GetIntegerStatus;
    fmi2GetBooleanStatusTYPE *GetBooleanStatus;
    fmi2GetStringStatusTYPE *GetStringStatus;
} real;

/* Table entry: FMI name and the function pointer to set, so lookup is one
   loop (slot points to a function pointer; it is filled with memcpy). */
#define ENTRY(name) { "fmi2" #name, &real.name }
static const struct { const char *symbol; void *slot; } symbols[] = {
    ENTRY(SetDebugLogging), ENTRY(Instantiate), ENTRY(FreeInstance),
    ENTRY(SetupExperiment), ENTRY(EnterInitializationMode),
    ENTRY(ExitInitializationMode), ENTRY(Terminate), ENTRY(Reset),
    ENTRY(GetReal), ENTRY(GetInteger), ENTRY(GetBoolean), ENTRY(GetString),
    ENTRY(SetReal), ENTRY(SetInteger), ENTRY(SetBoolean), ENTRY(SetString),
    ENTRY(GetFMUstate), ENTRY(SetFMUstate), ENTRY(FreeFMUstate),
    ENTRY(SerializedFMUstateSize), ENTRY(SerializeFMUstate),
    ENTRY(DeSerializeFMUstate), ENTRY(GetDirectionalDerivative),
    ENTRY(SetRealInputDerivatives), ENTRY(GetRealOutputDerivatives),
    ENTRY(DoStep), ENTRY(CancelStep), ENTRY(GetStatus), ENTRY(GetRealStatus),
    ENTRY(GetIntegerStatus), ENTRY(GetBooleanStatus), ENTRY(GetStringStatus),
};
#undef ENTRY

static void *real_handle;  /* dlopen handle, NULL until loaded */
static int host_python;    /* the process had its own Python before we looked */
static void (*real_finalize)(void); /* pythonfmu's finalizePythonInterpreter, if exported */
static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static const char real_suffix[] = "_pythonfmu.so";

/* A non-exported object: dladdr on it finds this file even when another
   library that exports the same fmi2* names was loaded first (global). */
static const char shim_anchor = 0;

/* Write to out[size] the shim's own path, shortened, followed by `tail`:
   levels = 0 drops only the ".so" suffix, levels = n > 0 drops the last n
   path components (3: from binaries/linux64/<id>.so to the FMU's folder).
   On failure write the reason and return 0. */
static int path_beside(char *out, size_t size, int levels, const char *tail)
{
    Dl_info info;
    size_t n;

    if (dladdr(&shim_anchor, &info) == 0 || info.dli_fname == NULL) {
        snprintf(out, size, "dladdr cannot locate the status shim");
        return 0;
    }
    n = strlen(info.dli_fname);
    if (levels == 0) {
        if (n < 3 || strcmp(info.dli_fname + n - 3, ".so") != 0) {
            snprintf(out, size, "unexpected status shim path %s", info.dli_fname);
            return 0;
        }
        n -= 3;
    }
    for (; levels > 0; levels--) {
        while (n > 0 && info.dli_fname[n - 1] != '/')
            n--;
        if (n == 0) {
            snprintf(out, size, "unexpected status shim path %s", info.dli_fname);
            return 0;
        }
        n--; /* drop the '/' too */
    }
    if (n + strlen(tail) + 1 > size) {
        snprintf(out, size, "status shim path too long: %s", info.dli_fname);
        return 0;
    }
    memcpy(out, info.dli_fname, n);
    strcpy(out + n, tail);
    return 1;
}

/* Write the real binary's path (own path, ".so" -> "_pythonfmu.so") to
   out[size]; on failure write the reason and return 0. */
static int real_path(char *out, size_t size)
{
    return path_beside(out, size, 0, real_suffix);
}

/* ---- Python for native hosts -------------------------------------------- */

/* pythonfmu 0.7's Linux binary uses the Python C API but does not link
   libpython: it expects to be loaded into a process that already has Python
   (fmpy, any Python master).  A native host (a C/C++ tool) has none, and
   loading the binary fails with "undefined symbol: _Py_NoneStruct".
   So, only when the process has no Python (no global Py_IsInitialized):
     - libpython is loaded with RTLD_NOW | RTLD_GLOBAL, which resolves the
       binary's Python symbols and those of the extension modules the
       interpreter imports later (math, _struct, ...);
     - PYTHONHOME is set to the building interpreter's base prefix unless
       the user set one, so the embedded interpreter finds its standard
       library;
   pythonfmu's binary then initializes the interpreter itself.  The paths
   come from resources/hoverfmu_python.txt (written by the build, lines
   "libpython=PATH", "home=PATH" and "stdlib=lib/pythonX.Y", the standard
   library relative to the home); $HOVERFMU_LIBPYTHON overrides the
   library, $PYTHONHOME the home.  The home is checked first: with a wrong
   one Py_Initialize aborts the whole host process.  libpython is never
   unloaded: an interpreter cannot be unloaded and loaded again safely. */
static const char python_config[] = "/resources/hoverfmu_python.txt";

typedef struct {
    char libpython[4096];
    char home[4096];
    char stdlib[256];
} PythonConfig;

/* Copy value into a field of `size` bytes if it fits (else leave it empty). */
static void set_field(char *field, size_t size, const char *value)
{
    if (strlen(value) < size)
        strcpy(field, value);
}

/* Read the "key=value" lines of the config; absent keys stay empty. */
static void read_python_config(PythonConfig *config)
{
    char path[4096], line[4200];
    FILE *file;

    memset(config, 0, sizeof *config);
    if (!path_beside(path, sizeof path, 3, python_config))
        return;
    file = fopen(path, "r");
    if (file == NULL)
        return;
    while (fgets(line, sizeof line, file) != NULL) {
        char *value = strchr(line, '=');

        if (line[0] == '#' || value == NULL)
            continue;
        *value++ = '\0';
        value[strcspn(value, "\r\n")] = '\0';
        if (strcmp(line, "libpython") == 0)
            set_field(config->libpython, sizeof config->libpython, value);
        else if (strcmp(line, "home") == 0)
            set_field(config->home, sizeof config->home, value);
        else if (strcmp(line, "stdlib") == 0)
            set_field(config->stdlib, sizeof config->stdlib, value);
    }
    fclose(file);
}

/* Check that the interpreter will find its standard library under `home`
   (PYTHONHOME may be "prefix:exec_prefix"); on failure put the reason in
   why[size] and return 0. */
static int check_home(const char *home, const char *stdlib, char *why, size_t size)
{
    char probe[8500];
    size_t prefix = strcspn(home, ":");

    if (stdlib[0] == '\0')
        return 1; /* nothing recorded to check against */
    snprintf(probe, sizeof probe, "%.*s/%s/os.py", (int)prefix, home, stdlib);
    if (access(probe, R_OK) == 0)
        return 1;
    snprintf(why, size, "Python home %s has no %s/os.py (the embedded interpreter would abort "
             "the process): set PYTHONHOME to an installation of the FMU's Python version",
             home, stdlib);
    return 0;
}

/* Make Python available to pythonfmu's binary (see above); on failure put
   the reason in why[size] and return 0. */
static int prepare_python(char *why, size_t size)
{
    static PythonConfig config; /* large: not on the host's stack */
    const char *library = getenv("HOVERFMU_LIBPYTHON"), *home = getenv("PYTHONHOME");

    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) {
        host_python = 1;
        return 1; /* a Python process: its interpreter is used */
    }
    read_python_config(&config);
    if (library == NULL || library[0] == '\0')
        library = config.libpython;
    if (home == NULL || home[0] == '\0')
        home = config.home;
    if (library[0] == '\0') {
        snprintf(why, size, "this process has no Python, and no libpython is recorded in "
                 "resources/hoverfmu_python.txt or given in HOVERFMU_LIBPYTHON "
                 "(the FMU was built without native-host support: load it from a Python host)");
        return 0;
    }
    if (home[0] != '\0' && !check_home(home, config.stdlib, why, size))
        return 0;
    if (dlopen(library, RTLD_NOW | RTLD_GLOBAL) == NULL) {
        const char *error = dlerror();
        snprintf(why, size, "this process has no Python and loading libpython failed: %s "
                 "(set HOVERFMU_LIBPYTHON to a libpython of the FMU's Python version)",
                 error != NULL ? error : library);
        return 0;
    }
    if (home == config.home && home[0] != '\0' && setenv("PYTHONHOME", home, 1) != 0) {
        snprintf(why, size, "cannot set PYTHONHOME: %s", strerror(errno));
        return 0;
    }
    return 1;
}

/* dlopen the real binary and resolve every function; on failure put the
   reason in why[size], close it again and return 0. */
static int open_real(char *why, size_t size)
{
    char path[4096];
    size_t i;
    void *address;

    if (!real_path(path, sizeof path)) {
        snprintf(why, size, "%s", path);
        return 0;
    }
    if (!prepare_python(why, size))
        return 0;
    real_handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real_handle == NULL) {
        const char *error = dlerror();
        snprintf(why, size, "cannot load pythonfmu's binary: %s",
                 error != NULL ? error : path);
        return 0;
    }
    for (i = 0; i < sizeof symbols / sizeof symbols[0]; i++) {
        address = dlsym(real_handle, symbols[i].symbol);
        if (address == NULL) {
            snprintf(why, size, "%s lacks %s", path, symbols[i].symbol);
            dlclose(real_handle);
            real_handle = NULL;
            return 0;
        }
        memcpy(symbols[i].slot, &address, sizeof address); /* POSIX: same size */
    }
    address = dlsym(real_handle, "finalizePythonInterpreter");
    memcpy(&real_finalize, &address, sizeof address);
    return 1;
}

/* Load the real binary once (thread-safe); a failure is logged through the
   importer's logger and retried on the next fmi2Instantiate. */
static int load_real(const fmi2CallbackFunctions *functions, fmi2String name)
{
    char why[4200];
    int ok;

    pthread_mutex_lock(&load_lock);
    ok = real_handle != NULL || open_real(why, sizeof why);
    pthread_mutex_unlock(&load_lock);
    if (!ok)
        pass_on(functions, name, fmi2Error, ERROR_CATEGORY, why);
    return ok;
}

/* Instances alive in this process.  pythonfmu's binary cannot be unloaded
   (its C++ "unique" symbols make it NODELETE), so its exit-time clean-up runs
   from exit(): the static shared_ptr holding its PyState is destroyed first,
   then its ELF destructor assigns nullptr to that destroyed shared_ptr and
   releases the PyState a second time, corrupting the heap (seen as aborts at
   exit of Python hosts, and under valgrind as a use after free in
   finalizePythonInterpreter).  When the last instance of a Python host is
   freed we call that clean-up ourselves, while the shared_ptr is alive; the
   exit-time call then finds it empty.  pythonfmu re-creates its PyState on the
   next fmi2Instantiate.  A native host keeps its interpreter (finalizing it
   would end Python for the whole process), and nothing is touched after an
   fmi2Fatal. */
static int live_instances = 0;
static int poisoned = 0; /* an instance went fatal */

static void count_instance(int change, int fatal)
{
    pthread_mutex_lock(&load_lock);
    live_instances += change;
    poisoned = poisoned || fatal;
    if (live_instances == 0 && host_python && !poisoned && real_finalize != NULL)
        real_finalize();
    pthread_mutex_unlock(&load_lock);
}

/* ---- instances ---------------------------------------------------------- */

/* What fmi2Instantiate returns as the fmi2Component. */
typedef struct {
    fmi2Component component;         /* pythonfmu's instance */
    fmi2CallbackFunctions importer;  /* the importer's callbacks (a copy) */
    fmi2CallbackFunctions own;       /* given to pythonfmu, which keeps a
                                        pointer to it: lives with the struct */
    char *name;
    fmi2Boolean logging_on;          /* the importer's wish */
    int error_logged;                /* an fmi2Error/Fatal message this call */
    int fatal;                       /* pythonfmu returned fmi2Fatal */
} Instance;

static void log_to_importer(const Instance *s, fmi2Status status, const char *text)
{
    pass_on(&s->importer, s->name, status, ERROR_CATEGORY, text);
}

/* The logger pythonfmu calls: remember errors and pass the message on if
   it is a warning or worse or the importer wants everything.
   The message is used as text, not formatted with vsnprintf: pythonfmu 0.7
   passes the Python message itself as the format, with no arguments, so a
   '%' in it (e.g. "100% s...") would make vsnprintf read arguments that do
   not exist and crash the process. */
static void shim_logger(fmi2ComponentEnvironment env, fmi2String instanceName,
                        fmi2Status status, fmi2String category,
                        fmi2String message, ...)
{
    Instance *s = (Instance *)env;

    if (s == NULL)
        return;
    if (status >= fmi2Error)
        s->error_logged = 1;
    if (message != NULL && (status >= fmi2Warning || s->logging_on))
        pass_on(&s->importer, instanceName != NULL ? instanceName : s->name,
                status, category, message);
}

/* Start a forwarded call: NULL for a NULL component or one that is dead
   after fmi2Fatal (the caller then returns refused(c)). */
static Instance *enter(fmi2Component c, const char *function)
{
    Instance *s = (Instance *)c;

    if (s == NULL)
        return NULL;
    if (s->fatal) {
        char text[200];
        snprintf(text, sizeof text,
                 "%s refused: the instance is unusable after fmi2Fatal",
                 function);
        log_to_importer(s, fmi2Fatal, text);
        return NULL;
    }
    s->error_logged = 0;
    return s;
}

/* Finish a forwarded call: an error logged during it makes it fmi2Error. */
static fmi2Status leave(Instance *s, fmi2Status status)
{
    if (status == fmi2Fatal)
        s->fatal = 1;
    else if (s->error_logged && status <= fmi2Discard)
        status = fmi2Error;
    return status;
}

static fmi2Status refused(fmi2Component c)
{
    return c == NULL ? fmi2Error : fmi2Fatal;
}

static void free_instance(Instance *s)
{
    free(s->name);
    free(s);
}

/* ---- FMI functions: common ---------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

/* The importer's flag is kept here; pythonfmu keeps logging everything. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                               size_t nCategories, const fmi2String categories[])
{
    Instance *s = enter(c, "fmi2SetDebugLogging");

    (void)nCategories;
    (void)categories;
    if (s == NULL)
        return refused(c);
    s->logging_on = loggingOn;
    return leave(s, real.SetDebugLogging(s->component, fmi2True, 0, NULL));
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                              fmi2String fmuGUID, fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const char *name = instanceName != NULL ? instanceName : "";
    Instance *s;

    if (functions == NULL || functions->logger == NULL || !load_real(functions, name))
        return NULL;
    s = calloc(1, sizeof *s);
    if (s == NULL || (s->name = malloc(strlen(name) + 1)) == NULL) {
        free(s);
        pass_on(functions, name, fmi2Error, ERROR_CATEGORY, "status shim: out of memory");
        return NULL;
    }
    strcpy(s->name, name);
    s->importer = *functions;
    s->logging_on = loggingOn;
    s->own.logger = shim_logger;
    s->own.allocateMemory = functions->allocateMemory;
    s->own.freeMemory = functions->freeMemory;
    s->own.stepFinished = NULL;
    s->own.componentEnvironment = s;
    if (fmuResourceLocation == NULL) /* pythonfmu would dereference it */
        log_to_importer(s, fmi2Error, "fmuResourceLocation is NULL");
    else
        s->component = real.Instantiate(instanceName, fmuType, fmuGUID,
                                        fmuResourceLocation, &s->own, visible, fmi2True);
    if (s->component == NULL) {
        free_instance(s);
        return NULL;
    }
    count_instance(+1, 0);
    return s;
}

/* After fmi2Fatal pythonfmu has released its model: free only the shim. */
void fmi2FreeInstance(fmi2Component c)
{
    Instance *s = (Instance *)c;
    int fatal;

    if (s == NULL)
        return;
    fatal = s->fatal;
    if (!fatal)
        real.FreeInstance(s->component);
    free_instance(s);
    count_instance(-1, fatal);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *s = enter(c, "fmi2SetupExperiment");
    return s == NULL ? refused(c) : leave(s, real.SetupExperiment(s->component,
        toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *s = enter(c, "fmi2EnterInitializationMode");
    return s == NULL ? refused(c) : leave(s, real.EnterInitializationMode(s->component));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *s = enter(c, "fmi2ExitInitializationMode");
    return s == NULL ? refused(c) : leave(s, real.ExitInitializationMode(s->component));
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *s = enter(c, "fmi2Terminate");
    return s == NULL ? refused(c) : leave(s, real.Terminate(s->component));
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *s = enter(c, "fmi2Reset");
    return s == NULL ? refused(c) : leave(s, real.Reset(s->component));
}

/* ---- FMI functions: variables ------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[],
                       size_t nvr, fmi2Real value[])
{
    Instance *s = enter(c, "fmi2GetReal");
    return s == NULL ? refused(c) : leave(s, real.GetReal(s->component, vr, nvr, value));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                          size_t nvr, fmi2Integer value[])
{
    Instance *s = enter(c, "fmi2GetInteger");
    return s == NULL ? refused(c) : leave(s, real.GetInteger(s->component, vr, nvr, value));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                          size_t nvr, fmi2Boolean value[])
{
    Instance *s = enter(c, "fmi2GetBoolean");
    return s == NULL ? refused(c) : leave(s, real.GetBoolean(s->component, vr, nvr, value));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                         size_t nvr, fmi2String value[])
{
    Instance *s = enter(c, "fmi2GetString");
    return s == NULL ? refused(c) : leave(s, real.GetString(s->component, vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[],
                       size_t nvr, const fmi2Real value[])
{
    Instance *s = enter(c, "fmi2SetReal");
    return s == NULL ? refused(c) : leave(s, real.SetReal(s->component, vr, nvr, value));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                          size_t nvr, const fmi2Integer value[])
{
    Instance *s = enter(c, "fmi2SetInteger");
    return s == NULL ? refused(c) : leave(s, real.SetInteger(s->component, vr, nvr, value));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                          size_t nvr, const fmi2Boolean value[])
{
    Instance *s = enter(c, "fmi2SetBoolean");
    return s == NULL ? refused(c) : leave(s, real.SetBoolean(s->component, vr, nvr, value));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                         size_t nvr, const fmi2String value[])
{
    Instance *s = enter(c, "fmi2SetString");
    return s == NULL ? refused(c) : leave(s, real.SetString(s->component, vr, nvr, value));
}

/* ---- FMI functions: FMU state ------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *s = enter(c, "fmi2GetFMUstate");
    return s == NULL ? refused(c) : leave(s, real.GetFMUstate(s->component, state));
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *s = enter(c, "fmi2SetFMUstate");
    return s == NULL ? refused(c) : leave(s, real.SetFMUstate(s->component, state));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *s = enter(c, "fmi2FreeFMUstate");
    return s == NULL ? refused(c) : leave(s, real.FreeFMUstate(s->component, state));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *s = enter(c, "fmi2SerializedFMUstateSize");
    return s == NULL ? refused(c)
                     : leave(s, real.SerializedFMUstateSize(s->component, state, size));
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state,
                                 fmi2Byte bytes[], size_t size)
{
    Instance *s = enter(c, "fmi2SerializeFMUstate");
    return s == NULL ? refused(c)
                     : leave(s, real.SerializeFMUstate(s->component, state, bytes, size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[],
                                   size_t size, fmi2FMUstate *state)
{
    Instance *s = enter(c, "fmi2DeSerializeFMUstate");
    return s == NULL ? refused(c)
                     : leave(s, real.DeSerializeFMUstate(s->component, bytes, size, state));
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                        const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    Instance *s = enter(c, "fmi2GetDirectionalDerivative");
    return s == NULL ? refused(c) : leave(s, real.GetDirectionalDerivative(s->component,
        vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown));
}

/* ---- FMI functions: co-simulation --------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    Instance *s = enter(c, "fmi2SetRealInputDerivatives");
    return s == NULL ? refused(c)
                     : leave(s, real.SetRealInputDerivatives(s->component, vr, nvr, order, value));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    Instance *s = enter(c, "fmi2GetRealOutputDerivatives");
    return s == NULL ? refused(c)
                     : leave(s, real.GetRealOutputDerivatives(s->component, vr, nvr, order, value));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *s = enter(c, "fmi2DoStep");
    return s == NULL ? refused(c) : leave(s, real.DoStep(s->component,
        currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint));
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *s = enter(c, "fmi2CancelStep");
    return s == NULL ? refused(c) : leave(s, real.CancelStep(s->component));
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value)
{
    Instance *s = enter(c, "fmi2GetStatus");
    return s == NULL ? refused(c) : leave(s, real.GetStatus(s->component, kind, value));
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value)
{
    Instance *s = enter(c, "fmi2GetRealStatus");
    return s == NULL ? refused(c) : leave(s, real.GetRealStatus(s->component, kind, value));
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value)
{
    Instance *s = enter(c, "fmi2GetIntegerStatus");
    return s == NULL ? refused(c) : leave(s, real.GetIntegerStatus(s->component, kind, value));
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value)
{
    Instance *s = enter(c, "fmi2GetBooleanStatus");
    return s == NULL ? refused(c) : leave(s, real.GetBooleanStatus(s->component, kind, value));
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value)
{
    Instance *s = enter(c, "fmi2GetStringStatus");
    return s == NULL ? refused(c) : leave(s, real.GetStringStatus(s->component, kind, value));
}
