/*
 * host3.c: a minimal native FMI 3.0 co-simulation host, as a C/C++ tool
 * (Modelica or Simulink-style) would load an FMU: no Python in the process.
 * The FMI 3.0 twin of host.c, with the same loop and the same output, so
 * that the two versions' numbers can be compared line by line.
 * Linux: dlopen(RTLD_LOCAL) of binaries/x86_64-linux/<id>.so (or
 * binaries/aarch64-linux/<id>.so when built for aarch64, e.g. run under
 * qemu-aarch64); Windows: LoadLibraryA of binaries/x86_64-windows/<id>.dll.
 *
 * It runs FlappingPlant + EsController with the harmonic wiring, in the
 * exchange order of cosim/algorithm.py: at t_k read the plant's z and w, set
 * the controller's z, read the controller's tau_bias/tau_sin/tau_cos, set
 * them on the plant, print "t z w", then step the plant and the controller
 * from t_k to t_k + h.  Start values are the FMUs' own (the paper case).
 * Each fmi3DoStep must report what FMI 3.0 asks of a completed step: no
 * event, no early return, no request to terminate, lastSuccessfulTime =
 * t_k + h.
 *
 * usage: host3 STEP N_STEPS PLANT_DIR PLANT_TOKEN ES_DIR ES_TOKEN
 *              VR_PLANT_Z VR_PLANT_W VR_PLANT_BIAS VR_PLANT_SIN VR_PLANT_COS
 *              VR_ES_Z VR_ES_BIAS VR_ES_SIN VR_ES_COS
 * (each *_DIR is an extracted FMU, on Windows a Windows path such as
 * Z:/tmp/plant; *_TOKEN its instantiationToken; exit status 0 on success, 3
 * when an FMU does not load or instantiate, 4 when a call fails or a step
 * reports something else; messages on stderr).
 *
 * Build: cc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host3 host3.c -ldl
 *        x86_64-w64-mingw32-gcc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host3.exe host3.c
 *        aarch64-linux-gnu-gcc -std=c99 -Wall -Wextra -I<fmpy>/c-code -o host3 host3.c -ldl
 */

#define HOST_NAME "host3"
#include "platform.h"

#include "fmi3Functions.h"

/* ---- the host ------------------------------------------------------------------------------ */

typedef struct {
    const char *id;
    Library library;
    fmi3Instance instance;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3TerminateTYPE *Terminate;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3DoStepTYPE *DoStep;
} Fmu;

/* FMI 3.0's logger: the text as it is, no format. */
static void log_message(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                        fmi3String message)
{
    fprintf(stderr, "[%s] status %d %s: %s\n", environment != NULL ? (const char *)environment : "?", (int)status,
            category != NULL ? category : "", message != NULL ? message : "");
}

/* Load <dir>/binaries/<platform>/<id><suffix> and instantiate it for Co-Simulation. */
static void load(Fmu *fmu, const char *dir, const char *id, const char *token)
{
    char resources[4200];

    fmu->id = id;
    fmu->library = load_binary(dir, FMI3_PLATFORM, id);
    BIND(fmu, "fmi3", InstantiateCoSimulation);
    BIND(fmu, "fmi3", FreeInstance);
    BIND(fmu, "fmi3", EnterInitializationMode);
    BIND(fmu, "fmi3", ExitInitializationMode);
    BIND(fmu, "fmi3", Terminate);
    BIND(fmu, "fmi3", GetFloat64);
    BIND(fmu, "fmi3", SetFloat64);
    BIND(fmu, "fmi3", DoStep);
    /* FMI 3.0: a native path with a trailing separator */
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    fmu->instance = fmu->InstantiateCoSimulation(id, token, resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL,
                                                 0, (fmi3InstanceEnvironment)id, log_message, NULL);
    if (fmu->instance == NULL) {
        fprintf(stderr, "host3: fmi3InstantiateCoSimulation of %s failed\n", id);
        exit(3);
    }
}

static void check(fmi3Status status, const char *what)
{
    if (status > fmi3Warning) {
        fprintf(stderr, "host3: %s returned status %d\n", what, (int)status);
        exit(4);
    }
}

static void initialize(Fmu *fmu, double stop)
{
    check(fmu->EnterInitializationMode(fmu->instance, fmi3False, 0.0, 0.0, fmi3True, stop),
          "fmi3EnterInitializationMode");
    check(fmu->ExitInitializationMode(fmu->instance), "fmi3ExitInitializationMode");
}

static void step(Fmu *fmu, double t, double h)
{
    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    fmi3Float64 reached = -1.0;

    check(fmu->DoStep(fmu->instance, t, h, fmi3True, &event, &terminate, &early, &reached), "fmi3DoStep");
    if (event || terminate || early || reached != t + h) {
        fprintf(stderr, "host3: %s fmi3DoStep(%.17g, %.17g) reported event %d, terminate %d, early return %d, "
                "lastSuccessfulTime %.17g\n", fmu->id, t, h, (int)event, (int)terminate, (int)early, reached);
        exit(4);
    }
}

int main(int argc, char **argv)
{
    Arguments arguments = parse_arguments(argc, argv);
    Fmu plant, es;
    fmi3ValueReference vr[9];
    fmi3Float64 zw[2], harmonics[3];
    double h = arguments.step;
    long n = arguments.n_steps, k;
    int i;

    memset(&plant, 0, sizeof plant);
    memset(&es, 0, sizeof es);
    for (i = 0; i < 9; i++)
        vr[i] = (fmi3ValueReference)arguments.vr[i];
    load(&plant, arguments.plant_dir, "FlappingPlant", arguments.plant_token);
    load(&es, arguments.es_dir, "EsController", arguments.es_token);
    initialize(&plant, n * h);
    initialize(&es, n * h);
    for (k = 0;; k++) {
        double t = k * h;

        check(plant.GetFloat64(plant.instance, &vr[0], 2, zw, 2), "plant fmi3GetFloat64");
        check(es.SetFloat64(es.instance, &vr[5], 1, &zw[0], 1), "controller fmi3SetFloat64");
        check(es.GetFloat64(es.instance, &vr[6], 3, harmonics, 3), "controller fmi3GetFloat64");
        check(plant.SetFloat64(plant.instance, &vr[2], 3, harmonics, 3), "plant fmi3SetFloat64");
        printf("%.17g %.17g %.17g\n", t, zw[0], zw[1]);
        if (k == n)
            break;
        step(&plant, t, h);
        step(&es, t, h);
    }
    check(plant.Terminate(plant.instance), "plant fmi3Terminate");
    check(es.Terminate(es.instance), "controller fmi3Terminate");
    plant.FreeInstance(plant.instance);
    es.FreeInstance(es.instance);
    close_library(es.library);
    close_library(plant.library);
    return 0;
}
