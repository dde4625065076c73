/* cdef copy of the whole-world part of include/particle/snapshot.h (ps_writer and
 * ps_reader, which the system class uses, are in 20_system.h). Used by
 * libparticle/_snapshot.py: World.snapshot(), World.restore(), pickling. */
size_t ps_world_save_size(ps_world *w);
ps_status ps_world_save(ps_world *w, void *buf, size_t cap, size_t *out_len);
ps_status ps_world_load(ps_world *w, const void *buf, size_t len);
ps_status ps_world_load_classes(ps_world *w, const void *buf, size_t len,
                                const struct ps_system_class *const *classes, size_t nclasses);
size_t ps_world_load_bound(const ps_world *w, size_t len);
ps_status ps_world_load_limit(ps_world *w, const void *buf, size_t len,
                              const struct ps_system_class *const *classes, size_t nclasses,
                              size_t max_bytes);
