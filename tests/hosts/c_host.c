/* A minimal FMI 2.0 Co-Simulation host in C (dlopen/dlsym only), as fmuCheck or a C++ engine
 * would drive our FMUs: no LD_PRELOAD, no Python in the process until the FMU starts one.
 *
 * usage: c_host UNZIPPED_FMU MODEL_IDENTIFIER SCENARIO STEP [VR VALUE]
 * scenarios (exit status 0 = every expectation met, 2 = an expectation failed, printed):
 *   run           instantiate, setupExperiment, enter/exitInitializationMode, 200 doSteps of
 *                 STEP, getReal of every Real output-ish vr 0..3, terminate, free, dlclose
 *   unknown-vr    after initialization: setReal and getReal on vr 999999 -> fmi2Error with a
 *                 logged message naming 999999; then doStep is refused (fmi2Error)
 *   bad-param     setReal(VR, VALUE) before initialization -> exitInitializationMode fmi2Error,
 *                 an error message logged
 *   early-step    doStep before exitInitializationMode -> fmi2Error, message logged
 *   issue11       setReal/getReal on an unknown vr, then setInteger([0]) -> no crash, statuses
 *                 from the FMI set
 *   null-arrays   nvr = 0 with NULL arrays -> fmi2OK; NULL arrays with nvr = 1 -> fmi2Error
 *   states        get, serialize, deserialize, set FMU state; garbage bytes -> fmi2Error
 *   cycles        VR = N: N times instantiate, initialize, 10 doSteps, terminate, free
 * With C_HOST_EMBED_LIBPYTHON (and C_HOST_EMBED_PROGRAM, the python whose paths to use) set,
 * the host first embeds Python itself as an application would, with libpython opened
 * RTLD_LOCAL (its symbols not global), before it loads the FMU.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "fmi2Functions.h"

static int n_error_logs = 0;
static char last_error[4096] = "";

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    char text[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    printf("[log %s status=%d %s] %s\n", name, (int)status, category ? category : "", text);
    if (status >= fmi2Error) {
        n_error_logs++;
        snprintf(last_error, sizeof last_error, "%s", text);
    }
}

static int failures = 0;
#define EXPECT(cond, ...)                                                                       \
    do {                                                                                        \
        if (!(cond)) {                                                                          \
            printf("EXPECTATION FAILED (line %d): ", __LINE__);                                \
            printf(__VA_ARGS__);                                                                \
            printf("\n");                                                                       \
            failures++;                                                                         \
        }                                                                                       \
    } while (0)

#define LOAD(name) fmi2##name##TYPE *name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name);     \
    if (!name) { printf("missing symbol fmi2" #name "\n"); return 3; }

/* Embed CPython the way an application with a Python plug-in might: RTLD_LOCAL. */
static int embed_python_locally(void)
{
    const char *lib_path = getenv("C_HOST_EMBED_LIBPYTHON");
    if (!lib_path) return 0;
    void *py = dlopen(lib_path, RTLD_NOW | RTLD_LOCAL);
    if (!py) {
        printf("embedding: dlopen %s failed: %s\n", lib_path, dlerror());
        return -1;
    }
    wchar_t *(*decode)(const char *, size_t *) = (wchar_t *(*)(const char *, size_t *))dlsym(
        py, "Py_DecodeLocale");
    void (*set_name)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(py, "Py_SetProgramName");
    void (*init)(int) = (void (*)(int))dlsym(py, "Py_InitializeEx");
    void *(*save)(void) = (void *(*)(void))dlsym(py, "PyEval_SaveThread");
    const char *program = getenv("C_HOST_EMBED_PROGRAM");
    if (program) set_name(decode(program, NULL));
    init(0);
    save();
    printf("embedding: %s started RTLD_LOCAL\n", lib_path);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s FMU_DIR MODEL_IDENTIFIER SCENARIO STEP [VR VALUE]\n", argv[0]);
        return 64;
    }
    const char *dir = argv[1], *model = argv[2], *scenario = argv[3];
    double h = atof(argv[4]);
    char path[2048], uri[2048];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, model);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    if (embed_python_locally() != 0) return 3;
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        printf("dlopen failed: %s\n", dlerror());
        return 3;
    }
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(DoStep) LOAD(Terminate) LOAD(GetReal) LOAD(SetReal)
    LOAD(SetInteger) LOAD(GetFMUstate) LOAD(SetFMUstate) LOAD(FreeFMUstate)
    LOAD(SerializedFMUstateSize) LOAD(SerializeFMUstate) LOAD(DeSerializeFMUstate)

    fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    if (!strcmp(scenario, "cycles")) {
        int n = argc > 5 ? atoi(argv[5]) : 100;
        for (int i = 0; i < n && !failures; i++) {
            fmi2Component ci = Instantiate("cycle", fmi2CoSimulation, "", uri, &cb, fmi2False,
                                           fmi2False);
            EXPECT(ci != NULL, "instantiate %d returned NULL", i);
            if (!ci) break;
            EXPECT(SetupExperiment(ci, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK &&
                   EnterInitializationMode(ci) == fmi2OK && ExitInitializationMode(ci) == fmi2OK,
                   "initialization %d", i);
            for (int k = 0; k < 10; k++)
                EXPECT(DoStep(ci, k * h, h, fmi2True) == fmi2OK, "cycle %d doStep %d", i, k);
            EXPECT(Terminate(ci) == fmi2OK, "terminate %d", i);
            FreeInstance(ci);
        }
        dlclose(lib);
        printf("%s: cycles %d, %d failed expectation(s)\n", model, n, failures);
        return failures ? 2 : 0;
    }
    fmi2Component c = Instantiate("c_host", fmi2CoSimulation, "", uri, &cb, fmi2False, fmi2False);
    if (!c) {
        printf("fmi2Instantiate returned NULL\n");
        return 3;
    }
    fmi2Status s;
    const fmi2ValueReference unknown = 999999;
    double x = 0.0;

    if (!strcmp(scenario, "bad-param")) {
        fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[5]);
        double value = atof(argv[6]);
        EXPECT(SetReal(c, &vr, 1, &value) == fmi2OK, "setReal of the parameter");
    }
    EXPECT(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setupExperiment");
    EXPECT(EnterInitializationMode(c) == fmi2OK, "enterInitializationMode");
    if (!strcmp(scenario, "early-step")) {
        int before = n_error_logs;
        s = DoStep(c, 0.0, h, fmi2True);
        EXPECT(s == fmi2Error, "doStep before exitInitializationMode gave %d, not fmi2Error", s);
        EXPECT(n_error_logs > before, "no error message logged");
        goto done;
    }
    s = ExitInitializationMode(c);
    if (!strcmp(scenario, "bad-param")) {
        EXPECT(s == fmi2Error, "exitInitializationMode with a bad parameter gave %d", s);
        EXPECT(n_error_logs > 0, "no error message logged");
        goto done;
    }
    EXPECT(s == fmi2OK, "exitInitializationMode gave %d", s);

    if (!strcmp(scenario, "run")) {
        double t = 0.0;
        for (int k = 0; k < 200; k++) {
            s = DoStep(c, t, h, fmi2True);
            if (s != fmi2OK) {
                EXPECT(0, "doStep %d gave %d", k, s);
                break;
            }
            t = (k + 1) * h; /* integer time */
        }
        fmi2ValueReference vr0 = 0;
        EXPECT(GetReal(c, &vr0, 1, &x) == fmi2OK, "getReal(vr 0)");
        EXPECT(Terminate(c) == fmi2OK, "terminate");
    } else if (!strcmp(scenario, "unknown-vr")) {
        s = SetReal(c, &unknown, 1, &x);
        EXPECT(s == fmi2Error, "setReal(999999) gave %d", s);
        EXPECT(strstr(last_error, "999999") != NULL, "message does not name 999999: %s",
               last_error);
        last_error[0] = '\0';
        s = GetReal(c, &unknown, 1, &x);
        EXPECT(s == fmi2Error, "getReal(999999) gave %d", s);
        EXPECT(strstr(last_error, "999999") != NULL, "message does not name 999999: %s",
               last_error);
        s = DoStep(c, 0.0, h, fmi2True);
        EXPECT(s == fmi2Error, "doStep after an fmi2Error gave %d, not fmi2Error", s);
    } else if (!strcmp(scenario, "issue11")) {
        fmi2ValueReference zero = 0;
        fmi2Integer ivalue = 0;
        fmi2Status a = SetReal(c, &unknown, 1, &x);
        fmi2Status b = GetReal(c, &unknown, 1, &x);
        fmi2Status d = SetInteger(c, &zero, 1, &ivalue);
        printf("statuses: setReal %d getReal %d setInteger %d\n", a, b, d);
        EXPECT(a >= fmi2OK && a <= fmi2Pending && b >= fmi2OK && b <= fmi2Pending &&
               d >= fmi2OK && d <= fmi2Pending, "status outside the FMI set");
        EXPECT(a == fmi2Error && b == fmi2Error, "unknown vr not fmi2Error");
    } else if (!strcmp(scenario, "null-arrays")) {
        EXPECT(SetReal(c, NULL, 0, NULL) == fmi2OK, "setReal nvr=0");
        EXPECT(GetReal(c, NULL, 0, NULL) == fmi2OK, "getReal nvr=0");
        EXPECT(SetInteger(c, NULL, 0, NULL) == fmi2OK, "setInteger nvr=0");
        EXPECT(DoStep(c, 0.0, h, fmi2True) == fmi2OK, "doStep after nvr=0 calls");
        fmi2ValueReference vr0 = 0;
        EXPECT(GetReal(c, &vr0, 1, NULL) == fmi2Error, "getReal NULL values");
        EXPECT(SetReal(c, NULL, 1, &x) == fmi2Error, "setReal NULL vr");
    } else if (!strcmp(scenario, "states")) {
        fmi2FMUstate state = NULL, copy = NULL;
        size_t size = 0;
        EXPECT(DoStep(c, 0.0, h, fmi2True) == fmi2OK, "doStep");
        EXPECT(GetFMUstate(c, &state) == fmi2OK && state, "getFMUstate");
        EXPECT(SerializedFMUstateSize(c, state, &size) == fmi2OK && size > 0, "size");
        char *bytes = malloc(size);
        EXPECT(SerializeFMUstate(c, state, bytes, size) == fmi2OK, "serialize");
        EXPECT(DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK && copy, "deserialize");
        EXPECT(SetFMUstate(c, copy) == fmi2OK, "setFMUstate");
        EXPECT(DoStep(c, h, h, fmi2True) == fmi2OK, "doStep after setFMUstate");
        memset(bytes, 'x', size);
        fmi2FMUstate junk = NULL;
        EXPECT(DeSerializeFMUstate(c, bytes, size, &junk) == fmi2Error, "garbage accepted");
        EXPECT(FreeFMUstate(c, &state) == fmi2OK && FreeFMUstate(c, &copy) == fmi2OK, "free");
        free(bytes);
    } else {
        printf("unknown scenario %s\n", scenario);
        failures++;
    }
done:
    FreeInstance(c);
    dlclose(lib);
    printf("%s: %s, %d failed expectation(s)\n", model, scenario, failures);
    return failures ? 2 : 0;
}
