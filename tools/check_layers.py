#!/usr/bin/env python3
"""Checks which way the #includes run (shared/DESIGN.md section 1 and docs/plugins.md).

    python3 tools/check_layers.py [ROOT]      (ROOT: the repository, default .)

Rules, for every C source and header (comments and strings are not stripped: a
`#include` line counts wherever it is):
  - libparticle/include/particle/*: public headers include only each other and
    <system> headers;
  - libparticle/src/systems/*: the built-in plugins use the public headers only
    ("particle/..."), plus a private header of their own plugin in systems/ (the file
    collide_contact.c may include collide_private.h: same stem before the first "_");
    nothing through "../" (core/internal.h, spatial/grid.h), no other plugin's header;
  - libparticle/src/spatial/*: may use core, never systems/ or integrators/;
  - libparticle/src/core/*: knows plugins and integrators only through their class
    tables, never by including their files;
  - libparticle/src/integrators/*: core and spatial only;
  - in the library only libparticle/src/integrators/gsl.c includes <gsl/...>;
  - bindings/, tools/, examples/, tests/: public headers only.
Exit status 1 and one line per violation if any rule is broken, else 0.
"""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.M)
C_EXT = (".c", ".h")


def stem_prefix(name):
    return os.path.basename(name).split(".")[0].split("_")[0]


def check_file(rel, text):
    bad = []
    for kind, inc in INCLUDE.findall(text):
        def fail(why):
            bad.append("%s: #include %s%s%s: %s" % (rel, kind, inc, ">" if kind == "<" else '"', why))
        if kind == "<":
            if (inc.startswith("gsl/") and rel.startswith("libparticle/")
                    and rel != "libparticle/src/integrators/gsl.c"):
                fail("only libparticle/src/integrators/gsl.c includes GSL")
            continue
        if rel.startswith("libparticle/include/particle/"):
            if "/" in inc:
                fail("a public header includes only other public headers")
        elif rel.startswith("libparticle/src/systems/"):
            if inc.startswith("particle/"):
                continue
            if "/" in inc or not inc.endswith(".h"):
                fail("a plugin uses the public headers only (particle/plugin.h), not core or spatial")
            elif stem_prefix(inc) != stem_prefix(rel):
                fail("plugins do not include each other (only their own private header)")
        elif rel.startswith("libparticle/src/spatial/"):
            if "systems/" in inc or "integrators/" in inc:
                fail("spatial does not know plugins or integrators")
        elif rel.startswith("libparticle/src/core/"):
            if "systems/" in inc or "integrators/" in inc or "spatial/" in inc:
                fail("the core knows plugins and integrators only through their class tables")
        elif rel.startswith("libparticle/src/integrators/"):
            if "systems/" in inc:
                fail("integrators do not include plugins")
        elif rel.startswith(("bindings/", "tools/", "examples/", "tests/")):
            if "src/" in inc or "internal" in inc or inc.startswith(".."):
                fail("outside the library only the public headers (particle/...) are used")
    return bad


def main(argv):
    root = os.path.abspath(argv[1] if len(argv) > 1 else ".")
    bad = []
    for top in ("libparticle", "bindings", "tools", "examples", "tests"):
        for d, dirs, files in os.walk(os.path.join(root, top)):
            dirs[:] = sorted(x for x in dirs if not x.startswith(".") and x != "build")
            for f in sorted(files):
                if not f.endswith(C_EXT):
                    continue
                path = os.path.join(d, f)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                with open(path, encoding="utf-8", errors="replace") as fh:
                    bad += check_file(rel, fh.read())
    for line in bad:
        print("layer check: " + line)
    if bad:
        print("layer check: %d violation(s) of the include directions (docs/plugins.md)" % len(bad))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
