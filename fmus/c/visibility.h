/*
 * visibility.h: HV_INTERNAL marks the declarations shared between the C files
 * of one FMU, so that a binary exports only the fmi2* functions however it is
 * compiled (our build, fmpy compile, a tool's own build from sources/).  Two
 * FMUs loaded into one symbol namespace (RTLD_GLOBAL) then keep their own
 * tables.  On Windows a DLL exports only what is declared dllexport anyway.
 */

#ifndef HOVERFMU_VISIBILITY_H
#define HOVERFMU_VISIBILITY_H

#if (defined(__GNUC__) || defined(__clang__)) && !defined(_WIN32) && !defined(__CYGWIN__)
#define HV_INTERNAL __attribute__((visibility("hidden")))
#else
#define HV_INTERNAL
#endif

#endif
