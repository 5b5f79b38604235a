/*
 * platform.c: the process-wide lock (see platform.h), for POSIX and Windows.
 */

#ifndef _WIN32
#define _POSIX_C_SOURCE 200809L
#endif

#include "platform.h"

#ifdef _WIN32

#include <windows.h>

static SRWLOCK lock = SRWLOCK_INIT;

void hv_lock(void) { AcquireSRWLockExclusive(&lock); }

void hv_unlock(void) { ReleaseSRWLockExclusive(&lock); }

#else

#include <pthread.h>

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

void hv_lock(void) { pthread_mutex_lock(&lock); }

void hv_unlock(void) { pthread_mutex_unlock(&lock); }

#endif
