/*
 * host.c: a minimal native FMI 2.0 co-simulation host, as a C/C++ tool
 * (Modelica or Simulink-style) would load an FMU: no Python in the process.
 * Linux: dlopen(RTLD_LOCAL) of binaries/linux64/<id>.so; Windows:
 * LoadLibraryA of binaries/win64/<id>.dll (the platform layer, shared with
 * host3.c, is platform.h).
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

#define HOST_NAME "host"
#include "platform.h"

#include <stdarg.h>

#include "fmi2Functions.h"

/* ---- the host ------------------------------------------------------------------ */

typedef struct {
    const char *id;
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

/* Load <dir>/binaries/<platform>/<id><suffix> and instantiate it. */
static void load(Fmu *fmu, const char *dir, const char *id, const char *guid)
{
    char resources[4200];

    fmu->id = id;
    fmu->library = load_binary(dir, FMI2_PLATFORM, id);
    BIND(fmu, "fmi2", Instantiate);
    BIND(fmu, "fmi2", FreeInstance);
    BIND(fmu, "fmi2", SetupExperiment);
    BIND(fmu, "fmi2", EnterInitializationMode);
    BIND(fmu, "fmi2", ExitInitializationMode);
    BIND(fmu, "fmi2", Terminate);
    BIND(fmu, "fmi2", GetReal);
    BIND(fmu, "fmi2", SetReal);
    BIND(fmu, "fmi2", DoStep);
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
    Arguments arguments = parse_arguments(argc, argv);
    Fmu plant = { 0 }, es = { 0 };
    fmi2ValueReference vr[9];
    fmi2Real zw[2], harmonics[3];
    double step = arguments.step;
    long n = arguments.n_steps, k;
    int i;

    for (i = 0; i < 9; i++)
        vr[i] = (fmi2ValueReference)arguments.vr[i];
    load(&plant, arguments.plant_dir, "FlappingPlant", arguments.plant_token);
    load(&es, arguments.es_dir, "EsController", arguments.es_token);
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
