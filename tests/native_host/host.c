/*
 * host.c: a minimal native FMI 2.0 co-simulation host, as a C/C++ tool
 * (Modelica or Simulink-style) would load an FMU: dlopen(RTLD_LOCAL) of
 * binaries/linux64/<id>.so, no Python in the process.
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
 * (each *_DIR is an extracted FMU; exit status 0 on success, 3 when an FMU
 * does not load or instantiate, 4 when a call fails; messages on stderr)
 *
 * Build: cc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host host.c -ldl
 */

#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    void *library;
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
    void *address = dlsym(fmu->library, name);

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

/* Load <dir>/binaries/linux64/<id>.so with RTLD_LOCAL and instantiate it. */
static void load(Fmu *fmu, const char *dir, const char *id, const char *guid)
{
    char path[4096], resources[4200];

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu->library == NULL) {
        fprintf(stderr, "host: cannot load %s: %s\n", path, dlerror());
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
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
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
    dlclose(es.library);
    dlclose(plant.library);
    return 0;
}
