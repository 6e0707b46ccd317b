/* A stand-in for foilcosim-fmi2.abi3.dll (test double, no Python): the prefixed FMI functions
 * the loader resolves; Instantiate returns an instance, every other call fmi2OK (0). Calls are
 * recorded on stdout. */
#include <stdio.h>

#define EXPORT __declspec(dllexport)

static int instance;

EXPORT void foilcosim_layer_bind(const char *binary_path, const char *python_note)
{
    printf("fake layer: bound to %s; python: %s\n", binary_path, python_note);
}

EXPORT void *foilcosim_fmi2Instantiate(const char *name, int type, const char *guid,
                                       const char *resources, const void *functions,
                                       int visible, int logging)
{
    (void)type, (void)guid, (void)functions, (void)visible, (void)logging;
    printf("fake layer: instantiate %s at %s\n", name, resources);
    return &instance;
}

EXPORT void foilcosim_fmi2FreeInstance(void *c) { printf("fake layer: free %d\n", c == &instance); }

EXPORT int foilcosim_fmi2DoStep(void *c, double t, double h, int no_prior)
{
    (void)no_prior;
    printf("fake layer: doStep %d t=%g h=%g\n", c == &instance, t, h);
    return 0;
}

EXPORT int foilcosim_fmi2SetupExperiment(void *c, int tol_defined, double tol, double start,
                                         int stop_defined, double stop)
{
    (void)tol_defined, (void)tol, (void)stop_defined;
    printf("fake layer: setupExperiment %d start=%g stop=%g\n", c == &instance, start, stop);
    return 0;
}

/* The other FMI functions: only resolved by the loader here, never called. */
#define OK(name)                                                                                \
    EXPORT int foilcosim_fmi2##name(void) { return 0; }
OK(SetDebugLogging) OK(EnterInitializationMode) OK(ExitInitializationMode)
OK(Terminate) OK(Reset) OK(GetReal) OK(GetInteger) OK(GetBoolean) OK(GetString) OK(SetReal)
OK(SetInteger) OK(SetBoolean) OK(SetString) OK(GetFMUstate) OK(SetFMUstate) OK(FreeFMUstate)
OK(SerializedFMUstateSize) OK(SerializeFMUstate) OK(DeSerializeFMUstate)
OK(GetDirectionalDerivative) OK(SetRealInputDerivatives) OK(GetRealOutputDerivatives)
OK(CancelStep) OK(GetStatus) OK(GetRealStatus) OK(GetIntegerStatus) OK(GetBooleanStatus)
OK(GetStringStatus)
