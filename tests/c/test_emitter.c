/* Emitters (src/systems/emitter.c): rate, lifetimes, determinism, limits, bad input.
 *
 * References (issue 10 item 6 and its acceptance; emitter.h states the rules):
 * - count over time: the k-th particle is due when the running sum of rate * dt reaches
 *   k, so after a time T of steps the emitter has emitted floor(rate T), give or take
 *   one for the round-off in the sum (the acceptance's "rate x time, +-1"), whatever
 *   the step sizes and sub-steps;
 * - lifetimes: between steps every emitted particle has expires > t (exact: the removal
 *   test is expires <= t with the very same t), the particles alive are those due in
 *   (t - L, t], so their number is floor(rate t) - floor(rate (t - L)) +- 1;
 * - the stream: with no force, a particle due at time te sits at pos + vel (t - te)
 *   (it is moved by its age when it appears, then integrated exactly: zero
 *   acceleration), so consecutive particles are |vel| / rate apart;
 * - determinism: the same seed gives the same state hash, another seed another one;
 *   save -> load -> continue is bit-identical (issue 3);
 * - the guard: a refused step emits and expires nothing (the world, the emitter's
 *   counters and its carried fraction are exactly as before: a run with a refused step
 *   in it ends bit-identical to a run without it);
 * - limits drop and count, never fail; bad input is rejected and changes nothing. */
#include <stdint.h>
#include "check.h"

#ifdef PS_NO_EMITTER
int main(void) {
    printf("test_emitter: the emitter is not in this build (PS_NO_EMITTER)\n");
    (void)check_current;
    (void)check_test_failed;
    END();
}
#else

enum { CAP = TEST_N(2048, 1024) };

static ps_world *mk(uint64_t seed, size_t emitters) {
    ps_world_def d = ps_world_def_default();
    d.capacity = CAP;
    d.seed = seed;
    d.integrator = "verlet";
    d.arena_extra = ps_emitter_arena_bytes(CAP) + emitters * ps_emitter_arena_bytes(0) + 1024;
    return test_world(&d);
}

static ps_system *emitter(ps_world *w, const ps_emitter_def *d) {
    ps_system *s = NULL;
    ps_status st = ps_add_emitter(w, d, &s);
    CHECK(st == PS_OK, "ps_add_emitter: %s %s", ps_status_str(st), ps_world_last_error(w));
    return s;
}

static ps_emitter_stats stats(const ps_system *s) {
    ps_emitter_stats e;
    memset(&e, 0, sizeof e);
    CHECK_OK(ps_emitter_stats_get(s, &e));
    return e;
}

/* floor(x) for x >= 0 in double (the reference, outside the library) */
static double dfloor(double x) { return (double)(uint64_t)x; }

/* Count over time, constant and varying steps, with sub-steps: emitted = floor(rate T)
 * within 1. Lifetime 0: every particle stays, so the world count equals it too. */
TEST(count_over_time_is_rate_times_time) {
    static const double rates[] = {7.3, 60, 250};
    for (int ri = 0; ri < 3; ri++) {
        ps_world *w = mk(1, 1);
        CHECK(w != NULL, "world");
        if (!w) return;
        ps_emitter_def d = ps_emitter_def_default();
        d.rate = (ps_real)rates[ri];
        d.lifetime = 0;
        ps_system *s = emitter(w, &d);
        if (!s) { test_world_free(w); return; }
        double T = 0;
        for (int k = 0; k < 120; k++) {
            /* steps of 1/60 s, 1/37 s and 1/200 s in turn, 1 to 3 sub-steps */
            double dt = k % 3 == 0 ? 1.0 / 60 : k % 3 == 1 ? 1.0 / 37 : 1.0 / 200;
            CHECK_OK(ps_world_step(w, (ps_real)dt, 1 + k % 3));
            T = (double)ps_world_time(w);
            ps_emitter_stats e = stats(s);
            double want = dfloor(rates[ri] * T);
            CHECK(fabs((double)e.emitted - want) <= 1, "rate %g, t %g: emitted %llu, want %g +- 1",
                  rates[ri], T, (unsigned long long)e.emitted, want);
            CHECK(e.spawned == e.emitted && e.dropped == 0 && e.expired == 0 &&
                      e.alive == e.emitted && ps_world_count(w) == e.emitted,
                  "every emitted particle is alive (count %zu)", ps_world_count(w));
        }
        (void)T;
        test_world_free(w);
    }
}

/* Lifetimes: expires > t for every live emitted particle (exact), and the number alive
 * in steady state is the number due in (t - L, t]. */
TEST(lifetimes_are_honoured) {
    ps_world *w = mk(2, 1);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_emitter_def d = ps_emitter_def_default();
    d.rate = 90;
    d.lifetime = (ps_real)0.75;
    ps_system *s = emitter(w, &d);
    int col = -1;
    CHECK_OK(ps_world_find_column(w, PS_EMITTER_COLUMN, &col));
    if (!s || col < 0) { test_world_free(w); return; }
    ps_gravity_def g = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &g, NULL)); /* forces do not matter to lifetimes */
    const ps_real dt = (ps_real)(1.0 / 60);
    uint64_t max_alive = 0;
    for (int k = 0; k < 150; k++) {
        CHECK_OK(ps_world_step(w, dt, 1));
        const ps_real t = ps_world_time(w);
        const ps_emitter_particle *p = (const ps_emitter_particle *)ps_world_column(w, col);
        size_t n = ps_world_count(w), bad = 0, young = 0;
        for (size_t r = 0; r < n; r++) {
            if (!(p[r].owner != 0 && p[r].expires > t)) bad++;
            /* born at expires - L, which is not in the future (round-off: a few ulps) */
            if (!((double)p[r].expires - (double)d.lifetime <= (double)t * (1 + 1e-6))) young++;
        }
        CHECK(bad == 0 && young == 0, "step %d: %zu particles past their lifetime, %zu unborn",
              k, bad, young);
        ps_emitter_stats e = stats(s);
        CHECK(e.alive == n && e.emitted == e.spawned + e.dropped + (e.expired - (e.spawned - n)),
              "counters: emitted %llu spawned %llu expired %llu alive %llu",
              (unsigned long long)e.emitted, (unsigned long long)e.spawned,
              (unsigned long long)e.expired, (unsigned long long)e.alive);
        if (n > max_alive) max_alive = n;
        if ((double)t > 1.0) { /* steady state: due in (t - L, t] */
            double want = dfloor(90 * (double)t) - dfloor(90 * ((double)t - 0.75));
            CHECK(fabs((double)n - want) <= 1, "t %g: %zu alive, want %g +- 1", (double)t, n, want);
        }
    }
    CHECK(max_alive >= 66 && max_alive <= 69, "at most rate * L = 67.5 alive, saw %llu",
          (unsigned long long)max_alive);
    test_world_free(w);
}

/* The stream: no forces, no spread, no radius: every particle lies on the line
 * pos + vel a, at its age a = t - te, te = k / rate. Verlet with zero acceleration is
 * x += v dt: exact up to round-off. */
TEST(stream_positions_follow_emission_times) {
    ps_world *w = mk(3, 1);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_emitter_def d = ps_emitter_def_default();
    d.rate = 40;
    d.pos = v3(1, 2, 3);
    d.vel = v3(0.5, 4, 0);
    d.spread = 0;
    d.lifetime = 0;
    ps_system *s = emitter(w, &d);
    if (!s) { test_world_free(w); return; }
    for (int k = 0; k < 30; k++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 24), 1)); /* 1.25 s */
    size_t n = ps_world_count(w);
    CHECK(n == 50 || n == 49, "40/s for 1.25 s: %zu", n);
    const ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    const double t = (double)ps_world_time(w);
#ifdef PS_FLOAT
    const double tol = 1e-4; /* ~30 float steps of x += v dt with |x| ~ 5 */
#else
    const double tol = 1e-12;
#endif
    double worst = 0;
    for (size_t r = 0; r < n; r++) { /* row r is the (r+1)-th emitted (no despawns) */
        double a = t - (double)(r + 1) / 40;
        double ex = 1 + 0.5 * a, ey = 2 + 4 * a;
        double e = fabs((double)x[r].x - ex) + fabs((double)x[r].y - ey) + fabs((double)x[r].z - 3);
        if (e > worst) worst = e;
        CHECK(v[r].x == d.vel.x && v[r].y == d.vel.y && v[r].z == 0, "velocity of row %zu", r);
    }
    CHECK(worst <= tol, "worst position error %g (tolerance %g)", worst, tol);
    test_world_free(w);
}

/* Same seed, same hash; another seed, another hash; spread and radius draw from the
 * world's stream, so two emitters in one world differ from one emitter alone. */
TEST(same_seed_same_hash) {
    uint64_t h[3];
    for (int i = 0; i < 3; i++) {
        ps_world *w = mk(i < 2 ? 42 : 43, 2);
        CHECK(w != NULL, "world");
        if (!w) return;
        ps_emitter_def d = ps_emitter_def_default();
        d.rate = 120;
        d.radius = (ps_real)0.2;
        d.spread = 2;
        d.lifetime = 1;
        emitter(w, &d);
        d.pos = v3(3, 0, 0);
        d.groups = 2;
        emitter(w, &d);
        ps_gravity_def g = ps_gravity_def_default();
        CHECK_OK(ps_add_gravity(w, &g, NULL));
        for (int k = 0; k < 90; k++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 2));
        h[i] = ps_world_state_hash(w);
        CHECK(ps_world_count(w) > 150, "two streams alive: %zu", ps_world_count(w));
        test_world_free(w);
    }
    CHECK(h[0] == h[1], "same seed, same hash: %llx vs %llx", (unsigned long long)h[0],
          (unsigned long long)h[1]);
    CHECK(h[0] != h[2], "another seed, another hash");
}

/* A force that is NaN once armed: the guard refuses the step. */
typedef struct bomb_def {
    ps_real armed;
} bomb_def;
static ps_status bomb_validate(const void *def, char *msg, size_t n) {
    (void)def;
    (void)msg;
    (void)n;
    return PS_OK;
}
static ps_status bomb_apply(ps_system *s, const ps_eval *e) {
    const bomb_def *d = (const bomb_def *)ps_system_params(s);
    if (d->armed != 0)
        for (size_t i = 0; i < e->n; i++) e->f[i].x += (ps_real)NAN;
    return PS_OK;
}
static const ps_system_class bomb_class = {
    .name = "test_bomb", .phase = PS_PHASE_FORCE, .params_size = sizeof(bomb_def),
    .validate = bomb_validate, .apply = bomb_apply};

TEST(refused_step_emits_nothing) {
    ps_world *a = mk(5, 1), *b = mk(5, 1);
    CHECK(a && b, "worlds");
    if (!a || !b) { test_world_free(a); test_world_free(b); return; }
    ps_emitter_def d = ps_emitter_def_default();
    d.rate = 55;
    d.lifetime = (ps_real)0.3;
    ps_system *sa = emitter(a, &d), *sb = emitter(b, &d), *bomb = NULL;
    bomb_def off = {0}, on = {1};
    CHECK_OK(ps_world_add_system(a, &bomb_class, &off, &bomb));
    CHECK_OK(ps_world_add_system(b, &bomb_class, &off, NULL));
    if (!sa || !sb || !bomb) { test_world_free(a); test_world_free(b); return; }
    const ps_real dt = (ps_real)(1.0 / 50);
    for (int k = 0; k < 40; k++) {
        if (k == 20) { /* a: one refused step (nothing may change), then on as b */
            CHECK_OK(ps_system_set_params(bomb, &on));
            size_t n0 = ps_world_count(a);
            uint64_t h0 = ps_world_state_hash(a);
            ps_emitter_stats e0 = stats(sa);
            CHECK_STATUS(ps_world_step(a, dt, 1), PS_ERR_NONFINITE);
            ps_emitter_stats e1 = stats(sa);
            CHECK(ps_world_count(a) == n0 && ps_world_state_hash(a) == h0 &&
                      e1.emitted == e0.emitted && e1.expired == e0.expired,
                  "a refused step changed the world or the emitter");
            CHECK_OK(ps_system_set_params(bomb, &off));
        }
        CHECK_OK(ps_world_step(a, dt, 1));
        CHECK_OK(ps_world_step(b, dt, 1));
    }
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b) && ps_world_count(a) == ps_world_count(b),
          "the run with a refused step differs from the run without");
    test_world_free(a);
    test_world_free(b);
}

/* Save at step k, load into a fresh world, continue: bit-identical, counters too. */
#ifndef PS_NO_SNAPSHOT
TEST(snapshot_roundtrip_continues) {
    static unsigned char buf[TEST_N(262144, 131072)];
    ps_world *a = mk(9, 1);
    CHECK(a != NULL, "world");
    if (!a) return;
    ps_emitter_def d = ps_emitter_def_default();
    d.rate = (ps_real)33.3;
    d.spread = 1;
    d.radius = (ps_real)0.1;
    d.lifetime = (ps_real)0.5;
    ps_system *s = emitter(a, &d);
    ps_gravity_def g = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(a, &g, NULL));
    if (!s) { test_world_free(a); return; }
    for (int k = 0; k < 25; k++) CHECK_OK(ps_world_step(a, (ps_real)0.02, 1));
    size_t n = 0;
    ps_status st = ps_world_save(a, buf, sizeof buf, &n);
    CHECK(st == PS_OK, "save: %s %s", ps_status_str(st), ps_world_last_error(a));
    ps_world_def fd = ps_world_def_default();
    fd.capacity = 4;
    fd.arena_extra = ps_emitter_arena_bytes(CAP) + 1024;
#ifdef PS_NO_HEAP
    fd.capacity = CAP;
#endif
    ps_world *b = test_world(&fd);
    CHECK(b != NULL, "fresh world");
    if (!b || st != PS_OK) { test_world_free(a); test_world_free(b); return; }
    st = ps_world_load(b, buf, n);
    CHECK(st == PS_OK, "load: %s %s", ps_status_str(st), ps_world_last_error(b));
    ps_system *sb = ps_world_system_at(b, 0);
    for (int k = 0; k < 40; k++) {
        CHECK_OK(ps_world_step(a, (ps_real)0.02, 1));
        CHECK_OK(ps_world_step(b, (ps_real)0.02, 1));
    }
    ps_emitter_stats ea = stats(s), eb = stats(sb);
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "hash after continuing");
    CHECK(ea.emitted == eb.emitted && ea.expired == eb.expired && ea.alive == eb.alive &&
              ea.tag == eb.tag,
          "counters after continuing");
    test_world_free(a);
    test_world_free(b);
}
#endif

/* max_alive, the world's capacity and a lifetime shorter than a step: dropped and
 * counted, never an error. */
TEST(limits_drop_and_count) {
    ps_world *w = mk(11, 2);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_emitter_def d = ps_emitter_def_default();
    d.rate = 1000;
    d.lifetime = 0;
    d.max_alive = 25;
    ps_system *s = emitter(w, &d);
    if (!s) { test_world_free(w); return; }
    for (int k = 0; k < 10; k++) CHECK_OK(ps_world_step(w, (ps_real)0.01, 1));
    ps_emitter_stats e = stats(s);
    CHECK(e.alive == 25 && ps_world_count(w) == 25, "max_alive: %llu alive",
          (unsigned long long)e.alive);
    CHECK(e.emitted == 100 || e.emitted == 99, "1000/s for 0.1 s: %llu", (unsigned long long)e.emitted);
    CHECK(e.dropped == e.emitted - 25 && e.spawned == 25, "dropped %llu",
          (unsigned long long)e.dropped);
    /* a despawn by hand frees a place: the next step fills it */
    CHECK_OK(ps_despawn(w, ps_world_ids(w)[3]));
    CHECK_OK(ps_world_step(w, (ps_real)0.01, 1));
    CHECK(stats(s).alive == 25, "refilled to max_alive");
    /* max_alive lowered below the number alive: nothing is emitted, nobody removed */
    d.max_alive = 10;
    CHECK_OK(ps_system_set_params(s, &d));
    CHECK_OK(ps_world_step(w, (ps_real)0.01, 1));
    CHECK(stats(s).alive == 25 && ps_world_count(w) == 25, "above max_alive: %llu alive",
          (unsigned long long)stats(s).alive);
    CHECK_OK(ps_world_remove_system(w, s));

    /* born expired: particles due every 2 ms, a lifetime of 1 ms, steps of 10 ms: of
     * each step's five only one due in its last millisecond can be seen (and it expires
     * at the next step); the others are counted as expired without being spawned */
    d.max_alive = 0;
    d.rate = 500;
    d.lifetime = (ps_real)0.001;
    size_t n0 = ps_world_count(w);
    s = emitter(w, &d);
    if (!s) { test_world_free(w); return; }
    for (int k = 0; k < 10; k++) CHECK_OK(ps_world_step(w, (ps_real)0.01, 1));
    e = stats(s);
    CHECK(e.emitted >= 49 && e.expired + e.alive == e.emitted && e.alive <= 1 &&
              e.spawned <= 10 + 1 && ps_world_count(w) == n0 + e.alive,
          "lifetime < step: due %llu, expired %llu, alive %llu", (unsigned long long)e.emitted,
          (unsigned long long)e.expired, (unsigned long long)e.alive);
    /* a huge step is capped at PS_EMITTER_MAX_BURST and the rest dropped: still fine */
    d.lifetime = 0;
    d.rate = (ps_real)1e9;
    CHECK_OK(ps_system_set_params(s, &d));
    ps_status st = ps_world_step(w, (ps_real)1e6, 1);
    CHECK(st == PS_OK, "huge step: %s %s", ps_status_str(st), ps_world_last_error(w));
    e = stats(s);
    CHECK(e.dropped > 0 && ps_world_count(w) <= n0 + PS_EMITTER_MAX_BURST, "burst cap: %zu alive",
          ps_world_count(w));
    test_world_free(w);

#ifdef PS_NO_HEAP
    /* an arena world that fills up: the emitter drops, the step succeeds */
    ps_world_def ad = ps_world_def_default();
    ad.capacity = 40;
    ad.arena_extra = ps_emitter_arena_bytes(40) + 256;
    ps_world *aw = test_world(&ad);
    CHECK(aw != NULL, "arena world");
    if (!aw) return;
    d = ps_emitter_def_default();
    d.rate = 1000;
    d.lifetime = 0;
    s = emitter(aw, &d);
    for (int k = 0; k < 10 && s; k++) CHECK_OK(ps_world_step(aw, (ps_real)0.01, 1));
    if (s) {
        e = stats(s);
        CHECK(ps_world_count(aw) == 40 && e.dropped > 0 && ps_world_last_error(aw)[0] == '\0',
              "full arena: %zu rows, dropped %llu, message '%s'", ps_world_count(aw),
              (unsigned long long)e.dropped, ps_world_last_error(aw));
    }
    test_world_free(aw);
#endif
}

/* Bad defs are refused with PS_ERR_INVALID_ARG and change nothing (no system, no
 * column, same state); a bad set_params keeps the old parameters. */
TEST(bad_input_changes_nothing) {
    ps_world *w = mk(13, 2);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_vec3 p = v3(0, 1, 0);
    CHECK_OK(ps_spawn(w, &p, NULL, 1, NULL));
    const ps_real nan = (ps_real)NAN, inf = (ps_real)INFINITY;
    for (int k = 0; k < 16; k++) {
        ps_emitter_def d = ps_emitter_def_default();
        switch (k) {
        case 0: d.rate = nan; break;
        case 1: d.rate = -1; break;
        case 2: d.rate = (ps_real)2e9; break;
        case 3: d.rate = inf; break;
        case 4: d.pos.x = inf; break;
        case 5: d.pos.y = (ps_real)2e15; break;
        case 6: d.vel.z = nan; break;
        case 7: d.radius = -1; break;
        case 8: d.radius = nan; break;
        case 9: d.spread = -(ps_real)0.5; break;
        case 10: d.spread = inf; break;
        case 11: d.lifetime = -1; break;
        case 12: d.lifetime = inf; break;
        case 13: d.mass = 0; break;
        case 14: d.mass = -2; break;
        default: d.mass = nan; break;
        }
        size_t ns = ps_world_system_count(w);
        uint64_t h = ps_world_state_hash(w);
        int col;
        ps_system *s = NULL;
        CHECK_STATUS(ps_add_emitter(w, &d, &s), PS_ERR_INVALID_ARG);
        CHECK(s == NULL && ps_world_system_count(w) == ns && ps_world_state_hash(w) == h &&
                  ps_world_find_column(w, PS_EMITTER_COLUMN, &col) != PS_OK,
              "case %d changed the world", k);
        CHECK(ERROR_SAYS(w, "emitter"), "case %d: message '%s'", k,
              ps_world_last_error(w));
    }
    ps_emitter_def good = ps_emitter_def_default();
    ps_system *s = emitter(w, &good);
    if (!s) { test_world_free(w); return; }
    ps_emitter_def bad = good;
    bad.rate = -3;
    CHECK_STATUS(ps_system_set_params(s, &bad), PS_ERR_INVALID_ARG);
    CHECK(((const ps_emitter_def *)ps_system_params(s))->rate == good.rate, "params kept");
    /* the stats of something that is not an emitter, and a NULL out */
    ps_system *g = NULL;
    ps_gravity_def gd = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &gd, &g));
    ps_emitter_stats e;
    CHECK_STATUS(ps_emitter_stats_get(g, &e), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_emitter_stats_get(NULL, &e), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_emitter_stats_get(s, NULL), PS_ERR_INVALID_ARG);
    /* a world step with a bad dt is refused before the emitter runs */
    CHECK_STATUS(ps_world_step(w, nan, 1), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_world_step(w, -1, 1), PS_ERR_INVALID_ARG);
    CHECK(stats(s).emitted == 0 && ps_world_count(w) == 1, "refused steps emitted");
    test_world_free(w);
}

int main(void) {
    RUN(count_over_time_is_rate_times_time);
    RUN(lifetimes_are_honoured);
    RUN(stream_positions_follow_emission_times);
    RUN(same_seed_same_hash);
    RUN(refused_step_emits_nothing);
#ifndef PS_NO_SNAPSHOT
    RUN(snapshot_roundtrip_continues);
#else
    SKIP(snapshot_roundtrip_continues, "compiled out (PS_NO_SNAPSHOT)");
#endif
    RUN(limits_drop_and_count);
    RUN(bad_input_changes_nothing);
    END();
}
#endif
