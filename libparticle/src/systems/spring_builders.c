/* Builders over the spring system: a chain and a cloth. Part of the spring plugin
 * (spring_*.c: -DPS_NO_SPRING and the MCU plugin list treat it with spring.c). Public API
 * of spring.h and world.h only: each builder checks everything, reserves particles and
 * springs first, then spawns and connects, so that a failure leaves nothing behind. */
#include "particle/particle.h"
#include "particle/plugin.h"

/* -DPS_NO_SPRING_BUILDERS (firmware builds, spring.h): the spring force without its
 * builders: none of this is compiled. */
#if !defined(PS_NO_SPRING) && !defined(PS_NO_SPRING_BUILDERS)

static int finite_nonneg(ps_real v) { return PS_ISFINITE(v) && v >= 0; }

static ps_status check_springs(ps_world *w, ps_system *springs) {
    if (!springs || ps_system_class_of(springs) != &ps_spring_class)
        return ps_fail(w, PS_ERR_INVALID_ARG, "springs must be a spring system");
    if (ps_system_world(springs) != w)
        return ps_fail(w, PS_ERR_INVALID_ARG, "the spring system belongs to another world");
    return PS_OK;
}

/* Room for n more particles and m more springs, before anything is spawned. */
static ps_status reserve(ps_world *w, ps_system *springs, size_t n, size_t m) {
    if (n > 0x7FFFFFFFu - ps_world_count(w))
        return ps_fail(w, PS_ERR_CAPACITY, "too many particles");
    ps_status st = ps_world_reserve(w, ps_world_count(w) + n);
    if (st != PS_OK) return st;
    return ps_springs_reserve(springs, ps_springs_count(springs) + m);
}

/* Undo after an unexpected failure: drop the springs from `first`, despawn the ids. */
static ps_status undo(ps_world *w, ps_system *springs, size_t first, const ps_id *ids,
                      size_t spawned, ps_status st) {
    char msg[PS_ERROR_MAX];
    ps_world_save_error(w, msg, sizeof msg);
    while (ps_springs_count(springs) > first) {
        size_t last = ps_springs_count(springs) - 1;
        ps_springs_remove(springs, 1, &last);
    }
    ps_despawn_batch(w, spawned, ids);
    ps_world_set_error(w, msg);
    return st;
}

/* Particle k of n on the segment: (1 - t) start + t end, exactly start at k = 0 and
 * exactly end at k = n - 1. */
static ps_vec3 chain_point(const ps_vec3 *start, const ps_vec3 *end, size_t k, size_t n) {
    ps_real t = (ps_real)k / (ps_real)(n - 1), u = 1 - t;
    ps_vec3 p;
    p.x = u * start->x + t * end->x;
    p.y = u * start->y + t * end->y;
    p.z = u * start->z + t * end->z;
    return p;
}

ps_status ps_chain(ps_world *w, ps_system *springs, size_t n, const ps_vec3 *start,
                   const ps_vec3 *end, ps_real ks, ps_real kd, ps_real mass, ps_id *out_ids,
                   size_t *out_first_spring) {
    if (!w) return PS_ERR_INVALID_ARG;
    ps_status st = check_springs(w, springs);
    if (st != PS_OK) return st;
    if (n < 2 || n > 0x7FFFFFFFu)
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: n must be in [2, 2^31), got %zu", n);
    if (!start || !end || !out_ids)
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: start, end and out_ids must not be NULL");
    if (!ps_vec_finite(start) || !ps_vec_finite(end))
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: start and end must be finite");
    if (start->x == end->x && start->y == end->y && start->z == end->z)
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: start and end are the same point");
    if (!finite_nonneg(ks) || !finite_nonneg(kd))
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: ks and kd must be finite and >= 0, got %g "
                       "and %g", PS_RV(ks), PS_RV(kd));
    if (!PS_ISFINITE(mass) || !(mass > 0))
        return ps_fail(w, PS_ERR_INVALID_ARG, "chain: mass must be finite and > 0, got %g",
                       PS_RV(mass));
    /* Every spring's current length must be finite before anything is spawned (the
     * springs take it as their rest length, in the same arithmetic): spawning and then
     * despawning would still change the world (slot generations). */
    for (size_t k = 0; k + 1 < n; k++) {
        ps_vec3 a = chain_point(start, end, k, n), b = chain_point(start, end, k + 1, n);
        ps_real lx = a.x - b.x, ly = a.y - b.y, lz = a.z - b.z;
        if (!PS_ISFINITE(PS_SQRT(lx * lx + ly * ly + lz * lz)))
            return ps_fail(w, PS_ERR_INVALID_ARG,
                           "chain: spring %zu: the current length is not finite", k);
    }
    st = reserve(w, springs, n, n - 1);
    if (st != PS_OK) return st;
    size_t first = ps_springs_count(springs);
    for (size_t k = 0; k < n; k++) {
        ps_vec3 p = chain_point(start, end, k, n);
        st = ps_spawn(w, &p, NULL, mass, &out_ids[k]);
        if (st != PS_OK) return undo(w, springs, first, out_ids, k, st);
    }
    for (size_t k = 0; k + 1 < n; k++) {
        st = ps_springs_add_uniform(springs, 1, &out_ids[k], ks, kd, NULL);
        if (st != PS_OK) return undo(w, springs, first, out_ids, n, st);
    }
    if (out_first_spring) *out_first_spring = first;
    return PS_OK;
}

/* ---- cloth ------------------------------------------------------------------------ */

ps_cloth_def ps_cloth_def_default(void) {
    ps_cloth_def d;
    memset(&d, 0, sizeof d);
    d.nx = 10;
    d.ny = 10;
    d.spacing = PS_R(0.1);
    d.u.x = 1;
    d.v.y = -1;
    d.mass = PS_R(0.01);
    d.ks[PS_CLOTH_STRUCTURAL] = 500;
    d.ks[PS_CLOTH_SHEAR] = 200;
    d.ks[PS_CLOTH_BEND] = 50;
    d.kd[PS_CLOTH_STRUCTURAL] = PS_R(0.05);
    d.kd[PS_CLOTH_SHEAR] = PS_R(0.02);
    d.kd[PS_CLOTH_BEND] = PS_R(0.01);
    d.shear = 1;
    d.bend = 1;
    d.pin = PS_PIN_TOP_LEFT | PS_PIN_TOP_RIGHT;
    return d;
}

static ps_status check_cloth(const ps_cloth_def *d, char *msg, size_t n) {
    if (!d) { ps_format(msg, n, "cloth: def is NULL"); return PS_ERR_INVALID_ARG; }
    if (d->nx < 2 || d->ny < 2) {
        ps_format(msg, n, "cloth: nx and ny must be >= 2, got %u x %u", (unsigned)d->nx,
                  (unsigned)d->ny);
        return PS_ERR_INVALID_ARG;
    }
    if ((uint64_t)d->nx * d->ny > 0x7FFFFFFFu / 8u) {
        ps_format(msg, n, "cloth: %u x %u particles is too many", (unsigned)d->nx, (unsigned)d->ny);
        return PS_ERR_INVALID_ARG;
    }
    if (!PS_ISFINITE(d->spacing) || !(d->spacing > 0)) {
        ps_format(msg, n, "cloth: spacing must be finite and > 0, got %g", PS_RV(d->spacing));
        return PS_ERR_INVALID_ARG;
    }
    if (!ps_vec_finite(&d->origin) || !ps_vec_finite(&d->u) || !ps_vec_finite(&d->v)) {
        ps_format(msg, n, "cloth: origin, u and v must be finite");
        return PS_ERR_INVALID_ARG;
    }
    ps_real cx = d->u.y * d->v.z - d->u.z * d->v.y, cy = d->u.z * d->v.x - d->u.x * d->v.z,
            cz = d->u.x * d->v.y - d->u.y * d->v.x;
    if (cx == 0 && cy == 0 && cz == 0) {
        ps_format(msg, n, "cloth: u and v must be non-zero and not parallel");
        return PS_ERR_INVALID_ARG;
    }
    if (!PS_ISFINITE(d->mass) || !(d->mass > 0)) {
        ps_format(msg, n, "cloth: mass must be finite and > 0, got %g", PS_RV(d->mass));
        return PS_ERR_INVALID_ARG;
    }
    for (int k = 0; k < 3; k++)
        if (!finite_nonneg(d->ks[k]) || !finite_nonneg(d->kd[k])) {
            ps_format(msg, n, "cloth: ks[%d] and kd[%d] must be finite and >= 0, got %g and %g",
                      k, k, PS_RV(d->ks[k]), PS_RV(d->kd[k]));
            return PS_ERR_INVALID_ARG;
        }
    return PS_OK;
}

size_t ps_cloth_spring_count(const ps_cloth_def *d) {
    char msg[8];
    if (check_cloth(d, msg, sizeof msg) != PS_OK) return 0;
    size_t nx = d->nx, ny = d->ny;
    size_t m = (nx - 1) * ny + nx * (ny - 1);
    if (d->shear) m += 2 * (nx - 1) * (ny - 1);
    if (d->bend) m += (nx - 2) * ny + nx * (ny - 2);
    return m;
}

static int pinned_at(unsigned pin, size_t i, size_t j, size_t nx, size_t ny) {
    int top = j == 0, bottom = j == ny - 1, left = i == 0, right = i == nx - 1;
    return ((pin & PS_PIN_TOP_LEFT) && top && left) || ((pin & PS_PIN_TOP_RIGHT) && top && right) ||
           ((pin & PS_PIN_BOTTOM_LEFT) && bottom && left) ||
           ((pin & PS_PIN_BOTTOM_RIGHT) && bottom && right) || ((pin & PS_PIN_TOP_EDGE) && top) ||
           ((pin & PS_PIN_BOTTOM_EDGE) && bottom) || ((pin & PS_PIN_LEFT_EDGE) && left) ||
           ((pin & PS_PIN_RIGHT_EDGE) && right);
}

/* Particle (i, j) of the cloth. */
static ps_vec3 cloth_point(const ps_cloth_def *d, size_t i, size_t j) {
    const ps_real fi = (ps_real)i, fj = (ps_real)j;
    ps_vec3 p;
    p.x = d->origin.x + d->spacing * (fi * d->u.x + fj * d->v.x);
    p.y = d->origin.y + d->spacing * (fi * d->u.y + fj * d->v.y);
    p.z = d->origin.z + d->spacing * (fi * d->u.z + fj * d->v.z);
    return p;
}

/* The springs of particle (i, j) as their first end, in a fixed order: up to six other
 * ends (bi, bj) with their kind; returns how many. */
typedef struct cloth_nb { size_t bi, bj; int kind; } cloth_nb;
static int cloth_springs_of(const ps_cloth_def *d, size_t i, size_t j, cloth_nb out[6]) {
    const size_t nx = d->nx, ny = d->ny;
    struct { int ok, di, dj, kind; } nb[6] = {
        {i + 1 < nx, 1, 0, PS_CLOTH_STRUCTURAL},
        {j + 1 < ny, 0, 1, PS_CLOTH_STRUCTURAL},
        {d->shear && i + 1 < nx && j + 1 < ny, 1, 1, PS_CLOTH_SHEAR},
        {d->shear && i >= 1 && j + 1 < ny, -1, 1, PS_CLOTH_SHEAR},
        {d->bend && i + 2 < nx, 2, 0, PS_CLOTH_BEND},
        {d->bend && j + 2 < ny, 0, 2, PS_CLOTH_BEND}};
    int n = 0;
    for (int q = 0; q < 6; q++) {
        if (!nb[q].ok) continue;
        out[n].bi = (size_t)((ptrdiff_t)i + nb[q].di);
        out[n].bj = j + (size_t)nb[q].dj;
        out[n].kind = nb[q].kind;
        n++;
    }
    return n;
}

/* Every position and every spring's current length (the springs take it as their rest
 * length, in the same arithmetic) must be finite before anything is spawned: spawning
 * and then despawning would still change the world (slot generations). */
static ps_status check_cloth_geometry(ps_world *w, const ps_cloth_def *d) {
    for (size_t j = 0; j < d->ny; j++)
        for (size_t i = 0; i < d->nx; i++) {
            const ps_vec3 a = cloth_point(d, i, j);
            if (!ps_vec_finite(&a))
                return ps_fail(w, PS_ERR_INVALID_ARG, "cloth: particle (%zu, %zu): the position "
                               "origin + spacing (i u + j v) is not finite", i, j);
        }
    for (size_t j = 0; j < d->ny; j++)
        for (size_t i = 0; i < d->nx; i++) {
            const ps_vec3 a = cloth_point(d, i, j);
            cloth_nb nb[6];
            const int n = cloth_springs_of(d, i, j, nb);
            for (int q = 0; q < n; q++) {
                const ps_vec3 b = cloth_point(d, nb[q].bi, nb[q].bj);
                const ps_real lx = a.x - b.x, ly = a.y - b.y, lz = a.z - b.z;
                if (!PS_ISFINITE(PS_SQRT(lx * lx + ly * ly + lz * lz)))
                    return ps_fail(w, PS_ERR_INVALID_ARG, "cloth: the spring from particle "
                                   "(%zu, %zu) to (%zu, %zu): the current length is not finite",
                                   i, j, nb[q].bi, nb[q].bj);
            }
        }
    return PS_OK;
}

ps_status ps_cloth(ps_world *w, ps_system *springs, const ps_cloth_def *d, ps_id *out_ids,
                   size_t *out_first_spring, size_t *out_nsprings) {
    if (!w) return PS_ERR_INVALID_ARG;
    ps_status st = check_springs(w, springs);
    if (st != PS_OK) return st;
    char msg[PS_ERROR_MAX - 8];
    st = check_cloth(d, msg, sizeof msg);
    if (st != PS_OK) return ps_fail(w, st, "%s", msg);
    if (!out_ids) return ps_fail(w, PS_ERR_INVALID_ARG, "cloth: out_ids must not be NULL");
    st = check_cloth_geometry(w, d);
    if (st != PS_OK) return st;
    const size_t nx = d->nx, ny = d->ny, np = nx * ny, m = ps_cloth_spring_count(d);
    st = reserve(w, springs, np, m);
    if (st != PS_OK) return st;
    size_t first = ps_springs_count(springs);
    for (size_t j = 0; j < ny; j++)
        for (size_t i = 0; i < nx; i++) {
            const ps_vec3 p = cloth_point(d, i, j);
            size_t k = j * nx + i;
            st = ps_spawn(w, &p, NULL, d->mass, &out_ids[k]);
            if (st != PS_OK) return undo(w, springs, first, out_ids, k, st);
            if (pinned_at(d->pin, i, j, nx, ny)) st = ps_set_pinned(w, out_ids[k], 1);
            if (st != PS_OK) return undo(w, springs, first, out_ids, k + 1, st);
        }
    for (size_t j = 0; j < ny; j++)
        for (size_t i = 0; i < nx; i++) {
            ps_id pair[2];
            pair[0] = out_ids[j * nx + i];
            cloth_nb nb[6];
            const int n = cloth_springs_of(d, i, j, nb);
            for (int q = 0; q < n; q++) {
                pair[1] = out_ids[nb[q].bj * nx + nb[q].bi];
                st = ps_springs_add_uniform(springs, 1, pair, d->ks[nb[q].kind], d->kd[nb[q].kind],
                                            NULL);
                if (st != PS_OK) return undo(w, springs, first, out_ids, np, st);
            }
        }
    if (out_first_spring) *out_first_spring = first;
    if (out_nsprings) *out_nsprings = ps_springs_count(springs) - first;
    return PS_OK;
}

#else
typedef int ps__builders_disabled; /* ISO C wants a non-empty translation unit */
#endif
