/* findpython: find or start the CPython interpreter that an FMU's native layer runs in.
 *
 * The FMU's binary (loader.c) has no Python symbols, so any host can dlopen it. At the first
 * fmi2Instantiate, findpython_ready() makes sure an interpreter exists in the process and that
 * libpython's symbols are global, so that the FMI layer (foilcosim-fmi2.abi3.so, the stable ABI
 * of CPython 3.10, not linked to libpython) and extension modules such as numpy resolve against
 * it. The places, in this order (docs/model.md section 11):
 *   (a) an interpreter already in the process: the Python host's (fmpy, libcosimpy, ecospy), or
 *       a libpython another component loaded RTLD_LOCAL, re-opened RTLD_GLOBAL;
 *   (b) $FOILCOSIM_PYTHON: a python executable, or a libpython3.X.so.1.0 whose python3.X lies in
 *       ../bin beside it;
 *   (c) the hint resources/foilcosim-python.txt (first line: a path as in (b)), written only by
 *       `foilcosim deploy FMU --python PATH`;
 *   (d) python3 on $PATH.
 * An explicit choice ((b) or (c)) that cannot be used is an error: the search does not go on to a
 * Python the user did not name. A candidate executable is run once (`python -c`) to ask for its
 * version, its libpython (sysconfig LIBDIR + INSTSONAME) and sys.executable; its libpython is
 * then opened RTLD_GLOBAL | RTLD_NODELETE and started with Py_SetProgramName(sys.executable) and
 * Py_InitializeEx(0): Python computes its paths as the python command would, so a virtual
 * environment's site-packages (pyvenv.cfg) and PYTHONPATH are on sys.path; no signal handlers are
 * installed; the GIL is released afterwards. The interpreter is never finalized.
 * Refused, with the reason: CPython 3.9 or older, a free-threaded build, a Python without a
 * shared libpython, another libpython already in the process.
 * findpython.c implements it for linux64, findpython_win.c for win64 (the same places with
 * python3XY.dll, python.exe and %PATH%).
 */
#ifndef FOIL_FINDPYTHON_H
#define FOIL_FINDPYTHON_H

#include <stddef.h>

/* 0: an interpreter is ready (initialized, GIL released or held by the calling host thread),
 * `note` says where it came from. -1: none; `err` says what was tried, why each place failed and
 * how to point the FMU at a Python. resources_dir may be NULL. Thread-safe; after the first
 * success every call returns 0 at once. */
int findpython_ready(const char *resources_dir, char *err, size_t err_size, char *note,
                     size_t note_size);

/* The check the search applies to a Python named by (b) or (c): `path` is a python executable
 * or a libpython whose python lies in ../bin. That python is run once to ask for its version,
 * build, libpython and sys.executable; nothing is opened or started and no state of the search
 * changes. 0 with "<version>\t<library>\t<sys.executable>" in answer (e.g. "3.12\t/usr/lib/
 * libpython3.12.so.1.0\t/usr/bin/python3.12"), or -1 with the reason in why, the same text that
 * fmi2Instantiate logs after "cannot be used: ". Thread-safe (under the search's lock). The
 * loader exports it as foilcosim_check_python, for `foilcosim deploy`. */
int findpython_check_named(const char *path, char *answer, size_t answer_size, char *why,
                           size_t why_size);

/* 0 if the Py_GetVersion() text `version` is a CPython this layer supports (3.10 or newer, the
 * standard GIL build); else -1 with the reason in why. */
int findpython_supported(const char *version, char *why, size_t why_size);

#endif
