/* libparticle — wind fields: a velocity field w(x, t) and the wind force F = k (w(x, t) - v).
 *
 * A field is a sum of terms (ps_field_def, one kind each):
 *   PS_FIELD_UNIFORM     w = velocity
 *   PS_FIELD_VORTEX      Rankine vortex about the line through center along axis, circulation
 *                        G, core radius R: swirl speed G r / (2 pi R^2) for r <= R and
 *                        G / (2 pi r) outside, right-handed about axis (no axial or radial part)
 *   PS_FIELD_GUST        w = velocity * S(x) * T(t) in the box [lo, hi]: S is 0 outside the box,
 *                        1 deeper than edge inside it and a smoothstep 3s^2 - 2s^3 (s = depth /
 *                        edge) per axis in between; T is 1 while (t mod period) < duty * period
 *                        and 0 in the rest of the period (period 0: always on)
 *   PS_FIELD_TURBULENCE  divergence-free random Fourier modes (Kraichnan's synthetic
 *                        turbulence): w = A / sqrt(N) sum_n (a_n cos th_n + b_n sin th_n),
 *                        th_n = k_n . x + phi_n + omega_n t, with (k_n/|k_n|, a_n, b_n) an
 *                        orthonormal triad, so div w = 0 exactly and the mean of |w|^2 over a
 *                        large box is A^2 (amplitude = the rms speed). |k_n| L is spread
 *                        log-uniformly over [pi/2, 2 pi] (eddies of L/2 .. 2L); omega_n is
 *                        uniform with rms 1/time_scale (time_scale 0: frozen). N =
 *                        PS_TURBULENCE_MODES. Every number comes from the seed through a fixed
 *                        integer hash and the field's own sine (no libm but sqrt, which IEEE
 *                        rounds exactly), so a seed gives the same field on every platform
 *                        of the same precision
 *   PS_FIELD_GRID        values on an nx x ny x nz lattice spanning [lo, hi] (node i at
 *                        lo + i (hi - lo) / (n - 1); an axis with n = 1 is constant), values
 *                        in C order: values[(i ny + j) nz + k]; trilinear inside, and outside
 *                        the value at the nearest point of the box (clamped)
 *   PS_FIELD_USER        fn(ctx, t, n, x, w) adds its velocity at the n points x into w
 *
 * ps_field_sample is pure (no world, no state): the wind_field system calls the same
 * function on blocks of rows, so what it returns is what the force uses.
 *
 * Build switches (docs/mcu.md): -DPS_NO_WIND_TURBULENCE and -DPS_NO_WIND_GRID compile those
 * kinds out (a term of that kind is then refused with PS_ERR_UNSUPPORTED);
 * -DPS_NO_WIND_FIELD removes the whole of this header's functions and the wind_field class
 * (they are then not declared), leaving the uniform "wind" system; -DPS_NO_WIND removes
 * both.
 *
 * Thread safety: ps_field_check and ps_field_sample touch nothing but their arguments
 * (a user term's fn must allow what its caller does); the wind_field system belongs to
 * one world, as world.h says. */
#ifndef PARTICLE_FIELD_H
#define PARTICLE_FIELD_H

#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

#if !defined(PS_NO_WIND) && !defined(PS_NO_WIND_FIELD)
typedef enum ps_field_kind {
    PS_FIELD_UNIFORM = 1,
    PS_FIELD_VORTEX = 2,
    PS_FIELD_GUST = 3,
    PS_FIELD_TURBULENCE = 4,
    PS_FIELD_GRID = 5,
    PS_FIELD_USER = 6
} ps_field_kind;

#define PS_TURBULENCE_MODES 32
#define PS_FIELD_GRID_MAX_NODES (1u << 24) /* nx * ny * nz at most */


/* One term. Only the members of its kind are read; the rest may be anything. */
typedef struct ps_field_def {
    uint32_t kind;          /* ps_field_kind */
    ps_vec3 velocity;       /* uniform, gust: m/s, finite */
    ps_vec3 center, axis;   /* vortex: a point on the axis; the axis direction (non-zero) */
    ps_real circulation;    /* vortex: G, m^2/s, finite */
    ps_real core_radius;    /* vortex: R, m, > 0 */
    ps_vec3 lo, hi;         /* gust, grid: the box, lo < hi (grid: on axes with n > 1) */
    ps_real edge;           /* gust: width of the smooth edge, m, >= 0 */
    ps_real period, duty;   /* gust: s, >= 0 (0: always on); duty in [0, 1] */
    ps_real amplitude;      /* turbulence: rms speed A, m/s, >= 0 */
    ps_real length_scale;   /* turbulence: L, m, > 0 */
    ps_real time_scale;     /* turbulence: s, >= 0 (0: frozen) */
    uint32_t seed;          /* turbulence */
    uint32_t nx, ny, nz;    /* grid: nodes per axis, >= 1, product <= PS_FIELD_GRID_MAX_NODES */
    const ps_vec3 *values;  /* grid: nx*ny*nz finite values (read, not kept, by the system) */
    /* user: non-NULL; adds the velocity at x[0 .. n-1] (time t) into w[0 .. n-1]; a status
     * other than PS_OK fails the force evaluation (and the step) with it */
    ps_status (*fn)(void *ctx, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *w);
    void *ctx;              /* user: passed to fn */
} ps_field_def;

/* A uniform term of velocity (1, 0, 0) with every other member zero. */
ps_field_def ps_field_def_default(void);

/* Checks one term (grid values included); PS_ERR_UNSUPPORTED for a kind compiled out.
 * Writes the reason into msg (size msg_size, may be 0). */
ps_status ps_field_check(const ps_field_def *f, char *msg, size_t msg_size);

/* out[i] = sum over the nterms terms of w(x[i], t), i < n. The terms must pass
 * ps_field_check (not checked again); a user term's status is returned. */
ps_status ps_field_sample(const ps_field_def *terms, size_t nterms, ps_real t, size_t n,
                          const ps_vec3 *x, ps_vec3 *out);

/* ---- the wind_field system: F = k (w(x, t) - v), w the sum of its terms ----------------
 * Class "wind_field", phase PS_PHASE_FORCE, local (evaluated on row blocks). A uniform wind
 * alone is the "wind" system (systems.h), which the integrator folds into its own pass;
 * this one evaluates its field at every particle. Terms are added after creation; a grid
 * term's values are copied into world memory (arena worlds: reserve
 * ps_wind_field_arena_bytes in def.arena_extra). Snapshots hold every term and the grid
 * values; a world with a user term cannot be saved (PS_ERR_UNSUPPORTED: the bytes cannot
 * hold a function). */
typedef struct ps_wind_field_def {
    ps_real k;          /* kg/s, finite, >= 0; default 0.1 */
    uint32_t max_terms; /* table size, fixed at creation, 1 .. 64; default 4 */
} ps_wind_field_def;
ps_wind_field_def ps_wind_field_def_default(void);
extern const ps_system_class ps_wind_field_class;
ps_status ps_add_wind_field(ps_world *w, const ps_wind_field_def *def, ps_system **out);

/* Arena bytes of a wind_field system with max_terms terms and grid terms of grid_nodes
 * nodes in all (add it to def.arena_extra). */
size_t ps_wind_field_arena_bytes(uint32_t max_terms, size_t grid_nodes);

/* Appends a term (checked; a grid's values copied). Full table: PS_ERR_CAPACITY. */
ps_status ps_wind_field_add(ps_system *s, const ps_field_def *term);
/* Removes every term. */
ps_status ps_wind_field_clear(ps_system *s);
size_t ps_wind_field_count(const ps_system *s);
/* The term at index (a grid's values point to the system's copy), NULL past the end or if
 * s is not a wind_field system. */
const ps_field_def *ps_wind_field_term(const ps_system *s, size_t index);
#endif /* PS_NO_WIND, PS_NO_WIND_FIELD */

#ifdef __cplusplus
}
#endif
#endif
