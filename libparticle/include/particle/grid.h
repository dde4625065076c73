/* libparticle — neighbour search: a uniform grid over the particles of a group.
 *
 * One grid serves flocking, SPH and particle contact inside the library, and any user
 * through the functions below. It is exact: a query returns the same set as a
 * brute-force loop over every particle of the group, computing
 *     d2 = dx*dx + dy*dy + dz*dz  (dx = x_j.x - p.x ...)  and keeping  d2 <= r*r,
 * in ps_real arithmetic, for any coordinates (far from the origin, negative, many
 * particles in one cell, clouds so sparse that the grid hashes its cells).
 *
 * How it works (details in src/spatial/grid.c): cell size c (usually the query radius),
 * a counting sort of the particles by cell, and a copy of positions (and velocities, if
 * asked) and ids in cell order, so that a query reads a few contiguous runs of memory.
 * A compact bounding box gets a dense cell index; a sparse one (few particles spread
 * over a large region, an unbounded world) hashes its cell coordinates, and a query
 * never visits a shared bucket twice.
 *
 * A grid is a snapshot: it holds the positions of the moment it was built. Rebuild it
 * after the particles move, spawn or despawn.
 *
 * Results are ordered by distance, then by id (ties of equal distance go to the smaller
 * id), so k-nearest sets are unique and deterministic.
 *
 * Memory comes from the world (ps_world_alloc): in an arena world a grid takes
 * ps_grid_bytes(capacity, flags) bytes of def.arena_extra.
 *
 * Thread safety: a grid belongs to its world (its memory is the world's): build and
 * query it on the thread that uses the world, never while another call on that world
 * runs. Queries take a const grid but report failures in the world's last error, so
 * they count as calls on the world too: none is safe concurrently with another. */
#ifndef PARTICLE_GRID_H
#define PARTICLE_GRID_H

#include <float.h>
#include "world.h"
#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ps_grid ps_grid;

/* ps_grid_create flags */
#define PS_GRID_VELOCITIES 1u /* also keep a cell-ordered copy of the velocities */

/* Radii and cell sizes must lie in this range (r*r stays a normal number in float). */
#define PS_GRID_MIN_RADIUS ((ps_real)1e-15)
#define PS_GRID_MAX_RADIUS ((ps_real)1e15)

/* Bytes a grid for `capacity` particles takes from the world (one block). */
size_t ps_grid_bytes(size_t capacity, unsigned flags);

/* A grid able to hold `capacity` particles (0: the world's capacity). Heap worlds grow
 * it when a build needs more; arena worlds answer PS_ERR_CAPACITY then. */
ps_status ps_grid_create(ps_world *w, size_t capacity, unsigned flags, ps_grid **out);
/* NULL is allowed. Destroy a grid before its world (the world does not know the grids
 * users made); after ps_world_load into a heap world, make user grids again. */
void ps_grid_destroy(ps_grid *g);

/* Builds the grid over the world's current particles whose (groups & group) != 0, with
 * cells of size `cell` (finite, in [PS_GRID_MIN_RADIUS, PS_GRID_MAX_RADIUS]; 0: chosen
 * from the bounding box, about 4 particles per cell, for k-nearest queries). Queries
 * of radius <= cell are the fastest; any radius works. On failure the grid is empty. */
ps_status ps_grid_build(ps_grid *g, ps_real cell, uint32_t group);

/* Particles in the last build (0 before the first). */
size_t ps_grid_count(const ps_grid *g);
ps_real ps_grid_cell(const ps_grid *g);

/* Every particle within `radius` of `point` (d2 <= radius^2, see above). *total is the
 * number found; the min(cap, total) nearest are written to ids (and their distances to
 * dist, which may be NULL), nearest first. ids may be NULL when cap is 0. */
ps_status ps_grid_within(const ps_grid *g, const ps_vec3 *point, ps_real radius, size_t cap,
                         ps_id *ids, ps_real *dist, size_t *total);

/* The k nearest particles of `point` (k >= 1), nearest first, ties by id; with
 * max_radius > 0 only those within max_radius. *found = min(k, candidates). */
ps_status ps_grid_nearest(const ps_grid *g, const ps_vec3 *point, size_t k, ps_real max_radius,
                          ps_id *ids, ps_real *dist, size_t *found);

/* One-shot queries over the world's current state for n points (builds a temporary
 * grid: heap worlds allocate it, arena worlds need ps_grid_bytes(count, 0) free bytes).
 *   radius > 0, k == 0: every particle within radius of each point;
 *   k > 0:              the k nearest of each point (within radius if radius > 0).
 * Results of point i are ids[offsets[i] .. offsets[i+1]), nearest first, ties by id;
 * offsets has n + 1 entries and offsets[n] is the total. Only the first `cap` results
 * are written (dist may be NULL): if offsets[n] > cap, call again with a larger buffer.
 * group selects the particles (PS_GROUP_ALL: all). */
ps_status ps_world_neighbors(ps_world *w, size_t n, const ps_vec3 *points, ps_real radius,
                             size_t k, uint32_t group, size_t cap, ps_id *ids, ps_real *dist,
                             size_t *offsets);

/* For plugins, inside a force system's apply(): the grid of this force evaluation over
 * the evaluation's state e->x (and e->v with PS_GRID_VELOCITIES; an integrator stage
 * state, not necessarily the world's columns), its particles those of e->group, cells
 * of size `cell`. Systems asking for the same (cell, group) in one evaluation share one
 * build: the first builds into its own grid `mine` (made with ps_grid_create for this
 * world), the others get that one. The result is valid until the evaluation ends. In a
 * heap world `mine` is grown here when the world's capacity grew since the last step. */
ps_status ps_grid_for_eval(ps_grid *mine, const ps_eval *e, ps_real cell, const ps_grid **out);

/* ---- for plugins: the cells of a build and the run iterator --------------------------
 *
 * After a build, the n particles of a grid are in cell order: index c (0 <= c < n) is
 * world row row[c] (of the evaluation's rows), at x[c] (velocity v[c] with
 * PS_GRID_VELOCITIES, else v is NULL), id id[c]. The particles of one cell are
 * contiguous, in increasing row order. ps_grid_cells_of gives this read-only view of a
 * grid (valid until its next build); the fields below `row` describe the cells for the
 * iterator and for plugins that walk cell by cell: bucket b holds indices
 * [start[b], start[b + 1]) for b < nb; a dense grid (hashed 0) numbers the cells of its
 * bounding box (cell coordinates lo[a] .. lo[a] + ext[a] - 1 on axis a, x fastest), a
 * hashed one hashes cell coordinates into its nb buckets.
 *
 * Neighbours of a point p within r (exact: the same set as the brute-force loop above):
 *
 *     ps_grid_runs it;
 *     uint32_t a, b;
 *     ps_grid_runs_begin(&it, g, &p, r);
 *     while (ps_grid_runs_next(&it, &a, &b))
 *         for (uint32_t j = a; j < b; j++) {
 *             ps_real dx = g->x[j].x - p.x, dy = ..., dz = ...;
 *             ps_real d2 = dx * dx + dy * dy + dz * dz;
 *             if (!(d2 <= r2)) continue;         (r2 = r * r; also rejects NaN)
 *             ...                                (j == c is the particle itself)
 *         }
 *
 * The iterator hands out runs [a, b) of cell-ordered indices; together they hold every
 * particle within r of p and each index at most once (no run twice, even when two
 * cells share a hash bucket). r may exceed the cell size (more runs, or one run over
 * every particle when that is cheaper). Pairs: to visit each unordered pair once (SPH,
 * contacts), loop c over 0..n-1, query at x[c] and keep j > c. Sums taken in this order
 * are deterministic: it depends only on the particles, never on capacity or on which
 * system built. */
typedef struct ps_grid_cells {
    size_t n;             /* particles in the grid */
    const ps_vec3 *x, *v; /* cell order; v NULL without PS_GRID_VELOCITIES */
    const ps_id *id;
    const uint32_t *row;  /* cell order -> row */
    const uint32_t *start;
    size_t nb;            /* buckets */
    ps_real cell, inv;    /* cell size and 1 / cell */
    int hashed;
    int32_t lo[3];
    int64_t ext[3];
} ps_grid_cells;

/* The view of g's last build (all zero for NULL). */
void ps_grid_cells_of(const ps_grid *g, ps_grid_cells *out);

#define PS_GRID_RUN_LIST 64 /* hashed mode: buckets one iterator can deduplicate */

typedef struct ps_grid_runs {
    const ps_grid_cells *g;
    int mode;             /* 0 done, 1 dense rows, 2 bucket list, 3 one run over all */
    int64_t y, z, ly, hy, hz, x0, nx; /* dense: rows (y, z) of nx cells from x0 */
    uint32_t list[PS_GRID_RUN_LIST];
    int nlist, pos;
    int all;              /* the runs cover every particle of the grid */
} ps_grid_runs;

/* The iterator's out-of-line parts (hashed buckets, one run over all): grid.c. */
void ps_grid_runs_begin_hashed(ps_grid_runs *it, const int32_t *l, const int32_t *h);
int ps_grid_runs_next_other(ps_grid_runs *it, uint32_t *a, uint32_t *b);

#ifdef PS_FLOAT
#define PS_GRID_EPS FLT_EPSILON
#else
#define PS_GRID_EPS DBL_EPSILON
#endif
#define PS_GRID_CELL_LIM 1073741824 /* 2^30: exact in float, fits int32 with room for +-4 */

/* Cell coordinate floor(q * inv), clamped to [-2^30, 2^30] (NaN: -2^30). Monotone in q. */
static inline int32_t ps_grid_cell_of(ps_real q, ps_real inv) {
    ps_real s = q * inv;
    if (!(s > -(ps_real)PS_GRID_CELL_LIM)) return -PS_GRID_CELL_LIM; /* also NaN */
    if (!(s < (ps_real)PS_GRID_CELL_LIM)) return PS_GRID_CELL_LIM;
    int32_t i = (int32_t)s; /* truncation; |s| < 2^30 fits */
    if ((ps_real)i > s) i--;
    return i;
}

/* Starts the runs of the particles that may lie within r of p (see grid.c for why the
 * range is exact). Inline: it runs once per particle in the plugins' hot loops. */
static inline void ps_grid_runs_begin(ps_grid_runs *it, const ps_grid_cells *g, const ps_vec3 *p,
                                      ps_real r) {
    it->g = g;
    it->mode = 0;
    it->all = 0;
    if (g->n == 0) return;
    const ps_real rq = r + r * (16 * PS_GRID_EPS), inv = g->inv;
    int32_t l[3], h[3];
    l[0] = ps_grid_cell_of(p->x - rq, inv);
    h[0] = ps_grid_cell_of(p->x + rq, inv);
    l[1] = ps_grid_cell_of(p->y - rq, inv);
    h[1] = ps_grid_cell_of(p->y + rq, inv);
    l[2] = ps_grid_cell_of(p->z - rq, inv);
    h[2] = ps_grid_cell_of(p->z + rq, inv);
    if (g->hashed) {
        ps_grid_runs_begin_hashed(it, l, h);
        return;
    }
    int64_t L[3], H[3];
    int all = 1;
    for (int a = 0; a < 3; a++) {
        L[a] = (int64_t)l[a] - g->lo[a];
        H[a] = (int64_t)h[a] - g->lo[a];
        if (L[a] < 0) L[a] = 0;
        if (H[a] > g->ext[a] - 1) H[a] = g->ext[a] - 1;
        if (L[a] > H[a]) return; /* the range misses the box: nothing */
        if (L[a] != 0 || H[a] != g->ext[a] - 1) all = 0;
    }
    if (all || (H[1] - L[1] + 1) * (H[2] - L[2] + 1) > (int64_t)g->n) {
        it->mode = 3; /* one run over everything is cheaper (or the same) */
        it->all = 1;
        return;
    }
    it->mode = 1;
    it->x0 = L[0];
    it->nx = H[0] - L[0] + 1;
    it->ly = L[1];
    it->hy = H[1];
    it->hz = H[2];
    it->y = L[1];
    it->z = L[2];
}

/* The next run [*a, *b); 0 when there is none left. */
static inline int ps_grid_runs_next(ps_grid_runs *it, uint32_t *a, uint32_t *b) {
    if (it->mode != 1) return ps_grid_runs_next_other(it, a, b);
    const ps_grid_cells *g = it->g;
    while (it->z <= it->hz) {
        const int64_t b0 = it->x0 + g->ext[0] * (it->y + g->ext[1] * it->z);
        const uint32_t s = g->start[b0], t = g->start[b0 + it->nx];
        if (++it->y > it->hy) {
            it->y = it->ly;
            it->z++;
        }
        if (s < t) {
            *a = s;
            *b = t;
            return 1;
        }
    }
    it->mode = 0;
    return 0;
}

/* The shared build of this evaluation like ps_grid_for_eval, for k-nearest queries:
 * cell <= 0 picks a cell size from the bounding box for about k_auto / 2 particles per
 * cell. */
ps_status ps_grid_for_eval_k(ps_grid *mine, const ps_eval *e, ps_real cell, uint32_t k_auto,
                             const ps_grid **out);

/* The k nearest of p within rmax (rmax <= 0: any distance), skipping index `skip`
 * (UINT32_MAX: none): cell-ordered indices into out[0 .. found), nearest first, ties
 * by id. out holds k entries (it is the working heap). Returns found. */
size_t ps_grid_cells_knn(const ps_grid_cells *g, const ps_vec3 *p, size_t k, ps_real rmax,
                         uint32_t skip, uint64_t *out);

/* Destroys g with w's memory: for a plugin's destroy hook, where the world's struct may
 * have moved since the grid was made (a snapshot load into another struct). */
void ps_grid_destroy_in(ps_world *w, ps_grid *g);

#ifdef __cplusplus
}
#endif
#endif
