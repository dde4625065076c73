/* Internal to the library: the world's layout, the integrator interface, helpers.
 * Plugins inside libparticle/src may include it; users and bindings may not. */
#ifndef PS_INTERNAL_H
#define PS_INTERNAL_H

#include <math.h>
#include <string.h>
#include "particle/particle.h"

#ifdef PS_FLOAT
#define PS_SQRT sqrtf
#define PS_EXP expf
#define PS_FABS fabsf
#define PS_R(x) ((ps_real)(x##f))
#else
#define PS_SQRT sqrt
#define PS_EXP exp
#define PS_FABS fabs
#define PS_R(x) ((ps_real)(x))
#endif

#define PS_ISFINITE(x) ((x) - (x) == (x) - (x)) /* false for NaN and +-Inf, no libm */

/* Rows per chunk when every force is local: the chunk's state and every integrator stage
 * stay in cache. The chunk scratch is (1 + PS_MAX_SCRATCH) * PS_CHUNK vec3 of every world,
 * so the no-heap (microcontroller) build, which has no cache to fill and little RAM,
 * uses 64 rows: 4.5 KiB of floats instead of 18 KiB. -DPS_CHUNK=n overrides. */
#ifndef PS_CHUNK
#ifdef PS_NO_HEAP
#define PS_CHUNK 64
#else
#define PS_CHUNK 256
#endif
#endif
#define PS_MAX_SCRATCH 5      /* vec3 scratch arrays an integrator may ask for */
#define PS_MAX_COLUMNS 24     /* built-in + plugin columns */
#define PS_COLUMN_NAME 24
#define PS_PARAMS_MAX 256     /* largest def struct a system can hold */
#define PS_ERR_MAX 200
#define PS_ROW_NONE 0xFFFFFFFFu
#define PS_MAX_SUBSTEPS 1000000
#define PS_MAX_SYSTEMS 64      /* upper bound of def.max_systems */

enum {
    PS_COL_X = 0, PS_COL_V, PS_COL_F, PS_COL_M, PS_COL_IM, PS_COL_GROUPS, PS_COL_ID,
    PS_COL_BUILTIN
};
/* slot_row[] of a free slot: PS_SLOT_FREE | p, where the ID column's row p (count <= p <
 * count + nfree) holds the id the slot hands out next. Retired slots: PS_ROW_NONE. */
#define PS_SLOT_FREE 0x80000000u

typedef struct ps_column {
    char name[PS_COLUMN_NAME];
    size_t esize;
    void *data;  /* NULL only for the force column of a def.local_only world */
} ps_column;

/* Arrays of `cap` vec3 that are never moved with rows: integrator scratch, backup. */
typedef struct ps_scratch {
    ps_vec3 *full[PS_MAX_SCRATCH]; /* non-local mode: one per integrator array */
    int nfull;
    ps_vec3 *bx, *bv;              /* guard backup of x and v */
    ps_vec3 *chunk;                /* (1 + PS_MAX_SCRATCH) * PS_CHUNK vec3 */
} ps_scratch;

struct ps_system {
    const ps_system_class *cls;
    ps_world *world;
    ps_real weight;
    uint32_t group;
    int enabled;
    uint32_t seq;   /* insertion order: run order within a phase */
    void *state;
    union {
        unsigned char bytes[PS_PARAMS_MAX];
        double align_d;
        uint64_t align_u;
        void *align_p;
    } params;
};

/* A block of rows the integrator advances: all rows, or one chunk. */
typedef struct ps_block {
    ps_world *w;
    size_t row0, n;
    ps_vec3 *x, *v;              /* the world's state at rows row0.. */
    ps_vec3 *a;                  /* acceleration scratch, n */
    ps_vec3 *s[PS_MAX_SCRATCH];  /* integrator scratch, n each */
    int full;
    int sub, nsub;               /* this sub-step's index in the frame step, and their number */
    int lin_only;                /* no force system adds anything to these rows (see below) */
} ps_block;

typedef struct ps_integrator_class {
    const char *name;
    int scratch;      /* vec3 scratch arrays it needs (<= PS_MAX_SCRATCH) */
    int whole_state;  /* 1: always all rows at once (never chunked) */
    /* Advance the block by h from time t. */
    ps_status (*step)(const ps_block *b, ps_real t, ps_real h);
    /* Optional per-world state (w->integ_state; the built-in integrators have none).
     * init builds a fresh state for `cap` rows into *state without touching the world's
     * current one (called at creation, by ps_world_set_integrator and by ps_world_reserve,
     * so that nothing allocates during a step); fini frees a state (NULL allowed). */
    ps_status (*init)(ps_world *w, size_t cap, void **state);
    void (*fini)(ps_world *w, void *state);
} ps_integrator_class;

/* What a step decided at its start: the systems that run, and the folded forces. */
typedef struct ps_plan {
    ps_system *force[PS_MAX_SYSTEMS]; /* PS_PHASE_FORCE then PS_PHASE_LATE_FORCE, not folded */
    size_t nforce;
    ps_system *other[PS_PHASE_COUNT][PS_MAX_SYSTEMS];
    size_t nother[PS_PHASE_COUNT];
    ps_system *begin[PS_MAX_SYSTEMS]; /* systems with a begin hook, in run order */
    size_t nbegin;
    ps_linear lin;          /* folded linear forces, weights applied */
    int local;              /* every force in `force` is local: chunk the rows */
    /* Work a plugin (the colliders) fuses into integrate()'s chunk loop when the plan is
     * local, set by its begin hook (plan() clears it every step). For each chunk of rows
     * [row0, row0 + n): chunk_pre before the integrator advances it, with sx, sv the
     * chunk's s_n if the step already keeps it (the guard's backup of this sub-step),
     * else NULL; it sets *lin_only = 1 if no force system of the plan adds anything to
     * these rows (the chunk then takes the integrator's folded-only path: the same
     * arithmetic). chunk_post after the integrator (the chunk scratch is free again). */
    ps_status (*chunk_pre)(void *ctx, size_t row0, size_t n, const ps_vec3 *sx,
                           const ps_vec3 *sv, int *lin_only);
    ps_status (*chunk_post)(void *ctx, size_t row0, size_t n);
    void *chunk_ctx;
} ps_plan;

struct ps_world {
    ps_allocator alloc;
    int arena;               /* 1: all memory from [arena_base, arena_base + arena_size) */
    unsigned char *arena_base;
    size_t arena_size, arena_used;
    size_t heap_bytes;       /* heap worlds: bytes of the live blocks from ps__alloc */

    size_t count, cap;
    ps_column cols[PS_MAX_COLUMNS];
    int ncols;

    /* Ids: the row of each slot (ps_id = generation << 32 | slot). The free slots' next
     * ids wait in the ID column's rows [count, count + nfree): a spawn takes row count's,
     * a despawn leaves the freed slot's next id in the row it vacates. No generation
     * array: a live slot's generation is in its row's id. */
    uint32_t *slot_row;      /* row of a live slot; PS_SLOT_FREE | p; PS_ROW_NONE: retired */
    uint32_t nslots;         /* slots ever used */
    uint32_t nfree;          /* free (reusable) slots */
    int local_only;          /* def.local_only: no force column, no whole-state scratch */

    ps_system *systems;      /* max_systems entries */
    ps_system **order;       /* live systems in run order */
    size_t nsystems, max_systems;
    uint32_t next_seq;

    const ps_integrator_class *integ;
    void *integ_state;       /* integ->init's state, or NULL */
    char integ_name[32];
    ps_real rtol, atol;
    int substeps;
    int guard;

    ps_scratch scr;
    ps_plan plan;
    ps_real time;
    uint64_t steps;
    uint64_t rng[4];

    char err[PS_ERR_MAX];
    ps_id bad_id;
    int busy;                /* PS__BUSY_*: which hooks are running (system.h) */

    uint64_t eval_id;        /* force evaluations so far (step.c): keys per-evaluation caches */
    ps_grid *grids;          /* neighbour grids of this world (src/spatial): shared builds */
};

#define W_X(w) ((ps_vec3 *)(w)->cols[PS_COL_X].data)
#define W_V(w) ((ps_vec3 *)(w)->cols[PS_COL_V].data)
#define W_F(w) ((ps_vec3 *)(w)->cols[PS_COL_F].data)
#define W_M(w) ((ps_real *)(w)->cols[PS_COL_M].data)
#define W_IM(w) ((ps_real *)(w)->cols[PS_COL_IM].data)
#define W_GROUPS(w) ((uint32_t *)(w)->cols[PS_COL_GROUPS].data)
#define W_ID(w) ((ps_id *)(w)->cols[PS_COL_ID].data)

/* errors.c: set the message (a tiny printf: %s %d %u %zu %llu, and %g for a ps_real
 * passed as PS_RV(x): a struct, so the float build never promotes to double). */
typedef struct ps_rbox { ps_real v; } ps_rbox;
#define PS_RV(x) ((ps_rbox){(ps_real)(x)})
#ifndef PS_NO_ERROR_TEXT
ps_status ps__fail(ps_world *w, ps_status st, const char *fmt, ...);
size_t ps__format(char *out, size_t size, const char *fmt, ...);
#else
/* -DPS_NO_ERROR_TEXT (firmware; docs/mcu.md): no formatter and no message texts in the
 * image; the world's last error is the status name ("PS_ERR_INVALID_ARG"), a validate
 * hook's message is empty. The format and its arguments are not evaluated: none may have
 * side effects, and a variable used only in a message needs a (void) use of its own. */
ps_status ps__fail_status(ps_world *w, ps_status st);
#define ps__fail(w, st, ...) ps__fail_status((w), (st))
static inline size_t ps__format_none(char *out, size_t size) {
    if (out && size) out[0] = '\0';
    return 0;
}
#define ps__format(out, size, ...) ps__format_none((out), (size))
#endif
void ps__clear_error(ps_world *w);
/* Copies the string src into out (size bytes, truncated, always terminated). */
void ps__copy_str(char *out, size_t size, const char *src);

/* Hooks run while the world is busy (system.h, "What a hook may call"): during the
 * sub-steps (begin, force, collide, post hooks; ps_world_compute_forces) nothing that
 * changes the world's structure, settings or rows may run; during the emit phase
 * spawning and despawning may (emitters do), the rest still not. A refused call answers
 * PS_ERR_BUSY (PS__ENTER at its top). */
#define PS__BUSY_EMIT 1
#define PS__BUSY_STEP 2
/* The check at the top of a public call: PS_ERR_INVALID_ARG for a NULL world,
 * PS_ERR_BUSY if hooks are running that `allow` (0: none, PS__BUSY_EMIT: emit hooks
 * may make this call) does not cover; else PS_OK. One out-of-line call per site: the
 * firmware build's code size counts every byte. */
ps_status ps__enter(ps_world *w, int allow);
#define PS__ENTER(w, allow)                                 \
    do {                                                    \
        ps_status enter_ = ps__enter((w), (allow));         \
        if (enter_ != PS_OK) return enter_;                 \
    } while (0)

/* memory.c */
#ifndef PS_NO_HEAP
ps_allocator ps__default_allocator(void);
#endif
void *ps__alloc(ps_world *w, size_t size);
void ps__free(ps_world *w, void *p, size_t size);
void ps__arena_unpoison(ps_world *w); /* sanitizer builds: the arena back to the caller */
size_t ps__align_up(size_t n, size_t a);
void ps__arena_rewind(ps_world *w, size_t used); /* everything past `used` given back */

/* world.c */
ps_status ps__ensure_scratch(ps_world *w, const ps_integrator_class *ic);

/* A mass the world accepts: finite, > 0, with a finite, non-zero 1/m (a denormal mass
 * would make the inverse mass infinite). Spawn, the setters and the loader share it. */
static inline int ps__mass_ok(ps_real m) {
    return PS_ISFINITE(m) && m > 0 && PS_ISFINITE(1 / m) && 1 / m > 0;
}

/* Validate-then-commit for calls that grow the world's structure (add a system, load a
 * snapshot into an arena): take a mark, do the fallible steps, and on failure undo to
 * the mark -- the plugin columns added since are removed and freed, and an arena gets
 * back every byte allocated since (its bump pointer returns to the mark; nothing
 * allocated after the mark may stay alive). */
typedef struct ps__mark {
    int ncols;
    size_t arena_used;
} ps__mark;
static inline ps__mark ps__mark_take(const ps_world *w) {
    ps__mark m;
    m.ncols = w->ncols;
    m.arena_used = w->arena_used;
    return m;
}
void ps__mark_undo(ps_world *w, const ps__mark *m);

/* registry.c */
const ps_integrator_class *ps__find_integrator(const char *name);

/* step.c: accelerations of the block's rows at (t, x, v) into a. */
ps_status ps__block_accel(const ps_block *b, ps_real t, const ps_vec3 *x, const ps_vec3 *v,
                          ps_vec3 *a);

/* step.c: advances rows row0 .. row0 + n - 1 (n <= PS_CHUNK) from the state (x[i], v[i])
 * -- not the world's columns -- by h from time t with the world's integrator, the same
 * update the step applies to them. For colliders re-running a particle's path inside a
 * step (after the integrator, during PS_PHASE_COLLIDE or the plan's chunk_post: it uses
 * the chunk scratch). lin_only: the caller knows that no force system adds anything to
 * these rows, so the integrator may take its folded-only path (the same arithmetic).
 * Only when the step's plan is local (every force local, integrator not whole-state):
 * else PS_ERR_UNSUPPORTED. */
ps_status ps__integrate_rows(ps_world *w, size_t row0, size_t n, ps_vec3 *x, ps_vec3 *v,
                             ps_real t, ps_real h, int lin_only);

/* Internal class flag (not in system.h): a collide-phase class whose apply() adds the
 * folded linear forces (ps_plan.lin) itself where it needs a row's total force (the
 * colliders' contact force), so plan() keeps folding them with it present. A late force
 * without it reads the accumulated force: then nothing is folded. */
#define PS__SYSTEM_SEES_FOLDED 0x100u

/* The block's accelerations come from the folded linear forces alone: the plan has no
 * other force system, or the caller knows that none adds anything to these rows
 * (ps_block.lin_only: a collider's quiet chunk). ps__block_accel then skips the force
 * pass, and the integrators take their one-pass loop. */
static inline int ps__lin_only(const ps_block *b) {
    return b->lin_only || b->w->plan.nforce == 0;
}

/* PS_NO_FAST_PATHS (a code-size switch for firmware, docs/mcu.md): the integrators
 * leave out their one-pass loops for a plan of folded linear forces only (below) and
 * take their general path, which computes bit-for-bit the same state in two passes.
 *
 * The acceleration of one row from the folded linear forces alone (the step's plan has
 * plan.nforce == 0): a = g [unpinned] + k (F - c v), k = inverse mass. ps__block_accel
 * computes exactly this; integrators inline it into their own pass in that case (one
 * pass over the rows instead of two), with bit-for-bit the same result. */
static inline ps_vec3 ps__lin_accel(const ps_linear *L, ps_real k, const ps_vec3 *v) {
    ps_real g = k != 0 ? 1 : 0;
    ps_vec3 a;
    a.x = g * L->accel.x + k * (L->force.x - L->damping * v->x);
    a.y = g * L->accel.y + k * (L->force.y - L->damping * v->y);
    a.z = g * L->accel.z + k * (L->force.z - L->damping * v->z);
    return a;
}

/* The seed's damped spring, shared by springs and the mouse: with l = (lx, ly, lz) =
 * x_a - x_b and dv = v_a - v_b, the force on a is
 *   F_a = -weight (ks (|l| - rest) + kd (dv.l)/|l|) l/|l|   (F_b = -F_a).
 * At |l| = 0 there is no direction: returns 0 and leaves *fa alone (no force, no NaN). */
static inline int ps__spring_force(ps_real lx, ps_real ly, ps_real lz, ps_real dvx, ps_real dvy,
                                   ps_real dvz, ps_real ks, ps_real kd, ps_real rest,
                                   ps_real weight, ps_vec3 *fa) {
    const ps_real l2 = lx * lx + ly * ly + lz * lz;
    if (!(l2 > 0)) return 0;
    const ps_real len = PS_SQRT(l2), inv = 1 / len;
    const ps_real nx = lx * inv, ny = ly * inv, nz = lz * inv;
    const ps_real dvn = dvx * nx + dvy * ny + dvz * nz;
    const ps_real fm = -weight * (ks * (len - rest) + kd * dvn);
    fa->x = fm * nx;
    fa->y = fm * ny;
    fa->z = fm * nz;
    return 1;
}

/* Vector helpers. */
#ifdef PS_NO_ERROR_TEXT
/* the size-first firmware build: one copy (errors.c) instead of one per caller */
int ps__vec_finite(const ps_vec3 *a);
#else
static inline int ps__vec_finite(const ps_vec3 *a) {
    return PS_ISFINITE(a->x) && PS_ISFINITE(a->y) && PS_ISFINITE(a->z);
}
#endif

#endif
