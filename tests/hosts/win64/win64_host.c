/* A minimal FMI 2.0 Co-Simulation host for Windows (LoadLibrary/GetProcAddress only), run
 * under wine by tests/hosts/test_win64.py.
 *
 * usage: win64_host.exe DLL RESOURCE_URI SCENARIO [PYTHON_DLL]
 * scenarios (exit status 0 = the DLL loaded and fmi2Instantiate returned an instance, 3 = it
 * returned NULL, 4 = LoadLibrary failed, 2 = an expectation failed, printed):
 *   version      fmi2GetVersion and fmi2GetTypesPlatform only
 *   instantiate  fmi2Instantiate; on NULL: fmi2DoStep(NULL) and fmi2SetupExperiment(NULL) give
 *                fmi2Error, fmi2FreeInstance(NULL) returns; on an instance: setupExperiment,
 *                one doStep, free (every call fmi2OK)
 *   preloaded    LoadLibrary(PYTHON_DLL) and its Py_InitializeEx(0) first (a Python host), then
 *                as instantiate
 *   preloaded-cold  LoadLibrary(PYTHON_DLL) without starting it, then as instantiate
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <windows.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    char text[8192];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    printf("[log %s status=%d %s] %s\n", name, (int)status, category ? category : "", text);
}

static int failures = 0;
#define EXPECT(cond, what)                                                                      \
    do {                                                                                        \
        if (!(cond)) {                                                                          \
            printf("EXPECTATION FAILED (line %d): %s\n", __LINE__, what);                      \
            failures++;                                                                         \
        }                                                                                       \
    } while (0)

#define LOAD(name)                                                                              \
    fmi2##name##TYPE *name = (fmi2##name##TYPE *)(void (*)(void))GetProcAddress(lib, "fmi2" #name); \
    if (!name) {                                                                                \
        printf("missing symbol fmi2" #name "\n");                                              \
        return 2;                                                                               \
    }

typedef void initialize_ex_fn(int);

int main(int argc, char **argv)
{
    if (argc < 4) {
        printf("usage: win64_host DLL RESOURCE_URI SCENARIO [PYTHON_DLL]\n");
        return 2;
    }
    const char *scenario = argv[3];
    setvbuf(stdout, NULL, _IONBF, 0);
    if (strncmp(scenario, "preloaded", 9) == 0) {
        HMODULE py = argc > 4 ? LoadLibraryA(argv[4]) : NULL;
        if (!py) {
            printf("cannot load %s\n", argc > 4 ? argv[4] : "(no PYTHON_DLL)");
            return 2;
        }
        initialize_ex_fn *init = (initialize_ex_fn *)(void (*)(void))GetProcAddress(py, "Py_InitializeEx");
        if (strcmp(scenario, "preloaded") == 0 && init) init(0);
    }
    HMODULE lib = LoadLibraryA(argv[1]);
    if (!lib) {
        printf("LoadLibrary failed: Windows error %lu\n", (unsigned long)GetLastError());
        return 4;
    }
    LOAD(GetVersion)
    LOAD(GetTypesPlatform)
    printf("fmi2GetVersion: %s\nfmi2GetTypesPlatform: %s\n", GetVersion(), GetTypesPlatform());
    EXPECT(strcmp(GetVersion(), "2.0") == 0, "fmi2GetVersion is 2.0");
    EXPECT(strcmp(GetTypesPlatform(), "default") == 0, "fmi2GetTypesPlatform is default");
    if (strcmp(scenario, "version") == 0) return failures ? 2 : 0;
    LOAD(Instantiate)
    LOAD(FreeInstance)
    LOAD(SetupExperiment)
    LOAD(DoStep)
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = Instantiate("win64", fmi2CoSimulation, "{guid}", argv[2], &callbacks,
                                  fmi2False, fmi2False);
    if (!c) {
        printf("fmi2Instantiate returned NULL\n");
        EXPECT(DoStep(NULL, 0.0, 0.01, fmi2True) == fmi2Error, "doStep(NULL) is fmi2Error");
        EXPECT(SetupExperiment(NULL, fmi2False, 0.0, 0.0, fmi2False, 1.0) == fmi2Error,
               "setupExperiment(NULL) is fmi2Error");
        FreeInstance(NULL);
        return failures ? 2 : 3;
    }
    printf("fmi2Instantiate returned an instance\n");
    EXPECT(SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 1.0) == fmi2OK, "setupExperiment");
    EXPECT(DoStep(c, 0.0, 0.01, fmi2True) == fmi2OK, "doStep");
    FreeInstance(c);
    printf("freed\n");
    return failures ? 2 : 0;
}
