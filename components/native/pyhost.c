/* pyhost.c: the Python interpreter as the FMI layer uses it (see pyhost.h): pyhost_ensure and
 * the exception and string helpers. Starting an interpreter in a C host and checking the
 * host's version are in pyhost_start.c, the one file outside the limited API.
 * The interpreter is never finalized here; it ends with the process.
 */
#define _GNU_SOURCE
#include "pyhost.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int ready = 0;
static char note[2048] = "";

const char *pyhost_note(void) { return note; }

void pyhost_append_note(const char *text)
{
    size_t used = strlen(note);
    if (used + 1 < sizeof note) snprintf(note + used, sizeof note - used, "%s", text);
}

int pyhost_ensure(char *err, size_t err_size)
{
    int rc = 0;
    pthread_mutex_lock(&lock);
    if (!ready) {
        if (Py_IsInitialized()) {
            rc = pyhost_check_version(err, err_size);
            if (rc == 0) pyhost_append_note("interpreter of the host process used; ");
        } else {
            rc = pyhost_start_interpreter(err, err_size);
        }
        ready = (rc == 0);
    }
    pthread_mutex_unlock(&lock);
    return rc;
}

char *pyhost_str(PyObject *obj)
{
    PyObject *s = obj ? PyObject_Str(obj) : NULL;
    PyObject *bytes = s ? PyUnicode_AsUTF8String(s) : NULL;
    const char *utf8 = bytes ? PyBytes_AsString(bytes) : NULL;
    char *copy = strdup(utf8 ? utf8 : "<unprintable>");
    if (!utf8) PyErr_Clear();
    Py_XDECREF(bytes);
    Py_XDECREF(s);
    return copy;
}

/* The exception class's __qualname__ (else __name__) for messages, malloc'ed. GIL held. */
static char *type_name(PyObject *type)
{
    PyObject *name = PyObject_GetAttrString(type, "__qualname__");
    if (!name) {
        PyErr_Clear();
        name = PyObject_GetAttrString(type, "__name__");
    }
    char *out = name ? pyhost_str(name) : strdup("<exception>");
    if (!name) PyErr_Clear();
    Py_XDECREF(name);
    return out;
}

static char *join_traceback(PyObject *type, PyObject *value, PyObject *tb)
{
    PyObject *module = PyImport_ImportModule("traceback");
    PyObject *lines = module ? PyObject_CallMethod(module, "format_exception", "(OOO)", type,
                                                   value ? value : Py_None, tb ? tb : Py_None)
                             : NULL;
    PyObject *empty = PyUnicode_FromString("");
    PyObject *text = (lines && empty) ? PyUnicode_Join(empty, lines) : NULL;
    char *out = text ? pyhost_str(text) : NULL;
    if (!text) PyErr_Clear();
    Py_XDECREF(text);
    Py_XDECREF(empty);
    Py_XDECREF(lines);
    Py_XDECREF(module);
    return out;
}

char *pyhost_exception_text(char **traceback_text)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    PyErr_Fetch(&type, &value, &tb);
    if (traceback_text) *traceback_text = NULL;
    if (!type) return strdup("unknown error (no Python exception set)");
    PyErr_NormalizeException(&type, &value, &tb);
    char *name = type_name(type);
    char *msg = pyhost_str(value);
    size_t size = (name ? strlen(name) : 0) + (msg ? strlen(msg) : 0) + 3;
    char *line = malloc(size);
    if (line) snprintf(line, size, "%s: %s", name ? name : "", msg ? msg : "");
    free(name);
    free(msg);
    if (traceback_text) *traceback_text = join_traceback(type, value, tb);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    PyErr_Clear();
    return line;
}
