/* Wind fields (field.h) and the wind_field system F = k (w(x, t) - v).
 *
 * References (VALIDATION.md, "Wind fields"):
 * - Rankine vortex: swirl speed G r / (2 pi R^2) for r <= R, G / (2 pi r) outside. A
 *   tracer of relaxation time tau = m / k follows w up to a lag tau Dw/Dt (radial here), so
 *   its speed differs from w by O((tau v / r)^2) and it drifts outwards at tau v^2 / r:
 *   with tau v / r <= 4e-3 both are far below the 0.5% asked.
 * - Turbulence: the curl of a potential (Bridson et al. 2007) is divergence-free; central
 *   differences at h = L/100 see only their own truncation error, (|k| h)^2 / 6 <= 7e-4 of
 *   each mode's gradient for |k| L <= 2 pi, less on average. Its mean |w|^2 over a box much
 *   larger than L is the sum of the modes' |w_n|^2 = A^2 (cross terms average out), so the
 *   sampled rms is A up to the sampling error (about 1 / sqrt(points)).
 * - Trilinear interpolation reproduces a linear field exactly (round-off).
 * - Gust: zero outside its box and in the off part of its period (exact zeros). */
#include <stdint.h>
#include "check.h"

#ifdef PS_FLOAT
#define ROUND 2e-5
#else
#define ROUND 1e-12
#endif
#define PI 3.14159265358979323846

#if !defined(PS_NO_WIND_FIELD)

static ps_world *field_world(const char *integrator, size_t grid_nodes) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = 64;
    d.arena_extra = ps_wind_field_arena_bytes(4, grid_nodes);
    return test_world(&d);
}

static ps_system *add_field(ps_world *w, double k, const ps_field_def *terms, int n) {
    ps_wind_field_def d = ps_wind_field_def_default();
    d.k = (ps_real)k;
    ps_system *s = NULL;
    CHECK_OK(ps_add_wind_field(w, &d, &s));
    for (int i = 0; i < n; i++) CHECK_OK(ps_wind_field_add(s, &terms[i]));
    return s;
}

static ps_field_def vortex_def(double gamma, double core) {
    ps_field_def f = ps_field_def_default();
    f.kind = PS_FIELD_VORTEX;
    f.center = v3(0.5, -0.25, 0);
    f.axis = v3(0, 0, 2); /* not unit: the field normalises it */
    f.circulation = (ps_real)gamma;
    f.core_radius = (ps_real)core;
    return f;
}

/* Tracers in a Rankine vortex move on circles at its swirl speed. */
TEST(vortex_tracers) {
    const double gamma = 2 * PI, R = 1, k = 1000; /* m = 1: tau = 1 ms */
    ps_world *w = field_world("rk4", 0);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_field_def f = vortex_def(gamma, R);
    add_field(w, k, &f, 1);
    const double radii[] = {0.25, 0.5, 0.9, 1.5, 2, 4};
    enum { NR = 6 };
    ps_id ids[NR];
    for (int i = 0; i < NR; i++) {
        ps_vec3 p = v3(0.5 + radii[i], -0.25, 0.1 * i), v = v3(0, 0, 0);
        CHECK_OK(ps_spawn(w, &p, &v, 1, &ids[i]));
    }
    for (int s = 0; s < 4000; s++) CHECK_OK(ps_world_step(w, 2.5e-4, 1)); /* 1 s = 1000 tau */
    const ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    for (int i = 0; i < NR; i++) {
        const double dx = x[i].x - 0.5, dy = x[i].y + 0.25, r = sqrt(dx * dx + dy * dy);
        const double want = r <= R ? gamma * r / (2 * PI * R * R) : gamma / (2 * PI * r);
        const double speed = sqrt((double)v[i].x * v[i].x + (double)v[i].y * v[i].y);
        CHECK_REL(speed, want, 5e-3, "swirl speed at r = %g (started at %g)", r, radii[i]);
        CHECK_REL(r, radii[i], 5e-3, "stays on its circle");
        /* right-handed about +z: v along z x r */
        CHECK(-dy * v[i].x + dx * v[i].y > 0, "turns counter-clockwise about +z");
        CHECK_CLOSE(v[i].z, 0, 1e-6, "no axial wind");
    }
    test_world_free(w);
}

static double vnorm2(ps_vec3 a) { return (double)a.x * a.x + (double)a.y * a.y + (double)a.z * a.z; }

#if !defined(PS_NO_WIND_TURBULENCE) || !defined(PS_NO_WIND_GRID)
/* deterministic points in [lo, lo + size)^3 (for the turbulence and grid tests) */
static uint64_t lcg_state = 12345;
static double urand(void) {
    lcg_state = lcg_state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(lcg_state >> 11) * (1.0 / 9007199254740992.0);
}
#endif

#ifndef PS_NO_WIND_TURBULENCE
static ps_field_def turb_def(double amp, double L, uint32_t seed) {
    ps_field_def f = ps_field_def_default();
    f.kind = PS_FIELD_TURBULENCE;
    f.amplitude = (ps_real)amp;
    f.length_scale = (ps_real)L;
    f.seed = seed;
    return f;
}

TEST(turbulence_divergence_free) {
    const double L = 0.7, h = L / 100;
    ps_field_def f = turb_def(2.0, L, 7);
    CHECK_OK(ps_field_check(&f, NULL, 0));
    enum { N = TEST_N(10000, 1000) };
    double div2 = 0, grad2 = 0;
    for (int p = 0; p < N; p++) {
        ps_vec3 c = v3(10 * L * urand(), 10 * L * urand(), 10 * L * urand());
        ps_vec3 pts[6], w6[6];
        for (int a = 0; a < 6; a++) {
            pts[a] = c;
            (&pts[a].x)[a / 2] += (ps_real)(a % 2 ? -h : h);
        }
        CHECK_OK(ps_field_sample(&f, 1, 0, 6, pts, w6));
        double div = 0;
        for (int a = 0; a < 3; a++) {
            for (int comp = 0; comp < 3; comp++) {
                const double d = ((&w6[2 * a].x)[comp] - (&w6[2 * a + 1].x)[comp]) / (2 * h);
                grad2 += d * d;
                if (comp == a) div += d;
            }
        }
        div2 += div * div;
    }
    const double ratio = sqrt(div2 / grad2);
    CHECK(ratio < 1e-3, "rms divergence / rms |grad w| = %.3e (want < 1e-3)", ratio);
    CHECK(grad2 > 0, "the field varies");
}

TEST(turbulence_rms_is_amplitude) {
    const double A = 1.5, L = 0.2, B = 200 * L;
    ps_field_def f = turb_def(A, L, 11);
    enum { N = TEST_N(100000, 10000), BLK = 100 };
    double sum = 0;
    ps_vec3 pts[BLK], ws[BLK];
    for (int p = 0; p < N; p += BLK) {
        for (int i = 0; i < BLK; i++) pts[i] = v3(B * urand(), B * urand(), B * urand());
        CHECK_OK(ps_field_sample(&f, 1, 0, BLK, pts, ws));
        for (int i = 0; i < BLK; i++) sum += vnorm2(ws[i]);
    }
    CHECK_REL(sqrt(sum / N), A, 0.05, "rms speed over a %g m box", B);
}

#ifndef PS_FLOAT
static uint64_t fnv(const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 1099511628211ull;
    return h;
}
#endif

TEST(turbulence_seeded) {
    enum { N = 200 };
    ps_vec3 pts[N], a[N], b[N], c[N];
    for (int i = 0; i < N; i++) pts[i] = v3(3 * urand() - 1, 3 * urand(), 3 * urand() + 2);
    ps_field_def f1 = turb_def(1, 0.5, 42), f2 = turb_def(1, 0.5, 42), f3 = turb_def(1, 0.5, 43);
    f1.time_scale = f2.time_scale = f3.time_scale = 2; /* evolving */
    CHECK_OK(ps_field_sample(&f1, 1, 0.75, N, pts, a));
    CHECK_OK(ps_field_sample(&f2, 1, 0.75, N, pts, b));
    CHECK_OK(ps_field_sample(&f3, 1, 0.75, N, pts, c));
    CHECK(memcmp(a, b, sizeof a) == 0, "same seed, same field bit for bit");
    int differ = 0;
    for (int i = 0; i < N; i++) differ += vnorm2(v3(a[i].x - c[i].x, a[i].y - c[i].y, a[i].z - c[i].z)) > 1e-6;
    CHECK(differ > N * 9 / 10, "another seed, another field (%d of %d points differ)", differ, N);
    /* evolving: a later time differs; frozen: it does not */
    CHECK_OK(ps_field_sample(&f1, 1, 1.75, N, pts, c));
    CHECK(memcmp(a, c, sizeof a) != 0, "time_scale 2: the field changes in 1 s");
    f1.time_scale = 0;
    CHECK_OK(ps_field_sample(&f1, 1, 0, N, pts, a));
    CHECK_OK(ps_field_sample(&f1, 1, 100, N, pts, b));
    CHECK(memcmp(a, b, sizeof a) == 0, "time_scale 0: frozen");
#ifndef PS_FLOAT
    /* the same numbers on every IEEE double platform: the noise uses no libm but sqrt
     * (exactly rounded), so this hash of the frozen field is pinned */
    const uint64_t hash = fnv(a, sizeof a);
    CHECK(hash == 0x79fd1fd27b21748bull, "hash %016llx", (unsigned long long)hash);
#endif
}
#endif /* PS_NO_WIND_TURBULENCE */

#ifndef PS_NO_WIND_GRID
/* w = M x + b, linear */
static ps_vec3 lin(ps_vec3 p) {
    return v3(0.5 * p.x - 2 * p.y + 0.25 * p.z + 1, 3 * p.x + p.z - 0.5, -p.x + 0.75 * p.y + 2 * p.z);
}

TEST(grid_linear_exact_and_clamped) {
    enum { NX = 4, NY = 5, NZ = 3 };
    static ps_vec3 vals[NX * NY * NZ];
    const ps_vec3 lo = v3(-1, 0, 2), hi = v3(2, 1, 3.5);
    for (int i = 0; i < NX; i++)
        for (int j = 0; j < NY; j++)
            for (int k = 0; k < NZ; k++)
                vals[(i * NY + j) * NZ + k] = lin(v3(lo.x + i * (hi.x - lo.x) / (NX - 1),
                                                     lo.y + j * (hi.y - lo.y) / (NY - 1),
                                                     lo.z + k * (hi.z - lo.z) / (NZ - 1)));
    ps_field_def f = ps_field_def_default();
    f.kind = PS_FIELD_GRID;
    f.lo = lo;
    f.hi = hi;
    f.nx = NX;
    f.ny = NY;
    f.nz = NZ;
    f.values = vals;
    CHECK_OK(ps_field_check(&f, NULL, 0));
    for (int p = 0; p < 500; p++) {
        ps_vec3 x = v3(lo.x + (hi.x - lo.x) * urand(), lo.y + (hi.y - lo.y) * urand(),
                       lo.z + (hi.z - lo.z) * urand()), w1, want = lin(x);
        CHECK_OK(ps_field_sample(&f, 1, 0, 1, &x, &w1));
        CHECK_CLOSE(w1.x, want.x, 8 * ROUND, "inside x");
        CHECK_CLOSE(w1.y, want.y, 8 * ROUND, "inside y");
        CHECK_CLOSE(w1.z, want.z, 8 * ROUND, "inside z");
        /* outside: the value at the nearest point of the box */
        ps_vec3 o = v3(x.x + (p % 3 == 0 ? 5 : 0), x.y - (p % 3 == 1 ? 7 : 0), x.z + (p % 2 ? 3 : -4));
        ps_vec3 cl = v3(o.x < lo.x ? lo.x : o.x > hi.x ? hi.x : o.x, o.y < lo.y ? lo.y : o.y > hi.y ? hi.y : o.y,
                        o.z < lo.z ? lo.z : o.z > hi.z ? hi.z : o.z);
        want = lin(cl);
        CHECK_OK(ps_field_sample(&f, 1, 0, 1, &o, &w1));
        CHECK_CLOSE(w1.x, want.x, 8 * ROUND, "clamped x");
        CHECK_CLOSE(w1.y, want.y, 8 * ROUND, "clamped y");
        CHECK_CLOSE(w1.z, want.z, 8 * ROUND, "clamped z");
    }
    /* at the nodes: the values themselves */
    ps_vec3 node = v3(lo.x + (hi.x - lo.x) / 3, lo.y + (hi.y - lo.y) * 0.5, hi.z), w1;
    CHECK_OK(ps_field_sample(&f, 1, 0, 1, &node, &w1));
    CHECK_CLOSE(w1.x, vals[(1 * NY + 2) * NZ + 2].x, 8 * ROUND, "node");
}
#endif

TEST(gust_on_off) {
    ps_field_def f = ps_field_def_default();
    f.kind = PS_FIELD_GUST;
    f.velocity = v3(3, 0, -1);
    f.lo = v3(0, 0, 0);
    f.hi = v3(2, 1, 1);
    f.edge = (ps_real)0.1;
    f.period = 2;
    f.duty = (ps_real)0.25; /* on in [0, 0.5) of every 2 s */
    CHECK_OK(ps_field_check(&f, NULL, 0));
    ps_vec3 pts[5] = {v3(1, 0.5, 0.5), v3(-0.01, 0.5, 0.5), v3(1, 1.2, 0.5), v3(1, 0.5, -3), v3(0.05, 0.5, 0.5)};
    ps_vec3 w5[5];
    CHECK_OK(ps_field_sample(&f, 1, (ps_real)4.2, 5, pts, w5)); /* on */
    CHECK(w5[0].x == 3 && w5[0].y == 0 && w5[0].z == -1, "deep inside, on: the full velocity");
    for (int i = 1; i < 4; i++) CHECK(vnorm2(w5[i]) == 0, "outside the box: exactly zero (%d)", i);
    CHECK(w5[4].x > 0 && w5[4].x < 3, "in the edge: between (%g)", (double)w5[4].x);
    CHECK_CLOSE(w5[4].x, 3 * 0.5, ROUND, "half way through the edge: smoothstep 1/2");
    CHECK_OK(ps_field_sample(&f, 1, (ps_real)5.0, 5, pts, w5)); /* off: 5 mod 2 = 1 >= 0.5 */
    for (int i = 0; i < 5; i++) CHECK(vnorm2(w5[i]) == 0, "off part of the period: zero (%d)", i);
    CHECK_OK(ps_field_sample(&f, 1, (ps_real)-1.9, 1, pts, w5)); /* -1.9 mod 2 = 0.1: on */
    CHECK(w5[0].x == 3, "negative time, on part");

    /* the force of a wind_field with the gust: k (0 - v) = 0 on a particle at rest outside */
    ps_world *w = field_world("symplectic_euler", 0);
    CHECK(w != NULL, "world");
    if (!w) return;
    add_field(w, 2, &f, 1);
    ps_vec3 p = v3(3, 0.5, 0.5), v = v3(0, 0, 0);
    CHECK_OK(ps_spawn(w, &p, &v, 1, NULL));
    p = v3(1, 0.5, 0.5);
    CHECK_OK(ps_spawn(w, &p, &v, 1, NULL));
    CHECK_OK(ps_world_compute_forces(w));
    const ps_vec3 *F = ps_world_forces(w);
    CHECK(vnorm2(F[0]) == 0, "outside the box: no force");
    CHECK_CLOSE(F[1].x, 6, ROUND, "inside, on at t = 0: k w");
    test_world_free(w);
}

/* a user field: the Rankine vortex written independently (cylindrical form) */
static ps_status user_vortex(void *ctx, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *w) {
    const double *g = (const double *)ctx; /* gamma, R, cx, cy */
    (void)t;
    for (size_t i = 0; i < n; i++) {
        const double dx = x[i].x - g[2], dy = x[i].y - g[3], r = sqrt(dx * dx + dy * dy);
        const double vt = r <= g[1] ? g[0] * r / (2 * PI * g[1] * g[1]) : g[0] / (2 * PI * r);
        if (r > 0) {
            w[i].x += (ps_real)(-vt * dy / r);
            w[i].y += (ps_real)(vt * dx / r);
        }
    }
    return PS_OK;
}

static ps_status user_fails(void *ctx, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *w) {
    (void)ctx, (void)t, (void)n, (void)x, (void)w;
    return PS_ERR_CALLBACK;
}

TEST(user_field_matches_builtin) {
    double ctx[4] = {3.0, 0.8, 0.5, -0.25};
    ps_field_def builtin = vortex_def(ctx[0], ctx[1]), user = ps_field_def_default();
    user.kind = PS_FIELD_USER;
    user.fn = user_vortex;
    user.ctx = ctx;
    ps_world *a = field_world("rk4", 0), *b = field_world("rk4", 0);
    CHECK(a && b, "worlds");
    if (!a || !b) return;
    add_field(a, 20, &builtin, 1);
    add_field(b, 20, &user, 1);
    for (int i = 0; i < 8; i++) {
        ps_vec3 p = v3(0.5 + 0.3 * (i + 1) * (i % 2 ? 1 : -1), -0.25 + 0.1 * i, 0), v = v3(0, 0.1 * i, 0);
        CHECK_OK(ps_spawn(a, &p, &v, 1 + 0.5 * i, NULL));
        CHECK_OK(ps_spawn(b, &p, &v, 1 + 0.5 * i, NULL));
    }
    for (int s = 0; s < 500; s++) {
        CHECK_OK(ps_world_step(a, 0.004, 1));
        CHECK_OK(ps_world_step(b, 0.004, 1));
    }
    const ps_vec3 *xa = ps_world_positions(a), *xb = ps_world_positions(b);
    for (int i = 0; i < 8; i++) {
        CHECK_CLOSE(xa[i].x, xb[i].x, 100 * ROUND, "same trajectory x (%d)", i);
        CHECK_CLOSE(xa[i].y, xb[i].y, 100 * ROUND, "same trajectory y (%d)", i);
    }
    /* a failing callback fails the step with its status; the world stays as it was */
    const uint64_t before = ps_world_state_hash(b);
    CHECK_OK(ps_wind_field_clear(ps_world_system_at(b, 0)));
    user.fn = user_fails;
    CHECK_OK(ps_wind_field_add(ps_world_system_at(b, 0), &user));
    CHECK_STATUS(ps_world_step(b, 0.004, 1), PS_ERR_CALLBACK);
    CHECK(ps_world_state_hash(b) == before, "refused step changes nothing");
#ifndef PS_NO_SNAPSHOT
    CHECK(ps_world_save_size(b) == 0, "a user field cannot be saved");
    CHECK(ERROR_SAYS(b, "user field"), "says why: %s", ps_world_last_error(b));
#endif
    test_world_free(a);
    test_world_free(b);
}

TEST(sum_of_fields) {
    ps_field_def t[2] = {vortex_def(2, 0.5), ps_field_def_default()};
    t[1].velocity = v3(0.25, -1, 2);
    ps_vec3 pts[3] = {v3(0, 0, 0), v3(2, 1, -1), v3(0.6, -0.2, 5)}, sum[3], one[3], two[3];
    CHECK_OK(ps_field_sample(t, 2, 0, 3, pts, sum));
    CHECK_OK(ps_field_sample(t, 1, 0, 3, pts, one));
    CHECK_OK(ps_field_sample(t + 1, 1, 0, 3, pts, two));
    for (int i = 0; i < 3; i++) {
        CHECK_CLOSE(sum[i].x, one[i].x + two[i].x, ROUND, "sum x");
        CHECK_CLOSE(sum[i].y, one[i].y + two[i].y, ROUND, "sum y");
        CHECK_CLOSE(sum[i].z, one[i].z + two[i].z, ROUND, "sum z");
    }
    /* the wind_field force of a uniform term equals the (folded) uniform wind */
    ps_world *a = field_world("verlet", 0), *b = field_world("verlet", 0);
    if (!a || !b) return;
    add_field(a, 0.7, t + 1, 1);
    ps_wind_def wd = ps_wind_def_default();
    wd.velocity = t[1].velocity;
    wd.k = (ps_real)0.7;
    CHECK_OK(ps_add_wind(b, &wd, NULL));
    for (int i = 0; i < 3; i++) {
        ps_vec3 v = v3(i, -i, 0.5);
        CHECK_OK(ps_spawn(a, &pts[i], &v, 2, NULL));
        CHECK_OK(ps_spawn(b, &pts[i], &v, 2, NULL));
    }
    for (int s = 0; s < 100; s++) {
        CHECK_OK(ps_world_step(a, 0.01, 1));
        CHECK_OK(ps_world_step(b, 0.01, 1));
    }
    for (int i = 0; i < 3; i++)
        CHECK_CLOSE(ps_world_positions(a)[i].y, ps_world_positions(b)[i].y, 100 * ROUND, "same as wind");
    test_world_free(a);
    test_world_free(b);
}

TEST(bad_input) {
    char msg[128];
    ps_field_def f = vortex_def(1, 0);
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    CHECK(MSG_SAYS(msg, "core_radius"), "%s", msg);
    f = vortex_def(1, 1);
    f.axis = v3(0, 0, 0);
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f = vortex_def(NAN, 1);
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f = ps_field_def_default();
    f.kind = PS_FIELD_GUST;
    f.hi = v3(1, 1, 1);
    f.duty = (ps_real)1.5;
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f.duty = (ps_real)0.5;
    f.lo = v3(0, 2, 0);
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f.kind = 99;
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f = ps_field_def_default();
    f.kind = PS_FIELD_USER;
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f = ps_field_def_default();
    f.kind = PS_FIELD_TURBULENCE;
#ifdef PS_NO_WIND_TURBULENCE
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_UNSUPPORTED);
#else
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG); /* length_scale 0 */
#endif
    f = ps_field_def_default();
    f.kind = PS_FIELD_GRID;
    f.nx = f.ny = f.nz = 2;
    f.hi = v3(1, 1, 1);
#ifdef PS_NO_WIND_GRID
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_UNSUPPORTED);
#else
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG); /* values NULL */
    ps_vec3 vals[8];
    for (int i = 0; i < 8; i++) vals[i] = v3(i, 0, 0);
    vals[5].y = INFINITY;
    f.values = vals;
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
    f.nx = 70000;
    f.ny = 70000;
    CHECK_STATUS(ps_field_check(&f, msg, sizeof msg), PS_ERR_INVALID_ARG);
#endif

    ps_world *w = field_world("euler", 0);
    if (!w) return;
    ps_wind_field_def d = ps_wind_field_def_default();
    d.k = -1;
    CHECK_STATUS(ps_add_wind_field(w, &d, NULL), PS_ERR_INVALID_ARG);
    d = ps_wind_field_def_default();
    d.max_terms = 0;
    CHECK_STATUS(ps_add_wind_field(w, &d, NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_world_system_count(w) == 0, "nothing added");
    d = ps_wind_field_def_default();
    d.max_terms = 2;
    ps_system *s = NULL;
    CHECK_OK(ps_add_wind_field(w, &d, &s));
    f = vortex_def(1, 0);
    CHECK_STATUS(ps_wind_field_add(s, &f), PS_ERR_INVALID_ARG);
    CHECK(ps_wind_field_count(s) == 0, "a bad term is not added");
    CHECK_STATUS(ps_wind_field_add(s, NULL), PS_ERR_INVALID_ARG);
    f = vortex_def(1, 1);
    CHECK_OK(ps_wind_field_add(s, &f));
    CHECK_OK(ps_wind_field_add(s, &f));
    CHECK_STATUS(ps_wind_field_add(s, &f), PS_ERR_CAPACITY);
    CHECK(ps_wind_field_count(s) == 2, "full table: nothing added");
    CHECK(ps_wind_field_term(s, 1) != NULL && ps_wind_field_term(s, 2) == NULL, "term getter");
    d.max_terms = 3;
    CHECK_STATUS(ps_system_set_params(s, &d), PS_ERR_INVALID_ARG);
    d.max_terms = 2;
    d.k = 5;
    CHECK_OK(ps_system_set_params(s, &d));
    ps_gravity_def g = ps_gravity_def_default();
    ps_system *gs = NULL;
    CHECK_OK(ps_add_gravity(w, &g, &gs));
    CHECK_STATUS(ps_wind_field_add(gs, &f), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_wind_field_add(NULL, &f), PS_ERR_INVALID_ARG);
    CHECK(ps_wind_field_count(gs) == 0 && ps_wind_field_term(gs, 0) == NULL, "not a wind_field");
    test_world_free(w);
}

#ifndef PS_NO_SNAPSHOT
TEST(snapshot_roundtrip) {
    enum { NG = 2 * 3 * 2 };
    ps_vec3 vals[NG];
    for (int i = 0; i < NG; i++) vals[i] = v3(0.1 * i, -0.2 * i, 1);
    (void)vals; /* unused when PS_NO_WIND_GRID leaves the grid term out */
    ps_field_def t[3] = {vortex_def(1.5, 0.3), ps_field_def_default(), ps_field_def_default()};
    t[1].kind = PS_FIELD_GUST;
    t[1].hi = v3(1, 1, 1);
    t[1].period = 1;
    t[1].duty = (ps_real)0.5;
#ifndef PS_NO_WIND_GRID
    t[2].kind = PS_FIELD_GRID;
    t[2].lo = v3(-1, -1, -1);
    t[2].hi = v3(1, 1, 1);
    t[2].nx = 2;
    t[2].ny = 3;
    t[2].nz = 2;
    t[2].values = vals;
#endif
    ps_world *a = field_world("rk4", NG), *b = field_world("rk4", NG);
    if (!a || !b) return;
    add_field(a, 3, t, 3);
    for (int i = 0; i < 5; i++) {
        ps_vec3 p = v3(0.2 * i, 0.5, 0.1 * i), v = v3(0, 0, 0);
        CHECK_OK(ps_spawn(a, &p, &v, 1, NULL));
    }
    for (int s = 0; s < 10; s++) CHECK_OK(ps_world_step(a, 0.01, 1));
    static unsigned char buf[1 << 14];
    const size_t n = ps_world_save_size(a);
    CHECK(n > 0 && n <= sizeof buf, "size %zu", n);
    if (!(n > 0 && n <= sizeof buf)) return;
    CHECK_OK(ps_world_save(a, buf, n, NULL));
    CHECK_OK(ps_world_load(b, buf, n));
    ps_system *sb = ps_world_system_at(b, 0);
    CHECK(ps_wind_field_count(sb) == 3, "three terms back");
#ifndef PS_NO_WIND_GRID
    CHECK(ps_wind_field_term(sb, 2)->values[7].y == vals[7].y, "grid values back");
#endif
    for (int s = 0; s < 10; s++) {
        CHECK_OK(ps_world_step(a, 0.01, 1));
        CHECK_OK(ps_world_step(b, 0.01, 1));
    }
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "same future bit for bit");
    test_world_free(a);
    test_world_free(b);
}
#endif

#endif /* PS_NO_WIND_FIELD */

int main(void) {
#ifdef PS_NO_WIND_FIELD
    SKIP(wind_fields, "PS_NO_WIND_FIELD");
#else
    RUN(vortex_tracers);
#ifndef PS_NO_WIND_TURBULENCE
    RUN(turbulence_divergence_free);
    RUN(turbulence_rms_is_amplitude);
    RUN(turbulence_seeded);
#else
    SKIP(turbulence, "PS_NO_WIND_TURBULENCE");
#endif
#ifndef PS_NO_WIND_GRID
    RUN(grid_linear_exact_and_clamped);
#else
    SKIP(grid_linear_exact_and_clamped, "PS_NO_WIND_GRID");
#endif
    RUN(gust_on_off);
    RUN(user_field_matches_builtin);
    RUN(sum_of_fields);
    RUN(bad_input);
#ifndef PS_NO_SNAPSHOT
    RUN(snapshot_roundtrip);
#else
    SKIP(snapshot_roundtrip, "PS_NO_SNAPSHOT");
#endif
#endif
    END();
}
