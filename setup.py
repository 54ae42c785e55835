"""Build the simulator's C core at install (``pip install .`` and ``pip install -e .``).

The metadata lives in pyproject.toml; this file only adds the core, a shared library
that :mod:`pad_design.simulation.build` loads with ctypes (its opening lines say why).
The sources, flags and source hash come from that module, read by path: it needs only
the standard library, so the isolated build environment has all it needs.
"""

import importlib.util
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location(
    "_pad_core_build", HERE / "pad_design" / "simulation" / "build.py"
)
core = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(core)
CSRC = Path("pad_design") / "simulation" / "csrc"


class BuildCore(build_ext):
    """build_ext that names what to install when there is no C compiler."""

    def run(self):
        try:
            core.compiler()
        except core.CompileError as exc:
            sys.exit(f"error: {exc}")
        super().run()

    def get_export_symbols(self, ext):
        return []  # a ctypes library, not a CPython module: no PyInit_ to export


setup(
    ext_modules=[
        Extension(
            f"pad_design.simulation.{core.EXTENSION_NAME}",
            sources=[str(CSRC / s) for s in core.CORE_SOURCES],
            include_dirs=[str(CSRC)],
            define_macros=[("PAD_CORE_SOURCE_HASH", f'"{core.source_hash(HERE / CSRC)}"')],
            extra_compile_args=[f for f in core.COMPILE_FLAGS if f not in ("-O2", "-fPIC")]
            + ["-O2"],
            libraries=["m"],
        )
    ],
    cmdclass={"build_ext": BuildCore},
)
