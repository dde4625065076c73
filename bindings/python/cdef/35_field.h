/* cdef copy of include/particle/field.h: wind fields and the wind_field system. */
typedef enum ps_field_kind {
    PS_FIELD_UNIFORM = 1,
    PS_FIELD_VORTEX = 2,
    PS_FIELD_GUST = 3,
    PS_FIELD_TURBULENCE = 4,
    PS_FIELD_GRID = 5,
    PS_FIELD_USER = 6
} ps_field_kind;
#define PS_TURBULENCE_MODES 32
#define PS_FIELD_GRID_MAX_NODES ...
typedef ps_status ps_field_fn(void *ctx, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *w);
typedef struct ps_field_def {
    uint32_t kind;
    ps_vec3 velocity;
    ps_vec3 center, axis;
    ps_real circulation;
    ps_real core_radius;
    ps_vec3 lo, hi;
    ps_real edge;
    ps_real period, duty;
    ps_real amplitude;
    ps_real length_scale;
    ps_real time_scale;
    uint32_t seed;
    uint32_t nx, ny, nz;
    const ps_vec3 *values;
    ps_field_fn *fn;
    void *ctx;
} ps_field_def;
ps_field_def ps_field_def_default(void);
ps_status ps_field_check(const ps_field_def *f, char *msg, size_t msg_size);
ps_status ps_field_sample(const ps_field_def *terms, size_t nterms, ps_real t, size_t n,
                          const ps_vec3 *x, ps_vec3 *out);
typedef struct ps_wind_field_def {
    ps_real k;
    uint32_t max_terms;
} ps_wind_field_def;
ps_wind_field_def ps_wind_field_def_default(void);
extern const ps_system_class ps_wind_field_class;
ps_status ps_add_wind_field(ps_world *w, const ps_wind_field_def *def, ps_system **out);
size_t ps_wind_field_arena_bytes(uint32_t max_terms, size_t grid_nodes);
ps_status ps_wind_field_add(ps_system *s, const ps_field_def *term);
ps_status ps_wind_field_clear(ps_system *s);
size_t ps_wind_field_count(const ps_system *s);
const ps_field_def *ps_wind_field_term(const ps_system *s, size_t index);
/* the Python user field: ctx is the handle of a libparticle.fields.Python object */
extern "Python+C" ps_status lp_field_call(void *ctx, ps_real t, size_t n, const ps_vec3 *x, ps_vec3 *w);
