/* libparticle — the built-in force systems: one def struct, one default function and
 * one ps_add_* per plugin. Each is also a ps_system_class (ps_find_system_class(name)).
 * All of them are in the minimal (MCU) build unless its plugin switch leaves them out.
 *
 * Thread safety: as world.h says: everything here belongs to one world and runs on
 * the thread that uses that world; no two calls on one world (or on its systems) may
 * run at the same time. The *_def_default() functions may be called from any thread. */
#ifndef PARTICLE_SYSTEMS_H
#define PARTICLE_SYSTEMS_H

#include "system.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Gravity: F = m g on every unpinned particle of the group. Potential -m g.x. */
typedef struct ps_gravity_def {
    ps_vec3 g; /* m/s^2, finite; default (0, -9.81, 0) */
} ps_gravity_def;
ps_gravity_def ps_gravity_def_default(void);
extern const ps_system_class ps_gravity_class;
ps_status ps_add_gravity(ps_world *w, const ps_gravity_def *def, ps_system **out);

/* Viscous drag: F = -kd v. */
typedef struct ps_drag_def {
    ps_real kd; /* kg/s, finite, >= 0; default 0.1 */
} ps_drag_def;
ps_drag_def ps_drag_def_default(void);
extern const ps_system_class ps_drag_class;
ps_status ps_add_drag(ps_world *w, const ps_drag_def *def, ps_system **out);

/* Wind: F = k (w - v), the drag of a particle in air moving at the uniform velocity w.
 * (A spatial/turbulent field is a later extension of this def.) */
typedef struct ps_wind_def {
    ps_vec3 velocity; /* m/s, finite; default (1, 0, 0) */
    ps_real k;        /* kg/s, finite, >= 0; default 0.1 */
} ps_wind_def;
ps_wind_def ps_wind_def_default(void);
extern const ps_system_class ps_wind_class;
ps_status ps_add_wind(ps_world *w, const ps_wind_def *def, ps_system **out);

#ifdef __cplusplus
}
#endif
#endif
