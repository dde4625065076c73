/* libparticle — the version: of the headers a program was compiled with (the macros)
 * and of the library it runs with (ps_version(), ps_version_number()).
 *
 * Thread safety: every function here may be called from any thread at any time. */
#ifndef PARTICLE_VERSION_H
#define PARTICLE_VERSION_H

#ifdef __cplusplus
extern "C" {
#endif

#define PS_VERSION_MAJOR 0
#define PS_VERSION_MINOR 1
#define PS_VERSION_PATCH 0
/* "0.1.0" */
#define PS_VERSION_STRING "0.1.0"
/* major * 10000 + minor * 100 + patch: 100 for 0.1.0 */
#define PS_VERSION_NUMBER (PS_VERSION_MAJOR * 10000 + PS_VERSION_MINOR * 100 + PS_VERSION_PATCH)

/* The library's version, as the macros above were when it was built: "0.1.0", and
 * PS_VERSION_NUMBER. A program compiled with other headers than its library's compares
 * these with the macros; ps_world_create does it for the parts of the ABI that matter
 * (world.h: PS_ERR_ABI). */
const char *ps_version(void);
int ps_version_number(void);

#ifdef __cplusplus
}
#endif
#endif
