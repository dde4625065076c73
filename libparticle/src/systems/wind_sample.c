/* Wind fields: the pure math of particle/field.h (checks and sampling). No world, no
 * core internals: it needs the public types alone, and of libm only sqrt (exactly
 * rounded by IEEE 754), so the turbulence of a seed is the same on every platform. */
#include <math.h>
#include <string.h>
#include "particle/field.h"
#include "particle/plugin.h" /* ps_vec_finite, PS_ISFINITE */

#ifdef PS_FLOAT
#define F_SQRT sqrtf
#define F_R(x) ((ps_real)(x##f))
#else
#define F_SQRT sqrt
#define F_R(x) ((ps_real)(x))
#endif
/* x truncated to an integer, for |x| below 2^23 (float) or 2^52 (double) */
#ifdef PS_FLOAT
#define F_TRUNC(x) ((ps_real)(int32_t)(x))
#else
#define F_TRUNC(x) ((ps_real)(int64_t)(x))
#endif
#define F_PI F_R(3.14159265358979323846)

#if !defined(PS_NO_WIND) && !defined(PS_NO_WIND_FIELD)

ps_field_def ps_field_def_default(void) {
    ps_field_def d;
    memset(&d, 0, sizeof d);
    d.kind = PS_FIELD_UNIFORM;
    d.velocity.x = 1;
    return d;
}

/* the reason, truncated to fit (no formatting: this file needs no stdio) */
static ps_status fail(char *msg, size_t n, ps_status st, const char *text) {
#ifdef PS_NO_ERROR_TEXT
    text = "";
#endif
    if (msg && n) {
        size_t i = 0;
        for (; text[i] && i + 1 < n; i++) msg[i] = text[i];
        msg[i] = '\0';
    }
    return st;
}
#define FAIL(st, text) return fail(msg, n, st, text)


static ps_status check_box(const ps_field_def *f, char *msg, size_t n, int grid) {
    const ps_real *lo = &f->lo.x, *hi = &f->hi.x;
    const uint32_t nn[3] = {f->nx, f->ny, f->nz};
    if (!ps_vec_finite(&f->lo) || !ps_vec_finite(&f->hi)) FAIL(PS_ERR_INVALID_ARG, "field: lo and hi must be finite");
    for (int a = 0; a < 3; a++)
        if ((!(lo[a] < hi[a]) && !(grid && nn[a] == 1 && lo[a] <= hi[a])) || !PS_ISFINITE(hi[a] - lo[a]))
            FAIL(PS_ERR_INVALID_ARG, "field: lo must be < hi on every axis (and hi - lo finite)");
    return PS_OK;
}

ps_status ps_field_check(const ps_field_def *f, char *msg, size_t n) {
    if (!f) FAIL(PS_ERR_INVALID_ARG, "field: NULL term");
    switch (f->kind) {
    case PS_FIELD_UNIFORM:
        if (!ps_vec_finite(&f->velocity)) FAIL(PS_ERR_INVALID_ARG, "uniform field: velocity must be finite");
        return PS_OK;
    case PS_FIELD_VORTEX: {
        const ps_real a2 = f->axis.x * f->axis.x + f->axis.y * f->axis.y + f->axis.z * f->axis.z;
        /* (a2 is finite only if every axis component is: no separate check of the axis) */
        if (!ps_vec_finite(&f->center) || !PS_ISFINITE(a2) || !(a2 > 0))
            FAIL(PS_ERR_INVALID_ARG, "vortex field: center and axis must be finite, axis non-zero");
        if (!PS_ISFINITE(f->circulation)) FAIL(PS_ERR_INVALID_ARG, "vortex field: circulation must be finite");
        if (!PS_ISFINITE(f->core_radius) || !(f->core_radius > 0))
            FAIL(PS_ERR_INVALID_ARG, "vortex field: core_radius must be finite and > 0");
        return PS_OK;
    }
    case PS_FIELD_GUST: {
        ps_status st = check_box(f, msg, n, 0);
        if (st != PS_OK) return st;
        if (!ps_vec_finite(&f->velocity)) FAIL(PS_ERR_INVALID_ARG, "gust field: velocity must be finite");
        if (!PS_ISFINITE(f->edge) || f->edge < 0) FAIL(PS_ERR_INVALID_ARG, "gust field: edge must be finite and >= 0");
        if (!PS_ISFINITE(f->period) || f->period < 0) FAIL(PS_ERR_INVALID_ARG, "gust field: period must be finite and >= 0");
        if (!(f->duty >= 0 && f->duty <= 1)) FAIL(PS_ERR_INVALID_ARG, "gust field: duty must be in [0, 1]");
        return PS_OK;
    }
    case PS_FIELD_TURBULENCE:
#ifdef PS_NO_WIND_TURBULENCE
        FAIL(PS_ERR_UNSUPPORTED, "turbulence field: not in this build (PS_NO_WIND_TURBULENCE)");
#else
        if (!PS_ISFINITE(f->amplitude) || f->amplitude < 0)
            FAIL(PS_ERR_INVALID_ARG, "turbulence field: amplitude must be finite and >= 0");
        if (!PS_ISFINITE(f->length_scale) || !(f->length_scale > 0))
            FAIL(PS_ERR_INVALID_ARG, "turbulence field: length_scale must be finite and > 0");
        if (!PS_ISFINITE(f->time_scale) || f->time_scale < 0)
            FAIL(PS_ERR_INVALID_ARG, "turbulence field: time_scale must be finite and >= 0 (0: frozen)");
        return PS_OK;
#endif
    case PS_FIELD_GRID: {
#ifdef PS_NO_WIND_GRID
        FAIL(PS_ERR_UNSUPPORTED, "grid field: not in this build (PS_NO_WIND_GRID)");
#else
        if (f->nx < 1 || f->ny < 1 || f->nz < 1 ||
            (uint64_t)f->nx * f->ny * f->nz > PS_FIELD_GRID_MAX_NODES)
            FAIL(PS_ERR_INVALID_ARG, "grid field: nx, ny, nz must be >= 1 with nx*ny*nz <= 2^24");
        ps_status st = check_box(f, msg, n, 1);
        if (st != PS_OK) return st;
        if (!f->values) FAIL(PS_ERR_INVALID_ARG, "grid field: values is NULL");
        const size_t nodes = (size_t)f->nx * f->ny * f->nz;
        for (size_t i = 0; i < nodes; i++)
            if (!ps_vec_finite(&f->values[i])) FAIL(PS_ERR_INVALID_ARG, "grid field: a value is not finite");
        return PS_OK;
#endif
    }
    case PS_FIELD_USER:
        if (!f->fn) FAIL(PS_ERR_INVALID_ARG, "user field: fn is NULL");
        return PS_OK;
    default:
        FAIL(PS_ERR_INVALID_ARG, "field: unknown kind");
    }
}

/* ---- terms ------------------------------------------------------------------------- */

static void vortex(const ps_field_def *f, size_t n, const ps_vec3 *x, ps_vec3 *out) {
    const ps_real a2 = f->axis.x * f->axis.x + f->axis.y * f->axis.y + f->axis.z * f->axis.z;
    const ps_real ia = 1 / F_SQRT(a2);
    const ps_real ax = f->axis.x * ia, ay = f->axis.y * ia, az = f->axis.z * ia;
    const ps_real g = f->circulation / (2 * F_PI), r2core = f->core_radius * f->core_radius;
    for (size_t i = 0; i < n; i++) {
        ps_real dx = x[i].x - f->center.x, dy = x[i].y - f->center.y, dz = x[i].z - f->center.z;
        const ps_real along = dx * ax + dy * ay + dz * az;
        dx -= along * ax;
        dy -= along * ay;
        dz -= along * az;
        const ps_real r2 = dx * dx + dy * dy + dz * dz;
        if (!(r2 > 0)) continue; /* on the axis: no swirl (and no 0/0 if R^2 underflows) */
        /* |a x d| = r: speed c r with c = G/(2 pi R^2) inside, G/(2 pi r^2) outside */
        const ps_real c = r2 <= r2core ? g / r2core : g / r2;
        out[i].x += c * (ay * dz - az * dy);
        out[i].y += c * (az * dx - ax * dz);
        out[i].z += c * (ax * dy - ay * dx);
    }
}

/* 0 below 0, 1 above w, a smoothstep between (w = 0: a step) */
static ps_real ramp(ps_real d, ps_real w) {
    if (d <= 0) return 0;
    if (d >= w) return 1;
    const ps_real s = d / w;
    return s * s * (3 - 2 * s);
}

static void gust(const ps_field_def *f, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *out) {
    if (f->period > 0) {
        ps_real ph = t / f->period;            /* (t mod period) / period */
        const ps_real big = (ps_real)(sizeof(ps_real) == 4 ? 8388608.0 : 4503599627370496.0);
        ph = ph > -big && ph < big ? ph - F_TRUNC(ph) : 0;
        if (ph < 0) ph += 1;
        if (!(ph < f->duty)) return;           /* off */
    }
    for (size_t i = 0; i < n; i++) {
        /* the product of the six edge ramps, multiplied in the order x lo, x hi, y lo, ... */
        const ps_real *xi = &x[i].x, *lo = &f->lo.x, *hi = &f->hi.x;
        ps_real s = 1;
        for (int a = 0; a < 3; a++) {
            s *= ramp(xi[a] - lo[a], f->edge);
            s *= ramp(hi[a] - xi[a], f->edge);
        }
        out[i].x += s * f->velocity.x;
        out[i].y += s * f->velocity.y;
        out[i].z += s * f->velocity.z;
    }
}

#ifndef PS_NO_WIND_TURBULENCE
/* x - round(x) in [-1/2, 1/2]: exact (the subtraction of an integer that close is). */
static ps_real frac_turns(ps_real u) {
    const ps_real big = (ps_real)(sizeof(ps_real) == 4 ? 8388608.0 : 4503599627370496.0);
    if (!(u > -big && u < big)) return 0; /* already an integer (or not finite) */
    ps_real r = u - F_TRUNC(u); /* r in (-1, 1) */
    if (r > F_R(0.5)) r -= 1;
    else if (r < F_R(-0.5)) r += 1;
    return r;
}

/* sin and cos of 2 pi u (u in turns): exact reduction to an octant, then Taylor series to
 * degree 15/16 on [-pi/4, pi/4] (error below 1e-16). No libm. */
static void sincos_turns(ps_real u, ps_real *s, ps_real *c) {
    ps_real r = frac_turns(u);
    int q = 0;
    if (r > F_R(0.375)) { q = 2; r -= F_R(0.5); }
    else if (r > F_R(0.125)) { q = 1; r -= F_R(0.25); }
    else if (r < F_R(-0.375)) { q = 2; r += F_R(0.5); }
    else if (r < F_R(-0.125)) { q = 3; r += F_R(0.25); }
    const ps_real a = 2 * F_PI * r, a2 = a * a;
#define INV(f) (1 / F_R(f))
    const ps_real sn = a * (1 + a2 * (-INV(6.0) + a2 * (INV(120.0) + a2 * (-INV(5040.0) +
                       a2 * (INV(362880.0) + a2 * (-INV(39916800.0) +
                       a2 * (INV(6227020800.0) + a2 * (-INV(1307674368000.0)))))))));
    const ps_real cs = 1 + a2 * (F_R(-0.5) + a2 * (INV(24.0) + a2 * (-INV(720.0) +
                       a2 * (INV(40320.0) + a2 * (-INV(3628800.0) + a2 * (INV(479001600.0) +
                       a2 * (-INV(87178291200.0) + a2 * INV(20922789888000.0))))))));
#undef INV
    switch (q) { /* angle + q pi/2 */
    case 0: *s = sn; *c = cs; break;
    case 1: *s = cs; *c = -sn; break;
    case 2: *s = -sn; *c = -cs; break;
    default: *s = -cs; *c = sn; break;
    }
}

/* splitmix64: the mode numbers of a seed */
static uint64_t mix(uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}
/* uniform in [0, 1) with 24 bits: exact in float and double */
static ps_real unit(uint64_t *st) {
    *st = mix(*st);
    return (ps_real)(uint32_t)(*st >> 40) * (F_R(1.0) / 16777216);
}

typedef struct mode {
    ps_vec3 k;    /* in turns per metre (|k| / 2 pi) */
    ps_vec3 a, b; /* amplitude vectors, times A / sqrt(N) */
    ps_real phase, rate; /* turns, turns per second */
} mode;

static void modes(const ps_field_def *f, mode *m) {
    uint64_t st = ((uint64_t)f->seed << 32) ^ 0x6C705475726275ull; /* "lpTurbu" */
    const ps_real amp = f->amplitude / F_SQRT((ps_real)PS_TURBULENCE_MODES);
    for (int i = 0; i < PS_TURBULENCE_MODES; i++) {
        /* direction uniform on the sphere */
        const ps_real z = 2 * unit(&st) - 1, rho = F_SQRT(1 - z * z);
        ps_real s, c;
        sincos_turns(unit(&st), &s, &c);
        const ps_vec3 e = {rho * c, rho * s, z};
        /* |k| L uniform in [pi/2, 2 pi]: |k| / 2 pi = (1 + 3u) / (4 L) */
        const ps_real kt = (1 + 3 * unit(&st)) / (4 * f->length_scale);
        m[i].k.x = kt * e.x;
        m[i].k.y = kt * e.y;
        m[i].k.z = kt * e.z;
        /* a unit vector normal to e: e x (the axis least along e), turned by a random angle */
        ps_vec3 h = {0, 0, 0};
        const ps_real ex = e.x < 0 ? -e.x : e.x, ey = e.y < 0 ? -e.y : e.y, ez = e.z < 0 ? -e.z : e.z;
        if (ex <= ey && ex <= ez) h.x = 1;
        else if (ey <= ez) h.y = 1;
        else h.z = 1;
        ps_vec3 p1 = {e.y * h.z - e.z * h.y, e.z * h.x - e.x * h.z, e.x * h.y - e.y * h.x};
        const ps_real il = 1 / F_SQRT(p1.x * p1.x + p1.y * p1.y + p1.z * p1.z);
        p1.x *= il;
        p1.y *= il;
        p1.z *= il;
        const ps_vec3 p2 = {e.y * p1.z - e.z * p1.y, e.z * p1.x - e.x * p1.z, e.x * p1.y - e.y * p1.x};
        sincos_turns(unit(&st), &s, &c);
        m[i].a.x = amp * (c * p1.x + s * p2.x);
        m[i].a.y = amp * (c * p1.y + s * p2.y);
        m[i].a.z = amp * (c * p1.z + s * p2.z);
        m[i].b.x = amp * (c * p2.x - s * p1.x);
        m[i].b.y = amp * (c * p2.y - s * p1.y);
        m[i].b.z = amp * (c * p2.z - s * p1.z);
        m[i].phase = unit(&st);
        /* omega uniform in [-sqrt 3, sqrt 3] / time_scale (rms 1 / time_scale), in turns/s */
        const ps_real w = (2 * unit(&st) - 1) * F_R(1.7320508075688772);
        m[i].rate = f->time_scale > 0 ? w / (2 * F_PI * f->time_scale) : 0;
    }
}

static void turbulence(const ps_field_def *f, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *out) {
    mode m[PS_TURBULENCE_MODES];
    modes(f, m);
    for (int j = 0; j < PS_TURBULENCE_MODES; j++) {
        const ps_real ph = m[j].phase + m[j].rate * t;
        for (size_t i = 0; i < n; i++) {
            ps_real s, c;
            sincos_turns(m[j].k.x * x[i].x + m[j].k.y * x[i].y + m[j].k.z * x[i].z + ph, &s, &c);
            out[i].x += c * m[j].a.x + s * m[j].b.x;
            out[i].y += c * m[j].a.y + s * m[j].b.y;
            out[i].z += c * m[j].a.z + s * m[j].b.z;
        }
    }
}
#endif

#ifndef PS_NO_WIND_GRID
/* cell index and fraction of coordinate v on an axis of nn nodes over [lo, hi], clamped */
static size_t cell(ps_real v, ps_real lo, ps_real hi, uint32_t nn, ps_real *frac) {
    if (nn < 2) { *frac = 0; return 0; }
    const ps_real u = (v - lo) / (hi - lo) * (ps_real)(nn - 1);
    if (!(u > 0)) { *frac = 0; return 0; } /* below lo (or NaN) */
    if (!(u < (ps_real)(nn - 1))) { *frac = 1; return nn - 2; }
    size_t i = (size_t)u;
    if (i > nn - 2) i = nn - 2;
    *frac = u - (ps_real)i;
    return i;
}

static void grid(const ps_field_def *f, size_t n, const ps_vec3 *x, ps_vec3 *out) {
    const size_t sy = f->nz, sx = (size_t)f->ny * f->nz;
    const size_t dx = f->nx > 1 ? sx : 0, dy = f->ny > 1 ? sy : 0, dz = f->nz > 1 ? 1 : 0;
    for (size_t p = 0; p < n; p++) {
        ps_real tx, ty, tz;
        const size_t i = cell(x[p].x, f->lo.x, f->hi.x, f->nx, &tx);
        const size_t j = cell(x[p].y, f->lo.y, f->hi.y, f->ny, &ty);
        const size_t k = cell(x[p].z, f->lo.z, f->hi.z, f->nz, &tz);
        const ps_vec3 *v = f->values + i * sx + j * sy + k;
        ps_real r[3];
        for (int c = 0; c < 3; c++) {
#define G(o) ((&v[o].x)[c])
            const ps_real c00 = G(0) * (1 - tz) + G(dz) * tz, c01 = G(dy) * (1 - tz) + G(dy + dz) * tz;
            const ps_real c10 = G(dx) * (1 - tz) + G(dx + dz) * tz;
            const ps_real c11 = G(dx + dy) * (1 - tz) + G(dx + dy + dz) * tz;
#undef G
            const ps_real c0 = c00 * (1 - ty) + c01 * ty, c1 = c10 * (1 - ty) + c11 * ty;
            r[c] = c0 * (1 - tx) + c1 * tx;
        }
        out[p].x += r[0];
        out[p].y += r[1];
        out[p].z += r[2];
    }
}
#endif

ps_status ps_field_sample(const ps_field_def *terms, size_t nterms, ps_real t, size_t n,
                          const ps_vec3 *x, ps_vec3 *out) {
    if (n && (!x || !out)) return PS_ERR_INVALID_ARG;
    if (nterms && !terms) return PS_ERR_INVALID_ARG;
    for (size_t i = 0; i < n; i++) out[i].x = out[i].y = out[i].z = 0;
    for (size_t k = 0; k < nterms; k++) {
        const ps_field_def *f = &terms[k];
        switch (f->kind) {
        case PS_FIELD_UNIFORM:
            for (size_t i = 0; i < n; i++) {
                out[i].x += f->velocity.x;
                out[i].y += f->velocity.y;
                out[i].z += f->velocity.z;
            }
            break;
        case PS_FIELD_VORTEX: vortex(f, n, x, out); break;
        case PS_FIELD_GUST: gust(f, t, n, x, out); break;
#ifndef PS_NO_WIND_TURBULENCE
        case PS_FIELD_TURBULENCE: turbulence(f, t, n, x, out); break;
#endif
#ifndef PS_NO_WIND_GRID
        case PS_FIELD_GRID: grid(f, n, x, out); break;
#endif
        case PS_FIELD_USER: {
            ps_status st = f->fn(f->ctx, t, n, x, out);
            if (st != PS_OK) return st;
            break;
        }
        default: return PS_ERR_UNSUPPORTED;
        }
    }
    return PS_OK;
}

#endif /* PS_NO_WIND, PS_NO_WIND_FIELD */
