/* fmi2state.c: FMU state (get/set/free/serialize), status queries and the unsupported calls.
 *
 * An fmi2FMUstate is a StateBox: the slave's Python state object (_get_fmu_state) and the
 * layer's own phase, Discard flag and last successful time, so fmi2SetFMUstate also restores
 * the FMI phase (and leaves the error phase). Serialized bytes: the 8-byte tag FOILST01, the
 * phase and Discard flag (int32 each), the time (double), then _fmu_state_to_bytes of the
 * Python state. Bytes without the tag are refused with fmi2Error before Python sees them.
 */
#define _GNU_SOURCE
#include "instance.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define STATE_MAGIC "FOILST01"
typedef struct {
    char magic[8];
    PyObject *state;
    int32_t phase, terminated;
    double time;
} StateBox;
#define HEADER_SIZE (8 + 4 + 4 + 8)

static StateBox *as_box(fmi2FMUstate s)
{
    StateBox *box = (StateBox *)s;
    return (box && !memcmp(box->magic, STATE_MAGIC, 8)) ? box : NULL;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(c, "fmi2GetFMUstate", ANY_BUT_FATAL);
    if (!FMUstate) return fail(in, "%s: fmi2GetFMUstate: NULL FMUstate pointer", in->model);
    StateBox *box = *FMUstate ? as_box(*FMUstate) : calloc(1, sizeof(StateBox));
    if (!box) return fail(in, "%s: fmi2GetFMUstate: *FMUstate is not a state of this FMU "
                          "(pass NULL for a new one)", in->model);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *state = NULL;
    fmi2Status s = call_method(in, "fmi2GetFMUstate", &state, "_get_fmu_state", "()");
    if (s == fmi2OK) {
        Py_XDECREF(box->state);
        box->state = state;
        memcpy(box->magic, STATE_MAGIC, 8);
        box->phase = in->phase;
        box->terminated = in->terminated;
        box->time = in->time;
        *FMUstate = box;
    } else if (!*FMUstate) {
        free(box);
    }
    PyGILState_Release(gil);
    return s;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER(c, "fmi2SetFMUstate", ANY_BUT_FATAL);
    in->live_fresh = 0;
    StateBox *box = as_box(FMUstate);
    if (!box || !box->state)
        return fail(in, "%s: fmi2SetFMUstate: not a state of this FMU", in->model);
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status s = call_method(in, "fmi2SetFMUstate", NULL, "_set_fmu_state", "(O)", box->state);
    PyGILState_Release(gil);
    if (s == fmi2OK) {
        in->phase = (box->phase >= PH_INSTANTIATED && box->phase < PH_FATAL) ? (Phase)box->phase
                                                                              : PH_ERROR;
        in->terminated = box->terminated;
        in->time = box->time;
    }
    return s;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Inst *in = (Inst *)c;
    if (!in) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    StateBox *box = as_box(*FMUstate);
    if (!box) return fail(in, "%s: fmi2FreeFMUstate: not a state of this FMU", in->model);
    PyGILState_STATE gil = PyGILState_Ensure();
    Py_CLEAR(box->state);
    PyGILState_Release(gil);
    memset(box->magic, 0, 8);
    free(box);
    *FMUstate = NULL;
    return fmi2OK;
}

/* New reference to _fmu_state_to_bytes(box.state) (a bytes object), or NULL after fail. GIL. */
static PyObject *state_bytes(Inst *in, const char *fn, StateBox *box)
{
    PyObject *bytes = NULL;
    if (call_method(in, fn, &bytes, "_fmu_state_to_bytes", "(O)", box->state) != fmi2OK)
        return NULL;
    if (!PyBytes_Check(bytes)) {
        Py_DECREF(bytes);
        fail(in, "%s: %s: _fmu_state_to_bytes did not return bytes", in->model, fn);
        return NULL;
    }
    return bytes;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ENTER(c, "fmi2SerializedFMUstateSize", ANY_BUT_FATAL);
    StateBox *box = as_box(FMUstate);
    if (!box || !box->state || !size)
        return fail(in, "%s: fmi2SerializedFMUstateSize: not a state of this FMU or NULL size",
                    in->model);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(in, "fmi2SerializedFMUstateSize", box);
    if (bytes) *size = HEADER_SIZE + (size_t)PyBytes_Size(bytes);
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return bytes ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    ENTER(c, "fmi2SerializeFMUstate", ANY_BUT_FATAL);
    StateBox *box = as_box(FMUstate);
    if (!box || !box->state || !serializedState)
        return fail(in, "%s: fmi2SerializeFMUstate: not a state of this FMU or NULL buffer",
                    in->model);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = state_bytes(in, "fmi2SerializeFMUstate", box);
    fmi2Status s = bytes ? fmi2OK : fmi2Error;
    size_t need = bytes ? HEADER_SIZE + (size_t)PyBytes_Size(bytes) : 0;
    if (bytes && size < need) {
        s = fail(in, "%s: fmi2SerializeFMUstate: buffer of %zu bytes, the state needs %zu "
                 "(fmi2SerializedFMUstateSize)", in->model, size, need);
    } else if (bytes) {
        memcpy(serializedState, STATE_MAGIC, 8);
        memcpy(serializedState + 8, &box->phase, 4);
        memcpy(serializedState + 12, &box->terminated, 4);
        memcpy(serializedState + 16, &box->time, 8);
        memcpy(serializedState + HEADER_SIZE, PyBytes_AsString(bytes), need - HEADER_SIZE);
    }
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    return s;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    ENTER(c, "fmi2DeSerializeFMUstate", ANY_BUT_FATAL);
    if (!serializedState || !FMUstate)
        return fail(in, "%s: fmi2DeSerializeFMUstate: NULL argument", in->model);
    if (size < HEADER_SIZE || memcmp(serializedState, STATE_MAGIC, 8) != 0)
        return fail(in, "%s: fmi2DeSerializeFMUstate: %zu bytes that are not a serialized state "
                    "of this FMU (no " STATE_MAGIC " header)", in->model, size);
    StateBox *box = calloc(1, sizeof *box);
    if (!box) return fail(in, "%s: fmi2DeSerializeFMUstate: out of memory", in->model);
    memcpy(box->magic, STATE_MAGIC, 8);
    memcpy(&box->phase, serializedState + 8, 4);
    memcpy(&box->terminated, serializedState + 12, 4);
    memcpy(&box->time, serializedState + 16, 8);
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *bytes = PyBytes_FromStringAndSize(serializedState + HEADER_SIZE,
                                                (Py_ssize_t)(size - HEADER_SIZE));
    fmi2Status s = bytes ? call_method(in, "fmi2DeSerializeFMUstate", &box->state,
                                       "_fmu_state_from_bytes", "(O)", bytes)
                         : py_fail(in, "fmi2DeSerializeFMUstate");
    Py_XDECREF(bytes);
    PyGILState_Release(gil);
    if (s != fmi2OK) {
        free(box);
        return s;
    }
    *FMUstate = box;
    return fmi2OK;
}

/* ---- status queries ----------------------------------------------------------------------- */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ENTER(c, "fmi2GetStatus", ANY_BUT_FATAL);
    (void)s;
    (void)value;
    return fmi2Discard; /* fmi2DoStepStatus: no asynchronous steps (nothing pending) */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ENTER(c, "fmi2GetRealStatus", ANY_BUT_FATAL);
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = in->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    ENTER(c, "fmi2GetIntegerStatus", ANY_BUT_FATAL);
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ENTER(c, "fmi2GetBooleanStatus", ANY_BUT_FATAL);
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = in->terminated ? fmi2True : fmi2False; /* True after a discarded step */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    ENTER(c, "fmi2GetStringStatus", ANY_BUT_FATAL);
    (void)s;
    (void)value;
    return fmi2Discard;
}

/* ---- not supported (the model description says so) ------------------------------------------ */
static fmi2Status unsupported(fmi2Component c, const char *fn, const char *why)
{
    Inst *in = (Inst *)c;
    if (!in) return fmi2Error;
    if (in->phase == PH_FATAL) return fmi2Fatal;
    return fail(in, "%s: %s is not supported (%s)", in->model, fn, why);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return unsupported(c, "fmi2CancelStep", "doStep never returns fmi2Pending");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative",
                       "providesDirectionalDerivative=false");
}

/* Identification for tests and `strings`: which layer, on which ABI. */
__attribute__((visibility("default"))) const char *foilcosim_native_layer(void)
{
    return "foilcosim FMI 2.0 Co-Simulation layer for pythonfmu slaves (components/native), "
           "on the stable ABI of CPython 3.10+";
}
