/* The GSL-backed integrators (gsl:rk2, gsl:rk4, gsl:rkf45, gsl:rkck, gsl:rk8pd).
 *
 * References and tolerances (each test repeats the one it uses):
 * - GSL's rk4 step is two classical RK4 half-steps (its error estimate is step doubling,
 *   GSL 2.7 ode-initval2/rk4.c), so gsl:rk4 at dt must equal the built-in rk4 at dt/2 up
 *   to round-off: the two sum the same four stages in a different order.
 * - Convergence order by halving dt on a harmonic oscillator (closed form cos/sin): the
 *   order of the solution each GSL stepper propagates, read in GSL's source: rk2 3
 *   (Kutta's third-order sum, though it reports order 2), rk4 4, rkf45 5 (Fehlberg's
 *   fifth-order weights), rkck 5 (Cash-Karp fifth order), rk8pd 8.
 * - The library's path against GSL called directly on the same ODE written here
 *   (gsl_odeiv2_driver, objects allocated for exactly the live rows): the same floating-
 *   point operations in the same order, so the states must be bit-identical.
 * - Adaptive mode on a damped oscillator (underdamped closed form): global error within
 *   100x the tolerance, and at least 20x smaller when the tolerance is 100x tighter.
 * - Failures: a refused step changes nothing (exact state hash, time, step count).
 *
 * Without GSL in the build (GSL=0) or in the float build, every gsl:* name must be
 * refused with PS_ERR_UNSUPPORTED and a message saying how to get it: that is what this
 * file checks there. */
#include <stdint.h>
#include "check.h"

static const char *const gsl_names[] = {"gsl:rk2", "gsl:rk4", "gsl:rkf45", "gsl:rkck",
                                        "gsl:rk8pd"};
#define NSTEPPERS 5

#if defined(PS_WITH_GSL) && !defined(PS_FLOAT) && !defined(PS_NO_HEAP)

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>
#include "particle/systems.h"

/* ---- user systems written for these tests ----------------------------------------- */

/* A chain of Hooke springs between consecutive rows (non-local: row i depends on rows
 * i-1 and i+1), F = ks (|d| - rest) d/|d|. Shared by the world's system and the direct
 * GSL derivative below, so both do the same arithmetic. */
typedef struct chain_def {
    double ks, rest;
    double drive, omega; /* plus drive sin(omega t) along x on the last row (0: none) */
} chain_def;

static void chain_forces(size_t n, const ps_vec3 *x, ps_vec3 *f, double ks, double rest,
                         double weight) {
    for (size_t i = 0; i + 1 < n; i++) {
        double dx = x[i + 1].x - x[i].x, dy = x[i + 1].y - x[i].y, dz = x[i + 1].z - x[i].z;
        double len = sqrt(dx * dx + dy * dy + dz * dz);
        double s = weight * ks * (len - rest) / len;
        f[i].x += s * dx;
        f[i].y += s * dy;
        f[i].z += s * dz;
        f[i + 1].x -= s * dx;
        f[i + 1].y -= s * dy;
        f[i + 1].z -= s * dz;
    }
}

static ps_status chain_validate(const void *def, char *msg, size_t n) {
    const chain_def *d = (const chain_def *)def;
    if (!(d->ks >= 0) || !(d->rest > 0)) {
        snprintf(msg, n, "ks >= 0 and rest > 0");
        return PS_ERR_INVALID_ARG;
    }
    return PS_OK;
}

static ps_status chain_apply(ps_system *s, const ps_eval *e) {
    const chain_def *d = (const chain_def *)ps_system_params(s);
    if (!e->full) return PS_ERR_CALLBACK; /* a non-local system always sees all rows */
    chain_forces(e->n, e->x, e->f, d->ks, d->rest, e->weight);
    if (d->drive != 0 && e->n > 0) e->f[e->n - 1].x += e->weight * d->drive * sin(d->omega * e->t);
    return PS_OK;
}

static const ps_system_class chain_class = {
    .name = "test_chain",
    .phase = PS_PHASE_FORCE,
    .flags = 0,
    .params_size = sizeof(chain_def),
    .validate = chain_validate,
    .apply = chain_apply,
};

/* An anchored linear spring F = -k x on every particle (the harmonic oscillator). */
typedef struct anchor_def {
    double k;
} anchor_def;

static ps_status anchor_validate(const void *def, char *msg, size_t n) {
    (void)def;
    (void)msg;
    (void)n;
    return PS_OK;
}

static ps_status anchor_apply(ps_system *s, const ps_eval *e) {
    const double k = e->weight * ((const anchor_def *)ps_system_params(s))->k;
    for (size_t i = 0; i < e->n; i++) {
        e->f[i].x -= k * e->x[i].x;
        e->f[i].y -= k * e->x[i].y;
        e->f[i].z -= k * e->x[i].z;
    }
    return PS_OK;
}

static const ps_system_class anchor_class = {
    .name = "test_anchor",
    .phase = PS_PHASE_FORCE,
    .flags = PS_SYSTEM_LOCAL,
    .params_size = sizeof(anchor_def),
    .validate = anchor_validate,
    .apply = anchor_apply,
};

/* Misbehaving forces. mode 0: NaN on row 1 once t >= t_bad; mode 1: a bounded force
 * that jumps at random with t (no step size can meet a tight tolerance); mode 2: the
 * system reports PS_ERR_CALLBACK once t >= t_bad. */
typedef struct bad_def {
    int mode;
    double t_bad;
} bad_def;

static ps_status bad_validate(const void *def, char *msg, size_t n) {
    (void)def;
    (void)msg;
    (void)n;
    return PS_OK;
}

static double noise_of(double t) {
    uint64_t u;
    memcpy(&u, &t, sizeof u);
    u ^= u >> 33;
    u *= 0xFF51AFD7ED558CCDull;
    u ^= u >> 33;
    return (double)(u >> 11) / 9007199254740992.0 * 2 - 1;
}

static long bad_evals; /* force evaluations of the misbehaving system */

static ps_status bad_apply(ps_system *s, const ps_eval *e) {
    const bad_def *d = (const bad_def *)ps_system_params(s);
    bad_evals++;
    if (d->mode == 0 && e->t >= d->t_bad && e->n > 1) e->f[1].y = NAN;
    if (d->mode == 1)
        for (size_t i = 0; i < e->n; i++) e->f[i].x += 100 * noise_of(e->t);
    if (d->mode == 2 && e->t >= d->t_bad) return PS_ERR_CALLBACK;
    return PS_OK;
}

static const ps_system_class bad_class = {
    .name = "test_bad",
    .phase = PS_PHASE_FORCE,
    .flags = 0,
    .params_size = sizeof(bad_def),
    .validate = bad_validate,
    .apply = bad_apply,
};

/* ---- scenes ------------------------------------------------------------------------ */

#define CHAIN_KS 50.0
#define CHAIN_REST 0.1
#define CHAIN_M 0.1
#define GRAV (-9.81)
#define DRAG_KD 0.02

static ps_world *world_with(const char *integrator, size_t capacity, int substeps) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = capacity;
    d.substeps = substeps;
    return test_world(&d);
}

/* A hanging chain of n particles, the top one pinned, off equilibrium, plus gravity,
 * drag and the non-local spring chain (what the direct GSL derivative below repeats). */
static void chain_scene(ps_world *w, size_t n) {
    for (size_t i = 0; i < n; i++) {
        ps_vec3 p = v3(0.01 * (double)(i % 3), -CHAIN_REST * 1.05 * (double)i, 0.002 * (double)i);
        ps_vec3 v = v3(0.05 * (double)i, 0.0, -0.03 * (double)(i % 2));
        ps_id id;
        CHECK_OK(ps_spawn(w, &p, &v, CHAIN_M, &id));
        if (i == 0) CHECK_OK(ps_set_pinned(w, id, 1));
    }
    ps_gravity_def g = ps_gravity_def_default();
    g.g = v3(0, GRAV, 0);
    CHECK_OK(ps_add_gravity(w, &g, NULL));
    ps_drag_def dr = ps_drag_def_default();
    dr.kd = DRAG_KD;
    CHECK_OK(ps_add_drag(w, &dr, NULL));
    chain_def c = {CHAIN_KS, CHAIN_REST, 0, 0};
    CHECK_OK(ps_world_add_system(w, &chain_class, &c, NULL));
}

/* A driven hanging chain for long comparisons: 8 masses of 1 kg, soft springs ks 5 N/m,
 * rest 1 m, the top pinned, drag 1 kg/s, the bottom one shaken along x at 1 rad/s.
 * Oscillations about the hanging equilibrium (nearly linear, damped, driven: it keeps
 * moving, and round-off does not grow exponentially as in a freely swinging chain). */
static void driven_chain_scene(ps_world *w) {
    for (size_t i = 0; i < 8; i++) {
        /* hanging equilibrium: spring k (from the top) carries (8 - k) m g */
        double y = 0;
        for (size_t k = 1; k <= i; k++) y -= 1.0 + (double)(8 - k) * 9.81 / 5.0;
        ps_vec3 p = v3(0.0, y, 0.0), v = v3(0.1 * (double)i, 0.0, 0.0);
        ps_id id;
        CHECK_OK(ps_spawn(w, &p, &v, 1.0, &id));
        if (i == 0) CHECK_OK(ps_set_pinned(w, id, 1));
    }
    ps_gravity_def g = ps_gravity_def_default();
    g.g = v3(0, GRAV, 0);
    CHECK_OK(ps_add_gravity(w, &g, NULL));
    ps_drag_def dr = ps_drag_def_default();
    dr.kd = 1.0;
    CHECK_OK(ps_add_drag(w, &dr, NULL));
    chain_def c = {5.0, 1.0, 0.5, 1.0};
    CHECK_OK(ps_world_add_system(w, &chain_class, &c, NULL));
}

/* max |a - b| over x and v, relative to the largest |component| of b */
static double state_rel_diff(ps_world *a, ps_world *b) {
    size_t n = ps_world_count(b);
    const double *pa[2] = {(const double *)ps_world_positions(a), (const double *)ps_world_velocities(a)};
    const double *pb[2] = {(const double *)ps_world_positions(b), (const double *)ps_world_velocities(b)};
    double d = 0, s = 0;
    if (ps_world_count(a) != n) return INFINITY;
    for (int k = 0; k < 2; k++)
        for (size_t i = 0; i < 3 * n; i++) {
            double e = fabs(pa[k][i] - pb[k][i]);
            if (e > d || e != e) d = e;
            if (fabs(pb[k][i]) > s) s = fabs(pb[k][i]);
        }
    return s > 0 ? d / s : d;
}

/* ---- gsl:rk4 = built-in rk4 at dt/2 --------------------------------------------- */

/* Reference: GSL's rk4 propagates two classical RK4 half-steps. The built-in rk4 sums
 * k1 + 2 k2 + 2 k3 + k4 once, GSL adds h/6 k1, h/3 k2, h/3 k3, h/6 k4 one by one: the
 * same method, different rounding, so the states agree to round-off. Checked after
 * every one of 1000 steps: max |difference| over x and v <= 1e-14 x the largest
 * |component| (~45 ulp). Measured: up to 6e-15. The differences are the ulp noise of
 * the positions (|y| up to ~60 m here) turned into velocity by the stiffest mode
 * (2 sqrt(ks/m) ~ 4.5 /s): a stiffer chain shows proportionally more, still round-off.
 * A slip in the method (a wrong stage or weight) is an O(dt^2..dt^5) difference,
 * > 1e-9 here. */
TEST(rk4_equals_builtin_rk4_at_half_step) {
    ps_world *a = world_with("gsl:rk4", 16, 1), *b = world_with("rk4", 16, 2);
    CHECK(a && b, "worlds");
    if (!a || !b) { test_world_free(a); test_world_free(b); return; }
    driven_chain_scene(a);
    driven_chain_scene(b);
    double worst = 0, moved = 0;
    for (int k = 0; k < 1000; k++) {
        CHECK_OK(ps_world_step(a, 0.01, 0));
        CHECK_OK(ps_world_step(b, 0.01, 0));
        double d = state_rel_diff(a, b);
        if (d > worst || d != d) worst = d;
        double m = fabs(ps_world_positions(a)[7].x);
        if (m > moved) moved = m;
    }
    CHECK(worst <= 1e-14, "gsl:rk4 vs rk4 x2: relative difference up to %.3e", worst);
    /* and the motion was real: the chain's end swung far more than the tolerance */
    CHECK(moved > 0.1, "chain end |x| at most %.3g", moved);
    test_world_free(a);
    test_world_free(b);
}

/* ---- convergence orders ------------------------------------------------------------ */

/* Quadratic drag along x, F = -c m v |v| (nonlinear, so that every order condition of a
 * method shows: on a linear oscillator rk8pd looks one order better than it is). */
typedef struct qdrag_def {
    double c;
} qdrag_def;

static ps_status qdrag_apply(ps_system *s, const ps_eval *e) {
    const double c = e->weight * ((const qdrag_def *)ps_system_params(s))->c;
    for (size_t i = 0; i < e->n; i++) e->f[i].x -= c * e->mass[i] * e->v[i].x * fabs(e->v[i].x);
    return PS_OK;
}

static const ps_system_class qdrag_class = {
    .name = "test_qdrag",
    .phase = PS_PHASE_FORCE,
    .flags = PS_SYSTEM_LOCAL,
    .params_size = sizeof(qdrag_def),
    .validate = anchor_validate,
    .apply = qdrag_apply,
};

/* x' = v, v' = -c v^2 (v > 0), c = 1, x(0) = 0, v(0) = 1: v = 1 / (1 + t), x = ln(1 + t)
 * (smooth and monotone: the error does not change sign, so its ratio between dt and
 * dt/2 is clean). Error = max over the steps to T = 4 of |x - x(t)| and |v - v(t)|;
 * order = log2(e(dt) / e(dt/2)). Expected (GSL 2.7 source): rk2 3, rk4 4, rkf45 5,
 * rkck 5, rk8pd 8. dt per stepper so that both errors are in the asymptotic range and
 * far above round-off (values are O(1): round-off ~1e-15, so e > 5e-14): rkf45 needs a
 * small dt, its fifth-order error constant is small and the sixth-order term dominates
 * down to dt ~ 0.05. Tolerance +-0.25 (measured within 0.13). */
static double qdrag_error(const char *name, double dt) {
    ps_world *w = world_with(name, 4, 1);
    if (!w) return NAN;
    ps_vec3 p = v3(0, 0, 0), v = v3(1, 0, 0);
    CHECK_OK(ps_spawn(w, &p, &v, 1.0, NULL));
    qdrag_def k = {1.0};
    CHECK_OK(ps_world_add_system(w, &qdrag_class, &k, NULL));
    int n = (int)(4.0 / dt + 0.5);
    double m = 0;
    for (int i = 1; i <= n; i++) {
        CHECK_OK(ps_world_step(w, dt, 0));
        double t = dt * i;
        double ex = fabs(ps_world_positions(w)[0].x - log(1 + t));
        double ev = fabs(ps_world_velocities(w)[0].x - 1 / (1 + t));
        m = ex > m ? ex : m;
        m = ev > m ? ev : m;
    }
    test_world_free(w);
    return m;
}

TEST(fixed_step_orders) {
    static const double order[NSTEPPERS] = {3, 4, 5, 5, 8};
    static const double dt[NSTEPPERS] = {0.1, 0.1, 0.02, 0.2, 0.2};
    for (int s = 0; s < NSTEPPERS; s++) {
        double e1 = qdrag_error(gsl_names[s], dt[s]);
        double e2 = qdrag_error(gsl_names[s], dt[s] / 2);
        double p = log2(e1 / e2);
        CHECK(e2 > 5e-14, "%s: error %.3e at dt/2 is in the round-off range", gsl_names[s], e2);
        CHECK(fabs(p - order[s]) <= 0.25, "%s: measured order %.3f (errors %.3e, %.3e), want %g",
              gsl_names[s], p, e1, e2, order[s]);
    }
}

/* ---- against GSL called directly ------------------------------------------------- */

/* The same ODE as chain_scene, written for GSL: y = (x rows, v rows), dy/dt = (v, a),
 * a = g + (F_chain - kd v) / m, pinned rows (row 0) a = 0, with the library's operation
 * order for the folded gravity and drag: a = 1 g + (1/m) ((F + 0) - kd v). */
typedef struct direct {
    size_t n;
    const double *im;
    ps_vec3 *f;
} direct;

static int direct_deriv(double t, const double y[], double dydt[], void *params) {
    (void)t;
    direct *D = (direct *)params;
    size_t n = D->n, n3 = 3 * n;
    const ps_vec3 *x = (const ps_vec3 *)(const void *)y, *v = (const ps_vec3 *)(const void *)(y + n3);
    ps_vec3 *a = (ps_vec3 *)(void *)(dydt + n3);
    memcpy(dydt, y + n3, n3 * sizeof(double));
    memset(D->f, 0, n * sizeof(ps_vec3));
    chain_forces(n, x, D->f, CHAIN_KS, CHAIN_REST, 1.0);
    for (size_t i = 0; i < n; i++) {
        double k = D->im[i], g = k != 0 ? 1 : 0;
        a[i].x = g * 0.0 + k * (D->f[i].x + 0.0 - DRAG_KD * v[i].x);
        a[i].y = g * GRAV + k * (D->f[i].y + 0.0 - DRAG_KD * v[i].y);
        a[i].z = g * 0.0 + k * (D->f[i].z + 0.0 - DRAG_KD * v[i].z);
    }
    return GSL_SUCCESS;
}

static const gsl_odeiv2_step_type *gsl_type(int s) {
    switch (s) {
    case 0: return gsl_odeiv2_step_rk2;
    case 1: return gsl_odeiv2_step_rk4;
    case 2: return gsl_odeiv2_step_rkf45;
    case 3: return gsl_odeiv2_step_rkck;
    default: return gsl_odeiv2_step_rk8pd;
    }
}

/* Runs the library (capacity 64, so its GSL objects are larger than the 6 n used) and
 * the direct driver (allocated for exactly 6 n) side by side; returns the largest
 * |difference| seen over all steps (0 = bit-identical). tol = 0: fixed step. */
#define DIRECT_N 10
static double library_vs_direct(int s, double tol, int steps, double dt) {
    ps_world *w = world_with(gsl_names[s], 64, 1);
    if (!w) return INFINITY;
    chain_scene(w, DIRECT_N);
    if (tol > 0) CHECK_OK(ps_world_set_tolerances(w, tol, tol));
    const size_t n = DIRECT_N, n3 = 3 * n;
    double y[6 * DIRECT_N];
    ps_vec3 f[DIRECT_N];
    memcpy(y, ps_world_positions(w), n3 * sizeof(double));
    memcpy(y + n3, ps_world_velocities(w), n3 * sizeof(double));
    direct D = {n, ps_world_inv_masses(w), f};
    gsl_odeiv2_system sys = {direct_deriv, NULL, 6 * n, &D};
    /* fixed step: a control so loose that it never rejects (the driver always has one) */
    gsl_odeiv2_driver *drv = gsl_odeiv2_driver_alloc_y_new(&sys, gsl_type(s), dt,
                                                           tol > 0 ? tol : 1e300,
                                                           tol > 0 ? tol : 0.0);
    CHECK(drv != NULL, "driver");
    double t = 0, worst = 0;
    for (int k = 0; k < steps && drv; k++) {
        int gs;
        if (tol > 0) {
            /* the library starts every sub-step with a trial step of the whole sub-step */
            gsl_odeiv2_driver_reset_hstart(drv, dt);
            gs = gsl_odeiv2_driver_apply(drv, &t, t + dt, y);
        } else {
            gs = gsl_odeiv2_driver_apply_fixed_step(drv, &t, dt, 1, y);
        }
        CHECK(gs == GSL_SUCCESS, "direct GSL: %s", gsl_strerror(gs));
        CHECK_OK(ps_world_step(w, dt, 0));
        const double *px = (const double *)ps_world_positions(w);
        const double *pv = (const double *)ps_world_velocities(w);
        for (size_t i = 0; i < n3; i++) {
            double e1 = fabs(px[i] - y[i]), e2 = fabs(pv[i] - y[n3 + i]);
            if (e1 > worst || e1 != e1) worst = e1;
            if (e2 > worst || e2 != e2) worst = e2;
        }
    }
    if (drv) gsl_odeiv2_driver_free(drv);
    test_world_free(w);
    return worst;
}

/* Reference: GSL itself on the same ODE. Tolerance 0 (bit-identical): the direct
 * derivative repeats the library's operations in the same order, and the library's
 * larger GSL objects (dimension set per call) must not change a single bit. */
TEST(fixed_step_matches_direct_gsl) {
    for (int s = 0; s < NSTEPPERS; s++) {
        double d = library_vs_direct(s, 0, 200, 0.005);
        CHECK(d == 0, "%s fixed step: library vs direct GSL differ by %.3e", gsl_names[s], d);
    }
}

/* Same reference in adaptive mode: the library's evolve loop over each sub-step must be
 * the driver's loop (trial step = the sub-step, standard y control). Tolerance 0. */
TEST(adaptive_matches_direct_gsl) {
    for (int s = 0; s < NSTEPPERS; s++) {
        double d = library_vs_direct(s, 1e-7, 50, 0.02);
        CHECK(d == 0, "%s adaptive: library vs direct GSL differ by %.3e", gsl_names[s], d);
    }
}

/* ---- adaptive accuracy ------------------------------------------------------------- */

/* Damped oscillator m x'' = -k x - c x', m = 1, k = 4, c = 0.4 (w0 = 2, zeta = 0.1):
 * x = e^(-zeta w0 t) (cos wd t + (zeta w0 / wd) sin wd t), wd = w0 sqrt(1 - zeta^2), from
 * x(0) = 1, v(0) = 0, checked after each of 10 frame steps of 1 s (long frames, so that
 * the tolerance and not the frame limits GSL's steps: at 0.1 s frames rk8pd meets 1e-13
 * with one step per frame and a tighter tolerance changes nothing). Reference: the
 * closed form. The tolerance is per step (D = atol + rtol |y|, |y| <= 2): the global
 * error must stay within 100x the tolerance and fall by >= 20x when the tolerance is
 * 100x tighter (measured: 35x to 105x; the error per unit step is held near tol, so the
 * global error scales like tol^(p/(p+1)) or tol: >= 100^(3/4) ~ 31x for p >= 3). */
static double damped_error(const char *name, double tol) {
    ps_world *w = world_with(name, 4, 1);
    if (!w) return NAN;
    CHECK_OK(ps_world_set_tolerances(w, tol, tol));
    ps_vec3 p = v3(1, 0, 0), v = v3(0, 0, 0);
    CHECK_OK(ps_spawn(w, &p, &v, 1.0, NULL));
    anchor_def k = {4.0};
    CHECK_OK(ps_world_add_system(w, &anchor_class, &k, NULL));
    ps_drag_def dr = ps_drag_def_default();
    dr.kd = 0.4;
    CHECK_OK(ps_add_drag(w, &dr, NULL));
    const double w0 = 2, z = 0.1, wd = w0 * sqrt(1 - z * z);
    double worst = 0;
    for (int i = 1; i <= 10; i++) {
        CHECK_OK(ps_world_step(w, 1.0, 0));
        double t = 1.0 * i;
        double xe = exp(-z * w0 * t) * (cos(wd * t) + z * w0 / wd * sin(wd * t));
        double ve = -exp(-z * w0 * t) * (w0 / wd) * w0 * sin(wd * t);
        double ex = fabs(ps_world_positions(w)[0].x - xe);
        double ev = fabs(ps_world_velocities(w)[0].x - ve);
        if (ex > worst) worst = ex;
        if (ev > worst) worst = ev;
    }
    test_world_free(w);
    return worst;
}

TEST(adaptive_error_follows_tolerance) {
    for (int s = 0; s < NSTEPPERS; s++) {
        double e1 = damped_error(gsl_names[s], 1e-6), e2 = damped_error(gsl_names[s], 1e-8);
        CHECK(e1 <= 100 * 1e-6, "%s: error %.3e at tol 1e-6", gsl_names[s], e1);
        CHECK(e2 <= 100 * 1e-8, "%s: error %.3e at tol 1e-8", gsl_names[s], e2);
        CHECK(e1 >= 20 * e2, "%s: error fell only %.1fx (%.3e -> %.3e) for a 100x tighter tol",
              gsl_names[s], e1 / e2, e1, e2);
    }
}

/* Relative tolerance only (atol = 0), with coordinates that are exactly 0 (x at the
 * start, z throughout: D = 0 there). Reference: linear drag with gravity (VALIDATION.md,
 * Taylor ch. 2): v = vT + (v0 - vT) e^(-t/tau), x = x0 + vT t + (v0 - vT) tau (1 - e^(-t/tau)),
 * tau = m/kd, vT = g tau, from x0 = (0, 10, 0), v0 = (1, 0, 0). Tolerance: |error| <=
 * 100 x rtol x (|value| + 1): the per-step error is held near rtol relative, over ~10
 * internal steps per frame. */
TEST(relative_tolerance_only) {
    for (int s = 0; s < NSTEPPERS; s++) {
        ps_world *w = world_with(gsl_names[s], 4, 1);
        CHECK(w != NULL, "world");
        if (!w) continue;
        CHECK_OK(ps_world_set_tolerances(w, 1e-8, 0));
        ps_vec3 p = v3(0, 10, 0), v = v3(1, 0, 0);
        CHECK_OK(ps_spawn(w, &p, &v, 1.0, NULL));
        ps_gravity_def g = ps_gravity_def_default();
        g.g = v3(0, GRAV, 0);
        CHECK_OK(ps_add_gravity(w, &g, NULL));
        ps_drag_def dr = ps_drag_def_default();
        dr.kd = 0.5;
        CHECK_OK(ps_add_drag(w, &dr, NULL));
        const double tau = 2.0, vty = GRAV * tau;
        double worst = 0;
        for (int i = 1; i <= 10; i++) {
            ps_status st = ps_world_step(w, 0.5, 1);
            CHECK(st == PS_OK, "%s: %s", gsl_names[s], ps_world_last_error(w));
            if (st != PS_OK) break;
            double t = 0.5 * i, e = exp(-t / tau);
            double xe[2] = {tau * (1 - e), 10 + vty * t - vty * tau * (1 - e)};
            double ve[2] = {e, vty - vty * e};
            const ps_vec3 x = ps_world_positions(w)[0], u = ps_world_velocities(w)[0];
            double err[4] = {fabs(x.x - xe[0]) / (fabs(xe[0]) + 1), fabs(x.y - xe[1]) / (fabs(xe[1]) + 1),
                             fabs(u.x - ve[0]) / (fabs(ve[0]) + 1), fabs(u.y - ve[1]) / (fabs(ve[1]) + 1)};
            for (int c = 0; c < 4; c++) worst = err[c] > worst ? err[c] : worst;
            CHECK(x.z == 0 && u.z == 0, "z moved");
        }
        CHECK(worst <= 100 * 1e-8, "%s: relative error %.3e with rtol 1e-8, atol 0", gsl_names[s], worst);
        test_world_free(w);
    }
}

/* Adaptive steps are a function of the state alone: the same run twice, and a run whose
 * world is rebuilt halfway from its state, give the same bits (each sub-step starts with
 * a trial step of h, nothing is remembered between steps). */
TEST(adaptive_is_deterministic) {
    ps_world *a = world_with("gsl:rkf45", 16, 1), *b = world_with("gsl:rkf45", 16, 1);
    CHECK(a && b, "worlds");
    if (!a || !b) { test_world_free(a); test_world_free(b); return; }
    chain_scene(a, 8);
    chain_scene(b, 8);
    CHECK_OK(ps_world_set_tolerances(a, 1e-8, 1e-8));
    CHECK_OK(ps_world_set_tolerances(b, 1e-8, 1e-8));
    for (int k = 0; k < 50; k++) CHECK_OK(ps_world_step(a, 0.02, 0));
    for (int k = 0; k < 25; k++) CHECK_OK(ps_world_step(b, 0.02, 0));
    /* rebuild b's integrator state halfway: switch away and back */
    CHECK_OK(ps_world_set_integrator(b, "verlet"));
    CHECK_OK(ps_world_set_integrator(b, "gsl:rkf45"));
    for (int k = 0; k < 25; k++) CHECK_OK(ps_world_step(b, 0.02, 0));
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "hashes %llx %llx",
          (unsigned long long)ps_world_state_hash(a), (unsigned long long)ps_world_state_hash(b));
    test_world_free(a);
    test_world_free(b);
}

/* ---- capacity and count changes ---------------------------------------------------- */

/* The GSL objects are rebuilt when the capacity grows (reserve) and reused with a
 * smaller dimension when the count falls. Reference: a fresh world holding the same
 * particles, created with exactly their number as capacity, stepped the same way:
 * bit-identical (same operations on the same rows). */
static void copy_scene(ps_world *from, ps_world *to) {
    size_t n = ps_world_count(from);
    for (size_t i = 0; i < n; i++) {
        ps_id id;
        CHECK_OK(ps_spawn(to, &ps_world_positions(from)[i], &ps_world_velocities(from)[i],
                          ps_world_masses(from)[i], &id));
        if (ps_world_inv_masses(from)[i] == 0) CHECK_OK(ps_set_pinned(to, id, 1));
    }
    ps_gravity_def g = ps_gravity_def_default();
    g.g = v3(0, GRAV, 0);
    CHECK_OK(ps_add_gravity(to, &g, NULL));
    ps_drag_def dr = ps_drag_def_default();
    dr.kd = DRAG_KD;
    CHECK_OK(ps_add_drag(to, &dr, NULL));
    chain_def c = {CHAIN_KS, CHAIN_REST, 0, 0};
    CHECK_OK(ps_world_add_system(to, &chain_class, &c, NULL));
}

static void check_against_fresh(ps_world *w, const char *what) {
    ps_world *f = world_with(ps_world_integrator(w), ps_world_count(w), 1);
    CHECK(f != NULL, "fresh world");
    if (!f) return;
    copy_scene(w, f);
    CHECK_OK(ps_world_set_time(f, ps_world_time(w)));
    for (int k = 0; k < 5; k++) {
        CHECK_OK(ps_world_step(w, 0.01, 1));
        CHECK_OK(ps_world_step(f, 0.01, 1));
    }
    CHECK(ps_world_state_hash(w) == ps_world_state_hash(f), "%s: differs from a fresh world "
          "(relative %.3e)", what, state_rel_diff(w, f));
    test_world_free(f);
}

TEST(count_and_capacity_changes) {
    ps_world *w = world_with("gsl:rkck", 4, 1);
    CHECK(w != NULL, "world");
    if (!w) return;
    chain_scene(w, 3);
    check_against_fresh(w, "3 rows, capacity 4");
    /* grow past the capacity: spawn reserves, the GSL objects are rebuilt for it */
    for (int i = 0; i < 20; i++) {
        ps_vec3 p = v3(0.0, -0.1 * (3 + i), 0.001 * i), v = v3(0.01, 0, 0);
        CHECK_OK(ps_spawn(w, &p, &v, CHAIN_M, NULL));
    }
    CHECK(ps_world_capacity(w) >= 23, "capacity %zu", ps_world_capacity(w));
    check_against_fresh(w, "23 rows after growth");
    /* shrink: the same objects, a smaller dimension */
    for (int i = 0; i < 15; i++) CHECK_OK(ps_despawn(w, ps_world_ids(w)[ps_world_count(w) - 1]));
    check_against_fresh(w, "8 rows after despawns");
    CHECK_OK(ps_world_reserve(w, 500));
    check_against_fresh(w, "8 rows, capacity 500");
    /* no particles at all: nothing to integrate, still fine */
    while (ps_world_count(w)) CHECK_OK(ps_despawn(w, ps_world_ids(w)[0]));
    CHECK_OK(ps_world_step(w, 0.01, 1));
    test_world_free(w);
}

/* ---- failures ------------------------------------------------------------------------ */

static ps_world *bad_world(const char *name, int guard, int mode, double t_bad) {
    ps_world *w = world_with(name, 16, 1);
    if (!w) return NULL;
    CHECK_OK(ps_world_set_guard(w, guard));
    chain_scene(w, 6);
    bad_def b = {mode, t_bad};
    CHECK_OK(ps_world_add_system(w, &bad_class, &b, NULL));
    return w;
}

/* A NaN force: GSL_EBADFUNC from the derivative -> PS_ERR_INTEGRATOR naming the
 * particle; nothing changes (exact hash, time, steps), with the guard on and off, in
 * fixed and adaptive mode, with the failure in the first sub-step or in a later one (the
 * earlier sub-steps are undone too). Afterwards the world steps on normally. */
TEST(nonfinite_force_is_refused) {
    for (int guard = 0; guard <= 1; guard++)
        for (int adaptive = 0; adaptive <= 1; adaptive++)
            for (int late = 0; late <= 1; late++) {
                ps_world *w = bad_world("gsl:rkf45", guard, 0, late ? 0.105 : 0.0);
                CHECK(w != NULL, "world");
                if (!w) continue;
                if (adaptive) CHECK_OK(ps_world_set_tolerances(w, 1e-6, 1e-6));
                CHECK_OK(ps_world_set_time(w, 0.1));
                uint64_t h = ps_world_state_hash(w);
                /* late: 4 sub-steps of 0.0025 from t = 0.1; the NaN starts at t >= 0.105 */
                ps_status st = ps_world_step(w, 0.01, late ? 4 : 1);
                CHECK(st == PS_ERR_INTEGRATOR, "guard %d adaptive %d late %d: %s", guard,
                      adaptive, late, ps_status_str(st));
                CHECK(ps_world_state_hash(w) == h, "guard %d adaptive %d late %d: state changed",
                      guard, adaptive, late);
                CHECK(ps_world_time(w) == 0.1 && ps_world_steps(w) == 0, "time/steps changed");
                CHECK(ERROR_SAYS(w, "not finite"), "message: %s",
                      ps_world_last_error(w));
                /* the process lives and the world still works once the cause is gone */
                ps_world_remove_system(w, ps_world_system_at(w, ps_world_system_count(w) - 1));
                CHECK_OK(ps_world_step(w, 0.01, late ? 4 : 1));
                CHECK(ps_world_state_hash(w) != h, "the world did not move after the fix");
                test_world_free(w);
            }
}

/* A force that jumps at random with t: the error estimate never falls under a tight
 * tolerance, the control shrinks the step below the minimum (sub-step x 1e-6) ->
 * PS_ERR_INTEGRATOR, and nothing changes. The minimum stops GSL's own retry loop
 * (which would go on down to one ulp of t: ~460 rejected steps of 6 evaluations from
 * h = 0.005 at t = 0): from h to h x 1e-6 the control cuts by at most 5x per rejection,
 * so at most ~10 rejections, ~70 evaluations; the bound checked is 300. */
TEST(minimum_step_underflow_is_refused) {
    for (int guard = 0; guard <= 1; guard++) {
        ps_world *w = bad_world("gsl:rkck", guard, 1, 0);
        CHECK(w != NULL, "world");
        if (!w) continue;
        CHECK_OK(ps_world_set_tolerances(w, 1e-12, 1e-12));
        uint64_t h = ps_world_state_hash(w);
        bad_evals = 0;
        CHECK_STATUS(ps_world_step(w, 0.01, 2), PS_ERR_INTEGRATOR);
        CHECK(bad_evals > 0 && bad_evals <= 300, "%ld force evaluations before giving up", bad_evals);
        CHECK(ps_world_state_hash(w) == h, "guard %d: state changed", guard);
        CHECK(ps_world_time(w) == 0, "time changed");
        CHECK(ERROR_SAYS(w, "minimum"), "message: %s",
              ps_world_last_error(w));
        /* the same force is harmless in fixed-step mode (bounded, finite) */
        CHECK_OK(ps_world_set_tolerances(w, 0, 0));
        CHECK_OK(ps_world_step(w, 0.01, 2));
        test_world_free(w);
    }
}

/* A force system's own failure keeps its status (not PS_ERR_INTEGRATOR); nothing changes. */
TEST(system_failure_keeps_its_status) {
    ps_world *w = bad_world("gsl:rk8pd", 0, 2, 0.0);
    CHECK(w != NULL, "world");
    if (!w) return;
    uint64_t h = ps_world_state_hash(w);
    CHECK_STATUS(ps_world_step(w, 0.01, 1), PS_ERR_CALLBACK);
    CHECK(ps_world_state_hash(w) == h, "state changed");
    test_world_free(w);
}

/* ---- switching and names ------------------------------------------------------------ */

/* Switching integrator and tolerances between steps. Reference at each stage: a fresh
 * world built from the current state with the target settings, stepped once the same
 * way: bit-identical. */
static void check_one_step_as_fresh(ps_world *w, double rtol, double atol) {
    ps_world *f = world_with(ps_world_integrator(w), 16, 1);
    CHECK(f != NULL, "fresh");
    if (!f) return;
    copy_scene(w, f);
    /* adaptive steps depend on t through rounding (t + h): same time in both */
    CHECK_OK(ps_world_set_time(f, ps_world_time(w)));
    CHECK_OK(ps_world_set_tolerances(f, rtol, atol));
    CHECK_OK(ps_world_set_tolerances(w, rtol, atol));
    CHECK_OK(ps_world_step(w, 0.01, 1));
    CHECK_OK(ps_world_step(f, 0.01, 1));
    CHECK(ps_world_state_hash(w) == ps_world_state_hash(f), "%s (rtol %g atol %g): differs "
          "from a fresh world", ps_world_integrator(w), rtol, atol);
    test_world_free(f);
}

TEST(switching_between_steps) {
    ps_world *w = world_with("verlet", 16, 1);
    CHECK(w != NULL, "world");
    if (!w) return;
    chain_scene(w, 8);
    CHECK_OK(ps_world_step(w, 0.01, 1));
    static const char *const seq[] = {"gsl:rkf45", "gsl:rkf45", "gsl:rk8pd", "rk4", "gsl:rk2",
                                      "gsl:rk4", "gsl:rk4"};
    static const double tol[] = {0, 1e-6, 1e-9, 0, 1e-5, 0, 1e-7};
    for (size_t i = 0; i < sizeof seq / sizeof seq[0]; i++) {
        CHECK_OK(ps_world_set_integrator(w, seq[i]));
        CHECK(strcmp(ps_world_integrator(w), seq[i]) == 0, "integrator %s", ps_world_integrator(w));
        check_one_step_as_fresh(w, tol[i], tol[i] / 10);
    }
    /* refused names leave the integrator as it was */
    CHECK_STATUS(ps_world_set_integrator(w, "gsl:nope"), PS_ERR_NOT_FOUND);
    CHECK_STATUS(ps_world_set_integrator(w, "gsl:msadams"), PS_ERR_UNSUPPORTED);
    CHECK(ERROR_SAYS(w, "msadams"), "message: %s", ps_world_last_error(w));
    CHECK(strcmp(ps_world_integrator(w), "gsl:rk4") == 0, "integrator %s", ps_world_integrator(w));
    CHECK_OK(ps_world_step(w, 0.01, 1));
    test_world_free(w);
}

/* Worlds created with a GSL integrator and rtol/atol in the def; arena worlds refuse
 * GSL (it allocates through its own malloc). */
TEST(creation_and_arena) {
    for (int s = 0; s < NSTEPPERS; s++) {
        ps_world_def d = ps_world_def_default();
        d.integrator = gsl_names[s];
        d.rtol = 1e-6;
        d.atol = 1e-9;
        ps_world *w = test_world(&d);
        CHECK(w != NULL, "create with %s", gsl_names[s]);
        if (!w) continue;
        CHECK(strcmp(ps_world_integrator(w), gsl_names[s]) == 0, "name %s", ps_world_integrator(w));
        chain_scene(w, 4);
        CHECK_OK(ps_world_step(w, 0.01, 2));
        test_world_free(w);
    }
    static unsigned char buf[1 << 16] __attribute__((aligned(64)));
    ps_world_def d = ps_world_def_default();
    d.capacity = 16;
    d.integrator = "gsl:rk4";
    ps_world *w = NULL;
    CHECK_STATUS(ps_world_init(buf, sizeof buf, &d, &w), PS_ERR_UNSUPPORTED);
    d.integrator = "verlet";
    CHECK_OK(ps_world_init(buf, sizeof buf, &d, &w));
    if (w) {
        CHECK_STATUS(ps_world_set_integrator(w, "gsl:rk4"), PS_ERR_UNSUPPORTED);
        CHECK(ERROR_SAYS(w, "arena"), "message: %s", ps_world_last_error(w));
        CHECK(strcmp(ps_world_integrator(w), "verlet") == 0, "integrator %s", ps_world_integrator(w));
        ps_world_destroy(w);
    }
}

int main(void) {
    RUN(rk4_equals_builtin_rk4_at_half_step);
    RUN(fixed_step_orders);
    RUN(fixed_step_matches_direct_gsl);
    RUN(adaptive_matches_direct_gsl);
    RUN(adaptive_error_follows_tolerance);
    RUN(relative_tolerance_only);
    RUN(adaptive_is_deterministic);
    RUN(count_and_capacity_changes);
    RUN(nonfinite_force_is_refused);
    RUN(minimum_step_underflow_is_refused);
    RUN(system_failure_keeps_its_status);
    RUN(switching_between_steps);
    RUN(creation_and_arena);
    END();
}

#else /* no usable GSL in this build: every gsl:* name is refused, with the way out */

#if defined(PS_WITH_GSL) && defined(PS_FLOAT)
#define HOW "PRECISION=double" /* GSL is double only; the float build does no double math */
#elif defined(PS_WITH_GSL)
#define HOW "arena" /* no-heap build: GSL allocates through its own malloc */
#else
#define HOW "GSL=1"
#endif

/* Reference: the API contract (API.md, issue 5): PS_ERR_UNSUPPORTED, a message saying
 * how to build with GSL, and the world unchanged (still its old integrator). */
TEST(gsl_names_unsupported) {
    ps_world_def d = ps_world_def_default();
    ps_world *w = test_world(&d);
    CHECK(w != NULL, "world");
    if (!w) return;
    for (int s = 0; s < NSTEPPERS; s++) {
        CHECK_STATUS(ps_world_set_integrator(w, gsl_names[s]), PS_ERR_UNSUPPORTED);
        CHECK(ERROR_SAYS(w, HOW), "%s: message '%s' lacks '%s'",
              gsl_names[s], ps_world_last_error(w), HOW);
        CHECK(strcmp(ps_world_integrator(w), "verlet") == 0, "integrator %s", ps_world_integrator(w));
    }
    test_world_free(w);
    for (int s = 0; s < NSTEPPERS; s++) {
        ps_world_def g = ps_world_def_default();
        g.integrator = gsl_names[s];
        ps_world *x = test_world(&g);
        CHECK(x == NULL, "a world was created with %s", gsl_names[s]);
        if (x) test_world_free(x);
    }
    printf("test_gsl: GSL integrators are not in this build; checked that every gsl:* name "
           "gives PS_ERR_UNSUPPORTED (\"%s\")\n", HOW);
}

int main(void) {
    RUN(gsl_names_unsupported);
    END();
}

#endif
