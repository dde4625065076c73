/* cdef copy of include/particle/types.h (cffi cannot parse the real header's macros).
 * `typedef double ps_real;` (or float) is prepended by build_ffi.py from LP_PRECISION.
 * Keep in step with the real header: API mode checks every declaration against it
 * when the extension is compiled. */
typedef struct ps_vec3 {
    ps_real x, y, z;
} ps_vec3;

typedef uint64_t ps_id;
#define PS_NULL_ID ...

typedef enum ps_status {
    PS_OK = 0,
    PS_ERR_INVALID_ARG,
    PS_ERR_STALE_ID,
    PS_ERR_CAPACITY,
    PS_ERR_NONFINITE,
    PS_ERR_NOMEM,
    PS_ERR_UNSUPPORTED,
    PS_ERR_INTEGRATOR,
    PS_ERR_CALLBACK,
    PS_ERR_CORRUPT,
    PS_ERR_NOT_FOUND,
    PS_ERR_ABI,
    PS_ERR_BUSY
} ps_status;

#define PS_STATUS_COUNT ...

typedef struct ps_allocator {
    void *(*alloc)(size_t size, size_t align, void *ctx);
    void (*free)(void *ptr, size_t size, void *ctx);
    void *ctx;
} ps_allocator;

const char *ps_status_str(ps_status status);
size_t ps_real_bytes(void);
const char *ps_version(void);
int ps_version_number(void);
