/* findpython_platform.h: what findpython.c (the search: places, order, refusals, messages) asks
 * of a platform: findpython_posix.c (linux64) or findpython_win.c (win64). Not for the loader.
 * Every hook runs under the search's lock (fp_lock), so hooks may use static buffers. */
#ifndef FOIL_FINDPYTHON_PLATFORM_H
#define FOIL_FINDPYTHON_PLATFORM_H

#include <stdio.h>
#include <wchar.h>

#include "findpython.h"

#define FP_MIN_MINOR 10
#define FP_ASK_TIMEOUT_MS 30000
#define FP_PATH_BYTES 4096

/* A bounded text buffer that formatted pieces are appended to (silently truncated). */
typedef int (*is_initialized_fn)(void);
typedef const char *(*get_version_fn)(void);

typedef struct {
    char *buf;
    size_t size;
} Text;

void fp_add(Text *t, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* A python executable's answer to FP_ASK (version, GIL, its libpython or DLL, sys.executable). */
typedef struct {
    int minor, gil_disabled;
    char version[32], library[FP_PATH_BYTES], executable[FP_PATH_BYTES];
} Candidate;

/* The platform's words in messages. */
extern const char FP_PYTHON_ON_PATH[];  /* "python3" / "python.exe or python3.exe" */
extern const char FP_EXAMPLE_PYTHON[];  /* "/path/to/bin/python3" / "C:\\path\\to\\python.exe" */
extern const char FP_LIBRARY_KIND[];    /* "libpython3.X.so.1.0" / "python3XY.dll" */
extern const char FP_NEEDS[];           /* what the FMU needs of a Python, one phrase */

void fp_lock(void);
void fp_unlock(void);

/* (a), the platform's part: 1 when a libpython / Python DLL with Py_IsInitialized and
 * Py_GetVersion is loaded in the process (the two symbols set; lib its path, "" for the
 * executable itself; how: what was done to it, for the note, may be ""), 0 none. */
int fp_process_python(char *lib, size_t lib_size, char *how, size_t how_size, void **is_init,
                      void **get_version);

/* After (a) accepted the process's Python: what the platform still needs for the layer to bind
 * to it (win64: the python3.dll forwarder beside it): 0, or -1 with err set. */
int fp_adopt_process_python(const char *lib, char *err, size_t err_size);

/* "libpython" / "Python DLL", in the message about a loaded but uninitialized one. */
extern const char FP_LIBRARY_NOUN[];

/* The value of an environment variable (UTF-8) into out: 1 when set and not empty. */
int fp_getenv(const char *name, char *out, size_t size);

/* fopen(path, "r") with a UTF-8 path. */
FILE *fp_open_text(const char *path);

/* 1 when path is an existing file that can be run. */
int fp_is_executable(const char *path);

/* Run `exe -c <the platform's ask script>` (30 s at most): its output in out, or -1 with why. */
int fp_run_python(const char *exe, char *out, size_t out_size, char *why, size_t why_size);

/* The python executable of a path given as a library (libpython3.X.so.1.0 with ../bin/python3.X
 * / python3XY.dll with python.exe beside it): 1 with exe set, 0 not a library path, -1 a library
 * whose python is missing (why set). */
int fp_library_python(const char *path, char *exe, size_t exe_size, char *why, size_t why_size);

/* The python on PATH: 1 with exe set, 0 none (searched shows PATH for the message). */
int fp_python_on_path(char *exe, size_t exe_size, char *searched, size_t searched_size);

/* Why a supported candidate without a library cannot be started (into why). */
void fp_no_library(const Candidate *c, const char *exe, char *why, size_t why_size);

/* Open c->library so that the layer resolves against it (linux: RTLD_GLOBAL | RTLD_NODELETE;
 * win64: the DLL and the python3.dll beside it): a handle, or NULL with err set. */
void *fp_open_python(const Candidate *c, const char *source, char *err, size_t err_size);

/* A symbol of the opened library (NULL if absent). */
void *fp_symbol(void *library, const char *name);

/* c->executable as the wide string Py_SetProgramName keeps (never freed), or NULL. */
wchar_t *fp_program_name(void *library, const char *executable);

#endif
