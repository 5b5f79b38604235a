/*
 * host.c: a minimal native FMI 2.0 co-simulation host, as a C/C++ tool
 * (Modelica or Simulink-style) would load an FMU: no Python in the process.
 * Linux: dlopen(RTLD_LOCAL) of binaries/linux64/<id>.so; Windows:
 * LoadLibraryA of binaries/win64/<id>.dll (the only platform-specific part is
 * the small block of library calls below).
 *
 * It runs FlappingPlant + EsController with the harmonic wiring, in the
 * exchange order of cosim/algorithm.py: at t_k read the plant's z and w, set
 * the controller's z, read the controller's tau_bias/tau_sin/tau_cos, set
 * them on the plant, print "t z w", then step the plant and the controller
 * from t_k to t_k + h.  Start values are the FMUs' own (the paper case).
 *
 * usage: host STEP N_STEPS PLANT_DIR PLANT_GUID ES_DIR ES_GUID
 *             VR_PLANT_Z VR_PLANT_W VR_PLANT_BIAS VR_PLANT_SIN VR_PLANT_COS
 *             VR_ES_Z VR_ES_BIAS VR_ES_SIN VR_ES_COS
 * (each *_DIR is an extracted FMU, on Windows a Windows path such as
 * Z:/tmp/plant; exit status 0 on success, 3 when an FMU does not load or
 * instantiate, 4 when a call fails; messages on stderr).  With the
 * environment variable HOST_RTLD_GLOBAL set (POSIX), the libraries are opened
 * RTLD_GLOBAL instead, as some tools open them: each FMU must then still use
 * its own internal symbols, not those of an FMU loaded before it.
 *
 * Build: cc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host host.c -ldl
 *        x86_64-w64-mingw32-gcc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host.exe host.c
 */

#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1 /* mingw-w64: C99 printf/strtod, not msvcrt's (exact %.17g both ways) */
#include <windows.h>
#define BINARIES "win64"
#define SUFFIX ".dll"
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#define BINARIES "linux64"
#define SUFFIX ".so"
#endif

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* ---- the platform layer: open a library, look up a symbol, close it ---------- */

#ifdef _WIN32
typedef HMODULE Library;

static Library open_library(const char *path) { return LoadLibraryA(path); }

static void *library_symbol(Library library, const char *name)
{
    FARPROC address = GetProcAddress(library, name);
    void *object;

    memcpy(&object, &address, sizeof object); /* ISO C has no function-to-object pointer cast */
    return object;
}

static void close_library(Library library) { FreeLibrary(library); }

static void print_load_error(const char *path)
{
    fprintf(stderr, "host: cannot load %s: Windows error %lu\n", path, (unsigned long)GetLastError());
}
#else
typedef void *Library;

static Library open_library(const char *path)
{
    return dlopen(path, RTLD_NOW | (getenv("HOST_RTLD_GLOBAL") != NULL ? RTLD_GLOBAL : RTLD_LOCAL));
}

static void *library_symbol(Library library, const char *name) { return dlsym(library, name); }

static void close_library(Library library) { dlclose(library); }

static void print_load_error(const char *path) { fprintf(stderr, "host: cannot load %s: %s\n", path, dlerror()); }
#endif

/* ---- the host ------------------------------------------------------------------ */

typedef struct {
    Library library;
    fmi2Component component;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2GetRealTYPE *GetReal;
    fmi2SetRealTYPE *SetReal;
    fmi2DoStepTYPE *DoStep;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;

    (void)env;
    fprintf(stderr, "[%s] status %d %s: ", name != NULL ? name : "?", (int)status,
            category != NULL ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

static const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };

static void *symbol(Fmu *fmu, const char *name)
{
    void *address = library_symbol(fmu->library, name);

    if (address == NULL) {
        fprintf(stderr, "host: missing %s\n", name);
        exit(3);
    }
    return address;
}

/* Look up fmi2<name> and store it in the function pointer fmu->name
   (memcpy: ISO C has no cast between object and function pointers). */
#define BIND(fmu, name)                                   \
    do {                                                  \
        void *address_ = symbol(fmu, "fmi2" #name);       \
        memcpy(&(fmu)->name, &address_, sizeof address_); \
    } while (0)

/* Load <dir>/binaries/<platform>/<id><suffix> and instantiate it. */
static void load(Fmu *fmu, const char *dir, const char *id, const char *guid)
{
    char path[4096], resources[4200];

    snprintf(path, sizeof path, "%s/binaries/" BINARIES "/%s" SUFFIX, dir, id);
    fmu->library = open_library(path);
    if (fmu->library == NULL) {
        print_load_error(path);
        exit(3);
    }
    BIND(fmu, Instantiate);
    BIND(fmu, FreeInstance);
    BIND(fmu, SetupExperiment);
    BIND(fmu, EnterInitializationMode);
    BIND(fmu, ExitInitializationMode);
    BIND(fmu, Terminate);
    BIND(fmu, GetReal);
    BIND(fmu, SetReal);
    BIND(fmu, DoStep);
    /* file:///C:/x/resources on Windows, file:///x/resources elsewhere */
    snprintf(resources, sizeof resources, "file://%s%s/resources", dir[0] == '/' ? "" : "/", dir);
    fmu->component = fmu->Instantiate(id, fmi2CoSimulation, guid, resources, &callbacks,
                                      fmi2False, fmi2False);
    if (fmu->component == NULL) {
        fprintf(stderr, "host: fmi2Instantiate of %s failed\n", id);
        exit(3);
    }
}

static void check(fmi2Status status, const char *what)
{
    if (status > fmi2Warning) {
        fprintf(stderr, "host: %s returned status %d\n", what, (int)status);
        exit(4);
    }
}

static void initialize(Fmu *fmu, double stop)
{
    check(fmu->SetupExperiment(fmu->component, fmi2False, 0.0, 0.0, fmi2True, stop),
          "fmi2SetupExperiment");
    check(fmu->EnterInitializationMode(fmu->component), "fmi2EnterInitializationMode");
    check(fmu->ExitInitializationMode(fmu->component), "fmi2ExitInitializationMode");
}

int main(int argc, char **argv)
{
    Fmu plant = { 0 }, es = { 0 };
    fmi2ValueReference vr[9];
    fmi2Real zw[2], harmonics[3];
    double step;
    long n, k;
    int i;

    if (argc != 16) {
        fprintf(stderr, "usage: host STEP N_STEPS PLANT_DIR PLANT_GUID ES_DIR ES_GUID VR*9\n");
        return 2;
    }
    step = strtod(argv[1], NULL);
    n = strtol(argv[2], NULL, 10);
    for (i = 0; i < 9; i++)
        vr[i] = (fmi2ValueReference)strtoul(argv[7 + i], NULL, 10);
    load(&plant, argv[3], "FlappingPlant", argv[4]);
    load(&es, argv[5], "EsController", argv[6]);
    initialize(&plant, n * step);
    initialize(&es, n * step);
    for (k = 0;; k++) {
        double t = k * step;

        check(plant.GetReal(plant.component, &vr[0], 2, zw), "plant fmi2GetReal");
        check(es.SetReal(es.component, &vr[5], 1, &zw[0]), "controller fmi2SetReal");
        check(es.GetReal(es.component, &vr[6], 3, harmonics), "controller fmi2GetReal");
        check(plant.SetReal(plant.component, &vr[2], 3, harmonics), "plant fmi2SetReal");
        printf("%.17g %.17g %.17g\n", t, zw[0], zw[1]);
        if (k == n)
            break;
        check(plant.DoStep(plant.component, t, step, fmi2True), "plant fmi2DoStep");
        check(es.DoStep(es.component, t, step, fmi2True), "controller fmi2DoStep");
    }
    check(plant.Terminate(plant.component), "plant fmi2Terminate");
    check(es.Terminate(es.component), "controller fmi2Terminate");
    plant.FreeInstance(plant.component);
    es.FreeInstance(es.component);
    close_library(es.library);
    close_library(plant.library);
    return 0;
}
