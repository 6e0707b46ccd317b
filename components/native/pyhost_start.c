/* pyhost_start.c: start the interpreter in a C host, or check the host's (see pyhost.h).
 *
 * The one file of the FMI layer compiled WITHOUT the limited API: PyConfig, PyStatus and
 * Py_InitializeFromConfig are outside it. Every other file of components/native is compiled
 * with -DPy_LIMITED_API=0x030A0000 (harness/foilcosim/nativebuild.py), so this file undefines
 * the macro before Python.h.
 *
 * In a C host (no interpreter in the process) the first fmi2Instantiate starts one:
 *   - libpython (a DT_NEEDED of this library) is re-opened RTLD_GLOBAL | RTLD_NODELETE, so that
 *     extension modules (numpy), which are not linked against libpython, resolve its symbols, and
 *     so that a dlclose of the FMU never unloads the interpreter under them;
 *   - PYTHONHOME, when unset, defaults to the build's Python prefix (FOIL_PYTHON_HOME) if its
 *     standard library is still there; PYTHONPATH is honoured as by the python command;
 *   - sys.path then gets, via site.addsitedir (.pth files included), in this order:
 *     $VIRTUAL_ENV/lib/pythonX.Y/site-packages if VIRTUAL_ENV is set and the folder exists, and
 *     the build's site-packages (FOIL_SITE_PACKAGES) if it exists;
 *   - no signal handlers are installed (the host keeps SIGINT), and the GIL is released.
 * In a Python host the interpreter is used as it is (sys.path is the host's), if it is the
 * minor version this library was compiled for.
 */
#undef Py_LIMITED_API
#define _GNU_SOURCE
#include "pyhost.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifndef FOIL_PYTHON_HOME
#define FOIL_PYTHON_HOME ""
#endif
#ifndef FOIL_SITE_PACKAGES
#define FOIL_SITE_PACKAGES ""
#endif

#define STR2(x) #x
#define STR(x) STR2(x)
#define PY_XY STR(PY_MAJOR_VERSION) "." STR(PY_MINOR_VERSION)

static int is_dir(const char *path)
{
    struct stat st;
    return path[0] != '\0' && stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

int pyhost_check_version(char *err, size_t err_size)
{
    const char *running = Py_GetVersion(); /* "3.11.7 (main, ...)" */
    size_t n = strlen(PY_XY);
    if (strncmp(running, PY_XY, n) != 0 || (running[n] >= '0' && running[n] <= '9')) {
        snprintf(err, err_size,
                 "the process runs Python %.20s but this FMU's native layer was built for "
                 "Python " PY_XY, running);
        return -1;
    }
    return 0;
}

static void promote_libpython(void)
{
    Dl_info info;
    if (dladdr((void *)&Py_InitializeFromConfig, &info) && info.dli_fname) {
        void *h = dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL | RTLD_NODELETE);
        char line[600];
        snprintf(line, sizeof line, "libpython %s opened %s; ", info.dli_fname,
                 h ? "RTLD_GLOBAL|RTLD_NODELETE" : "(re-open failed)");
        pyhost_append_note(line);
    }
}

static int add_site_dir(const char *dir)
{
    PyObject *site = PyImport_ImportModule("site");
    if (!site) return -1;
    PyObject *res = PyObject_CallMethod(site, "addsitedir", "(s)", dir);
    Py_DECREF(site);
    if (!res) return -1;
    Py_DECREF(res);
    char line[600];
    snprintf(line, sizeof line, "sys.path += %s; ", dir);
    pyhost_append_note(line);
    return 0;
}

int pyhost_start_interpreter(char *err, size_t err_size)
{
    promote_libpython();
    PyConfig config;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    PyStatus status = PyStatus_Ok();
    const char *home = FOIL_PYTHON_HOME;
    char stdlib[1200];
    snprintf(stdlib, sizeof stdlib, "%s/lib/python" PY_XY, home);
    if (!getenv("PYTHONHOME") && home[0] && is_dir(stdlib)) {
        status = PyConfig_SetBytesString(&config, &config.home, home);
        char line[1300];
        snprintf(line, sizeof line, "PYTHONHOME unset, home = %s (the build's Python); ", home);
        pyhost_append_note(line);
    }
    if (!PyStatus_Exception(status)) status = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(status)) {
        snprintf(err, err_size, "starting the Python interpreter failed: %s%s%s",
                 status.func ? status.func : "", status.func ? ": " : "",
                 status.err_msg ? status.err_msg : "unknown error");
        return -1;
    }
    pyhost_append_note("interpreter started by the FMU (C host); ");
    const char *venv = getenv("VIRTUAL_ENV");
    char venv_site[1200];
    int rc = 0;
    if (venv && venv[0]) {
        snprintf(venv_site, sizeof venv_site, "%s/lib/python" PY_XY "/site-packages", venv);
        if (is_dir(venv_site)) rc |= add_site_dir(venv_site);
    }
    if (is_dir(FOIL_SITE_PACKAGES)) rc |= add_site_dir(FOIL_SITE_PACKAGES);
    if (rc != 0) {
        char *text = pyhost_exception_text(NULL);
        snprintf(err, err_size, "extending sys.path failed: %s", text ? text : "?");
        free(text);
        PyEval_SaveThread();
        return -1;
    }
    PyEval_SaveThread(); /* release the GIL: every FMI call takes it with PyGILState_Ensure */
    return 0;
}
