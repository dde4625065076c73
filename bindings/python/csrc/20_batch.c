/* Whole-array helpers for the Python World: one C call per array instead of one per
 * particle, each all-or-nothing (every id is checked before anything changes). */

/* rows[i] = row of ids[i]; on a stale id stops with PS_ERR_STALE_ID and *bad = i. */
ps_status lp_rows(ps_world *w, size_t n, const ps_id *ids, int64_t *rows, size_t *bad) {
    for (size_t i = 0; i < n; i++) {
        size_t r;
        ps_status st = ps_row(w, ids[i], &r);
        if (st != PS_OK) {
            *bad = i;
            return st;
        }
        rows[i] = (int64_t)r;
    }
    return PS_OK;
}

/* alive[i] = 1 if ids[i] names a live particle, else 0. */
void lp_alive_batch(const ps_world *w, size_t n, const ps_id *ids, uint8_t *alive) {
    for (size_t i = 0; i < n; i++) alive[i] = (uint8_t)(ps_alive(w, ids[i]) ? 1 : 0);
}

/* The per-id setters: the C library's batch forms, all or nothing (world.h). */
ps_status lp_set_pinned_batch(ps_world *w, size_t n, const ps_id *ids, int pinned, size_t *bad) {
    return ps_set_pinned_batch(w, n, ids, pinned, bad);
}
ps_status lp_set_mass_batch(ps_world *w, size_t n, const ps_id *ids, const ps_real *mass,
                            size_t *bad) {
    return ps_set_mass_batch(w, n, ids, mass, bad);
}
ps_status lp_set_groups_batch(ps_world *w, size_t n, const ps_id *ids, const uint32_t *groups,
                              size_t *bad) {
    return ps_set_groups_batch(w, n, ids, groups, bad);
}

/* 1 if the library (and this extension) were compiled with the GSL integrator. */
int lp_built_with_gsl(void) {
#ifdef PS_WITH_GSL
    return 1;
#else
    return 0;
#endif
}
