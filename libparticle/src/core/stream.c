/* Little-endian byte streams for snapshots, independent of the host's byte order.
 * Compiled out with the snapshots (-DPS_NO_SNAPSHOT, snapshot.h). */
#include "internal.h"
#include "particle/snapshot.h"

#ifndef PS_NO_SNAPSHOT

void ps_write_bytes(ps_writer *w, const void *p, size_t n) {
    if (!w) return;
    if (w->buf) {
        if (w->overflow || n > w->cap - w->len || (n && !p)) { /* (NULL bytes: a failed write) */
            w->overflow = 1;
            w->len += n;
            return;
        }
        if (n) memcpy(w->buf + w->len, p, n);
    }
    w->len += n;
}

void ps_write_u32(ps_writer *w, uint32_t v) {
    unsigned char b[4];
    for (int i = 0; i < 4; i++) b[i] = (unsigned char)(v >> (8 * i));
    ps_write_bytes(w, b, 4);
}

void ps_write_u64(ps_writer *w, uint64_t v) {
    unsigned char b[8];
    for (int i = 0; i < 8; i++) b[i] = (unsigned char)(v >> (8 * i));
    ps_write_bytes(w, b, 8);
}

void ps_write_real(ps_writer *w, ps_real v) {
#ifdef PS_FLOAT
    uint32_t u;
    memcpy(&u, &v, 4);
    ps_write_u32(w, u);
#else
    uint64_t u;
    memcpy(&u, &v, 8);
    ps_write_u64(w, u);
#endif
}

void ps_read_bytes(ps_reader *r, void *p, size_t n) {
    if (!r) {
        if (p && n) memset(p, 0, n);
        return;
    }
    if (r->error || n > r->len - r->pos || (n && !p)) {
        r->error = 1;
        if (n && p) memset(p, 0, n);
        return;
    }
    if (n) memcpy(p, r->buf + r->pos, n);
    r->pos += n;
}

uint32_t ps_read_u32(ps_reader *r) {
    unsigned char b[4];
    ps_read_bytes(r, b, 4);
    uint32_t v = 0;
    for (int i = 0; i < 4; i++) v |= (uint32_t)b[i] << (8 * i);
    return v;
}

uint64_t ps_read_u64(ps_reader *r) {
    unsigned char b[8];
    ps_read_bytes(r, b, 8);
    uint64_t v = 0;
    for (int i = 0; i < 8; i++) v |= (uint64_t)b[i] << (8 * i);
    return v;
}

ps_real ps_read_real(ps_reader *r) {
    ps_real v;
#ifdef PS_FLOAT
    uint32_t u = ps_read_u32(r);
    memcpy(&v, &u, 4);
#else
    uint64_t u = ps_read_u64(r);
    memcpy(&v, &u, 8);
#endif
    return v;
}

#else
typedef int ps__stream_off; /* ISO C: a translation unit is not empty */
#endif /* PS_NO_SNAPSHOT */
