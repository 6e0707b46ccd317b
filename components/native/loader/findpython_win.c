/* findpython_win.c: the win64 means of the search in findpython.c (findpython_platform.h):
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
#include "findpython_platform.h"

#include <windows.h>
#include <psapi.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#define PATH_BYTES FP_PATH_BYTES
#define ASK_TIMEOUT_MS FP_ASK_TIMEOUT_MS

const char FP_PYTHON_ON_PATH[] = "python.exe or python3.exe";
const char FP_EXAMPLE_PYTHON[] = "C:\\path\\to\\python.exe";
const char FP_LIBRARY_KIND[] = "python3XY.dll";
const char FP_NEEDS[] = "CPython 3.10 or newer (64-bit)";
const char FP_LIBRARY_NOUN[] = "Python DLL";


static SRWLOCK lock = SRWLOCK_INIT;

void fp_lock(void) { AcquireSRWLockExclusive(&lock); }
void fp_unlock(void) { ReleaseSRWLockExclusive(&lock); }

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

int fp_process_python(char *lib, size_t lib_size, char *how, size_t how_size, void **is_init,
                      void **get_version)
{
    HMODULE h = loaded_python_dll(lib, lib_size);
    *is_init = h ? (void *)(void (*)(void))GetProcAddress(h, "Py_IsInitialized") : NULL;
    *get_version = h ? (void *)(void (*)(void))GetProcAddress(h, "Py_GetVersion") : NULL;
    snprintf(how, how_size, "%s", lib);
    return *is_init && *get_version;
}

int fp_adopt_process_python(const char *lib, char *err, size_t err_size)
{
    char dir[PATH_BYTES];
    dir_of(lib, dir, sizeof dir);
    return load_forwarder(dir, "the host's Python", err, err_size);
}

/* ---- asking a python.exe about itself ----------------------------------------------------- */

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
int fp_run_python(const char *exe, char *out, size_t out_size, char *why, size_t why_size)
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

int fp_is_executable(const char *path)
{
    wchar_t *w = wide(path);
    DWORD attributes = w ? GetFileAttributesW(w) : INVALID_FILE_ATTRIBUTES;
    free(w);
    return attributes != INVALID_FILE_ATTRIBUTES && !(attributes & FILE_ATTRIBUTE_DIRECTORY);
}

/* A python3XY.dll path: its python.exe lies beside it. */
int fp_library_python(const char *path, char *exe, size_t exe_size, char *why, size_t why_size)
{
    const char *base = base_name(path);
    size_t len = strlen(base);
    if (_strnicmp(base, "python3", 7) != 0 || len <= 4 || _stricmp(base + len - 4, ".dll") != 0)
        return 0;
    char dir[PATH_BYTES];
    dir_of(path, dir, sizeof dir);
    snprintf(exe, exe_size, "%s\\python.exe", dir[0] ? dir : ".");
    if (fp_is_executable(exe)) return 1;
    snprintf(why, why_size, "%.600s is a Python DLL, but %.600s (its python, asked for its "
             "paths) does not exist: name the python executable instead", path, exe);
    return -1;
}

/* A UTF-8 copy of an environment variable (into out, 32768 * 3 bytes hold any): 1 when set and
 * not empty. */
int fp_getenv(const char *name, char *out, size_t size)
{
    static wchar_t w[32768];
    wchar_t *wname = wide(name);
    DWORD n = wname ? GetEnvironmentVariableW(wname, w, 32768) : 0;
    free(wname);
    if (n == 0 || n >= 32768) return 0;
    utf8(w, out, size);
    return out[0] != '\0';
}

FILE *fp_open_text(const char *path)
{
    wchar_t *w = wide(path);
    FILE *f = w ? _wfopen(w, L"r") : NULL;
    free(w);
    return f;
}

static char path_value[32768 * 3]; /* %PATH% as UTF-8, under the search's lock */

/* python.exe, then python3.exe, in each folder of %PATH%: 1 found (path in exe), 0 not. */
int fp_python_on_path(char *exe, size_t exe_size, char *searched, size_t searched_size)
{
    if (!fp_getenv("PATH", path_value, sizeof path_value)) {
        snprintf(searched, searched_size, "(unset)");
        return 0;
    }
    snprintf(searched, searched_size, "%s", path_value);
    const char *p = path_value;
    while (*p) {
        size_t len = strcspn(p, ";");
        for (int i = 0; len > 0 && i < 2; i++) {
            snprintf(exe, exe_size, "%.*s\\%s", (int)len, p, i ? "python3.exe" : "python.exe");
            if (fp_is_executable(exe)) return 1;
        }
        p += len + (p[len] ? 1 : 0);
    }
    return 0;
}

void fp_no_library(const Candidate *c, const char *exe, char *why, size_t why_size)
{
    snprintf(why, why_size, "%.1000s (Python %s) runs without a python3%d.dll (sys.dllhandle "
             "is 0): use a standard CPython build", exe, c->version, c->minor);
}

/* ---- starting the interpreter ------------------------------------------------------------- */

/* The DLL, then the python3.dll beside it (the stable-ABI forwarder the layer imports), both by
 * full path, so that the layer's import of "python3.dll" binds to this Python. */
void *fp_open_python(const Candidate *c, const char *source, char *err, size_t err_size)
{
    wchar_t *w = wide(c->library);
    HMODULE h = w ? LoadLibraryExW(w, NULL, LOAD_WITH_ALTERED_SEARCH_PATH) : NULL;
    free(w);
    if (!h) {
        snprintf(err, err_size, "%s: opening %s failed: %s", source, c->library, last_error());
        return NULL;
    }
    char dir[PATH_BYTES];
    dir_of(c->library, dir, sizeof dir);
    return load_forwarder(dir, source, err, err_size) == 0 ? (void *)h : NULL;
}

void *fp_symbol(void *library, const char *name)
{
    return (void *)(intptr_t)GetProcAddress((HMODULE)library, name);
}

wchar_t *fp_program_name(void *library, const char *executable)
{
    (void)library;
    return wide(executable);
}
