/* fileuri.h: an FMU's resource location (a file URI) as a path, for the loader and the layer. */
#ifndef FOIL_FILEURI_H
#define FOIL_FILEURI_H

/* "/x/resources" from "file:///x/resources", "file:/x/resources" or
 * "file://localhost/x/resources", with "%XX" escapes decoded and trailing '/' removed; on Windows
 * "C:/x" from "file:///C:/x". A malloc'ed string, or NULL when uri is NULL or not a file URI. */
char *foil_file_uri_path(const char *uri);

#endif
