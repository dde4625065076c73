#!/usr/bin/env python3
"""Checks of the MCU (Cortex-M4F) build of libparticle, run by `make mcu`.

1. Symbols: `nm` on the static library. No member may need a forbidden symbol: the
   heap (malloc, free...), stdio (the printf family, puts, fopen...), abort/exit,
   assert helpers, and no double-precision arithmetic (__aeabi_d*, __aeabi_*2d, the
   libgcc *df* helpers, double libm functions): in the float build float means float.
   Every ps_* symbol a member needs must be defined by another member: a plugin left
   out by MCU_PLUGINS that registry.c still names (a missing `#ifndef PS_NO_<NAME>`)
   fails here rather than at a firmware's link.
2. Size: `size -A` of every object, grouped as core, spatial, integrators and one
   group per plugin (systems/<name>.o and its parts systems/<name>_*.o). The .text
   (code) of core + spatial + integrators must be at most --budget-base bytes, that of
   each plugin at most --budget-plugin, and (--budget-total, given for the default
   plugin set) the sum at most that. .rodata, .data and .bss are printed too.
3. Goal (--goal G --goal-plugins "a b"): the .text of core + integrators + those plugins
   (not spatial: none of the goal plugins uses the neighbour grid). Printed for every
   build; with --goal-check (the goal configuration: those plugins with the build
   switches named by --switches) it must be at most G, and every goal plugin must be
   in the build; --goal-warn reports a goal not met without failing.

Exit status 0 when every check passes, 1 otherwise (with the reasons on stdout).
Usage: check_lib.py --lib LIB.a [--objdir DIR --budget-base B --budget-plugin P
                    [--budget-total T] [--goal G --goal-plugins "a b" [--goal-check
                    [--goal-warn] --switches "PS_X PS_Y"]] [OBJ.o ...]]
                    [--map PROGRAM.map] [--nm NM --size SIZE]
"""
import argparse
import os
import re
import subprocess
import sys

FORBIDDEN = {
    # heap
    "malloc", "calloc", "realloc", "free", "aligned_alloc", "memalign", "posix_memalign",
    "reallocarray", "sbrk", "_sbrk", "_malloc_r", "_free_r", "_calloc_r", "_realloc_r",
    # stdio
    "printf", "sprintf", "snprintf", "vsnprintf", "vsprintf", "vprintf", "fprintf",
    "vfprintf", "dprintf", "vdprintf", "asprintf", "vasprintf", "puts", "fputs", "putchar",
    "fputc", "putc", "fwrite", "fread", "fflush", "perror", "fopen", "fdopen", "freopen",
    "fclose", "stdin", "stdout", "stderr", "__iob", "_impure_ptr", "iprintf", "siprintf",
    "sniprintf",
    # process
    "abort", "exit", "_exit", "_Exit", "atexit", "raise", "signal",
    # assert helpers (newlib/picolibc, glibc)
    "__assert_func", "__assert", "__assert_fail", "assert",
    # double libm
    "sqrt", "exp", "log", "log2", "log10", "pow", "sin", "cos", "tan", "asin", "acos",
    "atan", "atan2", "sinh", "cosh", "tanh", "fabs", "floor", "ceil", "round", "trunc",
    "fmod", "hypot", "cbrt", "fmin", "fmax", "ldexp", "frexp", "modf", "nearbyint", "rint",
    "lround", "expm1", "log1p",
}
FORBIDDEN_PATTERNS = [
    (re.compile(r"^__aeabi_d"), "double-precision arithmetic (AEABI helper)"),
    (re.compile(r"^__aeabi_\w*2d$"), "conversion to double (AEABI helper)"),
    (re.compile(r"^__\w*df\d?$"), "double-precision arithmetic (libgcc helper)"),
]


def reason_forbidden(sym):
    if sym in FORBIDDEN:
        return "forbidden in the MCU build (heap, stdio, exit, assert or double libm)"
    for pat, why in FORBIDDEN_PATTERNS:
        if pat.search(sym):
            return why
    return None


def run(cmd):
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    except FileNotFoundError:
        sys.exit("check_lib: %s not found (make mcu-deps installs the ARM toolchain)" % cmd[0])
    except subprocess.CalledProcessError as e:
        sys.exit("check_lib: %s failed:\n%s" % (" ".join(cmd), e.stderr))


def check_symbols(nm, lib):
    """Returns a list of failure lines; prints what the library needs from outside."""
    undefined = {}  # symbol -> set of members needing it
    defined = set()
    member = "?"
    for line in run([nm, "-A", lib]).splitlines():
        # "lib.a:member.o:00000000 T name" or "lib.a:member.o:         U name"
        m = re.match(r"^(.*?):([^:]+):\s*([0-9a-fA-F]*)\s+(\S)\s+(\S+)$", line)
        if not m:
            continue
        member, kind, sym = m.group(2), m.group(4), m.group(5)
        if kind == "U":
            undefined.setdefault(sym, set()).add(member)
        elif kind.isupper() or kind in "wvV":
            defined.add(sym)
    failures = []
    external = []
    for sym in sorted(undefined):
        if sym in defined:
            continue
        who = ", ".join(sorted(undefined[sym]))
        why = reason_forbidden(sym)
        if why:
            failures.append("forbidden symbol %s needed by %s: %s" % (sym, who, why))
        elif sym.startswith("ps_"):
            failures.append("%s needed by %s is not defined in the library (a plugin left out "
                            "of MCU_PLUGINS still named in registry.c without #ifndef "
                            "PS_NO_<NAME>?)" % (sym, who))
        else:
            external.append(sym)
    print("mcu: symbols from outside the library: %s" % (" ".join(external) or "(none)"))
    return failures


def group_of(relpath, plugin_stems):
    """core, spatial, integrators, or "plugin <name>": systems/<name>.o and its parts
    systems/<name>_*.o (collide_contact.o belongs to collide)."""
    parts = relpath.replace(os.sep, "/").split("/")
    if parts[0] == "systems":
        stem = os.path.splitext(parts[-1])[0]
        for p in sorted(plugin_stems, key=len):
            if stem.startswith(p + "_"):
                return "plugin " + p
        return "plugin " + stem
    return parts[0]


BASE_GROUPS = ("core", "spatial", "integrators")


def list_objects(objdir, objs):
    """The objects to measure: the ones named (the library's), else every .o under objdir."""
    if objs:
        return sorted(objs)
    out = []
    for root, _, files in os.walk(objdir):
        out += [os.path.join(root, f) for f in files if f.endswith(".o")]
    return sorted(out)


def check_size(size, objdir, objs, base_budget, plugin_budget, total_budget, goal, goal_plugins,
               goal_check=False, switches=(), goal_warn=False):
    groups = {}
    rel = {p: os.path.relpath(p, objdir).replace(os.sep, "/") for p in list_objects(objdir, objs)}
    stems = {os.path.splitext(r.split("/")[-1])[0] for r in rel.values() if r.startswith("systems/")}
    for path in sorted(rel):
        g = groups.setdefault(group_of(rel[path], stems), [0, 0, 0, 0, 0])
        g[4] += 1
        for line in run([size, "-A", path]).splitlines():
            cols = line.split()
            if len(cols) < 2 or not cols[1].isdigit():
                continue
            name, n = cols[0], int(cols[1])
            if name.startswith(".text"):
                g[0] += n
            elif name.startswith(".rodata"):
                g[1] += n
            elif name.startswith(".data"):
                g[2] += n
            elif name.startswith(".bss"):
                g[3] += n
    if not groups:
        return ["no objects under %s" % objdir]
    order = sorted(groups, key=lambda k: (BASE_GROUPS.index(k) if k in BASE_GROUPS else 9, k))
    failures = []
    print("mcu: code size by group (bytes; objects before --gc-sections)")
    print("  %-20s %8s %8s %6s %6s %5s" % ("group", ".text", ".rodata", ".data", ".bss", "files"))
    tot = [0, 0, 0, 0, 0]
    base = 0
    for k in order:
        g = groups[k]
        note = ""
        if k in BASE_GROUPS:
            base += g[0]
        elif g[0] > plugin_budget:
            note = "  over the per-plugin budget"
            failures.append("%s: .text is %d bytes, over the per-plugin budget of %d "
                            "(MCU_TEXT_BUDGET_PLUGIN)" % (k, g[0], plugin_budget))
        print("  %-20s %8d %8d %6d %6d %5d%s" % (k, g[0], g[1], g[2], g[3], g[4], note))
        tot = [a + b for a, b in zip(tot, g)]
    print("  %-20s %8d %8d %6d %6d %5d" % ("total", tot[0], tot[1], tot[2], tot[3], tot[4]))
    print("mcu: .text of core + spatial + integrators: %d of a budget of %d bytes "
          "(MCU_TEXT_BUDGET_BASE); each plugin at most %d (MCU_TEXT_BUDGET_PLUGIN)"
          % (base, base_budget, plugin_budget))
    if base > base_budget:
        failures.append(".text of core + spatial + integrators is %d bytes, over the budget of "
                        "%d (MCU_TEXT_BUDGET_BASE in the Makefile; see docs/mcu.md before "
                        "raising it)" % (base, base_budget))
    if total_budget:
        print("mcu: .text in total: %d of a budget of %d bytes (MCU_TEXT_BUDGET) = %.1f of "
              "%.1f KiB" % (tot[0], total_budget, tot[0] / 1024.0, total_budget / 1024.0))
        if tot[0] > total_budget:
            failures.append(".text in total is %d bytes, %d over the budget of %d "
                            "(MCU_TEXT_BUDGET in the Makefile: a plugin that joins raises it "
                            "by its own .text, see docs/mcu.md)"
                            % (tot[0], tot[0] - total_budget, total_budget))
    else:
        print("mcu: .text in total: %d bytes (MCU_TEXT_BUDGET applies to the default plugin "
              "set only)" % tot[0])
    if goal:
        have = [p for p in goal_plugins if "plugin " + p in groups]
        missing = [p for p in goal_plugins if "plugin " + p not in groups]
        n = groups.get("core", [0])[0] + groups.get("integrators", [0])[0] + \
            sum(groups["plugin " + p][0] for p in have)
        what = "core + integrators + %s" % (" + ".join(have) or "no plugin")
        if goal_check:
            print("mcu: goal configuration (switches: %s): .text of %s = %d bytes, goal %d "
                  "(MCU_TEXT_GOAL): %s"
                  % (" ".join(switches) or "none", what, n, goal,
                     "met, %d bytes to spare" % (goal - n) if n <= goal else "NOT MET"))
            if missing:
                failures.append("goal configuration: plugins %s are not in the build"
                                % ", ".join(missing))
            if n > goal:
                why = ("goal configuration: .text of %s is %d bytes, %d over the goal of %d "
                       "(MCU_TEXT_GOAL)" % (what, n, n - goal, goal))
                if goal_warn:
                    print("mcu: WARNING: %s; not an error while MCU_GOAL_ENFORCE=0" % why)
                else:
                    failures.append(why)
        else:
            print("mcu: .text of %s = %d bytes in this build%s (the goal, %d, is checked on the "
                  "goal configuration: make mcu-goal)"
                  % (what, n, " (not in it: %s)" % ", ".join(missing) if missing else "", goal))
    return failures


def linked_size(mapfile, libname):
    """.text and .rodata bytes that a linked program kept from the library (GNU ld map)."""
    text = rodata = 0
    pending = None
    with open(mapfile) as fh:
        for line in fh:  # skip "Discarded input sections" (what --gc-sections removed)
            if line.startswith("Linker script and memory map"):
                break
        for line in fh:
            cols = line.split()
            if not cols:
                pending = None
                continue
            if len(cols) == 1 and cols[0].startswith("."):
                pending = cols[0]  # long section name: address, size, object on the next line
                continue
            if cols[0].startswith(".") and len(cols) >= 4:
                sec, rest = cols[0], cols[1:]
            elif pending and len(cols) >= 3 and cols[0].startswith("0x"):
                sec, rest = pending, cols
            else:
                pending = None
                continue
            pending = None
            if not (rest[0].startswith("0x") and rest[1].startswith("0x")):
                continue
            if libname not in rest[2]:
                continue
            n = int(rest[1], 16)
            if sec.startswith(".text"):
                text += n
            elif sec.startswith(".rodata"):
                rodata += n
    return text, rodata


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lib", required=True)
    ap.add_argument("--objdir")
    ap.add_argument("objs", nargs="*", help="the library's objects (default: every .o under --objdir)")
    ap.add_argument("--budget-base", type=int, help=".text of core + spatial + integrators")
    ap.add_argument("--budget-plugin", type=int, help=".text of each plugin")
    ap.add_argument("--budget-total", type=int, help=".text of everything")
    ap.add_argument("--goal", type=int, help="goal .text of core + integrators + goal plugins")
    ap.add_argument("--goal-plugins", default="", help="space-separated plugin names")
    ap.add_argument("--goal-check", action="store_true",
                    help="this is the goal configuration: fail if over --goal")
    ap.add_argument("--goal-warn", action="store_true",
                    help="with --goal-check: a goal not met is a warning, not a failure")
    ap.add_argument("--switches", default="", help="its build switches (for the message)")
    ap.add_argument("--map", help="print what a program linked with this map kept of --lib")
    ap.add_argument("--nm", default="arm-none-eabi-nm")
    ap.add_argument("--size", default="arm-none-eabi-size")
    a = ap.parse_args()
    if a.map:
        text, rodata = linked_size(a.map, os.path.basename(a.lib) + "(")
        print("mcu: %s keeps %d bytes of .text and %d of .rodata from %s (after --gc-sections)"
              % (os.path.splitext(os.path.basename(a.map))[0], text, rodata,
                 os.path.basename(a.lib)))
        return 0 if text > 0 else 1
    failures = check_symbols(a.nm, a.lib)
    if a.objdir:
        if a.budget_base is None or a.budget_plugin is None:
            ap.error("--objdir needs --budget-base and --budget-plugin")
        if a.goal_check and not a.goal:
            ap.error("--goal-check needs --goal")
        failures += check_size(a.size, a.objdir, a.objs, a.budget_base, a.budget_plugin,
                               a.budget_total, a.goal, a.goal_plugins.split(), a.goal_check,
                               a.switches.split(), a.goal_warn)
    for f in failures:
        print("mcu: CHECK FAILED: " + f)
    if failures:
        return 1
    print("mcu: symbol%s checks passed" % (" and size" if a.objdir else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
