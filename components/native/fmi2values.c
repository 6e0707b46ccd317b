/* fmi2values.c: fmi2Get/Set Real|Integer|Boolean|String over the slave get_x and set_x methods.
 *
 * Every value reference is checked against the slave's own table (slave.vars: vr -> pythonfmu
 * Real/Integer/Boolean/String) before Python is called: an unknown reference or one of another
 * type is an fmi2Error naming it (and the variable's name and type). nvr = 0 is fmi2OK with no
 * Python call; NULL arrays with nvr > 0 are an fmi2Error. Getters are allowed in every phase but
 * fatal (values for diagnosis after an error), setters before terminate and outside the error
 * phase. fmi2GetString's strings stay valid until the next fmi2GetString on the instance.
 *
 * Direct access: a slave with a method native_tables() (fmu_base.FoilSlave) names the plain
 * Real variables whose get_real is float(slave.__dict__[name]) and whose set_real is
 * slave.__dict__[name] = value. A get or set whose every reference is such a variable does
 * exactly that here, through the dict, with no Python call (a missing attribute falls back to
 * get_real, which raises its error); every other call goes to get_x/set_x as before. A live
 * (direct-feedthrough) output is such a variable too, after the slave's refresh_outputs() has
 * recomputed the live outputs from the current inputs: called once per fmi2GetReal that reads
 * one, and only when an input or the state changed since the last doStep or refresh (the
 * slave's advance publishes every output for the inputs held over the step). The tables are
 * rebuilt with the value-reference table (instantiate, fmi2Reset).
 */
#define _GNU_SOURCE
#include "instance.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

enum { T_NONE, T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
static const char *const TYPE_NAME[] = {"none", "Real", "Integer", "Boolean", "String"};
static const char *const TYPE_CLASS[] = {NULL, "Real", "Integer", "Boolean", "String"};

/* ---- the value-reference table ------------------------------------------------------------ */
void clear_vr_table(Inst *in)
{
    for (size_t i = 0; i < in->n_vr; i++) free(in->vr_name[i]);
    free(in->vr_name);
    free(in->vr_type);
    in->vr_name = NULL;
    in->vr_type = NULL;
    in->n_vr = 0;
}

void clear_fast_access(Inst *in)
{
    for (size_t i = 0; in->get_key && i < in->n_vr; i++) Py_XDECREF(in->get_key[i]);
    for (size_t i = 0; in->set_key && i < in->n_vr; i++) Py_XDECREF(in->set_key[i]);
    for (size_t i = 0; i < in->n_bounds; i++) Py_XDECREF(in->bound_key[i]);
    free(in->get_key);
    free(in->set_key);
    free(in->bound_key);
    free(in->bound_lo);
    free(in->bound_hi);
    free(in->is_live);
    Py_CLEAR(in->dict);
    Py_CLEAR(in->refresh);
    in->get_key = in->set_key = in->bound_key = NULL;
    in->bound_lo = in->bound_hi = NULL;
    in->is_live = NULL;
    in->n_bounds = 0;
    in->step_checks = 0;
    in->live_fresh = 0;
}

/* mapping vr -> attribute name (str) into keys[vr] (interned names, new references) for the
 * Real variables of the vr table; 0, or -1 with an exception. */
static int fill_keys(Inst *in, PyObject *mapping, PyObject ***keys)
{
    if (!PyDict_Check(mapping)) {
        PyErr_SetString(PyExc_TypeError, "native_tables(): expected dicts vr -> name");
        return -1;
    }
    *keys = calloc(in->n_vr ? in->n_vr : 1, sizeof(PyObject *));
    if (!*keys) {
        PyErr_NoMemory();
        return -1;
    }
    Py_ssize_t pos = 0;
    PyObject *vr, *name;
    while (PyDict_Next(mapping, &pos, &vr, &name)) {
        size_t r = PyLong_AsSize_t(vr);
        if (r == (size_t)-1 && PyErr_Occurred()) return -1;
        if (!PyUnicode_CheckExact(name)) {
            PyErr_SetString(PyExc_TypeError, "native_tables(): attribute names must be str");
            return -1;
        }
        if (r >= in->n_vr || in->vr_type[r] != T_REAL) continue; /* not a Real: Python path */
        Py_INCREF(name);
        PyUnicode_InternInPlace(&name);
        Py_XDECREF((*keys)[r]);
        (*keys)[r] = name;
    }
    return 0;
}

/* live = (refresh callable, sequence of vrs) or None into in->refresh and in->is_live. */
static int fill_live(Inst *in, PyObject *live)
{
    if (live == Py_None) return 0;
    PyObject *refresh = NULL, *vrs = NULL;
    if (!PyTuple_Check(live) || !PyArg_ParseTuple(live, "OO", &refresh, &vrs) ||
        !PyCallable_Check(refresh)) {
        PyErr_Clear();
        PyErr_SetString(PyExc_TypeError, "native_tables(): live outputs must be None or "
                        "(refresh callable, value references)");
        return -1;
    }
    Py_ssize_t n = PySequence_Size(vrs);
    if (n < 0) return -1;
    in->is_live = calloc(in->n_vr ? in->n_vr : 1, 1);
    int rc = in->is_live ? 0 : -1;
    if (rc < 0) PyErr_NoMemory();
    for (Py_ssize_t i = 0; rc == 0 && i < n; i++) {
        PyObject *item = PySequence_GetItem(vrs, i);
        size_t r = item ? PyLong_AsSize_t(item) : (size_t)-1;
        Py_XDECREF(item);
        if (r == (size_t)-1 && PyErr_Occurred()) rc = -1;
        else if (r < in->n_vr) in->is_live[r] = 1;
    }
    if (rc == 0) in->refresh = Py_NewRef(refresh);
    return rc;
}

/* slave.native_tables() -> (get_real, set_real, input_bounds or None, live or None) into the
 * fast tables. A slave without the method keeps the Python path for everything. 0 or -1
 * (exception). */
static int build_fast_access(Inst *in)
{
    clear_fast_access(in);
    if (!PyObject_HasAttrString(in->slave, "native_tables")) return 0;
    PyObject *tables = PyObject_CallMethod(in->slave, "native_tables", NULL);
    if (!tables) return -1;
    int rc = -1;
    if (!PyTuple_Check(tables) || PyTuple_Size(tables) != 4) {
        PyErr_SetString(PyExc_TypeError, "native_tables() must return a 4-tuple");
        goto done;
    }
    in->dict = PyObject_GetAttrString(in->slave, "__dict__");
    if (!in->dict || !PyDict_Check(in->dict)) {
        if (in->dict) PyErr_SetString(PyExc_TypeError, "the slave's __dict__ is not a dict");
        goto done;
    }
    if (fill_keys(in, PyTuple_GetItem(tables, 0), &in->get_key) < 0 ||
        fill_keys(in, PyTuple_GetItem(tables, 1), &in->set_key) < 0 ||
        fill_live(in, PyTuple_GetItem(tables, 3)) < 0)
        goto done;
    PyObject *bounds = PyTuple_GetItem(tables, 2); /* borrowed */
    if (bounds != Py_None) {
        Py_ssize_t count = PySequence_Size(bounds);
        if (count < 0) goto done;
        size_t n = (size_t)count;
        in->bound_key = calloc(n ? n : 1, sizeof(PyObject *));
        in->bound_lo = calloc(n ? n : 1, sizeof(double));
        in->bound_hi = calloc(n ? n : 1, sizeof(double));
        int ok = in->bound_key && in->bound_lo && in->bound_hi;
        for (size_t i = 0; ok && i < n; i++) {
            PyObject *item = PySequence_GetItem(bounds, (Py_ssize_t)i);
            PyObject *name = NULL, *lo = NULL, *hi = NULL;
            ok = item && PyTuple_Check(item) && PyArg_ParseTuple(item, "UOO", &name, &lo, &hi)
                 && PyFloat_CheckExact(lo) && PyFloat_CheckExact(hi);
            if (ok) {
                Py_INCREF(name);
                PyUnicode_InternInPlace(&name);
                in->bound_key[i] = name;
                in->bound_lo[i] = PyFloat_AsDouble(lo);
                in->bound_hi[i] = PyFloat_AsDouble(hi);
                in->n_bounds = i + 1;
            }
            Py_XDECREF(item);
        }
        if (!ok) {
            if (!PyErr_Occurred())
                PyErr_SetString(PyExc_TypeError, "native_tables(): input bounds must be "
                                "(name, float low, float high) tuples");
            goto done;
        }
        in->step_checks = 1;
    }
    rc = 0;
done:
    Py_DECREF(tables);
    if (rc < 0) clear_fast_access(in);
    return rc;
}

int inputs_in_range(Inst *in)
{
    for (size_t i = 0; i < in->n_bounds; i++) {
        PyObject *v = PyDict_GetItemWithError(in->dict, in->bound_key[i]); /* borrowed */
        if (!v || !PyFloat_CheckExact(v)) {
            PyErr_Clear();
            return 0;
        }
        double d = PyFloat_AsDouble(v); /* an exact float: cannot fail */
        if (!(in->bound_lo[i] <= d && d <= in->bound_hi[i])) return 0;
    }
    return 1;
}

/* vr -> (type, name) from slave.vars (an ordered dict vr -> pythonfmu ScalarVariable). GIL. */
int build_vr_table(Inst *in)
{
    clear_fast_access(in);
    clear_vr_table(in);
    char qualified[512]; /* the pythonfmu bundled in the FMU's own package */
    snprintf(qualified, sizeof qualified, "%spythonfmu.variables",
             in->package ? in->package : "");
    PyObject *variables = PyImport_ImportModule(qualified);
    PyObject *vars = PyObject_GetAttrString(in->slave, "vars");
    PyObject *items = (variables && vars) ? PyMapping_Items(vars) : NULL;
    PyObject *classes[5] = {NULL, NULL, NULL, NULL, NULL};
    int rc = items ? 0 : -1;
    for (int t = T_REAL; rc == 0 && t <= T_STRING; t++) {
        classes[t] = PyObject_GetAttrString(variables, TYPE_CLASS[t]);
        if (!classes[t]) rc = -1;
    }
    Py_ssize_t n = items ? PyList_Size(items) : 0;
    size_t max_vr = 0;
    for (Py_ssize_t i = 0; rc == 0 && i < n; i++) {
        PyObject *key = PyTuple_GetItem(PyList_GetItem(items, i), 0); /* borrowed */
        unsigned long vr = key ? PyLong_AsUnsignedLong(key) : 0;
        if (PyErr_Occurred() || vr > 100000000UL) rc = -1;
        else if (vr + 1 > max_vr) max_vr = vr + 1;
    }
    if (rc == 0) {
        in->vr_type = calloc(max_vr ? max_vr : 1, 1);
        in->vr_name = calloc(max_vr ? max_vr : 1, sizeof(char *));
        in->n_vr = max_vr;
        if (!in->vr_type || !in->vr_name) rc = -1;
    }
    for (Py_ssize_t i = 0; rc == 0 && i < n; i++) {
        PyObject *pair = PyList_GetItem(items, i); /* borrowed, checked above */
        size_t vr = PyLong_AsUnsignedLong(PyTuple_GetItem(pair, 0));
        PyObject *var = PyTuple_GetItem(pair, 1);
        if (!var) { rc = -1; break; }
        for (int t = T_REAL; t <= T_STRING; t++) {
            int is = PyObject_IsInstance(var, classes[t]);
            if (is < 0) { rc = -1; break; }
            if (is) { in->vr_type[vr] = (unsigned char)t; break; }
        }
        PyObject *name = PyObject_GetAttrString(var, "name");
        in->vr_name[vr] = name ? pyhost_str(name) : strdup("?");
        Py_XDECREF(name);
        if (!name) rc = -1;
    }
    for (int t = T_REAL; t <= T_STRING; t++) Py_XDECREF(classes[t]);
    Py_XDECREF(items);
    Py_XDECREF(vars);
    Py_XDECREF(variables);
    if (rc == 0) rc = build_fast_access(in);
    return rc;
}

/* ---- value access ------------------------------------------------------------------------------- */
static fmi2Status check_refs(Inst *in, const char *fn, int type, const fmi2ValueReference vr[],
                             size_t nvr, const void *values)
{
    if (!vr || !values)
        return fail(in, "%s: %s: NULL %s array with nvr = %zu", in->model, fn,
                    vr ? "value" : "value reference", nvr);
    for (size_t i = 0; i < nvr; i++) {
        size_t r = vr[i];
        if (r >= in->n_vr || in->vr_type[r] == T_NONE)
            return fail(in, "%s: %s: unknown value reference %zu (the model's value references "
                        "are 0..%zu)", in->model, fn, r, in->n_vr ? in->n_vr - 1 : 0);
        if (in->vr_type[r] != type)
            return fail(in, "%s: %s: value reference %zu is the %s variable '%s', not a %s",
                        in->model, fn, r, TYPE_NAME[in->vr_type[r]], in->vr_name[r],
                        TYPE_NAME[type]);
    }
    return fmi2OK;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list && i < nvr; i++) {
        PyObject *v = PyLong_FromUnsignedLong(vr[i]);
        if (!v) { Py_CLEAR(list); break; }
        PyList_SetItem(list, (Py_ssize_t)i, v); /* steals v; cannot fail on a new list */
    }
    return list;
}

static PyObject *value_item(int type, const void *values, size_t i)
{
    switch (type) {
    case T_REAL: return PyFloat_FromDouble(((const fmi2Real *)values)[i]);
    case T_INTEGER: return PyLong_FromLong(((const fmi2Integer *)values)[i]);
    case T_BOOLEAN: return PyBool_FromLong(((const fmi2Boolean *)values)[i]);
    default: {
        const char *s = ((const fmi2String *)values)[i];
        if (!s) {
            PyErr_SetString(PyExc_ValueError, "NULL string value");
            return NULL;
        }
        return PyUnicode_FromString(s);
    }
    }
}

/* 1 if every reference has a key in keys (a direct-access table, or NULL). */
static int all_direct(PyObject *const *keys, const fmi2ValueReference vr[], size_t nvr)
{
    if (!keys) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (!keys[vr[i]]) return 0;
    return 1;
}

static fmi2Status set_values(fmi2Component c, const char *fn, const char *method, int type,
                             const fmi2ValueReference vr[], size_t nvr, const void *values)
{
    ENTER(c, fn, SETTABLE);
    if (nvr == 0) return fmi2OK;
    in->live_fresh = 0;
    if (check_refs(in, fn, type, vr, nvr, values) != fmi2OK) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (type == T_REAL && all_direct(in->set_key, vr, nvr)) { /* set_real's dict[name] = v */
        const fmi2Real *v = values;
        for (size_t i = 0; i < nvr; i++) {
            PyObject *f = PyFloat_FromDouble(v[i]);
            int bad = !f || PyDict_SetItem(in->dict, in->set_key[vr[i]], f) < 0;
            Py_XDECREF(f);
            if (bad) {
                status = py_fail(in, fn);
                break;
            }
        }
        PyGILState_Release(gil);
        return status;
    }
    PyObject *refs = vr_list(vr, nvr);
    PyObject *vals = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; refs && vals && i < nvr; i++) {
        PyObject *v = value_item(type, values, i);
        if (!v) { Py_CLEAR(vals); break; }
        PyList_SetItem(vals, (Py_ssize_t)i, v); /* steals v */
    }
    PyObject *res = (refs && vals) ? PyObject_CallMethod(in->slave, method, "(OO)", refs, vals)
                                   : NULL;
    if (!res) status = py_fail(in, fn);
    else drain_log(in);
    Py_XDECREF(res);
    Py_XDECREF(refs);
    Py_XDECREF(vals);
    PyGILState_Release(gil);
    return status;
}

static int store_item(Inst *in, int type, PyObject *item, void *values, size_t i)
{
    switch (type) {
    case T_REAL: {
        double d = PyFloat_AsDouble(item);
        if (d == -1.0 && PyErr_Occurred()) return -1;
        ((fmi2Real *)values)[i] = d;
        return 0;
    }
    case T_INTEGER: {
        long l = PyLong_AsLong(item);
        if (l == -1 && PyErr_Occurred()) return -1;
        if (l < INT32_MIN || l > INT32_MAX) {
            PyErr_Format(PyExc_OverflowError, "Integer value %ld does not fit fmi2Integer", l);
            return -1;
        }
        ((fmi2Integer *)values)[i] = (fmi2Integer)l;
        return 0;
    }
    case T_BOOLEAN: {
        int b = PyObject_IsTrue(item);
        if (b < 0) return -1;
        ((fmi2Boolean *)values)[i] = b ? fmi2True : fmi2False;
        return 0;
    }
    default: {
        PyObject *bytes = PyUnicode_AsUTF8String(item);
        if (!bytes || PyList_Append(in->strings, bytes) < 0) {
            Py_XDECREF(bytes);
            return -1;
        }
        ((fmi2String *)values)[i] = PyBytes_AsString(bytes); /* kept alive by in->strings */
        Py_DECREF(bytes);
        return 0;
    }
    }
}

static fmi2Status get_values(fmi2Component c, const char *fn, const char *method, int type,
                             const fmi2ValueReference vr[], size_t nvr, void *values)
{
    ENTER(c, fn, ANY_BUT_FATAL);
    if (nvr == 0) return fmi2OK;
    if (check_refs(in, fn, type, vr, nvr, values) != fmi2OK) return fmi2Error;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (type == T_REAL && all_direct(in->get_key, vr, nvr)) {
        /* get_real's float(dict[name]), after refresh_outputs() for a stale live output */
        if (in->refresh && !in->live_fresh) {
            size_t j = 0;
            while (j < nvr && !in->is_live[vr[j]]) j++;
            if (j < nvr) {
                PyObject *r = PyObject_CallNoArgs(in->refresh);
                if (!r) {
                    status = py_fail(in, fn);
                    PyGILState_Release(gil);
                    return status;
                }
                Py_DECREF(r);
                in->live_fresh = 1;
                drain_log(in);
            }
        }
        fmi2Real *v = values;
        size_t i = 0;
        for (; i < nvr; i++) {
            PyObject *f = PyDict_GetItemWithError(in->dict, in->get_key[vr[i]]); /* borrowed */
            if (!f) break; /* a missing attribute: get_real raises its error */
            if (PyFloat_CheckExact(f)) {
                v[i] = PyFloat_AsDouble(f); /* an exact float: cannot fail */
            } else {
                PyObject *g = PyNumber_Float(f);
                if (!g) break;
                v[i] = PyFloat_AsDouble(g);
                Py_DECREF(g);
            }
        }
        if (i == nvr) {
            PyGILState_Release(gil);
            return status;
        }
        if (PyErr_Occurred()) { /* float() raised: as get_real would have */
            status = py_fail(in, fn);
            PyGILState_Release(gil);
            return status;
        }
    }
    if (type == T_STRING) PyList_SetSlice(in->strings, 0, PyList_Size(in->strings), NULL);
    PyObject *refs = vr_list(vr, nvr);
    PyObject *res = refs ? PyObject_CallMethod(in->slave, method, "(O)", refs) : NULL;
    /* the getter's values as a list (pythonfmu returns one; any other sequence is copied) */
    PyObject *seq = !res ? NULL : PyList_CheckExact(res) ? Py_NewRef(res) : PySequence_List(res);
    if (seq && (size_t)PyList_Size(seq) != nvr)
        PyErr_Format(PyExc_ValueError, "%s returned %zd values for %zu value references",
                     method, PyList_Size(seq), nvr);
    for (size_t i = 0; seq && !PyErr_Occurred() && i < nvr; i++)
        if (store_item(in, type, PyList_GetItem(seq, (Py_ssize_t)i), values, i) < 0)
            break;
    if (!seq || PyErr_Occurred()) status = py_fail(in, fn);
    else drain_log(in);
    Py_XDECREF(seq);
    Py_XDECREF(res);
    Py_XDECREF(refs);
    PyGILState_Release(gil);
    return status;
}

/* ---- values ------------------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return get_values(c, "fmi2GetReal", "get_real", T_REAL, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return get_values(c, "fmi2GetInteger", "get_integer", T_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return get_values(c, "fmi2GetBoolean", "get_boolean", T_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return get_values(c, "fmi2GetString", "get_string", T_STRING, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return set_values(c, "fmi2SetReal", "set_real", T_REAL, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return set_values(c, "fmi2SetInteger", "set_integer", T_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return set_values(c, "fmi2SetBoolean", "set_boolean", T_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return set_values(c, "fmi2SetString", "set_string", T_STRING, vr, nvr, value);
}
