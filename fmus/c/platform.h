/*
 * platform.h: the one service of the operating system the front uses, a
 * process-wide lock, with an implementation for POSIX and one for Windows
 * (platform.c).  The pythonfmu kind's Linux-only files use POSIX directly.
 */

#ifndef HOVERFMU_PLATFORM_H
#define HOVERFMU_PLATFORM_H

#include <stddef.h>
#include "visibility.h"

/* One process-wide lock (statically initialized, so usable from the first call). */
HV_INTERNAL void hv_lock(void);
HV_INTERNAL void hv_unlock(void);

#endif
