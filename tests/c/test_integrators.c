/* The four built-in integrators against physics from outside the project
 * (../shared/VALIDATION.md):
 *   - linear drag / wind projectile: the closed form of m dv/dt = m g - kd (v - w)
 *     (Taylor, Classical Mechanics, ch. 2);
 *   - convergence order by halving dt on a damped, driven oscillator with a closed form
 *     (position-, velocity- and time-dependent forces at once);
 *   - harmonic-oscillator per-step identities (Hairer, Lubich & Wanner, Geometric
 *     Numerical Integration): explicit Euler, symplectic Euler, velocity Verlet, RK4;
 *   - energy conservation of Verlet under gravity alone;
 *   - the chunked and full paths, sub-steps and determinism (exact or round-off).
 * The spring, the drive and the probes are user plugins (ps_system_class) written here,
 * so these tests also exercise the plugin interface. */
#include <stdint.h>
#include "check.h"

#ifdef PS_FLOAT
#define EPS 5.96e-8 /* float unit round-off */
#else
#define EPS 1.11e-16 /* double unit round-off */
#endif

static const char *const integrators[] = {"euler", "symplectic_euler", "verlet", "rk4"};

static ps_world *new_world(const char *integrator, size_t capacity) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = capacity;
    return test_world(&d);
}

/* ---- user plugins ---------------------------------------------------------------- */

static ps_status ok_validate(const void *def, char *msg, size_t n) {
    (void)def; (void)msg; (void)n;
    return PS_OK;
}

/* Linear spring to the origin, F = -k x (local: row i depends on row i only). */
typedef struct spring_def { ps_real k; } spring_def;
static ps_status spring_validate(const void *def, char *msg, size_t n) {
    const spring_def *d = (const spring_def *)def;
    if (!(d->k >= 0)) {
        snprintf(msg, n, "k must be >= 0");
        return PS_ERR_INVALID_ARG;
    }
    return PS_OK;
}
static ps_status spring_apply(ps_system *s, const ps_eval *e) {
    const spring_def *d = (const spring_def *)ps_system_params(s);
    const ps_real k = e->weight * d->k;
    for (size_t i = 0; i < e->n; i++) {
        if (!(e->groups[i] & e->group)) continue;
        e->f[i].x -= k * e->x[i].x;
        e->f[i].y -= k * e->x[i].y;
        e->f[i].z -= k * e->x[i].z;
    }
    return PS_OK;
}
static const ps_system_class spring_class = {
    .name = "test_spring", .phase = PS_PHASE_FORCE, .flags = PS_SYSTEM_LOCAL,
    .params_size = sizeof(spring_def), .validate = spring_validate, .apply = spring_apply};

/* Time-dependent drive along x, F = A cos(W t) (local). */
typedef struct drive_def { ps_real A, W; } drive_def;
static ps_status drive_apply(ps_system *s, const ps_eval *e) {
    const drive_def *d = (const drive_def *)ps_system_params(s);
    const ps_real f = (ps_real)((double)e->weight * d->A * cos((double)d->W * (double)e->t));
    for (size_t i = 0; i < e->n; i++)
        if (e->groups[i] & e->group) e->f[i].x += f;
    return PS_OK;
}
static const ps_system_class drive_class = {
    .name = "test_drive", .phase = PS_PHASE_FORCE, .flags = PS_SYSTEM_LOCAL,
    .params_size = sizeof(drive_def), .validate = ok_validate, .apply = drive_apply};

/* Probes that add nothing and record how they were called: a local one (the world may
 * chunk) and a non-local one (its presence makes the world advance all rows at once). */
static struct { long calls; size_t max_n, min_n; int saw_full, bad_rows; size_t count; } probe;
static void probe_reset(size_t count) {
    memset(&probe, 0, sizeof probe);
    probe.min_n = (size_t)-1;
    probe.count = count;
}
static ps_status probe_apply(ps_system *s, const ps_eval *e) {
    (void)s;
    probe.calls++;
    if (e->n > probe.max_n) probe.max_n = e->n;
    if (e->n < probe.min_n) probe.min_n = e->n;
    if (e->full) probe.saw_full = 1;
    if (e->row0 + e->n > probe.count || (e->full && (e->row0 != 0 || e->n != probe.count)))
        probe.bad_rows = 1;
    return PS_OK;
}
static const ps_system_class probe_local = {
    .name = "test_probe_local", .phase = PS_PHASE_FORCE, .flags = PS_SYSTEM_LOCAL,
    .validate = ok_validate, .apply = probe_apply};
static const ps_system_class probe_full = {
    .name = "test_probe_full", .phase = PS_PHASE_FORCE, .flags = 0,
    .validate = ok_validate, .apply = probe_apply};

static double vnorm2(ps_vec3 a) {
    return (double)a.x * a.x + (double)a.y * a.y + (double)a.z * a.z;
}

/* ---- linear drag and wind: closed form --------------------------------------------
 * m dv/dt = m g - kd v + k (w - v) = m g + k w - c v, c = kd + k, so with tau = m / c
 * and vT = (k w) / c + g tau:
 *   v(t) = vT + (v0 - vT) e^(-t/tau),  x(t) = x0 + vT t + (v0 - vT) tau (1 - e^(-t/tau)).
 * RK4 with dt = 0.01 and tau >= 2 (4 for the ones with gravity): its global error is about T (dt/tau)^4 |v| / 120, below
 * 1e-11 of the magnitudes (observed 3e-11 at most), so the tolerance is 1e-10 relative
 * (VALIDATION.md asks ~1e-10). Float: 300 steps of ~5 roundings each at 6e-8 could reach
 * 1e-4; the observed error is at most 5e-6, so 2e-5 relative. */
#ifdef PS_FLOAT
#define CLOSED_TOL 2e-5
#else
#define CLOSED_TOL 1e-10
#endif

typedef struct drag_case {
    const char *what;
    double m, kd, k;
    ps_vec3 w, g;
} drag_case;

static void closed_form(const drag_case *c, ps_vec3 x0, ps_vec3 v0, double t, double *x, double *v) {
    double cc = c->kd + c->k, tau = c->m / cc, e = exp(-t / tau);
    double w[3] = {c->w.x, c->w.y, c->w.z}, g[3] = {c->g.x, c->g.y, c->g.z};
    double xs[3] = {x0.x, x0.y, x0.z}, vs[3] = {v0.x, v0.y, v0.z};
    for (int j = 0; j < 3; j++) {
        double vT = c->k * w[j] / cc + g[j] * tau;
        v[j] = vT + (vs[j] - vT) * e;
        x[j] = xs[j] + vT * t + (vs[j] - vT) * tau * (1 - e);
    }
}

TEST(drag_and_wind_closed_form_rk4) {
    const drag_case cases[] = {
        {"gravity + drag", 2, 0.5, 0, {0, 0, 0}, {0, -9.81, 0}},
        {"gravity + wind", 2, 0, 0.5, {3, 0, 1}, {0, -9.81, 0}},
        {"gravity + drag + wind", 3, 0.25, 0.5, {-2, 1, 4}, {0.5, -9.81, 0}},
        {"wind alone", 3, 0, 1.5, {5, -1, 0.5}, {0, 0, 0}},
    };
    for (size_t ci = 0; ci < sizeof cases / sizeof cases[0]; ci++)
        for (int path = 0; path < 3; path++) {
            const drag_case *c = &cases[ci];
            ps_world *w = new_world("rk4", 16);
            CHECK(w != NULL, "world");
            if (!w) return;
            ps_vec3 x0[3] = {v3(1, 2, 3), v3(-4, 0, 0.5), v3(0, 100, -7)};
            ps_vec3 vel0[3] = {v3(10, 20, -3), v3(0, 0, 0), v3(-5, 1, 12)};
            ps_real m[3] = {(ps_real)c->m, (ps_real)c->m, (ps_real)c->m};
            CHECK_OK(ps_spawn_batch(w, 3, x0, vel0, m, NULL, NULL));
            ps_system *s[3];
            int ns = 0;
            ps_gravity_def gd = ps_gravity_def_default();
            gd.g = c->g;
            CHECK_OK(ps_add_gravity(w, &gd, &s[ns++]));
            if (c->kd > 0) {
                ps_drag_def dd = ps_drag_def_default();
                dd.kd = (ps_real)c->kd;
                CHECK_OK(ps_add_drag(w, &dd, &s[ns++]));
            }
            if (c->k > 0) {
                ps_wind_def wd = ps_wind_def_default();
                wd.velocity = c->w;
                wd.k = (ps_real)c->k;
                CHECK_OK(ps_add_wind(w, &wd, &s[ns++]));
            }
            /* path 0: folded coefficients; 1: each system's apply (group 1); 2: full path */
            if (path == 1)
                for (int i = 0; i < ns; i++) ps_system_set_group(s[i], 1u);
            if (path == 2) CHECK_OK(ps_world_add_system(w, &probe_full, NULL, NULL));
            double worst = 0;
            const double dt = 0.01;
            for (int n = 1; n <= 300; n++) {
                CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
                for (int i = 0; i < 3; i++) {
                    double x[3], v[3];
                    closed_form(c, x0[i], vel0[i], n * dt, x, v);
                    const ps_real *px = (const ps_real *)&ps_world_positions(w)[i];
                    const ps_real *pv = (const ps_real *)&ps_world_velocities(w)[i];
                    for (int j = 0; j < 3; j++) {
                        double ex = fabs(px[j] - x[j]) / (1 + fabs(x[j]));
                        double ev = fabs(pv[j] - v[j]) / (1 + fabs(v[j]));
                        if (ex > worst) worst = ex;
                        if (ev > worst) worst = ev;
                    }
                }
            }
            CHECK(worst <= CLOSED_TOL, "%s, path %d: worst relative error %.3e > %.1e", c->what,
                  path, worst, CLOSED_TOL);
            test_world_free(w);
        }
}

/* ---- convergence order --------------------------------------------------------------
 * m x'' = -ks x - c x' + F0 + A cos(W t) e_x with c = kd + kw (drag and wind), F0 = m g +
 * kw w: a damped, driven oscillator, per component. Closed form: x = x_eq + x_p + y with
 * x_eq = F0 / ks, the steady response x_p = Re(Z e^(iWt)), Z = (A/m) / (w0^2 - W^2 +
 * 2 i gam W), and the underdamped transient y = e^(-gam t)(y0 cos(wd t) + (y0' + gam y0)
 * / wd sin(wd t)), w0^2 = ks/m, gam = c/(2m), wd = sqrt(w0^2 - gam^2).
 * The error E (max over the run to T = 8) is measured at dt and dt/2: p = log2(E(dt) /
 * E(dt/2)) must be within 0.1 of 1, 1, 2, 4. The dt are small enough for the leading
 * error term to dominate (observed p: 1.008, 1.0003, 2.007, 4.017 in double) and large
 * enough for round-off to stay far below the error: in float the errors must stay above
 * ~1e-4 (round-off reaches ~1e-5 over a run), hence fewer Euler and Verlet steps there
 * (observed 1.032, 1.002, 2.005, 4.022). */
typedef struct osc {
    double m, ks, kd, kw, A, W;
    double wv[3], g[3];
} osc;
static const osc OSC = {2, 8, 0.3, 0.5, 3, 1.3, {1, 0, -2}, {0, -9.81, 0}};

static void osc_exact(const osc *o, const double x0[3], const double v0[3], double t, double x[3],
                      double v[3]) {
    double c = o->kd + o->kw, w02 = o->ks / o->m, gam = c / (2 * o->m), wd = sqrt(w02 - gam * gam);
    /* Z = (A/m) / (a + i b) */
    double a = w02 - o->W * o->W, b = 2 * gam * o->W, den = a * a + b * b;
    double zr = (o->A / o->m) * a / den, zi = -(o->A / o->m) * b / den;
    for (int j = 0; j < 3; j++) {
        double F0 = o->m * o->g[j] + o->kw * o->wv[j], xeq = F0 / o->ks;
        double pr = 0, pi = 0; /* x_p(0), x_p'(0) and at t */
        double xp = 0, vp = 0;
        if (j == 0) {
            pr = zr;
            pi = -o->W * zi; /* Re(i W Z) = -W Im Z */
            xp = zr * cos(o->W * t) - zi * sin(o->W * t);
            vp = -o->W * (zr * sin(o->W * t) + zi * cos(o->W * t));
        }
        double y0 = x0[j] - xeq - pr, yd0 = v0[j] - pi;
        double e = exp(-gam * t), cs = cos(wd * t), sn = sin(wd * t);
        double y = e * (y0 * cs + (yd0 + gam * y0) / wd * sn);
        double yd = e * (yd0 * cs - (gam * yd0 + w02 * y0) / wd * sn);
        x[j] = xeq + xp + y;
        v[j] = vp + yd;
    }
}

static const double OSC_X0[3][3] = {{1, 2, 3}, {-0.5, 0, 4}, {2, -3, -1}};
static const double OSC_V0[3][3] = {{0, 1, -2}, {3, 0.5, 0}, {-1, -1, 1}};

static ps_world *osc_world(const char *integ, int extra_full) {
    ps_world *w = new_world(integ, 16);
    if (!w) return NULL;
    for (int i = 0; i < 3; i++) {
        ps_vec3 p = v3(OSC_X0[i][0], OSC_X0[i][1], OSC_X0[i][2]);
        ps_vec3 v = v3(OSC_V0[i][0], OSC_V0[i][1], OSC_V0[i][2]);
        CHECK_OK(ps_spawn(w, &p, &v, (ps_real)OSC.m, NULL));
    }
    spring_def sd = {(ps_real)OSC.ks};
    drive_def dv = {(ps_real)OSC.A, (ps_real)OSC.W};
    ps_gravity_def gd = ps_gravity_def_default();
    gd.g = v3(OSC.g[0], OSC.g[1], OSC.g[2]);
    ps_drag_def dd = ps_drag_def_default();
    dd.kd = (ps_real)OSC.kd;
    ps_wind_def wd = ps_wind_def_default();
    wd.velocity = v3(OSC.wv[0], OSC.wv[1], OSC.wv[2]);
    wd.k = (ps_real)OSC.kw;
    CHECK_OK(ps_world_add_system(w, &spring_class, &sd, NULL));
    CHECK_OK(ps_world_add_system(w, &drive_class, &dv, NULL));
    CHECK_OK(ps_add_gravity(w, &gd, NULL));
    CHECK_OK(ps_add_drag(w, &dd, NULL));
    CHECK_OK(ps_add_wind(w, &wd, NULL));
    if (extra_full) CHECK_OK(ps_world_add_system(w, &probe_full, NULL, NULL));
    return w;
}

/* Max error over particles, components of x and v, and the steps of a run of n steps
 * to T (the maximum over the trajectory is a smoother measure than the error at T alone,
 * whose leading coefficient oscillates in time and can pass near zero). */
static double osc_error(const char *integ, int n, double T, int full) {
    ps_world *w = osc_world(integ, full);
    if (!w) return -1;
    double err = 0;
    for (int s = 0; s < n; s++) {
        if (ps_world_step(w, (ps_real)(T / n), 1) != PS_OK) {
            test_world_free(w);
            return -1;
        }
        double tt = ps_world_time(w);
        for (int i = 0; i < 3; i++) {
            double x[3], v[3];
            osc_exact(&OSC, OSC_X0[i], OSC_V0[i], tt, x, v);
            const ps_real *px = (const ps_real *)&ps_world_positions(w)[i];
            const ps_real *pv = (const ps_real *)&ps_world_velocities(w)[i];
            for (int j = 0; j < 3; j++) {
                if (fabs(px[j] - x[j]) > err) err = fabs(px[j] - x[j]);
                if (fabs(pv[j] - v[j]) > err) err = fabs(pv[j] - v[j]);
            }
        }
    }
    test_world_free(w);
    return err;
}

TEST(convergence_orders) {
    const double order[4] = {1, 1, 2, 4};
#ifdef PS_FLOAT
    const int steps[4] = {1000, 1000, 200, 64};
#else
    const int steps[4] = {4000, 4000, 400, 64};
#endif
    const double T = 8;
    for (int k = 0; k < 4; k++)
        for (int full = 0; full <= 1; full++) {
            double e1 = osc_error(integrators[k], steps[k], T, full);
            double e2 = osc_error(integrators[k], 2 * steps[k], T, full);
            CHECK(e1 > 0 && e2 > 0, "errors %g %g", e1, e2);
            double p = log(e1 / e2) / log(2.0);
            CHECK(fabs(p - order[k]) <= 0.1, "%s (full=%d): observed order %.3f, want %g (errors %.3e, %.3e)",
                  integrators[k], full, p, order[k], e1, e2);
        }
}

/* ---- harmonic oscillator per-step identities ---------------------------------------
 * m = 1, F = -ks x, w^2 = ks = 4, y = w h. E = w^2 |x|^2 + |v|^2 (twice the energy).
 * These are exact identities of the methods in exact arithmetic, so each step must
 * satisfy them to round-off: 1e-12 relative in double (a step is ~10 roundings of 1e-16;
 * the modified energies over 1000 steps drift by a random walk of them, ~1e-14). Float:
 * 2e-6 per step, 2e-5 over the runs, and y = 0.5 instead of 0.3 so that the RK4 factor
 * (1 - y^6/72 + ...) differs from 1 by far more than float round-off. */
#ifdef PS_FLOAT
#define HO_Y 0.5
#define HO_STEP_TOL 2e-6
#define HO_RUN_TOL 2e-5
#else
#define HO_Y 0.3
#define HO_STEP_TOL 1e-12
#define HO_RUN_TOL 1e-12
#endif

static ps_world *ho_world(const char *integ) {
    ps_world *w = new_world(integ, 16);
    if (!w) return NULL;
    ps_vec3 p[3] = {v3(1, 0, 0), v3(0.3, -2, 0.5), v3(-1, 1, 2)};
    ps_vec3 v[3] = {v3(0, 1, 0), v3(2, 0, -1), v3(0, 0, 0)};
    CHECK_OK(ps_spawn_batch(w, 3, p, v, NULL, NULL, NULL));
    spring_def sd = {4};
    CHECK_OK(ps_world_add_system(w, &spring_class, &sd, NULL));
    return w;
}

/* coef_x w^2 |x|^2 + coef_xv w^2 h x.v + coef_v |v|^2 of row i */
static double ho_form(ps_world *w, int i, double cx, double cxv, double cv, double h) {
    ps_vec3 x = ps_world_positions(w)[i], v = ps_world_velocities(w)[i];
    double xv = (double)x.x * v.x + (double)x.y * v.y + (double)x.z * v.z;
    return cx * 4 * vnorm2(x) + cxv * 4 * h * xv + cv * vnorm2(v);
}

TEST(ho_explicit_euler_energy_factor) {
    const double h = HO_Y / 2, factor = 1 + HO_Y * HO_Y;
    ps_world *w = ho_world("euler");
    CHECK(w != NULL, "world");
    if (!w) return;
    double worst = 0;
    for (int s = 0; s < 100; s++) {
        double e0[3];
        for (int i = 0; i < 3; i++) e0[i] = ho_form(w, i, 1, 0, 1, h);
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        for (int i = 0; i < 3; i++) {
            double r = fabs(ho_form(w, i, 1, 0, 1, h) / (e0[i] * factor) - 1);
            if (r > worst) worst = r;
        }
    }
    CHECK(worst <= HO_STEP_TOL, "E_n+1 / E_n = 1 + w^2 h^2: worst deviation %.3e", worst);
    test_world_free(w);
}

TEST(ho_rk4_energy_factor) {
    const double y = HO_Y, h = y / 2;
    const double factor = 1 - pow(y, 6) / 72 + pow(y, 8) / 576;
    ps_world *w = ho_world("rk4");
    CHECK(w != NULL, "world");
    if (!w) return;
    double worst = 0;
    for (int s = 0; s < 100; s++) {
        double e0[3];
        for (int i = 0; i < 3; i++) e0[i] = ho_form(w, i, 1, 0, 1, h);
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        for (int i = 0; i < 3; i++) {
            double r = fabs(ho_form(w, i, 1, 0, 1, h) / (e0[i] * factor) - 1);
            if (r > worst) worst = r;
        }
    }
    CHECK(worst <= HO_STEP_TOL, "E_n+1 / E_n = 1 - y^6/72 + y^8/576: worst deviation %.3e", worst);
    test_world_free(w);
}

/* Velocity Verlet conserves w^2 |x|^2 + |v|^2 / (1 - w^2 h^2 / 4) exactly. */
TEST(ho_verlet_modified_energy) {
    const double y = HO_Y, h = y / 2;
    ps_world *w = ho_world("verlet");
    CHECK(w != NULL, "world");
    if (!w) return;
    double q0[3], worst = 0, plain = 0;
    for (int i = 0; i < 3; i++) q0[i] = ho_form(w, i, 1, 0, 1 / (1 - y * y / 4), h);
    for (int s = 0; s < 1000; s++) {
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        for (int i = 0; i < 3; i++) {
            double r = fabs(ho_form(w, i, 1, 0, 1 / (1 - y * y / 4), h) / q0[i] - 1);
            double p = fabs(ho_form(w, i, 1, 0, 1, h) / q0[i] - 1);
            if (r > worst) worst = r;
            if (p > plain) plain = p;
        }
    }
    CHECK(worst <= HO_RUN_TOL, "modified energy: worst deviation %.3e over 1000 steps", worst);
    CHECK(plain > 100 * HO_RUN_TOL, "the plain energy is not conserved (%.3e): the check can fail",
          plain);
    test_world_free(w);
}

/* Symplectic Euler (v first, then x with the new v) conserves the modified energy
 * w^2 |x|^2 - w^2 h x.v + |v|^2 exactly (M^T Q M = Q for its step matrix M), so the
 * plain energy stays within O(h) of its start over 10000 steps and does not drift. */
TEST(ho_symplectic_euler_bounded) {
    const double y = HO_Y, h = y / 2;
    ps_world *w = ho_world("symplectic_euler");
    CHECK(w != NULL, "world");
    if (!w) return;
    double q0[3], e0[3], worst = 0, spread = 0;
    for (int i = 0; i < 3; i++) {
        q0[i] = ho_form(w, i, 1, -1, 1, h);
        e0[i] = ho_form(w, i, 1, 0, 1, h);
    }
    for (int s = 0; s < 10000; s++) {
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        for (int i = 0; i < 3; i++) {
            double r = fabs(ho_form(w, i, 1, -1, 1, h) / q0[i] - 1);
            double e = fabs(ho_form(w, i, 1, 0, 1, h) / e0[i] - 1);
            if (r > worst) worst = r;
            if (e > spread) spread = e;
        }
    }
#ifdef PS_FLOAT
    CHECK(worst <= 5e-5, "modified energy: worst deviation %.3e over 10000 float steps", worst);
#else
    CHECK(worst <= 1e-11, "modified energy: worst deviation %.3e over 10000 steps", worst);
#endif
    /* E - Q = w^2 h x.v and |w^2 h x.v| <= (y/2) E (2 w |x||v| <= E), so E/Q stays in
     * [1/(1 + y/2), 1/(1 - y/2)] and E/E0 within y/(1 - y/2) of 1, forever */
    CHECK(spread <= y / (1 - y / 2), "plain energy stays within O(h): spread %.3e", spread);
    test_world_free(w);
}

/* ---- energy under gravity alone ------------------------------------------------------
 * Velocity Verlet is exact for a constant acceleration (x is quadratic in t, v linear),
 * so KE + PE = sum m |v|^2 / 2 - m g.x is conserved up to round-off: 1e-12 of the
 * largest term over 2000 steps in double (each step rounds x and v by ~1e-16 relative),
 * 5e-5 in float (observed 6e-6: positions near 100 round at 4e-6 each step). Explicit
 * Euler on the same scene gains exactly m |g|^2 h^2 / 2 per particle and sub-step h
 * (from v' = v + h g, x' = x + h v); checked to 1e-8 of the gain in double, 2e-2 in
 * float (the float round-off drift seen by the Verlet run is ~1% of the gain). */
TEST(energy_under_gravity) {
    for (int integ = 0; integ < 2; integ++) {
        ps_world *w = new_world(integ ? "euler" : "verlet", 16);
        CHECK(w != NULL, "world");
        if (!w) return;
        ps_vec3 p[4] = {v3(0, 100, 0), v3(3, 50, -2), v3(-10, 0, 1), v3(1, 1, 1)};
        ps_vec3 v[4] = {v3(5, 30, 0), v3(0, 0, 0), v3(-2, 10, 3), v3(1, -1, 0.5)};
        ps_real m[4] = {1, 2.5, 0.5, 3};
        CHECK_OK(ps_spawn_batch(w, 4, p, v, m, NULL, NULL));
        ps_gravity_def g = ps_gravity_def_default();
        g.g = v3(0.25, -9.81, 0);
        CHECK_OK(ps_add_gravity(w, &g, NULL));
        const double g2 = vnorm2(g.g), M = 1 + 2.5 + 0.5 + 3, dt = 0.02;
        double e0 = ps_world_kinetic_energy(w) + ps_world_potential_energy(w), worst = 0, scale = 0;
        double gain = 0;
        for (int s = 0; s < 500; s++) {
            int sub = (s % 3) + 1;
            CHECK_OK(ps_world_step(w, (ps_real)dt, sub));
            double h = (double)((ps_real)dt / (ps_real)sub);
            gain += sub * 0.5 * M * g2 * h * h;
            double ke = ps_world_kinetic_energy(w), pe = ps_world_potential_energy(w);
            if (fabs(ke + pe - e0) > worst) worst = fabs(ke + pe - e0);
            if (fabs(ke) + fabs(pe) > scale) scale = fabs(ke) + fabs(pe);
        }
        double e1 = ps_world_kinetic_energy(w) + ps_world_potential_energy(w);
#ifdef PS_FLOAT
        const double tol = 5e-5, gain_tol = 2e-2;
#else
        const double tol = 1e-12, gain_tol = 1e-8;
#endif
        if (integ == 0) {
            CHECK(worst <= tol * scale, "verlet: energy drift %.3e of %.3e", worst, scale);
        } else {
            CHECK_REL(e1 - e0, gain, gain_tol, "euler: energy gain m g^2 h^2 / 2 per sub-step");
        }
        test_world_free(w);
    }
}

/* ---- chunked path = full path ----------------------------------------------------------
 * With every force local the world advances PS_CHUNK rows at a time (src/core/internal.h:
 * 256, 64 in the no-heap build); a non-local system makes it advance all rows at once.
 * 1000 rows = 3 full chunks of 256 and a partial one (15 of 64 and a partial one).
 * The per-row arithmetic is the same on both paths, so the states agree to round-off
 * (in fact bitwise); the probes show that each path was really taken. */
#ifdef PS_NO_HEAP
#define TEST_CHUNK 64
#else
#define TEST_CHUNK 256
#endif
TEST(chunked_equals_full) {
    enum { N = 1000 };
    const long nchunks = (N + TEST_CHUNK - 1) / TEST_CHUNK;
    for (int k = 0; k < 4; k++) {
        ps_world *a = new_world(integrators[k], N), *b = new_world(integrators[k], N);
        CHECK(a && b, "worlds");
        if (!a || !b) return;
        ps_world *ws[2] = {a, b};
        for (int j = 0; j < 2; j++) {
            ps_world *w = ws[j];
            static ps_vec3 p[N], v[N];
            static ps_real m[N];
            static uint32_t g[N];
            for (int i = 0; i < N; i++) {
                p[i] = v3(i % 17 - 8, (i * 7) % 13, (i % 5) * 0.5);
                v[i] = v3((i % 3) - 1, 0.5 * (i % 4), -(i % 7) * 0.25);
                m[i] = (ps_real)(0.5 + (i % 9) * 0.25);
                g[i] = (i % 4 == 0) ? 2u : 1u;
            }
            CHECK_OK(ps_spawn_batch(w, N, p, v, m, g, NULL));
            spring_def sd = {3};
            drive_def dv = {2, 1.7};
            ps_gravity_def gd = ps_gravity_def_default();
            ps_drag_def dd = ps_drag_def_default();
            ps_wind_def wd = ps_wind_def_default();
            ps_system *sp;
            CHECK_OK(ps_world_add_system(w, &spring_class, &sd, &sp));
            ps_system_set_group(sp, 1u); /* rows in group 2 have no spring */
            CHECK_OK(ps_world_add_system(w, &drive_class, &dv, NULL));
            CHECK_OK(ps_add_gravity(w, &gd, NULL));
            CHECK_OK(ps_add_drag(w, &dd, NULL));
            CHECK_OK(ps_add_wind(w, &wd, NULL));
            CHECK_OK(ps_world_add_system(w, j == 0 ? &probe_local : &probe_full, NULL, NULL));
        }
        /* the call counts are those of the paths alone (guard off) */
        CHECK_OK(ps_world_set_guard(a, 0));
        CHECK_OK(ps_world_set_guard(b, 0));
        probe_reset(N);
        for (int s = 0; s < 10; s++) CHECK_OK(ps_world_step(a, (ps_real)0.01, 1));
        CHECK(probe.max_n == TEST_CHUNK && !probe.saw_full && !probe.bad_rows &&
              probe.min_n == N % TEST_CHUNK,
              "%s: chunked (max n %zu, min n %zu)", integrators[k], probe.max_n, probe.min_n);
        long chunk_calls = probe.calls;
        probe_reset(N);
        for (int s = 0; s < 10; s++) CHECK_OK(ps_world_step(b, (ps_real)0.01, 1));
        CHECK(probe.min_n == N && probe.saw_full && !probe.bad_rows, "%s: full path", integrators[k]);
        CHECK(chunk_calls == nchunks * probe.calls, "%s: %ld chunks per evaluation (%ld vs %ld)",
              integrators[k], nchunks, chunk_calls, probe.calls);
        double worst = 0;
        for (int i = 0; i < N; i++) {
            ps_vec3 xa = ps_world_positions(a)[i], xb = ps_world_positions(b)[i];
            ps_vec3 va = ps_world_velocities(a)[i], vb = ps_world_velocities(b)[i];
            double d[6] = {xa.x - xb.x, xa.y - xb.y, xa.z - xb.z, va.x - vb.x, va.y - vb.y, va.z - vb.z};
            double s = 1 + sqrt(vnorm2(xa)) + sqrt(vnorm2(va));
            for (int c = 0; c < 6; c++)
                if (fabs(d[c]) / s > worst) worst = fabs(d[c]) / s;
        }
        CHECK(worst <= 8 * EPS, "%s: chunked vs full differ by %.3e", integrators[k], worst);
        test_world_free(a);
        test_world_free(b);
    }
}

/* ---- folded forces alone = the general path ---------------------------------------------
 * With only linear uniform forces (gravity, drag, wind) nothing is left to accumulate and
 * the integrators may take their one-pass path; a force system that adds nothing sends
 * the same scene through the general path (accumulate, then accelerations). The
 * arithmetic per row is written the same way on both, so the states are bitwise equal. */
TEST(folded_only_equals_general_path) {
    enum { N = 300 };
    for (int k = 0; k < 4; k++) {
        ps_world *ws[2] = {new_world(integrators[k], N), new_world(integrators[k], N)};
        CHECK(ws[0] && ws[1], "worlds");
        if (!ws[0] || !ws[1]) return;
        for (int j = 0; j < 2; j++) {
            static ps_vec3 p[N], v[N];
            static ps_real m[N];
            for (int i = 0; i < N; i++) {
                p[i] = v3(i % 11, (i * 3) % 7, -(i % 5));
                v[i] = v3((i % 3) - 1, 2 - (i % 4), 0.125 * (i % 9));
                m[i] = (ps_real)(0.25 + (i % 6) * 0.5);
            }
            ps_id ids[N];
            CHECK_OK(ps_spawn_batch(ws[j], N, p, v, m, NULL, ids));
            CHECK_OK(ps_set_pinned(ws[j], ids[7], 1));
            ps_gravity_def gd = ps_gravity_def_default();
            gd.g = v3(0.5, -9.81, 0.25);
            ps_drag_def dd = ps_drag_def_default();
            ps_wind_def wd = ps_wind_def_default();
            wd.velocity = v3(2, 0.5, -1);
            ps_system *sw;
            CHECK_OK(ps_add_gravity(ws[j], &gd, NULL));
            CHECK_OK(ps_add_drag(ws[j], &dd, NULL));
            CHECK_OK(ps_add_wind(ws[j], &wd, &sw));
            CHECK_OK(ps_system_set_weight(sw, (ps_real)0.75));
            if (j == 1) CHECK_OK(ps_world_add_system(ws[j], &probe_local, NULL, NULL));
        }
        probe_reset(N);
        for (int s = 0; s < 20; s++) {
            CHECK_OK(ps_world_step(ws[0], (ps_real)0.02, 2));
            CHECK_OK(ps_world_step(ws[1], (ps_real)0.02, 2));
        }
        CHECK(probe.calls > 0, "the general path ran");
        CHECK(ps_world_state_hash(ws[0]) == ps_world_state_hash(ws[1]), "%s: folded-only = general",
              integrators[k]);
        test_world_free(ws[0]);
        test_world_free(ws[1]);
    }
}

/* ---- sub-steps ----------------------------------------------------------------------
 * step(dt, 4) is four steps of h = dt / 4 (the same h, computed the same way); only the
 * time passed to the forces may differ by round-off (t0 + k h against a running sum),
 * and the drive reads it, so the states agree to round-off. def.substeps = 4 with
 * step(dt, 0) is the same call, bit for bit. */
TEST(substeps_equal_small_steps) {
    for (int k = 0; k < 4; k++) {
        ps_world *a = osc_world(integrators[k], 0), *b = osc_world(integrators[k], 0);
        CHECK(a && b, "worlds");
        if (!a || !b) return;
        const double dt = 0.04;
        for (int s = 0; s < 25; s++) {
            CHECK_OK(ps_world_step(a, (ps_real)dt, 4));
            for (int q = 0; q < 4; q++) CHECK_OK(ps_world_step(b, (ps_real)dt / 4, 1));
        }
        CHECK(ps_world_steps(a) == 25 && ps_world_steps(b) == 100, "step counts");
        CHECK_CLOSE(ps_world_time(a), 1.0, 1e3 * EPS, "time");
        double worst = 0;
        for (int i = 0; i < 3; i++) {
            const ps_real *xa = (const ps_real *)&ps_world_positions(a)[i];
            const ps_real *xb = (const ps_real *)&ps_world_positions(b)[i];
            const ps_real *va = (const ps_real *)&ps_world_velocities(a)[i];
            const ps_real *vb = (const ps_real *)&ps_world_velocities(b)[i];
            for (int j = 0; j < 3; j++) {
                double dx = fabs(xa[j] - xb[j]) / (1 + fabs(xa[j]));
                double dv = fabs(va[j] - vb[j]) / (1 + fabs(va[j]));
                if (dx > worst) worst = dx;
                if (dv > worst) worst = dv;
            }
        }
        CHECK(worst <= 1e3 * EPS, "%s: step(dt, 4) vs 4 x step(dt/4): %.3e", integrators[k], worst);
        /* substeps 0 = the world's default */
        CHECK_OK(ps_world_set_substeps(a, 4));
        CHECK(ps_world_substeps(a) == 4, "default substeps");
        CHECK_OK(ps_world_set_substeps(b, 1));
        /* bring b to a's state exactly, then compare step(dt, 0) with step(dt, 4) */
        memcpy(ps_world_positions(b), ps_world_positions(a), 3 * sizeof(ps_vec3));
        memcpy(ps_world_velocities(b), ps_world_velocities(a), 3 * sizeof(ps_vec3));
        CHECK_OK(ps_world_set_time(b, ps_world_time(a)));
        CHECK_OK(ps_world_step(a, (ps_real)dt, 0));
        CHECK_OK(ps_world_step(b, (ps_real)dt, 4));
        CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "%s: step(dt, 0) = step(dt, 4)",
              integrators[k]);
        test_world_free(a);
        test_world_free(b);
    }
}

/* ---- determinism ---------------------------------------------------------------------
 * The same scene (initial state from the world's seeded random stream) run twice gives
 * the same state hash; another seed gives another. The scene uses only + - * / (no libm),
 * so with -ffp-contract=off its result is the same on every IEEE-754 machine: the golden
 * hashes below are kept, as Box2D v3 keeps its own. If a change alters them on purpose
 * (a new operation order in an integrator...), update them in the same change and say why. */
#ifdef PS_FLOAT
#define GOLDEN_HASH 0x6627a8bc47e6f68full
#else
#define GOLDEN_HASH 0x31900d5419395df5ull
#endif

static uint64_t determinism_run(uint64_t seed, const char *integ) {
    enum { N = 700 };
    ps_world_def d = ps_world_def_default();
    d.integrator = integ;
    d.capacity = N;
    d.seed = seed;
    ps_world *w = test_world(&d);
    if (!w) return 0;
    static ps_vec3 p[N], v[N];
    static ps_real m[N];
    for (int i = 0; i < N; i++) {
        p[i] = v3(0, 0, 0);
        p[i].x = 10 * ps_world_random_real(w) - 5;
        p[i].y = 10 * ps_world_random_real(w);
        p[i].z = 10 * ps_world_random_real(w) - 5;
        v[i].x = 2 * ps_world_random_real(w) - 1;
        v[i].y = 2 * ps_world_random_real(w) - 1;
        v[i].z = 2 * ps_world_random_real(w) - 1;
        m[i] = (ps_real)0.5 + ps_world_random_real(w);
    }
    CHECK_OK(ps_spawn_batch(w, N, p, v, m, NULL, NULL));
    spring_def sd = {(ps_real)0.75};
    ps_gravity_def gd = ps_gravity_def_default();
    ps_drag_def dd = ps_drag_def_default();
    ps_wind_def wd = ps_wind_def_default();
    CHECK_OK(ps_world_add_system(w, &spring_class, &sd, NULL));
    CHECK_OK(ps_add_gravity(w, &gd, NULL));
    CHECK_OK(ps_add_drag(w, &dd, NULL));
    CHECK_OK(ps_add_wind(w, &wd, NULL));
    for (int s = 0; s < 60; s++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 2));
    uint64_t h = ps_world_state_hash(w);
    test_world_free(w);
    return h;
}

TEST(determinism) {
    for (int k = 0; k < 4; k++) {
        uint64_t h1 = determinism_run(42, integrators[k]), h2 = determinism_run(42, integrators[k]);
        uint64_t h3 = determinism_run(43, integrators[k]);
        CHECK(h1 == h2, "%s: same seed, same hash (%016llx vs %016llx)", integrators[k],
              (unsigned long long)h1, (unsigned long long)h2);
        CHECK(h1 != h3, "%s: another seed, another hash", integrators[k]);
    }
    uint64_t g = determinism_run(42, "rk4");
    CHECK(g == GOLDEN_HASH, "golden hash: got 0x%016llxull", (unsigned long long)g);
}

int main(void) {
    RUN(drag_and_wind_closed_form_rk4);
    RUN(convergence_orders);
    RUN(ho_explicit_euler_energy_factor);
    RUN(ho_rk4_energy_factor);
    RUN(ho_verlet_modified_energy);
    RUN(ho_symplectic_euler_bounded);
    RUN(energy_under_gravity);
    RUN(chunked_equals_full);
    RUN(folded_only_equals_general_path);
    RUN(substeps_equal_small_steps);
    RUN(determinism);
    END();
}
