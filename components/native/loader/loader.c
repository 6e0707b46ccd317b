/* loader.c: the FMU's binary (binaries/linux64/<modelIdentifier>.so, binaries/win64/<...>.dll).
 *
 * It has no Python symbols and links no libpython, so any host dlopens it. The first
 * fmi2Instantiate finds or starts CPython (findpython.h: the process's interpreter,
 * $FOILCOSIM_PYTHON, the deploy hint, python3 on PATH), then dlopens the FMI layer beside this
 * file, `foilcosim-fmi2.abi3.so` (the .c files of components/native, on CPython's stable ABI, its FMI
 * functions prefixed `foilcosim_`), RTLD_LOCAL, and binds it to this FMU (its binary path, which
 * names the model and locates resources/). Every FMI call then goes straight to the layer's
 * function. When no usable Python is found, fmi2Instantiate logs why through the host's logger
 * (fmi2Error, category logError) and returns NULL; every other call on a NULL instance returns
 * fmi2Error, as the FMI standard asks.
 * On Windows the same with LoadLibraryEx/GetProcAddress: the layer is `foilcosim-fmi2.abi3.dll`
 * beside this DLL, and findpython_win.c finds the Python.
 */
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#define LAYER_FILE "foilcosim-fmi2.abi3.dll"
#define EXPORT __declspec(dllexport)
#define IS_SEP(ch) ((ch) == '/' || (ch) == '\\')
static SRWLOCK lock = SRWLOCK_INIT;
#define LOCK() AcquireSRWLockExclusive(&lock)
#define UNLOCK() ReleaseSRWLockExclusive(&lock)
#else
#include <dlfcn.h>
#include <pthread.h>
#define LAYER_FILE "foilcosim-fmi2.abi3.so"
#define EXPORT __attribute__((visibility("default")))
#define IS_SEP(ch) ((ch) == '/')
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
#define LOCK() pthread_mutex_lock(&lock)
#define UNLOCK() pthread_mutex_unlock(&lock)
#endif

#include "fileuri.h"
#include "findpython.h"
#include "fmi2Functions.h"

/* Every FMI 2.0 function the layer implements, beside fmi2Instantiate/fmi2GetTypesPlatform/
 * fmi2GetVersion: X(name, parameter list, argument list). */
#define FORWARDED(X)                                                                            \
    X(SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]),    \
      (c, on, n, cat))                                                                          \
    X(SetupExperiment, (fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start, \
                        fmi2Boolean stop_defined, fmi2Real stop),                               \
      (c, tol_defined, tol, start, stop_defined, stop))                                         \
    X(EnterInitializationMode, (fmi2Component c), (c))                                          \
    X(ExitInitializationMode, (fmi2Component c), (c))                                           \
    X(Terminate, (fmi2Component c), (c))                                                        \
    X(Reset, (fmi2Component c), (c))                                                            \
    X(GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),        \
      (c, vr, n, v))                                                                            \
    X(GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),  \
      (c, vr, n, v))                                                                            \
    X(GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),  \
      (c, vr, n, v))                                                                            \
    X(GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),    \
      (c, vr, n, v))                                                                            \
    X(SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),  \
      (c, vr, n, v))                                                                            \
    X(SetInteger,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),       \
      (c, vr, n, v))                                                                            \
    X(SetBoolean,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),       \
      (c, vr, n, v))                                                                            \
    X(SetString,                                                                                \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),        \
      (c, vr, n, v))                                                                            \
    X(GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))                                  \
    X(SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))                                   \
    X(FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))                                 \
    X(SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))   \
    X(SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size),          \
      (c, s, b, size))                                                                          \
    X(DeSerializeFMUstate,                                                                      \
      (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s), (c, b, size, s))    \
    X(GetDirectionalDerivative,                                                                 \
      (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference k[],  \
       size_t nk, const fmi2Real dk[], fmi2Real du[]),                                          \
      (c, u, nu, k, nk, dk, du))                                                                \
    X(SetRealInputDerivatives,                                                                  \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],     \
       const fmi2Real v[]),                                                                     \
      (c, vr, n, order, v))                                                                     \
    X(GetRealOutputDerivatives,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],     \
       fmi2Real v[]),                                                                           \
      (c, vr, n, order, v))                                                                     \
    X(DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior),                  \
      (c, t, h, no_prior))                                                                      \
    X(CancelStep, (fmi2Component c), (c))                                                       \
    X(GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))           \
    X(GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))         \
    X(GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))   \
    X(GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))   \
    X(GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))

typedef void layer_bind_fn(const char *binary_path, const char *python_note);

static struct {
    int loaded;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
#define FIELD(name, params, args) fmi2##name##TYPE *name;
    FORWARDED(FIELD)
#undef FIELD
} layer;

/* The last path separator in path, or NULL. */
static const char *last_sep(const char *path)
{
    const char *last = NULL;
    for (; path && *path; path++)
        if (IS_SEP(*path)) last = path;
    return last;
}

#ifdef _WIN32
/* This DLL's own path (UTF-8), malloc'ed, or NULL. */
static char *own_path(void)
{
    HMODULE self;
    wchar_t w[32768];
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS |
                                GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)(void *)&own_path, &self))
        return NULL;
    DWORD n = GetModuleFileNameW(self, w, 32768);
    if (n == 0 || n >= 32768) return NULL;
    int size = WideCharToMultiByte(CP_UTF8, 0, w, -1, NULL, 0, NULL, NULL);
    char *out = size > 0 ? malloc((size_t)size) : NULL;
    if (out) WideCharToMultiByte(CP_UTF8, 0, w, -1, out, size, NULL, NULL);
    return out;
}

/* The layer, opened by its full path (its own imports searched from its folder first). */
static void *open_layer(const char *path, char *why, size_t why_size)
{
    int n = MultiByteToWideChar(CP_UTF8, 0, path, -1, NULL, 0);
    wchar_t *w = n > 0 ? malloc((size_t)n * sizeof *w) : NULL;
    if (w) MultiByteToWideChar(CP_UTF8, 0, path, -1, w, n);
    HMODULE h = w ? LoadLibraryExW(w, NULL, LOAD_WITH_ALTERED_SEARCH_PATH) : NULL;
    free(w);
    if (!h) snprintf(why, why_size, "%s: Windows error %lu", path, (unsigned long)GetLastError());
    return (void *)h;
}
#define LAYER_SYMBOL(h, name) ((void *)GetProcAddress((HMODULE)(h), name))
#else
/* This library's own path (where the host extracted the FMU), malloc'ed, or NULL. */
static char *own_path(void)
{
    Dl_info info;
    if (!dladdr((void *)&own_path, &info) || !info.dli_fname) return NULL;
    return realpath(info.dli_fname, NULL);
}

static void *open_layer(const char *path, char *why, size_t why_size)
{
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!h) snprintf(why, why_size, "%s", dlerror());
    return h;
}
#define LAYER_SYMBOL(h, name) dlsym(h, name)
#endif

/* "HydrofoilPlant" from ".../binaries/linux64/HydrofoilPlant.so" (into out). */
static void model_of(const char *path, char *out, size_t size)
{
    const char *base = last_sep(path);
    base = base ? base + 1 : (path ? path : "FMU");
    snprintf(out, size, "%s", base);
    char *dot = strrchr(out, '.');
    if (dot) *dot = '\0';
}

/* Open the layer beside this file and resolve every function: 0, or -1 with why in err. */
static int load_layer(const char *self, const char *note, char *err, size_t err_size)
{
    char path[4400], why[4600];
    const char *slash = last_sep(self);
    snprintf(path, sizeof path, "%.*s%c" LAYER_FILE, slash ? (int)(slash - self) : 1,
             slash ? self : ".", slash ? *slash : '/');
    void *h = open_layer(path, why, sizeof why);
    if (!h) {
        snprintf(err, err_size, "loading the FMI layer failed: %s", why);
        return -1;
    }
    layer_bind_fn *bind = (layer_bind_fn *)LAYER_SYMBOL(h, "foilcosim_layer_bind");
    layer.Instantiate = (fmi2InstantiateTYPE *)LAYER_SYMBOL(h, "foilcosim_fmi2Instantiate");
    layer.FreeInstance = (fmi2FreeInstanceTYPE *)LAYER_SYMBOL(h, "foilcosim_fmi2FreeInstance");
    int missing = !bind || !layer.Instantiate || !layer.FreeInstance;
#define RESOLVE(name, params, args)                                                             \
    layer.name = (fmi2##name##TYPE *)LAYER_SYMBOL(h, "foilcosim_fmi2" #name);                   \
    missing |= !layer.name;
    FORWARDED(RESOLVE)
#undef RESOLVE
    if (missing) {
        snprintf(err, err_size, "%s lacks an FMI function (a layer of another build?)", path);
        return -1;
    }
    bind(self, note);
    return 0;
}

static void log_error(const fmi2CallbackFunctions *functions, fmi2String name, const char *model,
                      const char *text)
{
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, name ? name : model, fmi2Error,
                          "logError", "%s: fmi2Instantiate: %s", model, text);
    else
        fprintf(stderr, "%s: fmi2Instantiate: %s\n", model, text);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    LOCK();
    static char err[8192];
    int ok = layer.loaded;
    char *self = NULL;
    if (!ok) {
        self = own_path();
        char model[256], note[2048];
        model_of(self, model, sizeof model);
        char *resources = foil_file_uri_path(fmuResourceLocation);
        ok = findpython_ready(resources, err, sizeof err, note, sizeof note) == 0 && self &&
             load_layer(self, note, err, sizeof err) == 0;
        free(resources);
        if (!ok) log_error(functions, instanceName, model, self ? err : "cannot locate itself");
        layer.loaded = ok;
    }
    UNLOCK();
    free(self);
    if (!ok) return NULL;
    return layer.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                             visible, loggingOn);
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c && layer.loaded) layer.FreeInstance(c);
}

EXPORT const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
EXPORT const char *fmi2GetVersion(void) { return fmi2Version; }

#define DEFINE(name, params, args)                                                              \
    EXPORT fmi2Status fmi2##name params                                                         \
    {                                                                                           \
        return (c && layer.loaded) ? layer.name args : fmi2Error;                               \
    }
FORWARDED(DEFINE)
#undef DEFINE

/* `foilcosim deploy`'s check of a Python (findpython.h, findpython_check_named): exactly what
 * fmi2Instantiate asks of a Python named by FOILCOSIM_PYTHON or the deploy hint. */
EXPORT int foilcosim_check_python(const char *path, char *answer, size_t answer_size, char *why,
                                  size_t why_size)
{
    return findpython_check_named(path, answer, answer_size, why, why_size);
}

/* Identification for tests and `strings`: which binary this is. */
EXPORT const char *foilcosim_native_layer(void)
{
    return "foilcosim FMI 2.0 loader: finds CPython 3.10+ and loads " LAYER_FILE;
}
