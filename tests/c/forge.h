/* Forging snapshots in the C tests (test_snapshot.c, test_hostile.c): little-endian
 * writes and reads, and refix(), which makes a damaged snapshot's header consistent
 * again -- its payload length and its FNV-1a 64 checksum, recomputed from the published
 * definition (offset basis 0xcbf29ce484222325, prime 0x100000001b3), not from the
 * library's code. The format is in docs/reliability.md. */
#ifndef FORGE_H
#define FORGE_H

#include <stddef.h>
#include <stdint.h>

static inline uint64_t fnv(uint64_t h, const unsigned char *p, size_t n) {
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001B3ull;
    }
    return h;
}
static inline void put_u64(unsigned char *p, uint64_t v) {
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static inline void put_u32(unsigned char *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static inline uint64_t get_u64(const unsigned char *p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = v << 8 | p[i];
    return v;
}
/* Makes the header of buf[0..len) consistent again: payload length and checksum. */
static inline void refix(unsigned char *b, size_t len) {
    put_u64(b + 16, (uint64_t)(len - 32));
    put_u64(b + 24, fnv(fnv(0xCBF29CE484222325ull, b, 24), b + 32, len - 32));
}

#endif
