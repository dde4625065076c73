/* Embedding libparticle in a game loop: the shape of a real integration.
 *
 *   - a custom allocator (the host's: here a counting wrapper around malloc that checks
 *     alignment, and that nothing leaks when the world is destroyed)
 *   - a custom force plugin (a ps_system_class: a harmonic trap F = -k m x, a local
 *     force, so the world evaluates it on chunks of rows)
 *   - a fixed timestep: the frame times vary, the physics steps by DT with an
 *     accumulator (the "fix your timestep" loop), at most MAX_STEPS_PER_FRAME a frame
 *   - reading positions every frame (here: the bounding box a renderer would use)
 *   - error handling: every call's status is checked; a bad call is refused with a
 *     message and changes nothing
 *
 * Check, against the closed form: a particle released at rest at x0 in the trap moves as
 * x(t) = x0 cos(w t), w = sqrt(k). Velocity Verlet's phase error is w^3 dt^2 t / 24 (Hairer,
 * Lubich & Wanner, Geometric Numerical Integration, ch. I): for w = 2 pi, dt = 1/120 s and
 * t = 3.25 s (a quarter period past 3, where x crosses 0 and a phase error shows in full)
 * that is 2.4e-3 rad, so |x - x0 cos(w t)| <= 5e-3 |x0| (1e-2 |x0| in float).
 * Exits 0 when it holds, 1 otherwise (make test runs it). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <particle/particle.h>

/* ---- the host's allocator ------------------------------------------------------ */

typedef struct host_heap {
    size_t live_bytes, peak_bytes, blocks;
} host_heap;

/* C99 has no aligned_alloc: over-allocate and keep the malloc pointer in front */
static void *host_alloc(size_t size, size_t align, void *ctx) {
    host_heap *h = (host_heap *)ctx;
    if (align < sizeof(void *)) align = sizeof(void *);
    unsigned char *raw = (unsigned char *)malloc(size + align + sizeof(void *));
    if (!raw) return NULL;
    uintptr_t p = ((uintptr_t)(raw + sizeof(void *)) + (align - 1)) & ~(uintptr_t)(align - 1);
    memcpy((unsigned char *)p - sizeof(void *), &raw, sizeof raw);
    h->live_bytes += size;
    h->blocks++;
    if (h->live_bytes > h->peak_bytes) h->peak_bytes = h->live_bytes;
    return (void *)p;
}

static void host_free(void *ptr, size_t size, void *ctx) {
    host_heap *h = (host_heap *)ctx;
    if (!ptr) return;
    void *raw;
    memcpy(&raw, (unsigned char *)ptr - sizeof(void *), sizeof raw);
    h->live_bytes -= size;
    h->blocks--;
    free(raw);
}

/* ---- a custom force plugin: the harmonic trap F = -k m (x - centre) ------------- */

typedef struct trap_def {
    ps_real k; /* 1/s^2: the angular frequency is sqrt(k) */
    ps_vec3 centre;
} trap_def;

static ps_status trap_validate(const void *def, char *msg, size_t msg_size) {
    const trap_def *d = (const trap_def *)def;
    if (!(d->k >= 0) || !isfinite((double)d->k)) {
        snprintf(msg, msg_size, "trap: k must be finite and >= 0, got %g", (double)d->k);
        return PS_ERR_INVALID_ARG;
    }
    return PS_OK;
}

static ps_status trap_apply(ps_system *s, const ps_eval *e) {
    const trap_def *d = (const trap_def *)ps_system_params(s);
    ps_real c = e->weight * d->k;
    for (size_t i = 0; i < e->n; i++) {
        if (!(e->groups[i] & e->group)) continue;
        e->f[i].x -= c * e->mass[i] * (e->x[i].x - d->centre.x);
        e->f[i].y -= c * e->mass[i] * (e->x[i].y - d->centre.y);
        e->f[i].z -= c * e->mass[i] * (e->x[i].z - d->centre.z);
    }
    return PS_OK;
}

static const ps_system_class trap_class = {
    .name = "example_trap",
    .phase = PS_PHASE_FORCE,
    .flags = PS_SYSTEM_LOCAL,
    .params_size = sizeof(trap_def),
    .validate = trap_validate,
    .apply = trap_apply,
};

/* ---- the game ------------------------------------------------------------------- */

#define DT (1.0 / 120)            /* the physics step, s */
#define MAX_STEPS_PER_FRAME 8     /* a slow frame does not make the simulation spiral */
#define N 64
#define PI 3.14159265358979323846

static int failed(ps_world *w, const char *what, ps_status st) {
    fprintf(stderr, "game_loop: %s: %s: %s\n", what, ps_status_str(st), w ? ps_world_last_error(w) : "");
    return 1;
}

int main(void) {
    host_heap heap = {0, 0, 0};
    ps_world_def def = ps_world_def_default();
    def.capacity = N;
    def.allocator.alloc = host_alloc;
    def.allocator.free = host_free;
    def.allocator.ctx = &heap;
    ps_world *w = NULL;
    ps_status st = ps_world_create(&def, &w);
    if (st != PS_OK) return failed(NULL, "ps_world_create", st); /* PS_ERR_ABI: rebuild */

    trap_def trap = {(ps_real)(4 * PI * PI), {0, 0, 0}}; /* w = 2 pi: a period of 1 s */
    st = ps_world_add_system(w, &trap_class, &trap, NULL);
    if (st != PS_OK) return failed(w, "ps_world_add_system", st);

    /* a ring of particles at rest, radius 1..2 m */
    ps_vec3 pos[N];
    for (int i = 0; i < N; i++) {
        double a = 2 * PI * i / N, r = 1 + (double)i / N;
        pos[i].x = (ps_real)(r * cos(a));
        pos[i].y = (ps_real)(r * sin(a));
        pos[i].z = 0;
    }
    ps_id ids[N];
    st = ps_spawn_batch(w, N, pos, NULL, NULL, NULL, ids);
    if (st != PS_OK) return failed(w, "ps_spawn_batch", st);

    /* error handling: a bad call is refused, says why, and changes nothing */
    ps_vec3 p = {0, 0, 0};
    st = ps_spawn(w, &p, NULL, -1, NULL);
    printf("a negative mass: %s (%s); still %zu particles\n", ps_status_str(st),
           ps_world_last_error(w), ps_world_count(w));
    if (st != PS_ERR_INVALID_ARG || ps_world_count(w) != N) return 1;

    /* the loop: frames of 10..25 ms (as a real one would measure them), physics at DT */
    double accumulator = 0, game_time = 0;
    uint32_t lcg = 12345;
    int frames = 0;
    const double end = 3.25;
    while (game_time < end - 1e-9) {
        lcg = lcg * 1664525u + 1013904223u;
        double frame = 0.010 + 0.015 * (lcg >> 8) / 16777216.0;
        if (game_time + frame > end) frame = end - game_time; /* end exactly there */
        game_time += frame;
        accumulator += frame;
        int steps = 0;
        while (accumulator >= DT - 1e-12 && steps < MAX_STEPS_PER_FRAME) {
            st = ps_world_step(w, (ps_real)DT, 1);
            if (st != PS_OK) return failed(w, "ps_world_step", st);
            accumulator -= DT;
            steps++;
        }
        /* read the positions (valid until the next spawn, despawn or reserve) */
        const ps_vec3 *x = ps_world_positions(w);
        double lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < ps_world_count(w); i++) {
            if (x[i].x < lo) lo = x[i].x;
            if (x[i].x > hi) hi = x[i].x;
        }
        if (++frames % 40 == 0)
            printf("frame %3d  t = %.3f s  %d steps  x in [%+.3f, %+.3f]\n", frames,
                   (double)ps_world_time(w), steps, lo, hi);
    }

    /* the closed form, for every particle */
    double t = (double)ps_world_time(w), omega = 2 * PI, worst = 0;
    double tol = sizeof(ps_real) == 8 ? 5e-3 : 1e-2;
    const ps_vec3 *x = ps_world_positions(w);
    for (int i = 0; i < N; i++) {
        size_t row;
        st = ps_row(w, ids[i], &row);
        if (st != PS_OK) return failed(w, "ps_row", st);
        double r0 = hypot((double)pos[i].x, (double)pos[i].y);
        double ex = (double)pos[i].x * cos(omega * t), ey = (double)pos[i].y * cos(omega * t);
        double err = hypot((double)x[row].x - ex, (double)x[row].y - ey) / r0;
        if (err > worst) worst = err;
    }
    printf("%d frames, %llu steps, t = %.4f s; worst |x - x0 cos(w t)| / |x0| = %.2e (tolerance %g)\n",
           frames, (unsigned long long)ps_world_steps(w), t, worst, tol);
    printf("allocator: peak %zu bytes in the host's heap\n", heap.peak_bytes);
    ps_world_destroy(w);
    if (heap.live_bytes != 0 || heap.blocks != 0) {
        fprintf(stderr, "game_loop: %zu bytes in %zu blocks not freed\n", heap.live_bytes, heap.blocks);
        return 1;
    }
    /* the clock is a ps_real sum of 390 steps: ~4e-5 s of rounding in float */
    if (fabs(t - end) > (sizeof(ps_real) == 8 ? 1e-9 : 1e-4) || !(worst <= tol)) {
        fprintf(stderr, "game_loop: FAILED: t = %.9g (want %g), error %.3g (tolerance %g)\n", t,
                end, worst, tol);
        return 1;
    }
    printf("game_loop: ok\n");
    return 0;
}
