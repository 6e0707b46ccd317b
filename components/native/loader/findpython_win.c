/* findpython_win.c: find or start CPython for the FMI layer (see findpython.h). Windows (win64).
 *
 * The same places, order, refusals and messages as findpython.c, with Windows' means:
 *   (a) a python3XY.dll (XY >= 10) already loaded in the process (EnumProcessModules);
 *   (b) $FOILCOSIM_PYTHON: python.exe, or a python3XY.dll whose python.exe lies beside it;
 *   (c) resources/foilcosim-python.txt (first line: a path as in (b));
 *   (d) python.exe, then python3.exe, in the folders of %PATH%.
 * A candidate python.exe is run once (CreateProcess, stdout and stderr into one pipe, 30 s at
 * most) to ask for its version, its DLL (sys.dllhandle) and sys.executable. Its python3XY.dll and
 * the python3.dll beside it (the stable-ABI forwarder that the layer imports from) are loaded by
 * full path, so that the layer's import of "python3.dll" binds to that Python; then
 * Py_SetProgramName(sys.executable) + Py_InitializeEx(0) and PyEval_SaveThread. Paths are UTF-8
 * inside, wide at every Windows call. */
#define WIN32_LEAN_AND_MEAN
#include "findpython.h"

#include <windows.h>
#include <psapi.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#define MIN_MINOR 10
#define ASK_TIMEOUT_MS 30000
#define PATH_BYTES 4096

typedef int (*is_initialized_fn)(void);
typedef const char *(*get_version_fn)(void);
typedef void (*set_program_name_fn)(const wchar_t *);
typedef void (*initialize_ex_fn)(int);
typedef void *(*save_thread_fn)(void);

static SRWLOCK lock = SRWLOCK_INIT;
static int ready = 0;
static char ready_note[2048] = "";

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

/* UTF-8 -> wide (malloc'ed, NULL on failure) and wide -> UTF-8 (into out). */
static wchar_t *wide(const char *s)
{
    int n = MultiByteToWideChar(CP_UTF8, 0, s, -1, NULL, 0);
    wchar_t *w = n > 0 ? malloc((size_t)n * sizeof *w) : NULL;
    if (w) MultiByteToWideChar(CP_UTF8, 0, s, -1, w, n);
    return w;
}

static void utf8(const wchar_t *w, char *out, size_t size)
{
    if (!WideCharToMultiByte(CP_UTF8, 0, w, -1, out, (int)size, NULL, NULL)) out[0] = '\0';
}

/* The text of GetLastError() (one line). */
static const char *last_error(void)
{
    static char text[300]; /* callers hold the search's lock */
    DWORD code = GetLastError();
    wchar_t w[256];
    if (!FormatMessageW(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0,
                        w, 256, NULL))
        w[0] = L'\0';
    char msg[260];
    utf8(w, msg, sizeof msg);
    msg[strcspn(msg, "\r\n")] = '\0';
    snprintf(text, sizeof text, "%s (Windows error %lu)", msg, (unsigned long)code);
    return text;
}

static const char *base_name(const char *path)
{
    const char *b = path;
    for (const char *p = path; *p; p++)
        if (*p == '/' || *p == '\\') b = p + 1;
    return b;
}

/* "C:\x" from "C:\x\python312.dll" (into out). */
static void dir_of(const char *path, char *out, size_t size)
{
    snprintf(out, size, "%.*s", (int)(base_name(path) - path - (base_name(path) > path)), path);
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

/* Load `dir`\python3.dll by full path (the forwarder the layer imports): 0, or -1 (err set). */
static int load_forwarder(const char *dir, const char *source, char *err, size_t err_size)
{
    char path[PATH_BYTES + 16];
    snprintf(path, sizeof path, "%s\\python3.dll", dir);
    wchar_t *w = wide(path);
    HMODULE h = w ? LoadLibraryExW(w, NULL, LOAD_WITH_ALTERED_SEARCH_PATH) : NULL;
    free(w);
    if (!h) {
        snprintf(err, err_size, "%s: opening %s (the stable-ABI forwarder the FMU's layer "
                 "imports) failed: %s", source, path, last_error());
        return -1;
    }
    return 0;
}

/* ---- (a) an interpreter already in the process -------------------------------------------- */

/* The first python3XY.dll (XY >= 10; not python3.dll) loaded in this process, or NULL. */
static HMODULE loaded_python_dll(char *path, size_t path_size)
{
    HMODULE modules[1024];
    DWORD needed = 0;
    if (!EnumProcessModules(GetCurrentProcess(), modules, sizeof modules, &needed)) return NULL;
    size_t count = needed / sizeof modules[0];
    for (size_t i = 0; i < count && i < 1024; i++) {
        wchar_t w[MAX_PATH * 4];
        if (!GetModuleFileNameW(modules[i], w, MAX_PATH * 4)) continue;
        utf8(w, path, path_size);
        const char *b = base_name(path);
        int minor = 0;
        char rest[8] = "";
        if (_strnicmp(b, "python3", 7) == 0 && sscanf(b + 7, "%d%7s", &minor, rest) == 2
            && minor >= 1 && _stricmp(rest, ".dll") == 0)
            return modules[i];
    }
    path[0] = '\0';
    return NULL;
}

static int from_process(Text *tried, Text *note, char *err, size_t err_size)
{
    char lib[PATH_BYTES];
    HMODULE h = loaded_python_dll(lib, sizeof lib);
    FARPROC is_init = h ? GetProcAddress(h, "Py_IsInitialized") : NULL;
    FARPROC get_version = h ? GetProcAddress(h, "Py_GetVersion") : NULL;
    if (!is_init || !get_version) {
        add(tried, "  (a) an interpreter in this process: none\n");
        return 0;
    }
    const char *version = ((get_version_fn)(void (*)(void))get_version)();
    char why[300];
    if (findpython_supported(version, why, sizeof why) != 0) {
        snprintf(err, err_size, "this process already runs a Python that the FMU cannot use: %s "
                 "(Py_GetVersion: %.60s)", why, version);
        return -1;
    }
    if (!((is_initialized_fn)(void (*)(void))is_init)()) {
        snprintf(err, err_size, "a Python DLL (%s) is loaded in this process but not initialized; "
                 "the FMU starts no second one beside it", lib);
        return -1;
    }
    char dir[PATH_BYTES];
    dir_of(lib, dir, sizeof dir);
    if (load_forwarder(dir, "the host's Python", err, err_size) != 0) return -1;
    add(note, "the interpreter of the host process (Python %.20s, %s)", version, lib);
    return 1;
}

/* ---- asking a python.exe about itself ----------------------------------------------------- */

typedef struct {
    int minor, gil_disabled;
    char version[32], library[PATH_BYTES], executable[PATH_BYTES];
} Candidate;

/* One line, no double quote (it is one quoted argument of the command line); the paths are
 * written as UTF-8 whatever the console's code page. */
static const char ASK_SCRIPT[] =
    "import sys, sysconfig; v = sysconfig.get_config_var; "
    "h = getattr(sys, 'dllhandle', 0); "
    "import _winapi; d = _winapi.GetModuleFileName(h) if h else ''; "
    "t = 'FOILCOSIM\\t%d.%d\\t%s\\t%s\\t%s\\n' % (sys.version_info[0], sys.version_info[1], "
    "v('Py_GIL_DISABLED') or 0, d, sys.executable); "
    "sys.stdout.buffer.write(t.encode('utf-8'))";

/* Run `exe -c ASK_SCRIPT` (stdout and stderr into one pipe, 30 s at most); its output in out. */
static int run_python(const char *exe, char *out, size_t out_size, char *why, size_t why_size)
{
    SECURITY_ATTRIBUTES sa = {sizeof sa, NULL, TRUE};
    HANDLE rd, wr;
    if (!CreatePipe(&rd, &wr, &sa, 0)) {
        snprintf(why, why_size, "CreatePipe: %s", last_error());
        return -1;
    }
    SetHandleInformation(rd, HANDLE_FLAG_INHERIT, 0);
    HANDLE nul = CreateFileW(L"NUL", GENERIC_READ, FILE_SHARE_READ | FILE_SHARE_WRITE, &sa,
                             OPEN_EXISTING, 0, NULL);
    STARTUPINFOW si;
    memset(&si, 0, sizeof si);
    si.cb = sizeof si;
    si.dwFlags = STARTF_USESTDHANDLES;
    si.hStdInput = nul;
    si.hStdOutput = wr;
    si.hStdError = wr;
    PROCESS_INFORMATION pi;
    size_t cmd_size = strlen(exe) + sizeof ASK_SCRIPT + 16;
    char *cmd = malloc(cmd_size);
    if (cmd) snprintf(cmd, cmd_size, "\"%s\" -c \"%s\"", exe, ASK_SCRIPT);
    wchar_t *wexe = wide(exe), *wcmd = cmd ? wide(cmd) : NULL;
    BOOL started = wexe && wcmd && CreateProcessW(wexe, wcmd, NULL, NULL, TRUE,
                                                   CREATE_NO_WINDOW, NULL, NULL, &si, &pi);
    if (!started) snprintf(why, why_size, "cannot run it: %s", last_error());
    free(cmd);
    free(wexe);
    free(wcmd);
    CloseHandle(wr);
    if (nul != INVALID_HANDLE_VALUE) CloseHandle(nul);
    if (!started) {
        CloseHandle(rd);
        return -1;
    }
    size_t used = 0;
    ULONGLONG start = GetTickCount64();
    int timed_out = 0;
    for (;;) {
        DWORD avail = 0, n = 0;
        if (!PeekNamedPipe(rd, NULL, 0, NULL, &avail, NULL)) break; /* closed: child done */
        if (avail > 0) {
            DWORD room = (DWORD)(out_size - 1 - used);
            if (room == 0 || !ReadFile(rd, out + used, avail < room ? avail : room, &n, NULL))
                break;
            used += n;
            continue;
        }
        if (GetTickCount64() - start > ASK_TIMEOUT_MS) {
            timed_out = 1;
            break;
        }
        if (WaitForSingleObject(pi.hProcess, 20) == WAIT_OBJECT_0) {
            if (!PeekNamedPipe(rd, NULL, 0, NULL, &avail, NULL) || avail == 0) break;
        }
    }
    out[used] = '\0';
    CloseHandle(rd);
    DWORD code = 1;
    if (timed_out) {
        TerminateProcess(pi.hProcess, 1);
        snprintf(why, why_size, "it did not answer within %d s", ASK_TIMEOUT_MS / 1000);
    } else {
        WaitForSingleObject(pi.hProcess, ASK_TIMEOUT_MS);
        GetExitCodeProcess(pi.hProcess, &code);
        if (code != 0) {
            out[strcspn(out, "\r\n")] = '\0';
            snprintf(why, why_size, "`%s -c ...` failed (exit code %lu): %.200s", exe,
                     (unsigned long)code, out);
        }
    }
    CloseHandle(pi.hProcess);
    CloseHandle(pi.hThread);
    return (!timed_out && code == 0) ? 0 : -1;
}

static int is_file(const char *path)
{
    wchar_t *w = wide(path);
    DWORD attributes = w ? GetFileAttributesW(w) : INVALID_FILE_ATTRIBUTES;
    free(w);
    return attributes != INVALID_FILE_ATTRIBUTES && !(attributes & FILE_ATTRIBUTE_DIRECTORY);
}

static int ask_python(const char *exe, Candidate *c, char *why, size_t why_size)
{
    if (!is_file(exe)) {
        snprintf(why, why_size, "%s is not an executable file", exe);
        return -1;
    }
    char out[16384];
    if (run_python(exe, out, sizeof out, why, why_size) != 0) return -1;
    char *line = strstr(out, "FOILCOSIM\t");
    char *field[4] = {0};
    char *p = line ? line + strlen("FOILCOSIM\t") : NULL;
    for (int i = 0; p && i < 4; i++) { /* version, Py_GIL_DISABLED, python3XY.dll, executable */
        field[i] = p;
        p = i < 3 ? strchr(p, '\t') : p + strcspn(p, "\r\n");
        if (p && i == 3) *p = '\0';
        else if (p) *p++ = '\0';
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
        snprintf(why, why_size, "%s (Python %s) runs without a python3%d.dll (sys.dllhandle "
                 "is 0): use a standard CPython build", exe, c->version, c->minor);
        return -1;
    }
    return 0;
}

/* A path as $FOILCOSIM_PYTHON or the hint gives it: python.exe, or a python3XY.dll whose
 * python.exe lies beside it. */
static int ask_named(const char *path, Candidate *c, char *why, size_t why_size)
{
    const char *base = base_name(path);
    size_t len = strlen(base);
    if (_strnicmp(base, "python3", 7) == 0 && len > 4 && _stricmp(base + len - 4, ".dll") == 0) {
        char dir[PATH_BYTES], exe[PATH_BYTES + 16];
        dir_of(path, dir, sizeof dir);
        snprintf(exe, sizeof exe, "%s\\python.exe", dir[0] ? dir : ".");
        if (!is_file(exe)) {
            snprintf(why, why_size, "%.600s is a Python DLL, but %.600s (its python, asked for "
                     "its paths) does not exist: name the python executable instead", path, exe);
            return -1;
        }
        return ask_python(exe, c, why, why_size);
    }
    return ask_python(path, c, why, why_size);
}

/* A UTF-8 copy of an environment variable (into out, 32768 * 3 bytes hold any): 1 when set and
 * not empty. */
static int env(const wchar_t *name, char *out, size_t size)
{
    static wchar_t w[32768];
    DWORD n = GetEnvironmentVariableW(name, w, 32768);
    if (n == 0 || n >= 32768) return 0;
    utf8(w, out, size);
    return out[0] != '\0';
}

static char path_value[32768 * 3]; /* %PATH% as UTF-8, under the search's lock */

/* python.exe, then python3.exe, in each folder of %PATH%: 1 found (path in exe), 0 not. */
static int python_on_path(char *exe, size_t exe_size)
{
    if (!env(L"PATH", path_value, sizeof path_value)) return 0;
    const char *p = path_value;
    while (*p) {
        size_t len = strcspn(p, ";");
        for (int i = 0; len > 0 && i < 2; i++) {
            snprintf(exe, exe_size, "%.*s\\%s", (int)len, p, i ? "python3.exe" : "python.exe");
            if (is_file(exe)) return 1;
        }
        p += len + (p[len] ? 1 : 0);
    }
    return 0;
}

/* ---- starting the interpreter ------------------------------------------------------------- */

static int start(const Candidate *c, const char *source, Text *note, char *err, size_t err_size)
{
    wchar_t *w = wide(c->library);
    HMODULE h = w ? LoadLibraryExW(w, NULL, LOAD_WITH_ALTERED_SEARCH_PATH) : NULL;
    free(w);
    if (!h) {
        snprintf(err, err_size, "%s: opening %s failed: %s", source, c->library, last_error());
        return -1;
    }
    char dir[PATH_BYTES];
    dir_of(c->library, dir, sizeof dir);
    if (load_forwarder(dir, source, err, err_size) != 0) return -1;
    get_version_fn get_version = (get_version_fn)(void (*)(void))GetProcAddress(h, "Py_GetVersion");
    is_initialized_fn is_init =
        (is_initialized_fn)(void (*)(void))GetProcAddress(h, "Py_IsInitialized");
    set_program_name_fn set_name =
        (set_program_name_fn)(void (*)(void))GetProcAddress(h, "Py_SetProgramName");
    initialize_ex_fn initialize =
        (initialize_ex_fn)(void (*)(void))GetProcAddress(h, "Py_InitializeEx");
    save_thread_fn save_thread =
        (save_thread_fn)(void (*)(void))GetProcAddress(h, "PyEval_SaveThread");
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
    wchar_t *program = wide(c->executable);
    if (!program) {
        snprintf(err, err_size, "%s: cannot decode the path %s", source, c->executable);
        return -1;
    }
    set_name(program);
    initialize(0); /* 0: no signal handlers, the host keeps Ctrl-C */
    if (!is_init()) {
        snprintf(err, err_size, "%s: starting Python %s from %s failed", source, c->version,
                 c->library);
        return -1;
    }
    save_thread(); /* release the GIL: every FMI call takes it with PyGILState_Ensure */
    add(note, "interpreter started by the FMU: Python %s of %s (%s), %s", c->version,
        c->executable, source, c->library);
    return 0;
}

/* ---- the search ----------------------------------------------------------------------------- */

static void how_to(Text *t)
{
    add(t, "Point the FMU at a Python: set FOILCOSIM_PYTHON=C:\\path\\to\\python.exe (an "
        "executable, or its python3XY.dll), or run `foilcosim deploy THIS.fmu --python "
        "C:\\path\\to\\python.exe`, or put a python.exe on PATH (an activated virtual "
        "environment). It needs CPython 3.%d or newer (64-bit) and the packages listed in the "
        "FMU's resources/requirements.txt.", MIN_MINOR);
}

static void read_hint(const char *resources_dir, char *hint, size_t hint_size, char *file,
                      size_t file_size)
{
    hint[0] = '\0';
    snprintf(file, file_size, "%s/foilcosim-python.txt", resources_dir ? resources_dir : ".");
    wchar_t *w = resources_dir ? wide(file) : NULL;
    FILE *f = w ? _wfopen(w, L"r") : NULL;
    free(w);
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
    static Candidate c;
    static char named[PATH_BYTES], hint[PATH_BYTES], hint_file[PATH_BYTES + 32], exe[PATH_BYTES];
    char why[1500] = "";
    read_hint(resources_dir, hint, sizeof hint, hint_file, sizeof hint_file);
    if (env(L"FOILCOSIM_PYTHON", named, sizeof named)) {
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
            return start(&c, "python.exe on PATH", note, err->buf, err->size);
        add(&tried, "  (d) python.exe on PATH: %s\n", why);
    } else {
        if (!env(L"PATH", path_value, sizeof path_value))
            snprintf(path_value, sizeof path_value, "(unset)");
        add(&tried, "  (d) python.exe or python3.exe on PATH: not found (PATH=%.300s)\n",
            path_value);
    }
    add(err, "no usable Python found; looked in this order:\n%s", tried_buf);
    how_to(err);
    return -1;
}

int findpython_ready(const char *resources_dir, char *err, size_t err_size, char *note,
                     size_t note_size)
{
    AcquireSRWLockExclusive(&lock);
    int rc = 0;
    if (!ready) {
        Text e = {err, err_size}, n = {ready_note, sizeof ready_note};
        err[0] = ready_note[0] = '\0';
        rc = search(resources_dir, &e, &n);
        ready = (rc == 0);
    }
    if (note && note_size) snprintf(note, note_size, "%s", ready_note);
    ReleaseSRWLockExclusive(&lock);
    return rc;
}
