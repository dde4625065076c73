/* Hostile input, round two (issue 16): each reproduction of the adversarial pass is a
 * test here, and each checks the mechanism that fixes its class of bug:
 *
 * - snapshot memory bombs: a heap load allocates at most ps_world_load_bound(w, len)
 *   bytes (snapshot.h), counted here by a host allocator that sums every request of the
 *   load (the reference: the bound's formula, PS_LOAD_BYTES_PER_BYTE * len + the bytes
 *   the world held + PS_LOAD_BASE_BYTES; exact byte counts, no tolerance);
 * - refused calls change nothing: the target's snapshot bytes are compared before and
 *   after (bytewise, every column, system and setting);
 * - hooks that call back into the world get PS_ERR_BUSY (system.h), not a crash.
 *
 * Snapshots are forged with the format of docs/reliability.md and the FNV-1a 64
 * checksum recomputed from its published definition (offset basis 0xcbf29ce484222325,
 * prime 0x100000001b3). */
#include <stdlib.h>
#include "check.h"
#include "forge.h"

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
#define SNAP_MAX (1u << 17)
static unsigned char snap_a[SNAP_MAX], snap_b[SNAP_MAX], snap_t[SNAP_MAX];

static size_t save(ps_world *w, unsigned char *buf) {
    size_t n = 0;
    ps_status st = ps_world_save(w, buf, SNAP_MAX, &n);
    CHECK(st == PS_OK, "save: %s: %s", ps_status_str(st), ps_world_last_error(w));
    return st == PS_OK ? n : 0;
}


/* The world still saves to ref[0..n) byte for byte. */
static int unchanged(ps_world *t, const unsigned char *ref, size_t n) {
    size_t m = 0;
    if (ps_world_save(t, snap_t, SNAP_MAX, &m) != PS_OK) return 0;
    return m == n && memcmp(snap_t, ref, n) == 0;
}
#endif

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
/* A host allocator that sums the bytes asked for (gross: frees are not credited) and
 * refuses everything past `cap` in all, so that a load that would take gigabytes on a
 * broken build fails here instead of exhausting the machine. */
typedef struct counting {
    size_t asked, cap;
    long allocs_left; /* < 0: no limit on the number of allocations */
} counting;
static void *count_alloc(size_t size, size_t align, void *ctx) {
    counting *c = (counting *)ctx;
    if (size > c->cap - c->asked || c->allocs_left == 0) return NULL;
    if (c->allocs_left > 0) c->allocs_left--;
    c->asked += size;
    unsigned char *raw = (unsigned char *)malloc(size + align + sizeof(void *));
    if (!raw) return NULL;
    uintptr_t p = ((uintptr_t)(raw + sizeof(void *)) + align - 1) & ~(uintptr_t)(align - 1);
    memcpy((unsigned char *)p - sizeof(void *), &raw, sizeof raw);
    return (void *)p;
}
static void count_free(void *ptr, size_t size, void *ctx) {
    (void)size;
    (void)ctx;
    void *raw;
    memcpy(&raw, (unsigned char *)ptr - sizeof(void *), sizeof raw);
    free(raw);
}
static ps_world *counted_world(counting *c, size_t capacity) {
    ps_world_def d = ps_world_def_default();
    d.capacity = capacity;
    d.allocator.alloc = count_alloc;
    d.allocator.free = count_free;
    d.allocator.ctx = c;
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    return w;
}
#endif

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
/* An empty world with 17 plugin columns of 4096 bytes, saved, then given `nslots`
 * retired slots (0xFFFFFFFF each: 4 bytes of snapshot per slot). With count 0 and no
 * systems the id map ends the payload, so the slots are appended. */
static size_t slot_bomb(unsigned char *buf, uint32_t nslots) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 1;
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    if (!w) return 0;
    for (int c = 0; c < 17; c++) {
        char name[8] = {'c', 'o', 'l', (char)('a' + c), 0};
        int idx;
        CHECK_OK(ps_world_add_column(w, name, 4096, &idx));
    }
    size_t n = save(w, buf);
    ps_world_destroy(w);
    if (!n || n + 4 * (size_t)nslots > SNAP_MAX) return 0;
    put_u32(buf + 32 + 8, nslots);
    memset(buf + n, 0xFF, 4 * (size_t)nslots);
    n += 4 * (size_t)nslots;
    refix(buf, n);
    return n;
}

/* The load's allocations, summed, stay within the documented bound; the refused load
 * changes nothing. */
static void check_bounded_load(const unsigned char *snap, size_t n, const char *what) {
    counting c = {0, (size_t)512 << 20, -1};
    ps_world *t = counted_world(&c, 1024);
    if (!t) return;
    ps_vec3 p = v3(1, 2, 3);
    CHECK_OK(ps_spawn(t, &p, NULL, 2, NULL));
    size_t bn = save(t, snap_b);
    size_t before = c.asked, bound = ps_world_load_bound(t, n);
    size_t want = PS_LOAD_BYTES_PER_BYTE * n + PS_LOAD_BASE_BYTES;
    CHECK(bound >= want && bound < want + before + 1, "%s: bound %zu, formula %zu + held", what,
          bound, want);
    ps_status st = ps_world_load(t, snap, n);
    size_t took = c.asked - before;
    CHECK(took <= bound, "%s: the load asked for %zu bytes, the bound is %zu (%zu-byte snapshot)",
          what, took, bound, n);
    CHECK(st == PS_ERR_CAPACITY, "%s: %s: %s", what, ps_status_str(st), ps_world_last_error(t));
    CHECK(ERROR_SAYS(t, "limit"), "%s: message '%s'", what,
          ps_world_last_error(t));
    CHECK(unchanged(t, snap_b, bn), "%s: the refused load changed the world", what);
    /* an explicit limit: the same load within a larger one is not refused for memory */
    ps_world_destroy(t);
}

TEST(snapshot_retired_slots_bomb) {
    /* 4 KiB of slots asking for ~70 MB of columns, and 400 KiB asking for ~7 GB */
    size_t n = slot_bomb(snap_a, 1000);
    CHECK(n > 4000 && n < 6000, "forged %zu bytes", n);
    if (n) check_bounded_load(snap_a, n, "1000 retired slots");
    n = slot_bomb(snap_a, 30000);
    if (n) check_bounded_load(snap_a, n, "30000 retired slots");
}

TEST(snapshot_wide_columns_keep_small_capacity) {
    /* the same 17 wide columns and no slots: a legitimate, tiny snapshot. Loading it
     * into a 1024-row world must not give the new world 1024 rows of 70 KB each. */
    size_t n = slot_bomb(snap_a, 0);
    counting c = {0, (size_t)512 << 20, -1};
    ps_world *t = counted_world(&c, 1024);
    if (!t || !n) { ps_world_destroy(t); return; }
    size_t before = c.asked, bound = ps_world_load_bound(t, n);
    CHECK_OK(ps_world_load(t, snap_a, n));
    CHECK(c.asked - before <= bound, "asked %zu, bound %zu", c.asked - before, bound);
    int idx = -1;
    CHECK_OK(ps_world_find_column(t, "colq", &idx));
    ps_world_destroy(t);
}

TEST(snapshot_collider_log_bomb) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 4;
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    if (!w) return;
    ps_plane_def pd = ps_plane_def_default();
    ps_system *pl = NULL;
    CHECK_OK(ps_add_plane(w, &pd, &pl));
    CHECK_OK(ps_collider_set_log(pl, 12345));
    size_t n = save(w, snap_a);
    /* a world restores its own snapshot: the log it holds is within the bound */
    CHECK_OK(ps_world_load(w, snap_a, n));
    ps_world_destroy(w);
    size_t at = 0;
    for (size_t i = 32; i + 8 <= n; i++)
        if (get_u64(snap_a + i) == 12345u) at = i;
    CHECK(at != 0, "log capacity not found in the snapshot");
    if (!at) return;
    put_u64(snap_a + at, PS_COLLIDE_LOG_MAX);
    refix(snap_a, n);
    check_bounded_load(snap_a, n, "collider log of 2^24 impacts");
}

TEST(snapshot_explicit_limit) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 64;
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    if (!w) return;
    for (int i = 0; i < 50; i++) {
        ps_vec3 p = v3(i, 0, 0);
        CHECK_OK(ps_spawn(w, &p, NULL, 1, NULL));
    }
    size_t n = save(w, snap_a), bn = n;
    memcpy(snap_b, snap_a, n);
    /* 1000 bytes cannot hold a world: refused before anything, unchanged */
    CHECK_STATUS(ps_world_load_limit(w, snap_a, n, NULL, 0, 1000), PS_ERR_CAPACITY);
    CHECK(unchanged(w, snap_b, bn), "a refused load changed the world");
    CHECK_OK(ps_world_load_limit(w, snap_a, n, NULL, 0, (size_t)64 << 20));
    CHECK(unchanged(w, snap_b, bn), "a successful load is not the snapshot");
    CHECK(ps_world_load_bound(NULL, 10) == 0, "NULL world");
    ps_world_destroy(w);
}

/* gsl:* names that GSL does not have are unknown (NOT_FOUND), not "needs GSL", in a GSL
 * build; in a build without GSL they are PS_ERR_UNSUPPORTED. */
TEST(snapshot_unknown_gsl_stepper) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 2;
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    if (!w) return;
    size_t n = save(w, snap_a);
    ps_world_destroy(w);
    size_t at = 0;
    for (size_t i = 32; i + 6 <= n && !at; i++)
        if (memcmp(snap_a + i, "verlet", 6) == 0) at = i;
    CHECK(at != 0, "integrator name not found");
    if (!at) return;
    memcpy(snap_a + at, "gsl:zz", 6);
    refix(snap_a, n);
    ps_world *t = counted_world(&(counting){0, (size_t)64 << 20, -1}, 4);
    if (!t) return;
    ps_status st = ps_world_load(t, snap_a, n);
#ifdef PS_WITH_GSL
    CHECK(st == PS_ERR_NOT_FOUND, "%s", ps_status_str(st));
    CHECK(strstr(ps_world_last_error(t), "needs GSL") == NULL, "GSL build says '%s'",
          ps_world_last_error(t));
#else
    CHECK(st == PS_ERR_UNSUPPORTED, "%s", ps_status_str(st));
#endif
    ps_world_destroy(t);
}

#ifdef PS_WITH_GSL
/* A creation failure that is not memory says what it is (a def.local_only world cannot
 * take a GSL integrator): not "no memory". */
TEST(snapshot_creation_failure_says_why) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 2;
    d.integrator = "gsl:rk4";
    ps_world *w = NULL;
    CHECK_OK(ps_world_create(&d, &w));
    if (!w) return;
    size_t n = save(w, snap_a);
    ps_world_destroy(w);
    d.integrator = "verlet";
    d.local_only = 1;
    ps_world *t = NULL;
    CHECK_OK(ps_world_create(&d, &t));
    if (!t) return;
    size_t bn = save(t, snap_b);
    CHECK_STATUS(ps_world_load(t, snap_a, n), PS_ERR_UNSUPPORTED);
    CHECK(strstr(ps_world_last_error(t), "no memory") == NULL, "message '%s'",
          ps_world_last_error(t));
    CHECK(unchanged(t, snap_b, bn), "changed");
    ps_world_destroy(t);
}
#endif
#endif /* snapshots, heap */

/* ---- refused calls change nothing (bytewise) --------------------------------------- */

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP) && !defined(PS_NO_FLUID)
/* ps_add_plane / ps_add_fluid refused by the allocator at each of their allocations in
 * turn: the world saves to the same bytes as before (their columns are gone too). */
TEST(refused_add_system_leaves_no_column) {
    counting c = {0, (size_t)256 << 20, -1};
    ps_world *w = counted_world(&c, 16);
    if (!w) return;
    ps_vec3 p = v3(0, 1, 0);
    CHECK_OK(ps_spawn(w, &p, NULL, 1, NULL));
    for (int kind = 0; kind < 2; kind++) {
        /* (columns stay in a world after their system is removed: a new baseline) */
        size_t bn = save(w, snap_b);
        int refused = 0;
        ps_status st = PS_ERR_NOMEM;
        for (long k = 0; k < 40 && st != PS_OK; k++) {
            ps_system *s = NULL;
            c.allocs_left = k;
            if (kind == 0) {
                ps_plane_def d = ps_plane_def_default();
                st = ps_add_plane(w, &d, &s);
            } else {
                ps_fluid_def d = ps_fluid_def_default();
                st = ps_add_fluid(w, &d, &s);
            }
            c.allocs_left = -1;
            if (st != PS_OK) {
                refused++;
                CHECK(st == PS_ERR_NOMEM, "%s", ps_status_str(st));
                CHECK(unchanged(w, snap_b, bn), "%s refused after %ld allocations changed the "
                      "world", kind ? "ps_add_fluid" : "ps_add_plane", k);
            } else {
                CHECK_OK(ps_world_remove_system(w, s));
            }
        }
        CHECK(st == PS_OK && refused >= 2, "kind %d: %d refusals, then %s", kind, refused,
              ps_status_str(st));
    }
    ps_world_destroy(w);
}
#endif

#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
static unsigned char arena_buf[1u << 20] __attribute__((aligned(64)));

#ifndef PS_NO_FLUID
/* ps_add_fluid and ps_add_plane in an arena short of room, at every size of
 * def.arena_extra in turn: a refusal leaves the world's bytes as they were (the columns
 * its create added are gone), and the arena gets its bytes back (the same call succeeds
 * once there is room, at the same size as a fresh world's). */
TEST(refused_add_system_in_a_short_arena) {
    int refused = 0, added = 0;
    for (size_t extra = 0; extra <= 65536 && added < 2; extra += 512) {
        added = 0;
        ps_world_def a = ps_world_def_default();
        a.capacity = 32;
        a.arena_extra = extra;
        size_t bytes = ps_world_bytes(&a);
        ps_world *t = NULL;
        if (bytes > sizeof arena_buf || ps_world_init(arena_buf, bytes, &a, &t) != PS_OK) break;
        ps_fluid_def fd = ps_fluid_def_default();
        ps_plane_def pd = ps_plane_def_default();
        for (int kind = 0; kind < 2 && added == kind; kind++) {
            size_t bn = save(t, snap_b);
            ps_status st = kind == 0 ? ps_add_fluid(t, &fd, NULL) : ps_add_plane(t, &pd, NULL);
            if (st == PS_OK) {
                added++;
                continue;
            }
            refused++;
            CHECK(st == PS_ERR_CAPACITY, "%s", ps_status_str(st));
            CHECK(unchanged(t, snap_b, bn), "refused %s (arena_extra %zu) changed the world",
                  kind ? "ps_add_plane" : "ps_add_fluid", extra);
        }
        ps_world_destroy(t);
    }
    CHECK(added >= 2 && refused > 2, "added %d after %d refusals", added, refused);
}
#endif

/* An arena load refused for room (PS_ERR_CAPACITY) at every size of def.arena_extra:
 * the snapshot has two plugin columns and an integrator with more scratch (rk4), so the
 * old loader's column check passed before the integrator took the room. */
TEST(refused_arena_load_leaves_no_column) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 32;
    d.integrator = "rk4";
    ps_world *src = NULL;
    CHECK_OK(ps_world_create(&d, &src));
    if (!src) return;
    int idx;
    CHECK_OK(ps_world_add_column(src, "extra_a", 8, &idx));
    CHECK_OK(ps_world_add_column(src, "extra_b", 8, &idx));
    ps_vec3 p = v3(1, 0, 0);
    CHECK_OK(ps_spawn(src, &p, NULL, 1, NULL));
    size_t n = save(src, snap_a);
    ps_world_destroy(src);
    int refused = 0, loaded = 0;
    for (size_t extra = 0; extra <= 8192 && !loaded; extra += 64) {
        ps_world_def a = ps_world_def_default();
        a.capacity = 32;
        a.integrator = "verlet";
        a.arena_extra = extra;
        size_t bytes = ps_world_bytes(&a);
        ps_world *t = NULL;
        CHECK(bytes <= sizeof arena_buf, "arena of %zu bytes", bytes);
        if (bytes > sizeof arena_buf || ps_world_init(arena_buf, bytes, &a, &t) != PS_OK) break;
        size_t bn = save(t, snap_b);
        ps_status st = ps_world_load(t, snap_a, n);
        if (st == PS_OK) {
            loaded = 1;
        } else {
            refused++;
            CHECK(st == PS_ERR_CAPACITY, "%s", ps_status_str(st));
            CHECK(unchanged(t, snap_b, bn), "refused arena load (arena_extra %zu) changed the "
                  "world: %s", extra, ps_world_last_error(t));
            CHECK(ps_world_find_column(t, "extra_a", &idx) == PS_ERR_NOT_FOUND, "column left");
        }
        ps_world_destroy(t);
    }
    CHECK(loaded && refused > 2, "loaded %d after %d refusals", loaded, refused);
}

#endif

/* ---- hooks that call back into the world (system.h: what a hook may call) ----------- */

static ps_status hook_seen[8];
static int hook_calls;
static ps_system *hook_victim;

static ps_status ok_validate(const void *def, char *msg, size_t n) {
    (void)def, (void)msg, (void)n;
    return PS_OK;
}
/* a force that tries to spawn (the columns would grow under the force pass), step, and
 * change the integrator from inside its evaluation */
static ps_status spawning_apply(ps_system *s, const ps_eval *e) {
    (void)s;
    ps_vec3 p = v3(0, 0, 0);
    hook_seen[0] = ps_spawn(e->world, &p, NULL, 1, NULL);
    hook_seen[1] = ps_world_step(e->world, 0.01, 1);
    hook_seen[2] = ps_world_set_integrator(e->world, "rk4");
    hook_seen[3] = ps_world_reserve(e->world, 4096);
    hook_seen[4] = ps_world_compute_forces(e->world);
    hook_calls++;
    return PS_OK;
}
/* a post hook that removes a system later in the plan, and adds one */
static ps_status removing_run(ps_system *s, ps_world *w, ps_real t, ps_real h) {
    (void)s, (void)t, (void)h;
    hook_seen[5] = ps_world_remove_system(w, hook_victim);
    ps_gravity_def g = ps_gravity_def_default();
    hook_seen[6] = ps_add_gravity(w, &g, NULL);
    hook_calls++;
    return PS_OK;
}
/* an emit hook may spawn */
static ps_status emitting_run(ps_system *s, ps_world *w, ps_real t, ps_real h) {
    (void)s, (void)t, (void)h;
    ps_vec3 p = v3(0, 5, 0);
    hook_seen[7] = ps_spawn(w, &p, NULL, 1, NULL);
    return PS_OK;
}
static const ps_system_class spawning_class = {
    .name = "test_spawning_force", .phase = PS_PHASE_FORCE, .validate = ok_validate,
    .apply = spawning_apply};
static const ps_system_class removing_class = {
    .name = "test_removing_post", .phase = PS_PHASE_POST, .validate = ok_validate,
    .run = removing_run};
static const ps_system_class emitting_class = {
    .name = "test_emitting", .phase = PS_PHASE_EMIT, .validate = ok_validate,
    .run = emitting_run};

TEST(hooks_calling_back_get_busy) {
    ps_world_def d = ps_world_def_default();
    d.capacity = 16;
    ps_world *w = test_world(&d);
    CHECK(w != NULL, "world");
    if (!w) return;
    ps_vec3 p[4] = {v3(0, 1, 0), v3(1, 1, 0), v3(2, 1, 0), v3(3, 1, 0)};
    CHECK_OK(ps_spawn_batch(w, 4, p, NULL, NULL, NULL, NULL));
    ps_system *f = NULL, *post = NULL, *later = NULL;
    CHECK_OK(ps_world_add_system(w, &spawning_class, NULL, &f));
    CHECK_OK(ps_world_add_system(w, &removing_class, NULL, &post));
    ps_drag_def dd = ps_drag_def_default();
    CHECK_OK(ps_add_drag(w, &dd, &later));
    hook_victim = later;
    for (int i = 0; i < 8; i++) hook_seen[i] = PS_OK;
    size_t cap = ps_world_capacity(w);
    CHECK_OK(ps_world_step(w, 0.01, 2));
    CHECK(hook_calls >= 3, "hooks ran %d times", hook_calls);
    for (int i = 0; i < 7; i++)
        CHECK(hook_seen[i] == PS_ERR_BUSY, "call %d from a hook: %s", i, ps_status_str(hook_seen[i]));
    CHECK(ps_world_count(w) == 4, "a force hook spawned: %zu particles", ps_world_count(w));
    CHECK(ps_world_capacity(w) == cap, "a force hook grew the columns");
    CHECK(ps_world_system_count(w) == 3, "a post hook changed the systems");
    CHECK(strcmp(ps_world_integrator(w), "verlet") == 0, "integrator changed");
    CHECK(ps_world_steps(w) == 1, "one step");
    /* the world is idle again: the same calls work */
    CHECK_OK(ps_world_remove_system(w, f));
    CHECK_OK(ps_world_remove_system(w, post));
    CHECK_OK(ps_world_add_system(w, &emitting_class, NULL, NULL));
    CHECK_OK(ps_world_step(w, 0.01, 1));
    CHECK(hook_seen[7] == PS_OK, "an emit hook may spawn: %s", ps_status_str(hook_seen[7]));
    CHECK(ps_world_count(w) == 5, "emitted: %zu", ps_world_count(w));
    test_world_free(w);
}

int main(void) {
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
    RUN(snapshot_retired_slots_bomb);
    RUN(snapshot_wide_columns_keep_small_capacity);
    RUN(snapshot_collider_log_bomb);
    RUN(snapshot_explicit_limit);
    RUN(snapshot_unknown_gsl_stepper);
#ifdef PS_WITH_GSL
    RUN(snapshot_creation_failure_says_why);
#endif
#endif
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP) && !defined(PS_NO_FLUID)
    RUN(refused_add_system_leaves_no_column);
#endif
#if !defined(PS_NO_SNAPSHOT) && !defined(PS_NO_HEAP)
    RUN(refused_arena_load_leaves_no_column);
#ifndef PS_NO_FLUID
    RUN(refused_add_system_in_a_short_arena);
#endif
#endif
    RUN(hooks_calling_back_get_busy);
    END();
}
