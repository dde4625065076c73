/* The per-particle radius: the plugin column "radius" (particle/contacts.h). In the core
 * (it takes a mark and undoes it: spawning with radii is all or nothing), compiled out
 * with the contacts plugin by -DPS_NO_CONTACTS. */
#ifndef PS_NO_CONTACTS
#include "internal.h"
#include "particle/contacts.h"
#include "particle/grid.h"

static const char *const col_radius = "radius";

/* radius[0 .. n) are each 0 or finite in [PS_GRID_MIN_RADIUS / 2, PS_GRID_MAX_RADIUS / 2]
 * (a contact's grid cell is twice the largest); *any: one of them is > 0 */
static ps_status check_radii(ps_world *w, size_t n, const ps_real *radius, int *any) {
    *any = 0;
    for (size_t i = 0; i < n; i++) {
        const ps_real r = radius[i];
        if (!PS_ISFINITE(r) || !(r >= 0) || (r > 0 && !(2 * r >= PS_GRID_MIN_RADIUS)) ||
            !(2 * r <= PS_GRID_MAX_RADIUS))
            return ps__fail(w, PS_ERR_INVALID_ARG, "radius %zu must be 0 or finite in "
                            "[5e-16, 5e14], got %g", i, PS_RV(r));
        *any |= r > 0;
    }
    return PS_OK;
}

ps_status ps_set_radii(ps_world *w, size_t n, const ps_id *ids, const ps_real *radius) {
    if (!w) return PS_ERR_INVALID_ARG;
    if (n == 0) return PS_OK;
    if (!ids || !radius) return ps__fail(w, PS_ERR_INVALID_ARG, "set_radii: ids and radius must "
                                         "not be NULL");
    /* check everything first: all or nothing */
    int any;
    ps_status st = check_radii(w, n, radius, &any);
    if (st != PS_OK) return st;
    for (size_t i = 0; i < n; i++) {
        size_t row;
        if (ps_row(w, ids[i], &row) != PS_OK)
            return ps__fail(w, PS_ERR_STALE_ID, "set_radii: id %llu (index %zu) is not a live "
                            "particle", (unsigned long long)ids[i], i);
    }
    int idx;
    if (!any && ps_world_find_column(w, col_radius, &idx) != PS_OK) return PS_OK; /* all points */
    st = ps_world_add_column(w, col_radius, sizeof(ps_real), &idx);
    if (st != PS_OK) return st;
    ps_real *col = (ps_real *)ps_world_column(w, idx);
    for (size_t i = 0; i < n; i++) {
        size_t row;
        ps_row(w, ids[i], &row);
        col[row] = radius[i];
    }
    return PS_OK;
}

ps_status ps_spawn_sized(ps_world *w, size_t n, const ps_vec3 *pos, const ps_vec3 *vel,
                         const ps_real *mass, const uint32_t *groups, const ps_real *radius,
                         ps_id *out_ids) {
    PS__ENTER(w, PS__BUSY_EMIT);
    if (n && !radius) return ps__fail(w, PS_ERR_INVALID_ARG, "spawn_sized: radius is NULL");
    int any = 0, idx = -1;
    ps_status st = check_radii(w, n, radius, &any);
    if (st != PS_OK) return st;
    const ps__mark m = ps__mark_take(w);
    if (ps_world_find_column(w, col_radius, &idx) != PS_OK) {
        idx = -1;
        if (any) {
            st = ps_world_add_column(w, col_radius, sizeof(ps_real), &idx);
            if (st != PS_OK) return st;
        }
    }
    const size_t row0 = w->count;
    st = ps_spawn_batch(w, n, pos, vel, mass, groups, out_ids);
    if (st != PS_OK) {
        ps__mark_undo(w, &m); /* the column this call added, if any (the message stays) */
        return st;
    }
    if (idx >= 0) { /* new rows take the last rows' places, in order */
        ps_real *col = (ps_real *)ps_world_column(w, idx);
        for (size_t i = 0; i < n; i++) col[row0 + i] = radius[i];
    }
    return PS_OK;
}

const ps_real *ps_world_radii(ps_world *w) {
    int idx;
    if (!w || ps_world_find_column(w, col_radius, &idx) != PS_OK) return NULL;
    return (const ps_real *)ps_world_column(w, idx);
}
#else
typedef int ps__radius_compiled_out; /* ISO C: a translation unit is not empty */
#endif
