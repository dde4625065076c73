/* libparticle — the mouse spring: how a user touches a simulation.
 *
 * A mouse system (class "mouse", phase PS_PHASE_FORCE) holds at most one particle with
 * a damped spring of rest length 0 to a kinematic pointer p. On the held particle it
 * adds, times the system weight,
 *
 *     F = -( ks |l| + kd (v . l) / |l| ) l / |l|,   l = x - p,
 *
 * the spring law of spring.h with rest 0 and the pointer's velocity taken as zero. The
 * pointer is kinematic and piecewise constant: it sits at the point given to
 * ps_mouse_grab / ps_mouse_move and jumps only at those calls, so during a step it does
 * not move and its velocity is zero; the damping acts on the particle's own velocity
 * along the spring. At |l| = 0 the force is zero (never NaN), the limit of ks l.
 * Like every spring here it is a central force: it conserves the held particle's angular
 * momentum about the pointer, so a particle swinging past the pointer keeps circling it
 * (on a shrinking orbit only if something else, e.g. drag, damps the sideways motion).
 * Potential energy ks |l|^2 / 2 joins ps_world_potential_energy().
 *
 * If the held particle is despawned the mouse releases it. Snapshots keep the held
 * particle and the pointer. The state takes ps_mouse_arena_bytes() of an arena world's
 * def.arena_extra.
 *
 * In the minimal (MCU) build unless -DPS_NO_MOUSE.
 *
 * Thread safety: as world.h says: everything here belongs to one world and runs on
 * the thread that uses that world; no two calls on one world (or on its systems) may
 * run at the same time. The *_def_default() functions may be called from any thread. */
#ifndef PARTICLE_MOUSE_H
#define PARTICLE_MOUSE_H

#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ps_mouse_def {
    ps_real ks; /* N/m, finite, >= 0; default 50 */
    ps_real kd; /* kg/s, finite, >= 0; default 2 */
} ps_mouse_def;
ps_mouse_def ps_mouse_def_default(void);
extern const ps_system_class ps_mouse_class;
ps_status ps_add_mouse(ps_world *w, const ps_mouse_def *def, ps_system **out);

/* Arena bytes of a mouse system's state (add it to def.arena_extra). */
size_t ps_mouse_arena_bytes(void);

/* Puts the pointer at `point` and grabs the nearest unpinned particle of the system's
 * group within `radius` (> 0; +infinity: any distance) of it; a tie goes to the lower row.
 * PS_OK: *out_id (may be NULL) is the particle, now held (a particle held before is let
 * go). PS_ERR_NOT_FOUND: no such particle; *out_id = PS_NULL_ID and nothing changes.
 * A non-finite point or a radius that is NaN or <= 0: PS_ERR_INVALID_ARG, nothing changes. */
ps_status ps_mouse_grab(ps_system *s, const ps_vec3 *point, ps_real radius, ps_id *out_id);

/* Moves the pointer (finite point). Allowed while nothing is held. */
ps_status ps_mouse_move(ps_system *s, const ps_vec3 *point);

/* Lets the held particle go (no-op if nothing is held). */
ps_status ps_mouse_release(ps_system *s);

/* The held particle, or PS_NULL_ID (also if s is not a mouse system). */
ps_id ps_mouse_held(ps_system *s);
/* The pointer position. */
ps_status ps_mouse_pointer(ps_system *s, ps_vec3 *out);

#ifdef __cplusplus
}
#endif
#endif
