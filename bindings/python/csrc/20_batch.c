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

static ps_status lp_check_alive(ps_world *w, size_t n, const ps_id *ids, size_t *bad) {
    for (size_t i = 0; i < n; i++) {
        size_t r;
        ps_status st = ps_row(w, ids[i], &r); /* sets the world's message when stale */
        if (st != PS_OK) {
            *bad = i;
            return st;
        }
    }
    return PS_OK;
}

/* All or nothing: every id is checked first, then the setter (which can then only
 * fail for a reason that applies to every id alike: a busy world) runs for each. */
ps_status lp_set_pinned_batch(ps_world *w, size_t n, const ps_id *ids, int pinned, size_t *bad) {
    ps_status st = lp_check_alive(w, n, ids, bad);
    for (size_t i = 0; st == PS_OK && i < n; i++) st = ps_set_pinned(w, ids[i], pinned);
    return st;
}

/* masses: every id, then every mass against world.h's rule for ps_set_mass (finite,
 * > 0, with a finite, non-zero 1/m: a denormal mass is refused), before any row is
 * written; then ps_set_mass cannot refuse any of them. */
ps_status lp_set_mass_batch(ps_world *w, size_t n, const ps_id *ids, const ps_real *mass,
                            size_t *bad) {
    ps_status st = lp_check_alive(w, n, ids, bad);
    if (st != PS_OK) return st;
    for (size_t i = 0; i < n; i++) {
        const ps_real m = mass[i], inv = 1 / m;
        if (!(m > 0) || m - m != 0 || !(inv > 0) || inv - inv != 0) {
            *bad = i;
            return ps_set_mass(w, ids[i], m); /* refuses it, with the library's message */
        }
    }
    for (size_t i = 0; st == PS_OK && i < n; i++) st = ps_set_mass(w, ids[i], mass[i]);
    return st;
}

ps_status lp_set_groups_batch(ps_world *w, size_t n, const ps_id *ids, const uint32_t *groups,
                              size_t *bad) {
    ps_status st = lp_check_alive(w, n, ids, bad);
    for (size_t i = 0; st == PS_OK && i < n; i++) st = ps_set_groups(w, ids[i], groups[i]);
    return st;
}

/* 1 if the library (and this extension) were compiled with the GSL integrator. */
int lp_built_with_gsl(void) {
#ifdef PS_WITH_GSL
    return 1;
#else
    return 0;
#endif
}
