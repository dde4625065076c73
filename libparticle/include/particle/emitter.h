/* libparticle — emitters: particles spawned at a steady rate, each with a lifetime.
 *
 * An emitter (class "emitter", phase PS_PHASE_EMIT) spawns `rate` particles per second
 * of simulated time. The count is exact over time: the fractional emissions of every
 * step are carried over, so after a time T of steps it has emitted floor(rate T) or one
 * fewer (round-off in the sum of rate * dt), whatever the step sizes.
 *
 * When: the emit phase runs once per step, after the step has been accepted (see
 * system.h): the particles due in the step [t, t + dt] are spawned at its end, and the
 * emitter's particles whose lifetime ran out by t + dt are despawned there. So the row
 * count never changes inside a step (the guard's backup and every plugin's row caches
 * rely on that), and a step the guard refuses changes nothing, the emitter included.
 * Between steps every particle of an emitter is younger than its lifetime.
 *
 * Each particle, drawn from the world's random stream (ps_world_random_real, in a fixed
 * order, so the same seed gives the same particles):
 *   position  pos + radius * u,   velocity  vel + spread * u'   (u, u' uniform in the
 *             unit ball; no draw when radius or spread is 0)
 *   then moved ballistically (x += v a) by its age a at the end of the step: a particle
 *   due at time te in the step is a = t + dt - te old when it appears, so a stream
 *   stays a stream at any step size (forces act on it from the next step).
 *   mass `mass`, group mask `groups`; it expires at te + lifetime (lifetime 0: never).
 * A particle whose lifetime is not longer than its age at the end of the step is
 * counted as emitted and expired and never spawned.
 *
 * Lifetimes: every particle of an emitter has a row in the plugin column
 * PS_EMITTER_COLUMN ("emitter"): its expiry time (+infinity: never) and the emitter that
 * owns it (0: not emitted). Particles spawned otherwise have owner 0 and never expire.
 * An emitter expires only its own particles; a removed emitter's particles stay (and no
 * longer expire). Despawning an emitted particle by hand is fine.
 *
 * Limits: at most max_alive of its particles alive at once (0: no limit), at most
 * PS_EMITTER_MAX_BURST spawned per step, and no more than the world holds (an arena
 * world's capacity, or what the host allocator gives). Emissions past a limit are not
 * an error: they are dropped and counted (ps_emitter_stats), like a game's particle
 * budget. The emitter never makes a step fail.
 *
 * Snapshots keep the carried-over fraction and the counters; the column is a world
 * column and is saved with the rows. Arena worlds: add ps_emitter_arena_bytes(capacity)
 * to def.arena_extra for the first emitter (the column is shared by all of them) and
 * ps_emitter_arena_bytes(0) for each further one.
 *
 * In the minimal (MCU) build unless -DPS_NO_EMITTER.
 *
 * Thread safety: as world.h says: everything here belongs to one world and runs on
 * the thread that uses that world; no two calls on one world (or on its systems) may
 * run at the same time. The *_def_default() functions may be called from any thread. */
#ifndef PARTICLE_EMITTER_H
#define PARTICLE_EMITTER_H

#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PS_EMITTER_COLUMN "emitter"
#define PS_EMITTER_MAX_BURST 65536u /* particles one emitter spawns in one step, at most */
#define PS_EMITTER_MAX_RATE ((ps_real)1e9)   /* particles per second */
#define PS_EMITTER_MAX_COORD ((ps_real)1e15) /* bound of |pos|, |vel| components, radius, spread */

typedef struct ps_emitter_def {
    ps_real rate;       /* particles per second, finite, in [0, PS_EMITTER_MAX_RATE]; default 10 */
    ps_vec3 pos;        /* m: centre of the emission ball; default (0, 0, 0) */
    ps_real radius;     /* m, >= 0: positions uniform in a ball of this radius; default 0 */
    ps_vec3 vel;        /* m/s: mean initial velocity; default (0, 5, 0) */
    ps_real spread;     /* m/s, >= 0: a uniform random vector in a ball of this radius is
                           added to vel; default 1 */
    ps_real lifetime;   /* s, finite, >= 0: age at which a particle expires; 0 = never;
                           default 2 */
    ps_real mass;       /* kg, finite, > 0; default 1 */
    uint32_t groups;    /* group mask of the particles it spawns; default 1 */
    uint32_t max_alive; /* its particles alive at once, at most (0: no limit); default 0 */
} ps_emitter_def;
ps_emitter_def ps_emitter_def_default(void);
extern const ps_system_class ps_emitter_class;
ps_status ps_add_emitter(ps_world *w, const ps_emitter_def *def, ps_system **out);

/* A row of the PS_EMITTER_COLUMN column (ps_world_find_column, ps_world_column). */
typedef struct ps_emitter_particle {
    ps_real expires; /* world time at which it is despawned; +infinity: never */
    uint32_t owner;  /* the emitter (ps_emitter_stats().tag), 0: not an emitted particle */
} ps_emitter_particle;

typedef struct ps_emitter_stats {
    uint64_t emitted; /* particles due so far (spawned, or born expired), dropped included */
    uint64_t spawned; /* of those, spawned */
    uint64_t expired; /* removed at the end of their lifetime (or born expired) */
    uint64_t dropped; /* not spawned: max_alive, PS_EMITTER_MAX_BURST, world full, no memory */
    uint64_t alive;   /* its particles alive now */
    uint32_t tag;     /* its owner value in the column */
} ps_emitter_stats;

/* Counters of an emitter (alive is counted now). PS_ERR_INVALID_ARG if s is not one. */
ps_status ps_emitter_stats_get(const ps_system *s, ps_emitter_stats *out);

/* Arena bytes of an emitter in a world of this capacity (0: its state alone, when the
 * column exists already). */
size_t ps_emitter_arena_bytes(size_t capacity);

#ifdef __cplusplus
}
#endif
#endif
