/* pyhost.c: the interpreter as the FMI layer sees it (see pyhost.h).
 *
 * The layer never starts Python: the FMU's loader (components/native/loader) has found or
 * started CPython and made libpython's symbols global before it dlopens this library, and binds
 * it to the FMU (foilcosim_layer_bind: the loader's path, which names the model and locates
 * resources/, and how Python was found, for the log).
 */
#define _GNU_SOURCE
#include "pyhost.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static char note[2048] = "";
static char binary_path[4096] = "";

const char *pyhost_note(void) { return note; }

const char *pyhost_binary_path(void) { return binary_path[0] ? binary_path : NULL; }

__attribute__((visibility("default"))) void foilcosim_layer_bind(const char *path,
                                                                  const char *python_note)
{
    snprintf(binary_path, sizeof binary_path, "%s", path ? path : "");
    snprintf(note, sizeof note, "%s", python_note ? python_note : "");
}

int pyhost_ensure(char *err, size_t err_size)
{
    if (Py_IsInitialized()) return 0;
    snprintf(err, err_size, "no Python interpreter in the process (the FMU's loader starts one "
             "before it loads this layer: was the layer loaded by another program?)");
    return -1;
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
