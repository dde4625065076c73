/* libparticle — snapshots: the whole world as bytes (save games, replays, rollback).
 *
 * ps_writer / ps_reader are the little-endian streams that plugins use in their
 * save/load hooks. A writer with buf == NULL only counts (ps_writer.len is the size).
 *
 * Build switch -DPS_NO_SNAPSHOT (firmware; docs/mcu.md): snapshots are compiled out:
 * src/core/snapshot.c, src/core/stream.c and every built-in plugin's save/load hooks.
 * Every function of this header then does not exist (and is not declared: using one is
 * a compile error, not a surprise at run time); the two stream types stay, for the
 * save/load members of ps_system_class, which a class then leaves NULL. A plugin's own
 * hooks go under #ifndef PS_NO_SNAPSHOT, as the built-in plugins' do. The library and
 * everything built on it must agree on the switch.
 *
 * Thread safety: saving reads the world and loading changes it: either one runs only
 * while no other call on that world runs. A snapshot's bytes are the caller's. */
#ifndef PARTICLE_SNAPSHOT_H
#define PARTICLE_SNAPSHOT_H

#include "world.h"

struct ps_system_class; /* system.h */

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ps_writer {
    unsigned char *buf; /* NULL: count only */
    size_t cap, len;
    int overflow;       /* set when a write did not fit in cap */
} ps_writer;

typedef struct ps_reader {
    const unsigned char *buf;
    size_t len, pos;
    int error;          /* set when a read ran past len or a value was bad */
} ps_reader;

#ifndef PS_NO_SNAPSHOT
void ps_write_bytes(ps_writer *w, const void *p, size_t n);
void ps_write_u32(ps_writer *w, uint32_t v);
void ps_write_u64(ps_writer *w, uint64_t v);
void ps_write_real(ps_writer *w, ps_real v); /* as its IEEE bits, little-endian */

void ps_read_bytes(ps_reader *r, void *p, size_t n); /* zeroes p on error */
uint32_t ps_read_u32(ps_reader *r);
uint64_t ps_read_u64(ps_reader *r);
ps_real ps_read_real(ps_reader *r);

/* ---- whole-world snapshots (src/core/snapshot.c; format in docs/reliability.md) ----
 *
 * A snapshot holds everything that decides the future of the world: every column
 * (built-in and plugin columns, by name), the id map (slot generations, rows, free
 * list), every system (class name, weight, group, enabled, params, and what its save
 * hook wrote), the integrator, tolerances, substeps, guard, time, step count and the
 * random stream. Loading it and stepping gives bit-identical results to the world
 * that was saved (same build). Format: "LPSN", version, precision, little-endian,
 * FNV-1a 64 checksum over all of it.
 *
 * Saving needs no memory; it fails (PS_ERR_UNSUPPORTED) only for a system whose
 * class has create() but no save/load hooks. */

/* Bytes ps_world_save needs now; 0 if the world cannot be saved (message set). */
size_t ps_world_save_size(ps_world *w);

/* Writes the snapshot into buf (cap bytes). *out_len (may be NULL) gets the size
 * needed, also when the answer is PS_ERR_CAPACITY (buf too small, nothing written
 * that matters). */
ps_status ps_world_save(ps_world *w, void *buf, size_t cap, size_t *out_len);

/* Replaces the whole world w with the snapshot. Everything is parsed and validated
 * first: damaged, truncated, foreign or garbage bytes answer PS_ERR_CORRUPT; a
 * snapshot of the other precision (float vs double) or naming an integrator this
 * build lacks answers PS_ERR_UNSUPPORTED; a system class that cannot be found,
 * PS_ERR_NOT_FOUND. On any error w is unchanged.
 * Heap worlds: the new state is built in fresh memory and swapped in at the end
 * (PS_ERR_NOMEM if that memory is refused). Arena worlds: loaded in place if it fits
 * (count, slots, systems, columns, scratch, guard), else PS_ERR_CAPACITY.
 * After success every ps_system pointer and column pointer obtained from w before is
 * invalid: fetch them again (ps_world_system_at, in the saved order).
 * System classes are looked up by name: first in the classes of the systems w holds
 * right now, then among the built-in ones (ps_find_system_class). */
ps_status ps_world_load(ps_world *w, const void *buf, size_t len);

/* ps_world_load that also looks in classes[0 .. nclasses-1] first: how a world
 * restores user plugins into a world that does not hold them yet. */
ps_status ps_world_load_classes(ps_world *w, const void *buf, size_t len,
                                const struct ps_system_class *const *classes, size_t nclasses);

/* The memory a heap load may take. A snapshot is untrusted input: a few kilobytes that
 * name many slots, wide plugin columns or a huge table (a collider log) must not make
 * the loader allocate gigabytes. Everything a heap load allocates for the new state --
 * the world, its columns, id map and scratch, every system's create and load hooks --
 * is counted before it is allocated; a load that would go past max_bytes answers
 * PS_ERR_CAPACITY and changes nothing (the rows it needs are checked against the limit
 * before anything is allocated at all). max_bytes 0 means the default bound,
 * ps_world_load_bound(w, len):
 *   PS_LOAD_BYTES_PER_BYTE * len + (the bytes w holds now) + PS_LOAD_BASE_BYTES
 * so a world always restores its own snapshots, and a fresh world restores any snapshot
 * whose state is about its own size. (GSL's solver objects, which GSL allocates itself,
 * come on top: about 4 doubles per state component.) Arena worlds never allocate beyond
 * their arena: max_bytes does not apply to them. ps_world_load and
 * ps_world_load_classes use the default bound. */
#define PS_LOAD_BYTES_PER_BYTE 16
#define PS_LOAD_BASE_BYTES ((size_t)1 << 20)
size_t ps_world_load_bound(const ps_world *w, size_t len); /* 0 for a NULL world */
ps_status ps_world_load_limit(ps_world *w, const void *buf, size_t len,
                              const struct ps_system_class *const *classes, size_t nclasses,
                              size_t max_bytes);
#endif /* PS_NO_SNAPSHOT */

#ifdef __cplusplus
}
#endif
#endif
