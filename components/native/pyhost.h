/* pyhost: the embedded (or host's) Python interpreter, as the FMI layer in fmi2cs.c needs it.
 *
 * - the interpreter is found or started by the FMU's loader (components/native/loader) before
 *   this layer is loaded; pyhost_ensure() only checks it is there. Nothing finalizes it: it
 *   lives until the process exits (pythonfmu 0.7.0 finalizes it from a library destructor,
 *   after the C runtime's exit handlers: a read of freed memory at every exit; docs/model.md
 *   section 11).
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

/* 0 when an interpreter is initialized; otherwise -1 with a reason in err. Any thread. */
int pyhost_ensure(char *err, size_t err_size);

/* How the loader found Python (for the log), as foilcosim_layer_bind was told. */
const char *pyhost_note(void);

/* The FMU binary's path (binaries/linux64/<modelIdentifier>.so) the loader bound this layer to,
 * or NULL when the layer was loaded directly. */
const char *pyhost_binary_path(void);

/* The pending exception as "Type: message" in a new malloc'ed string (caller frees), the
 * exception cleared; if traceback_text is not NULL, the formatted traceback there (malloc'ed,
 * or NULL). GIL held. */
char *pyhost_exception_text(char **traceback_text);

/* A malloc'ed copy of str(obj) in UTF-8 (never NULL unless out of memory). GIL held. */
char *pyhost_str(PyObject *obj);

#endif
