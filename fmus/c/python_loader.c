/*
 * python_loader.c: Python for native FMI hosts (see pythonfmu.h).
 *
 * pythonfmu 0.7's Linux binary uses the Python C API but does not link
 * libpython: it expects a process that has Python already (fmpy, any Python
 * master).  A native host has none, and loading the binary would fail with
 * "undefined symbol: _Py_NoneStruct".  So, only when the process has no
 * Python (no global Py_IsInitialized):
 *   - libpython is loaded with RTLD_NOW | RTLD_GLOBAL, which resolves the
 *     binary's Python symbols and those of the extension modules the
 *     interpreter imports later (math, _struct, ...);
 *   - PYTHONHOME is set to the building interpreter's base prefix unless the
 *     user set one, so that the embedded interpreter finds its library.
 * The paths come from the FMU's resources/hoverfmu_python.txt (written by the
 * build: "libpython=PATH", "home=PATH" and "stdlib=lib/pythonX.Y", relative
 * to the home); $HOVERFMU_LIBPYTHON overrides the library, $PYTHONHOME the
 * home.  The home is checked first: with a wrong one Py_Initialize aborts the
 * whole host.  libpython is never unloaded: an interpreter cannot be unloaded
 * and loaded again safely.
 */

#define _GNU_SOURCE /* dladdr, RTLD_DEFAULT */

#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "model_interface.h"
#include "pythonfmu.h"

/* A non-exported object: dladdr on it finds this library even when another
   one exporting the same fmi2* names was loaded first (globally). */
static const char anchor = 0;

int hv_path_beside(char *out, size_t size, int levels, const char *tail)
{
    Dl_info info;
    size_t n;

    if (dladdr(&anchor, &info) == 0 || info.dli_fname == NULL) {
        snprintf(out, size, "dladdr cannot locate the FMU's binary");
        return 0;
    }
    n = strlen(info.dli_fname);
    if (levels == 0) {
        if (n < 3 || strcmp(info.dli_fname + n - 3, ".so") != 0) {
            snprintf(out, size, "unexpected path of the FMU's binary: %s", info.dli_fname);
            return 0;
        }
        n -= 3;
    }
    for (; levels > 0; levels--) {
        while (n > 0 && info.dli_fname[n - 1] != '/')
            n--;
        if (n == 0) {
            snprintf(out, size, "unexpected path of the FMU's binary: %s", info.dli_fname);
            return 0;
        }
        n--; /* the '/' too */
    }
    if (n + strlen(tail) + 1 > size) {
        snprintf(out, size, "the FMU's path is too long: %s", info.dli_fname);
        return 0;
    }
    memcpy(out, info.dli_fname, n);
    strcpy(out + n, tail);
    return 1;
}

typedef struct {
    char libpython[4096];
    char home[4096];
    char stdlib[256];
} PythonRecord;

static void set_field(char *field, size_t size, const char *value)
{
    if (strlen(value) < size)
        strcpy(field, value);
}

/* Read the "key=value" lines of the record; absent keys stay empty. */
static void read_record(PythonRecord *record)
{
    char path[4096], line[4200];
    FILE *file;

    memset(record, 0, sizeof *record);
    if (!hv_path_beside(path, sizeof path, 3, "/" HV_PYTHON_RECORD))
        return;
    file = fopen(path, "r");
    if (file == NULL)
        return;
    while (fgets(line, sizeof line, file) != NULL) {
        char *value = strchr(line, '=');

        if (line[0] == '#' || value == NULL)
            continue;
        *value++ = '\0';
        value[strcspn(value, "\r\n")] = '\0';
        if (strcmp(line, "libpython") == 0)
            set_field(record->libpython, sizeof record->libpython, value);
        else if (strcmp(line, "home") == 0)
            set_field(record->home, sizeof record->home, value);
        else if (strcmp(line, "stdlib") == 0)
            set_field(record->stdlib, sizeof record->stdlib, value);
    }
    fclose(file);
}

/* The interpreter will find its standard library under home (PYTHONHOME may
   be "prefix:exec_prefix"); else 0 and the reason. */
static int check_home(const char *home, const char *stdlib, char *why, size_t size)
{
    char probe[8500];
    size_t prefix = strcspn(home, ":");

    if (stdlib[0] == '\0')
        return 1; /* nothing recorded to check against */
    snprintf(probe, sizeof probe, "%.*s/%s/os.py", (int)prefix, home, stdlib);
    if (access(probe, R_OK) == 0)
        return 1;
    snprintf(why, size, "Python home %s has no %s/os.py (the embedded interpreter would abort the process): "
             "set PYTHONHOME to an installation of the FMU's Python version", home, stdlib);
    return 0;
}

int hv_prepare_python(int *host_python, char *why, size_t size)
{
    static PythonRecord record; /* large: not on the host's stack */
    const char *library = getenv("HOVERFMU_LIBPYTHON"), *home = getenv("PYTHONHOME");

    *host_python = dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL;
    if (*host_python)
        return 1; /* a Python process: its interpreter is used */
    read_record(&record);
    if (library == NULL || library[0] == '\0')
        library = record.libpython;
    if (home == NULL || home[0] == '\0')
        home = record.home;
    if (library[0] == '\0') {
        snprintf(why, size, "this process has no Python, and no libpython is recorded in " HV_PYTHON_RECORD
                 " or given in HOVERFMU_LIBPYTHON (the FMU was built without native-host support: "
                 "load it from a Python host, or use the native kind of the FMU)");
        return 0;
    }
    if (home[0] != '\0' && !check_home(home, record.stdlib, why, size))
        return 0;
    if (dlopen(library, RTLD_NOW | RTLD_GLOBAL) == NULL) {
        const char *error = dlerror();
        snprintf(why, size, "this process has no Python and loading libpython failed: %s "
                 "(set HOVERFMU_LIBPYTHON to a libpython of the FMU's Python version)",
                 error != NULL ? error : library);
        return 0;
    }
    if (home == record.home && home[0] != '\0' && setenv("PYTHONHOME", home, 1) != 0) {
        snprintf(why, size, "cannot set PYTHONHOME: %s", strerror(errno));
        return 0;
    }
    return 1;
}
