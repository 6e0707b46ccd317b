/* A stand-in for python312.dll (test double, no Python): the embedding calls the FMU's loader
 * makes, recording them on stdout; Py_GetVersion from $FAKE_PY_DLL_VERSION (default 3.12.7). */
#include <stdio.h>
#include <stdlib.h>
#include <wchar.h>

#define EXPORT __declspec(dllexport)

static int initialized = 0;

EXPORT const char *Py_GetVersion(void)
{
    const char *v = getenv("FAKE_PY_DLL_VERSION");
    return v && v[0] ? v : "3.12.7 (fake)";
}

EXPORT int Py_IsInitialized(void) { return initialized; }

EXPORT void Py_SetProgramName(const wchar_t *name)
{
    printf("fake python312.dll: Py_SetProgramName(%ls)\n", name);
}

EXPORT void Py_InitializeEx(int install_signals)
{
    printf("fake python312.dll: Py_InitializeEx(%d)\n", install_signals);
    initialized = 1;
}

EXPORT void *PyEval_SaveThread(void)
{
    printf("fake python312.dll: PyEval_SaveThread\n");
    return NULL;
}
