/*
 * GaussianNoise.c: the native twin of GaussianNoise.py.  The noise is
 * fmus/common/blocks.py's NormalSequence: Box-Muller on the uniform numbers
 * of Python's random.Random(seed), whose Mersenne Twister (MT19937, seeded by
 * init_by_array with the seed as one 32-bit word, random() from two 32-bit
 * draws) is reproduced here, so a seed gives the same noise in both kinds.
 */

#include <math.h>
#include <stdint.h>

#include "native.h"
#include "physics.h"

#define N 624
#define M 397

typedef struct {
    uint32_t mt[N];
    int index;
    double pair[2];
    int pending;  /* values of pair not yet used (0 to 2) */
    double value; /* n_k */
} NoiseState;

const size_t hv_model_state_size = sizeof(NoiseState);

static void init_genrand(NoiseState *p, uint32_t s)
{
    int i;

    p->mt[0] = s;
    for (i = 1; i < N; i++)
        p->mt[i] = 1812433253u * (p->mt[i - 1] ^ (p->mt[i - 1] >> 30)) + (uint32_t)i;
    p->index = N;
}

/* CPython's seeding of an int: init_by_array with its 32-bit words (one here). */
static void seed_generator(NoiseState *p, uint32_t seed)
{
    int i = 1, k;

    init_genrand(p, 19650218u);
    for (k = N; k; k--) { /* key length 1: j stays 0 */
        p->mt[i] = (p->mt[i] ^ ((p->mt[i - 1] ^ (p->mt[i - 1] >> 30)) * 1664525u)) + seed;
        i++;
        if (i >= N) {
            p->mt[0] = p->mt[N - 1];
            i = 1;
        }
    }
    for (k = N - 1; k; k--) {
        p->mt[i] = (p->mt[i] ^ ((p->mt[i - 1] ^ (p->mt[i - 1] >> 30)) * 1566083941u)) - (uint32_t)i;
        i++;
        if (i >= N) {
            p->mt[0] = p->mt[N - 1];
            i = 1;
        }
    }
    p->mt[0] = 0x80000000u;
}

static uint32_t next_word(NoiseState *p)
{
    static const uint32_t mag01[2] = { 0u, 0x9908b0dfu };
    uint32_t y;
    int k;

    if (p->index >= N) {
        for (k = 0; k < N - M; k++) {
            y = (p->mt[k] & 0x80000000u) | (p->mt[k + 1] & 0x7fffffffu);
            p->mt[k] = p->mt[k + M] ^ (y >> 1) ^ mag01[y & 1u];
        }
        for (; k < N - 1; k++) {
            y = (p->mt[k] & 0x80000000u) | (p->mt[k + 1] & 0x7fffffffu);
            p->mt[k] = p->mt[k + (M - N)] ^ (y >> 1) ^ mag01[y & 1u];
        }
        y = (p->mt[N - 1] & 0x80000000u) | (p->mt[0] & 0x7fffffffu);
        p->mt[N - 1] = p->mt[M - 1] ^ (y >> 1) ^ mag01[y & 1u];
        p->index = 0;
    }
    y = p->mt[p->index++];
    y ^= y >> 11;
    y ^= (y << 7) & 0x9d2c5680u;
    y ^= (y << 15) & 0xefc60000u;
    y ^= y >> 18;
    return y;
}

static double uniform(NoiseState *p) /* random.random() */
{
    uint32_t a = next_word(p) >> 5, b = next_word(p) >> 6;
    return ((double)a * 67108864.0 + (double)b) * (1.0 / 9007199254740992.0);
}

static double draw(NoiseState *p)
{
    if (p->pending == 0) {
        double u1 = uniform(p), u2 = uniform(p);
        double radius = sqrt(-2.0 * log(1.0 - u1));
        p->pair[0] = radius * sin(2.0 * HV_PI * u2);
        p->pair[1] = radius * cos(2.0 * HV_PI * u2);
        p->pending = 2;
    }
    return p->pair[2 - p->pending--];
}

HvStatus hv_model_initialize(HvNative *m)
{
    NoiseState *p = (NoiseState *)m->internal;

    seed_generator(p, (uint32_t)INTEGER(m, seed));
    p->pending = 0;
    p->value = draw(p);
    return HV_OK;
}

HvStatus hv_model_step(HvNative *m, double t, double h)
{
    NoiseState *p = (NoiseState *)m->internal;

    (void)t;
    (void)h;
    p->value = draw(p);
    return HV_OK;
}

HvStatus hv_model_outputs(HvNative *m)
{
    REAL(m, noise) = sqrt(REAL(m, variance)) * ((NoiseState *)m->internal)->value;
    REAL(m, y) = REAL(m, u) + REAL(m, noise);
    return HV_OK;
}

void hv_model_derivatives(HvNative *m, double dx[])
{
    (void)m;
    (void)dx; /* no continuous state */
}
