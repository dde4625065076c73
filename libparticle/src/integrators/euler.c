/* Explicit (forward) Euler: x' = x + h v, v' = v + h a(t, x, v). First order; multiplies
 * a harmonic oscillator's energy by exactly (1 + w^2 h^2) per step. */
#include "../core/internal.h"

static ps_status step(const ps_block *b, ps_real t, ps_real h) {
#ifndef PS_NO_FAST_PATHS /* (internal.h: the general path below gives the same bits) */
    if (ps__lin_only(b)) {
        /* folded forces only: one pass, the same arithmetic as below */
        const ps_linear L = b->w->plan.lin;
        const ps_real *im = ps_world_inv_masses(b->w) + b->row0;
        ps_vec3 *x = b->x, *v = b->v;
        for (size_t i = 0; i < b->n; i++) {
            const ps_vec3 a = ps__lin_accel(&L, im[i], &v[i]);
            x[i].x += h * v[i].x;
            x[i].y += h * v[i].y;
            x[i].z += h * v[i].z;
            v[i].x += h * a.x;
            v[i].y += h * a.y;
            v[i].z += h * a.z;
        }
        return PS_OK;
    }
#endif
    ps_status st = ps__block_accel(b, t, b->x, b->v, b->a);
    if (st != PS_OK) return st;
    ps_vec3 *x = b->x, *v = b->v;
    const ps_vec3 *a = b->a;
    for (size_t i = 0; i < b->n; i++) {
        x[i].x += h * v[i].x;
        x[i].y += h * v[i].y;
        x[i].z += h * v[i].z;
        v[i].x += h * a[i].x;
        v[i].y += h * a[i].y;
        v[i].z += h * a[i].z;
    }
    return PS_OK;
}

const ps_integrator_class ps__euler_integrator = {.name = "euler", .step = step};
