/* findpython_posix.c: the linux64 means of the search in findpython.c (findpython_platform.h):
 * dl_iterate_phdr and dlopen(RTLD_NOLOAD | RTLD_GLOBAL) for an interpreter already in the
 * process, posix_spawn with a pipe to ask a python, dlopen(RTLD_GLOBAL | RTLD_NODELETE) of its
 * libpython (so that the layer and numpy, which do not link libpython, resolve against it), and
 * Py_DecodeLocale for the program name. */
#define _GNU_SOURCE
#include "findpython_platform.h"

#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

const char FP_PYTHON_ON_PATH[] = "python3";
const char FP_EXAMPLE_PYTHON[] = "/path/to/bin/python3";
const char FP_LIBRARY_KIND[] = "libpython3.X.so.1.0";
const char FP_NEEDS[] = "CPython 3.10 or newer with a shared libpython";
const char FP_LIBRARY_NOUN[] = "libpython";

typedef wchar_t *(*decode_locale_fn)(const char *, size_t *);

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

void fp_lock(void) { pthread_mutex_lock(&lock); }
void fp_unlock(void) { pthread_mutex_unlock(&lock); }

int fp_getenv(const char *name, char *out, size_t size)
{
    const char *value = getenv(name);
    snprintf(out, size, "%s", value ? value : "");
    return out[0] != '\0';
}

FILE *fp_open_text(const char *path) { return fopen(path, "r"); }

int fp_is_executable(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, X_OK) == 0;
}

/* ---- (a) an interpreter already in the process -------------------------------------------- */

static int find_libpython(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    const char *name = info->dlpi_name;
    const char *base = name ? strrchr(name, '/') : NULL;
    base = base ? base + 1 : name;
    if (base && strncmp(base, "libpython3", 10) == 0 && strstr(base, ".so")) {
        snprintf((char *)data, FP_PATH_BYTES, "%s", name);
        return 1;
    }
    return 0;
}

int fp_process_python(char *lib, size_t lib_size, char *how, size_t how_size, void **is_init,
                      void **get_version)
{
    *is_init = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    *get_version = dlsym(RTLD_DEFAULT, "Py_GetVersion");
    if (!*is_init) { /* a libpython loaded RTLD_LOCAL: promoted to global */
        char found[FP_PATH_BYTES] = "";
        dl_iterate_phdr(find_libpython, found);
        void *h = found[0] ? dlopen(found, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL | RTLD_NODELETE)
                           : NULL;
        if (h) {
            *is_init = dlsym(h, "Py_IsInitialized");
            *get_version = dlsym(h, "Py_GetVersion");
            snprintf(lib, lib_size, "%s", found);
            snprintf(how, how_size, "libpython re-opened RTLD_GLOBAL: %s", found);
        }
    }
    return *is_init && *get_version;
}

int fp_adopt_process_python(const char *lib, char *err, size_t err_size)
{
    (void)lib; (void)err; (void)err_size;
    return 0;
}

/* ---- asking a python executable about itself ---------------------------------------------- */

static const char ASK_SCRIPT[] =
    "import os, sys, sysconfig\n"
    "v = sysconfig.get_config_var\n"
    "d = v('LIBDIR') or ''\n"
    "libs = [os.path.join(d, n) for n in (v('INSTSONAME'), v('LDLIBRARY')) if n and '.so' in n]\n"
    "libs = [p for p in libs if os.path.exists(p)] + ['']\n"
    "print('FOILCOSIM\\t%d.%d\\t%s\\t%s\\t%s' % (sys.version_info[0], sys.version_info[1],\n"
    "      v('Py_GIL_DISABLED') or 0, libs[0], sys.executable))\n";

int fp_run_python(const char *exe, char *out, size_t out_size, char *why, size_t why_size)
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
        int n_ready = waited < FP_ASK_TIMEOUT_MS ? poll(&p, 1, (int)(FP_ASK_TIMEOUT_MS - waited))
                                                 : 0;
        if (n_ready < 0 && errno == EINTR) continue;
        if (n_ready <= 0) {
            kill(pid, SIGKILL);
            waitpid(pid, NULL, 0);
            close(fd[0]);
            snprintf(why, why_size, "it did not answer within %d s", FP_ASK_TIMEOUT_MS / 1000);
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
        snprintf(why, why_size, "`%.1000s -c ...` failed: %.200s", exe, out);
        return -1;
    }
    return 0;
}

int fp_library_python(const char *path, char *exe, size_t exe_size, char *why, size_t why_size)
{
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    int minor = 0;
    if (strncmp(base, "libpython3.", 11) != 0 || sscanf(base + 11, "%d", &minor) != 1) return 0;
    snprintf(exe, exe_size, "%.*s/../bin/python3.%d", slash ? (int)(slash - path) : 1,
             slash ? path : ".", minor);
    if (fp_is_executable(exe)) return 1;
    snprintf(why, why_size, "%.600s is a libpython, but %.600s (its python, asked for its paths) "
             "does not exist: name the python executable instead", path, exe);
    return -1;
}

int fp_python_on_path(char *exe, size_t exe_size, char *searched, size_t searched_size)
{
    const char *path = getenv("PATH");
    snprintf(searched, searched_size, "%s", path ? path : "(unset)");
    for (const char *p = path ? path : ""; *p;) {
        size_t len = strcspn(p, ":");
        if (len > 0) {
            snprintf(exe, exe_size, "%.*s/python3", (int)len, p);
            if (fp_is_executable(exe)) return 1;
        }
        p += len + (p[len] ? 1 : 0);
    }
    return 0;
}

void fp_no_library(const Candidate *c, const char *exe, char *why, size_t why_size)
{
    snprintf(why, why_size, "%.1000s (Python %s) has no shared libpython (a static build): use a "
             "Python built with --enable-shared, or on Debian/Ubuntu install libpython3.%d", exe,
             c->version, c->minor);
}

/* ---- starting the interpreter ------------------------------------------------------------- */

void *fp_open_python(const Candidate *c, const char *source, char *err, size_t err_size)
{
    void *h = dlopen(c->library, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!h) snprintf(err, err_size, "%s: opening %s failed: %s", source, c->library, dlerror());
    return h;
}

void *fp_symbol(void *library, const char *name) { return dlsym(library, name); }

wchar_t *fp_program_name(void *library, const char *executable)
{
    decode_locale_fn decode = (decode_locale_fn)dlsym(library, "Py_DecodeLocale");
    return decode ? decode(executable, NULL) : NULL;
}
