/* fmi2cs.c: FMI 2.0 Co-Simulation functions over a pythonfmu Fmi2Slave (Python) instance.
 *
 * Replaces pythonfmu 0.7.0's binary in our FMUs (binaries/linux64/<modelIdentifier>.so) and
 * keeps its Python slave API: resources/slavemodule.txt names the module, the class is the one
 * named like this library (the model identifier), constructed with instance_name, resources and
 * visible; the FMI calls map to setup_experiment, enter_/exit_initialization_mode, do_step,
 * terminate, get_/set_real|integer|boolean|string, _get_fmu_state/_set_fmu_state,
 * _fmu_state_to_bytes/_fmu_state_from_bytes; fmi2Reset constructs a new instance; messages
 * queued by Fmi2Slave.log (log_queue) go to the FMI logger after every call. A slave with
 * native_tables() (fmu_base.FoilSlave) has its plain Real values read and written through its
 * __dict__ without a Python call (fmi2values.c), and do_step(t, h, True) when this layer has
 * checked every input against its range (the same check do_step makes otherwise).
 *
 * Statuses (docs/model.md section 11):
 *   - a Python exception -> fmi2Error, its text logged (status Error, category logStatusError);
 *   - do_step returning False -> fmi2Discard (fmi2GetBooleanStatus(fmi2Terminated) then True,
 *     fmi2GetRealStatus(fmi2LastSuccessfulTime) the end of the last successful step);
 *   - exit_initialization_mode: if the slave has a method initialization_error() returning a
 *     message (a bad parameter, already logged by the slave) -> fmi2Error;
 *   - an unknown value reference or one of another type -> fmi2Error naming it, before Python;
 *   - a call out of the FMI 2.0 Co-Simulation order -> fmi2Error naming the call and the phase;
 *   - nvr = 0 -> fmi2OK with no Python call; NULL arrays with nvr > 0 -> fmi2Error;
 *   - after an fmi2Error the instance accepts only getters, state and status queries, fmi2Reset,
 *     fmi2SetFMUstate (back to the saved phase), fmi2Terminate and fmi2FreeInstance;
 *   - fmi2Fatal only when the slave object is lost (fmi2Reset failed to construct a new one).
 * Messages with status Warning or worse are always passed to the logger (so a host that only
 * prints what it receives shows them); OK messages only with logging on and the category on.
 * fmi2Instantiate checks resources/requirements.txt in the running Python before it imports the
 * slave module (requirements.c): a missing or too old package is an fmi2Error message naming
 * it, the Python looked in and the pip command, and fmi2Instantiate returns NULL.
 * This file: logging, failures, instantiation and the call sequence; fmi2values.c the value
 * access, fmi2state.c FMU state and status queries, pyhost.c and pyhost_start.c the
 * interpreter, requirements.c the requirements check.
 */
#define _GNU_SOURCE
#include "instance.h"
#include "fileuri.h"

#ifndef _WIN32
#include <dlfcn.h>
#endif
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const PHASE_NAME[] = {
    "instantiated", "initialization mode", "step mode", "terminated",
    "error (after an fmi2Error only fmi2Reset or fmi2SetFMUstate continue)", "fatal"};

/* ---- logging -------------------------------------------------------------------------------- */
static const char *status_category(fmi2Status s)
{
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int wanted(const Inst *in, fmi2Status status, const char *category)
{
    if (!in->logger) return 0;
    if (status != fmi2OK && status != fmi2Pending) return 1;
    if (!in->logging_on) return 0;
    if (in->n_categories == 0) return 1;
    for (size_t i = 0; i < in->n_categories; i++)
        if (!strcmp(in->categories[i], "logAll") ||
            (category && !strcmp(in->categories[i], category)))
            return 1;
    return 0;
}

static void send(const Inst *in, fmi2Status status, const char *category, const char *text)
{
    /* the logger takes a printf format: pass the text with every '%' doubled */
    size_t n = 0;
    for (const char *p = text; *p; p++) n += (*p == '%') ? 2 : 1;
    char *fmt = malloc(n + 1), *q = fmt;
    if (!fmt) return;
    for (const char *p = text; *p; p++) {
        *q++ = *p;
        if (*p == '%') *q++ = '%';
    }
    *q = '\0';
    in->logger(in->env, in->name, status, category, fmt);
    free(fmt);
}

void logf_(const Inst *in, fmi2Status status, const char *fmt, ...)
{
    const char *category = status_category(status);
    if (!wanted(in, status, category)) return;
    va_list ap;
    va_start(ap, fmt);
    char *text = NULL;
    if (vasprintf(&text, fmt, ap) >= 0) send(in, status, category, text);
    va_end(ap);
    free(text);
}

/* Pass the slave's queued messages (Fmi2Slave.log) to the logger and empty the queue. GIL. */
void drain_log(Inst *in)
{
    if (!in->slave) return;
    static PyObject *name_log_queue = NULL;
    if (!name_log_queue) name_log_queue = PyUnicode_InternFromString("log_queue");
    if (in->dict && name_log_queue) { /* the usual case, an empty list in the slave's dict */
        PyObject *q = PyDict_GetItemWithError(in->dict, name_log_queue); /* borrowed */
        if (q && PyList_CheckExact(q) && PyList_Size(q) == 0) return;
        PyErr_Clear();
    }
    PyObject *queue = name_log_queue ? PyObject_GetAttr(in->slave, name_log_queue) : NULL;
    if (!queue || !PyList_Check(queue)) {
        PyErr_Clear();
        Py_XDECREF(queue);
        return;
    }
    Py_ssize_t n = PyList_Size(queue);
    if (n <= 0) { /* the usual case: nothing queued */
        PyErr_Clear();
        Py_DECREF(queue);
        return;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyList_GetItem(queue, i); /* borrowed */
        if (!item) {
            PyErr_Clear();
            break;
        }
        PyObject *st = PyObject_GetAttrString(item, "status");
        PyObject *cat = PyObject_GetAttrString(item, "category");
        PyObject *msg = PyObject_GetAttrString(item, "msg");
        long status = st ? PyLong_AsLong(st) : 0;
        if (PyErr_Occurred()) { PyErr_Clear(); status = fmi2OK; }
        if (status < fmi2OK || status > fmi2Pending) status = fmi2Error;
        char *category = (cat && cat != Py_None) ? pyhost_str(cat) : NULL;
        char *text = msg ? pyhost_str(msg) : strdup("<log message without text>");
        PyErr_Clear();
        const char *c = category ? category : status_category((fmi2Status)status);
        if (text && wanted(in, (fmi2Status)status, c)) send(in, (fmi2Status)status, c, text);
        free(category);
        free(text);
        Py_XDECREF(st);
        Py_XDECREF(cat);
        Py_XDECREF(msg);
    }
    PyList_SetSlice(queue, 0, n, NULL);
    PyErr_Clear();
    Py_DECREF(queue);
}

/* ---- failures -------------------------------------------------------------------------------- */
fmi2Status fail(Inst *in, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *text = NULL;
    if (vasprintf(&text, fmt, ap) < 0) text = NULL;
    va_end(ap);
    if (text && wanted(in, fmi2Error, "logStatusError")) send(in, fmi2Error, "logStatusError", text);
    free(text);
    if (in->phase != PH_FATAL) in->phase = PH_ERROR;
    return fmi2Error;
}

/* The pending Python exception -> fmi2Error with its text (traceback at debug level). GIL. */
fmi2Status py_fail(Inst *in, const char *where)
{
    char *tb = NULL;
    char *text = pyhost_exception_text(&tb);
    drain_log(in);
    fmi2Status s = fail(in, "%s [%s]: %s", in->model, where, text ? text : "error");
    if (tb) logf_(in, fmi2OK, "%s [%s]: Python traceback:\n%s", in->model, where, tb);
    free(text);
    free(tb);
    return s;
}

/* ---- the slave object -------------------------------------------------------------------------- */
PyObject *new_slave(Inst *in)
{
    PyObject *args = PyTuple_New(0);
    PyObject *kwargs = Py_BuildValue("{s:s,s:s,s:O}", "instance_name", in->name, "resources",
                                     in->resources, "visible", in->visible ? Py_True : Py_False);
    PyObject *slave = (args && kwargs) ? PyObject_Call(in->cls, args, kwargs) : NULL;
    Py_XDECREF(args);
    Py_XDECREF(kwargs);
    return slave;
}

/* Call a slave method (format: Py_BuildValue arguments); fmi2OK with *result (new reference,
 * if result is not NULL), or fmi2Error from its exception. The caller holds the GIL. */
fmi2Status call_method(Inst *in, const char *fn, PyObject **result, const char *method,
                              const char *format, ...)
{
    PyObject *callable = PyObject_GetAttrString(in->slave, method);
    PyObject *args = NULL;
    if (callable) {
        va_list ap;
        va_start(ap, format);
        args = Py_VaBuildValue(format, ap);
        va_end(ap);
    }
    PyObject *res = args ? PyObject_CallObject(callable, args) : NULL;
    Py_XDECREF(args);
    Py_XDECREF(callable);
    if (result) *result = NULL;
    if (!res) return py_fail(in, fn);
    drain_log(in);
    if (result) *result = res;
    else Py_DECREF(res);
    return fmi2OK;
}

/* ---- instantiation -------------------------------------------------------------------------- */
/* The FMU's binary (binaries/linux64/<modelIdentifier>.so inside the unpacked FMU): the loader
 * that bound this layer, else this library itself. */
static char *own_path(void)
{
    if (pyhost_binary_path()) return strdup(pyhost_binary_path());
#ifdef _WIN32
    return NULL; /* on Windows only the loader loads the layer */
#else
    Dl_info info;
    if (!dladdr((void *)&fmi2Instantiate, &info) || !info.dli_fname) return NULL;
    return realpath(info.dli_fname, NULL);
#endif
}

/* The last '/' (on Windows also '\\') in path, or NULL. */
static char *last_sep(const char *path)
{
    char *last = NULL;
    for (const char *p = path; p && *p; p++)
#ifdef _WIN32
        if (*p == '/' || *p == '\\') last = (char *)p;
#else
        if (*p == '/') last = (char *)p;
#endif
    return last;
}

/* The first n bytes of s as a new string (strndup, which Windows' C library lacks). */
static char *copy_n(const char *s, size_t n)
{
    char *out = malloc(n + 1);
    if (out) snprintf(out, n + 1, "%.*s", (int)n, s);
    return out;
}

static char *model_identifier(const char *lib)
{
    const char *base = last_sep(lib);
    base = base ? base + 1 : (lib ? lib : "");
    size_t n = strlen(base);
    if (n > 3 && !strcmp(base + n - 3, ".so")) n -= 3;
    if (n > 4 && !strcmp(base + n - 4, ".dll")) n -= 4;
    return copy_n(base, n);
}

/* fmuResourceLocation as a path (fileuri.h); when absent or not a file URI: <FMU>/resources
 * next to binaries/<platform>/ of the FMU's binary. */
static char *resources_path(const char *uri, const char *lib)
{
    char *path = foil_file_uri_path(uri);
    if (path) return path;
    if (!lib) return NULL;
    char *dir = strdup(lib);
    for (int up = 0; dir && up < 3; up++) { /* .so -> linux64 -> binaries -> FMU root */
        char *slash = last_sep(dir);
        if (!slash) break;
        *slash = '\0';
    }
    char *out = NULL;
    if (dir && asprintf(&out, "%s/resources", dir) < 0) out = NULL;
    free(dir);
    return out;
}

static char *first_line(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    char buf[512];
    char *line = fgets(buf, sizeof buf, f) ? buf : NULL;
    fclose(f);
    if (!line) return NULL;
    line[strcspn(line, "\r\n \t")] = '\0';
    return line[0] ? strdup(line) : NULL;
}

static void free_inst(Inst *in)
{
    if (!in) return;
    clear_vr_table(in);
    for (size_t i = 0; i < in->n_categories; i++) free(in->categories[i]);
    free(in->categories);
    free(in->name);
    free(in->resources);
    free(in->model);
    free(in->package);
    free(in);
}

/* GIL held: sys.path[0:0] = [resources] unless present; import the module; class; instance. */
static int load_slave(Inst *in, const char *module_name)
{
    PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
    PyObject *res_dir = PyUnicode_DecodeFSDefault(in->resources);
    int present = (sys_path && res_dir) ? PySequence_Contains(sys_path, res_dir) : -1;
    if (present == 0 && PyList_Insert(sys_path, 0, res_dir) < 0) present = -1;
    Py_XDECREF(res_dir);
    if (present < 0) return -1;
    PyObject *module = PyImport_ImportModule(module_name);
    if (!module) return -1;
    in->cls = PyObject_GetAttrString(module, in->model);
    Py_DECREF(module);
    if (!in->cls) {
        PyErr_Clear();
        PyErr_Format(PyExc_LookupError, "module %s (resources/slavemodule.txt) defines no class "
                     "%s (the model identifier, the name of this library)", module_name, in->model);
        return -1;
    }
    in->slave = new_slave(in);
    if (!in->slave) return -1;
    in->do_step = PyObject_GetAttrString(in->slave, "do_step");
    if (!in->do_step) return -1;
    in->strings = PyList_New(0);
    if (!in->strings || build_vr_table(in) < 0) return -1;
    return 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    (void)fmuGUID; /* pythonfmu writes a fresh uuid per build; nothing to compare with here */
    Inst *in = calloc(1, sizeof *in);
    if (!in) return NULL;
    in->name = strdup(instanceName ? instanceName : "instance");
    in->logger = functions ? functions->logger : NULL;
    in->env = functions ? functions->componentEnvironment : NULL;
    in->logging_on = loggingOn != fmi2False;
    in->visible = visible != fmi2False;
    char *lib = own_path();
    in->model = model_identifier(lib);
    in->resources = resources_path(fmuResourceLocation, lib);
    free(lib);
    if (!in->name || !in->model || !in->resources) {
        free_inst(in);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        logf_(in, fmi2Error, "%s: fmi2Instantiate: this FMU supports Co-Simulation only",
              in->model);
        free_inst(in);
        return NULL;
    }
    char *slavemodule = NULL, *module_name = NULL;
    if (asprintf(&slavemodule, "%s/slavemodule.txt", in->resources) >= 0)
        module_name = first_line(slavemodule);
    free(slavemodule);
    if (!module_name) {
        logf_(in, fmi2Error, "%s: fmi2Instantiate: cannot read %s/slavemodule.txt (resource "
              "location %s)", in->model, in->resources, fmuResourceLocation ? fmuResourceLocation
              : "NULL");
        free_inst(in);
        return NULL;
    }
    const char *dot = strrchr(module_name, '.'); /* the bundle's package (foilcosim.fmubundle) */
    in->package = copy_n(module_name, dot ? (size_t)(dot - module_name + 1) : 0);
    char err[1024] = "";
    if (pyhost_ensure(err, sizeof err) != 0) {
        logf_(in, fmi2Error, "%s: fmi2Instantiate: %s", in->model, err);
        free(module_name);
        free_inst(in);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    char *unmet = NULL;
    int rc = requirements_problem(in->resources, &unmet); /* before the slave's imports */
    if (rc > 0) {
        logf_(in, fmi2Error, "%s: fmi2Instantiate: %s", in->model, unmet);
        free(unmet);
        PyGILState_Release(gil);
        free(module_name);
        free_inst(in);
        return NULL;
    }
    if (rc == 0) rc = load_slave(in, module_name);
    if (rc < 0) {
        char *tb = NULL;
        char *text = pyhost_exception_text(&tb);
        logf_(in, fmi2Error, "%s: fmi2Instantiate: %s\n%s(Python: %s; how the FMU finds "
              "Python and its packages: documentation/externalDependencies.txt)", in->model,
              text ? text : "error", tb ? tb : "", pyhost_note());
        free(text);
        free(tb);
        clear_fast_access(in);
        Py_CLEAR(in->do_step);
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
        Py_CLEAR(in->strings);
    } else {
        drain_log(in);
        logf_(in, fmi2OK, "%s: instantiated %s.%s from %s (%s)", in->model, module_name,
              in->model, in->resources, pyhost_note());
    }
    PyGILState_Release(gil);
    free(module_name);
    if (rc < 0) {
        free_inst(in);
        return NULL;
    }
    in->phase = PH_INSTANTIATED;
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Inst *in = (Inst *)c;
    if (!in) return;
    PyGILState_STATE gil = PyGILState_Ensure();
    clear_fast_access(in);
    Py_CLEAR(in->do_step);
    Py_CLEAR(in->slave);
    Py_CLEAR(in->cls);
    Py_CLEAR(in->strings);
    PyGILState_Release(gil);
    free_inst(in);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ENTER(c, "fmi2SetDebugLogging", ANY_BUT_FATAL);
    if (nCategories > 0 && !categories)
        return fail(in, "%s: fmi2SetDebugLogging: NULL categories with nCategories = %zu",
                    in->model, nCategories);
    for (size_t i = 0; i < in->n_categories; i++) free(in->categories[i]);
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
    in->logging_on = loggingOn != fmi2False;
    if (nCategories == 0) return fmi2OK;
    in->categories = calloc(nCategories, sizeof(char *));
    if (!in->categories) return fail(in, "%s: fmi2SetDebugLogging: out of memory", in->model);
    for (size_t i = 0; i < nCategories; i++)
        if (categories[i]) in->categories[in->n_categories++] = strdup(categories[i]);
    return fmi2OK;
}

/* ---- the co-simulation sequence -------------------------------------------------------------- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c, "fmi2SetupExperiment", M(PH_INSTANTIATED));
    in->live_fresh = 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None);
    PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None);
    /* Fmi2Slave.setup_experiment(start_time, stop_time, tolerance); slaves written for
     * pythonfmu's binary may take start_time only (it passes just that): retried so. */
    fmi2Status s = fmi2Error;
    PyObject *method = PyObject_GetAttrString(in->slave, "setup_experiment");
    PyObject *res = method ? PyObject_CallFunction(method, "(dOO)", startTime, stop, tol) : NULL;
    if (!res && method && PyErr_ExceptionMatches(PyExc_TypeError)) {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        res = PyObject_CallFunction(method, "(d)", startTime);
        if (!res) { /* report the first error */
            PyErr_Clear();
            PyErr_Restore(type, value, tb);
        } else {
            Py_XDECREF(type);
            Py_XDECREF(value);
            Py_XDECREF(tb);
        }
    }
    if (res) {
        drain_log(in);
        s = fmi2OK;
    } else {
        s = py_fail(in, "fmi2SetupExperiment");
    }
    Py_XDECREF(res);
    Py_XDECREF(method);
    Py_XDECREF(stop);
    Py_XDECREF(tol);
    PyGILState_Release(gil);
    if (s == fmi2OK) in->time = startTime;
    return s;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c, "fmi2EnterInitializationMode", M(PH_INSTANTIATED));
    in->live_fresh = 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status s = call_method(in, "fmi2EnterInitializationMode", NULL,
                               "enter_initialization_mode", "()");
    PyGILState_Release(gil);
    if (s == fmi2OK) in->phase = PH_INIT;
    return s;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(c, "fmi2ExitInitializationMode", M(PH_INIT));
    in->live_fresh = 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status s = call_method(in, "fmi2ExitInitializationMode", NULL,
                               "exit_initialization_mode", "()");
    /* A slave that reports a failed initialization without raising (so that pythonfmu's own
     * binary, which turns exceptions into fmi2Fatal, still works) says so here. */
    if (s == fmi2OK && PyObject_HasAttrString(in->slave, "initialization_error")) {
        PyObject *why = NULL;
        s = call_method(in, "fmi2ExitInitializationMode", &why, "initialization_error", "()");
        if (s == fmi2OK && why && why != Py_None) {
            s = fmi2Error; /* the slave logged the message itself */
            in->phase = PH_ERROR;
        }
        Py_XDECREF(why);
    }
    PyGILState_Release(gil);
    if (s == fmi2OK) in->phase = PH_STEP;
    return s;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    ENTER(c, "fmi2DoStep", M(PH_STEP));
    in->live_fresh = 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    /* do_step(t, h), or do_step(t, h, True) when this layer has checked the inputs' ranges
     * (FoilSlave.native_tables); the slave's bound do_step, looked up once per slave */
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *h = PyFloat_FromDouble(communicationStepSize);
    PyObject *checked = (in->step_checks && inputs_in_range(in)) ? Py_True : NULL;
    PyObject *ok = (t && h) ? PyObject_CallFunctionObjArgs(in->do_step, t, h, checked, NULL)
                            : NULL;
    Py_XDECREF(t);
    Py_XDECREF(h);
    fmi2Status s = ok ? fmi2OK : py_fail(in, "fmi2DoStep");
    if (ok) drain_log(in);
    if (s == fmi2OK) {
        int truth = PyObject_IsTrue(ok);
        if (truth < 0) s = py_fail(in, "fmi2DoStep");
        else if (truth) {
            in->time = currentCommunicationPoint + communicationStepSize;
            in->live_fresh = 1; /* advance published every output for the held inputs */
        }
        else {
            s = fmi2Discard; /* the slave logged why */
            in->terminated = 1;
        }
    }
    Py_XDECREF(ok);
    PyGILState_Release(gil);
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(c, "fmi2Terminate", M(PH_STEP) | M(PH_ERROR));
    PyGILState_STATE gil = PyGILState_Ensure();
    fmi2Status s = call_method(in, "fmi2Terminate", NULL, "terminate", "()");
    PyGILState_Release(gil);
    if (s == fmi2OK) in->phase = PH_TERMINATED;
    return s;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(c, "fmi2Reset", ANY_BUT_FATAL);
    in->live_fresh = 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    PyObject *fresh = new_slave(in);
    fmi2Status s = fmi2OK;
    if (!fresh) {
        s = py_fail(in, "fmi2Reset"); /* the old instance stays, in the error phase */
    } else {
        PyObject *old = in->slave;
        in->slave = fresh;
        Py_DECREF(old);
        Py_CLEAR(in->do_step);
        in->do_step = PyObject_GetAttrString(in->slave, "do_step");
        if (!in->do_step || build_vr_table(in) < 0) {
            s = py_fail(in, "fmi2Reset");
            in->phase = PH_FATAL;
            s = fmi2Fatal;
        } else {
            drain_log(in);
            in->phase = PH_INSTANTIATED;
            in->terminated = 0;
            in->time = 0.0;
        }
    }
    PyGILState_Release(gil);
    return s;
}
