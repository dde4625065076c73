/* GSL-backed integrators: gsl:rk2, gsl:rk4, gsl:rkf45, gsl:rkck, gsl:rk8pd drive GSL's
 * gsl_odeiv2 steppers over the whole state of the live particles. The only file of the
 * library that includes GSL (GPL): a GSL=0 build leaves it out and contains no GPL code.
 *
 * The ODE. y = (x of rows 0..n-1, then v of rows 0..n-1), 6n doubles; dy/dt = (v, a), a
 * from the world's force phase (ps__block_accel on one block of all rows). The world's
 * x and v are two separate column allocations, and GSL wants one contiguous y: the state
 * is copied into y before the sub-step and back after it (2 x 6n doubles per sub-step,
 * measured in tools/bench/bench_gsl.c). GSL's stages and the derivative work in GSL's
 * own buffers; the derivative writes a straight into GSL's dydt (no copy there).
 *
 * Modes. Fixed step (rtol = atol = 0, the default): one gsl_odeiv2_step_apply of length
 * h per sub-step, deterministic, with the propagated solution of each stepper:
 *   gsl:rk2   Kutta's 3rd-order formula (GSL's rk2 reports order 2 to its controller
 *             but propagates y + h (k1 + 4 k2 + k3)/6): error O(h^3)
 *   gsl:rk4   two classical RK4 half-steps (the full step only estimates the error):
 *             equals the built-in rk4 at h/2, O(h^4), 11 force evaluations per sub-step
 *   gsl:rkf45 Fehlberg's 5th-order weights (local extrapolation): O(h^5)
 *   gsl:rkck  Cash-Karp's 5th-order weights: O(h^5)
 *   gsl:rk8pd Prince-Dormand's 8th-order weights: O(h^8)
 * Adaptive (rtol or atol > 0): a gsl_odeiv2_evolve loop with the standard control
 * D = atol + rtol |y_i| covers exactly [t, t + h]; every sub-step starts with a trial
 * step of h (never with a step remembered from earlier, so that a snapshot restored
 * halfway reproduces the run bit for bit). A step that the control pushes below
 * PS_GSL_HMIN_FRAC x h (other than the last piece of the interval) fails, and so does a
 * sub-step that needs more than PS_GSL_MAX_STEPS steps (GSL_EMAXITER).
 *
 * Memory. GSL's step, control and evolve objects are allocated for the world's capacity
 * (6 cap doubles) when the integrator is selected, when the world is created with it and
 * when ps_world_reserve grows the capacity: never during a step. Each step sets the
 * dimension of the objects to 6 n <= 6 cap: the explicit RK steppers above size their
 * arrays at allocation and loop over the dimension passed to each call (read in GSL
 * 2.7's ode-initval2/{rk2,rk4,rkf45,rkck,rk8pd,evolve,cstd}.c; tests/c/test_gsl.c checks
 * it bit for bit against objects allocated for exactly n). GSL's objects come from GSL's
 * own malloc, not from the world's allocator; arena (fixed-memory) worlds therefore
 * refuse these integrators.
 *
 * Failures. GSL's error handler is switched off (gsl_set_error_handler_off: a process-
 * global setting) when a world selects one of these integrators. A GSL failure, a
 * sub-step whose result is not finite (a force was NaN or infinite: checked once per
 * sub-step, not in each evaluation) and an adaptive step below the minimum return
 * PS_ERR_INTEGRATOR with GSL's message; a force system's own failure (the derivative
 * answers GSL_EBADFUNC, GSL stops at once) keeps its status and message. The world's columns are written only after GSL
 * succeeded, and a failure in a later sub-step restores the frame step's start: from
 * the guard's backup (guard on, done by the step driver) or, guard off, from a backup
 * this integrator takes at the first sub-step (only when there are several). */
#include "../core/internal.h"

#define PS_GSL_HMIN_FRAC 1e-6 /* adaptive: minimum step as a fraction of the sub-step h */
#define PS_GSL_MAX_STEPS 20000 /* adaptive: evolve steps per sub-step before giving up
                                  (GSL_EMAXITER): a stiff state otherwise takes ~1/HMIN_FRAC */

#ifdef PS_FLOAT

/* GSL's ODE solvers are double precision and the float build does no double arithmetic:
 * the names are known, and refused with a reason. */
static ps_status float_init(ps_world *w, void **state, const char *name) {
    (void)name; /* in the message only (-DPS_NO_ERROR_TEXT drops it) */
    *state = NULL;
    return ps__fail(w, PS_ERR_UNSUPPORTED,
                    "integrator '%s' needs the double build: GSL's ODE solvers work in double "
                    "precision and the float build does no double arithmetic (build with "
                    "PRECISION=double)", name);
}

static ps_status float_step(const ps_block *b, ps_real t, ps_real h) {
    (void)t;
    (void)h;
    return ps__fail(b->w, PS_ERR_UNSUPPORTED, "GSL integrators need the double build");
}

#define GSL_CLASS(id)                                                                      \
    static ps_status init_##id(ps_world *w, size_t cap, void **state) {                    \
        (void)cap;                                                                         \
        return float_init(w, state, "gsl:" #id);                                           \
    }                                                                                      \
    static const ps_integrator_class gsl_##id = {.name = "gsl:" #id, .whole_state = 1,     \
                                                 .step = float_step, .init = init_##id};
GSL_CLASS(rk2)
GSL_CLASS(rk4)
GSL_CLASS(rkf45)
GSL_CLASS(rkck)
GSL_CLASS(rk8pd)
GSL_CLASS(msadams)

#else /* double: the real thing */

#include <gsl/gsl_errno.h>
#include <gsl/gsl_odeiv2.h>

typedef char ps_gsl_vec3_is_3_doubles[sizeof(ps_vec3) == 3 * sizeof(double) ? 1 : -1];

typedef struct gsl_state {
    const char *name;       /* "gsl:rk4", for messages */
    size_t cap;             /* rows the buffers and GSL objects are sized for */
    gsl_odeiv2_step *step;
    gsl_odeiv2_control *control;
    gsl_odeiv2_evolve *evolve;
    gsl_odeiv2_system sys;
    double *y;              /* 6 cap: x rows, then v rows */
    ps_vec3 *bx, *bv;       /* frame-step backup (guard off), only if the world has none */
    size_t bcount;          /* rows in the backup */
    double ctl_rtol, ctl_atol; /* what the control was last initialised with */
    gsl_odeiv2_control floor;  /* wraps `control`: never asks for a step below hmin */
    double hmin;
    int hit_min;
    ps_block blk;           /* the block the derivative evaluates */
    ps_status fail;         /* why the derivative answered GSL_EBADFUNC */
} gsl_state;

/* dy/dt = (v, a). a goes straight into GSL's dydt. A force system's failure stops GSL
 * (GSL_EBADFUNC); a non-finite force is caught once per sub-step in the result instead
 * of in every evaluation (see first_nonfinite). */
static int deriv(double t, const double y[], double dydt[], void *params) {
    gsl_state *g = (gsl_state *)params;
    const size_t n3 = 3 * g->blk.n;
    memcpy(dydt, y + n3, n3 * sizeof(double));
    ps_status st = ps__block_accel(&g->blk, t, (const ps_vec3 *)(const void *)y,
                                   (const ps_vec3 *)(const void *)(y + n3),
                                   (ps_vec3 *)(void *)(dydt + n3));
    if (st != PS_OK) {
        g->fail = st;
        return GSL_EBADFUNC;
    }
    return GSL_SUCCESS;
}

/* Index of the first non-finite value of y[0..m), or (size_t)-1. A non-finite force at
 * any stage reaches the propagated y (the stages feed each other), except in a stage
 * that only estimates the error (gsl:rk4's full step), where it changes nothing. One
 * pass per sub-step, four independent sums (x - x is 0 unless x is NaN or infinite). */
static size_t first_nonfinite(const double *y, size_t m) {
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    size_t i = 0;
    for (; i + 4 <= m; i += 4) {
        s0 += y[i] - y[i];
        s1 += y[i + 1] - y[i + 1];
        s2 += y[i + 2] - y[i + 2];
        s3 += y[i + 3] - y[i + 3];
    }
    for (; i < m; i++) s0 += y[i] - y[i];
    if ((s0 + s1) + (s2 + s3) == 0) return (size_t)-1;
    for (i = 0; i < m; i++)
        if (!(y[i] - y[i] == 0)) return i;
    return (size_t)-1;
}

/* The control GSL's evolve sees: the standard one, except that a step it would cut
 * below hmin is cut to hmin once, and then answered "not decreased", which makes
 * gsl_odeiv2_evolve_apply give up with GSL_FAILURE (instead of retrying down to one ulp
 * of t: hundreds of rejected steps over the whole state). */
static int floor_hadjust(void *vstate, size_t dim, unsigned int ord, const double y[],
                         const double yerr[], const double yp[], double *h) {
    gsl_state *g = (gsl_state *)vstate;
    const double h_old = *h;
    int r = g->control->type->hadjust(g->control->state, dim, ord, y, yerr, yp, h);
    if (r == GSL_ODEIV_HADJ_DEC && *h < g->hmin) {
        g->hit_min = 1;
        *h = h_old > g->hmin ? g->hmin : h_old;
    }
    return r;
}

static int floor_errlevel(void *vstate, const double y, const double dydt, const double h,
                          const size_t ind, double *errlev) {
    gsl_state *g = (gsl_state *)vstate;
    return g->control->type->errlevel(g->control->state, y, dydt, h, ind, errlev);
}

static int floor_set_driver(void *vstate, const gsl_odeiv2_driver *d) {
    (void)vstate;
    (void)d;
    return GSL_SUCCESS;
}

/* never allocated, initialised or freed through GSL: it lives in gsl_state */
static const gsl_odeiv2_control_type floor_control = {.name = "libparticle-floor",
                                                      .hadjust = floor_hadjust,
                                                      .errlevel = floor_errlevel,
                                                      .set_driver = floor_set_driver};

static void gsl_fini(ps_world *w, void *state) {
    gsl_state *g = (gsl_state *)state;
    if (!g) return;
    if (g->evolve) gsl_odeiv2_evolve_free(g->evolve);
    if (g->control) gsl_odeiv2_control_free(g->control);
    if (g->step) gsl_odeiv2_step_free(g->step);
    ps__free(w, g->bv, g->cap * sizeof(ps_vec3));
    ps__free(w, g->bx, g->cap * sizeof(ps_vec3));
    ps__free(w, g->y, 6 * g->cap * sizeof(double));
    ps__free(w, g, sizeof *g);
}

static ps_status gsl_init(ps_world *w, size_t cap, void **out, const gsl_odeiv2_step_type *T,
                          const char *name) {
    *out = NULL;
    if (w->arena)
        return ps__fail(w, PS_ERR_UNSUPPORTED,
                        "integrator '%s' allocates through GSL's own malloc: a fixed-memory "
                        "(arena) world cannot use it", name);
    if (cap == 0 || cap > ((size_t)-1) / (6 * sizeof(double)))
        return ps__fail(w, PS_ERR_NOMEM, "integrator '%s': %zu rows is too many", name, cap);
    gsl_set_error_handler_off();
    gsl_state *g = (gsl_state *)ps__alloc(w, sizeof *g);
    if (!g) return ps__fail(w, PS_ERR_NOMEM, "no memory for integrator '%s'", name);
    memset(g, 0, sizeof *g);
    g->name = name;
    g->cap = cap;
    const size_t dim = 6 * cap;
    g->y = (double *)ps__alloc(w, dim * sizeof(double));
    int ok = g->y != NULL;
    if (ok && !w->scr.bx) {
        g->bx = (ps_vec3 *)ps__alloc(w, cap * sizeof(ps_vec3));
        g->bv = g->bx ? (ps_vec3 *)ps__alloc(w, cap * sizeof(ps_vec3)) : NULL;
        ok = g->bv != NULL;
    }
    if (ok) ok = (g->step = gsl_odeiv2_step_alloc(T, dim)) != NULL;
    if (ok) ok = (g->control = gsl_odeiv2_control_y_new(0.0, 0.0)) != NULL;
    if (ok) ok = (g->evolve = gsl_odeiv2_evolve_alloc(dim)) != NULL;
    if (!ok) {
        gsl_fini(w, g);
        return ps__fail(w, PS_ERR_NOMEM, "no memory for integrator '%s' (%zu rows)", name, cap);
    }
    g->sys.function = deriv;
    g->sys.jacobian = NULL;
    g->sys.dimension = dim;
    g->sys.params = g;
    g->floor.type = &floor_control;
    g->floor.state = g;
    *out = g;
    return PS_OK;
}

/* Adaptive: evolve over exactly [t, t + h]; 1 if a step fell below the minimum. */
static int evolve_interval(gsl_state *g, double t, double h, int *status) {
    const double t1 = t + h;
    double tc = t, hc = h;
    g->hmin = h * PS_GSL_HMIN_FRAC;
    g->hit_min = 0;
    gsl_odeiv2_evolve_reset(g->evolve);
    *status = GSL_SUCCESS;
    for (long steps = 0; tc < t1; steps++) {
        if (steps == PS_GSL_MAX_STEPS) {
            *status = GSL_EMAXITER;
            return 0;
        }
        const double tb = tc;
        *status = gsl_odeiv2_evolve_apply(g->evolve, &g->floor, g->step, &g->sys, &tc, t1, &hc,
                                          g->y);
        if (*status != GSL_SUCCESS) return g->hit_min && *status == GSL_FAILURE;
        /* a short step is fine only if the end of the interval made it short */
        const double taken = g->evolve->last_step;
        if (tc < t1 && taken < g->hmin && taken < t1 - tb) return 1;
    }
    return 0;
}

static ps_status gsl_step(const ps_block *b, ps_real t, ps_real h) {
    ps_world *w = b->w;
    gsl_state *g = (gsl_state *)w->integ_state;
    const size_t n = b->n, n3 = 3 * n, dim = 6 * n;
    if (n == 0) return PS_OK;
    if (!g || n > g->cap)
        return ps__fail(w, PS_ERR_INTEGRATOR, "integrator '%s' has no state for %zu rows",
                        w->integ_name, n);
    /* guard off and several sub-steps: keep the frame step's start for a late failure */
    const int own_backup = b->nsub > 1 && !(w->guard && w->scr.bx);
    ps_vec3 *bx = w->scr.bx ? w->scr.bx : g->bx, *bv = w->scr.bx ? w->scr.bv : g->bv;
    if (own_backup && b->sub == 0) {
        memcpy(bx, b->x, n * sizeof(ps_vec3));
        memcpy(bv, b->v, n * sizeof(ps_vec3));
        g->bcount = n;
    }
    double *y = g->y;
    memcpy(y, b->x, n3 * sizeof(double));
    memcpy(y + n3, b->v, n3 * sizeof(double));
    g->step->dimension = dim;
    g->evolve->dimension = dim;
    g->sys.dimension = dim;
    g->blk = *b;
    g->fail = PS_OK;

    int status, underflow = 0;
    const int adaptive = w->rtol > 0 || w->atol > 0;
    if (!adaptive) {
        status = gsl_odeiv2_step_apply(g->step, t, h, y, g->evolve->yerr, NULL, NULL, &g->sys);
    } else {
        if (g->ctl_rtol != w->rtol || g->ctl_atol != w->atol) {
            /* D = atol + rtol (|y| + a_dydt h |y'|). atol = 0 (relative only): a_dydt = 1,
             * so that D > 0 for a component that ends a step at exactly 0 while it changes
             * (with D = rtol |y| alone, no step would be accepted there). Validated by
             * ps_world_set_tolerances (finite, >= 0): no failure possible. */
            gsl_odeiv2_control_init(g->control, w->atol, w->rtol, 1.0, w->atol > 0 ? 0.0 : 1.0);
            g->ctl_rtol = w->rtol;
            g->ctl_atol = w->atol;
        }
        underflow = evolve_interval(g, t, h, &status);
    }
    size_t bad = (size_t)-1;
    if (status == GSL_SUCCESS && !underflow) {
        bad = first_nonfinite(y, dim);
        if (bad == (size_t)-1) {
            memcpy(b->x, y, n3 * sizeof(double));
            memcpy(b->v, y + n3, n3 * sizeof(double));
            return PS_OK;
        }
    }

    /* failed: this sub-step never wrote the columns; undo the earlier ones if needed */
    if (own_backup && b->sub > 0 && g->bcount == w->count) {
        memcpy(W_X(w), bx, w->count * sizeof(ps_vec3));
        memcpy(W_V(w), bv, w->count * sizeof(ps_vec3));
    }
    if (g->fail != PS_OK) return g->fail; /* a force system's own status and message */
    if (bad != (size_t)-1) {
        size_t r = (bad % n3) / 3;
        (void)r; /* in the message only (-DPS_NO_ERROR_TEXT drops it) */
        return ps__fail(w, PS_ERR_INTEGRATOR,
                        "%s: particle %llu (row %zu) would become non-finite near t = %g: a "
                        "force was not finite (or the state overflowed); step refused", g->name,
                        (unsigned long long)W_ID(w)[r], r, PS_RV(t));
    }
    if (underflow)
        return ps__fail(w, PS_ERR_INTEGRATOR,
                        "%s: the adaptive step would fall below the minimum %g (sub-step x "
                        "1e-6) near t = %g: rtol %g, atol %g cannot be met (GSL: step size "
                        "underflow); step refused", g->name, PS_RV(g->hmin), PS_RV(t),
                        PS_RV(w->rtol), PS_RV(w->atol));
    return ps__fail(w, PS_ERR_INTEGRATOR, "%s: GSL failed near t = %g: %s (error %d); step refused",
                    g->name, PS_RV(t), gsl_strerror(status), status);
}

/* msadams is recognised and refused with the reason (see docs/integrators.md). */
static ps_status msadams_init(ps_world *w, size_t cap, void **state) {
    (void)cap;
    *state = NULL;
    return ps__fail(w, PS_ERR_UNSUPPORTED,
                    "gsl:msadams is not offered: GSL's msadams needs a gsl_odeiv2_driver and "
                    "non-zero tolerances (no fixed-step mode), and its multistep history is "
                    "stale whenever collisions or the host change x or v between sub-steps; "
                    "use gsl:rkf45, gsl:rkck or gsl:rk8pd");
}

#define GSL_CLASS(id)                                                                      \
    static ps_status init_##id(ps_world *w, size_t cap, void **state) {                    \
        return gsl_init(w, cap, state, gsl_odeiv2_step_##id, "gsl:" #id);                  \
    }                                                                                      \
    static const ps_integrator_class gsl_##id = {.name = "gsl:" #id, .whole_state = 1,     \
                                                 .step = gsl_step, .init = init_##id,      \
                                                 .fini = gsl_fini};
GSL_CLASS(rk2)
GSL_CLASS(rk4)
GSL_CLASS(rkf45)
GSL_CLASS(rkck)
GSL_CLASS(rk8pd)

static const ps_integrator_class gsl_msadams = {.name = "gsl:msadams", .whole_state = 1,
                                                .step = gsl_step, .init = msadams_init};

#endif

const ps_integrator_class *ps__gsl_find(const char *name);

const ps_integrator_class *ps__gsl_find(const char *name) {
    static const ps_integrator_class *const all[] = {&gsl_rk2, &gsl_rk4, &gsl_rkf45, &gsl_rkck,
                                                     &gsl_rk8pd, &gsl_msadams};
    if (!name) return NULL;
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
        if (strcmp(all[i]->name, name) == 0) return all[i];
    return NULL;
}
