/* libparticle — basic types shared by every public header.
 *
 * Precision: ps_real is double unless the library and its users are compiled with
 * -DPS_FLOAT (the minimal/MCU build). ps_real_bytes() tells at run time which one a
 * built library uses, so a binding can refuse a mismatch; ps_world_create refuses a
 * program compiled with the other one (PS_ERR_ABI, world.h).
 *
 * Thread safety: ps_status_str and ps_real_bytes may be called from any thread. */
#ifndef PARTICLE_TYPES_H
#define PARTICLE_TYPES_H

#include <stddef.h>
#include <stdint.h>

#include "version.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifdef PS_FLOAT
typedef float ps_real;
#else
typedef double ps_real;
#endif

/* A 3-vector. 2D users keep z = 0. */
typedef struct ps_vec3 {
    ps_real x, y, z;
} ps_vec3;

/* Particle handle: generation in the high 32 bits, slot index in the low 32 bits.
 * Generations start at 1, so 0 is never a valid id (PS_NULL_ID). */
typedef uint64_t ps_id;
#define PS_NULL_ID ((ps_id)0)

/* Every fallible call returns one of these; ps_status_str() names it. */
typedef enum ps_status {
    PS_OK = 0,
    PS_ERR_INVALID_ARG,  /* a NaN, a negative mass, a bad dt, a NULL pointer ... */
    PS_ERR_STALE_ID,     /* the id is null, was despawned, or never existed */
    PS_ERR_CAPACITY,     /* a fixed arena or table is full */
    PS_ERR_NONFINITE,    /* the step would have made the state NaN or infinite */
    PS_ERR_NOMEM,        /* the host allocator returned NULL */
    PS_ERR_UNSUPPORTED,  /* the feature is not in this build (e.g. GSL when GSL=0) */
    PS_ERR_INTEGRATOR,   /* the ODE solver failed */
    PS_ERR_CALLBACK,     /* a user callback (e.g. a Python force) reported an error */
    PS_ERR_CORRUPT,      /* snapshot bytes are damaged, truncated or of another version */
    PS_ERR_NOT_FOUND,    /* no such name (integrator, system class, column) */
    PS_ERR_ABI,          /* the program was compiled with other headers or another ps_real
                            than the library (world.h: ps_world_def.abi) */
    PS_ERR_BUSY          /* called from a hook while the world is stepping (system.h) */
} ps_status;

#define PS_STATUS_COUNT 13

/* Host allocator (sokol style): alloc must return memory aligned to `align` (a power
 * of two, at most 64) or NULL; free receives the size that was asked for. */
typedef struct ps_allocator {
    void *(*alloc)(size_t size, size_t align, void *ctx);
    void (*free)(void *ptr, size_t size, void *ctx);
    void *ctx;
} ps_allocator;

/* "PS_OK", "PS_ERR_STALE_ID", ...: a static string, never NULL. */
const char *ps_status_str(ps_status status);

/* sizeof(ps_real) of the built library: 8 (double) or 4 (float). */
size_t ps_real_bytes(void);

#ifdef __cplusplus
}
#endif
#endif
