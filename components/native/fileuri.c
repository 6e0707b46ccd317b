/* fileuri.c: see fileuri.h. No Python: compiled into the loader and into the layer. */
#include "fileuri.h"

#include <stdlib.h>
#include <string.h>

static int hexval(char ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

char *foil_file_uri_path(const char *uri)
{
    if (!uri || strncmp(uri, "file:", 5) != 0) return NULL;
    const char *p = uri + 5;
    if (strncmp(p, "//", 2) == 0) p = strchr(p + 2, '/'); /* skip the authority ("" or localhost) */
#ifdef _WIN32
    if (p && p[0] == '/' && p[1] && p[2] == ':') p++; /* "/C:/x" -> "C:/x" */
    if (!p || !(*p == '/' || (p[0] && p[1] == ':'))) return NULL;
#else
    if (!p || *p != '/') return NULL;
#endif
    char *out = malloc(strlen(p) + 1), *q = out;
    if (!out) return NULL;
    for (; *p; p++) {
        if (*p == '%' && hexval(p[1]) >= 0 && hexval(p[2]) >= 0) {
            *q++ = (char)(hexval(p[1]) * 16 + hexval(p[2]));
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    while (q > out + 1 && q[-1] == '/') q--;
    *q = '\0';
    return out;
}
