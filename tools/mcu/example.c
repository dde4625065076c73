/* A firmware-style libparticle program: a fixed-capacity world in a static buffer (no
 * heap), a few hundred particles under gravity and linear drag, a fixed-rate step loop,
 * and the result printed over semihosting. `make mcu-test` runs it on the emulated
 * Cortex-M4F board; it also builds and runs on a host (any precision).
 *
 * It checks itself against the closed form of linear drag (Taylor, Classical
 * Mechanics, ch. 2): m dv/dt = m g - kd v has, with tau = m / kd and vT = g tau,
 *   v(t) = vT + (v0 - vT) e^(-t/tau),  x(t) = x0 + vT t + (v0 - vT) tau (1 - e^(-t/tau)).
 * With RK4 at h = 10 ms and tau >= 2.5 s the truncation error (~ (h/tau)^5 per step) is
 * far below float rounding, so what remains is rounding. The final update of each step
 * rounds x (|x| < 16 m: half an ulp <= 4.8e-7 m) and v (|v| < 16 m/s) once; 200 steps
 * summed linearly give at most ~1e-4 m in x, and the velocity rounding carried into x
 * over 2 s adds at most as much again: tolerance 5e-4 m and 5e-4 m/s (float; measured
 * ~7e-6). A wrong drag or gravity coefficient (1% off: ~5e-2 m/s), a lost step (~8e-2 m)
 * or a wrong sign is far outside it. Double build: RK4's own truncation error dominates
 * (measured 6e-11 m): tolerance 1e-9. */
#include <math.h>
#include <stdio.h>
#include "particle/particle.h"

#define COUNT 300                /* particles */
#define STEPS 200                /* 2 s at 100 Hz */
#ifdef PS_FLOAT
#define ARENA_BYTES (96u * 1024u) /* what this firmware reserves for the world */
#else
#define ARENA_BYTES (160u * 1024u) /* the same program in the double build */
#endif

static unsigned char arena[ARENA_BYTES] __attribute__((aligned(64)));

static double exact_x(double x0, double v0, double g, double tau, double t) {
    double vt = g * tau;
    return x0 + vt * t + (v0 - vt) * tau * (1.0 - exp(-t / tau));
}

static double exact_v(double v0, double g, double tau, double t) {
    double vt = g * tau;
    return vt + (v0 - vt) * exp(-t / tau);
}

int main(void) {
    const ps_real dt = (ps_real)0.01, kd = (ps_real)0.2, gy = (ps_real)-9.81;
    ps_world_def def = ps_world_def_default();
    def.capacity = COUNT;
    def.integrator = "rk4";
    def.max_systems = 4; /* firmware-sized: the system table is reserved in the arena */
    def.local_only = 1;  /* gravity and drag only: no force column, no whole-state scratch */
    size_t need = ps_world_bytes(&def);
    ps_world *w = NULL;
    ps_status st = ps_world_init(arena, sizeof arena, &def, &w);
    if (st != PS_OK) {
        printf("example: ps_world_init: %s (needs %lu bytes, has %lu)\n", ps_status_str(st),
               (unsigned long)need, (unsigned long)sizeof arena);
        return 1;
    }

    ps_gravity_def g = ps_gravity_def_default();
    g.g.x = 0;
    g.g.y = gy;
    g.g.z = 0;
    ps_drag_def d = ps_drag_def_default();
    d.kd = kd;
    if (ps_add_gravity(w, &g, NULL) != PS_OK || ps_add_drag(w, &d, NULL) != PS_OK) {
        printf("example: adding systems: %s\n", ps_world_last_error(w));
        return 1;
    }

    /* a fan of 300 particles from a short row, masses 0.5 .. 2 kg */
    static ps_vec3 pos[COUNT], vel[COUNT], x0[COUNT], v0[COUNT];
    static ps_real mass[COUNT];
    for (int i = 0; i < COUNT; i++) {
        ps_real a = (ps_real)i / (ps_real)COUNT; /* 0 .. 1 */
        pos[i].x = (ps_real)0.01 * (ps_real)i;
        pos[i].y = 0;
        pos[i].z = (ps_real)(i % 3) * (ps_real)0.5;
        vel[i].x = 6 * (a - (ps_real)0.5);
        vel[i].y = 4 + 4 * a;
        vel[i].z = (ps_real)(i % 5) - 2;
        mass[i] = (ps_real)0.5 + (ps_real)0.25 * (ps_real)(i % 7);
        x0[i] = pos[i];
        v0[i] = vel[i];
    }
    st = ps_spawn_batch(w, COUNT, pos, vel, mass, NULL, NULL);
    if (st != PS_OK) {
        printf("example: spawn: %s\n", ps_world_last_error(w));
        return 1;
    }

    /* the firmware's main loop: one fixed step per tick */
    for (int k = 0; k < STEPS; k++) {
        st = ps_world_step(w, dt, 1);
        if (st != PS_OK) {
            printf("example: step %d: %s\n", k, ps_world_last_error(w));
            return 1;
        }
    }

    /* rows keep spawn order: nothing was despawned */
    const ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    double t = (double)STEPS * (double)dt, ex = 0, ev = 0;
    for (int i = 0; i < COUNT; i++) {
        double tau = (double)mass[i] / (double)kd;
        const double xs[3] = {x[i].x, x[i].y, x[i].z}, vs[3] = {v[i].x, v[i].y, v[i].z};
        const double x0s[3] = {x0[i].x, x0[i].y, x0[i].z}, v0s[3] = {v0[i].x, v0[i].y, v0[i].z};
        const double gs[3] = {0, (double)gy, 0};
        for (int c = 0; c < 3; c++) {
            double e1 = fabs(xs[c] - exact_x(x0s[c], v0s[c], gs[c], tau, t));
            double e2 = fabs(vs[c] - exact_v(v0s[c], gs[c], tau, t));
            if (e1 > ex) ex = e1;
            if (e2 > ev) ev = e2;
        }
    }
    const double tol = ps_real_bytes() == 4 ? 5e-4 : 1e-9;
    int ok = ex <= tol && ev <= tol;
    printf("example: %d particles, %d steps of %g s (rk4, gravity + drag), %s build\n", COUNT,
           STEPS, (double)dt, ps_real_bytes() == 4 ? "float" : "double");
    printf("example: world uses %lu of %lu arena bytes\n", (unsigned long)need,
           (unsigned long)sizeof arena);
    printf("example: particle 0 at (%.6f, %.6f, %.6f) m\n", (double)x[0].x, (double)x[0].y,
           (double)x[0].z);
    printf("example: max |x - x_exact| = %.3g m, max |v - v_exact| = %.3g m/s (tolerance %g)\n",
           ex, ev, tol);
    printf("example: state hash 0x%08lx%08lx\n",
           (unsigned long)(ps_world_state_hash(w) >> 32),
           (unsigned long)(ps_world_state_hash(w) & 0xFFFFFFFFu));
    printf("example: %s\n", ok ? "OK" : "FAILED: off the closed form");
    ps_world_destroy(w);
    return ok ? 0 : 1;
}
