/* Force systems and the system registry: weights, group masks, enabled, pinned
 * particles, the force column, potential energy, removing systems, capacity.
 *
 * References: the force laws of systems.h (gravity m g, drag -kd v, wind k (w - v))
 * evaluated by hand in double; exact identities where the arithmetic is exact (said at
 * each test); otherwise round-off tolerances, wider in the float build (float's unit
 * round-off is 6e-8 against 1.1e-16). */
#include <stdint.h>
#include "check.h"

#ifdef PS_FLOAT
#define ROUND 1e-5 /* a few float round-offs (6e-8 each) through a short run, with margin */
#else
#define ROUND 1e-13 /* a few double round-offs (1.1e-16 each) through a short run, with margin */
#endif

static const char *const integrators[] = {"euler", "symplectic_euler", "verlet", "rk4"};

static ps_world *new_world(const char *integrator, size_t capacity) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = capacity;
    return test_world(&d);
}

/* A small scene: particles of different masses, positions, velocities, groups. */
#define NP 6
static void spawn_scene(ps_world *w, ps_id *ids, const uint32_t *groups) {
    ps_vec3 p[NP], v[NP];
    ps_real m[NP];
    uint32_t g[NP];
    for (int i = 0; i < NP; i++) {
        p[i] = v3(i, 10 - i, 0.5 * i);
        v[i] = v3(1 - i, 2, -0.25 * i);
        m[i] = (ps_real)(0.5 + 0.75 * i);
        g[i] = groups ? groups[i] : 1u;
    }
    CHECK_OK(ps_spawn_batch(w, NP, p, v, m, g, ids));
}

/* Two gravity systems of weight 0.5 equal one of weight 1, bit for bit, with every
 * integrator, on both paths. Why exact: folded, the coefficient is 0.5 g + 0.5 g; a
 * product by 0.5 only changes the exponent (exact, no underflow here) and x + x = 2x is
 * exact, so the sum is g itself. Not folded (a group that is not PS_GROUP_ALL), each
 * system adds m (0.5 g) = 0.5 (m g) exactly, and the two halves add up to m g exactly. */
TEST(two_half_gravities_equal_one) {
    for (int k = 0; k < 4; k++)
        for (int folded = 0; folded <= 1; folded++) {
            ps_world *a = new_world(integrators[k], 16), *b = new_world(integrators[k], 16);
            CHECK(a && b, "worlds");
            if (!a || !b) return;
            ps_id ia[NP], ib[NP];
            spawn_scene(a, ia, NULL);
            spawn_scene(b, ib, NULL);
            ps_gravity_def g = ps_gravity_def_default();
            g.g = v3(0.3, -9.81, 1.7);
            ps_drag_def dr = ps_drag_def_default();
            ps_system *s1, *s2, *s3;
            CHECK_OK(ps_add_gravity(a, &g, &s1));
            CHECK_OK(ps_add_gravity(b, &g, &s2));
            CHECK_OK(ps_add_gravity(b, &g, &s3));
            CHECK_OK(ps_system_set_weight(s2, (ps_real)0.5));
            CHECK_OK(ps_system_set_weight(s3, (ps_real)0.5));
            CHECK(ps_system_weight(s2) == (ps_real)0.5, "weight read back");
            if (!folded) {
                ps_system_set_group(s1, 1u);
                ps_system_set_group(s2, 1u);
                ps_system_set_group(s3, 1u);
            }
            CHECK_OK(ps_add_drag(a, &dr, NULL));
            CHECK_OK(ps_add_drag(b, &dr, NULL));
            for (int s = 0; s < 50; s++) {
                CHECK_OK(ps_world_step(a, (ps_real)0.01, 1));
                CHECK_OK(ps_world_step(b, (ps_real)0.01, 1));
            }
            CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "%s folded=%d: bitwise equal",
                  integrators[k], folded);
            CHECK(ps_world_state_hash(a) != 0 && ps_world_positions(a)[0].y < 10, "it moved");
            CHECK_REL(ps_world_potential_energy(a), ps_world_potential_energy(b), 1e-15,
                      "potential energy, weights included");
            test_world_free(a);
            test_world_free(b);
        }
}

/* A system acts only where (particle groups & system group) != 0. Gravity with group 1:
 * particles in groups 1 and 3 fall as in free fall, particles in groups 2 and 0 stay
 * exactly where they are. Such a system is not folded into the integrator's
 * coefficients: it takes the accumulate-then-divide path (a = (m g) / m), which equals
 * the folded path (a = g) to round-off; and Verlet is exact for a constant acceleration,
 * so both match x0 + v0 t + g t^2 / 2 to round-off too. */
TEST(group_masks_limit_a_system) {
    const uint32_t groups[NP] = {1u, 2u, 3u, 0u, 0x80000001u, 0x7FFFFFFEu};
    const int affected[NP] = {1, 0, 1, 0, 1, 0};
    ps_world *a = new_world("verlet", 16), *b = new_world("verlet", 16);
    CHECK(a && b, "worlds");
    if (!a || !b) return;
    ps_id ia[NP], ib[NP];
    spawn_scene(a, ia, groups);
    spawn_scene(b, ib, groups);
    ps_gravity_def g = ps_gravity_def_default();
    ps_system *ga, *gb;
    CHECK_OK(ps_add_gravity(a, &g, &ga));
    CHECK_OK(ps_add_gravity(b, &g, &gb));
    ps_system_set_group(ga, 1u); /* a: only group 1, the accumulate path */
    CHECK(ps_system_group(ga) == 1u && ps_system_group(gb) == PS_GROUP_ALL, "groups");
    ps_vec3 x0[NP], vel0[NP];
    memcpy(x0, ps_world_positions(a), sizeof x0);
    memcpy(vel0, ps_world_velocities(a), sizeof vel0);
    const int steps = 40;
    const double dt = 0.025, t = steps * dt;
    for (int s = 0; s < steps; s++) {
        CHECK_OK(ps_world_step(a, (ps_real)dt, 1));
        CHECK_OK(ps_world_step(b, (ps_real)dt, 1));
    }
    for (int i = 0; i < NP; i++) {
        ps_vec3 xa = ps_world_positions(a)[i], va = ps_world_velocities(a)[i];
        ps_vec3 xb = ps_world_positions(b)[i], vb = ps_world_velocities(b)[i];
        if (!affected[i]) {
            /* exactly uniform motion: x0 + n (dt v0) in steps, bitwise as the world does it */
            CHECK(va.x == vel0[i].x && va.y == vel0[i].y && va.z == vel0[i].z, "row %d: v unchanged", i);
            double fy = x0[i].y + vel0[i].y * t;
            CHECK_CLOSE(xa.y, fy, ROUND * 10 * (1 + fabs(fy)), "row %d: no gravity", i);
            continue;
        }
        double gy = -9.81;
        double ey = x0[i].y + vel0[i].y * t + 0.5 * gy * t * t, evy = vel0[i].y + gy * t;
        CHECK_CLOSE(xa.y, ey, ROUND * 10 * (1 + fabs(ey)), "row %d: free fall (group path)", i);
        CHECK_CLOSE(va.y, evy, ROUND * 10 * (1 + fabs(evy)), "row %d: free-fall velocity", i);
        CHECK_CLOSE(xa.y, xb.y, ROUND * (1 + fabs(xb.y)), "row %d: group path = folded path", i);
        CHECK_CLOSE(va.y, vb.y, ROUND * (1 + fabs(vb.y)), "row %d: group path = folded path", i);
        CHECK(xa.x == xb.x && xa.z == xb.z, "row %d: no force along x, z", i);
    }
    /* the potential energy counts only the system's group */
    double pe = 0;
    for (int i = 0; i < NP; i++)
        if (affected[i]) pe += ps_world_masses(a)[i] * 9.81 * ps_world_positions(a)[i].y;
    CHECK_REL(ps_world_potential_energy(a), pe, ROUND, "potential energy of the group");
    test_world_free(a);
    test_world_free(b);
}

/* Each built-in system honours its own group: gravity on group 1, drag on group 2, wind
 * on group 4; the force column holds exactly the terms of the systems whose group meets
 * the particle's (reference evaluated in double), and a particle of group 0 or 8 feels
 * nothing and moves uniformly under a step. */
TEST(group_masks_every_builtin_system) {
    enum { NG = 8 };
    const uint32_t groups[NG] = {0u, 1u, 2u, 3u, 4u, 5u, 7u, 8u};
    ps_world *w = new_world("rk4", 16);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_vec3 p[NG], v[NG];
    ps_real m[NG];
    for (int i = 0; i < NG; i++) {
        p[i] = v3(i, 2, -i);
        v[i] = v3(1 + i, -2, 0.5 * i);
        m[i] = (ps_real)(1 + 0.5 * i);
    }
    CHECK_OK(ps_spawn_batch(w, NG, p, v, m, groups, NULL));
    ps_gravity_def g = ps_gravity_def_default();
    ps_drag_def dd = ps_drag_def_default();
    dd.kd = 2;
    ps_wind_def wd = ps_wind_def_default();
    wd.velocity = v3(4, 1, -3);
    wd.k = (ps_real)0.5;
    ps_system *sg, *sd, *sw;
    CHECK_OK(ps_add_gravity(w, &g, &sg));
    CHECK_OK(ps_add_drag(w, &dd, &sd));
    CHECK_OK(ps_add_wind(w, &wd, &sw));
    ps_system_set_group(sg, 1u);
    ps_system_set_group(sd, 2u);
    ps_system_set_group(sw, 4u);
    CHECK_OK(ps_world_compute_forces(w));
    const ps_vec3 *f = ps_world_forces(w);
    for (int i = 0; i < NG; i++) {
        double e[3] = {0, 0, 0}, vv[3] = {v[i].x, v[i].y, v[i].z}, ww[3] = {4, 1, -3};
        for (int j = 0; j < 3; j++) {
            if (groups[i] & 1u) e[j] += j == 1 ? m[i] * -9.81 : 0;
            if (groups[i] & 2u) e[j] -= 2 * vv[j];
            if (groups[i] & 4u) e[j] += 0.5 * (ww[j] - vv[j]);
        }
        double sc = 1 + fabs(e[0]) + fabs(e[1]) + fabs(e[2]);
        CHECK_CLOSE(f[i].x, e[0], ROUND * sc, "groups %u: fx", (unsigned)groups[i]);
        CHECK_CLOSE(f[i].y, e[1], ROUND * sc, "groups %u: fy", (unsigned)groups[i]);
        CHECK_CLOSE(f[i].z, e[2], ROUND * sc, "groups %u: fz", (unsigned)groups[i]);
    }
    CHECK_OK(ps_world_step(w, (ps_real)0.1, 1));
    const int untouched[2] = {0, 7};
    for (int k = 0; k < 2; k++) {
        int i = untouched[k];
        ps_vec3 vi = ps_world_velocities(w)[i];
        CHECK(vi.x == v[i].x && vi.y == v[i].y && vi.z == v[i].z, "groups %u: no force",
              (unsigned)groups[i]);
    }
    test_world_free(w);
}

/* A disabled system does nothing: the world is bitwise a world without it; enabled
 * again, it acts again. */
TEST(disabled_system_does_nothing) {
    for (int k = 0; k < 4; k++) {
        ps_world *a = new_world(integrators[k], 16), *b = new_world(integrators[k], 16);
        CHECK(a && b, "worlds");
        if (!a || !b) return;
        ps_id ia[NP], ib[NP];
        spawn_scene(a, ia, NULL);
        spawn_scene(b, ib, NULL);
        ps_gravity_def g = ps_gravity_def_default();
        ps_wind_def wd = ps_wind_def_default();
        ps_system *sg, *sw, *sgg;
        CHECK_OK(ps_add_gravity(a, &g, &sg));
        CHECK_OK(ps_add_wind(a, &wd, &sw));
        CHECK_OK(ps_add_gravity(a, &g, &sgg));
        ps_system_set_group(sgg, 1u); /* and one on the accumulate path */
        ps_system_set_enabled(sg, 0);
        ps_system_set_enabled(sw, 0);
        ps_system_set_enabled(sgg, 0);
        CHECK(!ps_system_enabled(sg) && !ps_system_enabled(sgg), "disabled");
        for (int s = 0; s < 20; s++) {
            CHECK_OK(ps_world_step(a, (ps_real)0.01, 1));
            CHECK_OK(ps_world_step(b, (ps_real)0.01, 1));
        }
        CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "%s: disabled = absent", integrators[k]);
        CHECK(ps_world_potential_energy(a) == 0, "a disabled gravity has no potential energy");
        ps_system_set_enabled(sg, 1);
        CHECK(ps_system_enabled(sg), "enabled");
        CHECK_OK(ps_world_step(a, (ps_real)0.01, 1));
        CHECK_OK(ps_world_step(b, (ps_real)0.01, 1));
        CHECK(ps_world_state_hash(a) != ps_world_state_hash(b), "%s: enabled again, it acts",
              integrators[k]);
        test_world_free(a);
        test_world_free(b);
    }
}

/* A non-local force system that adds nothing: it forces the full (all rows) path. */
static ps_status nop_validate(const void *def, char *msg, size_t n) {
    (void)def; (void)msg; (void)n;
    return PS_OK;
}
static ps_status nop_apply(ps_system *s, const ps_eval *e) {
    (void)s; (void)e;
    return PS_OK;
}
static const ps_system_class nonlocal_nop = {
    .name = "test_nonlocal_nop", .phase = PS_PHASE_FORCE,
    .validate = nop_validate, .apply = nop_apply};

/* Pinned particles do not move (bitwise) under gravity, drag and wind with every
 * integrator, on the folded path, the accumulate path and the full path; the unpinned
 * ones do; unpinning gives them back their mass. Pinning zeroes the velocity. */
TEST(pinned_particles_do_not_move) {
    for (int k = 0; k < 4; k++)
        for (int path = 0; path < 3; path++) {
            ps_world *w = new_world(integrators[k], 16);
            CHECK(w != NULL, "world");
            if (!w) return;
            ps_id ids[NP];
            spawn_scene(w, ids, NULL);
            ps_gravity_def g = ps_gravity_def_default();
            ps_wind_def wd = ps_wind_def_default();
            ps_drag_def dd = ps_drag_def_default();
            ps_system *sg;
            CHECK_OK(ps_add_gravity(w, &g, &sg));
            CHECK_OK(ps_add_wind(w, &wd, NULL));
            CHECK_OK(ps_add_drag(w, &dd, NULL));
            if (path == 1) ps_system_set_group(sg, 1u);
            if (path == 2) CHECK_OK(ps_world_add_system(w, &nonlocal_nop, NULL, NULL));
            CHECK_OK(ps_set_pinned(w, ids[1], 1));
            CHECK_OK(ps_set_pinned(w, ids[4], 1));
            CHECK_OK(ps_set_mass(w, ids[4], 7)); /* a pinned particle's mass may change */
            size_t r1, r4, r2;
            CHECK_OK(ps_row(w, ids[1], &r1));
            CHECK_OK(ps_row(w, ids[4], &r4));
            CHECK_OK(ps_row(w, ids[2], &r2));
            CHECK(ps_world_inv_masses(w)[r4] == 0 && ps_world_masses(w)[r4] == 7, "pinned: 1/m = 0");
            CHECK(ps_pinned(w, ids[1]) && !ps_pinned(w, ids[2]), "pinned query");
            ps_vec3 v1 = ps_world_velocities(w)[r1];
            CHECK(v1.x == 0 && v1.y == 0 && v1.z == 0, "pinning zeroes the velocity");
            ps_vec3 p1 = ps_world_positions(w)[r1], p4 = ps_world_positions(w)[r4];
            ps_vec3 p2 = ps_world_positions(w)[r2];
            for (int s = 0; s < 25; s++) CHECK_OK(ps_world_step(w, (ps_real)0.02, 2));
            ps_vec3 q1 = ps_world_positions(w)[r1], q4 = ps_world_positions(w)[r4];
            ps_vec3 q2 = ps_world_positions(w)[r2];
            ps_vec3 u1 = ps_world_velocities(w)[r1];
            CHECK(q1.x == p1.x && q1.y == p1.y && q1.z == p1.z, "%s path %d: pinned 1 moved",
                  integrators[k], path);
            CHECK(q4.x == p4.x && q4.y == p4.y && q4.z == p4.z, "%s path %d: pinned 4 moved",
                  integrators[k], path);
            CHECK(u1.x == 0 && u1.y == 0 && u1.z == 0, "pinned velocity stays 0");
            CHECK(q2.y < p2.y, "an unpinned particle falls");
            /* unpinned: mass back, it falls */
            CHECK_OK(ps_set_pinned(w, ids[4], 0));
            CHECK(ps_world_inv_masses(w)[r4] == (ps_real)1 / 7, "unpinned: 1/m back");
            CHECK_OK(ps_world_step(w, (ps_real)0.02, 1)); /* explicit Euler: x moves a step later */
            CHECK_OK(ps_world_step(w, (ps_real)0.02, 1));
            CHECK(ps_world_positions(w)[r4].y < p4.y, "unpinned particle falls");
            /* potential energy leaves pinned particles out */
            test_world_free(w);
        }
}

/* ps_world_compute_forces stores m g - kd v + k (w - v) per particle (every system in
 * one world; the reference evaluated in double; no gravity on a pinned particle). Folded
 * and accumulate paths, weights. */
TEST(compute_forces_matches_the_force_laws) {
    for (int path = 0; path < 2; path++) {
        ps_world *w = new_world("rk4", 16);
        CHECK(w != NULL, "world");
        if (!w) return;
        ps_id ids[NP];
        spawn_scene(w, ids, NULL);
        ps_gravity_def g = ps_gravity_def_default();
        g.g = v3(0.5, -9.81, -1.25);
        ps_drag_def dd = ps_drag_def_default();
        dd.kd = (ps_real)0.35;
        ps_wind_def wd = ps_wind_def_default();
        wd.velocity = v3(3, -1, 0.5);
        wd.k = (ps_real)0.8;
        ps_system *sg, *sd, *sw;
        CHECK_OK(ps_add_gravity(w, &g, &sg));
        CHECK_OK(ps_add_drag(w, &dd, &sd));
        CHECK_OK(ps_add_wind(w, &wd, &sw));
        const double wg = 1.5, wdr = 0.5, ww = 2;
        CHECK_OK(ps_system_set_weight(sg, (ps_real)wg));
        CHECK_OK(ps_system_set_weight(sd, (ps_real)wdr));
        CHECK_OK(ps_system_set_weight(sw, (ps_real)ww));
        if (path == 1) {
            ps_system_set_group(sg, 1u);
            ps_system_set_group(sd, 1u);
            ps_system_set_group(sw, 1u);
        }
        /* a pinned particle: no gravity (systems.h: m g on unpinned particles), and v = 0,
         * so only the wind's k w is left */
        CHECK_OK(ps_set_pinned(w, ids[2], 1));
        CHECK_OK(ps_world_compute_forces(w));
        const ps_vec3 *f = ps_world_forces(w), *v = ps_world_velocities(w);
        const ps_real *m = ps_world_masses(w);
        for (int i = 0; i < NP; i++) {
            double mg = i == 2 ? 0 : m[i];
            double fx = wg * mg * 0.5 - wdr * 0.35 * v[i].x + ww * 0.8 * (3 - v[i].x);
            double fy = wg * mg * -9.81 - wdr * 0.35 * v[i].y + ww * 0.8 * (-1 - v[i].y);
            double fz = wg * mg * -1.25 - wdr * 0.35 * v[i].z + ww * 0.8 * (0.5 - v[i].z);
            double s = 1 + fabs(fx) + fabs(fy) + fabs(fz);
            CHECK_CLOSE(f[i].x, fx, ROUND * s, "path %d row %d fx", path, i);
            CHECK_CLOSE(f[i].y, fy, ROUND * s, "path %d row %d fy", path, i);
            CHECK_CLOSE(f[i].z, fz, ROUND * s, "path %d row %d fz", path, i);
        }
        /* the state itself is not changed by evaluating forces */
        uint64_t h = ps_world_state_hash(w);
        CHECK_OK(ps_world_compute_forces(w));
        CHECK(ps_world_state_hash(w) == h, "compute_forces leaves x, v alone");
        test_world_free(w);
    }
}

/* Potential energy of gravity: -sum m g.x over unpinned particles, times the weight. */
TEST(gravity_potential_energy) {
    ps_world *w = new_world("verlet", 16);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_id ids[NP];
    spawn_scene(w, ids, NULL);
    CHECK(ps_world_potential_energy(w) == 0, "no system, no potential energy");
    ps_gravity_def g = ps_gravity_def_default();
    g.g = v3(1, -9.81, 2);
    ps_system *sg;
    CHECK_OK(ps_add_gravity(w, &g, &sg));
    CHECK_OK(ps_set_pinned(w, ids[3], 1));
    double pe = 0;
    for (int i = 0; i < NP; i++) {
        if (i == 3) continue;
        ps_vec3 x = ps_world_positions(w)[i];
        pe -= ps_world_masses(w)[i] * (1 * x.x - 9.81 * x.y + 2 * x.z);
    }
    CHECK_REL(ps_world_potential_energy(w), pe, ROUND, "-m g.x, pinned left out");
    CHECK_OK(ps_system_set_weight(sg, (ps_real)2.5));
    CHECK_REL(ps_world_potential_energy(w), 2.5 * pe, ROUND, "times the weight");
    /* kinetic energy: m v^2 / 2 over unpinned particles */
    double ke = 0;
    for (int i = 0; i < NP; i++) {
        if (i == 3) continue;
        ps_vec3 v = ps_world_velocities(w)[i];
        ke += 0.5 * ps_world_masses(w)[i] * (v.x * v.x + v.y * v.y + v.z * v.z);
    }
    CHECK_REL(ps_world_kinetic_energy(w), ke, ROUND, "kinetic energy");
    test_world_free(w);
}

/* Weights must be finite; a refused weight leaves the old one. */
TEST(weight_must_be_finite) {
    ps_world *w = new_world("verlet", 16);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_gravity_def g = ps_gravity_def_default();
    ps_system *s;
    CHECK_OK(ps_add_gravity(w, &g, &s));
    CHECK(ps_system_weight(s) == 1, "default weight 1");
    CHECK_OK(ps_system_set_weight(s, (ps_real)0.25));
    CHECK_STATUS(ps_system_set_weight(s, (ps_real)NAN), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_system_set_weight(s, (ps_real)INFINITY), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_system_set_weight(s, -(ps_real)INFINITY), PS_ERR_INVALID_ARG);
    CHECK(ps_system_weight(s) == (ps_real)0.25, "weight unchanged");
    CHECK_OK(ps_system_set_weight(s, -1)); /* negative weights are allowed: finite */
    CHECK_STATUS(ps_system_set_weight(NULL, 1), PS_ERR_INVALID_ARG);
    /* params: validated, refused ones leave the old params */
    ps_gravity_def bad = g;
    bad.g.x = (ps_real)NAN;
    CHECK_STATUS(ps_system_set_params(s, &bad), PS_ERR_INVALID_ARG);
    CHECK(((const ps_gravity_def *)ps_system_params(s))->g.y == g.g.y &&
          ((const ps_gravity_def *)ps_system_params(s))->g.x == 0, "params unchanged");
    ps_gravity_def g2 = g;
    g2.g.y = -1;
    CHECK_OK(ps_system_set_params(s, &g2));
    CHECK(((const ps_gravity_def *)ps_system_params(s))->g.y == -1, "params set");
    CHECK(ps_system_class_of(s) == &ps_gravity_class && ps_system_world(s) == w, "class, world");
    test_world_free(w);
}

/* Removing a system: the others keep their run order and the world behaves bitwise as
 * one that never had it; removing twice or a foreign system is refused. */
TEST(remove_system) {
    ps_world *a = new_world("rk4", 16), *b = new_world("rk4", 16);
    CHECK(a && b, "worlds");
    if (!a || !b) return;
    ps_id ia[NP], ib[NP];
    spawn_scene(a, ia, NULL);
    spawn_scene(b, ib, NULL);
    ps_gravity_def g = ps_gravity_def_default();
    ps_drag_def dd = ps_drag_def_default();
    dd.kd = 3; /* strong, so that a drag left behind would show */
    ps_wind_def wd = ps_wind_def_default();
    ps_system *ga, *da, *wa, *gb, *wb;
    CHECK_OK(ps_add_gravity(a, &g, &ga));
    CHECK_OK(ps_add_drag(a, &dd, &da));
    CHECK_OK(ps_add_wind(a, &wd, &wa));
    CHECK_OK(ps_add_gravity(b, &g, &gb));
    CHECK_OK(ps_add_wind(b, &wd, &wb));
    CHECK(ps_world_system_count(a) == 3, "three systems");
    CHECK_OK(ps_world_remove_system(a, da));
    CHECK(ps_world_system_count(a) == 2, "two left");
    CHECK(ps_world_system_at(a, 0) == ga && ps_world_system_at(a, 1) == wa, "order kept");
    CHECK(ps_world_system_at(a, 2) == NULL, "past the end");
    CHECK_STATUS(ps_world_remove_system(a, gb), PS_ERR_NOT_FOUND); /* another world's */
    CHECK_STATUS(ps_world_remove_system(a, NULL), PS_ERR_INVALID_ARG);
    for (int s = 0; s < 20; s++) {
        CHECK_OK(ps_world_step(a, (ps_real)0.01, 1));
        CHECK_OK(ps_world_step(b, (ps_real)0.01, 1));
    }
    CHECK(ps_world_state_hash(a) == ps_world_state_hash(b), "as if drag had never been there");
    /* a system added after a removal runs last */
    ps_system *d2;
    CHECK_OK(ps_add_drag(a, &dd, &d2));
    CHECK(ps_world_system_at(a, 2) == d2, "new system last");
    CHECK_OK(ps_world_remove_system(a, ga));
    CHECK(ps_world_system_at(a, 0) == wa && ps_world_system_at(a, 1) == d2, "order kept");
    CHECK(ps_find_system_class("gravity") == &ps_gravity_class &&
          ps_find_system_class("drag") == &ps_drag_class &&
          ps_find_system_class("wind") == &ps_wind_class, "built-in classes by name");
    CHECK(ps_find_system_class("no such thing") == NULL && ps_find_system_class(NULL) == NULL,
          "unknown class");
    test_world_free(a);
    test_world_free(b);
}

/* def.max_systems is a hard capacity: one more is PS_ERR_CAPACITY and nothing changes;
 * a removal makes room again. */
TEST(max_systems_capacity) {
    ps_world_def d = ps_world_def_default();
    d.max_systems = 3;
    ps_world *w = test_world(&d);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_gravity_def g = ps_gravity_def_default();
    ps_system *s[3], *extra = NULL;
    for (int i = 0; i < 3; i++) CHECK_OK(ps_add_gravity(w, &g, &s[i]));
    CHECK_STATUS(ps_add_gravity(w, &g, &extra), PS_ERR_CAPACITY);
    CHECK(extra == NULL && ps_world_system_count(w) == 3, "nothing added");
    CHECK(ps_world_last_error(w)[0] != '\0', "message");
    CHECK_OK(ps_world_remove_system(w, s[1]));
    CHECK_OK(ps_add_gravity(w, &g, &extra));
    CHECK(ps_world_system_count(w) == 3 && ps_world_system_at(w, 2) == extra, "room again");
    test_world_free(w);
}

/* Incomplete user classes are refused. */
TEST(bad_system_classes) {
    ps_world *w = new_world("verlet", 16);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_system_class c = nonlocal_nop;
    c.validate = NULL;
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.apply = NULL;
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.name = NULL;
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.phase = (ps_phase)7;
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.flags = PS_SYSTEM_LINEAR; /* without linear() */
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.params_size = 100000;
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    c = nonlocal_nop;
    c.params_size = 8; /* needs a def */
    CHECK_STATUS(ps_world_add_system(w, &c, NULL, NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_world_system_count(w) == 0, "nothing added");
    test_world_free(w);
}

int main(void) {
    RUN(two_half_gravities_equal_one);
    RUN(group_masks_limit_a_system);
    RUN(group_masks_every_builtin_system);
    RUN(disabled_system_does_nothing);
    RUN(pinned_particles_do_not_move);
    RUN(compute_forces_matches_the_force_laws);
    RUN(gravity_potential_energy);
    RUN(weight_must_be_finite);
    RUN(remove_system);
    RUN(max_systems_capacity);
    RUN(bad_system_classes);
    END();
}
