"""tests/c/test_null_api.c walks the whole public C API with NULL (issue 16). This test
keeps it whole: every function declared in libparticle/include/particle/*.h must be
called there, so a new public function cannot skip the NULL walk. (Reference: the
headers themselves, parsed here: declarations `type ps_name(args);` outside comments.)
"""
import glob
import os
import re

from conftest import ROOT


def _declared():
    names = set()
    for path in glob.glob(os.path.join(ROOT, "libparticle", "include", "particle", "*.h")):
        text = open(path, encoding="utf-8").read()
        text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        text = re.sub(r"#[^\n]*", "", text)
        text = re.sub(r"typedef\s+struct[^{;]*\{[^}]*\}[^;]*;", "", text, flags=re.S)
        text = re.sub(r"\btypedef\b[^;{]*;", "", text)  # function-pointer types are not functions
        for m in re.finditer(r"\b(ps_\w+)\s*\([^;{]*\)\s*;", text):
            names.add(m.group(1))
    return names


def test_every_public_function_is_in_the_null_walk():
    declared = _declared()
    assert len(declared) > 150, sorted(declared)  # the parser still sees the API
    walk = open(os.path.join(ROOT, "tests", "c", "test_null_api.c"), encoding="utf-8").read()
    called = set(re.findall(r"\b(ps_\w+)\s*\(", walk))
    missing = sorted(declared - called)
    assert not missing, ("public functions not called with NULL in tests/c/test_null_api.c: "
                         + ", ".join(missing))
