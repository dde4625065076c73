/* Classical fourth-order Runge-Kutta over the whole (x, v) state: the forces are
 * evaluated at the four stage states (so N-ary forces see consistent stages). Multiplies a
 * harmonic oscillator's energy by exactly 1 - y^6/72 + y^8/576, y = w h. */
#include "../core/internal.h"

static ps_status step(const ps_block *b, ps_real t, ps_real h) {
    ps_vec3 *x = b->x, *v = b->v, *a = b->a;
    ps_vec3 *x0 = b->s[0], *v0 = b->s[1], *sx = b->s[2], *sv = b->s[3];
    const size_t n = b->n;
    const ps_real hh = h / 2;
#ifndef PS_NO_FAST_PATHS /* (internal.h: the general path below gives the same bits) */
    if (ps__lin_only(b)) {
        /* folded forces only (a depends on v alone): one pass per row with the stages in
         * registers, the same arithmetic as the general path below */
        const ps_linear L = b->w->plan.lin;
        const ps_real *im = ps_world_inv_masses(b->w) + b->row0;
        const ps_real h6 = h / 6;
        for (size_t i = 0; i < n; i++) {
            const ps_real k = im[i];
            const ps_vec3 p0 = x[i], q0 = v[i];
            ps_vec3 q = q0, kx = q0, kv, st;
            ps_vec3 a1 = ps__lin_accel(&L, k, &q);
            kv = a1;
            q.x = q0.x + hh * a1.x;
            q.y = q0.y + hh * a1.y;
            q.z = q0.z + hh * a1.z;
            for (int stage = 2; stage <= 3; stage++) {
                const ps_real c = stage == 2 ? hh : h;
                const ps_vec3 ak = ps__lin_accel(&L, k, &q);
                kx.x += 2 * q.x;
                kx.y += 2 * q.y;
                kx.z += 2 * q.z;
                kv.x += 2 * ak.x;
                kv.y += 2 * ak.y;
                kv.z += 2 * ak.z;
                st.x = q0.x + c * ak.x;
                st.y = q0.y + c * ak.y;
                st.z = q0.z + c * ak.z;
                q = st;
            }
            const ps_vec3 a4 = ps__lin_accel(&L, k, &q);
            x[i].x = p0.x + h6 * (kx.x + q.x);
            x[i].y = p0.y + h6 * (kx.y + q.y);
            x[i].z = p0.z + h6 * (kx.z + q.z);
            v[i].x = q0.x + h6 * (kv.x + a4.x);
            v[i].y = q0.y + h6 * (kv.y + a4.y);
            v[i].z = q0.z + h6 * (kv.z + a4.z);
        }
        return PS_OK;
    }
#endif
    memcpy(x0, x, n * sizeof(ps_vec3));
    memcpy(v0, v, n * sizeof(ps_vec3));
    /* k1 at (t, x0, v0) */
    ps_status st = ps__block_accel(b, t, x, v, a);
    if (st != PS_OK) return st;
    for (size_t i = 0; i < n; i++) {
        sx[i] = v[i];
        sv[i] = a[i];
        x[i].x = x0[i].x + hh * v[i].x;
        x[i].y = x0[i].y + hh * v[i].y;
        x[i].z = x0[i].z + hh * v[i].z;
        v[i].x = v0[i].x + hh * a[i].x;
        v[i].y = v0[i].y + hh * a[i].y;
        v[i].z = v0[i].z + hh * a[i].z;
    }
    /* k2 and k3 at the half step */
    for (int stage = 2; stage <= 3; stage++) {
        const ps_real c = stage == 2 ? hh : h;
        st = ps__block_accel(b, t + hh, x, v, a);
        if (st != PS_OK) return st;
        for (size_t i = 0; i < n; i++) {
            sx[i].x += 2 * v[i].x;
            sx[i].y += 2 * v[i].y;
            sx[i].z += 2 * v[i].z;
            sv[i].x += 2 * a[i].x;
            sv[i].y += 2 * a[i].y;
            sv[i].z += 2 * a[i].z;
            x[i].x = x0[i].x + c * v[i].x;
            x[i].y = x0[i].y + c * v[i].y;
            x[i].z = x0[i].z + c * v[i].z;
            v[i].x = v0[i].x + c * a[i].x;
            v[i].y = v0[i].y + c * a[i].y;
            v[i].z = v0[i].z + c * a[i].z;
        }
    }
    /* k4 at the full step */
    st = ps__block_accel(b, t + h, x, v, a);
    if (st != PS_OK) return st;
    const ps_real h6 = h / 6;
    for (size_t i = 0; i < n; i++) {
        x[i].x = x0[i].x + h6 * (sx[i].x + v[i].x);
        x[i].y = x0[i].y + h6 * (sx[i].y + v[i].y);
        x[i].z = x0[i].z + h6 * (sx[i].z + v[i].z);
        v[i].x = v0[i].x + h6 * (sv[i].x + a[i].x);
        v[i].y = v0[i].y + h6 * (sv[i].y + a[i].y);
        v[i].z = v0[i].z + h6 * (sv[i].z + a[i].z);
    }
    return PS_OK;
}

const ps_integrator_class ps__rk4_integrator = {.name = "rk4", .scratch = 4, .step = step};
