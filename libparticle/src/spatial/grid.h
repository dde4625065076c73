/* Internal to the library: the layout of a neighbour grid. The public interface, the
 * cell-ordered view plugins read (ps_grid_cells) and the run iterator, is
 * particle/grid.h; grid.c keeps the two in step (ps_grid_cells_of). */
#ifndef PS_SPATIAL_GRID_H
#define PS_SPATIAL_GRID_H

#include "../core/internal.h"
#include "particle/grid.h"

struct ps_grid {
    ps_world *w;
    struct ps_grid *next; /* the world's list of grids (w->grids): shared builds */
    unsigned flags;
    size_t cap;           /* particles the arrays hold */
    size_t nb_cap;        /* buckets the start array holds (nb_cap + 2 entries) */
    size_t bytes;         /* of the one block holding this struct and its arrays */
    ps_vec3 *x, *v;       /* cell order; v NULL without PS_GRID_VELOCITIES */
    ps_id *id;            /* cell order */
    uint32_t *row;        /* cell order -> world row */
    uint32_t *key;        /* build scratch: bucket of each world row */
    uint32_t *start;      /* bucket b holds indices [start[b], start[b + 1]) */
    /* the last build */
    size_t n;             /* particles in the grid */
    ps_real cell, inv;    /* cell size and 1 / cell */
    int hashed;           /* 0: dense cell index over the bounding box; 1: hashed cells */
    int32_t lo[3];        /* dense: lowest cell coordinate on each axis */
    int64_t ext[3];       /* dense: cells on each axis */
    size_t nb;            /* buckets in use (hashed: a power of two) */
    /* what the build was for (ps_grid_for_eval): shared only when all match */
    int eval_valid;
    uint64_t eval;
    uint32_t group;
    ps_real key_cell;
    uint32_t key_k;
};

static inline ps_real ps__d2(const ps_vec3 *a, const ps_vec3 *p) {
    ps_real dx = a->x - p->x, dy = a->y - p->y, dz = a->z - p->z;
    return dx * dx + dy * dy + dz * dz;
}

#endif
