"""Builds the cffi extension through build_ffi.py (see there for LP_LIB, LP_PRECISION,
LP_GSL, LP_CFLAGS). Metadata is in pyproject.toml.

    pip install bindings/python          # compiles the C sources into the extension
    pip install -e bindings/python       # the same, in place
    python -m build bindings/python      # sdist (with a copy of the C sources) + wheel

Every build compiles afresh (build_ext --force): a build directory left by another
configuration (another LP_GSL or LP_PRECISION, GSL installed since) is never reused.
The wheel is abi3 (cffi's limited-API extension): one wheel for CPython 3.11 and later.
"""
import glob
import os
import shutil
import sys

from setuptools import setup
from setuptools.command.build_ext import build_ext
from setuptools.command.sdist import sdist

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)  # build_ffi (a PEP 517 backend does not put HERE on the path)


class BuildExt(build_ext):
    def finalize_options(self):
        super().finalize_options()
        self.force = True

    def build_extension(self, ext):
        import build_ffi  # the builder cffi_modules also runs: its C sources and flags

        fb = build_ffi.ffibuilder
        if ext.name == "libparticle._libparticle" and fb._lp_sources:
            print("libparticle: compiling the C library (%s, %s)" % (
                "float" if "-DPS_FLOAT" in fb._lp_cflags else "double",
                "with GSL" if fb._lp_gsl else "without GSL: pkg-config finds none or LP_GSL=0; "
                "the gsl:* integrators answer UnsupportedError"), file=sys.stderr)
            objects = self.compiler.compile(
                fb._lp_sources, output_dir=os.path.join(self.build_temp, "libparticle_c"),
                include_dirs=fb._lp_include_dirs, extra_postargs=fb._lp_cflags,
                debug=self.debug)
            ext.extra_objects = list(ext.extra_objects or []) + objects
        super().build_extension(ext)

    def run(self):
        super().run()
        if self.inplace:  # pip install -e: drop a `make python` build that would shadow it
            for ext in self.extensions:
                keep = os.path.basename(self.get_ext_filename(ext.name))
                for path in glob.glob(os.path.join(HERE, "libparticle", "_libparticle.*")):
                    if os.path.basename(path) != keep and path.endswith(".so"):
                        os.remove(path)


class Sdist(sdist):
    """Puts the library's C tree (include/, src/) into the sdist as libparticle_c/, so
    that a wheel can be built from the sdist alone (build_ffi.py looks there first)."""

    def make_release_tree(self, base_dir, files):
        super().make_release_tree(base_dir, files)
        src = os.path.join(ROOT, "libparticle")
        dst = os.path.join(base_dir, "libparticle_c")
        if os.path.isdir(src) and not os.path.isdir(dst):
            for sub in ("include", "src"):
                shutil.copytree(os.path.join(src, sub), os.path.join(dst, sub),
                                ignore=shutil.ignore_patterns("*.o", "*.a", "*.so"))


setup(
    cffi_modules=["build_ffi.py:ffibuilder"],
    cmdclass={"build_ext": BuildExt, "sdist": Sdist},
    options={"bdist_wheel": {"py_limited_api": "cp311"}},
)
