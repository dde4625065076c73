/* Colliders and the step's fast paths (issue 7, item 6): what the speed-ups must not
 * change. collide_contact.c says how the work runs ("Where the work runs", "Folded
 * forces"); these tests hold it to the physics and to the bits.
 *
 * References:
 * - Static Coulomb friction (VALIDATION.md, "Coulomb friction"): on an incline with
 *   tan alpha <= mu, and on a floor, a particle at rest stays at rest. Gravity, drag and
 *   wind now stay folded into the integrator's coefficients with colliders present, so
 *   the acceleration the step computes for a held particle, g + k (F' + b - c v) with
 *   F' = -(m g + b - c v), is zero only up to the rounding of k m against 1 (k = 1/m
 *   rounded: in double fl(k fl(m g)) - g is 1.8e-15 m/s^2 for m = 2.5, -1.8e-15 for
 *   m = 3; in float -9.5e-7 for m = 3.7). The held particle must still be exactly where
 *   it was: position and velocity compared with ==, every step, every integrator, for
 *   masses with and without that rounding. The particles sit at the origin, where one
 *   ulp is far below the drift such a residue would cause (h^2 1e-15 ~ 1e-19 m).
 * - Incline with drag and wind (Taylor, Classical Mechanics ch. 2, with Coulomb
 *   friction): along the slope m dv/dt = m A - c v, with c the drag plus wind
 *   coefficients, b = k_w w the wind's force, A = g sin(alpha) - mu (g cos(alpha) -
 *   b_n / m) + b_t / m (b_t along the slope, b_n along the normal, away from it):
 *   v(t) = A tau (1 - e^(-t/tau)), s(t) = A tau (t - tau (1 - e^(-t/tau))), tau = m / c.
 *   RK4 at h = 1/240 s with tau = 3.125 s: global error of order (h / tau)^4 s ~ 1e-10 m;
 *   we allow 1e-8 m and 1e-8 m/s (float: 1e-3, the round-off of ~1e3 float steps).
 * - Nothing touches, nothing changes: a particle that never comes within the touching
 *   distance of a surface gets no contact force, and a chunk of rows where none touches
 *   anything takes the integrator's folded-only pass, the same arithmetic as its
 *   general pass with a zero force. So such a particle's state is bit for bit its state
 *   in the same world without colliders (raw bytes compared), whatever its chunk-mates
 *   do; and where the step keeps s_n (the guard's backup or the colliders' own copy)
 *   changes no bit either.
 * - The guard's exact rollback (world.h) with colliders and sub-steps: a refused step
 *   leaves the raw bytes as they were, and the run then continues bit for bit like a
 *   run that never attempted it.
 * - Snapshots (VALIDATION.md, "Determinism"): a run saved and restored halfway ends
 *   with the same hash as the uninterrupted run (the restored world has no far marks
 *   yet and decides every row from scratch: the same decisions).
 * - Positions written directly between steps (docs/collisions.md): a particle put onto
 *   a floor at rest stays exactly there and never goes below it.
 * - Golden hashes (VALIDATION.md, "Determinism"; test_determinism.c's rule): two fixed
 *   collider scenes give a fixed state hash (raw bytes of x and v, no tolerance). Every
 *   build of the same precision must give it: the default one, -DPS_NO_FAST_PATHS
 *   (which leaves out the chunk tests, the far marks and the integrators' one-pass
 *   loops: the fast paths are exact shortcuts, not approximations), the sanitizer
 *   build, the emulated Cortex-M board. THE RULE of test_determinism.c applies: the
 *   values change only in a commit that says why. */
#include <stdint.h>
#include <string.h>
#include "check.h"

#ifdef PS_FLOAT
#define TOL_S 1e-3
#define TOL_ON 1e-4 /* m: on the plane (float contact tolerance 1e-5, round-off) */
#else
#define TOL_S 1e-8
#define TOL_ON 1e-9
#endif
#define G 9.81
#define PI 3.14159265358979323846

static const char *const integrators[4] = {"verlet", "rk4", "symplectic_euler", "euler"};

static ps_world *mk(const char *integ, size_t cap, size_t ncoll, int guard) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integ;
    d.capacity = cap;
    d.guard = guard;
    d.arena_extra = ps_collide_arena_bytes(cap, ncoll, 0);
    return test_world(&d);
}

/* Gravity, drag and wind: all three fold into the integrator's coefficients. */
static void linear_forces(ps_world *w, double kd, ps_vec3 wind, double kw) {
    ps_gravity_def g = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &g, NULL));
    ps_drag_def dd = ps_drag_def_default();
    dd.kd = (ps_real)kd;
    CHECK_OK(ps_add_drag(w, &dd, NULL));
    ps_wind_def wd = ps_wind_def_default();
    wd.velocity = wind;
    wd.k = (ps_real)kw;
    CHECK_OK(ps_add_wind(w, &wd, NULL));
}

static uint64_t rng = 0x2545F4914F6CDD1Dull;
static double urand(void) {
    rng ^= rng >> 12;
    rng ^= rng << 25;
    rng ^= rng >> 27;
    return (double)((rng * 2685821657736338717ull) >> 11) / 9007199254740992.0;
}

/* (sx u1 + ox, sy u2 + oy, sz u3 + oz) for three draws u1, u2, u3 in that order (one
 * statement each: the order of a call's arguments is unspecified in C, and differs
 * between the host's compiler and the board's). */
static ps_vec3 uvec(double sx, double ox, double sy, double oy, double sz, double oz) {
    const double a = urand();
    const double b = urand();
    const double c = urand();
    return v3(sx * a + ox, sy * b + oy, sz * c + oz);
}

static int same_row(const ps_world *a, size_t ra, const ps_world *b, size_t rb) {
    const ps_vec3 *xa = ps_world_positions((ps_world *)a), *xb = ps_world_positions((ps_world *)b);
    const ps_vec3 *va = ps_world_velocities((ps_world *)a), *vb = ps_world_velocities((ps_world *)b);
    return memcmp(&xa[ra], &xb[rb], sizeof(ps_vec3)) == 0 &&
           memcmp(&va[ra], &vb[rb], sizeof(ps_vec3)) == 0;
}

/* ---- exact rest with folded forces ---------------------------------------------------- */

/* One particle on an incline (tan alpha = 0.5 < mu = 0.6) and one on a floor, each
 * with its own plane (groups) through the origin, under folded gravity, drag and wind;
 * masses 1, 2.5, 3 and 3.7 (see the top): held exactly, every step. */
TEST(held_at_rest_exactly_with_folded_forces) {
    const double a = atan(0.5), masses[4] = {1, 2.5, 3, 3.7};
    const int steps = TEST_N(10000, 1500);
    for (int q = 0; q < 4; q++)
        for (int k = 0; k < 4; k++) {
            ps_world *w = mk(integrators[q], 16, 2, 1);
            if (!w) return;
            /* wind of 0.1 N: well inside the friction cone of either particle */
            linear_forces(w, 0.3, v3(0.5, 0, 0.2), 0.2);
            ps_plane_def pd = ps_plane_def_default();
            pd.normal = v3(-sin(a), cos(a), 0);
            pd.friction = (ps_real)0.6;
            ps_system *incline, *floor_;
            CHECK_OK(ps_add_plane(w, &pd, &incline));
            pd = ps_plane_def_default();
            pd.friction = (ps_real)0.6;
            CHECK_OK(ps_add_plane(w, &pd, &floor_));
            ps_system_set_group(incline, 1u);
            ps_system_set_group(floor_, 2u);
            ps_vec3 p[2] = {v3(0, 0, 0), v3(0, 0, 0)};
            ps_real m[2] = {(ps_real)masses[k], (ps_real)masses[k]};
            uint32_t gr[2] = {1u, 2u};
            CHECK_OK(ps_spawn_batch(w, 2, p, NULL, m, gr, NULL));
            int bad = -1;
            for (int s = 0; s < steps && bad < 0; s++) {
                CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
                const ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
                for (int i = 0; i < 2; i++)
                    if (!(x[i].x == p[i].x && x[i].y == p[i].y && x[i].z == p[i].z && v[i].x == 0 &&
                          v[i].y == 0 && v[i].z == 0))
                        bad = s;
            }
            const ps_vec3 *x = ps_world_positions(w);
            CHECK(bad < 0, "%s, m = %g: moved at step %d (incline %.17g %.17g, floor %.17g)",
                  integrators[q], masses[k], bad, (double)x[0].x - p[0].x, (double)x[0].y - p[0].y,
                  (double)x[1].y - p[1].y);
            test_world_free(w);
        }
}

/* ---- sliding with folded drag and wind ------------------------------------------------ */

TEST(incline_with_drag_and_wind_closed_form) {
    const double al = 30 * PI / 180, mu = 0.3, m = 2.5, kd = 0.5, kw = 0.3, h = 1.0 / 240;
    const ps_vec3 nrm = v3(-sin(al), cos(al), 0), down = v3(-cos(al), -sin(al), 0);
    /* wind 1 m/s down the slope and 0.5 m/s away from it: b = kw w */
    const double wt = 1, wn = 0.5;
    const double c = kd + kw, tau = m / c;
    const double A = G * sin(al) - mu * (G * cos(al) - kw * wn / m) + kw * wt / m;
    ps_world *w = mk("rk4", 16, 1, 1);
    if (!w) return;
    linear_forces(w, kd, v3(wt * down.x + wn * nrm.x, wt * down.y + wn * nrm.y, 0), kw);
    ps_plane_def pd = ps_plane_def_default();
    pd.normal = nrm;
    pd.friction = (ps_real)mu;
    pd.restitution = 0;
    CHECK_OK(ps_add_plane(w, &pd, NULL));
    ps_vec3 p = v3(0, 0, 0);
    CHECK_OK(ps_spawn(w, &p, NULL, (ps_real)m, NULL));
    double worst_s = 0, worst_v = 0, worst_n = 0;
    int zbad = 0;
    for (int n = 1; n <= 960; n++) {
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        const double t = n * h, e = exp(-t / tau);
        const ps_vec3 x = ps_world_positions(w)[0], v = ps_world_velocities(w)[0];
        const double s = x.x * down.x + x.y * down.y, vs = v.x * down.x + v.y * down.y;
        const double ds = fabs(s - A * tau * (t - tau * (1 - e))), dv = fabs(vs - A * tau * (1 - e));
        const double dn = fabs(x.x * nrm.x + x.y * nrm.y);
        if (ds > worst_s) worst_s = ds;
        if (dv > worst_v) worst_v = dv;
        if (dn > worst_n) worst_n = dn;
        zbad |= x.z != 0;
    }
    CHECK(worst_s <= TOL_S && worst_v <= TOL_S, "s(t) off by up to %g m, v(t) by %g m/s", worst_s,
          worst_v);
    CHECK(worst_n <= TOL_ON, "left the slope by %g m", worst_n);
    CHECK(!zbad, "moved across the slope");
    /* and it did slide: 4 s of it */
    CHECK(ps_world_positions(w)[0].x < -1, "x = %g", (double)ps_world_positions(w)[0].x);
    test_world_free(w);
}

/* ---- nothing touches, nothing changes ------------------------------------------------- */

enum { N_FREE = TEST_N(700, 160) };

/* World "free": n particles under gravity, drag and wind. World "box": the same
 * particles at rows 0, 2, 4, ... of the first 2n rows, then at every row after that;
 * between them (odd rows) particles of group 2 bouncing and sliding on a floor that
 * acts on group 2 only; a big box (group 1) that the first particles never come near. */
static void free_and_box(const char *integ, int guard, ps_world **wf, ps_world **wb) {
    const size_t n = N_FREE, nb = 2 * n;
    ps_world *f = mk(integ, n, 0, guard), *b = mk(integ, nb, 2, guard);
    *wf = f;
    *wb = b;
    if (!f || !b) return;
    linear_forces(f, 0.05, v3(1, 0, -0.5), 0.02);
    linear_forces(b, 0.05, v3(1, 0, -0.5), 0.02);
    ps_box_def bd = ps_box_def_default();
    bd.lo = v3(-50, -50, -50);
    bd.hi = v3(50, 50, 50);
    ps_plane_def pd = ps_plane_def_default();
    pd.point = v3(0, -20, 0);
    pd.restitution = (ps_real)0.5;
    pd.friction = (ps_real)0.3;
    ps_system *box = NULL, *floor_ = NULL;
#ifndef PS_COLLIDE_PLANES_ONLY
    CHECK_OK(ps_add_box(b, &bd, &box));
#else
    (void)bd;
    pd.point = v3(0, -60, 0); /* a far floor for group 1 instead of the box */
    CHECK_OK(ps_add_plane(b, &pd, &box));
    pd.point = v3(0, -20, 0);
#endif
    CHECK_OK(ps_add_plane(b, &pd, &floor_));
    ps_system_set_group(box, 1u);
    ps_system_set_group(floor_, 2u);
    rng = 0x2545F4914F6CDD1Dull;
    size_t row = 0;
    for (size_t i = 0; i < n; i++) {
        ps_vec3 p = uvec(20, -10, 10, 5, 20, -10);
        ps_vec3 v = uvec(2, -1, 2, -1, 2, -1);
        ps_real m = (ps_real)(0.5 + 2.5 * urand());
        CHECK_OK(ps_spawn(f, &p, &v, m, NULL));
        CHECK_OK(ps_spawn(b, &p, &v, m, NULL));
        row++;
        if (i < n / 2) { /* a bouncing chunk-mate */
            ps_vec3 q = uvec(20, -10, 0.5, -20, 20, -10);
            ps_vec3 u = uvec(4, -2, 3, -2, 4, -2);
            ps_real mq = (ps_real)(0.5 + 2.5 * urand());
            uint32_t g2 = 2u;
            CHECK_OK(ps_spawn_batch(b, 1, &q, &u, &mq, &g2, NULL));
            row++;
        }
    }
    (void)row;
}

/* Row of world "box" holding the i-th particle of world "free". */
static size_t box_row(size_t i) { return i < N_FREE / 2 ? 2 * i : i + N_FREE / 2; }

TEST(untouched_particles_bit_for_bit_free) {
    const int subs[2] = {1, 3};
    for (int q = 0; q < 4; q++)
        for (int gd = 0; gd <= 1; gd++)
            for (int si = 0; si < 2; si++) {
                ps_world *f, *b;
                free_and_box(integrators[q], gd, &f, &b);
                if (!f || !b) {
                    if (f) test_world_free(f);
                    if (b) test_world_free(b);
                    return;
                }
                uint64_t hits = 0;
                for (int s = 0; s < 60; s++) {
                    CHECK_OK(ps_world_step(f, (ps_real)(1.0 / 60), subs[si]));
                    CHECK_OK(ps_world_step(b, (ps_real)(1.0 / 60), subs[si]));
                    ps_collider_stats cs;
                    CHECK_OK(ps_collider_stats_get(ps_world_system_at(b, 4), &cs));
                    hits += cs.impacts + cs.touching;
                }
                size_t differ = 0, first = (size_t)-1;
                for (size_t i = 0; i < N_FREE; i++)
                    if (!same_row(f, i, b, box_row(i))) {
                        differ++;
                        if (first == (size_t)-1) first = i;
                    }
                CHECK(differ == 0, "%s guard %d substeps %d: %zu particles differ from the free "
                      "world (first: %zu)", integrators[q], gd, subs[si], differ, first);
                /* the chunk-mates did collide: the test is not vacuous */
                CHECK(hits > 100, "%s: only %llu impacts and contacts on the floor",
                      integrators[q], (unsigned long long)hits);
                test_world_free(f);
                test_world_free(b);
            }
}

/* Where s_n comes from (the guard's backup, or the colliders' own chunk copy) changes
 * no bit: the same scene with the guard on and off, every row compared. */
TEST(guard_backup_or_own_copy_same_bits) {
    for (int q = 0; q < 2; q++) {
        ps_world *f0, *b0, *f1, *b1;
        free_and_box(integrators[q], 0, &f0, &b0);
        if (f0) test_world_free(f0);
        if (!b0) return;
        free_and_box(integrators[q], 1, &f1, &b1);
        if (f1) test_world_free(f1);
        if (!b1) {
            test_world_free(b0);
            return;
        }
        for (int s = 0; s < 60; s++) {
            CHECK_OK(ps_world_step(b0, (ps_real)(1.0 / 60), 1));
            CHECK_OK(ps_world_step(b1, (ps_real)(1.0 / 60), 1));
        }
        CHECK(ps_world_state_hash(b0) == ps_world_state_hash(b1), "%s: guard off and on differ",
              integrators[q]);
        test_world_free(b0);
        test_world_free(b1);
    }
}

/* ---- the guard, sub-steps, snapshots -------------------------------------------------- */

enum { N_RAIN = TEST_N(1500, 300) };

/* Rain into a floor (and a box around it): particles from y in [0.05, 3] falling at up
 * to 3 m/s, so that impacts, landings and resting contacts come in the first steps. */
static ps_world *rain(const char *integ, int guard) {
    ps_world *w = mk(integ, N_RAIN, 2, guard);
    if (!w) return NULL;
    linear_forces(w, 0.02, v3(0.3, 0, 0), 0.01);
    ps_plane_def pd = ps_plane_def_default();
    pd.restitution = (ps_real)0.4;
    pd.friction = (ps_real)0.5;
    CHECK_OK(ps_add_plane(w, &pd, NULL));
#ifndef PS_COLLIDE_PLANES_ONLY
    ps_box_def bd = ps_box_def_default();
    bd.lo = v3(-3, -1, -3);
    bd.hi = v3(3, 10, 3);
    bd.restitution = (ps_real)0.7;
    CHECK_OK(ps_add_box(w, &bd, NULL));
#endif
    rng = 0x9E3779B97F4A7C15ull;
    for (size_t i = 0; i < N_RAIN; i++) {
        ps_vec3 p = uvec(5, -2.5, 2.95, 0.05, 5, -2.5);
        ps_vec3 v = uvec(1, -0.5, -3, 0, 1, -0.5);
        CHECK_OK(ps_spawn(w, &p, &v, (ps_real)(0.5 + urand()), NULL));
    }
    return w;
}

/* A step made non-finite (a velocity written as NaN) is refused with sub-steps and
 * colliders at work; the world is bit for bit as before, and after the velocity is put
 * back the run goes on exactly like one that never tried. */
TEST(guard_refusal_with_colliders_and_substeps) {
    ps_world *a = rain("verlet", 1), *b = rain("verlet", 1);
    if (!a || !b) {
        if (a) test_world_free(a);
        if (b) test_world_free(b);
        return;
    }
    for (int s = 0; s < 10; s++) {
        CHECK_OK(ps_world_step(a, (ps_real)(1.0 / 60), 3));
        CHECK_OK(ps_world_step(b, (ps_real)(1.0 / 60), 3));
    }
    ps_vec3 *va = ps_world_velocities(a);
    const ps_vec3 keep = va[N_RAIN / 2];
    va[N_RAIN / 2].x = (ps_real)NAN;
    const uint64_t before = ps_world_state_hash(a);
    CHECK_STATUS(ps_world_step(a, (ps_real)(1.0 / 60), 3), PS_ERR_NONFINITE);
    CHECK(ps_world_state_hash(a) == before, "a refused step changed the state");
    va[N_RAIN / 2] = keep;
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "not back where it was");
    for (int s = 0; s < 20; s++) {
        CHECK_OK(ps_world_step(a, (ps_real)(1.0 / 60), 3));
        CHECK_OK(ps_world_step(b, (ps_real)(1.0 / 60), 3));
    }
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "the run after the refusal differs");
    test_world_free(a);
    test_world_free(b);
}

#ifndef PS_NO_SNAPSHOT
static unsigned char snap[TEST_N(1u << 19, 1u << 16)];

/* 40 steps in one go, or 20, a snapshot into a fresh world, and 20 more: same bits. */
TEST(snapshot_halfway_same_bits) {
    ps_world *a = rain("rk4", 0);
    if (!a) return;
    for (int s = 0; s < 40; s++) CHECK_OK(ps_world_step(a, (ps_real)(1.0 / 60), 1));
    const uint64_t want = ps_world_state_hash(a);
    test_world_free(a);
    ps_world *b = rain("rk4", 0);
    if (!b) return;
    for (int s = 0; s < 20; s++) CHECK_OK(ps_world_step(b, (ps_real)(1.0 / 60), 1));
    size_t len = 0;
    CHECK_OK(ps_world_save(b, snap, sizeof snap, &len));
    test_world_free(b);
    ps_world *c = mk("rk4", N_RAIN, 2, 0);
    if (!c) return;
    CHECK_OK(ps_world_load(c, snap, len));
    for (int s = 0; s < 20; s++) CHECK_OK(ps_world_step(c, (ps_real)(1.0 / 60), 1));
    CHECK(ps_world_state_hash(c) == want, "the restored run differs");
    test_world_free(c);
}
#endif

/* ---- positions written between steps -------------------------------------------------- */

/* Far above a floor for some steps (the colliders mark them far), then one is put
 * onto the floor at rest by writing its position and velocity: it stays exactly there
 * (mass 2.5: see the top; the first step lands it by the impact path, which re-runs the
 * rest of the step held at rest); from the next step on it is in contact. */
TEST(position_written_onto_the_floor) {
    enum { N = TEST_N(600, 300) };
    ps_world *w = mk("verlet", N, 1, 1);
    if (!w) return;
    ps_gravity_def g = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &g, NULL));
    ps_plane_def pd = ps_plane_def_default();
    pd.friction = (ps_real)0.5;
    ps_system *floor_;
    CHECK_OK(ps_add_plane(w, &pd, &floor_));
    for (size_t i = 0; i < N; i++) {
        ps_vec3 p = v3(0.01 * (double)i, 50, 0);
        CHECK_OK(ps_spawn(w, &p, NULL, (ps_real)2.5, NULL));
    }
    for (int s = 0; s < 5; s++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
    const size_t r = N / 2;
    ps_world_positions(w)[r] = v3(1.25, 0, -0.5);
    ps_world_velocities(w)[r] = v3(0, 0, 0);
    int bad = -1;
    for (int s = 0; s < 100 && bad < 0; s++) {
        CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
        const ps_vec3 x = ps_world_positions(w)[r], v = ps_world_velocities(w)[r];
        if (!(x.x == (ps_real)1.25 && x.y == 0 && x.z == (ps_real)-0.5 && v.x == 0 && v.y == 0 &&
              v.z == 0))
            bad = s;
        if (s == 1) {
            ps_collider_stats cs;
            CHECK_OK(ps_collider_stats_get(floor_, &cs));
            CHECK(cs.touching == 1, "touching %llu after the first step",
                  (unsigned long long)cs.touching);
        }
    }
    CHECK(bad < 0, "moved at step %d", bad);
    test_world_free(w);
}

/* ---- golden hashes ------------------------------------------------------------------ */

/* Golden values. See THE RULE (test_determinism.c) before editing. */
#ifdef PS_FLOAT
#define GOLDEN_TROUGH 0x575f05eb814f8876ull
#define GOLDEN_OBSTACLES 0x56b354037c073bd7ull
#else
#define GOLDEN_TROUGH 0x9d3ba413ee546d1bull
#define GOLDEN_OBSTACLES 0xeb2cebea098caadaull
#endif

/* 300 particles (masses 0.5 .. 2.5) raining into a trough of three planes (a floor and
 * two walls at 60 degrees, friction, restitution), gravity, drag, wind, 150 steps of
 * verlet and of rk4 with 2 sub-steps, guard on for one of them: impacts, landings,
 * sliding, resting, in few chunks of rows; then (not in a planes-only build) the same
 * rain into a box with a sphere obstacle inside it. */
static uint64_t golden_scene(int obstacles) {
    uint64_t h = 0;
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(q ? "rk4" : "verlet", 300, 3, q);
        if (!w) return 0;
        linear_forces(w, 0.05, v3(0.5, 0, 0.25), 0.03);
        ps_plane_def pd = ps_plane_def_default();
        pd.friction = (ps_real)0.4;
        pd.restitution = (ps_real)0.5;
        if (!obstacles) {
            CHECK_OK(ps_add_plane(w, &pd, NULL));
            pd.normal = v3(1.7320508075688772, 1, 0); /* 60 degrees, no libm: normalised by the plane */
            pd.point = v3(-2, 0, 0);
            CHECK_OK(ps_add_plane(w, &pd, NULL));
            pd.normal = v3(-1.7320508075688772, 1, 0);
            pd.point = v3(2, 0, 0);
            CHECK_OK(ps_add_plane(w, &pd, NULL));
        }
#ifndef PS_COLLIDE_PLANES_ONLY
        else {
            ps_box_def bd = ps_box_def_default();
            bd.lo = v3(-2, 0, -2);
            bd.hi = v3(2, 8, 2);
            bd.friction = (ps_real)0.3;
            bd.restitution = (ps_real)0.6;
            CHECK_OK(ps_add_box(w, &bd, NULL));
            ps_sphere_def sd = ps_sphere_def_default();
            sd.center = v3(0.3, 1, -0.2);
            sd.radius = (ps_real)0.6;
            sd.friction = (ps_real)0.2;
            CHECK_OK(ps_add_sphere(w, &sd, NULL));
        }
#endif
        rng = 0xD1B54A32D192ED03ull;
        for (int i = 0; i < 300; i++) {
            ps_vec3 p = uvec(3.6, -1.8, 4, 0.5, 3.6, -1.8);
            ps_vec3 v = uvec(2, -1, -3, 0, 2, -1);
            CHECK_OK(ps_spawn(w, &p, &v, (ps_real)(0.5 + 2 * urand()), NULL));
        }
        for (int s = 0; s < 150; s++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), q + 1));
        h = h * 0x100000001B3ull ^ ps_world_state_hash(w);
        test_world_free(w);
    }
    return h;
}

TEST(golden_hash_trough) {
    uint64_t h = golden_scene(0);
    printf("golden trough (%s build): 0x%016llx\n", sizeof(ps_real) == 8 ? "double" : "float",
           (unsigned long long)h);
    CHECK(h == GOLDEN_TROUGH, "state hash 0x%016llx, golden 0x%016llx: see THE RULE",
          (unsigned long long)h, (unsigned long long)GOLDEN_TROUGH);
}

#ifndef PS_COLLIDE_PLANES_ONLY
TEST(golden_hash_obstacles) {
    uint64_t h = golden_scene(1);
    printf("golden obstacles (%s build): 0x%016llx\n", sizeof(ps_real) == 8 ? "double" : "float",
           (unsigned long long)h);
    CHECK(h == GOLDEN_OBSTACLES, "state hash 0x%016llx, golden 0x%016llx: see THE RULE",
          (unsigned long long)h, (unsigned long long)GOLDEN_OBSTACLES);
}
#endif

int main(void) {
    RUN(held_at_rest_exactly_with_folded_forces);
    RUN(incline_with_drag_and_wind_closed_form);
    RUN(untouched_particles_bit_for_bit_free);
    RUN(guard_backup_or_own_copy_same_bits);
    RUN(guard_refusal_with_colliders_and_substeps);
#ifndef PS_NO_SNAPSHOT
    RUN(snapshot_halfway_same_bits);
#else
    SKIP(snapshot_halfway_same_bits, "snapshots are compiled out (PS_NO_SNAPSHOT)");
#endif
    RUN(position_written_onto_the_floor);
    RUN(golden_hash_trough);
#ifndef PS_COLLIDE_PLANES_ONLY
    RUN(golden_hash_obstacles);
#else
    SKIP(golden_hash_obstacles, "spheres and boxes are compiled out (PS_COLLIDE_PLANES_ONLY)");
#endif
    END();
}
