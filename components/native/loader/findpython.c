/* findpython.c: find or start CPython for the FMI layer (see findpython.h). POSIX (linux64). */
#define _GNU_SOURCE
#include "findpython.h"

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <wchar.h>

extern char **environ;

#define MIN_MINOR 10
#define ASK_TIMEOUT_MS 30000

typedef int (*is_initialized_fn)(void);
typedef const char *(*get_version_fn)(void);
typedef wchar_t *(*decode_locale_fn)(const char *, size_t *);
typedef void (*set_program_name_fn)(const wchar_t *);
typedef void (*initialize_ex_fn)(int);
typedef void *(*save_thread_fn)(void);

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int ready = 0;
static char ready_note[2048] = "";

/* A bounded text buffer that formatted pieces are appended to (silently truncated). */
typedef struct {
    char *buf;
    size_t size;
} Text;

static void add(Text *t, const char *fmt, ...)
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
    if (major != 3 || minor < MIN_MINOR) {
        snprintf(why, why_size, "it is Python %d.%d; the FMU needs CPython 3.%d or newer",
                 major, minor, MIN_MINOR);
        return -1;
    }
    if (strstr(version, "free-threading")) {
        snprintf(why, why_size, "it is a free-threaded build of Python %d.%d (no GIL); the FMU's "
                 "layer uses the stable ABI, which needs the standard build", major, minor);
        return -1;
    }
    return 0;
}

/* ---- (a) an interpreter already in the process -------------------------------------------- */

static int find_libpython(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    const char *name = info->dlpi_name;
    const char *base = name ? strrchr(name, '/') : NULL;
    base = base ? base + 1 : name;
    if (base && strncmp(base, "libpython3", 10) == 0 && strstr(base, ".so")) {
        snprintf((char *)data, 4096, "%s", name);
        return 1;
    }
    return 0;
}

/* 1: an initialized interpreter is in the process (checked); 0: none; -1: one that cannot be
 * used (err set). A libpython loaded RTLD_LOCAL is promoted to RTLD_GLOBAL first. */
static int from_process(Text *tried, Text *note, char *err, size_t err_size)
{
    void *is_init = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void *get_version = dlsym(RTLD_DEFAULT, "Py_GetVersion");
    char lib[4096] = "";
    if (!is_init) {
        dl_iterate_phdr(find_libpython, lib);
        void *h = lib[0] ? dlopen(lib, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL | RTLD_NODELETE)
                         : NULL;
        if (h) {
            is_init = dlsym(h, "Py_IsInitialized");
            get_version = dlsym(h, "Py_GetVersion");
        }
    }
    if (!is_init || !get_version) {
        add(tried, "  (a) an interpreter in this process: none\n");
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
        snprintf(err, err_size, "a libpython (%s) is loaded in this process but not initialized; "
                 "the FMU starts no second one beside it", lib[0] ? lib : "in the executable");
        return -1;
    }
    add(note, "the interpreter of the host process (Python %.20s%s%s)", version,
        lib[0] ? ", libpython re-opened RTLD_GLOBAL: " : "", lib);
    return 1;
}

/* ---- asking a python executable about itself ---------------------------------------------- */

typedef struct {
    int minor, gil_disabled;
    char version[32], library[4096], executable[4096];
} Candidate;

static const char ASK_SCRIPT[] =
    "import os, sys, sysconfig\n"
    "v = sysconfig.get_config_var\n"
    "d = v('LIBDIR') or ''\n"
    "libs = [os.path.join(d, n) for n in (v('INSTSONAME'), v('LDLIBRARY')) if n and '.so' in n]\n"
    "libs = [p for p in libs if os.path.exists(p)] + ['']\n"
    "print('FOILCOSIM\\t%d.%d\\t%s\\t%s\\t%s' % (sys.version_info[0], sys.version_info[1],\n"
    "      v('Py_GIL_DISABLED') or 0, libs[0], sys.executable))\n";

/* Run `exe -c ASK_SCRIPT` (stdout and stderr into one pipe, 30 s at most); its output in out. */
static int run_python(const char *exe, char *out, size_t out_size, char *why, size_t why_size)
{
    int fd[2];
    if (pipe2(fd, O_CLOEXEC) != 0) {
        snprintf(why, why_size, "pipe: %s", strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fd[1], 1);
    posix_spawn_file_actions_adddup2(&actions, fd[1], 2);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    char *argv[] = {(char *)exe, "-c", (char *)ASK_SCRIPT, NULL};
    pid_t pid;
    int rc = posix_spawn(&pid, exe, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fd[1]);
    if (rc != 0) {
        close(fd[0]);
        snprintf(why, why_size, "cannot run it: %s", strerror(rc));
        return -1;
    }
    size_t used = 0;
    struct timespec start, now;
    clock_gettime(CLOCK_MONOTONIC, &start);
    for (;;) {
        clock_gettime(CLOCK_MONOTONIC, &now);
        long waited = (now.tv_sec - start.tv_sec) * 1000 + (now.tv_nsec - start.tv_nsec) / 1000000;
        struct pollfd p = {fd[0], POLLIN, 0};
        int ready_fds = waited < ASK_TIMEOUT_MS ? poll(&p, 1, (int)(ASK_TIMEOUT_MS - waited)) : 0;
        if (ready_fds < 0 && errno == EINTR) continue;
        if (ready_fds <= 0) {
            kill(pid, SIGKILL);
            waitpid(pid, NULL, 0);
            close(fd[0]);
            snprintf(why, why_size, "it did not answer within %d s", ASK_TIMEOUT_MS / 1000);
            return -1;
        }
        ssize_t n = read(fd[0], out + used, out_size - 1 - used);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        used += (size_t)n;
        if (used + 1 >= out_size) break;
    }
    out[used] = '\0';
    close(fd[0]);
    int status = 0;
    if (waitpid(pid, &status, 0) == pid && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
        out[strcspn(out, "\n")] = '\0';
        snprintf(why, why_size, "`%s -c ...` failed: %.200s", exe, out);
        return -1;
    }
    return 0;
}

static int is_executable_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, X_OK) == 0;
}

/* Fill c from the executable `exe`: 0, or -1 with the reason it cannot be used in why. */
static int ask_python(const char *exe, Candidate *c, char *why, size_t why_size)
{
    if (!is_executable_file(exe)) {
        snprintf(why, why_size, "%s is not an executable file", exe);
        return -1;
    }
    char out[16384];
    if (run_python(exe, out, sizeof out, why, why_size) != 0) return -1;
    char *line = strstr(out, "FOILCOSIM\t");
    char *field[4] = {0};
    char *p = line ? line + strlen("FOILCOSIM\t") : NULL;
    for (int i = 0; p && i < 4; i++) { /* version, Py_GIL_DISABLED, libpython, sys.executable */
        field[i] = p;
        p = strchr(p, i < 3 ? '\t' : '\n');
        if (p) *p++ = '\0';
    }
    if (!field[3]) {
        snprintf(why, why_size, "%s did not answer as CPython does (%.120s)", exe, out);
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
        snprintf(why, why_size, "%s: %s", exe, reason);
        return -1;
    }
    if (!c->library[0]) {
        snprintf(why, why_size, "%s (Python %s) has no shared libpython (a static build): use a "
                 "Python built with --enable-shared, or on Debian/Ubuntu install libpython3.%d",
                 exe, c->version, c->minor);
        return -1;
    }
    return 0;
}

/* A path as $FOILCOSIM_PYTHON or the hint gives it: a python executable, or a libpython whose
 * python3.X lies in ../bin beside it. */
static int ask_named(const char *path, Candidate *c, char *why, size_t why_size)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    int minor = 0;
    if (strncmp(base, "libpython3.", 11) == 0 && sscanf(base + 11, "%d", &minor) == 1) {
        char exe[4096];
        const char *slash = strrchr(path, '/');
        int dir_len = slash ? (int)(slash - path) : 1;
        snprintf(exe, sizeof exe, "%.*s/../bin/python3.%d", dir_len, slash ? path : ".", minor);
        if (!is_executable_file(exe)) {
            snprintf(why, why_size, "%.600s is a libpython, but %.600s (its python, asked for its paths) "
                     "does not exist: name the python executable instead", path, exe);
            return -1;
        }
        return ask_python(exe, c, why, why_size);
    }
    return ask_python(path, c, why, why_size);
}

/* python3 on $PATH: 1 found (path in exe), 0 not found. */
static int python_on_path(char *exe, size_t exe_size)
{
    const char *path = getenv("PATH");
    if (!path) return 0;
    const char *p = path;
    while (*p) {
        const char *end = strchr(p, ':');
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len > 0) {
            snprintf(exe, exe_size, "%.*s/python3", (int)len, p);
            if (is_executable_file(exe)) return 1;
        }
        p += len + (end ? 1 : 0);
    }
    return 0;
}

/* ---- starting the interpreter ------------------------------------------------------------- */

static int start(const Candidate *c, const char *source, Text *note, char *err, size_t err_size)
{
    void *h = dlopen(c->library, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!h) {
        snprintf(err, err_size, "%s: opening %s failed: %s", source, c->library, dlerror());
        return -1;
    }
    get_version_fn get_version = (get_version_fn)dlsym(h, "Py_GetVersion");
    is_initialized_fn is_init = (is_initialized_fn)dlsym(h, "Py_IsInitialized");
    decode_locale_fn decode = (decode_locale_fn)dlsym(h, "Py_DecodeLocale");
    set_program_name_fn set_name = (set_program_name_fn)dlsym(h, "Py_SetProgramName");
    initialize_ex_fn initialize = (initialize_ex_fn)dlsym(h, "Py_InitializeEx");
    save_thread_fn save_thread = (save_thread_fn)dlsym(h, "PyEval_SaveThread");
    if (!get_version || !is_init || !decode || !set_name || !initialize || !save_thread) {
        snprintf(err, err_size, "%s: %s lacks the embedding API (Py_SetProgramName, "
                 "Py_InitializeEx, ...)", source, c->library);
        return -1;
    }
    char why[300];
    if (findpython_supported(get_version(), why, sizeof why) != 0) {
        snprintf(err, err_size, "%s: %s: %s", source, c->library, why);
        return -1;
    }
    /* Py_SetProgramName keeps the pointer: the decoded name lives as long as the process */
    wchar_t *program = decode(c->executable, NULL);
    if (!program) {
        snprintf(err, err_size, "%s: cannot decode the path %s", source, c->executable);
        return -1;
    }
    set_name(program);
    initialize(0); /* 0: no signal handlers, the host keeps SIGINT */
    if (!is_init()) {
        snprintf(err, err_size, "%s: starting Python %s from %s failed", source, c->version,
                 c->library);
        return -1;
    }
    save_thread(); /* release the GIL: every FMI call takes it with PyGILState_Ensure */
    add(note, "interpreter started by the FMU: Python %s of %s (%s), libpython %s", c->version,
        c->executable, source, c->library);
    return 0;
}

/* ---- the search ----------------------------------------------------------------------------- */

static void how_to(Text *t)
{
    add(t, "Point the FMU at a Python: set FOILCOSIM_PYTHON=/path/to/bin/python3 (an executable, "
        "or a libpython3.X.so.1.0), or run `foilcosim deploy THIS.fmu --python "
        "/path/to/bin/python3`, or put a python3 on PATH (an activated virtual environment). "
        "It needs CPython 3.%d or newer with a shared libpython and the packages listed in the "
        "FMU's resources/requirements.txt.", MIN_MINOR);
}

/* The hint file's first line, or "" when there is none. */
static void read_hint(const char *resources_dir, char *hint, size_t hint_size, char *file,
                      size_t file_size)
{
    hint[0] = '\0';
    snprintf(file, file_size, "%s/foilcosim-python.txt", resources_dir ? resources_dir : ".");
    FILE *f = resources_dir ? fopen(file, "r") : NULL;
    if (!f) return;
    if (fgets(hint, (int)hint_size, f)) hint[strcspn(hint, "\r\n")] = '\0';
    fclose(f);
}

static int search(const char *resources_dir, Text *err, Text *note)
{
    char tried_buf[6000] = "", first[1500] = "";
    Text tried = {tried_buf, sizeof tried_buf};
    int in_process = from_process(&tried, note, first, sizeof first);
    if (in_process != 0) {
        if (in_process < 0) add(err, "%s", first);
        return in_process > 0 ? 0 : -1;
    }
    Candidate c;
    char why[1500] = "", hint[4096], hint_file[4200], exe[4096];
    const char *named = getenv("FOILCOSIM_PYTHON");
    read_hint(resources_dir, hint, sizeof hint, hint_file, sizeof hint_file);
    if (named && named[0]) {
        if (ask_named(named, &c, why, sizeof why) == 0)
            return start(&c, "FOILCOSIM_PYTHON", note, err->buf, err->size);
        add(err, "no usable Python: FOILCOSIM_PYTHON=%s cannot be used: %s. ", named, why);
        how_to(err);
        return -1;
    }
    add(&tried, "  (b) FOILCOSIM_PYTHON: not set\n");
    if (hint[0]) {
        if (ask_named(hint, &c, why, sizeof why) == 0)
            return start(&c, hint_file, note, err->buf, err->size);
        add(err, "no usable Python: %s names %s, which cannot be used: %s. ", hint_file, hint, why);
        how_to(err);
        return -1;
    }
    add(&tried, "  (c) %s: none\n", hint_file);
    if (python_on_path(exe, sizeof exe)) {
        if (ask_python(exe, &c, why, sizeof why) == 0)
            return start(&c, "python3 on PATH", note, err->buf, err->size);
        add(&tried, "  (d) python3 on PATH: %s\n", why);
    } else {
        const char *path = getenv("PATH");
        add(&tried, "  (d) python3 on PATH: not found (PATH=%.300s)\n", path ? path : "(unset)");
    }
    add(err, "no usable Python found; looked in this order:\n%s", tried_buf);
    how_to(err);
    return -1;
}

int findpython_ready(const char *resources_dir, char *err, size_t err_size, char *note,
                     size_t note_size)
{
    pthread_mutex_lock(&lock);
    int rc = 0;
    if (!ready) {
        Text e = {err, err_size}, n = {ready_note, sizeof ready_note};
        err[0] = ready_note[0] = '\0';
        rc = search(resources_dir, &e, &n);
        ready = (rc == 0);
    }
    if (note && note_size) snprintf(note, note_size, "%s", ready_note);
    pthread_mutex_unlock(&lock);
    return rc;
}
