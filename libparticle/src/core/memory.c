/* Where the world's memory comes from: the host allocator, the C library's malloc
 * (heap builds only), or the one arena of a fixed-capacity world (a bump allocator
 * whose most recent block can be given back). */
#include "internal.h"
#ifndef PS_NO_HEAP
#include <stdlib.h>
#endif

#define PS_ALIGN 64 /* every block: a cache line, so columns never share one */

/* AddressSanitizer builds (SANITIZE=1, the fuzzer): an arena's memory that is not in a
 * live block -- the gaps between blocks, the unused tail, blocks given back -- is
 * poisoned, so overruns inside the arena are caught like heap overruns. */
#if defined(__SANITIZE_ADDRESS__)
#define PS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PS_ASAN 1
#endif
#endif
#ifdef PS_ASAN
#include <sanitizer/asan_interface.h>
#define PS_POISON(p, n) ASAN_POISON_MEMORY_REGION((p), (n))
#define PS_UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION((p), (n))
#else
#define PS_POISON(p, n) ((void)(p), (void)(n))
#define PS_UNPOISON(p, n) ((void)(p), (void)(n))
#endif

/* Everything after the world's header back to the caller (destroy, failed init). */
void ps__arena_unpoison(ps_world *w) {
    size_t head = ps__align_up(sizeof(ps_world), PS_ALIGN);
    if (w && w->arena && w->arena_size > head)
        PS_UNPOISON(w->arena_base + head, w->arena_size - head);
}

#ifndef PS_NO_HEAP
/* malloc-backed aligned allocation (C99 has no aligned_alloc): the pointer malloc
 * returned is kept just below the aligned block. */
static void *heap_alloc(size_t size, size_t align, void *ctx) {
    (void)ctx;
    if (size > (size_t)-1 - align - sizeof(void *)) return NULL;
    unsigned char *raw = (unsigned char *)malloc(size + align + sizeof(void *));
    if (!raw) return NULL;
    uintptr_t p = (uintptr_t)(raw + sizeof(void *));
    p = (p + (align - 1)) & ~(uintptr_t)(align - 1);
    memcpy((unsigned char *)p - sizeof(void *), &raw, sizeof raw);
    return (void *)p;
}

static void heap_free(void *ptr, size_t size, void *ctx) {
    (void)size;
    (void)ctx;
    if (!ptr) return;
    void *raw;
    memcpy(&raw, (unsigned char *)ptr - sizeof(void *), sizeof raw);
    free(raw);
}

ps_allocator ps__default_allocator(void) {
    ps_allocator a = {heap_alloc, heap_free, NULL};
    return a;
}
#endif

void *ps__alloc(ps_world *w, size_t size) {
    if (size == 0) size = 1;
    if (w->arena) {
        size_t at = ps__align_up(w->arena_used, PS_ALIGN);
        if (at > w->arena_size || size > w->arena_size - at) return NULL;
        PS_POISON(w->arena_base + w->arena_used, w->arena_size - w->arena_used);
        PS_UNPOISON(w->arena_base + at, size);
        w->arena_used = at + size;
        return w->arena_base + at;
    }
    void *p = w->alloc.alloc(size, PS_ALIGN, w->alloc.ctx);
#ifndef PS_NO_SNAPSHOT
    if (p) w->heap_bytes += size; /* what the world holds: the snapshot load's bound */
#endif
    return p;
}

void ps__free(ps_world *w, void *p, size_t size) {
    if (!p) return;
    if (w->arena) {
        /* only the most recent block goes back; the rest lives as long as the arena */
        unsigned char *b = (unsigned char *)p;
        if (size == 0) size = 1;
        if (b >= w->arena_base && (size_t)(b - w->arena_base) + size == w->arena_used)
            w->arena_used = (size_t)(b - w->arena_base);
        PS_POISON(b, size);
        return;
    }
    if (size == 0) size = 1;
#ifndef PS_NO_SNAPSHOT
    w->heap_bytes -= size < w->heap_bytes ? size : w->heap_bytes;
#endif
    w->alloc.free(p, size, w->alloc.ctx);
}

void ps__arena_rewind(ps_world *w, size_t used) {
    if (!w->arena || used >= w->arena_used) return;
    PS_POISON(w->arena_base + used, w->arena_used - used);
    w->arena_used = used;
}

void *ps_world_alloc(ps_world *w, size_t size, size_t align) {
    if (!w || align > PS_ALIGN || (align & (align - 1))) return NULL;
    return ps__alloc(w, size);
}

void ps_world_free(ps_world *w, void *ptr, size_t size) {
    if (w) ps__free(w, ptr, size);
}

size_t ps_world_arena_free(const ps_world *w) {
    if (!w) return 0;
    if (!w->arena) return (size_t)-1;
    return w->arena_size - w->arena_used; /* used never exceeds size */
}

ps_status ps_world_out_of_memory(const ps_world *w) {
    return !w ? PS_ERR_INVALID_ARG : w->arena ? PS_ERR_CAPACITY : PS_ERR_NOMEM;
}
