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

#ifdef __cplusplus
}
#endif
#endif
