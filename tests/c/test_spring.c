/* Damped Hooke springs (src/systems/spring.c) and the chain / cloth builders.
 *
 * References (../shared/VALIDATION.md, "Springs and user interaction"; issue 6):
 * - one damped spring along its axis is exactly m u'' = -ks u - kd u' (u = |l| - r):
 *   underdamped closed form, and the energy balance dE/dt = -kd u'^2;
 * - a fixed-end chain of N equal masses: omega_n = 2 sqrt(k/m) sin(n pi / (2 (N + 1)));
 * - a hanging chain's static length N r + m g N (N + 1) / (2 ks);
 * - exact invariants: total momentum under internal forces, angular momentum about a
 *   pinned anchor under central forces (damping included), energy bounded under velocity
 *   Verlet and non-increasing with damping;
 * - the API contract of spring.h: bad input rejected with nothing changed, |l| = 0 gives
 *   no force and no NaN, a despawn removes exactly the springs of that particle.
 * Each test says its tolerance and why. Double and float builds: TOL(double, float). */
#include <float.h>
#include <stdint.h>
#include <string.h>
#include "check.h"

#ifdef PS_NO_SPRING
int main(void) {
    printf("test_spring: springs are not in this build (PS_NO_SPRING)\n");
    (void)check_current;
    (void)check_test_failed;
    END();
}
#else

#ifdef PS_FLOAT
#define TOL(d, f) (f)
#else
#define TOL(d, f) (d)
#endif

#define PI 3.14159265358979323846

static ps_world *mk(const char *integrator, size_t capacity) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = capacity;
    d.arena_extra = ps_springs_arena_bytes(512);
    return test_world(&d);
}

static ps_system *springs(ps_world *w, uint32_t max) {
    ps_spring_def sd = ps_spring_def_default();
    sd.max_springs = max;
    ps_system *s = NULL;
    ps_status st = ps_add_springs(w, &sd, &s);
    CHECK(st == PS_OK, "ps_add_springs: %s %s", ps_status_str(st), ps_world_last_error(w));
    return s;
}

static size_t row_of(ps_world *w, ps_id id) {
    size_t r = (size_t)-1;
    ps_row(w, id, &r);
    return r;
}

static uint64_t fnv(uint64_t h, const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    for (size_t i = 0; i < n; i++) {
        h ^= b[i];
        h *= 0x100000001B3ull;
    }
    return h;
}

/* Every spring (ids, ks, kd, rest, in table order) and every particle column. */
static uint64_t table_print(ps_world *w, ps_system *s) {
    uint64_t h = 0xCBF29CE484222325ull;
    size_t n = ps_springs_count(s);
    h = fnv(h, &n, sizeof n);
    for (size_t i = 0; i < n; i++) {
        ps_spring sp;
        ps_springs_get(s, i, &sp);
        h = fnv(h, &sp.a, sizeof sp.a);
        h = fnv(h, &sp.b, sizeof sp.b);
        h = fnv(h, &sp.ks, sizeof sp.ks);
        h = fnv(h, &sp.kd, sizeof sp.kd);
        h = fnv(h, &sp.rest, sizeof sp.rest);
    }
    size_t c = ps_world_count(w);
    h = fnv(h, &c, sizeof c);
    h = fnv(h, ps_world_positions(w), c * sizeof(ps_vec3));
    h = fnv(h, ps_world_velocities(w), c * sizeof(ps_vec3));
    h = fnv(h, ps_world_ids(w), c * sizeof(ps_id));
    h = fnv(h, ps_world_inv_masses(w), c * sizeof(ps_real));
    return h;
}

/* Independent reference of the force law (in double, from the spring list and the
 * world's columns): the expected total force on every row. */
static void reference_forces(ps_world *w, ps_system *s, double (*out)[3]) {
    size_t c = ps_world_count(w);
    const ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    for (size_t i = 0; i < c; i++) out[i][0] = out[i][1] = out[i][2] = 0;
    for (size_t k = 0; k < ps_springs_count(s); k++) {
        ps_spring sp;
        ps_springs_get(s, k, &sp);
        size_t a = row_of(w, sp.a), b = row_of(w, sp.b);
        double l[3] = {(double)x[a].x - x[b].x, (double)x[a].y - x[b].y, (double)x[a].z - x[b].z};
        double dv[3] = {(double)v[a].x - v[b].x, (double)v[a].y - v[b].y, (double)v[a].z - v[b].z};
        double len = sqrt(l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
        if (len == 0) continue;
        double dvl = (dv[0] * l[0] + dv[1] * l[1] + dv[2] * l[2]) / len;
        double fm = -((double)sp.ks * (len - sp.rest) + (double)sp.kd * dvl) / len;
        for (int q = 0; q < 3; q++) {
            out[a][q] += fm * l[q];
            out[b][q] -= fm * l[q];
        }
    }
}

/* Every spring's cached rows checked without the force pass (which re-resolves rows
 * that look out of range): its length and the total energy against the positions of its
 * ids' rows. Same formulas: relative 1e-12 (float 1e-5). */
static void check_rows(ps_world *w, ps_system *s) {
    const ps_vec3 *x = ps_world_positions(w);
    double e = 0;
    for (size_t k = 0; k < ps_springs_count(s); k++) {
        ps_spring sp;
        ps_real len = -1;
        ps_springs_get(s, k, &sp);
        CHECK_OK(ps_springs_length(s, k, &len));
        size_t a = row_of(w, sp.a), b = row_of(w, sp.b);
        double dx = (double)x[a].x - x[b].x, dy = (double)x[a].y - x[b].y, dz = (double)x[a].z - x[b].z;
        double want = sqrt(dx * dx + dy * dy + dz * dz);
        CHECK_CLOSE(len, want, TOL(1e-12, 1e-5) * (1 + want), "length of spring %zu", k);
        e += 0.5 * sp.ks * (want - sp.rest) * (want - sp.rest);
    }
    CHECK_CLOSE(ps_world_potential_energy(w), e, TOL(1e-12, 1e-5) * (1 + e), "energy");
}

static double total_energy(ps_world *w) {
    return (double)ps_world_kinetic_energy(w) + (double)ps_world_potential_energy(w);
}

/* deterministic pseudo-random numbers in [-1, 1) */
static uint32_t lcg_state = 12345u;
static double rnd(void) {
    lcg_state = lcg_state * 1664525u + 1013904223u;
    return (double)(lcg_state >> 8) / 8388608.0 - 1.0;
}

/* ps_chain; in a build without the builders (-DPS_NO_SPRING_BUILDERS, spring.h) the same
 * particles and springs from ps_spawn and ps_springs_add_uniform, in the same order and
 * at the same positions: the tests that use it are about the springs, not the builder. */
static ps_status chain(ps_world *w, ps_system *s, size_t n, const ps_vec3 *start,
                       const ps_vec3 *end, ps_real ks, ps_real kd, ps_real mass, ps_id *ids,
                       size_t *first) {
#ifndef PS_NO_SPRING_BUILDERS
    return ps_chain(w, s, n, start, end, ks, kd, mass, ids, first);
#else
    const size_t f = ps_springs_count(s);
    const ps_real last = (ps_real)(n - 1);
    ps_status st = PS_OK;
    for (size_t k = 0; k < n && st == PS_OK; k++) {
        ps_real t = (ps_real)k / last, u = 1 - t;
        ps_vec3 p;
        p.x = u * start->x + t * end->x;
        p.y = u * start->y + t * end->y;
        p.z = u * start->z + t * end->z;
        st = ps_spawn(w, &p, NULL, mass, &ids[k]);
    }
    for (size_t k = 0; k + 1 < n && st == PS_OK; k++)
        st = ps_springs_add_uniform(s, 1, &ids[k], ks, kd, NULL);
    if (st == PS_OK && first) *first = f;
    return st;
#endif
}

/* ---- the force law against closed forms ------------------------------------------ */

/* One damped spring from a pinned anchor at the origin to a mass on the x axis:
 * u = x - r obeys m u'' = -ks u - kd u' exactly, with the underdamped solution
 * u(t) = A e^(-g t) (cos(wd t) + (g / wd) sin(wd t)), g = kd / (2m), wd = sqrt(ks/m - g^2),
 * for u(0) = A, u'(0) = 0. RK4 with h = 1e-3 (wd h = 6.3e-3): the global error is about
 * t wd (wd h)^4 / 120 * A ~ 5e-11, so 1e-9 (the "~1e-9"). The energy balance
 * E(T) - E(0) = -int kd u'^2 dt is checked with Simpson's rule over the simulated
 * velocities (quadrature error ~ T h^4 max|f''''| / 180 ~ 1e-12): relative 1e-8.
 * Float: float has 24 bits; 2000 steps of rounding at |x| ~ 1.3 give ~1e-5, so 1e-4. */
TEST(damped_spring_closed_form) {
    ps_world *w = mk("rk4", 16);
    ps_system *s = springs(w, 8);
    const double m = 0.5, ks = 20, kd = 0.4, r = 1, A = 0.3, h = 1e-3;
    ps_vec3 p0 = v3(0, 0, 0), p1 = v3(r + A, 0, 0);
    ps_id ids[2];
    CHECK_OK(ps_spawn(w, &p0, NULL, 1, &ids[0]));
    CHECK_OK(ps_spawn(w, &p1, NULL, (ps_real)m, &ids[1]));
    CHECK_OK(ps_set_pinned(w, ids[0], 1));
    ps_real K = (ps_real)ks, D = (ps_real)kd, R = (ps_real)r;
    CHECK_OK(ps_springs_add(s, 1, ids, &K, &D, &R, NULL));
    const double g = kd / (2 * m), wd = sqrt(ks / m - g * g);
    const double E0 = total_energy(w);
    CHECK_CLOSE(E0, 0.5 * ks * A * A, TOL(1e-12, 1e-6), "initial energy is the spring's");
    const int steps = 2000;
    double simpson = 0, maxerr = 0, maxverr = 0;
    for (int k = 0; k <= steps; k++) {
        double t = k * h;
        size_t row = row_of(w, ids[1]);
        double x = ps_world_positions(w)[row].x, v = ps_world_velocities(w)[row].x;
        double u = A * exp(-g * t) * (cos(wd * t) + g / wd * sin(wd * t));
        double du = -A * exp(-g * t) * (wd + g * g / wd) * sin(wd * t);
        if (fabs(x - r - u) > maxerr) maxerr = fabs(x - r - u);
        if (fabs(v - du) > maxverr) maxverr = fabs(v - du);
        double wgt = (k == 0 || k == steps) ? 1 : (k % 2 ? 4 : 2);
        simpson += wgt * kd * v * v;
        if (k < steps) CHECK_OK(ps_world_step(w, (ps_real)h, 1));
    }
    simpson *= h / 3;
    CHECK(maxerr <= TOL(1e-9, 1e-4), "max |x - closed form| = %.3e", maxerr);
    CHECK(maxverr <= TOL(1e-9, 1e-4), "max |v - closed form| = %.3e", maxverr);
    const ps_vec3 *x = ps_world_positions(w);
    size_t row = row_of(w, ids[1]);
    CHECK(x[row].y == 0 && x[row].z == 0, "motion stays on the axis");
    CHECK(x[row_of(w, ids[0])].x == 0, "the pinned anchor does not move");
    double dE = total_energy(w) - E0;
    CHECK_REL(dE, -simpson, TOL(1e-8, 1e-3), "energy balance dE/dt = -kd u'^2");
    test_world_free(w);
}

/* Fixed-end chain of N = 6 equal masses (ps_chain of N + 2 particles, both ends pinned):
 * longitudinal mode n, u_j = A sin(j n pi / (N + 1)), oscillates as cos(omega_n t) with
 * omega_n = 2 sqrt(k/m) sin(n pi / (2 (N + 1))) (the system is exactly linear along the
 * axis). The frequency is measured from 6 zero crossings of u_1, found by linear
 * interpolation (u'' = 0 at a crossing, so its error is O((omega h)^3)). RK4 at h = 1e-3
 * (omega h <= 0.031) has a phase error ~ (omega h)^4 / 120 < 1e-8: relative 1e-4 as the
 * issue asks leaves a wide margin. Float: crossing times are good to ~1e-6 of the span. */
TEST(chain_normal_modes) {
    enum { N = 6 };
    const double k = 50, m = 0.2, a = 0.5, A = 0.05, h = 1e-3;
    for (int n = 1; n <= N; n++) {
        ps_world *w = mk("rk4", 16);
        ps_system *s = springs(w, 16);
        ps_id ids[N + 2];
        ps_vec3 start = v3(0, 0, 0), end = v3((N + 1) * a, 0, 0);
        size_t first = 99;
        CHECK_OK(chain(w, s, N + 2, &start, &end, (ps_real)k, 0, (ps_real)m, ids, &first));
        CHECK(first == 0 && ps_springs_count(s) == N + 1, "chain springs %zu", ps_springs_count(s));
        CHECK_OK(ps_set_pinned(w, ids[0], 1));
        CHECK_OK(ps_set_pinned(w, ids[N + 1], 1));
        ps_vec3 *x = ps_world_positions(w);
        double eq1 = x[row_of(w, ids[1])].x;
        for (int j = 1; j <= N; j++) {
            double rest = 0;
            ps_spring sp;
            ps_springs_get(s, (size_t)j - 1, &sp);
            rest = sp.rest;
            if (n == 1) CHECK_CLOSE(rest, a, TOL(1e-15, 1e-6), "chain rest = spacing");
            x[row_of(w, ids[j])].x += (ps_real)(A * sin(j * n * PI / (N + 1)));
        }
        double omega = 2 * sqrt(k / m) * sin(n * PI / (2 * (N + 1)));
        double tc[6];
        int nc = 0;
        double prev = x[row_of(w, ids[1])].x - eq1, t = 0;
        while (nc < 6 && t < 10) {
            CHECK_OK(ps_world_step(w, (ps_real)h, 1));
            t += h;
            double u = ps_world_positions(w)[row_of(w, ids[1])].x - eq1;
            if ((prev > 0) != (u > 0)) tc[nc++] = t - h + h * prev / (prev - u);
            prev = u;
        }
        CHECK(nc == 6, "mode %d: %d zero crossings", n, nc);
        if (nc == 6) {
            double measured = 5 * PI / (tc[5] - tc[0]);
            CHECK_REL(measured, omega, TOL(1e-4, 1e-3), "mode %d frequency", n);
        }
        test_world_free(w);
    }
}

/* Hanging chain: N = 8 masses below a pinned top, springs of rest r. At rest spring j
 * (from the top) carries the weight of the N - j + 1 masses below it, so the length is
 * N r + m g N (N + 1) / (2 ks). Drag kd = 0.1 damps every mode at the same rate
 * kd / (2m) = 1/s; 25 s of velocity Verlet leave e^-25 ~ 1e-11 of the initial 0.44 m
 * offset, and the static state is an exact fixed point of the integrator: relative 1e-9.
 * Float: the sum of 8 spring lengths in float, relative 1e-5. */
TEST(hanging_chain_static_length) {
    enum { N = 8 };
    const double m = 0.05, ks = 40, r = 0.25, g = 9.81;
    ps_world *w = mk("verlet", 16);
    ps_system *s = springs(w, 16);
    ps_gravity_def gd = ps_gravity_def_default();
    gd.g = v3(0, -g, 0);
    CHECK_OK(ps_add_gravity(w, &gd, NULL));
    ps_drag_def dd = ps_drag_def_default();
    dd.kd = (ps_real)0.1;
    CHECK_OK(ps_add_drag(w, &dd, NULL));
    ps_id ids[N + 1];
    ps_vec3 top = v3(0, 0, 0), bottom = v3(0, -N * r, 0);
    CHECK_OK(chain(w, s, N + 1, &top, &bottom, (ps_real)ks, 0, (ps_real)m, ids, NULL));
    CHECK_OK(ps_set_pinned(w, ids[0], 1));
    for (int k = 0; k < 12500; k++) CHECK_OK(ps_world_step(w, (ps_real)2e-3, 1));
    const ps_vec3 *x = ps_world_positions(w);
    double len = (double)x[row_of(w, ids[0])].y - x[row_of(w, ids[N])].y;
    double want = N * r + m * g * N * (N + 1) / (2 * ks);
    CHECK_REL(len, want, TOL(1e-9, 1e-5), "static length");
    /* and spring by spring: the j-th from the top is stretched by (N - j) m g / ks */
    for (int j = 0; j < N; j++) {
        ps_real l;
        CHECK_OK(ps_springs_length(s, (size_t)j, &l));
        CHECK_REL(l, r + (N - j) * m * g / ks, TOL(1e-9, 1e-5), "spring %d", j);
    }
    test_world_free(w);
}

/* ---- invariants ------------------------------------------------------------------ */

/* A free 3 x 3 cloth (26 springs, no pins, no gravity), shaken with random velocities. */
#ifndef PS_NO_SPRING_BUILDERS
static ps_world *shaken_cloth(const char *integrator, ps_real kd, ps_system **out_s) {
    ps_world *w = mk(integrator, 16);
    ps_system *s = springs(w, 64);
    ps_cloth_def cd = ps_cloth_def_default();
    cd.nx = cd.ny = 3;
    cd.spacing = (ps_real)0.5;
    cd.mass = (ps_real)0.1;
    cd.pin = 0;
    for (int q = 0; q < 3; q++) {
        cd.ks[q] = 10;
        cd.kd[q] = kd;
    }
    ps_id ids[9];
    size_t ns = 0;
    CHECK_OK(ps_cloth(w, s, &cd, ids, NULL, &ns));
    CHECK(ns == 26, "3x3 cloth springs %zu", ns);
    lcg_state = 777u;
    ps_vec3 *v = ps_world_velocities(w);
    for (size_t i = 0; i < 9; i++) v[i] = v3(0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd());
    *out_s = s;
    return w;
}
#endif

/* Undamped network, velocity Verlet, 10^5 steps of h = 1e-3 (omega_max h ~ 0.05):
 * Verlet's energy error is an O((omega h)^2) oscillation with no trend (measured 4e-5 E0).
 * Bounded: every |E - E0| <= 1e-3 E0 (the oscillation with margin); no drift: the mean
 * energy of the last 10^4 steps is within 1e-5 E0 of that of the first 10^4 (measured
 * 7e-7; a drifting method fails: explicit Euler on the same network gains more than
 * 1e-2 E0 within 2000 steps, checked below so that this test can fail).
 * Float: positions carry ~1e-7 m of rounding on 0.5 m springs, which is noise of ~1e-3
 * of these small energies (measured 7e-4), so 3e-3; the drift walks ~sqrt(1e5) 1e-7
 * (measured 4e-6), so 1e-3. */
#ifndef PS_NO_SPRING_BUILDERS
TEST(energy_bounded_verlet) {
    ps_system *s;
    ps_world *w = shaken_cloth("verlet", 0, &s);
    const double E0 = total_energy(w);
    double maxdev = 0, first = 0, last = 0;
    const int steps = 100000, win = 10000;
    for (int k = 1; k <= steps; k++) {
        CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
        double E = total_energy(w);
        if (fabs(E - E0) > maxdev) maxdev = fabs(E - E0);
        if (k <= win) first += E / win;
        if (k > steps - win) last += E / win;
    }
    CHECK(maxdev <= TOL(1e-3, 3e-3) * E0, "max |E - E0| / E0 = %.3e", maxdev / E0);
    CHECK(fabs(last - first) <= TOL(1e-5, 1e-3) * E0, "drift %.3e", fabs(last - first) / E0);
    test_world_free(w);

    w = shaken_cloth("euler", 0, &s);
    for (int k = 0; k < 2000; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    CHECK(total_energy(w) > E0 * 1.01, "explicit Euler must drift upwards: %.6g vs %.6g",
          total_energy(w), E0);
    test_world_free(w);
}
#endif

/* With damping dE/dt = -sum kd (dv.l/|l|)^2 <= 0. RK4 at h = 1e-3: its own energy error
 * per step is ~ (omega h)^6 E ~ 1e-12 E, so no step may raise E by more than 1e-10 E0,
 * while 3000 steps must remove a real part of it (damping time m / kd ~ 1 s).
 * Float: one step changes E by rounding ~1e-7 E0, so 1e-5. */
#ifndef PS_NO_SPRING_BUILDERS
TEST(energy_never_rises_damped) {
    ps_system *s;
    ps_world *w = shaken_cloth("rk4", (ps_real)0.05, &s);
    const double E0 = total_energy(w);
    double prev = E0, worst = 0;
    for (int k = 0; k < 3000; k++) {
        CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
        double E = total_energy(w);
        if (E - prev > worst) worst = E - prev;
        prev = E;
    }
    CHECK(worst <= TOL(1e-10, 1e-5) * E0, "largest rise %.3e E0", worst / E0);
    CHECK(prev < 0.9 * E0, "damping removed energy: %.6g of %.6g", prev, E0);
    test_world_free(w);
}
#endif

/* Internal springs alone: F_b = -F_a, so the total momentum sum m v is unchanged up to
 * round-off, for every integrator and with damping. 1000 steps; the bound is 1e-12 of
 * sum m |v| (double) and 1e-5 (float): many ulps of headroom, far below any real leak
 * (a one-sided force of the size of these springs changes P by ~1e-1 in this time). */
#ifndef PS_NO_SPRING_BUILDERS
TEST(momentum_conserved) {
    const char *integ[3] = {"symplectic_euler", "verlet", "rk4"};
    for (int q = 0; q < 3; q++) {
        ps_system *s;
        ps_world *w = shaken_cloth(integ[q], (ps_real)0.05, &s);
        double P0[3] = {0, 0, 0}, scale = 0;
        const ps_real *m = ps_world_masses(w);
        const ps_vec3 *v = ps_world_velocities(w);
        for (size_t i = 0; i < 9; i++) {
            P0[0] += m[i] * v[i].x;
            P0[1] += m[i] * v[i].y;
            P0[2] += m[i] * v[i].z;
            scale += m[i] * sqrt((double)v[i].x * v[i].x + (double)v[i].y * v[i].y + (double)v[i].z * v[i].z);
        }
        for (int k = 0; k < 1000; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
        v = ps_world_velocities(w);
        double P[3] = {0, 0, 0};
        for (size_t i = 0; i < 9; i++) {
            P[0] += m[i] * v[i].x;
            P[1] += m[i] * v[i].y;
            P[2] += m[i] * v[i].z;
        }
        for (int c = 0; c < 3; c++)
            CHECK_CLOSE(P[c], P0[c], TOL(1e-12, 1e-5) * scale, "%s: momentum component %d",
                        integ[q], c);
        test_world_free(w);
    }
}
#endif

/* A damped 3-particle chain hanging off a pinned anchor at the origin, spinning in 3D,
 * no gravity. Every force is central (anchor spring along x, internal springs along
 * x_i - x_j, damping along the spring too), so L = sum m x × v about the anchor is
 * conserved. Symplectic Euler and velocity Verlet conserve it exactly for central forces
 * (each kick is parallel to x, each drift parallel to v), so only round-off remains:
 * 1e-11 |L0| over 5000 steps (1e-4 in float); meanwhile the energy must fall (> 5%),
 * showing the damping acts. */
TEST(angular_momentum_pinned_anchor) {
    const char *integ[2] = {"symplectic_euler", "verlet"};
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integ[q], 16);
        ps_system *s = springs(w, 8);
        ps_id ids[4];
        ps_vec3 a = v3(0, 0, 0), b = v3(0.9, 0.3, -0.3);
        CHECK_OK(chain(w, s, 4, &a, &b, 30, (ps_real)0.2, (ps_real)0.1, ids, NULL));
        CHECK_OK(ps_set_pinned(w, ids[0], 1));
        ps_vec3 *v = ps_world_velocities(w);
        v[row_of(w, ids[1])] = v3(0.0, 0.2, 0.5);
        v[row_of(w, ids[2])] = v3(0.1, -0.4, 1.0);
        v[row_of(w, ids[3])] = v3(-0.2, 0.5, 1.6);
        double L0[3] = {0, 0, 0}, L[3] = {0, 0, 0};
        for (int pass = 0; pass < 2; pass++) {
            double *Lp = pass ? L : L0;
            const ps_vec3 *x = ps_world_positions(w);
            const ps_vec3 *vv = ps_world_velocities(w);
            const ps_real *m = ps_world_masses(w);
            for (size_t i = 0; i < ps_world_count(w); i++) {
                if (ps_world_inv_masses(w)[i] == 0) continue;
                Lp[0] += m[i] * ((double)x[i].y * vv[i].z - (double)x[i].z * vv[i].y);
                Lp[1] += m[i] * ((double)x[i].z * vv[i].x - (double)x[i].x * vv[i].z);
                Lp[2] += m[i] * ((double)x[i].x * vv[i].y - (double)x[i].y * vv[i].x);
            }
            if (pass == 0) {
                double E0 = total_energy(w);
                for (int k = 0; k < 5000; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
                CHECK(total_energy(w) < 0.95 * E0, "%s: damping must remove energy", integ[q]);
            }
        }
        double norm = sqrt(L0[0] * L0[0] + L0[1] * L0[1] + L0[2] * L0[2]);
        for (int c = 0; c < 3; c++)
            CHECK_CLOSE(L[c], L0[c], TOL(1e-11, 1e-4) * norm, "%s: L component %d", integ[q], c);
        test_world_free(w);
    }
}

/* ---- the table: energy, despawn, groups, weight, sort ----------------------------- */

/* Potential energy: ps_world_potential_energy = sum ks (|l| - r)^2 / 2 (weight 1), and
 * compute_forces matches the reference force law, on a random stretched network. Both
 * are the same formulas evaluated in another order: relative 1e-12 (float 1e-5). */
TEST(energy_and_forces_match_reference) {
    ps_world *w = mk("verlet", 32);
    ps_system *s = springs(w, 64);
    lcg_state = 99u;
    ps_id ids[8];
    for (int i = 0; i < 8; i++) {
        ps_vec3 p = v3(rnd(), rnd(), rnd()), v = v3(rnd(), rnd(), rnd());
        CHECK_OK(ps_spawn(w, &p, &v, (ps_real)(1 + 0.5 * rnd()), &ids[i]));
    }
    ps_id pairs[2 * 12];
    ps_real ks[12], kd[12], rest[12];
    double e = 0;
    for (int k = 0; k < 12; k++) {
        pairs[2 * k] = ids[k % 8];
        pairs[2 * k + 1] = ids[(k * 3 + 1) % 8 == k % 8 ? (k + 1) % 8 : (k * 3 + 1) % 8];
        ks[k] = (ps_real)(10 + 5 * rnd());
        kd[k] = (ps_real)(0.5 + 0.4 * rnd());
        rest[k] = (ps_real)(0.5 + 0.3 * rnd());
    }
    CHECK_OK(ps_springs_add(s, 12, pairs, ks, kd, rest, NULL));
    const ps_vec3 *x = ps_world_positions(w);
    for (int k = 0; k < 12; k++) {
        size_t a = row_of(w, pairs[2 * k]), b = row_of(w, pairs[2 * k + 1]);
        double dx = (double)x[a].x - x[b].x, dy = (double)x[a].y - x[b].y, dz = (double)x[a].z - x[b].z;
        double d = sqrt(dx * dx + dy * dy + dz * dz) - rest[k];
        e += 0.5 * ks[k] * d * d;
    }
    CHECK_REL(ps_world_potential_energy(w), e, TOL(1e-12, 1e-5), "spring potential energy");
    CHECK_OK(ps_system_set_weight(s, 2));
    CHECK_REL(ps_world_potential_energy(w), 2 * e, TOL(1e-12, 1e-5), "weighted energy");
    CHECK_OK(ps_world_compute_forces(w));
    double ref[8][3];
    reference_forces(w, s, ref);
    const ps_vec3 *f = ps_world_forces(w);
    for (size_t i = 0; i < 8; i++) {
        double fx[3] = {f[i].x, f[i].y, f[i].z};
        for (int q = 0; q < 3; q++)
            CHECK_CLOSE(fx[q], 2 * ref[i][q], TOL(1e-12, 1e-4) * (1 + fabs(ref[i][q])),
                        "row %zu component %d (weight 2)", i, q);
    }
    test_world_free(w);
}

/* Despawning a particle removes exactly its springs (counted) and keeps every other
 * spring acting on the right rows although the swap-remove moved the last row into the
 * hole. Table contents are compared exactly; forces against the reference law at the
 * same tolerance as above. */
TEST(despawn_removes_springs) {
    ps_world *w = mk("verlet", 16);
    ps_system *s = springs(w, 16);
    ps_id p[7];
    ps_vec3 a = v3(0, 0, 0), b = v3(3, 0, 0);
    CHECK_OK(chain(w, s, 6, &a, &b, 20, (ps_real)0.3, 1, p, NULL)); /* springs 0..4 */
    ps_vec3 lone = v3(5, 5, 5);
    CHECK_OK(ps_spawn(w, &lone, NULL, 1, &p[6])); /* no springs */
    ps_id extra[4] = {p[0], p[5], p[3], p[6]};
    CHECK_OK(ps_springs_add_uniform(s, 2, extra, 7, (ps_real)0.1, NULL)); /* springs 5, 6 */
    CHECK(ps_springs_count(s) == 7, "7 springs");
    /* shake so that every spring pulls */
    lcg_state = 5u;
    ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    for (size_t i = 0; i < 7; i++) {
        x[i].x += (ps_real)(0.2 * rnd());
        x[i].y += (ps_real)(0.2 * rnd());
        v[i] = v3(rnd(), rnd(), rnd());
    }
    CHECK_OK(ps_despawn(w, p[2])); /* row 2; the last row (p[6]) moves into it */
    ps_vec3 newcomer = v3(-4, 4, 0); /* reuses row 6, so a row left stale would show */
    ps_id nid;
    CHECK_OK(ps_spawn(w, &newcomer, NULL, 1, &nid));
    check_rows(w, s);
    CHECK_OK(ps_despawn(w, nid));
    CHECK(ps_springs_count(s) == 5, "count after despawn %zu", ps_springs_count(s));
    CHECK(ps_springs_removed(s) == 2, "removed %llu", (unsigned long long)ps_springs_removed(s));
    ps_id want[5][2] = {{p[0], p[1]}, {p[3], p[4]}, {p[4], p[5]}, {p[0], p[5]}, {p[3], p[6]}};
    for (size_t k = 0; k < 5; k++) {
        ps_spring sp;
        CHECK_OK(ps_springs_get(s, k, &sp));
        CHECK(sp.a == want[k][0] && sp.b == want[k][1], "spring %zu keeps its order", k);
    }
    double ref[8][3];
    for (int round = 0; round < 2; round++) {
        CHECK_OK(ps_world_compute_forces(w));
        reference_forces(w, s, ref);
        const ps_vec3 *f = ps_world_forces(w);
        for (size_t i = 0; i < ps_world_count(w); i++) {
            double fx[3] = {f[i].x, f[i].y, f[i].z};
            for (int q = 0; q < 3; q++)
                CHECK_CLOSE(fx[q], ref[i][q], TOL(1e-12, 1e-4) * (1 + fabs(ref[i][q])),
                            "round %d row %zu component %d", round, i, q);
        }
        /* then a batch: both ends of the extra spring 5 and the lone particle */
        if (round == 0) {
            ps_id gone[2] = {p[6], p[0]};
            CHECK_OK(ps_despawn_batch(w, 2, gone));
            check_rows(w, s);
            CHECK(ps_springs_count(s) == 2, "count after the batch %zu", ps_springs_count(s));
            CHECK(ps_springs_removed(s) == 5, "removed %llu",
                  (unsigned long long)ps_springs_removed(s));
        }
    }
    /* a despawn of a particle without springs removes nothing */
    ps_vec3 q = v3(9, 9, 9);
    ps_id free_id;
    CHECK_OK(ps_spawn(w, &q, NULL, 1, &free_id));
    CHECK_OK(ps_despawn(w, free_id));
    CHECK(ps_springs_count(s) == 2 && ps_springs_removed(s) == 5, "unrelated despawn");
    CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    test_world_free(w);
}

/* Despawn batches longer than the despawn log (16) take the other path (every id
 * checked), short ones replay the log: the same expectations for both. A chain of 40 with
 * a spring from every particle to the one 3 ahead too; 20 particles despawned in one
 * batch, then 5 one by one. Forces against the reference law as above. */
TEST(many_despawns) {
    ps_world *w = mk("verlet", 64);
    ps_system *s = springs(w, 128);
    ps_id p[40];
    ps_vec3 a = v3(0, 0, 0), b = v3(8, 0, 0);
    CHECK_OK(chain(w, s, 40, &a, &b, 10, (ps_real)0.2, 1, p, NULL));
    for (int i = 0; i + 3 < 40; i++) CHECK_OK(ps_springs_add_uniform(s, 1, (ps_id[]){p[i], p[i + 3]}, 5, 0, NULL));
    CHECK(ps_springs_count(s) == 39 + 37, "springs %zu", ps_springs_count(s));
    lcg_state = 17u;
    ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    for (size_t i = 0; i < 40; i++) {
        x[i].y += (ps_real)(0.1 * rnd());
        v[i] = v3(rnd(), rnd(), 0);
    }
    ps_id gone[20];
    for (int i = 0; i < 20; i++) gone[i] = p[(i * 7) % 40]; /* 20 distinct: 7 is prime to 40 */
    CHECK_OK(ps_despawn_batch(w, 20, gone));
    check_rows(w, s); /* resolved: every id checked */
    for (int i = 0; i < 5; i++) {
        /* then 5 single despawns (replayed from the log at the next use); 7 is invertible
         * mod 40, so 7 (20 + i) mod 40 is none of the 7 i mod 40 above */
        ps_id id = p[(7 * (20 + i)) % 40];
        CHECK_OK(ps_despawn(w, id));
    }
    check_rows(w, s); /* the log replayed */
    /* expected survivors: springs whose both ends are still alive, in their order */
    size_t want = 0;
    for (int i = 0; i + 1 < 40; i++) want += ps_alive(w, p[i]) && ps_alive(w, p[i + 1]);
    for (int i = 0; i + 3 < 40; i++) want += ps_alive(w, p[i]) && ps_alive(w, p[i + 3]);
    CHECK(ps_springs_count(s) == want, "%zu springs left, want %zu", ps_springs_count(s), want);
    CHECK(ps_springs_removed(s) == 76 - want, "removed %llu", (unsigned long long)ps_springs_removed(s));
    double ref[40][3];
    CHECK_OK(ps_world_compute_forces(w));
    reference_forces(w, s, ref);
    const ps_vec3 *f = ps_world_forces(w);
    for (size_t i = 0; i < ps_world_count(w); i++) {
        double fx[3] = {f[i].x, f[i].y, f[i].z};
        for (int q = 0; q < 3; q++)
            CHECK_CLOSE(fx[q], ref[i][q], TOL(1e-12, 1e-4) * (1 + fabs(ref[i][q])), "row %zu component %d",
                        i, q);
    }
    for (size_t k = 0; k < ps_springs_count(s); k++) {
        ps_spring sp;
        ps_springs_get(s, k, &sp);
        CHECK(ps_alive(w, sp.a) && ps_alive(w, sp.b), "spring %zu has live ends", k);
    }
    test_world_free(w);
}

/* Groups: F_a only where (groups of a & system group) != 0, likewise F_b (spring.h). */
TEST(groups_gate_each_end) {
    ps_world *w = mk("verlet", 8);
    ps_system *s = springs(w, 4);
    ps_id ids[2];
    ps_vec3 a = v3(0, 0, 0), b = v3(2, 0, 0);
    CHECK_OK(ps_spawn(w, &a, NULL, 1, &ids[0]));
    CHECK_OK(ps_spawn(w, &b, NULL, 1, &ids[1]));
    ps_real K = 3, D = 0, R = 1;
    CHECK_OK(ps_springs_add(s, 1, ids, &K, &D, &R, NULL));
    CHECK_OK(ps_set_groups(w, ids[1], 2));
    ps_system_set_group(s, 1);
    CHECK_OK(ps_world_compute_forces(w));
    const ps_vec3 *f = ps_world_forces(w);
    /* stretched by 1: the spring pulls a towards b with ks * 1 = 3 N */
    CHECK(f[row_of(w, ids[0])].x == 3, "a is in the group: %g", (double)f[row_of(w, ids[0])].x);
    CHECK(f[row_of(w, ids[1])].x == 0, "b is not: %g", (double)f[row_of(w, ids[1])].x);
    ps_system_set_group(s, 2); /* now only b */
    CHECK_OK(ps_world_compute_forces(w));
    CHECK(f[row_of(w, ids[0])].x == 0, "a is not: %g", (double)f[row_of(w, ids[0])].x);
    CHECK(f[row_of(w, ids[1])].x == -3, "b is: %g", (double)f[row_of(w, ids[1])].x);
    ps_system_set_group(s, 3);
    CHECK_OK(ps_world_compute_forces(w));
    CHECK(f[row_of(w, ids[0])].x == 3 && f[row_of(w, ids[1])].x == -3, "both in the group");
    test_world_free(w);
}

/* Zero length: two particles at the same point, with rest 1 (fully compressed) and rest
 * current (= 0), moving apart or not: no force, nothing NaN; then a rest-0 spring whose
 * ends pass through each other head-on stays finite for every step (guard on). */
TEST(zero_length_no_nan) {
    ps_world *w = mk("rk4", 8);
    ps_system *s = springs(w, 8);
    ps_id ids[2];
    ps_vec3 p = v3(1, 2, 3), va = v3(0.5, 0, 0), vb = v3(-0.5, 0.1, 0);
    CHECK_OK(ps_spawn(w, &p, &va, 1, &ids[0]));
    CHECK_OK(ps_spawn(w, &p, &vb, 1, &ids[1]));
    ps_real K = 10, D = 1, R = 1;
    CHECK_OK(ps_springs_add(s, 1, ids, &K, &D, &R, NULL));
    CHECK_OK(ps_springs_add_uniform(s, 1, ids, 10, 1, NULL));
    ps_spring sp;
    CHECK_OK(ps_springs_get(s, 1, &sp));
    CHECK(sp.rest == 0, "rest = current distance = 0");
    CHECK_OK(ps_world_compute_forces(w));
    const ps_vec3 *f = ps_world_forces(w);
    for (int i = 0; i < 2; i++)
        CHECK(f[i].x == 0 && f[i].y == 0 && f[i].z == 0, "no force at |l| = 0, row %d", i);
    double e = ps_world_potential_energy(w);
    CHECK(e == 0.5 * 10 * 1 * 1, "energy at |l| = 0 is ks r^2 / 2: %g", e);
    CHECK_OK(ps_springs_clear(s));
    ps_vec3 a = v3(-1, 0, 0), b = v3(1, 0, 0);
    ps_vec3 *x = ps_world_positions(w), *v = ps_world_velocities(w);
    x[0] = a;
    x[1] = b;
    v[0] = v3(1, 0, 0);
    v[1] = v3(-1, 0, 0);
    R = 0;
    CHECK_OK(ps_springs_add(s, 1, ids, &K, &D, &R, NULL));
    for (int k = 0; k < 4000; k++) {
        ps_status st = ps_world_step(w, (ps_real)1e-3, 1);
        CHECK(st == PS_OK, "step %d: %s", k, ps_world_last_error(w));
        if (st != PS_OK) break;
    }
    test_world_free(w);
}

/* Bad input: each call is refused with its status and changes nothing at all (the
 * spring table and the particle columns are fingerprinted before and after). */
TEST(bad_input_rejected) {
    ps_world *w = mk("verlet", 16);
    ps_system *s = springs(w, 16);
    ps_id ids[4];
    for (int i = 0; i < 4; i++) {
        ps_vec3 p = v3(i, 0, 0);
        CHECK_OK(ps_spawn(w, &p, NULL, 1, &ids[i]));
    }
    ps_id dead;
    ps_vec3 pd = v3(7, 7, 7);
    CHECK_OK(ps_spawn(w, &pd, NULL, 1, &dead));
    CHECK_OK(ps_despawn(w, dead));
    CHECK_OK(ps_springs_add_uniform(s, 2, ids, 5, 1, NULL));
    const uint64_t before = table_print(w, s);
    ps_real ok = 1, neg = -1, qnan = (ps_real)NAN, inf = (ps_real)INFINITY;
    struct { ps_real ks, kd, rest; } bad[] = {
        {neg, ok, ok}, {qnan, ok, ok}, {inf, ok, ok}, {ok, neg, ok}, {ok, qnan, ok},
        {ok, inf, ok}, {ok, ok, neg}, {ok, ok, qnan}, {ok, ok, inf}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        /* the bad spring is the third of a batch of three: all or nothing */
        ps_id pairs[6] = {ids[0], ids[2], ids[1], ids[3], ids[2], ids[3]};
        ps_real ks[3] = {ok, ok, bad[i].ks}, kd[3] = {ok, ok, bad[i].kd}, rest[3] = {ok, ok, bad[i].rest};
        CHECK_STATUS(ps_springs_add(s, 3, pairs, ks, kd, rest, NULL), PS_ERR_INVALID_ARG);
        CHECK(ps_world_last_error(w)[0] != '\0', "a message");
        CHECK(table_print(w, s) == before, "bad spring %zu changed something", i);
    }
    CHECK_STATUS(ps_springs_add_uniform(s, 1, ids, neg, 0, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_add_uniform(s, 1, ids, 0, qnan, NULL), PS_ERR_INVALID_ARG);
    ps_id self[2] = {ids[1], ids[1]}, stale[2] = {ids[0], dead}, null[2] = {PS_NULL_ID, ids[0]};
    ps_id never[2] = {ids[0], ((ps_id)1 << 32) | 999u};
    CHECK_STATUS(ps_springs_add_uniform(s, 1, self, 1, 0, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_add_uniform(s, 1, stale, 1, 0, NULL), PS_ERR_STALE_ID);
    CHECK_STATUS(ps_springs_add_uniform(s, 1, null, 1, 0, NULL), PS_ERR_STALE_ID);
    CHECK_STATUS(ps_springs_add_uniform(s, 1, never, 1, 0, NULL), PS_ERR_STALE_ID);
    CHECK_STATUS(ps_springs_add_uniform(s, 1, NULL, 1, 0, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_add(s, 1, ids, NULL, &ok, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_add(s, 1, ids, &ok, NULL, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK(table_print(w, s) == before, "bad ids changed something");
    /* set / remove / read */
    CHECK_STATUS(ps_springs_set(s, 0, neg, 1, 1), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_set(s, 0, 1, 1, qnan), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_set(s, 2, 1, 1, 1), PS_ERR_INVALID_ARG);
    size_t idx_bad[2] = {0, 2}, idx_dup[3] = {1, 0, 1};
    CHECK_STATUS(ps_springs_remove(s, 2, idx_bad), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_remove(s, 3, idx_dup), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_remove(s, 1, NULL), PS_ERR_INVALID_ARG);
    ps_spring sp;
    CHECK_STATUS(ps_springs_get(s, 2, &sp), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_springs_read(s, 1, 2, NULL, NULL, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK(table_print(w, s) == before, "bad set/remove changed something");
    /* a system of another class, and a bad def */
    ps_system *grav;
    ps_gravity_def gd = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &gd, &grav));
    CHECK_STATUS(ps_springs_add_uniform(grav, 1, ids, 1, 0, NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_springs_count(grav) == 0, "not a spring system");
    CHECK_STATUS(ps_springs_add_uniform(NULL, 1, ids, 1, 0, NULL), PS_ERR_INVALID_ARG);
    ps_spring_def sd = ps_spring_def_default();
    sd.max_springs = 0x80000000u;
    size_t nsys = ps_world_system_count(w);
    CHECK_STATUS(ps_add_springs(w, &sd, NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_world_system_count(w) == nsys, "no system added");
    /* the good calls still work afterwards, removal keeps order */
    size_t idx0 = 0;
    CHECK_OK(ps_springs_remove(s, 1, &idx0));
    CHECK_OK(ps_springs_get(s, 0, &sp));
    CHECK(sp.a == ids[2] && sp.b == ids[3], "remove keeps the rest in order");
    test_world_free(w);
}

/* Arena worlds fix the table at def.max_springs: past it PS_ERR_CAPACITY, nothing added
 * (this runs in heap builds too: the world is built in a static buffer). Heap worlds
 * grow from max_springs = 0. */
static unsigned char arena_buf[96 * 1024] __attribute__((aligned(64)));
TEST(capacity) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 64;
    d.max_systems = 4;
    d.arena_extra = ps_springs_arena_bytes(4);
    CHECK(ps_world_bytes(&d) <= sizeof arena_buf, "buffer is large enough: %zu",
          ps_world_bytes(&d));
    ps_world *w = NULL;
    CHECK_OK(ps_world_init(arena_buf, ps_world_bytes(&d), &d, &w));
    if (!w) return;
    ps_spring_def sd = ps_spring_def_default();
    sd.max_springs = 4;
    ps_system *s;
    CHECK_OK(ps_add_springs(w, &sd, &s));
    CHECK(ps_springs_capacity(s) == 4, "capacity %zu", ps_springs_capacity(s));
    ps_id ids[6], pairs[10];
    for (int i = 0; i < 6; i++) {
        ps_vec3 p = v3(i, 0, 0);
        CHECK_OK(ps_spawn(w, &p, NULL, 1, &ids[i]));
    }
    for (int k = 0; k < 5; k++) {
        pairs[2 * k] = ids[k];
        pairs[2 * k + 1] = ids[k + 1];
    }
    CHECK_STATUS(ps_springs_add_uniform(s, 5, pairs, 1, 0, NULL), PS_ERR_CAPACITY);
    CHECK(ps_springs_count(s) == 0, "nothing added");
    CHECK_OK(ps_springs_add_uniform(s, 4, pairs, 1, 0, NULL));
    CHECK_STATUS(ps_springs_add_uniform(s, 1, pairs + 8, 1, 0, NULL), PS_ERR_CAPACITY);
    CHECK_STATUS(ps_springs_reserve(s, 5), PS_ERR_CAPACITY);
    CHECK(ps_springs_count(s) == 4, "still 4");
    /* a second spring system finds no room in the arena: refused, world unchanged */
    CHECK_STATUS(ps_add_springs(w, &sd, NULL), PS_ERR_CAPACITY);
    CHECK(ps_world_system_count(w) == 1, "one system");
#ifndef PS_NO_SPRING_BUILDERS
    /* builders refuse too, with nothing spawned */
    ps_id cids[8];
    ps_vec3 a = v3(0, 1, 0), b = v3(1, 1, 0);
    size_t count = ps_world_count(w);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &b, 1, 0, 1, cids, NULL), PS_ERR_CAPACITY);
    CHECK(ps_world_count(w) == count && ps_springs_count(s) == 4, "chain left nothing");
#endif
    CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    ps_world_destroy(w);
#ifndef PS_NO_HEAP
    ps_world *hw = mk("verlet", 8);
    ps_system *hs = springs(hw, 0);
    ps_id hid[2];
    for (int i = 0; i < 2; i++) {
        ps_vec3 p = v3(i, 0, 0);
        CHECK_OK(ps_spawn(hw, &p, NULL, 1, &hid[i]));
    }
    for (int k = 0; k < 300; k++) CHECK_OK(ps_springs_add_uniform(hs, 1, hid, 1, 0, NULL));
    CHECK(ps_springs_count(hs) == 300 && ps_springs_capacity(hs) >= 300, "heap table grows");
    test_world_free(hw);
#endif
}

/* Sorting by (row a, row b): the order is nondecreasing afterwards, the same springs are
 * there, and the total force is the same sum in another order (relative 1e-12). */
TEST(sort_by_rows) {
    ps_world *w = mk("verlet", 32);
    ps_system *s = springs(w, 64);
    ps_id ids[10];
    lcg_state = 31u;
    for (int i = 0; i < 10; i++) {
        ps_vec3 p = v3(rnd(), rnd(), rnd());
        CHECK_OK(ps_spawn(w, &p, NULL, 1, &ids[i]));
    }
    ps_id pairs[40];
    for (int k = 0; k < 20; k++) {
        int a = (k * 7 + 3) % 10, b = (k * 3 + 1) % 10;
        if (a == b) b = (b + 1) % 10;
        pairs[2 * k] = ids[a];
        pairs[2 * k + 1] = ids[b];
    }
    CHECK_OK(ps_springs_add_uniform(s, 20, pairs, 4, (ps_real)0.1, NULL));
    ps_vec3 *x = ps_world_positions(w);
    for (int i = 0; i < 10; i++) x[i].x += (ps_real)(0.3 * rnd());
    CHECK_OK(ps_world_compute_forces(w));
    ps_vec3 f0[10];
    memcpy(f0, ps_world_forces(w), sizeof f0);
    double e0 = ps_world_potential_energy(w);
    CHECK_OK(ps_springs_sort(s));
    CHECK(ps_springs_count(s) == 20, "same count");
    size_t pa = 0, pb = 0;
    for (size_t k = 0; k < 20; k++) {
        ps_spring sp;
        ps_springs_get(s, k, &sp);
        size_t ra = row_of(w, sp.a), rb = row_of(w, sp.b);
        CHECK(k == 0 || ra > pa || (ra == pa && rb >= pb), "sorted at %zu", k);
        pa = ra;
        pb = rb;
    }
    CHECK_OK(ps_world_compute_forces(w));
    const ps_vec3 *f = ps_world_forces(w);
    for (int i = 0; i < 10; i++) {
        CHECK_CLOSE(f[i].x, f0[i].x, TOL(1e-12, 1e-5) * (1 + fabs(f0[i].x)), "fx %d", i);
        CHECK_CLOSE(f[i].y, f0[i].y, TOL(1e-12, 1e-5) * (1 + fabs(f0[i].y)), "fy %d", i);
    }
    CHECK_REL(ps_world_potential_energy(w), e0, TOL(1e-12, 1e-5), "same energy");
    test_world_free(w);
}

/* ---- builders --------------------------------------------------------------------- */

/* Cloth: the spring count is (nx-1) ny + nx (ny-1) structural, 2 (nx-1)(ny-1) shear,
 * (nx-2) ny + nx (ny-2) bend; rests are the current lengths (forces zero without
 * gravity, up to the rounding of one subtraction); springs are ordered by row of a;
 * the pin mask pins exactly the asked corners / edges. Exact checks. */
#ifndef PS_NO_SPRING_BUILDERS
TEST(cloth_builder) {
    ps_world *w = mk("verlet", 64);
    ps_system *s = springs(w, 256);
    ps_cloth_def cd = ps_cloth_def_default();
    cd.nx = 5;
    cd.ny = 4;
    cd.spacing = (ps_real)0.25;
    cd.origin = v3(1, 2, 0);
    cd.pin = PS_PIN_TOP_LEFT | PS_PIN_BOTTOM_EDGE;
    CHECK(ps_cloth_spring_count(&cd) == (4 * 4 + 5 * 3) + 2 * 4 * 3 + (3 * 4 + 5 * 2),
          "count formula %zu", ps_cloth_spring_count(&cd));
    ps_id ids[20];
    size_t first = 9, ns = 0;
    CHECK_OK(ps_cloth(w, s, &cd, ids, &first, &ns));
    CHECK(first == 0 && ns == ps_cloth_spring_count(&cd) && ps_springs_count(s) == ns,
          "springs %zu", ns);
    const ps_vec3 *x = ps_world_positions(w);
    const ps_real *im = ps_world_inv_masses(w);
    for (unsigned j = 0; j < 4; j++)
        for (unsigned i = 0; i < 5; i++) {
            size_t r = row_of(w, ids[j * 5 + i]);
            CHECK(x[r].x == (ps_real)(1 + 0.25 * i) && x[r].y == (ps_real)(2 - 0.25 * j) && x[r].z == 0,
                  "particle (%u, %u) placed", i, j);
            int want = (i == 0 && j == 0) || j == 3;
            CHECK((im[r] == 0) == want && ps_pinned(w, ids[j * 5 + i]) == want, "pin of (%u, %u)", i, j);
        }
    size_t prev = 0;
    for (size_t k = 0; k < ns; k++) {
        ps_spring sp;
        ps_springs_get(s, k, &sp);
        ps_real len;
        ps_springs_length(s, k, &len);
        CHECK(len == sp.rest, "spring %zu rest is its length", k);
        CHECK(row_of(w, sp.a) >= prev, "ordered by a at %zu", k);
        prev = row_of(w, sp.a);
    }
    CHECK_OK(ps_world_compute_forces(w));
    for (size_t i = 0; i < 20; i++)
        CHECK(ps_world_forces(w)[i].x == 0 && ps_world_forces(w)[i].y == 0, "at rest, row %zu", i);
    /* no shear, no bend */
    cd.shear = cd.bend = 0;
    CHECK(ps_cloth_spring_count(&cd) == 31, "structural only");
    /* bad defs: nothing spawned, nothing added */
    const uint64_t before = table_print(w, s);
    ps_cloth_def bad;
    ps_id many[64];
    for (int c = 0; c < 7; c++) {
        bad = ps_cloth_def_default();
        bad.nx = bad.ny = 3;
        if (c == 0) bad.nx = 1;
        if (c == 1) bad.spacing = 0;
        if (c == 2) bad.spacing = (ps_real)NAN;
        if (c == 3) bad.v = bad.u;
        if (c == 4) bad.mass = 0;
        if (c == 5) bad.ks[PS_CLOTH_BEND] = -1;
        if (c == 6) bad.origin.x = (ps_real)INFINITY;
        CHECK_STATUS(ps_cloth(w, s, &bad, many, NULL, NULL), PS_ERR_INVALID_ARG);
        CHECK(ps_cloth_spring_count(&bad) == 0, "count of a bad def");
        CHECK(table_print(w, s) == before, "bad cloth %d changed something", c);
    }
    bad = ps_cloth_def_default();
    bad.nx = bad.ny = 3;
    CHECK_STATUS(ps_cloth(w, s, &bad, NULL, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_cloth(w, NULL, &bad, many, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_cloth(w, s, NULL, many, NULL, NULL), PS_ERR_INVALID_ARG);
    /* chain bad input */
    ps_vec3 a = v3(0, 0, 0), b = v3(1, 0, 0);
    CHECK_STATUS(ps_chain(w, s, 1, &a, &b, 1, 0, 1, many, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &a, 1, 0, 1, many, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &b, -1, 0, 1, many, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &b, 1, (ps_real)NAN, 1, many, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &b, 1, 0, 0, many, NULL), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_chain(w, s, 3, &a, &b, 1, 0, 1, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK(table_print(w, s) == before, "bad chains changed something");
    test_world_free(w);
}
#endif

/* ---- snapshots ---------------------------------------------------------------------- */

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_SPRING_BUILDERS)
static unsigned char snap_buf[2][32 * 1024];
#endif

/* A hanging cloth with gravity and drag, a despawn before the save so that rows moved
 * and springs were dropped. */
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_SPRING_BUILDERS)
static ps_world *snapshot_scene(void) {
    ps_world *w = mk("verlet", 64);
    ps_system *s = springs(w, 128);
    ps_gravity_def gd = ps_gravity_def_default();
    ps_add_gravity(w, &gd, NULL);
    ps_drag_def dd = ps_drag_def_default();
    ps_add_drag(w, &dd, NULL);
    ps_cloth_def cd = ps_cloth_def_default();
    cd.nx = 6;
    cd.ny = 5;
    ps_id ids[30];
    CHECK_OK(ps_cloth(w, s, &cd, ids, NULL, NULL));
    for (int k = 0; k < 20; k++) ps_world_step(w, (ps_real)1e-3, 1);
    CHECK_OK(ps_despawn(w, ids[8]));
    return w;
}
#endif

/* Save at step k, load into a fresh world, continue: the state hash equals the
 * uninterrupted run's bit for bit (issue 3). Damaged bytes are refused and the target
 * world's hash is unchanged. The hooks themselves refuse damaged tables. */
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_SPRING_BUILDERS)
TEST(save_load_continue) {
    ps_world *w = snapshot_scene();
    size_t len = 0;
    ps_status st = ps_world_save(w, snap_buf[0], sizeof snap_buf[0], &len);
    CHECK(st == PS_OK, "save: %s %s", ps_status_str(st), ps_world_last_error(w));
    for (int k = 0; k < 50; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    const uint64_t want = ps_world_state_hash(w);
    ps_system *s0 = ps_world_system_at(w, 0);
    const size_t nsprings = ps_springs_count(s0);
    const uint64_t removed = ps_springs_removed(s0);
    test_world_free(w);

    ps_world *w2 = mk("rk4", 64); /* another integrator: the snapshot brings its own */
    st = ps_world_load(w2, snap_buf[0], len);
    CHECK(st == PS_OK, "load: %s %s", ps_status_str(st), ps_world_last_error(w2));
    ps_system *s2 = ps_world_system_at(w2, 0);
    if (st != PS_OK || !s2) {
        test_world_free(w2);
        return;
    }
    CHECK(ps_springs_count(s2) == nsprings, "springs restored");
    CHECK(ps_springs_removed(s2) == removed, "removed count restored");
    for (int k = 0; k < 50; k++) CHECK_OK(ps_world_step(w2, (ps_real)1e-3, 1));
    CHECK(ps_world_state_hash(w2) == want, "save -> load -> continue is bit-identical");
    /* damaged: one byte flipped, truncated: refused, w2 unchanged */
    const uint64_t h2 = ps_world_state_hash(w2);
    memcpy(snap_buf[1], snap_buf[0], len);
    snap_buf[1][len / 2] ^= 0x40;
    CHECK(ps_world_load(w2, snap_buf[1], len) != PS_OK, "flipped byte refused");
    CHECK(ps_world_load(w2, snap_buf[0], len - 7) != PS_OK, "truncated refused");
    CHECK(ps_world_state_hash(w2) == h2 && ps_springs_count(ps_world_system_at(w2, 0)) == nsprings,
          "refused loads changed nothing");

    /* the hooks directly: a good table round-trips, damaged ones are refused */
    ps_writer wr = {snap_buf[1], sizeof snap_buf[1], 0, 0};
    CHECK_OK(ps_spring_class.save(s2, w2, &wr));
    CHECK(!wr.overflow && wr.len == 4 + 8 + 8 + nsprings * (16 + 3 * sizeof(ps_real)), "hook size %zu",
          wr.len);
    ps_spring_def sd = ps_spring_def_default();
    sd.max_springs = 128; /* arena worlds: the table is fixed at creation */
    ps_system *s3;
    CHECK_OK(ps_add_springs(w2, &sd, &s3));
    ps_reader rd = {snap_buf[1], wr.len, 0, 0};
    CHECK_OK(ps_spring_class.load(s3, w2, &rd));
    CHECK(rd.pos == rd.len && !rd.error && ps_springs_count(s3) == nsprings, "hook round trip");
    unsigned char *b = snap_buf[1];
    struct { size_t at; unsigned char v; const char *what; } damage[] = {
        {0, 9, "version"},
        {4 + 8 + 8 + 4, 0, "id a (generation 0: never a live id)"},
        {4 + 8 + 8 + 16 + sizeof(ps_real) - 1, 0xFF, "ks (sign bit -> negative or NaN)"},
        {4 + 8 + 8 + 8 + 3, 0x7F, "id b (a particle that does not exist)"}};
    for (size_t i = 0; i < sizeof damage / sizeof damage[0]; i++) {
        unsigned char keep = b[damage[i].at];
        b[damage[i].at] = damage[i].v;
        ps_system *s4;
        CHECK_OK(ps_add_springs(w2, &sd, &s4));
        ps_reader bad = {b, wr.len, 0, 0};
        CHECK(ps_spring_class.load(s4, w2, &bad) != PS_OK, "damaged %s refused", damage[i].what);
        ps_world_remove_system(w2, s4);
        b[damage[i].at] = keep;
    }
    ps_reader shortr = {b, wr.len - 1, 0, 0};
    ps_system *s5;
    CHECK_OK(ps_add_springs(w2, &sd, &s5));
    CHECK(ps_spring_class.load(s5, w2, &shortr) != PS_OK, "truncated table refused");
    test_world_free(w2);
}
#endif

/* A cloth whose positions or spring lengths overflow is refused before anything is
 * spawned: the world is unchanged down to its slot generations (the whole snapshot is
 * compared; spawning and despawning again would bump them). Reference: the all-or-nothing
 * contract of every builder (spring.h). */
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_SPRING_BUILDERS)
static unsigned char cloth_snap[2][8 * 1024];
TEST(cloth_overflow_refused_unchanged) {
    ps_world *w = mk("verlet", 64);
    ps_system *s = springs(w, 64);
    ps_vec3 p = v3(0, 0, 0);
    ps_id one;
    CHECK_OK(ps_spawn(w, &p, NULL, 1, &one));
    size_t n0 = 0, n1 = 0;
    CHECK_OK(ps_world_save(w, cloth_snap[0], sizeof cloth_snap[0], &n0));
#ifdef PS_FLOAT
    const ps_real big = (ps_real)FLT_MAX;
#else
    const ps_real big = (ps_real)DBL_MAX;
#endif
    ps_id ids[16];
    for (int c = 0; c < 2; c++) {
        ps_cloth_def d = ps_cloth_def_default();
        d.nx = d.ny = 3;
        /* c = 0: the third column's position 2 * spacing overflows; c = 1: the positions
         * are finite but a spring's squared length overflows */
        d.spacing = c == 0 ? big / (ps_real)1.5 : (ps_real)sqrt((double)big) * 2;
        CHECK_STATUS(ps_cloth(w, s, &d, ids, NULL, NULL), PS_ERR_INVALID_ARG);
        CHECK(ERROR_SAYS(w, c == 0 ? "position" : "length"), "case %d: message '%s'", c,
              ps_world_last_error(w));
        CHECK_OK(ps_world_save(w, cloth_snap[1], sizeof cloth_snap[1], &n1));
        CHECK(n1 == n0 && memcmp(cloth_snap[0], cloth_snap[1], n0) == 0,
              "case %d: the refused cloth changed the world", c);
    }
    test_world_free(w);
}
#endif

int main(void) {
    RUN(damped_spring_closed_form);
    RUN(chain_normal_modes);
    RUN(hanging_chain_static_length);
#ifndef PS_NO_SPRING_BUILDERS
    RUN(energy_bounded_verlet);
#else
    SKIP(energy_bounded_verlet, "compiled out (PS_NO_SPRING_BUILDERS)");
#endif
#ifndef PS_NO_SPRING_BUILDERS
    RUN(energy_never_rises_damped);
#else
    SKIP(energy_never_rises_damped, "compiled out (PS_NO_SPRING_BUILDERS)");
#endif
#ifndef PS_NO_SPRING_BUILDERS
    RUN(momentum_conserved);
#else
    SKIP(momentum_conserved, "compiled out (PS_NO_SPRING_BUILDERS)");
#endif
    RUN(angular_momentum_pinned_anchor);
    RUN(energy_and_forces_match_reference);
    RUN(despawn_removes_springs);
    RUN(many_despawns);
    RUN(groups_gate_each_end);
    RUN(zero_length_no_nan);
    RUN(bad_input_rejected);
    RUN(capacity);
    RUN(sort_by_rows);
#ifndef PS_NO_SPRING_BUILDERS
    RUN(cloth_builder);
#else
    SKIP(cloth_builder, "compiled out (PS_NO_SPRING_BUILDERS)");
#endif
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_SPRING_BUILDERS)
    RUN(save_load_continue);
    RUN(cloth_overflow_refused_unchanged);
#else
    SKIP(save_load_continue, "compiled out (PS_NO_SNAPSHOT or PS_NO_SPRING_BUILDERS)");
    SKIP(cloth_overflow_refused_unchanged, "compiled out (PS_NO_SNAPSHOT or PS_NO_SPRING_BUILDERS)");
#endif
    END();
}
#endif
