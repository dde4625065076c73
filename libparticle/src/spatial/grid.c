/* The neighbour grid: counting sort of particles into cells, a cell-ordered copy of
 * the columns the queries read, exact radius and k-nearest queries, and the
 * once-per-force-evaluation build shared by the systems that ask for the same grid.
 *
 * Why it is exact. Cell coordinates are cell_of(q) = floor(q * inv) clamped to
 * [-2^30, 2^30], computed in ps_real: a monotone function of q (rounding and floor
 * are monotone, and so is the clamp). A query of radius r at p visits, on each axis,
 * the cells from cell_of(fl(p - rq)) to cell_of(fl(p + rq)) with rq = r (1 + 16 eps).
 * If a particle b passes the brute-force test d2 <= fl(r r), then |b - p| <= r (1 + 4
 * eps) on each axis (d2's rounding is relative, r is validated so r*r is a normal
 * number), so p - rq <= b <= p + rq exactly, and because b is representable,
 * fl(p - rq) <= b <= fl(p + rq); monotonicity puts b's cell in the visited range. No
 * "neighbours are at most one cell away" assumption, which rounding breaks far from
 * the origin; clamped cells only make some cells crowded, never wrong. Non-finite
 * coordinates land in a clamped cell and fail every distance test.
 *
 * Layout: dense cell index x + ex (y + ey z) over the bounding box of cells when that
 * box has at most 2n + 64 cells (so a query's cells along x are one run of memory);
 * otherwise a hash of the cell coordinates into a power-of-two table of about 2n
 * buckets, and queries list the buckets of their cells, sorted, without duplicates.
 * Both depend only on the particles (never on capacity), so sums taken over a query
 * are bit-identical after a snapshot is loaded into a world of another capacity.
 *
 * Memory: one struct block and one array block from the world (ps__alloc). Heap worlds
 * replace the array block when a build needs more capacity; arena worlds have the
 * capacity they were created with. No allocation happens in a build. */
#include "grid.h"

#define KEY_NONE 0xFFFFFFFFu

/* ---- cells ------------------------------------------------------------------------ */

static uint32_t hash3(int32_t x, int32_t y, int32_t z, size_t nb) {
    uint64_t h = (uint64_t)(uint32_t)x * 0x9E3779B97F4A7C15ull;
    h ^= (uint64_t)(uint32_t)y * 0xC2B2AE3D27D4EB4Full;
    h ^= (uint64_t)(uint32_t)z * 0x165667B19E3779F9ull;
    h ^= h >> 32;
    h *= 0xD6E8FEB86659FD93ull;
    h ^= h >> 32;
    return (uint32_t)(h & (uint64_t)(nb - 1));
}

static uint32_t dense_bucket(const ps_grid *g, int32_t x, int32_t y, int32_t z) {
    int64_t b = ((int64_t)x - g->lo[0]) +
                g->ext[0] * (((int64_t)y - g->lo[1]) + g->ext[1] * ((int64_t)z - g->lo[2]));
    return (uint32_t)b;
}

/* ---- memory ----------------------------------------------------------------------- */

static size_t nb_cap_for(size_t cap) { return 2 * cap + 64; }

static size_t array_bytes(size_t cap, unsigned flags) {
    size_t b = ps__align_up(cap * sizeof(ps_vec3), 64);
    if (flags & PS_GRID_VELOCITIES) b += ps__align_up(cap * sizeof(ps_vec3), 64);
    b += ps__align_up(cap * sizeof(ps_id), 64);
    b += 2 * ps__align_up(cap * sizeof(uint32_t), 64);
    b += ps__align_up((nb_cap_for(cap) + 2) * sizeof(uint32_t), 64);
    return b;
}

static int cap_ok(size_t cap) {
    return cap > 0 && cap <= 0x7FFFFFFFu && cap <= ((size_t)-1 - 4096) / 128;
}

size_t ps_grid_bytes(size_t capacity, unsigned flags) {
    if (!cap_ok(capacity)) return 0;
    return ps__align_up(sizeof(ps_grid), 64) + array_bytes(capacity, flags);
}

static void carve(ps_grid *g, unsigned char *blk, size_t cap) {
    size_t at = 0;
    g->x = (ps_vec3 *)(void *)(blk + at);
    at += ps__align_up(cap * sizeof(ps_vec3), 64);
    g->v = NULL;
    if (g->flags & PS_GRID_VELOCITIES) {
        g->v = (ps_vec3 *)(void *)(blk + at);
        at += ps__align_up(cap * sizeof(ps_vec3), 64);
    }
    g->id = (ps_id *)(void *)(blk + at);
    at += ps__align_up(cap * sizeof(ps_id), 64);
    g->row = (uint32_t *)(void *)(blk + at);
    at += ps__align_up(cap * sizeof(uint32_t), 64);
    g->key = (uint32_t *)(void *)(blk + at);
    at += ps__align_up(cap * sizeof(uint32_t), 64);
    g->start = (uint32_t *)(void *)(blk + at);
    g->cap = cap;
    g->nb_cap = nb_cap_for(cap);
}

ps_status ps_grid_create(ps_world *w, size_t capacity, unsigned flags, ps_grid **out) {
    if (!w) return PS_ERR_INVALID_ARG;
    if (!out) return ps__fail(w, PS_ERR_INVALID_ARG, "grid: out is NULL");
    if (flags & ~PS_GRID_VELOCITIES)
        return ps__fail(w, PS_ERR_INVALID_ARG, "grid: unknown flags %u", flags);
    if (capacity == 0) capacity = w->cap;
    if (!cap_ok(capacity))
        return ps__fail(w, PS_ERR_INVALID_ARG, "grid: capacity %zu is out of range", capacity);
    size_t ab = array_bytes(capacity, flags);
    ps_grid *g = (ps_grid *)ps__alloc(w, sizeof(ps_grid));
    unsigned char *blk = g ? (unsigned char *)ps__alloc(w, ab) : NULL;
    if (!blk) {
        ps__free(w, g, sizeof(ps_grid));
        return ps__fail(w, w->arena ? PS_ERR_CAPACITY : PS_ERR_NOMEM,
                        "grid: no memory for %zu particles (%zu bytes; arena worlds: add "
                        "ps_grid_bytes() to def.arena_extra)", capacity, ps_grid_bytes(capacity, flags));
    }
    memset(g, 0, sizeof *g);
    g->w = w;
    g->flags = flags;
    g->bytes = ab;
    carve(g, blk, capacity);
    g->cell = 1;
    g->inv = 1;
    g->next = w->grids;
    w->grids = g;
    *out = g;
    return PS_OK;
}

void ps_grid_destroy(ps_grid *g) {
    if (!g) return;
    ps_world *w = g->w;
    for (ps_grid **p = &w->grids; *p; p = &(*p)->next)
        if (*p == g) {
            *p = g->next;
            break;
        }
    ps__free(w, g->x, g->bytes); /* the array block starts at x; freed before the struct */
    ps__free(w, g, sizeof(ps_grid));
}

uint64_t ps_world_eval_id(const ps_world *w) { return w ? w->eval_id : 0; }
uint64_t ps_world_new_eval(ps_world *w) { return w ? ++w->eval_id : 0; }

void ps_grid_destroy_in(ps_world *w, ps_grid *g) {
    if (!w || !g) return;
    g->w = w;
    ps_grid_destroy(g);
}

void ps_grid_cells_of(const ps_grid *g, ps_grid_cells *out) {
    if (!out) return;
    memset(out, 0, sizeof *out);
    if (!g) return;
    out->n = g->n;
    out->x = g->x;
    out->v = g->v;
    out->id = g->id;
    out->row = g->row;
    out->start = g->start;
    out->nb = g->nb;
    out->cell = g->cell;
    out->inv = g->inv;
    out->hashed = g->hashed;
    memcpy(out->lo, g->lo, sizeof out->lo);
    memcpy(out->ext, g->ext, sizeof out->ext);
}

/* Heap worlds: room for `cap` particles (contents are lost; a build follows). */
static ps_status grow(ps_grid *g, size_t cap) {
    ps_world *w = g->w;
    if (cap <= g->cap) return PS_OK;
    if (w->arena || !cap_ok(cap))
        return ps__fail(w, PS_ERR_CAPACITY, "grid: holds %zu particles, %zu needed (arena "
                        "grids are sized when they are created)", g->cap, cap);
    size_t ab = array_bytes(cap, g->flags);
    unsigned char *blk = (unsigned char *)ps__alloc(w, ab);
    if (!blk) return ps__fail(w, PS_ERR_NOMEM, "grid: allocator refused %zu bytes", ab);
    ps__free(w, g->x, g->bytes);
    g->bytes = ab;
    carve(g, blk, cap);
    g->n = 0;
    g->eval_valid = 0;
    return PS_OK;
}

/* ---- build ------------------------------------------------------------------------ */

static int radius_ok(ps_real r) {
    return PS_ISFINITE(r) && r >= PS_GRID_MIN_RADIUS && r <= PS_GRID_MAX_RADIUS;
}

/* A cell size for k-nearest queries: halve the largest extent of the bounding box
 * until a cell holds about k_auto / 2 particles (axes flatter than 1e-6 of the largest
 * one count as flat: 2D flocks). Depends only on the particles. */
static ps_real auto_cell(const ps_vec3 *X, const uint32_t *G, size_t N, uint32_t group,
                         size_t n, uint32_t k_auto) {
    ps_real lo[3], hi[3];
    int any = 0;
    for (size_t r = 0; r < N; r++) {
        if (!(G[r] & group) || !ps__vec_finite(&X[r])) continue;
        const ps_real q[3] = {X[r].x, X[r].y, X[r].z};
        for (int a = 0; a < 3; a++) {
            if (!any || q[a] < lo[a]) lo[a] = q[a];
            if (!any || q[a] > hi[a]) hi[a] = q[a];
        }
        any = 1;
    }
    if (!any) return 1;
    ps_real ex[3], emax = 0;
    for (int a = 0; a < 3; a++) {
        ex[a] = hi[a] - lo[a];
        if (!PS_ISFINITE(ex[a])) return PS_GRID_MAX_RADIUS;
        if (ex[a] > emax) emax = ex[a];
    }
    if (!(emax > 0)) return 1;
    ps_real target = (ps_real)(k_auto ? k_auto : 8) / 2, c = emax;
    if (target < 1) target = 1;
    for (int it = 0; it < 200 && c * PS_R(0.5) >= PS_GRID_MIN_RADIUS; it++) {
        ps_real per_cell = (ps_real)n;
        for (int a = 0; a < 3; a++)
            if (ex[a] > emax * PS_R(1e-6)) per_cell *= c / ex[a];
        if (per_cell <= target) break;
        c *= PS_R(0.5);
    }
    if (c < PS_GRID_MIN_RADIUS) c = PS_GRID_MIN_RADIUS;
    if (c > PS_GRID_MAX_RADIUS) c = PS_GRID_MAX_RADIUS;
    return c;
}

/* Rows [0, N) of X (and V), those with (G & group) != 0. N <= g->cap; cell valid or
 * <= 0 (auto for k_auto). */
static void build(ps_grid *g, const ps_vec3 *X, const ps_vec3 *V, const uint32_t *G,
                  const ps_id *ID, size_t N, uint32_t group, ps_real cell, uint32_t k_auto) {
    g->n = 0;
    g->nb = 0;
    g->eval_valid = 0;
    size_t n = 0;
    for (size_t r = 0; r < N; r++)
        if (G[r] & group) n++;
    if (cell <= 0) cell = auto_cell(X, G, N, group, n, k_auto);
    g->cell = cell;
    g->inv = 1 / cell;
    if (n == 0) return;
    const ps_real inv = g->inv;
    /* pass 1: bounding box of the cells */
    int32_t lo[3] = {PS_GRID_CELL_LIM, PS_GRID_CELL_LIM, PS_GRID_CELL_LIM}, hi[3] = {-PS_GRID_CELL_LIM, -PS_GRID_CELL_LIM, -PS_GRID_CELL_LIM};
    for (size_t r = 0; r < N; r++) {
        if (!(G[r] & group)) {
            g->key[r] = KEY_NONE;
            continue;
        }
        g->key[r] = 0;
        int32_t c[3] = {ps_grid_cell_of(X[r].x, inv), ps_grid_cell_of(X[r].y, inv), ps_grid_cell_of(X[r].z, inv)};
        for (int a = 0; a < 3; a++) {
            if (c[a] < lo[a]) lo[a] = c[a];
            if (c[a] > hi[a]) hi[a] = c[a];
        }
    }
    /* dense if the box has at most 2n + 64 cells (no overflow: compare before multiplying) */
    const uint64_t budget = 2 * (uint64_t)n + 64;
    uint64_t cells = 1;
    int dense = 1;
    for (int a = 0; a < 3; a++) {
        uint64_t e = (uint64_t)((int64_t)hi[a] - lo[a] + 1);
        g->ext[a] = (int64_t)e;
        g->lo[a] = lo[a];
        if (e > budget / cells) dense = 0;
        else cells *= e;
    }
    size_t nb;
    if (dense) {
        nb = (size_t)cells;
    } else {
        nb = 64;
        while ((uint64_t)nb * 2 <= budget) nb *= 2;
    }
    g->hashed = !dense;
    g->nb = nb;
    /* pass 2: bucket of every row, counted at start[b + 2] */
    uint32_t *S = g->start, *K = g->key;
    memset(S, 0, (nb + 2) * sizeof(uint32_t));
    for (size_t r = 0; r < N; r++) {
        if (K[r] == KEY_NONE) continue;
        int32_t cx = ps_grid_cell_of(X[r].x, inv), cy = ps_grid_cell_of(X[r].y, inv), cz = ps_grid_cell_of(X[r].z, inv);
        uint32_t b = dense ? dense_bucket(g, cx, cy, cz) : hash3(cx, cy, cz, nb);
        K[r] = b;
        S[b + 2]++;
    }
    for (size_t b = 2; b < nb + 2; b++) S[b] += S[b - 1]; /* S[b + 1] = start of bucket b */
    /* pass 3: scatter in row order (stable), copying the columns into cell order;
     * afterwards S[b + 1] = end of b = start of b + 1, so bucket b is [S[b], S[b + 1]) */
    for (size_t r = 0; r < N; r++) {
        uint32_t b = K[r];
        if (b == KEY_NONE) continue;
        uint32_t d = S[b + 1]++;
        g->row[d] = (uint32_t)r;
        g->x[d] = X[r];
        if (g->v) g->v[d] = V[r];
        g->id[d] = ID[r];
    }
    g->n = n;
}

ps_status ps_grid_build(ps_grid *g, ps_real cell, uint32_t group) {
    if (!g) return PS_ERR_INVALID_ARG;
    ps_world *w = g->w;
    if (!(cell == 0) && !radius_ok(cell))
        return ps__fail(w, PS_ERR_INVALID_ARG, "grid: cell size must be 0 (automatic) or finite "
                        "in [1e-15, 1e15], got %g", PS_RV(cell));
    g->n = 0;
    g->eval_valid = 0;
    ps_status st = grow(g, w->count);
    if (st != PS_OK) return st;
    build(g, W_X(w), W_V(w), W_GROUPS(w), W_ID(w), w->count, group, cell, 8);
    return PS_OK;
}

size_t ps_grid_count(const ps_grid *g) { return g ? g->n : 0; }
ps_real ps_grid_cell(const ps_grid *g) { return g ? g->cell : 0; }

ps_status ps_grid_for_eval_k(ps_grid *mine, const ps_eval *e, ps_real cell, uint32_t k_auto,
                            const ps_grid **out) {
    if (!mine || !e || !out || !e->world) return PS_ERR_INVALID_ARG;
    ps_world *w = e->world;
    if (cell > 0 ? !radius_ok(cell) : !(cell <= 0 && k_auto >= 1))
        return ps__fail(w, PS_ERR_INVALID_ARG, "grid: cell size must be finite and in [1e-15, "
                        "1e15], or <= 0 with k_auto >= 1 (chosen for k-nearest), got %g",
                        PS_RV(cell));
    /* the grids of w are those in its list; they learn w's address again here because a
     * snapshot load moves the world's contents into the caller's struct */
    int listed = 0;
    for (ps_grid *g = w->grids; g; g = g->next) {
        g->w = w;
        if (g == mine) listed = 1;
    }
    if (!listed) return ps__fail(w, PS_ERR_INVALID_ARG, "grid: belongs to another world");
    if (!e->full || e->row0 != 0)
        return ps__fail(w, PS_ERR_INVALID_ARG,
                        "grid: needs the whole state (a system using it must not be LOCAL)");
    const int need_v = (mine->flags & PS_GRID_VELOCITIES) != 0;
    for (const ps_grid *g = w->grids; g; g = g->next)
        if (g->eval_valid && g->eval == w->eval_id && g->group == e->group &&
            g->key_cell == cell && g->key_k == k_auto && (!need_v || g->v)) {
            *out = g;
            return PS_OK;
        }
    if (mine->cap < e->n) {
        ps_status st = grow(mine, w->cap > e->n ? w->cap : e->n);
        if (st != PS_OK) return st;
    }
    build(mine, e->x, e->v, e->groups, W_ID(w) + e->row0, e->n, e->group, cell, k_auto);
    mine->eval_valid = 1;
    mine->eval = w->eval_id;
    mine->group = e->group;
    mine->key_cell = cell;
    mine->key_k = k_auto;
    *out = mine;
    return PS_OK;
}

ps_status ps_grid_for_eval(ps_grid *mine, const ps_eval *e, ps_real cell, const ps_grid **out) {
    if (!mine || !e || !out) return PS_ERR_INVALID_ARG;
    if (!radius_ok(cell))
        return ps__fail(mine->w, PS_ERR_INVALID_ARG,
                        "grid: cell size must be finite and in [1e-15, 1e15], got %g", PS_RV(cell));
    return ps_grid_for_eval_k(mine, e, cell, 0, out);
}

/* ---- iteration -------------------------------------------------------------------- */

static void sort_u32(uint32_t *a, int n) {
    for (int i = 1; i < n; i++) {
        uint32_t v = a[i];
        int j = i;
        while (j > 0 && a[j - 1] > v) {
            a[j] = a[j - 1];
            j--;
        }
        a[j] = v;
    }
}

void ps_grid_runs_begin_hashed(ps_grid_runs *it, const int32_t *l, const int32_t *h) {
    if (!it) return;
    it->mode = 0;
    if (!l || !h || !it->g) return;
    const ps_grid_cells *g = it->g;
    uint64_t cells = 1;
    for (int a = 0; a < 3; a++) {
        uint64_t e = (uint64_t)((int64_t)h[a] - l[a] + 1);
        if (e > PS_GRID_RUN_LIST / cells) {
            it->mode = 3;
            it->all = 1;
            return;
        }
        cells *= e;
    }
    int n = 0;
    for (int32_t z = l[2]; z <= h[2]; z++)
        for (int32_t y = l[1]; y <= h[1]; y++)
            for (int32_t x = l[0]; x <= h[0]; x++) it->list[n++] = hash3(x, y, z, g->nb);
    sort_u32(it->list, n);
    int m = 0;
    for (int i = 0; i < n; i++)
        if (m == 0 || it->list[m - 1] != it->list[i]) it->list[m++] = it->list[i];
    it->nlist = m;
    it->pos = 0;
    it->mode = 2;
}

int ps_grid_runs_next_other(ps_grid_runs *it, uint32_t *a, uint32_t *b) {
    if (!it || !a || !b) return 0;
    const ps_grid_cells *g = it->g;
    if (it->mode == 2) {
        while (it->pos < it->nlist) {
            uint32_t k0 = it->list[it->pos++], k1 = k0 + 1;
            while (it->pos < it->nlist && it->list[it->pos] == k1) { /* adjacent buckets: one run */
                k1++;
                it->pos++;
            }
            uint32_t s = g->start[k0], t = g->start[k1];
            if (s < t) {
                *a = s;
                *b = t;
                return 1;
            }
        }
        it->mode = 0;
        return 0;
    }
    if (it->mode == 3) {
        it->mode = 0;
        *a = 0;
        *b = (uint32_t)g->n;
        return 1;
    }
    return 0;
}

/* ---- k nearest -------------------------------------------------------------------- */

/* Order of candidates: distance, then id. */
static int before(const ps_grid_cells *g, ps_real da, uint64_t a, ps_real db, uint64_t b) {
    return da < db || (da == db && g->id[a] < g->id[b]);
}

/* Max-heap of cell indices keyed by (d2 to p, id); d2 is recomputed (bit-identical). */
static void sift_down(const ps_grid_cells *g, const ps_vec3 *p, uint64_t *h, size_t m, size_t i) {
    for (;;) {
        size_t l = 2 * i + 1, big = i;
        if (l >= m) return;
        ps_real db = ps__d2(&g->x[h[big]], p), dl = ps__d2(&g->x[h[l]], p);
        if (before(g, db, h[big], dl, h[l])) { big = l; db = dl; }
        if (l + 1 < m) {
            ps_real dr = ps__d2(&g->x[h[l + 1]], p);
            if (before(g, db, h[big], dr, h[l + 1])) big = l + 1;
        }
        if (big == i) return;
        uint64_t t = h[i];
        h[i] = h[big];
        h[big] = t;
        i = big;
    }
}

static void sift_up(const ps_grid_cells *g, const ps_vec3 *p, uint64_t *h, size_t i) {
    while (i > 0) {
        size_t up = (i - 1) / 2;
        if (!before(g, ps__d2(&g->x[h[up]], p), h[up], ps__d2(&g->x[h[i]], p), h[i])) return;
        uint64_t t = h[i];
        h[i] = h[up];
        h[up] = t;
        i = up;
    }
}

/* In place: heap -> ascending. */
static void heap_sort(const ps_grid_cells *g, const ps_vec3 *p, uint64_t *h, size_t m) {
    while (m > 1) {
        uint64_t t = h[0];
        h[0] = h[m - 1];
        h[m - 1] = t;
        m--;
        sift_down(g, p, h, m, 0);
    }
}

/* Offer candidate j (d2) to a heap of at most k entries. */
static void offer(const ps_grid_cells *g, const ps_vec3 *p, uint64_t *h, size_t *m, size_t k,
                  uint64_t j, ps_real d2) {
    if (*m < k) {
        h[*m] = j;
        sift_up(g, p, h, (*m)++);
    } else if (before(g, d2, j, ps__d2(&g->x[h[0]], p), h[0])) {
        h[0] = j;
        sift_down(g, p, h, *m, 0);
    }
}

size_t ps_grid_cells_knn(const ps_grid_cells *g, const ps_vec3 *p, size_t k, ps_real rmax, uint32_t skip,
                    uint64_t *out) {
    /* a non-finite point has no nearest neighbours (and the widening loop below would
     * never end): it can come from a stage state the guard is about to refuse */
    if (!g || !p || !out || g->n == 0 || k == 0 || !ps__vec_finite(p)) return 0;
    const ps_real rmax2 = rmax > 0 ? rmax * rmax : 0;
    ps_real rho = g->cell;
    if (rmax > 0 && rho > rmax) rho = rmax;
    size_t m;
    for (;;) {
        /* every particle with d2 <= rho^2 is among the visited ones; once the heap is
         * full with its worst within rho^2, no unvisited particle can do better */
        m = 0;
        ps_grid_runs it;
        uint32_t a, b;
        ps_grid_runs_begin(&it, g, p, rho);
        const int all = it.all;
        while (ps_grid_runs_next(&it, &a, &b))
            for (uint32_t j = a; j < b; j++) {
                if (j == skip) continue;
                ps_real d2 = ps__d2(&g->x[j], p);
                if (d2 != d2) continue; /* non-finite position: never a neighbour */
                if (rmax > 0 && !(d2 <= rmax2)) continue;
                offer(g, p, out, &m, k, j, d2);
            }
        if (all) break;
        if (m == k && ps__d2(&g->x[out[0]], p) <= rho * rho) break;
        if (rmax > 0 && rho >= rmax) break;
        rho *= 2;
        if (rmax > 0 && rho > rmax) rho = rmax;
    }
    heap_sort(g, p, out, m);
    return m;
}

/* ---- public queries --------------------------------------------------------------- */

static ps_status check_query(const ps_grid *g, const ps_vec3 *point) {
    if (!point) return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: point is NULL");
    if (!ps__vec_finite(point))
        return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: point is not finite");
    return PS_OK;
}

/* Indices in h[0 .. m) (ascending) -> ids and distances. */
static void emit(const ps_grid_cells *g, const ps_vec3 *p, uint64_t *h, size_t m, ps_id *ids,
                 ps_real *dist) {
    for (size_t i = 0; i < m; i++) {
        uint64_t j = h[i];
        if (dist) dist[i] = PS_SQRT(ps__d2(&g->x[j], p));
        ids[i] = g->id[j];
    }
}

static size_t within(const ps_grid_cells *g, const ps_vec3 *p, ps_real r, size_t cap, ps_id *ids,
                     ps_real *dist) {
    const ps_real r2 = r * r;
    size_t total = 0, m = 0;
    ps_grid_runs it;
    uint32_t a, b;
    ps_grid_runs_begin(&it, g, p, r);
    while (ps_grid_runs_next(&it, &a, &b))
        for (uint32_t j = a; j < b; j++) {
            ps_real d2 = ps__d2(&g->x[j], p);
            if (!(d2 <= r2)) continue;
            total++;
            if (cap) offer(g, p, ids, &m, cap, j, d2);
        }
    if (cap) {
        heap_sort(g, p, ids, m);
        emit(g, p, ids, m, ids, dist);
    }
    return total;
}

ps_status ps_grid_within(const ps_grid *g, const ps_vec3 *point, ps_real radius, size_t cap,
                         ps_id *ids, ps_real *dist, size_t *total) {
    if (!g) return PS_ERR_INVALID_ARG;
    ps_status st = check_query(g, point);
    if (st != PS_OK) return st;
    if (!total || (cap && !ids))
        return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: total or ids is NULL");
    if (!radius_ok(radius))
        return ps__fail(g->w, PS_ERR_INVALID_ARG,
                        "grid query: radius must be finite and in [1e-15, 1e15], got %g", PS_RV(radius));
    ps_grid_cells c;
    ps_grid_cells_of(g, &c);
    *total = within(&c, point, radius, cap, ids, dist);
    return PS_OK;
}

ps_status ps_grid_nearest(const ps_grid *g, const ps_vec3 *point, size_t k, ps_real max_radius,
                          ps_id *ids, ps_real *dist, size_t *found) {
    if (!g) return PS_ERR_INVALID_ARG;
    ps_status st = check_query(g, point);
    if (st != PS_OK) return st;
    if (!found || !ids) return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: found or ids is NULL");
    if (k == 0) return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: k must be >= 1");
    if (!(max_radius == 0) && !radius_ok(max_radius))
        return ps__fail(g->w, PS_ERR_INVALID_ARG, "grid query: max_radius must be 0 (none) or "
                        "finite in [1e-15, 1e15], got %g", PS_RV(max_radius));
    ps_grid_cells c;
    ps_grid_cells_of(g, &c);
    size_t m = ps_grid_cells_knn(&c, point, k, max_radius, 0xFFFFFFFFu, ids);
    emit(&c, point, ids, m, ids, dist);
    *found = m;
    return PS_OK;
}

/* Particles a k-nearest query can return: finite ones within rmax (rmax 0: all). */
static size_t candidates(const ps_grid_cells *g, const ps_vec3 *p, ps_real rmax) {
    size_t c = 0;
    if (rmax > 0) return within(g, p, rmax, 0, NULL, NULL);
    for (size_t j = 0; j < g->n; j++) {
        ps_real d2 = ps__d2(&g->x[j], p);
        if (d2 == d2) c++;
    }
    return c;
}

ps_status ps_world_neighbors(ps_world *w, size_t n, const ps_vec3 *points, ps_real radius,
                             size_t k, uint32_t group, size_t cap, ps_id *ids, ps_real *dist,
                             size_t *offsets) {
    if (!w) return PS_ERR_INVALID_ARG;
    if (!offsets || (n && !points) || (cap && !ids))
        return ps__fail(w, PS_ERR_INVALID_ARG, "neighbors: offsets, points or ids is NULL");
    if (!(radius == 0) && !radius_ok(radius))
        return ps__fail(w, PS_ERR_INVALID_ARG, "neighbors: radius must be 0 (none, with k) or "
                        "finite in [1e-15, 1e15], got %g", PS_RV(radius));
    if (radius == 0 && k == 0)
        return ps__fail(w, PS_ERR_INVALID_ARG, "neighbors: give a radius > 0, k >= 1, or both");
    if (k > 0x7FFFFFFFu) return ps__fail(w, PS_ERR_INVALID_ARG, "neighbors: k is too large");
    for (size_t i = 0; i < n; i++)
        if (!ps__vec_finite(&points[i]))
            return ps__fail(w, PS_ERR_INVALID_ARG, "neighbors: point %zu is not finite", i);
    ps_grid *grid;
    ps_status st = ps_grid_create(w, w->count ? w->count : 1, 0, &grid);
    if (st != PS_OK) return st;
    build(grid, W_X(w), W_V(w), W_GROUPS(w), W_ID(w), w->count, group, radius,
          (uint32_t)(k ? k : 8));
    ps_grid_cells cells;
    ps_grid_cells_of(grid, &cells);
    const ps_grid_cells *g = &cells;
    size_t off = 0;
    for (size_t i = 0; i < n; i++) {
        offsets[i] = off;
        const ps_vec3 *p = &points[i];
        size_t room = off < cap ? cap - off : 0, got;
        if (k == 0) {
            got = within(g, p, radius, 0, NULL, NULL);
            if (got && got <= room) within(g, p, radius, got, ids + off, dist ? dist + off : NULL);
        } else {
            size_t want = k;
            if (k > room) { /* fewer candidates than k may still fit */
                want = candidates(g, p, radius);
                if (want > k) want = k;
            }
            got = want;
            if (want && want <= room) {
                got = ps_grid_cells_knn(g, p, want, radius, 0xFFFFFFFFu, ids + off);
                emit(g, p, ids + off, got, ids + off, dist ? dist + off : NULL);
            }
        }
        off += got;
    }
    offsets[n] = off;
    ps_grid_destroy(grid);
    return PS_OK;
}
