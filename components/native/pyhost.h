/* pyhost: the embedded (or host's) Python interpreter, as the FMI layer in fmi2cs.c needs it.
 *
 * - pyhost_ensure(): initializes the interpreter once when the process has none (a C host), or
 *   uses the existing one (a Python host: fmpy, libcosimpy, ecospy). It never finalizes it: the
 *   interpreter lives until the process exits (pythonfmu 0.7.0 finalizes it from a library
 *   destructor, after the C runtime's exit handlers: a read of freed memory at every exit;
 *   docs/model.md section 11).
 * - every Python call of the FMI layer runs between PyGILState_Ensure and PyGILState_Release.
 * - pyhost_exception_text(): the pending Python exception as one line "Type: message" (cleared).
 * Every file but pyhost_start.c is compiled with -DPy_LIMITED_API=0x030A0000 (the stable ABI of
 * CPython 3.10): only calls of the 3.10 limited API.
 */
#ifndef FOIL_PYHOST_H
#define FOIL_PYHOST_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>

/* 0 on success; otherwise -1 with a reason in err. Safe to call from any thread, any time. */
int pyhost_ensure(char *err, size_t err_size);

/* What pyhost_ensure found or did (interpreter owner, sys.path additions), for the debug log. */
const char *pyhost_note(void);

/* The pending exception as "Type: message" in a new malloc'ed string (caller frees), the
 * exception cleared; if traceback_text is not NULL, the formatted traceback there (malloc'ed,
 * or NULL). GIL held. */
char *pyhost_exception_text(char **traceback_text);

/* A malloc'ed copy of str(obj) in UTF-8 (never NULL unless out of memory). GIL held. */
char *pyhost_str(PyObject *obj);

/* pyhost_start.c, the one file compiled without Py_LIMITED_API (called by pyhost_ensure under
 * its lock): start the interpreter in a process that has none (GIL released on return), or
 * check that the host's interpreter is the minor version this library was built for; 0, or -1
 * with a reason in err. pyhost_append_note adds to pyhost_note's text. */
int pyhost_start_interpreter(char *err, size_t err_size);
int pyhost_check_version(char *err, size_t err_size);
void pyhost_append_note(const char *text);

#endif
