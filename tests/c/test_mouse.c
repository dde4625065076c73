/* The mouse spring (src/systems/mouse.c): grab / move / release.
 *
 * References (../shared/VALIDATION.md, "Springs and user interaction"; issue 6):
 * - the mouse spring is a damped spring of rest length 0 to a pointer that does not move
 *   during a step (mouse.h), so a grabbed particle obeys m x'' = -ks (x - p) - kd x' and,
 *   released from rest on a line through p, follows the underdamped closed form;
 * - exact API facts: grab picks the nearest unpinned particle of the group within the
 *   radius (or nothing: PS_ERR_NOT_FOUND, nothing changes), the others feel nothing
 *   (their state is compared bitwise), release stops the force (exactly zero);
 * - the zero-length case gives no force and no NaN; bad input changes nothing;
 * - save -> load -> continue is bit-identical (issue 3). */
#include <stdint.h>
#include "check.h"

#ifdef PS_NO_MOUSE
int main(void) {
    printf("test_mouse: the mouse is not in this build (PS_NO_MOUSE)\n");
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

static ps_world *mk(const char *integrator, size_t capacity) {
    ps_world_def d = ps_world_def_default();
    d.integrator = integrator;
    d.capacity = capacity;
    d.arena_extra = 4 * ps_mouse_arena_bytes();
#ifndef PS_NO_SPRING
    d.arena_extra += ps_springs_arena_bytes(64);
#endif
    return test_world(&d);
}

static ps_system *mouse(ps_world *w, double ks, double kd) {
    ps_mouse_def md = ps_mouse_def_default();
    md.ks = (ps_real)ks;
    md.kd = (ps_real)kd;
    ps_system *s = NULL;
    ps_status st = ps_add_mouse(w, &md, &s);
    CHECK(st == PS_OK, "ps_add_mouse: %s %s", ps_status_str(st), ps_world_last_error(w));
    return s;
}

static size_t row_of(ps_world *w, ps_id id) {
    size_t r = (size_t)-1;
    ps_row(w, id, &r);
    return r;
}

static ps_id spawn(ps_world *w, double x, double y, double z) {
    ps_vec3 p = v3(x, y, z);
    ps_id id = PS_NULL_ID;
    CHECK_OK(ps_spawn(w, &p, NULL, (ps_real)0.5, &id));
    return id;
}

static int vec_eq(ps_vec3 a, ps_vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

/* Nearest unpinned particle of the group within the radius; a far click finds nothing
 * and changes nothing; ties go to the lower row. Exact. */
TEST(grab_picks_nearest) {
    ps_world *w = mk("verlet", 16);
    ps_system *m = mouse(w, 10, 1);
    ps_id a = spawn(w, 0, 0, 0), b = spawn(w, 1, 0, 0), c = spawn(w, 1.2, 0, 0);
    ps_id pinned = spawn(w, 0.92, 0, 0);
    CHECK_OK(ps_set_pinned(w, pinned, 1));
    ps_id got = 0;
    ps_vec3 p = v3(0.9, 0, 0);
    CHECK_OK(ps_mouse_grab(m, &p, (ps_real)0.5, &got));
    CHECK(got == b && ps_mouse_held(m) == b, "nearest unpinned is b");
    /* far away: nothing, and the grab of b stands, pointer unchanged */
    ps_vec3 far = v3(10, 0, 0), ptr;
    CHECK_STATUS(ps_mouse_grab(m, &far, 1, &got), PS_ERR_NOT_FOUND);
    CHECK(got == PS_NULL_ID, "nothing found gives the null id");
    CHECK(ps_mouse_held(m) == b, "a failed grab changes nothing");
    CHECK_OK(ps_mouse_pointer(m, &ptr));
    CHECK(vec_eq(ptr, p), "pointer unchanged");
    /* infinite radius: the nearest anywhere */
    CHECK_OK(ps_mouse_grab(m, &far, (ps_real)INFINITY, &got));
    CHECK(got == c, "infinite radius reaches c");
    /* a tie (0.5 from a and from b) goes to the lower row */
    ps_vec3 mid = v3(0.5, 0, 0);
    CHECK_OK(ps_mouse_grab(m, &mid, 1, &got));
    CHECK(got == (row_of(w, a) < row_of(w, b) ? a : b), "tie to the lower row");
    /* the group: only particles whose groups match the mouse's */
    CHECK_OK(ps_set_groups(w, c, 2));
    ps_system_set_group(m, 2);
    CHECK_OK(ps_mouse_grab(m, &p, 5, &got));
    CHECK(got == c, "only group 2 is grabbable");
    CHECK_OK(ps_mouse_release(m));
    CHECK(ps_mouse_held(m) == PS_NULL_ID, "released");
    CHECK_OK(ps_mouse_release(m)); /* twice is fine */
    test_world_free(w);
}

/* The grabbed particle (m = 0.5, at rest 1 m from the pointer) follows
 * u(t) = e^(-g t) (cos(wd t) + (g / wd) sin(wd t)), g = kd / (2m), wd = sqrt(ks/m - g^2):
 * RK4 at h = 1e-3 (wd h = 4e-3), error ~ t wd (wd h)^4 / 120 ~ 1e-10 over 3 s, so 1e-9
 * (float: 1e-4, rounding of ~3000 steps). After 23 s it sits at the pointer within
 * e^(-g t) ~ 1e-6 (so 2e-6); moved, it follows the same way; the other particles never
 * change (no force on them: bitwise); after release the force is exactly zero. */
TEST(pulls_to_pointer) {
    ps_world *w = mk("rk4", 16);
    const double ks = 8, kd = 0.6, mass = 0.5, h = 1e-3;
    ps_system *m = mouse(w, ks, kd);
    ps_id other1 = spawn(w, 5, 5, 0);
    ps_id held = spawn(w, 1, 0, 0);
    ps_id other2 = spawn(w, -3, 2, 1);
    ps_vec3 o1 = ps_world_positions(w)[row_of(w, other1)];
    ps_vec3 o2 = ps_world_positions(w)[row_of(w, other2)];
    ps_vec3 origin = v3(0, 0, 0);
    ps_id got;
    CHECK_OK(ps_mouse_grab(m, &origin, 2, &got));
    CHECK(got == held, "grabbed the particle at 1 m");
    const double g = kd / (2 * mass), wd = sqrt(ks / mass - g * g);
    double maxerr = 0;
    for (int k = 1; k <= 3000; k++) {
        CHECK_OK(ps_world_step(w, (ps_real)h, 1));
        double t = k * h, u = exp(-g * t) * (cos(wd * t) + g / wd * sin(wd * t));
        double e = fabs(ps_world_positions(w)[row_of(w, held)].x - u);
        if (e > maxerr) maxerr = e;
    }
    CHECK(maxerr <= TOL(1e-9, 1e-4), "max |x - closed form| = %.3e", maxerr);
    for (int k = 0; k < 20000; k++) CHECK_OK(ps_world_step(w, (ps_real)h, 1));
    ps_vec3 x = ps_world_positions(w)[row_of(w, held)];
    CHECK(fabs(x.x) < 2e-6 && x.y == 0 && x.z == 0, "at the pointer: %g", (double)x.x);
    /* moved along the line of the spring, the particle follows (off that line it would
     * orbit: damping acts along the spring only, so the angular momentum about the
     * pointer is conserved, see mouse.h) */
    ps_vec3 target = v3(2, 0, 0);
    CHECK_OK(ps_mouse_move(m, &target));
    for (int k = 0; k < 25000; k++) CHECK_OK(ps_world_step(w, (ps_real)h, 1));
    x = ps_world_positions(w)[row_of(w, held)];
    CHECK(fabs(x.x - 2) < 2e-6 && x.y == 0 && x.z == 0, "followed the pointer: %g", (double)x.x);
    CHECK(vec_eq(ps_world_positions(w)[row_of(w, other1)], o1) &&
              vec_eq(ps_world_positions(w)[row_of(w, other2)], o2),
          "the others do not move");
    CHECK(vec_eq(ps_world_velocities(w)[row_of(w, other1)], origin) &&
              vec_eq(ps_world_velocities(w)[row_of(w, other2)], origin),
          "the others keep zero velocity");
    /* release: no force at all, the particle coasts */
    ps_world_velocities(w)[row_of(w, held)] = v3(0.25, 0, 0);
    CHECK_OK(ps_mouse_release(m));
    CHECK_OK(ps_world_compute_forces(w));
    ps_vec3 f = ps_world_forces(w)[row_of(w, held)];
    CHECK(f.x == 0 && f.y == 0 && f.z == 0, "no force after release");
    for (int k = 0; k < 100; k++) CHECK_OK(ps_world_step(w, (ps_real)h, 1));
    CHECK(ps_world_velocities(w)[row_of(w, held)].x == (ps_real)0.25, "coasts after release");
    test_world_free(w);
}

/* Despawns: the held particle going releases it; another particle going moves the held
 * one's row (swap-remove) and the force still lands on the held particle: at rest the
 * force is -ks (x - p), compared at relative 1e-12 (one rounding of the unit vector). */
TEST(despawn_and_rows) {
    ps_world *w = mk("verlet", 16);
    const double ks = 4;
    ps_system *m = mouse(w, ks, 1);
    ps_id a = spawn(w, 0, 0, 0), b = spawn(w, 1, 0, 0), c = spawn(w, 2, 0.8, 0);
    ps_vec3 p = v3(2, 0, 0);
    ps_id got;
    CHECK_OK(ps_mouse_grab(m, &p, (ps_real)1.5, &got));
    CHECK(got == c, "c is nearest to (2, 0, 0)");
    CHECK(row_of(w, c) == 2, "c is the last row");
    CHECK_OK(ps_despawn(w, a)); /* c moves into row 0 */
    CHECK(row_of(w, c) == 0 && ps_mouse_held(m) == c, "still holding c after its row moved");
    CHECK_OK(ps_world_compute_forces(w));
    ps_vec3 f = ps_world_forces(w)[row_of(w, c)];
    CHECK_CLOSE(f.y, -ks * 0.8, TOL(1e-12, 1e-5), "pulls c down towards the pointer");
    CHECK(f.x == 0 && f.z == 0, "along the spring only");
    ps_vec3 fb = ps_world_forces(w)[row_of(w, b)];
    CHECK(fb.x == 0 && fb.y == 0 && fb.z == 0, "b feels nothing");
    CHECK_OK(ps_despawn(w, c));
    CHECK(ps_mouse_held(m) == PS_NULL_ID, "despawning the held particle releases it");
    CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    CHECK(ps_world_positions(w)[row_of(w, b)].x == 1, "b unmoved");
    test_world_free(w);
}

/* Zero length: pointer exactly on the particle, moving or not: zero force, no NaN, and
 * the potential energy is 0; a stretched mouse spring has energy ks |l|^2 / 2. */
TEST(zero_length_and_energy) {
    ps_world *w = mk("rk4", 8);
    const double ks = 6;
    ps_system *m = mouse(w, ks, 2);
    ps_id a = spawn(w, 0.5, 0.25, -1);
    ps_vec3 at = v3(0.5, 0.25, -1);
    ps_id got;
    CHECK_OK(ps_mouse_grab(m, &at, 1, &got));
    ps_world_velocities(w)[row_of(w, a)] = v3(1, 0, 0);
    CHECK_OK(ps_world_compute_forces(w));
    ps_vec3 f = ps_world_forces(w)[row_of(w, a)];
    CHECK(f.x == 0 && f.y == 0 && f.z == 0, "no force at |l| = 0");
    CHECK(ps_world_potential_energy(w) == 0, "no energy at |l| = 0");
    for (int k = 0; k < 100; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    ps_vec3 q = v3(0.5, 1.25, -1);
    CHECK_OK(ps_mouse_move(m, &q));
    ps_vec3 x = ps_world_positions(w)[row_of(w, a)];
    double l2 = (x.x - 0.5) * (x.x - 0.5) + (x.y - 1.25) * (x.y - 1.25) + (x.z + 1) * (x.z + 1);
    CHECK_REL(ps_world_potential_energy(w), 0.5 * ks * l2, TOL(1e-12, 1e-5), "ks |l|^2 / 2");
    CHECK_OK(ps_mouse_release(m));
    CHECK(ps_world_potential_energy(w) == 0, "no energy after release");
    test_world_free(w);
}

/* Bad input: refused with its status, nothing changes (held particle, pointer). */
TEST(bad_input_rejected) {
    ps_world *w = mk("verlet", 8);
    ps_system *m = mouse(w, 10, 1);
    ps_id a = spawn(w, 0, 0, 0);
    ps_vec3 p = v3(0.1, 0, 0), ptr;
    ps_id got;
    CHECK_OK(ps_mouse_grab(m, &p, 1, &got));
    ps_vec3 bad = v3(NAN, 0, 0), inf = v3(0, INFINITY, 0);
    CHECK_STATUS(ps_mouse_grab(m, &bad, 1, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_grab(m, &inf, 1, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_grab(m, NULL, 1, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_grab(m, &p, 0, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_grab(m, &p, -1, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_grab(m, &p, (ps_real)NAN, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_move(m, &bad), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_move(m, NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_mouse_held(m) == a, "still held");
    CHECK_OK(ps_mouse_pointer(m, &ptr));
    CHECK(vec_eq(ptr, p), "pointer unchanged");
    CHECK(ps_world_last_error(w)[0] != '\0', "a message");
    /* a system of another class */
    ps_system *g;
    ps_gravity_def gd = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &gd, &g));
    CHECK_STATUS(ps_mouse_grab(g, &p, 1, &got), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_move(g, &p), PS_ERR_INVALID_ARG);
    CHECK_STATUS(ps_mouse_release(NULL), PS_ERR_INVALID_ARG);
    CHECK(ps_mouse_held(g) == PS_NULL_ID, "not a mouse");
    /* bad defs */
    size_t n = ps_world_system_count(w);
    ps_mouse_def md = ps_mouse_def_default();
    md.ks = -1;
    CHECK_STATUS(ps_add_mouse(w, &md, NULL), PS_ERR_INVALID_ARG);
    md = ps_mouse_def_default();
    md.kd = (ps_real)NAN;
    CHECK_STATUS(ps_add_mouse(w, &md, NULL), PS_ERR_INVALID_ARG);
    md.kd = (ps_real)INFINITY;
    CHECK_STATUS(ps_system_set_params(m, &md), PS_ERR_INVALID_ARG);
    CHECK(ps_world_system_count(w) == n, "no system added");
    CHECK(((const ps_mouse_def *)ps_system_params(m))->kd == 1, "params unchanged");
    test_world_free(w);
}

#ifndef PS_NO_SNAPSHOT
static unsigned char snap_buf[2][32 * 1024];

/* Save -> load -> continue with a held cloth corner: bit-identical hash, the same held
 * particle; the hook refuses a damaged state. */
TEST(save_load_continue) {
    ps_world *w = mk("verlet", 64);
    ps_gravity_def gd = ps_gravity_def_default();
    CHECK_OK(ps_add_gravity(w, &gd, NULL));
#if !defined(PS_NO_SPRING) && !defined(PS_NO_SPRING_BUILDERS)
    /* a 4 x 4 cloth when the build has springs and their builders, else 16 free particles */
    ps_spring_def sd = ps_spring_def_default();
    sd.max_springs = 64;
    ps_system *springs;
    CHECK_OK(ps_add_springs(w, &sd, &springs));
    ps_system *m = mouse(w, 20, 1);
    ps_cloth_def cd = ps_cloth_def_default();
    cd.nx = cd.ny = 4;
    ps_id ids[16];
    CHECK_OK(ps_cloth(w, springs, &cd, ids, NULL, NULL));
#else
    ps_system *m = mouse(w, 20, 1);
    ps_id ids[16];
    for (int k = 0; k < 16; k++) ids[k] = spawn(w, 0.1 * (k % 4), -0.1 * (k / 4), 0);
#endif
    ps_vec3 corner = ps_world_positions(w)[row_of(w, ids[15])];
    ps_id got;
    CHECK_OK(ps_mouse_grab(m, &corner, (ps_real)0.05, &got));
    CHECK(got == ids[15], "grabbed the bottom-right corner");
    ps_vec3 pull = v3(0.6, -0.5, 0.3);
    CHECK_OK(ps_mouse_move(m, &pull));
    for (int k = 0; k < 30; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    CHECK_OK(ps_despawn(w, ids[5])); /* rows move, the held corner among them */
    size_t len = 0;
    ps_status st = ps_world_save(w, snap_buf[0], sizeof snap_buf[0], &len);
    CHECK(st == PS_OK, "save: %s %s", ps_status_str(st), ps_world_last_error(w));
    for (int k = 0; k < 40; k++) CHECK_OK(ps_world_step(w, (ps_real)1e-3, 1));
    const uint64_t want = ps_world_state_hash(w);
    test_world_free(w);

    ps_world *w2 = mk("verlet", 64);
    st = ps_world_load(w2, snap_buf[0], len);
    CHECK(st == PS_OK, "load: %s %s", ps_status_str(st), ps_world_last_error(w2));
    ps_system *m2 = NULL;
    for (size_t i = 0; i < ps_world_system_count(w2); i++)
        if (ps_system_class_of(ps_world_system_at(w2, i)) == &ps_mouse_class)
            m2 = ps_world_system_at(w2, i);
    CHECK(m2 != NULL, "the mouse is restored");
    if (st != PS_OK || !m2) {
        test_world_free(w2);
        return;
    }
    CHECK(ps_mouse_held(m2) == ids[15], "still holding the corner");
    for (int k = 0; k < 40; k++) CHECK_OK(ps_world_step(w2, (ps_real)1e-3, 1));
    CHECK(ps_world_state_hash(w2) == want, "save -> load -> continue is bit-identical");
    /* the hook: round trip, then damaged versions */
    ps_writer wr = {snap_buf[1], sizeof snap_buf[1], 0, 0};
    CHECK_OK(ps_mouse_class.save(m2, w2, &wr));
    CHECK(wr.len == 4 + 8 + 3 * sizeof(ps_real), "hook size %zu", wr.len);
    unsigned char *b = snap_buf[1];
    /* 0: version; 1: held slot 2^31 + ... (no such particle); 2: pointer x with an
     * all-ones exponent (inf or NaN); 3: one byte short */
    const size_t xhi = 4 + 8 + sizeof(ps_real) - 1;
    for (int c = 0; c < 4; c++) {
        unsigned char keep[64];
        memcpy(keep, b, wr.len);
        if (c == 0) b[0] = 9;
        if (c == 1) b[4 + 3] = 0x7F;
        if (c == 2) {
            b[xhi] = 0x7F;
            b[xhi - 1] |= sizeof(ps_real) == 8 ? 0xF0 : 0x80;
        }
        ps_system *m3 = mouse(w2, 1, 1);
        ps_reader rd = {b, c == 3 ? wr.len - 1 : wr.len, 0, 0};
        CHECK(ps_mouse_class.load(m3, w2, &rd) != PS_OK, "damaged state %d refused", c);
        memcpy(b, keep, wr.len);
        ps_world_remove_system(w2, m3);
    }
    ps_system *m4 = mouse(w2, 1, 1);
    ps_reader good = {b, wr.len, 0, 0};
    CHECK_OK(ps_mouse_class.load(m4, w2, &good));
    CHECK(ps_mouse_held(m4) == ids[15], "hook round trip");
    test_world_free(w2);
}
#endif

int main(void) {
    RUN(grab_picks_nearest);
    RUN(pulls_to_pointer);
    RUN(despawn_and_rows);
    RUN(zero_length_and_energy);
    RUN(bad_input_rejected);
#ifndef PS_NO_SNAPSHOT
    RUN(save_load_continue);
#else
    SKIP(save_load_continue, "compiled out (PS_NO_SNAPSHOT)");
#endif
    END();
}
#endif
