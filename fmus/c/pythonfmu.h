/*
 * pythonfmu.h: the pieces of the pythonfmu kind's back end (Linux only:
 * pythonfmu 0.7 ships its binary for linux64, and only that is tested).
 *
 *   pythonfmu_backend.c  forwards the checked calls to pythonfmu's binary,
 *                        renamed <id>_pythonfmu.so beside this library, and
 *                        translates its statuses (it can only answer fmi2OK,
 *                        fmi2Discard or fmi2Fatal, and logs errors as text);
 *   python_loader.c      in a process without Python (a native FMI host)
 *                        loads libpython and sets PYTHONHOME first, since
 *                        pythonfmu's binary does not link libpython;
 *   exit_cleanup.c       runs pythonfmu's interpreter clean-up when the last
 *                        instance of a Python host is freed, before a bug of
 *                        its exit-time destructor can corrupt the heap.
 */

#ifndef HOVERFMU_PYTHONFMU_H
#define HOVERFMU_PYTHONFMU_H

#include <stddef.h>
#include "visibility.h"

/* Path of this library with its last `levels` components dropped (0: only
   ".so"), followed by tail; 0 and the reason in out on failure. */
HV_INTERNAL int hv_path_beside(char *out, size_t size, int levels, const char *tail);

/* Make Python available to pythonfmu's binary; 0 and the reason on failure.
   Sets *host_python when the process had its own interpreter. */
HV_INTERNAL int hv_prepare_python(int *host_python, char *why, size_t size);

/* After the real binary is loaded: remember its clean-up function. */
HV_INTERNAL void hv_exit_cleanup_init(void *real_library, int host_python);
/* An instance was created (+1) or freed (-1); fatal: it ended in fmi2Fatal. */
HV_INTERNAL void hv_count_instance(int change, int fatal);

#endif
