/* bench_collide: what the colliders cost. 10^6 particles raining into a box, time per
 * step with and without the box, in the same process.
 *
 * Scene (issue 7): N = 1e6 particles (1 kg), uniform in x, z in [-10, 10] and y in
 * [y0, 20], velocity (0, -U, 0) with U uniform in [0, 5] m/s, gravity, velocity Verlet,
 * dt = 1/60, one sub-step, guard off (but see below), one thread, double. The box is [-10, 10] x
 * [0, 40] x [-10, 10] with the particles inside (k_r = 0.3, k_f = 0.5). Timed (CPU
 * time, best of R repetitions from the same initial state, the cases interleaved):
 *   free         no collider: gravity folded into the integrator (the library's
 *                fastest step);
 *   free, unfolded  no collider, gravity not folded (its group is not "all"): the
 *                step's cost when gravity is a pass of its own (what colliders cost
 *                the step before they let gravity stay folded);
 *   box, none hit  the box, every particle high enough (y0 = 5) that none reaches the
 *                floor in the timed steps: the cost when nothing collides (the s_n
 *                copy and the end check of each chunk, in the step's chunk loop);
 *   box, raining   the box from y0 = 0.1: steps 1..S of the rain, with impacts
 *                (bisection on each particle's own path) and landings;
 *   box, at rest   every particle at rest on the floor (spawned on it);
 *   free / box, none hit, guard on  the same with the guard on (its backup of each
 *                chunk is then the colliders' s_n too).
 * It prints ms per step, the ratio to "free", and for the rain the impacts per step
 * and the time per impact beyond the "none hit" step.
 *
 * Usage: bench_collide [--quick] [--n N] [--steps S] [--reps R] [--case K]
 * (--case K: only case K, numbered from 0 in the order above.)
 * A benchmark prints figures, it asserts nothing about time (STYLE.md). */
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

enum { FREE, FREE_UNFOLDED, BOX_NONE, BOX_RAIN, BOX_REST, FREE_GUARD, BOX_NONE_GUARD, NCASES };
static const char *const case_name[NCASES] = {"free (gravity folded)", "free, gravity unfolded",
                                              "box, none hit", "box, raining", "box, at rest",
                                              "free, guard on", "box, none hit, guard on"};

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double urand(void) {
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

typedef struct result {
    double ms;          /* per step */
    double impacts;     /* per step */
} result;

static int run_case(int which, size_t n, int steps, const ps_vec3 *x0, const ps_vec3 *v0,
                    result *out) {
    ps_world_def d = ps_world_def_default();
    d.capacity = n;
    d.guard = which == FREE_GUARD || which == BOX_NONE_GUARD;
    d.integrator = "verlet";
    ps_world *w = NULL;
    if (ps_world_create(&d, &w) != PS_OK) return 1;
    ps_gravity_def gd = ps_gravity_def_default();
    ps_system *g = NULL, *box = NULL;
    ps_add_gravity(w, &gd, &g);
    if (which == FREE_UNFOLDED) ps_system_set_group(g, 1u);
    if (which != FREE && which != FREE_UNFOLDED && which != FREE_GUARD) {
        ps_box_def bd = ps_box_def_default();
        bd.lo.x = -10; bd.lo.y = 0; bd.lo.z = -10;
        bd.hi.x = 10; bd.hi.y = 40; bd.hi.z = 10;
        bd.restitution = 0.3;
        bd.friction = 0.5;
        if (ps_add_box(w, &bd, &box) != PS_OK) {
            fprintf(stderr, "box: %s\n", ps_world_last_error(w));
            return 1;
        }
    }
    if (ps_spawn_batch(w, n, x0, v0, NULL, NULL, NULL) != PS_OK) return 1;
    double t0 = now(), impacts = 0;
    for (int s = 0; s < steps; s++) {
        if (ps_world_step(w, (ps_real)(1.0 / 60), 1) != PS_OK) {
            fprintf(stderr, "step: %s\n", ps_world_last_error(w));
            return 1;
        }
        if (box) {
            ps_collider_stats cs;
            ps_collider_stats_get(box, &cs);
            impacts += (double)cs.impacts;
        }
    }
    double t1 = now();
    out->ms = 1e3 * (t1 - t0) / steps;
    out->impacts = impacts / steps;
    /* the rain never leaves the box */
    if (box) {
        const ps_vec3 *x = ps_world_positions(w);
        for (size_t i = 0; i < n; i++)
            if (x[i].y < 0) {
                fprintf(stderr, "particle %zu below the floor\n", i);
                return 1;
            }
    }
    ps_world_destroy(w);
    return 0;
}

int main(int argc, char **argv) {
    size_t n = 1000000;
    int steps = 60, reps = 3, only = -1;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick")) {
            n = 100000;
            steps = 30;
            reps = 1;
        } else if (!strcmp(argv[i], "--n") && i + 1 < argc) {
            n = (size_t)atol(argv[++i]);
        } else if (!strcmp(argv[i], "--steps") && i + 1 < argc) {
            steps = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--reps") && i + 1 < argc) {
            reps = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--case") && i + 1 < argc) {
            only = atoi(argv[++i]);
        } else {
            fprintf(stderr, "usage: bench_collide [--quick] [--n N] [--steps S] [--reps R] "
                            "[--case K]\n");
            return 2;
        }
    }
    if (n == 0 || steps <= 0 || reps <= 0 || only >= NCASES) return 2;
    ps_vec3 *xh = (ps_vec3 *)malloc(n * sizeof *xh), *xl = (ps_vec3 *)malloc(n * sizeof *xl);
    ps_vec3 *xr = (ps_vec3 *)malloc(n * sizeof *xr), *v = (ps_vec3 *)malloc(n * sizeof *v);
    ps_vec3 *vr = (ps_vec3 *)calloc(n, sizeof *vr);
    if (!xh || !xl || !xr || !v || !vr) return 1;
    for (size_t i = 0; i < n; i++) {
        double x = 20 * urand() - 10, z = 20 * urand() - 10, u = urand(), U = 5 * urand();
        xh[i].x = xl[i].x = xr[i].x = (ps_real)x;
        xh[i].z = xl[i].z = xr[i].z = (ps_real)z;
        xh[i].y = (ps_real)(5 + 15 * u);   /* none reaches the floor within 60 steps */
        xl[i].y = (ps_real)(0.1 + 19.9 * u);
        xr[i].y = 0;
        v[i].x = v[i].z = 0;
        v[i].y = (ps_real)-U;
    }
    /* "none hit": from y >= 5 at up to 5 m/s down, the floor is reached after
     * (-5 + sqrt(25 + 2 g 5)) / g = 0.58 s: time at most 30 steps of it */
    int steps_none = steps < 30 ? steps : 30;
    printf("bench_collide: %zu particles, verlet, dt = 1/60, guard off unless said, best of %d\n",
           n, reps);
    result best[NCASES];
    for (int c = 0; c < NCASES; c++) best[c].ms = 1e300;
    for (int r = 0; r < reps; r++)
        for (int c = 0; c < NCASES; c++) {
            result res;
            if (only >= 0 && c != only) continue;
            const int none = c == BOX_NONE || c == BOX_NONE_GUARD;
            const ps_vec3 *x0 = none ? xh : c == BOX_REST ? xr : xl;
            const ps_vec3 *v0 = c == BOX_REST ? vr : v;
            int s = none ? steps_none : steps;
            if (run_case(c, n, s, x0, v0, &res)) return 1;
            if (res.ms < best[c].ms) best[c] = res;
        }
    printf("  %-26s %10s %10s %12s\n", "case", "ms/step", "vs free", "impacts/step");
    for (int c = 0; c < NCASES; c++)
        if (best[c].ms < 1e300)
            printf("  %-26s %10.2f %10.2f %12.0f\n", case_name[c], best[c].ms,
               best[FREE].ms < 1e300 ? best[c].ms / best[FREE].ms : 0.0, best[c].impacts);
    if (best[BOX_RAIN].ms < 1e300 && best[BOX_NONE].ms < 1e300 && best[BOX_RAIN].impacts > 0)
        printf("  time per impact beyond the none-hit step: %.2f us\n",
               1e3 * (best[BOX_RAIN].ms - best[BOX_NONE].ms) / best[BOX_RAIN].impacts);
    free(xh);
    free(xl);
    free(xr);
    free(v);
    free(vr);
    return 0;
}
