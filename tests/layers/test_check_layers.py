#!/usr/bin/env python3
"""tools/check_layers.py passes on the tree and fails on each planted violation.

Reference: the include directions of shared/DESIGN.md section 1 (and docs/plugins.md).
Each plant copies the checked directories into a temporary tree, adds one forbidden
#include and expects exit status 1 with the file named; the clean copy must pass, so a
checker that always fails (or always passes) fails this test."""
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
CHECK = os.path.join(ROOT, "tools", "check_layers.py")

PLANTS = [
    ("libparticle/src/systems/drag.c", '#include "../core/internal.h"\n'),
    ("libparticle/src/systems/fluid.c", '#include "../spatial/grid.h"\n'),
    ("libparticle/src/systems/flock.c", '#include "collide_private.h"\n'),
    ("libparticle/src/core/step.c", '#include "../systems/collide_private.h"\n'),
    ("libparticle/src/spatial/grid.c", '#include "../systems/collide_private.h"\n'),
    ("libparticle/include/particle/world.h", '#include "../../src/core/internal.h"\n'),
    ("libparticle/src/core/world.c", "#include <gsl/gsl_errno.h>\n"),
    ("tools/soak.c", '#include "../libparticle/src/core/internal.h"\n'),
    ("examples/plugins/attractor.c", '#include "core/internal.h"\n'),
]


def run(root):
    p = subprocess.run([sys.executable, CHECK, root], capture_output=True, text=True)
    return p.returncode, p.stdout


def main():
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for top in ("libparticle", "bindings", "tools", "examples", "tests"):
            src = os.path.join(ROOT, top)
            if os.path.isdir(src):
                shutil.copytree(src, os.path.join(tmp, top),
                                ignore=shutil.ignore_patterns("build", ".*", "*.so", "*.o"))
        rc, out = run(tmp)
        if rc != 0:
            print("FAIL clean tree: exit %d\n%s" % (rc, out))
            failed += 1
        for rel, line in PLANTS:
            path = os.path.join(tmp, rel)
            if not os.path.exists(path):
                print("FAIL plant target missing: %s" % rel)
                failed += 1
                continue
            with open(path) as f:
                orig = f.read()
            with open(path, "w") as f:
                f.write(line + orig)
            rc, out = run(tmp)
            with open(path, "w") as f:
                f.write(orig)
            if rc != 1 or rel not in out:
                print("FAIL planted %r in %s: exit %d\n%s" % (line.strip(), rel, rc, out))
                failed += 1
    n = 1 + len(PLANTS)
    print("tests/layers/test_check_layers.py: %d passed, %d failed" % (n - failed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
