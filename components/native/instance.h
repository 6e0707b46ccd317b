/* instance.h: one FMU instance of the FMI 2.0 Co-Simulation layer (fmi2cs.c, fmi2state.c). */
#ifndef FOIL_INSTANCE_H
#define FOIL_INSTANCE_H

#include "pyhost.h"
#include "fmi2Functions.h"

/* The layer's FMI functions are foilcosim_fmi2*: only the FMU's loader calls them, so no host
 * that scans a process for fmi2* symbols can reach them. (fmpy's fmi2Functions.h ignores
 * FMI2_FUNCTION_PREFIX; its fmi2FullName is redefined here.) layer.map exports foilcosim_* only. */
#undef fmi2FullName
#define fmi2FullName(name) foilcosim_##name
/* the prefixed prototypes (the header declared the plain names) */
    fmi2GetTypesPlatformTYPE fmi2GetTypesPlatform; fmi2GetVersionTYPE fmi2GetVersion;
    fmi2SetDebugLoggingTYPE fmi2SetDebugLogging; fmi2InstantiateTYPE fmi2Instantiate;
    fmi2FreeInstanceTYPE fmi2FreeInstance; fmi2SetupExperimentTYPE fmi2SetupExperiment;
    fmi2EnterInitializationModeTYPE fmi2EnterInitializationMode;
    fmi2ExitInitializationModeTYPE fmi2ExitInitializationMode; fmi2TerminateTYPE fmi2Terminate;
    fmi2ResetTYPE fmi2Reset; fmi2GetRealTYPE fmi2GetReal; fmi2GetIntegerTYPE fmi2GetInteger;
    fmi2GetBooleanTYPE fmi2GetBoolean; fmi2GetStringTYPE fmi2GetString;
    fmi2SetRealTYPE fmi2SetReal; fmi2SetIntegerTYPE fmi2SetInteger;
    fmi2SetBooleanTYPE fmi2SetBoolean; fmi2SetStringTYPE fmi2SetString;
    fmi2GetFMUstateTYPE fmi2GetFMUstate; fmi2SetFMUstateTYPE fmi2SetFMUstate;
    fmi2FreeFMUstateTYPE fmi2FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE fmi2SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE fmi2SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE fmi2DeSerializeFMUstate;
    fmi2GetDirectionalDerivativeTYPE fmi2GetDirectionalDerivative;
    fmi2SetRealInputDerivativesTYPE fmi2SetRealInputDerivatives;
    fmi2GetRealOutputDerivativesTYPE fmi2GetRealOutputDerivatives; fmi2DoStepTYPE fmi2DoStep;
    fmi2CancelStepTYPE fmi2CancelStep; fmi2GetStatusTYPE fmi2GetStatus;
    fmi2GetRealStatusTYPE fmi2GetRealStatus; fmi2GetIntegerStatusTYPE fmi2GetIntegerStatus;
    fmi2GetBooleanStatusTYPE fmi2GetBooleanStatus; fmi2GetStringStatusTYPE fmi2GetStringStatus;

typedef enum { PH_INSTANTIATED, PH_INIT, PH_STEP, PH_TERMINATED, PH_ERROR, PH_FATAL } Phase;
extern const char *const PHASE_NAME[];
#define M(p) (1u << (p))
#define ANY_BUT_FATAL (M(PH_INSTANTIATED) | M(PH_INIT) | M(PH_STEP) | M(PH_TERMINATED) | M(PH_ERROR))
#define SETTABLE (M(PH_INSTANTIATED) | M(PH_INIT) | M(PH_STEP))

typedef struct {
    char *name, *resources, *model;
    char *package;        /* slavemodule.txt's package part with its dot ("" for none) */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on, visible, terminated;
    char **categories;
    size_t n_categories;
    Phase phase;
    double time;          /* end of the last successful step (start time before any) */
    PyObject *cls, *slave;
    PyObject *do_step;    /* the slave's bound do_step */
    PyObject *strings;    /* keeps the UTF-8 bytes behind the last fmi2GetString alive */
    size_t n_vr;
    unsigned char *vr_type;
    char **vr_name;
    /* direct value access (fmi2values.c), from slave.native_tables() when the slave has it:
     * the slave's __dict__, per vr the attribute name (new reference) of a plain Real read as
     * float(dict[name]) (get_key) or written as dict[name] = value (set_key), else NULL; the
     * inputs' range checks of do_step (bound_*); step_checks: do_step takes inputs_checked;
     * refresh: the slave's refresh_outputs (NULL: none), called before reading a live output
     * (is_live[vr]) unless live_fresh: no input or state changed since the last doStep or
     * refresh (every setter, state and mode call clears it) */
    PyObject *dict;
    PyObject **get_key, **set_key;
    size_t n_bounds;
    PyObject **bound_key;
    double *bound_lo, *bound_hi;
    int step_checks;
    PyObject *refresh;
    unsigned char *is_live;
    int live_fresh;
} Inst;

/* Phase check at the start of every FMI call: NULL -> fmi2Error (nothing to log to). */
#define ENTER(c, fn, mask)                                                                      \
    Inst *in = (Inst *)(c);                                                                     \
    if (!in) return fmi2Error;                                                                  \
    if (in->phase == PH_FATAL) return fmi2Fatal;                                                \
    if (!((mask) & M(in->phase)))                                                               \
        return fail(in, "%s: %s is not allowed in phase '%s' (FMI 2.0 Co-Simulation call "     \
                    "order: instantiate, setupExperiment, enterInitializationMode, "            \
                    "exitInitializationMode, doStep..., terminate)", in->model, fn,             \
                    PHASE_NAME[in->phase]);

/* Helpers of fmi2cs.c. logf_ and fail take printf formats; fail logs with status Error and
 * moves the instance to the error phase; py_fail does so with the pending Python exception.
 * Everything that touches Python runs with the GIL held (PyGILState_Ensure/Release). */
void logf_(const Inst *in, fmi2Status status, const char *fmt, ...);
void drain_log(Inst *in);
fmi2Status fail(Inst *in, const char *fmt, ...);
fmi2Status py_fail(Inst *in, const char *where);
fmi2Status call_method(Inst *in, const char *fn, PyObject **result, const char *method,
                       const char *format, ...);
PyObject *new_slave(Inst *in);

/* fmi2values.c: the value-reference table of in->slave (rebuilt after fmi2Reset). GIL.
 * clear_fast_access drops the direct-access tables (GIL); clear_vr_table needs no GIL.
 * inputs_in_range: 1 if every input passes do_step's range check, read from the dict. GIL. */
int build_vr_table(Inst *in);
void clear_vr_table(Inst *in);
void clear_fast_access(Inst *in);
int inputs_in_range(Inst *in);

/* requirements.c: resources/requirements.txt against the running Python. 0: every line met
 * (or no file); 1: *message (malloc'ed) says what is missing and how to install it; -1: a
 * Python exception. GIL held. */
int requirements_problem(const char *resources, char **message);

#endif
