/* libparticle — damped Hooke springs between particles, and the chain and cloth builders.
 *
 * A spring system (class "spring", phase PS_PHASE_FORCE, not local) owns a table of
 * springs (a, b, ks, kd, rest). On particle a each spring adds, times the system weight,
 *
 *     F_a = -( ks (|l| - rest) + kd (dv . l) / |l| ) l / |l|,   l = x_a - x_b, dv = v_a - v_b,
 *
 * and F_b = -F_a on b. Damping acts along the spring only, so a spring is a central
 * force: it conserves momentum and angular momentum (about a pinned end too).
 * At |l| = 0 the direction is undefined: the spring exerts no force there (F = 0, never
 * NaN), which is also the limit of the elastic part of a rest-length-0 spring.
 * Potential energy ks (|l| - rest)^2 / 2 joins ps_world_potential_energy().
 *
 * Groups: F_a is added only if (groups of a & system group) != 0, F_b likewise for b (the
 * world's rule for every force system); a spring with one end outside the group acts on
 * the other end alone, like a spring to a kinematic anchor.
 *
 * Despawn: when a particle is despawned, every spring attached to it is removed from the
 * table (counted by ps_springs_removed()); the other springs keep their order.
 *
 * Spring indices are positions in the table, 0 .. count-1. New springs are appended;
 * removing springs (ps_springs_remove, a despawn) closes the gaps keeping the order, and
 * ps_springs_sort reorders: an index is stable only until one of those.
 *
 * Memory: the table is world memory (ps_world_alloc). Heap worlds start with room for
 * def.max_springs and grow; arena worlds fix the table at def.max_springs when the
 * system is added (reserve ps_springs_arena_bytes(max_springs) in def.arena_extra) and
 * answer PS_ERR_CAPACITY when it is full.
 *
 * In the minimal (MCU) build unless -DPS_NO_SPRING (which also removes the builders).
 * -DPS_NO_SPRING_BUILDERS (firmware builds, docs/mcu.md) keeps the spring force and
 * compiles out the builders below (src/systems/spring_builders.c): ps_chain, ps_cloth
 * and the rest of the builders section do not exist then (not declared).
 *
 * Thread safety: as world.h says: everything here belongs to one world and runs on
 * the thread that uses that world; no two calls on one world (or on its systems) may
 * run at the same time. The *_def_default() functions may be called from any thread. */
#ifndef PARTICLE_SPRING_H
#define PARTICLE_SPRING_H

#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ps_spring_def {
    uint32_t max_springs; /* table capacity reserved at creation (arena worlds: fixed); default 0 */
} ps_spring_def;
ps_spring_def ps_spring_def_default(void);
extern const ps_system_class ps_spring_class;
ps_status ps_add_springs(ps_world *w, const ps_spring_def *def, ps_system **out);

/* Arena bytes a spring system with this max_springs takes (add it to def.arena_extra). */
size_t ps_springs_arena_bytes(uint32_t max_springs);

/* One spring, as ps_springs_get reports it. */
typedef struct ps_spring {
    ps_id a, b;
    ps_real ks;   /* N/m, finite, >= 0 */
    ps_real kd;   /* kg/s (N s/m), finite, >= 0 */
    ps_real rest; /* m, finite, >= 0 */
} ps_spring;

/* Adds n springs, all or nothing. pairs holds 2n ids: a0, b0, a1, b1, ... ks and kd
 * hold n values each; rest holds n values, or is NULL: each spring's rest length is then
 * the current distance of its particles. Rejected (PS_ERR_INVALID_ARG, nothing added): a
 * NULL array, ks/kd/rest negative, NaN or infinite, a == b. A null or stale id:
 * PS_ERR_STALE_ID. A full arena table: PS_ERR_CAPACITY. *out_first (may be NULL) gets the
 * index of the first new spring; the others follow it. s must be a spring system. */
ps_status ps_springs_add(ps_system *s, size_t n, const ps_id *pairs, const ps_real *ks,
                         const ps_real *kd, const ps_real *rest, size_t *out_first);

/* The same with one ks and one kd for all n springs, rest lengths = current distances. */
ps_status ps_springs_add_uniform(ps_system *s, size_t n, const ps_id *pairs, ps_real ks,
                                 ps_real kd, size_t *out_first);

/* Removes the springs at n distinct indices (any order), all or nothing: an index out of
 * range or repeated rejects the batch. The rest keep their order. */
ps_status ps_springs_remove(ps_system *s, size_t n, const size_t *indices);
ps_status ps_springs_clear(ps_system *s);

/* Changes one spring's parameters (same rules as ps_springs_add; rest >= 0). */
ps_status ps_springs_set(ps_system *s, size_t index, ps_real ks, ps_real kd, ps_real rest);

/* Live springs in the table (0 if s is not a spring system). */
size_t ps_springs_count(ps_system *s);
/* Springs removed because one of their particles was despawned, since creation. */
uint64_t ps_springs_removed(ps_system *s);
/* Table capacity (heap worlds grow it; arena worlds: def.max_springs). */
size_t ps_springs_capacity(ps_system *s);
/* Heap worlds: room for at least `capacity` springs (arena worlds: PS_ERR_CAPACITY past
 * their fixed capacity). */
ps_status ps_springs_reserve(ps_system *s, size_t capacity);

ps_status ps_springs_get(ps_system *s, size_t index, ps_spring *out);
/* Copies springs first .. first+n-1 out; every output may be NULL. pairs gets 2n ids. */
ps_status ps_springs_read(ps_system *s, size_t first, size_t n, ps_id *pairs, ps_real *ks,
                          ps_real *kd, ps_real *rest);
/* Current length |x_a - x_b| of spring `index`. */
ps_status ps_springs_length(ps_system *s, size_t index, ps_real *out);

/* Sorts the table by (row of a, row of b) so that the force pass walks the particle
 * columns in order (builders already emit their springs that way). Deterministic;
 * indices change. */
ps_status ps_springs_sort(ps_system *s);

/* ---- builders (not with -DPS_NO_SPRING_BUILDERS) --------------------------------- */
#ifndef PS_NO_SPRING_BUILDERS

/* A chain: n >= 2 particles of mass `mass` evenly spaced from start to end (both ends
 * included; start != end), consecutive ones joined by n - 1 springs (ks, kd, rest = the
 * spacing) added to the spring system `springs` of the same world. out_ids (required)
 * gets the n ids from start to end; *out_first_spring (may be NULL) the index of the
 * first spring, spring k joining particles k and k + 1. All or nothing: on any error no
 * particle is spawned and no spring is added. Pin ends with ps_set_pinned. */
ps_status ps_chain(ps_world *w, ps_system *springs, size_t n, const ps_vec3 *start,
                   const ps_vec3 *end, ps_real ks, ps_real kd, ps_real mass, ps_id *out_ids,
                   size_t *out_first_spring);

/* Pinning masks for ps_cloth_def.pin. "Top" is grid row j = 0, "left" is column i = 0. */
#define PS_PIN_TOP_LEFT 1u
#define PS_PIN_TOP_RIGHT 2u
#define PS_PIN_BOTTOM_LEFT 4u
#define PS_PIN_BOTTOM_RIGHT 8u
#define PS_PIN_TOP_EDGE 16u
#define PS_PIN_BOTTOM_EDGE 32u
#define PS_PIN_LEFT_EDGE 64u
#define PS_PIN_RIGHT_EDGE 128u

/* Spring kinds of a cloth, in ps_cloth_def.ks / .kd. */
#define PS_CLOTH_STRUCTURAL 0 /* (i,j)-(i+1,j) and (i,j)-(i,j+1) */
#define PS_CLOTH_SHEAR 1      /* (i,j)-(i+1,j+1) and (i,j)-(i-1,j+1) */
#define PS_CLOTH_BEND 2       /* (i,j)-(i+2,j) and (i,j)-(i,j+2) */

typedef struct ps_cloth_def {
    uint32_t nx, ny;   /* particles along u and along v, each >= 2; default 10 x 10 */
    ps_real spacing;   /* m between neighbours, finite, > 0; default 0.1 */
    ps_vec3 origin;    /* position of particle (0, 0), the top-left corner; default 0 */
    ps_vec3 u, v;      /* grid directions (scaled by spacing): particle (i, j) is at
                          origin + spacing (i u + j v); default u = (1,0,0), v = (0,-1,0):
                          a vertical sheet in the x-y plane hanging down from row 0 */
    ps_real mass;      /* kg per particle, finite, > 0; default 0.01 */
    ps_real ks[3];     /* N/m per kind (PS_CLOTH_*), finite, >= 0; default 500, 200, 50 */
    ps_real kd[3];     /* kg/s per kind, finite, >= 0; default 0.05, 0.02, 0.01 */
    int shear, bend;   /* make shear / bend springs; default 1, 1 */
    unsigned pin;      /* PS_PIN_* mask of particles to pin; default top-left | top-right */
} ps_cloth_def;
ps_cloth_def ps_cloth_def_default(void);

/* Number of springs ps_cloth makes for def (0 if def is invalid). */
size_t ps_cloth_spring_count(const ps_cloth_def *def);

/* A cloth: nx * ny particles, out_ids[j * nx + i] is particle (i, j) (required, nx*ny
 * entries); the springs go into `springs` with rest = current distances, ordered by
 * their first particle a (for each particle in turn: structural right, structural down,
 * shear down-right, shear down-left, bend right, bend down) so that the force pass walks
 * the columns in order.
 * *out_first_spring and *out_nsprings may be NULL. All or nothing, like ps_chain. */
ps_status ps_cloth(ps_world *w, ps_system *springs, const ps_cloth_def *def, ps_id *out_ids,
                   size_t *out_first_spring, size_t *out_nsprings);
#endif /* PS_NO_SPRING_BUILDERS */

#ifdef __cplusplus
}
#endif
#endif
