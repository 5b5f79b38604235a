/*
 * platform.h: what host.c (FMI 2.0) and host3.c (FMI 3.0) share: the
 * platform layer (open a library, look up a symbol, close it) and the
 * command line both take.  Include it first, after defining HOST_NAME (the
 * program's name in its messages).
 *
 * Linux: dlopen(RTLD_LOCAL), or RTLD_GLOBAL with the environment variable
 * HOST_RTLD_GLOBAL set, as some tools open FMUs (each FMU must then still use
 * its own internal symbols, not those of an FMU loaded before it); Windows:
 * LoadLibraryA.
 */

#ifndef HOST_PLATFORM_H
#define HOST_PLATFORM_H

#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1 /* mingw-w64: C99 printf/strtod, not msvcrt's (exact %.17g both ways) */
#include <windows.h>
#define FMI2_PLATFORM "win64"
#define FMI3_PLATFORM "x86_64-windows"
#define SUFFIX ".dll"
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#define FMI2_PLATFORM "linux64"
#if defined(__aarch64__)
#define FMI3_PLATFORM "aarch64-linux"
#else
#define FMI3_PLATFORM "x86_64-linux"
#endif
#define SUFFIX ".so"
#endif

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
typedef HMODULE Library;

static Library open_library(const char *path) { return LoadLibraryA(path); }

static void *library_symbol(Library library, const char *name)
{
    FARPROC address = GetProcAddress(library, name);
    void *object;

    memcpy(&object, &address, sizeof object); /* ISO C has no function-to-object pointer cast */
    return object;
}

static void close_library(Library library) { FreeLibrary(library); }

static void print_load_error(const char *path)
{
    fprintf(stderr, HOST_NAME ": cannot load %s: Windows error %lu\n", path, (unsigned long)GetLastError());
}
#else
typedef void *Library;

static Library open_library(const char *path)
{
    return dlopen(path, RTLD_NOW | (getenv("HOST_RTLD_GLOBAL") != NULL ? RTLD_GLOBAL : RTLD_LOCAL));
}

static void *library_symbol(Library library, const char *name) { return dlsym(library, name); }

static void close_library(Library library) { dlclose(library); }

static void print_load_error(const char *path) { fprintf(stderr, HOST_NAME ": cannot load %s: %s\n", path, dlerror()); }
#endif

/* <dir>/binaries/<platform>/<id><suffix>, opened; exit 3 when it does not load. */
static Library load_binary(const char *dir, const char *platform, const char *id)
{
    char path[4096];
    Library library;

    snprintf(path, sizeof path, "%s/binaries/%s/%s" SUFFIX, dir, platform, id);
    library = open_library(path);
    if (library == NULL) {
        print_load_error(path);
        exit(3);
    }
    return library;
}

/* The address of name in library; exit 3 when the FMU lacks it. */
static void *required_symbol(Library library, const char *id, const char *name)
{
    void *address = library_symbol(library, name);

    if (address == NULL) {
        fprintf(stderr, HOST_NAME ": %s lacks %s\n", id, name);
        exit(3);
    }
    return address;
}

/* Look up <prefix><name> and store it in the function pointer fmu->name
   (memcpy: ISO C has no cast between object and function pointers). */
#define BIND(fmu, prefix, name)                                           \
    do {                                                                  \
        void *address_ = required_symbol((fmu)->library, (fmu)->id, prefix #name); \
        memcpy(&(fmu)->name, &address_, sizeof address_);                 \
    } while (0)

/* The command line: STEP N_STEPS PLANT_DIR PLANT_ID ES_DIR ES_ID VR*9. */
typedef struct {
    double step;
    long n_steps;
    const char *plant_dir, *plant_token, *es_dir, *es_token;
    unsigned int vr[9]; /* plant z, w, bias, sin, cos; controller z, bias, sin, cos */
} Arguments;

static Arguments parse_arguments(int argc, char **argv)
{
    Arguments arguments;
    int i;

    if (argc != 16) {
        fprintf(stderr, "usage: " HOST_NAME " STEP N_STEPS PLANT_DIR PLANT_ID ES_DIR ES_ID VR*9\n");
        exit(2);
    }
    arguments.step = strtod(argv[1], NULL);
    arguments.n_steps = strtol(argv[2], NULL, 10);
    arguments.plant_dir = argv[3];
    arguments.plant_token = argv[4];
    arguments.es_dir = argv[5];
    arguments.es_token = argv[6];
    for (i = 0; i < 9; i++)
        arguments.vr[i] = (unsigned int)strtoul(argv[7 + i], NULL, 10);
    return arguments;
}

#endif
