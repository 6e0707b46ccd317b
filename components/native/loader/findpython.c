/* findpython.c: the search for CPython (see findpython.h), one for every platform: the places,
 * their order, what is refused and the messages. The platform's means (processes, libraries,
 * paths) are the hooks of findpython_platform.h: findpython_posix.c or findpython_win.c. */
#include "findpython_platform.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void (*set_program_name_fn)(const wchar_t *);
typedef void (*initialize_ex_fn)(int);
typedef void *(*save_thread_fn)(void);

static int ready = 0;
static char ready_note[2048] = "";

void fp_add(Text *t, const char *fmt, ...)
{
    size_t used = strlen(t->buf);
    if (used + 1 >= t->size) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(t->buf + used, t->size - used, fmt, ap);
    va_end(ap);
}

int findpython_supported(const char *version, char *why, size_t why_size)
{
    int major = 0, minor = 0;
    if (!version || sscanf(version, "%d.%d", &major, &minor) != 2) {
        snprintf(why, why_size, "cannot read its version (\"%.40s\")", version ? version : "");
        return -1;
    }
    if (major != 3 || minor < FP_MIN_MINOR) {
        snprintf(why, why_size, "it is Python %d.%d; the FMU needs CPython 3.%d or newer",
                 major, minor, FP_MIN_MINOR);
        return -1;
    }
    if (strstr(version, "free-threading")) {
        snprintf(why, why_size, "it is a free-threaded build of Python %d.%d (no GIL); the FMU's "
                 "layer uses the stable ABI, which needs the standard build", major, minor);
        return -1;
    }
    return 0;
}

/* (a): 1 an initialized, supported interpreter is in the process (note says which); 0 none
 * (a line added to tried); -1 one that cannot be used (err says why). */
static int from_process(Text *tried, Text *note, char *err, size_t err_size)
{
    char lib[FP_PATH_BYTES] = "", how[FP_PATH_BYTES + 64] = "";
    void *is_init = NULL, *get_version = NULL;
    if (!fp_process_python(lib, sizeof lib, how, sizeof how, &is_init, &get_version)) {
        fp_add(tried, "  (a) an interpreter in this process: none\n");
        return 0;
    }
    const char *version = ((get_version_fn)get_version)();
    char why[300];
    if (findpython_supported(version, why, sizeof why) != 0) {
        snprintf(err, err_size, "this process already runs a Python that the FMU cannot use: %s "
                 "(Py_GetVersion: %.60s)", why, version);
        return -1;
    }
    if (!((is_initialized_fn)is_init)()) {
        snprintf(err, err_size, "a %s (%s) is loaded in this process but not initialized; the FMU "
                 "starts no second one beside it", FP_LIBRARY_NOUN,
                 lib[0] ? lib : "in the executable");
        return -1;
    }
    if (fp_adopt_process_python(lib, err, err_size) != 0) return -1;
    fp_add(note, "the interpreter of the host process (Python %.20s%s%s)", version,
           how[0] ? ", " : "", how);
    return 1;
}

/* ---- asking a python executable about itself ---------------------------------------------- */

/* Fill c from the executable `exe` (its answer: "FOILCOSIM\t<version>\t<Py_GIL_DISABLED>\t
 * <library>\t<sys.executable>"): 0, or -1 with the reason it cannot be used in why. */
static int ask_python(const char *exe, Candidate *c, char *why, size_t why_size)
{
    if (!fp_is_executable(exe)) {
        snprintf(why, why_size, "%.1000s is not an executable file", exe);
        return -1;
    }
    static char out[16384];
    if (fp_run_python(exe, out, sizeof out, why, why_size) != 0) return -1;
    char *line = strstr(out, "FOILCOSIM\t");
    char *field[4] = {0};
    char *p = line ? line + strlen("FOILCOSIM\t") : NULL;
    for (int i = 0; p && i < 4; i++) {
        field[i] = p;
        p = i < 3 ? strchr(p, '\t') : p + strcspn(p, "\r\n");
        if (p) *p = '\0';
        if (p && i < 3) p++;
    }
    if (!field[3]) {
        snprintf(why, why_size, "%.1000s did not answer as CPython does (%.120s)", exe, out);
        return -1;
    }
    memset(c, 0, sizeof *c);
    snprintf(c->version, sizeof c->version, "%s", field[0]);
    snprintf(c->library, sizeof c->library, "%s", field[2]);
    snprintf(c->executable, sizeof c->executable, "%s", field[3]);
    c->gil_disabled = strcmp(field[1], "0") != 0;
    int major = 0;
    sscanf(c->version, "%d.%d", &major, &c->minor);
    char text[64], reason[300];
    snprintf(text, sizeof text, "%s%s", c->version, c->gil_disabled ? " free-threading" : "");
    if (findpython_supported(text, reason, sizeof reason) != 0) {
        snprintf(why, why_size, "%.1000s: %s", exe, reason);
        return -1;
    }
    if (!c->library[0]) {
        fp_no_library(c, exe, why, why_size);
        return -1;
    }
    return 0;
}

/* A path as $FOILCOSIM_PYTHON or the hint gives it: a python executable or its library. */
static int ask_named(const char *path, Candidate *c, char *why, size_t why_size)
{
    static char exe[FP_PATH_BYTES + 32];
    int library = fp_library_python(path, exe, sizeof exe, why, why_size);
    if (library < 0) return -1;
    return ask_python(library ? exe : path, c, why, why_size);
}

int findpython_check_named(const char *path, char *answer, size_t answer_size, char *why,
                           size_t why_size)
{
    static Candidate c;
    if (answer_size) answer[0] = '\0';
    if (why_size) why[0] = '\0';
    if (!path || !path[0]) {
        snprintf(why, why_size, "no path given");
        return -1;
    }
    fp_lock();
    int rc = ask_named(path, &c, why, why_size);
    if (rc == 0) snprintf(answer, answer_size, "%s\t%s\t%s", c.version, c.library, c.executable);
    fp_unlock();
    return rc;
}

/* ---- starting the interpreter ------------------------------------------------------------- */

static int start(const Candidate *c, const char *source, Text *note, char *err, size_t err_size)
{
    void *h = fp_open_python(c, source, err, err_size);
    if (!h) return -1;
    get_version_fn get_version = (get_version_fn)fp_symbol(h, "Py_GetVersion");
    is_initialized_fn is_init = (is_initialized_fn)fp_symbol(h, "Py_IsInitialized");
    set_program_name_fn set_name = (set_program_name_fn)fp_symbol(h, "Py_SetProgramName");
    initialize_ex_fn initialize = (initialize_ex_fn)fp_symbol(h, "Py_InitializeEx");
    save_thread_fn save_thread = (save_thread_fn)fp_symbol(h, "PyEval_SaveThread");
    if (!get_version || !is_init || !set_name || !initialize || !save_thread) {
        snprintf(err, err_size, "%s: %s lacks the embedding API (Py_SetProgramName, "
                 "Py_InitializeEx, ...)", source, c->library);
        return -1;
    }
    char why[300];
    if (findpython_supported(get_version(), why, sizeof why) != 0) {
        snprintf(err, err_size, "%s: %s: %s", source, c->library, why);
        return -1;
    }
    /* Py_SetProgramName keeps the pointer: the name lives as long as the process */
    wchar_t *program = fp_program_name(h, c->executable);
    if (!program) {
        snprintf(err, err_size, "%s: cannot decode the path %s", source, c->executable);
        return -1;
    }
    set_name(program);
    initialize(0); /* 0: no signal handlers, the host keeps SIGINT / Ctrl-C */
    if (!is_init()) {
        snprintf(err, err_size, "%s: starting Python %s from %s failed", source, c->version,
                 c->library);
        return -1;
    }
    save_thread(); /* release the GIL: every FMI call takes it with PyGILState_Ensure */
    fp_add(note, "interpreter started by the FMU: Python %s of %s (%s), %s", c->version,
           c->executable, source, c->library);
    return 0;
}

/* ---- the search ----------------------------------------------------------------------------- */

static void how_to(Text *t)
{
    fp_add(t, "Point the FMU at a Python: set FOILCOSIM_PYTHON=%s (an executable, or its %s), "
           "or run `foilcosim deploy THIS.fmu --python %s`, or put a %s on PATH (an activated "
           "virtual environment). It needs %s and the packages listed in the FMU's "
           "resources/requirements.txt.", FP_EXAMPLE_PYTHON, FP_LIBRARY_KIND, FP_EXAMPLE_PYTHON,
           FP_PYTHON_ON_PATH, FP_NEEDS);
}

/* The hint file's first line, or "" when there is none. */
static void read_hint(const char *resources_dir, char *hint, size_t hint_size, char *file,
                      size_t file_size)
{
    hint[0] = '\0';
    snprintf(file, file_size, "%s/foilcosim-python.txt", resources_dir ? resources_dir : ".");
    FILE *f = resources_dir ? fp_open_text(file) : NULL;
    if (!f) return;
    if (fgets(hint, (int)hint_size, f)) hint[strcspn(hint, "\r\n")] = '\0';
    fclose(f);
}

/* A named Python ((b) or (c)): started, or an error that ends the search. */
static int start_named(const char *named, const char *source, const char *what, Text *err,
                       Text *note)
{
    static Candidate c;
    char why[1500] = "";
    if (ask_named(named, &c, why, sizeof why) == 0) return start(&c, source, note, err->buf,
                                                                 err->size);
    fp_add(err, "no usable Python: %s cannot be used: %s. ", what, why);
    how_to(err);
    return -1;
}

static int search(const char *resources_dir, Text *err, Text *note)
{
    char tried_buf[6000] = "", first[1500] = "";
    Text tried = {tried_buf, sizeof tried_buf};
    int in_process = from_process(&tried, note, first, sizeof first);
    if (in_process != 0) {
        if (in_process < 0) fp_add(err, "%s", first);
        return in_process > 0 ? 0 : -1;
    }
    static char named[FP_PATH_BYTES], hint[FP_PATH_BYTES], hint_file[FP_PATH_BYTES + 32],
        exe[FP_PATH_BYTES + 32], what[3 * FP_PATH_BYTES], searched[600];
    read_hint(resources_dir, hint, sizeof hint, hint_file, sizeof hint_file);
    if (fp_getenv("FOILCOSIM_PYTHON", named, sizeof named)) {
        snprintf(what, sizeof what, "FOILCOSIM_PYTHON=%s", named);
        return start_named(named, "FOILCOSIM_PYTHON", what, err, note);
    }
    fp_add(&tried, "  (b) FOILCOSIM_PYTHON: not set\n");
    if (hint[0]) {
        snprintf(what, sizeof what, "%s names %s, which", hint_file, hint);
        return start_named(hint, hint_file, what, err, note);
    }
    fp_add(&tried, "  (c) %s: none\n", hint_file);
    if (fp_python_on_path(exe, sizeof exe, searched, sizeof searched)) {
        static Candidate c;
        char why[1500] = "", source[64];
        const char *base = exe + strlen(exe);
        while (base > exe && base[-1] != '/' && base[-1] != '\\') base--;
        snprintf(source, sizeof source, "%.40s on PATH", base);
        if (ask_python(exe, &c, why, sizeof why) == 0)
            return start(&c, source, note, err->buf, err->size);
        fp_add(&tried, "  (d) %s: %s\n", source, why);
    } else {
        fp_add(&tried, "  (d) %s on PATH: not found (PATH=%.300s)\n", FP_PYTHON_ON_PATH,
               searched);
    }
    fp_add(err, "no usable Python found; looked in this order:\n%s", tried_buf);
    how_to(err);
    return -1;
}

int findpython_ready(const char *resources_dir, char *err, size_t err_size, char *note,
                     size_t note_size)
{
    fp_lock();
    int rc = 0;
    if (!ready) {
        Text e = {err, err_size}, n = {ready_note, sizeof ready_note};
        err[0] = ready_note[0] = '\0';
        rc = search(resources_dir, &e, &n);
        ready = (rc == 0);
    }
    if (note && note_size) snprintf(note, note_size, "%s", ready_note);
    fp_unlock();
    return rc;
}
