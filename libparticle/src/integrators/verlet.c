/* Velocity Verlet: v_half = v + h/2 a0, x' = x + h v_half, v' = v_half + h/2 a1.
 * Second order and symplectic for position-dependent forces; it conserves
 * w^2 x^2 + v^2 / (1 - w^2 h^2 / 4) of a harmonic oscillator exactly.
 *
 * a1 = a(t + h, x', v*) needs a velocity at t + h; we use the prediction
 * v* = v + h a0 (error O(h^2)), which keeps the method second order when forces also
 * depend on velocity (drag, wind, spring damping) and changes nothing when they don't.
 * Two force evaluations per step: a0 is recomputed rather than kept from the last step,
 * so that edits of x or v between steps and snapshots need no cached state. */
#include "../core/internal.h"

static ps_status step(const ps_block *b, ps_real t, ps_real h) {
    ps_vec3 *x = b->x, *v = b->v, *a = b->a, *vh = b->s[0];
    const ps_real hh = h / 2;
#ifndef PS_NO_FAST_PATHS /* (internal.h: the general path below gives the same bits) */
    if (ps__lin_only(b)) {
        /* folded forces only: one pass, the same arithmetic as below */
        const ps_linear L = b->w->plan.lin;
        const ps_real *im = ps_world_inv_masses(b->w) + b->row0;
        for (size_t i = 0; i < b->n; i++) {
            const ps_vec3 a0 = ps__lin_accel(&L, im[i], &v[i]);
            ps_vec3 h1, vp;
            h1.x = v[i].x + hh * a0.x;
            h1.y = v[i].y + hh * a0.y;
            h1.z = v[i].z + hh * a0.z;
            x[i].x += h * h1.x;
            x[i].y += h * h1.y;
            x[i].z += h * h1.z;
            vp.x = v[i].x + h * a0.x;
            vp.y = v[i].y + h * a0.y;
            vp.z = v[i].z + h * a0.z;
            const ps_vec3 a1 = ps__lin_accel(&L, im[i], &vp);
            v[i].x = h1.x + hh * a1.x;
            v[i].y = h1.y + hh * a1.y;
            v[i].z = h1.z + hh * a1.z;
        }
        return PS_OK;
    }
#endif
    ps_status st = ps__block_accel(b, t, x, v, a);
    if (st != PS_OK) return st;
    for (size_t i = 0; i < b->n; i++) {
        vh[i].x = v[i].x + hh * a[i].x;
        vh[i].y = v[i].y + hh * a[i].y;
        vh[i].z = v[i].z + hh * a[i].z;
        x[i].x += h * vh[i].x;
        x[i].y += h * vh[i].y;
        x[i].z += h * vh[i].z;
        v[i].x += h * a[i].x;
        v[i].y += h * a[i].y;
        v[i].z += h * a[i].z;
    }
    st = ps__block_accel(b, t + h, x, v, a);
    if (st != PS_OK) return st;
    for (size_t i = 0; i < b->n; i++) {
        v[i].x = vh[i].x + hh * a[i].x;
        v[i].y = vh[i].y + hh * a[i].y;
        v[i].z = vh[i].z + hh * a[i].z;
    }
    return PS_OK;
}

const ps_integrator_class ps__verlet_integrator = {.name = "verlet", .scratch = 1, .step = step};
