/* Arena bytes per particle: ps_world_bytes(capacity 2N) - ps_world_bytes(capacity N),
 * divided by N, for each built-in integrator with the non-finite guard on and off, in an
 * ordinary world and in a def.local_only one (no force column, no whole-state scratch);
 * and the fixed part (what a world needs besides its particles). It fails (exit 1) if
 * the smallest world -- local_only, guard off, any of these integrators -- needs more
 * than the goal: 48 bytes per particle in float, 96 in double. Every block of the arena
 * is 64-byte aligned and N = 1024 makes each column a multiple of 64 bytes, so the
 * figures are exact, not averages.
 *
 * `make mcu` runs it on the host in the float and the double build; `make mcu-test`
 * runs it on the emulated board (per-particle figures equal the host float ones: the
 * columns hold ps_real, uint32_t and 64-bit ids on both; only the fixed part differs,
 * by the size of pointers in the world header and the system table). */
#include <stdio.h>
#include "particle/particle.h"

#define N 1024u

static unsigned long per_particle(ps_world_def def, unsigned long *fixed) {
    def.capacity = N;
    size_t a = ps_world_bytes(&def);
    def.capacity = 2 * N;
    size_t b = ps_world_bytes(&def);
    if (a == 0 || b <= a) return 0;
    if (fixed) *fixed = (unsigned long)(a - (b - a));
    return (unsigned long)((b - a) / N);
}

int main(void) {
    static const char *const integ[] = {"euler", "symplectic_euler", "verlet", "rk4"};
    const unsigned goal = ps_real_bytes() == 4 ? 48u : 96u;
    ps_world_def def = ps_world_def_default();
    printf("arena bytes per particle (%s build, ps_real = %u bytes, default max_systems %u)\n",
           ps_real_bytes() == 4 ? "float" : "double", (unsigned)ps_real_bytes(),
           (unsigned)def.max_systems);
    printf("  %-17s %9s %9s %13s %13s %7s\n", "", "any force", "", "local_only", "", "fixed");
    printf("  %-17s %9s %9s %13s %13s %7s\n", "integrator", "guard on", "off", "guard on", "off",
           "bytes");
    unsigned long worst_min = 0;
    for (unsigned i = 0; i < sizeof integ / sizeof integ[0]; i++) {
        unsigned long per[2][2], fixed = 0;
        for (int local = 0; local <= 1; local++)
            for (int guard = 1; guard >= 0; guard--) {
                def.integrator = integ[i];
                def.guard = guard;
                def.local_only = local;
                per[local][guard] = per_particle(def, local && !guard ? &fixed : NULL);
                if (!per[local][guard]) {
                    printf("ps_world_bytes refused the def for %s\n", integ[i]);
                    return 1;
                }
            }
        if (per[1][0] > worst_min) worst_min = per[1][0];
        printf("  %-17s %9lu %9lu %13lu %13lu %7lu\n", integ[i], per[0][1], per[0][0], per[1][1],
               per[1][0], fixed);
    }
    def = ps_world_def_default();
    printf("default def (verlet, guard on): %lu bytes per particle\n", per_particle(def, NULL));
    printf("smallest (local_only, guard off, any integrator): %lu bytes per particle; goal %u "
           "(%s build): %s\n", worst_min, goal, ps_real_bytes() == 4 ? "float" : "double",
           worst_min <= goal ? "met" : "NOT MET");
    return worst_min <= goal ? 0 : 1;
}
