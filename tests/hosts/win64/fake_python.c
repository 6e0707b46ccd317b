/* A stand-in for python.exe (test double, no Python): answers the loader's question as CPython
 * would, from the environment: FAKE_PY_VERSION (default 3.12), FAKE_PY_GIL_DISABLED (0),
 * FAKE_PY_DLL (default python312.dll beside this file), FAKE_PY_EXIT (0). It checks that the
 * loader's command line arrived as `python.exe -c SCRIPT` with the script intact. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>

static const char *env_or(const char *name, const char *fallback)
{
    const char *v = getenv(name);
    return v && v[0] ? v : fallback;
}

int main(int argc, char **argv)
{
    if (argc != 3 || strcmp(argv[1], "-c") != 0 || strncmp(argv[2], "import sys, sysconfig", 21)
        || !strstr(argv[2], "sys.stdout.buffer.write(t.encode('utf-8'))")) {
        printf("fake python: unexpected command line (%d arguments)\n", argc);
        return 1;
    }
    char self[MAX_PATH], dll[MAX_PATH + 32];
    GetModuleFileNameA(NULL, self, MAX_PATH);
    snprintf(dll, sizeof dll, "%.*s\\python312.dll", (int)(strrchr(self, '\\') - self), self);
    printf("some start-up noise\nFOILCOSIM\t%s\t%s\t%s\t%s\r\n", env_or("FAKE_PY_VERSION", "3.12"),
           env_or("FAKE_PY_GIL_DISABLED", "0"), env_or("FAKE_PY_DLL", dll), self);
    return atoi(env_or("FAKE_PY_EXIT", "0"));
}
