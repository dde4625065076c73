/* A program outside the repository that uses the installed libparticle: built by
 * tests/install/run.sh with pkg-config and with CMake, linked statically and dynamically.
 *
 * Reference: a projectile under constant gravity, x(t) = x0 + v0 t, y(t) = y0 - g t^2 / 2
 * (closed form). Velocity Verlet (the default integrator) integrates a constant force
 * exactly, so after 60 steps of 1/60 s the only error is rounding: 1e-9 m in double,
 * 1e-3 m in float (60 steps of a 4-byte real, |y| ~ 10 m; ~1e-5 is typical). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <particle/particle.h>

static int fail(const char *what, ps_status st) {
    fprintf(stderr, "consumer: %s: %s\n", what, ps_status_str(st));
    return 1;
}

int main(void) {
    if (strcmp(ps_version(), PS_VERSION_STRING) != 0 || ps_version_number() != PS_VERSION_NUMBER) {
        fprintf(stderr, "consumer: library %s, headers %s\n", ps_version(), PS_VERSION_STRING);
        return 1;
    }
    if (ps_real_bytes() != sizeof(ps_real)) {
        fprintf(stderr, "consumer: ps_real of %u bytes, library %u\n", (unsigned)sizeof(ps_real),
                (unsigned)ps_real_bytes());
        return 1;
    }
    ps_world_def def = ps_world_def_default();
    ps_world *w;
    ps_status st = ps_world_create(&def, &w);
    if (st != PS_OK) return fail("ps_world_create", st);
    ps_vec3 p = {0, 10, 0}, v = {2, 0, 0};
    ps_id id;
    st = ps_spawn(w, &p, &v, 1, &id);
    if (st != PS_OK) return fail("ps_spawn", st);
    ps_gravity_def g = ps_gravity_def_default();
    st = ps_add_gravity(w, &g, NULL);
    if (st != PS_OK) return fail("ps_add_gravity", st);
    for (int i = 0; i < 60; i++) {
        st = ps_world_step(w, (ps_real)(1.0 / 60), 1);
        if (st != PS_OK) return fail("ps_world_step", st);
    }
    const ps_vec3 *x = ps_world_positions(w);
    double t = (double)ps_world_time(w), tol = sizeof(ps_real) == 8 ? 1e-9 : 1e-3;
    double ex = 2 * t, ey = 10 - 9.81 * t * t / 2;
    double dx = fabs((double)x[0].x - ex), dy = fabs((double)x[0].y - ey);
    ps_world_destroy(w);
    if (fabs(t - 1) > tol || dx > tol || dy > tol) {
        fprintf(stderr, "consumer: at t = %.9g: (%.9g, %.9g), closed form (%.9g, %.9g)\n", t,
                (double)x[0].x, (double)x[0].y, ex, ey);
        return 1;
    }
    printf("consumer: libparticle %s (%s): projectile at t = 1 s within %g m of the closed form\n",
           ps_version(), sizeof(ps_real) == 8 ? "double" : "float", tol);
    return 0;
}
