/* bench_wind: what a non-uniform wind costs. 10^6 tracers in turbulence, ms per step.
 *
 * Scene (issue 19): N = 1e6 particles (1 kg) uniform in a 10 m cube at rest, wind_field
 * with one turbulence term (amplitude 1 m/s, length scale 1 m, frozen, seed 1, 32 modes),
 * k = 1 kg/s, symplectic Euler, dt = 1/60, one sub-step, guard off, one thread, double.
 * Timed (CPU time, best of R repetitions of S steps, the cases interleaved):
 *   library        ps_world_step with the wind_field system;
 *   hand loop      the same physics written by hand in this process: ps_field_sample on
 *                  blocks of 256 points, then v += dt k (w - v) / m, x += dt v (what the
 *                  library's step costs beyond the field itself);
 *   hand, libm     a hand loop of 32 random Fourier modes with libm's sin and cos (what
 *                  the field's own libm-free sine costs against the platform's);
 *   uniform wind   the uniform "wind" system instead (folded into the integrator's pass).
 * It prints ms per step and the ratio to the hand loop. A benchmark asserts nothing.
 *
 * Usage: bench_wind [--quick] [--n N] [--steps S] [--reps R] */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "particle/particle.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts); /* CPU time: the machine is shared */
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(void) {
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

enum { LIB, HAND, HAND_LIBM, UNIFORM, NCASES };
static const char *const case_name[NCASES] = {"library (wind_field)", "hand loop (ps_field_sample)",
                                              "hand loop, libm sin/cos", "uniform wind (folded)"};

static size_t n;
static ps_vec3 *x0, *xs, *vs;
static const double dt = 1.0 / 60, k = 1.0;

static ps_field_def turb(void) {
    ps_field_def f = ps_field_def_default();
    f.kind = PS_FIELD_TURBULENCE;
    f.amplitude = 1;
    f.length_scale = 1;
    f.seed = 1;
    return f;
}

static double run_lib(int uniform, int steps) {
    ps_world_def d = ps_world_def_default();
    d.integrator = "symplectic_euler";
    d.capacity = n;
    d.guard = 0;
    ps_world *w = NULL;
    if (ps_world_create(&d, &w) != PS_OK) return -1;
    ps_real *m = malloc(n * sizeof *m);
    for (size_t i = 0; i < n; i++) m[i] = 1;
    memset(vs, 0, n * sizeof *vs);
    ps_spawn_batch(w, n, x0, vs, m, NULL, NULL);
    free(m);
    if (uniform) {
        ps_wind_def wd = ps_wind_def_default();
        wd.k = (ps_real)k;
        ps_add_wind(w, &wd, NULL);
    } else {
        ps_wind_field_def wd = ps_wind_field_def_default();
        wd.k = (ps_real)k;
        ps_system *s = NULL;
        ps_add_wind_field(w, &wd, &s);
        ps_field_def f = turb();
        ps_wind_field_add(s, &f);
    }
    double t0 = now();
    for (int s = 0; s < steps; s++) ps_world_step(w, dt, 1);
    double t = now() - t0;
    ps_world_destroy(w);
    return t / steps * 1e3;
}

static double run_hand(int steps) {
    memcpy(xs, x0, n * sizeof *xs);
    memset(vs, 0, n * sizeof *vs);
    ps_field_def f = turb();
    ps_vec3 wb[256];
    double t0 = now(), t = 0;
    for (int s = 0; s < steps; s++, t += dt) {
        for (size_t b = 0; b < n; b += 256) {
            size_t m = n - b < 256 ? n - b : 256;
            ps_field_sample(&f, 1, (ps_real)t, m, xs + b, wb);
            for (size_t i = 0; i < m; i++) {
                ps_vec3 *v = &vs[b + i], *p = &xs[b + i];
                v->x += dt * k * (wb[i].x - v->x);
                v->y += dt * k * (wb[i].y - v->y);
                v->z += dt * k * (wb[i].z - v->z);
                p->x += dt * v->x;
                p->y += dt * v->y;
                p->z += dt * v->z;
            }
        }
    }
    return (now() - t0) / steps * 1e3;
}

/* the same kind of field written directly with libm: 32 modes (k, a, b, phase) */
static double run_libm(int steps) {
    enum { M = 32 };
    double kk[M][3], a[M][3], bb[M][3], ph[M];
    for (int j = 0; j < M; j++) {
        for (int c = 0; c < 3; c++) kk[j][c] = urand() - 0.5, a[j][c] = urand() - 0.5, bb[j][c] = urand() - 0.5;
        ph[j] = 6.283 * urand();
    }
    memcpy(xs, x0, n * sizeof *xs);
    memset(vs, 0, n * sizeof *vs);
    double t0 = now();
    for (int s = 0; s < steps; s++) {
        for (size_t i = 0; i < n; i++) {
            ps_vec3 *v = &vs[i], *p = &xs[i];
            double w0 = 0, w1 = 0, w2 = 0;
            for (int j = 0; j < M; j++) {
                const double th = kk[j][0] * p->x + kk[j][1] * p->y + kk[j][2] * p->z + ph[j];
                const double c = cos(th), sn = sin(th);
                w0 += c * a[j][0] + sn * bb[j][0];
                w1 += c * a[j][1] + sn * bb[j][1];
                w2 += c * a[j][2] + sn * bb[j][2];
            }
            v->x += dt * k * (w0 - v->x);
            v->y += dt * k * (w1 - v->y);
            v->z += dt * k * (w2 - v->z);
            p->x += dt * v->x;
            p->y += dt * v->y;
            p->z += dt * v->z;
        }
    }
    return (now() - t0) / steps * 1e3;
}

int main(int argc, char **argv) {
    n = 1000000;
    int steps = 5, reps = 3;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick")) n = 100000, steps = 2, reps = 1;
        else if (!strcmp(argv[i], "--n") && i + 1 < argc) n = (size_t)atol(argv[++i]);
        else if (!strcmp(argv[i], "--steps") && i + 1 < argc) steps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc) reps = atoi(argv[++i]);
    }
    x0 = malloc(n * sizeof *x0);
    xs = malloc(n * sizeof *xs);
    vs = malloc(n * sizeof *vs);
    if (!x0 || !xs || !vs) return 1;
    for (size_t i = 0; i < n; i++) {
        x0[i].x = (ps_real)(10 * urand());
        x0[i].y = (ps_real)(10 * urand());
        x0[i].z = (ps_real)(10 * urand());
    }
    double best[NCASES];
    for (int c = 0; c < NCASES; c++) best[c] = 1e300;
    for (int r = 0; r < reps; r++) {
        double t[NCASES] = {run_lib(0, steps), run_hand(steps), run_libm(steps), run_lib(1, steps)};
        for (int c = 0; c < NCASES; c++)
            if (t[c] < best[c]) best[c] = t[c];
    }
    printf("bench_wind: %zu tracers in turbulence (32 modes), symplectic Euler, dt 1/60, double, "
           "1 thread, best of %d x %d steps (CPU time)\n", n, reps, steps);
    for (int c = 0; c < NCASES; c++)
        printf("  %-30s %9.2f ms/step  %6.2fx the hand loop  %7.1f ns/particle\n", case_name[c],
               best[c], best[c] / best[HAND], best[c] * 1e6 / (double)n);
    free(x0);
    free(xs);
    free(vs);
    return 0;
}
