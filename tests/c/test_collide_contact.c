/* Colliders: resting contact and Coulomb friction (collide.h).
 *
 * References (VALIDATION.md, "Collisions, contact, friction"):
 * - Resting contact: a particle at rest on a plane stays there: the contact force
 *   cancels exactly the part of the force pushing into the surface, so its acceleration
 *   is zero and the integrator leaves it where it is. Bar: |height| and |v| below 1e-9
 *   for 10^4 steps (float builds: 1e-4 m, 1e-3 m/s, the float contact tolerance scale).
 * - Bouncing ball time to rest: sum of the bounce times, sqrt(2 h0 / g)(1 + e)/(1 - e).
 *   The colliders stop resolving bounces shorter than one sub-step (collide.h), which
 *   ends the geometric series early: the ball is at rest before the analytic time, and
 *   it must be at rest from then on. The first bounce apex e^2 h0 is checked too, so a
 *   ball that simply stuck at its first impact would fail.
 * - Coulomb friction on flat ground: deceleration mu g, stopping distance v0^2/(2 mu g).
 *   The acceptance bar is one step's travel (v0 dt); the stop is found by bisection on
 *   the integrator's own path and Verlet/RK4 are exact for constant deceleration, so we
 *   also hold it to 1e-8 m (float: 1e-3 m). After the stop it must not move at all.
 * - Incline of angle alpha: acceleration g (sin alpha - mu cos alpha) when
 *   tan alpha > mu; no motion when tan alpha <= mu. Exact for Verlet under constant
 *   force: s(t) = a t^2 / 2 to 1e-9 m (float 1e-4).
 * - Contact state decided once per sub-step: RK4 (four stages) must stop a sliding
 *   particle without creeping back and forth. */
#include <stdint.h>
#include "check.h"

#ifdef PS_FLOAT
#define TOL_REST 1e-4
#define TOL_VREST 1e-3
#define TOL_STOP 1e-3
#define TOL_S 1e-4
#else
#define TOL_REST 1e-9
#define TOL_VREST 1e-9
#define TOL_STOP 1e-8
#define TOL_S 1e-9
#endif
#define G 9.81
#define PI 3.14159265358979323846

static ps_world *mk(const char *integ, size_t cap, size_t ncoll) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integ;
    d.capacity = cap;
    d.arena_extra = ps_collide_arena_bytes(cap, ncoll, 0);
    return test_world(&d);
}

static void gravity(ps_world *w) {
    ps_gravity_def g = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &g, NULL));
}

static double norm3(ps_vec3 a) { return sqrt((double)a.x * a.x + (double)a.y * a.y + (double)a.z * a.z); }

static const char *const integrators[4] = {"verlet", "rk4", "symplectic_euler", "euler"};

/* ---- resting contact ------------------------------------------------------------------ */

/* Spawned exactly on a floor, with gravity, every integrator: in contact from the first
 * step and still there after 10^4 steps. */
TEST(resting_on_floor_10k_steps) {
    for (int q = 0; q < 4; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        ps_system *pl;
        CHECK_OK(ps_add_plane(w, &pd, &pl));
        ps_vec3 p = v3(0.25, 0, -0.5);
        CHECK_OK(ps_spawn(w, &p, NULL, 3, NULL));
        double worst_y = 0, worst_v = 0;
        for (int s = 0; s < 10000; s++) {
            CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
            if (s == 0) {
                ps_collider_stats cs;
                ps_collider_stats_get(pl, &cs);
                CHECK(cs.touching == 1 && cs.impacts == 0, "%s: first step: touching %llu impacts %llu",
                      integrators[q], (unsigned long long)cs.touching, (unsigned long long)cs.impacts);
            }
            double y = fabs((double)ps_world_positions(w)[0].y), v = norm3(ps_world_velocities(w)[0]);
            if (y > worst_y) worst_y = y;
            if (v > worst_v) worst_v = v;
        }
        CHECK(worst_y < TOL_REST && worst_v < TOL_VREST, "%s: |height| up to %g, |v| up to %g",
              integrators[q], worst_y, worst_v);
        CHECK(ps_world_positions(w)[0].x == (ps_real)0.25, "%s: slid along the floor", integrators[q]);
        test_world_free(w);
    }
}

/* On an oblique plane steeper friction than its slope (tan alpha = 0.5 < mu = 0.6):
 * static friction holds it at rest for 10^4 steps. */
TEST(resting_on_incline_static) {
    const double a = atan(0.5);
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        pd.normal = v3(-sin(a), cos(a), 0);
        pd.point = v3(0.1, 0.05, 0);
        pd.friction = (ps_real)0.6;
        CHECK_OK(ps_add_plane(w, &pd, NULL));
        ps_vec3 p = v3(0.1 + 2 * cos(a), 0.05 + 2 * sin(a), 0.3);
        CHECK_OK(ps_spawn(w, &p, NULL, 1, NULL));
        double worst_d = 0, worst_v = 0;
        for (int s = 0; s < 10000; s++) {
            CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
            const ps_vec3 x = ps_world_positions(w)[0];
            double d = sqrt((x.x - p.x) * (x.x - p.x) + (x.y - p.y) * (x.y - p.y) + (x.z - p.z) * (x.z - p.z));
            double v = norm3(ps_world_velocities(w)[0]);
            if (d > worst_d) worst_d = d;
            if (v > worst_v) worst_v = v;
        }
        CHECK(worst_d < TOL_REST && worst_v < TOL_VREST, "%s: moved up to %g, |v| up to %g",
              integrators[q], worst_d, worst_v);
        test_world_free(w);
    }
}

/* At rest on top of a sphere and in a box corner (three faces at once). */
#ifndef PS_COLLIDE_PLANES_ONLY
TEST(resting_on_sphere_top_and_in_box_corner) {
    ps_world *w = mk("rk4", 16, 2);
    if (!w) return;
    gravity(w);
    ps_sphere_def sd = ps_sphere_def_default();
    sd.center = v3(5, 0, 0);
    ps_system *sp, *bx;
    CHECK_OK(ps_add_sphere(w, &sd, &sp));
    ps_box_def bd = ps_box_def_default();
    bd.friction = (ps_real)0.2;
    CHECK_OK(ps_add_box(w, &bd, &bx));
    /* the sphere acts on group 1, the box on group 2 (the box keeps everything of its
     * group inside it) */
    ps_system_set_group(sp, 1u);
    ps_system_set_group(bx, 2u);
    ps_vec3 p[2] = {v3(5, 1, 0), v3(-1, -1, 1)};
    uint32_t g[2] = {1u, 2u};
    CHECK_OK(ps_spawn_batch(w, 2, p, NULL, NULL, g, NULL));
    for (int s = 0; s < 2000; s++) CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
    for (int i = 0; i < 2; i++) {
        ps_vec3 x = ps_world_positions(w)[i];
        double d = sqrt((x.x - p[i].x) * (x.x - p[i].x) + (x.y - p[i].y) * (x.y - p[i].y) +
                        (x.z - p[i].z) * (x.z - p[i].z));
        CHECK(d < TOL_REST, "particle %d moved %g", i, d);
        CHECK(norm3(ps_world_velocities(w)[i]) < TOL_VREST, "particle %d moving", i);
    }
    test_world_free(w);
}
#endif

/* A ball dropped from h0 with e = 0.5 bounces (first apex e^2 h0), then is at rest from
 * its analytic time to rest on, for thousands of steps. It also moves sideways at vx:
 * once it has landed it slides, and stops within vx / (mu g) (Coulomb) after it. */
TEST(dropped_ball_comes_to_rest) {
    const double h0 = 1, e = 0.5, dt = 1.0 / 60;
    const double t1 = sqrt(2 * h0 / G), mu = 0.3, vx = 0.2;
    const double trest = t1 * (1 + e) / (1 - e) + vx / (mu * G);
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        pd.restitution = (ps_real)e;
        pd.friction = (ps_real)mu;
        ps_system *pl;
        CHECK_OK(ps_add_plane(w, &pd, &pl));
        ps_vec3 p = v3(0, h0, 0), v = v3(vx, 0, 0);
        CHECK_OK(ps_spawn(w, &p, &v, 1, NULL));
        double apex = 0, worst_y = 0, worst_v = 0;
        uint64_t impacts = 0;
        for (int n = 1; n <= 3000; n++) {
            CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
            double t = n * dt, y = ps_world_positions(w)[0].y;
            ps_collider_stats cs;
            ps_collider_stats_get(pl, &cs);
            impacts += cs.impacts;
            if (t > t1 && t < t1 + 2 * e * t1 && y > apex) apex = y;
            if (t >= trest) {
                if (fabs(y) > worst_y) worst_y = fabs(y);
                double sp = norm3(ps_world_velocities(w)[0]);
                if (sp > worst_v) worst_v = sp;
            }
        }
        /* the apex is sampled at steps: within g dt^2 / 8 of the true one */
        CHECK_CLOSE(apex, e * e * h0, G * dt * dt / 8 + 1e-9, "%s: first apex", integrators[q]);
        CHECK(impacts >= 5, "%s: only %llu impacts", integrators[q], (unsigned long long)impacts);
        CHECK(worst_y < TOL_REST && worst_v < TOL_VREST,
              "%s: after t = %g: |height| up to %g, |v| up to %g", integrators[q], trest, worst_y,
              worst_v);
        test_world_free(w);
    }
}

/* ---- friction ------------------------------------------------------------------------- */

/* Sliding on flat ground along a diagonal: stops after v0^2 / (2 mu g) along its
 * direction and then does not move at all (RK4 too: no creeping back). */
TEST(friction_stopping_distance) {
    const double mu = 0.4, v0 = 3, dt = 1.0 / 60;
    const double dist = v0 * v0 / (2 * mu * G), tstop = v0 / (mu * G);
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        pd.friction = (ps_real)mu;
        pd.restitution = 0;
        CHECK_OK(ps_add_plane(w, &pd, NULL));
        const double cx = 0.6, cz = 0.8; /* unit direction */
        ps_vec3 p = v3(0, 0, 0), v = v3(v0 * cx, 0, v0 * cz);
        CHECK_OK(ps_spawn(w, &p, &v, 2, NULL));
        int n = 0;
        ps_vec3 xs = v3(0, 0, 0);
        for (n = 1; n <= 600; n++) {
            CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
            double t = n * dt;
            ps_vec3 x = ps_world_positions(w)[0];
            if (t < tstop - dt) {
                /* while sliding: s(t) = v0 t - mu g t^2 / 2 */
                double s = v0 * t - mu * G * t * t / 2;
                CHECK_CLOSE(x.x * cz - x.z * cx, 0, TOL_S, "%s: off its line at step %d", integrators[q], n);
                CHECK_CLOSE(x.x * cx + x.z * cz, s, 10 * TOL_S, "%s: s(t) at step %d", integrators[q], n);
            }
            if (t >= tstop + dt) {
                if (n == (int)(tstop / dt) + 2) xs = x;
                CHECK(x.x == xs.x && x.z == xs.z && x.y == 0, "%s: moved after the stop (step %d)",
                      integrators[q], n);
                ps_vec3 vv = ps_world_velocities(w)[0];
                CHECK(vv.x == 0 && vv.y == 0 && vv.z == 0, "%s: velocity after the stop", integrators[q]);
            }
        }
        ps_vec3 x = ps_world_positions(w)[0];
        double s = x.x * cx + x.z * cz;
        CHECK(fabs(s - dist) <= v0 * dt, "%s: stopping distance %g, want %g within one step",
              integrators[q], s, dist);
        CHECK_CLOSE(s, dist, TOL_STOP, "%s: stopping distance (exact stop)", integrators[q]);
        test_world_free(w);
    }
}

/* Incline with tan alpha > mu, from rest: a = g (sin alpha - mu cos alpha) down the
 * slope, s(t) = a t^2 / 2. Then thrown up the slope: decelerates at
 * g (sin alpha + mu cos alpha), stops at v0^2 / (2 g (sin + mu cos)), slides back down. */
TEST(incline_slides_with_coulomb_friction) {
    const double al = 30 * PI / 180, mu = 0.3, dt = 1.0 / 60;
    const double ad = G * (sin(al) - mu * cos(al)), au = G * (sin(al) + mu * cos(al));
    const ps_vec3 up = v3(cos(al), sin(al), 0);
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        pd.normal = v3(-sin(al), cos(al), 0);
        pd.friction = (ps_real)mu;
        pd.restitution = 0;
        CHECK_OK(ps_add_plane(w, &pd, NULL));
        const double v0 = 4;
        ps_vec3 p[2] = {v3(0, 0, 0), v3(0, 0, 1)};
        ps_vec3 v[2] = {v3(0, 0, 0), v3(v0 * up.x, v0 * up.y, 0)};
        CHECK_OK(ps_spawn_batch(w, 2, p, v, NULL, NULL, NULL));
        const double tup = v0 / au, top = v0 * v0 / (2 * au);
        double s_max = 0;
        for (int n = 1; n <= 180; n++) {
            CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
            double t = n * dt;
            const ps_vec3 *x = ps_world_positions(w);
            double s0 = x[0].x * up.x + x[0].y * up.y;
            CHECK_CLOSE(s0, -ad * t * t / 2, TOL_S * (1 + t * t), "%s: from rest, step %d", integrators[q], n);
            double s1 = x[1].x * up.x + x[1].y * up.y;
            if (s1 > s_max) s_max = s1;
            double want = t <= tup ? v0 * t - au * t * t / 2 : top - ad * (t - tup) * (t - tup) / 2;
            CHECK_CLOSE(s1, want, 1e3 * TOL_S, "%s: thrown up, step %d", integrators[q], n);
            /* on the plane all along */
            CHECK_CLOSE(x[1].x * -sin(al) + x[1].y * cos(al), 0, TOL_S, "%s: left the slope", integrators[q]);
        }
        /* sampled at steps: within au dt^2 / 2 of the top */
        CHECK_CLOSE(s_max, top, au * dt * dt / 2, "%s: highest point", integrators[q]);
        test_world_free(w);
    }
}

/* Incline with tan alpha <= mu: at rest it stays; sliding down it decelerates at
 * g (mu cos alpha - sin alpha), stops at v0^2 / (2 a) and stays. */
TEST(incline_holds_when_friction_wins) {
    const double al = 25 * PI / 180, mu = 0.6, dt = 1.0 / 60, v0 = 1;
    const double a = G * (mu * cos(al) - sin(al)), dist = v0 * v0 / (2 * a), tstop = v0 / a;
    const ps_vec3 down = v3(-cos(al), -sin(al), 0);
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk(integrators[q], 16, 1);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        pd.normal = v3(-sin(al), cos(al), 0);
        pd.friction = (ps_real)mu;
        CHECK_OK(ps_add_plane(w, &pd, NULL));
        ps_vec3 p[2] = {v3(0, 0, 0), v3(0, 0, 1)};
        ps_vec3 v[2] = {v3(0, 0, 0), v3(v0 * down.x, v0 * down.y, 0)};
        CHECK_OK(ps_spawn_batch(w, 2, p, v, NULL, NULL, NULL));
        int nsteps = (int)(tstop / dt) + 200;
        for (int n = 1; n <= nsteps; n++) CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
        const ps_vec3 *x = ps_world_positions(w), *vv = ps_world_velocities(w);
        CHECK(x[0].x == 0 && x[0].y == 0 && x[0].z == 0, "%s: the one at rest moved", integrators[q]);
        double s = x[1].x * down.x + x[1].y * down.y;
        CHECK_CLOSE(s, dist, 1e2 * TOL_STOP, "%s: stopping distance down the slope", integrators[q]);
        CHECK(norm3(vv[1]) == 0, "%s: still moving after the stop", integrators[q]);
        test_world_free(w);
    }
}

/* Static friction threshold: a horizontal pull F on a block of weight m g on a floor
 * with mu: no motion while F <= mu m g, acceleration (F - mu m g) / m above it. */
static ps_real pull_f;
static ps_status pull_validate(const void *d, char *m, size_t n) {
    (void)d;
    (void)m;
    (void)n;
    return PS_OK;
}
static ps_status pull_apply(ps_system *s, const ps_eval *e) {
    (void)s;
    for (size_t i = 0; i < e->n; i++) e->f[i].x += pull_f;
    return PS_OK;
}
static const ps_system_class pull_class = {.name = "pull", .phase = PS_PHASE_FORCE,
                                           .flags = PS_SYSTEM_LOCAL, .validate = pull_validate,
                                           .apply = pull_apply};

TEST(static_friction_threshold) {
    const double mu = 0.5, m = 2, dt = 1.0 / 60;
    const double fmax = mu * m * G;
    const double pulls[3] = {0.5 * fmax, 0.999 * fmax, 1.2 * fmax};
    for (int q = 0; q < 3; q++) {
        ps_world *w = mk("rk4", 16, 1);
        if (!w) return;
        gravity(w);
        pull_f = (ps_real)pulls[q];
        CHECK_OK(ps_world_add_system(w, &pull_class, NULL, NULL));
        ps_plane_def pd = ps_plane_def_default();
        pd.friction = (ps_real)mu;
        CHECK_OK(ps_add_plane(w, &pd, NULL));
        ps_vec3 p = v3(0, 0, 0);
        CHECK_OK(ps_spawn(w, &p, NULL, (ps_real)m, NULL));
        for (int n = 1; n <= 120; n++) CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
        double x = ps_world_positions(w)[0].x, t = 120 * dt;
        double want = pulls[q] <= fmax ? 0 : (pulls[q] - fmax) / m * t * t / 2;
        CHECK_CLOSE(x, want, TOL_S * 10, "pull %g of the static limit", pulls[q] / fmax);
        test_world_free(w);
    }
}

/* The contact force is a force: ps_world_compute_forces reports the total with it (the
 * seed's contact force -F). At rest on the floor the total is zero; held by static
 * friction on an incline, zero; sliding down an incline with tan alpha > mu,
 * m g (sin alpha - mu cos alpha) down the slope; in flight, m g. */
TEST(contact_force_in_the_force_column) {
    const double al = 30 * PI / 180, m = 2;
    const double mus[2] = {0.7, 0.2};
    for (int q = 0; q < 2; q++) {
        ps_world *w = mk("verlet", 16, 2);
        if (!w) return;
        gravity(w);
        ps_plane_def pd = ps_plane_def_default();
        ps_system *floor_, *slope;
        CHECK_OK(ps_add_plane(w, &pd, &floor_));
        pd.normal = v3(-sin(al), cos(al), 0);
        pd.point = v3(10, 0, 0);
        pd.friction = (ps_real)mus[q];
        CHECK_OK(ps_add_plane(w, &pd, &slope));
        ps_system_set_group(floor_, 1u);
        ps_system_set_group(slope, 2u);
        ps_vec3 p[3] = {v3(0, 0, 0), v3(10 + 2 * cos(al), 2 * sin(al), 0), v3(-3, 5, 0)};
        ps_real ms[3] = {(ps_real)m, (ps_real)m, (ps_real)m};
        uint32_t g[3] = {1u, 2u, 1u};
        CHECK_OK(ps_spawn_batch(w, 3, p, NULL, ms, g, NULL));
        CHECK_OK(ps_world_step(w, (ps_real)(1.0 / 60), 1));
        CHECK_OK(ps_world_compute_forces(w));
        const ps_vec3 *f = ps_world_forces(w);
        CHECK(f[0].x == 0 && f[0].y == 0 && f[0].z == 0, "at rest on the floor: F = (%g, %g, %g)",
              (double)f[0].x, (double)f[0].y, (double)f[0].z);
        double slide = q == 0 ? 0 : m * G * (sin(al) - mus[q] * cos(al));
        CHECK_CLOSE(f[1].x, -slide * cos(al), 1e3 * TOL_S, "incline (mu %g): F.x", mus[q]);
        CHECK_CLOSE(f[1].y, -slide * sin(al), 1e3 * TOL_S, "incline (mu %g): F.y", mus[q]);
        CHECK_CLOSE(f[2].y, -m * G, 1e3 * TOL_S, "in flight: gravity only");
        test_world_free(w);
    }
}

/* A bead sliding without friction on the inside of a spherical bowl of radius R is a
 * pendulum of length R: period 2 pi sqrt(R / g) (1 + theta0^2 / 16) at amplitude theta0
 * (the first term of the large-amplitude series). It must stay on the bowl at every
 * step (to 1e-12 of R: the contact is put back on a curved surface), keep its period
 * to 0.5% (the zero crossings are sampled at the step, h / T ~ 0.4%, over 4 periods)
 * and its amplitude to 3% over 10 s. */
#ifndef PS_COLLIDE_PLANES_ONLY
TEST(bead_in_a_spherical_bowl) {
    const double R = 1, th = 0.1, dt = 1.0 / 120;
    const double T = 2 * PI * sqrt(R / G) * (1 + th * th / 16);
    ps_world *w = mk("verlet", 16, 1);
    if (!w) return;
    gravity(w);
    ps_sphere_def sd = ps_sphere_def_default();
    sd.inside = 1;
    sd.radius = (ps_real)R;
    CHECK_OK(ps_add_sphere(w, &sd, NULL));
    ps_vec3 p = v3(R * sin(th), -R * cos(th), 0);
    CHECK_OK(ps_spawn(w, &p, NULL, 1, NULL));
    double prev = p.x, t_first = 0, t_last = 0, worst = 0, amp = 0;
    int crossings = 0;
    for (int n = 1; n <= 1200; n++) {
        CHECK_OK(ps_world_step(w, (ps_real)dt, 1));
        ps_vec3 x = ps_world_positions(w)[0];
        double r = norm3(x), t = n * dt;
        if (fabs(r - R) > worst) worst = fabs(r - R);
        if (prev > 0 && x.x <= 0) {
            if (!crossings) t_first = t;
            t_last = t;
            crossings++;
        }
        if (t > 10 - T && fabs(x.x) > amp) amp = fabs(x.x);
        prev = x.x;
    }
#ifdef PS_FLOAT
    CHECK(worst < 1e-5, "left the bowl by %g", worst);
#else
    CHECK(worst < 1e-12, "left the bowl by %g", worst);
#endif
    CHECK(crossings >= 4, "%d crossings", crossings);
    if (crossings >= 2) CHECK_REL((t_last - t_first) / (crossings - 1), T, 5e-3, "period");
    CHECK(amp > 0.97 * R * sin(th) && amp < 1.001 * R * sin(th), "amplitude %g of %g", amp, R * sin(th));
    test_world_free(w);
}
#endif

int main(void) {
    RUN(resting_on_floor_10k_steps);
    RUN(resting_on_incline_static);
#ifndef PS_COLLIDE_PLANES_ONLY
    RUN(resting_on_sphere_top_and_in_box_corner);
#else
    SKIP(resting_on_sphere_top_and_in_box_corner, "compiled out (PS_COLLIDE_PLANES_ONLY)");
#endif
    RUN(dropped_ball_comes_to_rest);
    RUN(friction_stopping_distance);
    RUN(incline_slides_with_coulomb_friction);
    RUN(incline_holds_when_friction_wins);
    RUN(static_friction_threshold);
    RUN(contact_force_in_the_force_column);
#ifndef PS_COLLIDE_PLANES_ONLY
    RUN(bead_in_a_spherical_bowl);
#else
    SKIP(bead_in_a_spherical_bowl, "compiled out (PS_COLLIDE_PLANES_ONLY)");
#endif
    END();
}
