/*
 * exit_cleanup.c: the exit-time clean-up of pythonfmu 0.7 (see pythonfmu.h).
 *
 * pythonfmu's binary cannot be unloaded (its C++ "unique" symbols make it
 * NODELETE), so its clean-up runs from exit(): the static shared_ptr holding
 * its PyState is destroyed first, then its ELF destructor assigns nullptr to
 * that destroyed shared_ptr and releases the PyState a second time, which
 * corrupts the heap (seen as aborts at the exit of Python hosts, and under
 * valgrind as a use after free in finalizePythonInterpreter).  When the last
 * instance of a Python host is freed, we call that clean-up ourselves, while
 * the shared_ptr is alive; the exit-time call then finds it empty, and
 * pythonfmu makes a new PyState at the next fmi2Instantiate.  A Python host
 * that exits with live instances gets the same clean-up from an exit handler
 * of ours: registered after pythonfmu's binary was loaded (and so after its
 * static destructor was), it runs before that destructor.  A native host
 * keeps its interpreter (finalizing it would end Python for the process),
 * and nothing is touched after an fmi2Fatal.
 */

#define _GNU_SOURCE

#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "pythonfmu.h"

static void (*finalize)(void);
static int in_python_host = 0;
static int live = 0;
static int poisoned = 0; /* an instance went fatal */

/* At exit (or when this library is unloaded) with instances still live.  No
   lock: a thread stopped inside an FMI call while holding it must not make the
   exit hang, and what is read here no longer changes. */
static void exit_with_live_instances(void)
{
    if (live > 0 && in_python_host && !poisoned && finalize != NULL) {
        finalize();
        live = 0;
    }
}

void hv_exit_cleanup_init(void *real_library, int host_python)
{
    void *address = dlsym(real_library, "finalizePythonInterpreter");

    memcpy(&finalize, &address, sizeof address); /* POSIX: object and function pointers have one size */
    in_python_host = host_python;
    if (host_python)
        atexit(exit_with_live_instances);
}

void hv_count_instance(int change, int fatal)
{
    hv_lock();
    live += change;
    poisoned = poisoned || fatal;
    if (live == 0 && in_python_host && !poisoned && finalize != NULL)
        finalize();
    hv_unlock();
}
