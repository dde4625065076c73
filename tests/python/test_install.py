"""The package as installed: versions, the command line's --version and `scenes show`,
the files a wheel must carry, and the ABI guard as Python meets it.

References: the version is one number in three places (version.h's PS_VERSION_STRING,
which ps_version() returns, the package's __version__, pyproject.toml's version); a
scene printed by `scenes show` is the bundled file, byte for byte, and valid TOML
(tomllib, the standard library's parser)."""
import os
import subprocess
import sys
import tomllib

import pytest

import libparticle as lp
from conftest import PYPATH, ROOT
from libparticle.scene import bundled

PKG = os.path.dirname(os.path.abspath(lp.__file__))


def cli(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = PYPATH + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "libparticle", *args], capture_output=True,
                          text=True, env=env, timeout=120)


def test_versions_agree():
    c = lp.ffi.string(lp.lib.ps_version()).decode()
    assert lp.__version__ == c
    n = lp.lib.ps_version_number()
    assert n == sum(int(p) * m for p, m in zip(c.split("."), (10000, 100, 1)))
    pyproject = os.path.join(ROOT, "bindings", "python", "pyproject.toml")
    with open(pyproject, "rb") as f:
        assert tomllib.load(f)["project"]["version"] == c


def test_cli_version():
    r = cli("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("libparticle %s (C library %s, %s, " % (
        lp.__version__, lp.__version__, lp.PRECISION)), r.stdout
    assert ("with GSL" in r.stdout) == lp.BUILT_WITH_GSL


@pytest.mark.parametrize("name", sorted(bundled()))
def test_scenes_show_prints_the_bundled_file(name):
    r = cli("scenes", "show", name)
    assert r.returncode == 0, r.stderr
    with open(bundled()[name], encoding="utf-8") as f:
        text = f.read()
    assert r.stdout == text
    assert tomllib.loads(r.stdout)["world"]  # a scene file: it has a [world] table


def test_scenes_show_unknown_and_bad_usage():
    r = cli("scenes", "show", "no_such_scene")
    assert r.returncode == 2 and "no bundled scene 'no_such_scene'" in r.stderr
    assert "fountain" in r.stderr  # names the ones there are
    r = cli("scenes", "shw", "fountain")
    assert r.returncode == 2 and "usage" in r.stderr


def test_package_carries_its_data():
    """What a wheel must contain (this runs against the installed one in CI)."""
    assert os.path.isfile(os.path.join(PKG, "py.typed"))
    assert os.path.isfile(os.path.join(PKG, "__init__.pyi"))
    scenes = sorted(os.listdir(os.path.join(PKG, "scenes")))
    assert "fountain.toml" in scenes and len(scenes) == len(bundled()) >= 6


def test_abi_guard_from_python():
    d = lp.ffi.new("ps_world_def *")
    d[0] = lp.lib.ps_world_def_default()
    assert d.abi == lp.lib.PS_ABI
    w = lp.ffi.new("ps_world **")
    st = lp.lib.ps_world_create(d, w)
    assert st == lp.lib.PS_OK
    lp.lib.ps_world_destroy(w[0])
    # a def recorded by headers with the other ps_real (bits 12-15: sizeof(ps_real))
    lp.lib.ps_world_def_fill(d, lp.lib.PS_ABI ^ (0xC << 12))
    assert lp.lib.ps_world_create(d, w) == lp.lib.PS_ERR_ABI
    with pytest.raises(lp._core.AbiError, match="PS_ERR_ABI"):
        lp.check(lp.lib.ps_world_create(d, w))


def test_stub_declares_every_public_name():
    """A name exported by __init__.py but missing from __init__.pyi is an error for a
    type-checked user (mypy reads only the stub): add it there too."""
    import ast
    import inspect

    with open(os.path.join(PKG, "__init__.pyi"), encoding="utf-8") as f:
        tree = ast.parse(f.read())
    declared = set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 1:  # the package's own names
            declared.update(a.asname or a.name for a in node.names)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            declared.add(node.target.id)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            declared.add(node.name)
    with open(os.path.join(PKG, "__init__.py"), encoding="utf-8") as f:
        init = ast.parse(f.read())
    # submodules are public names only when __init__.py imports them as such
    # (`from . import ensemble`); the others are there as a side effect of importing
    modules = {a.asname or a.name for node in init.body if isinstance(node, ast.ImportFrom)
               and node.level == 1 and node.module is None for a in node.names}
    def submodule(obj):
        return inspect.ismodule(obj) and getattr(obj, "__name__", "").startswith("libparticle.") \
            and obj is not lp.lib

    public = {n for n in dir(lp) if not n.startswith("_")
              and (not submodule(getattr(lp, n)) or n in modules)} | {"__version__"}
    missing = sorted(public - declared)
    assert not missing, "add to libparticle/__init__.pyi: %s" % missing
    stale = sorted(declared - public - {"__version__"})
    assert not stale, "in __init__.pyi but not in the package: %s" % stale
