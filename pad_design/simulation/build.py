"""Build and load the simulator's C core (``csrc/``): at install, on demand, or with a
user's firmware step in the loop.

Why a plain shared library loaded with ``ctypes`` rather than a CPython extension:
the core's interface is a few functions over flat arrays (``csrc/pad_core.h``), which
ctypes calls with the GIL released, so members run on several Python threads with no
glue code to write or keep; and the same sources build the software-in-the-loop library
with a user's ``pad_controller.c`` (:func:`firmware_library`) with nothing but the
system C compiler.

``pip install`` compiles the core once (``setup.py`` imports this file by path; it needs
nothing but the standard library). :func:`core_library` loads that build when its
source hash matches the sources shipped beside it, and otherwise (an edited checkout, a
mutant) compiles them into a cache directory keyed by that hash, in about a second.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.machinery
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

__all__ = [
    "COMPILE_FLAGS",
    "CORE_SOURCES",
    "CompileError",
    "core_library",
    "firmware_library",
    "source_hash",
]

SOURCE_DIR = Path(__file__).resolve().parent / "csrc"
#: the translation units of the core
CORE_SOURCES = ("pad_core.c", "pad_steps.c", "pad_steps_q.c")
#: the float32 step must not fuse multiply-adds (the firmware's own rule) and the
#: physics keeps IEEE semantics; errno is never read, so sin/cos calls may be shared
COMPILE_FLAGS = ("-O2", "-std=c11", "-ffp-contract=off", "-fno-math-errno", "-fPIC")
#: the library's name inside the package, as setuptools builds it
EXTENSION_NAME = "_core"
#: what to install when there is no C compiler
NO_COMPILER = (
    "pad-design needs a C compiler to build its simulator core: install gcc "
    "(Debian/Ubuntu: apt-get install gcc; Fedora: dnf install gcc; macOS: xcode-select "
    "--install) or set CC"
)


class CompileError(RuntimeError):
    """A C source did not compile; the message is the compiler's first error line."""


_HASHES: dict[Path, str] = {}


def source_hash(directory: Path = SOURCE_DIR) -> str:
    """SHA-256 (16 hex digits) of every C source and header of the core, and the flags
    (read once per process for the installed sources: an edit is seen by the next)."""
    if directory == SOURCE_DIR and directory in _HASHES:
        return _HASHES[directory]
    digest = hashlib.sha256(" ".join(COMPILE_FLAGS).encode())
    for path in sorted(directory.iterdir()):
        if path.suffix in (".c", ".h", ".inc"):
            digest.update(path.name.encode() + b"\0" + path.read_bytes())
    if directory == SOURCE_DIR:
        _HASHES[directory] = digest.hexdigest()[:16]
    return digest.hexdigest()[:16]


def compiler() -> str:
    """The C compiler: ``$CC``, else ``cc`` or ``gcc`` on the PATH."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name.split()[0]):
            return name
    raise CompileError(NO_COMPILER)


def _first_error(output: str) -> str:
    """The compiler's first error (``file:line: error: …``) or the linker's first
    undefined reference, on one line."""
    lines = [ln.strip() for ln in output.splitlines() if ln.strip()]
    for ln in lines:
        if "undefined reference to" in ln:
            symbol = ln.split("undefined reference to", 1)[1].strip(" `'\u2018\u2019")
            return f"undefined reference to {symbol} (no function of that name is defined)"
    for key in (" error: ", "error:", "error"):
        for ln in lines:
            if key in ln.lower():
                return ln
    return lines[0] if lines else "the compiler failed without a message"


def compile_library(sources, include_dirs, output: Path, defines=(), link_all=False) -> Path:
    """Compile ``sources`` into the shared library ``output`` (atomically); ``link_all``:
    every symbol must be defined (a missing function is a link error, not a load error)."""
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=output.parent)
    os.close(fd)
    cmd = [
        *compiler().split(),
        *COMPILE_FLAGS,
        "-shared",
        *(f"-I{d}" for d in include_dirs),
        *(f"-D{d}" for d in defines),
        *(str(s) for s in sources),
        "-o",
        tmp,
        "-lm",
        *(["-Wl,--no-undefined"] if link_all and sys.platform.startswith("linux") else []),
    ]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise CompileError(_first_error(done.stderr or done.stdout))
        os.replace(tmp, output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return output


def hash_define(digest: str) -> str:
    """The ``-D`` that compiles the source hash into the library."""
    return f'PAD_CORE_SOURCE_HASH="{digest}"'


def cache_dir() -> Path:
    """Where on-demand builds go: ``$PAD_DESIGN_CACHE_DIR`` or ``~/.cache/pad-design``."""
    base = os.environ.get("PAD_DESIGN_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "pad-design",
    )
    return Path(base)


def _installed_build() -> Path | None:
    here = SOURCE_DIR.parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = here / f"{EXTENSION_NAME}{suffix}"
        if path.exists():
            return path
    return None


def _load(path: Path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    lib.pad_core_source_hash.restype = ctypes.c_char_p
    return lib


_LOCK = threading.Lock()
_LOADED: dict[str, ctypes.CDLL] = {}
_CORE: list[ctypes.CDLL] = []


def core_library() -> ctypes.CDLL:
    """The core built from the sources beside this module (loaded once per process: the
    sources are read once, so an edit is seen by the next process)."""
    if _CORE:
        return _CORE[0]
    digest = source_hash()
    with _LOCK:
        if digest in _LOADED:
            return _LOADED[digest]
        path = _installed_build()
        lib = _load(path) if path is not None else None
        if lib is None or lib.pad_core_source_hash().decode() != digest:
            target = cache_dir() / f"core-{digest}" / f"pad_core{_so_suffix()}"
            if not target.exists():
                compile_library(
                    [SOURCE_DIR / s for s in CORE_SOURCES],
                    [SOURCE_DIR],
                    target,
                    [hash_define(digest)],
                )
            lib = _load(target)
        _LOADED[digest] = lib
        _CORE.append(lib)
        return lib


def _so_suffix() -> str:
    return ".dll" if sys.platform == "win32" else ".so"


def firmware_library(
    directory: str | os.PathLike[str], defines=(), fixed_point: bool = False
) -> ctypes.CDLL:
    """The core with the step of ``directory`` (its ``pad_controller.c``, ``.h`` and
    ``pad_gains.h``) in the loop instead of the built-in one (``pad_sil.c``), compiled once
    per content into the cache; ``defines`` are the ``PAD_FIRMWARE_*`` settings the header
    checks; ``fixed_point``: a ``--format qN`` directory (``pad_controller_q.c/.h``,
    ``pad_sil_q.c``). Raises :class:`CompileError` with the compiler's (or linker's) first
    error, which names a missing symbol or field of the header's API."""
    directory = Path(directory)
    digest = hashlib.sha256(source_hash().encode() + repr(sorted(defines)).encode())
    files = FIRMWARE_Q_FILES if fixed_point else FIRMWARE_FILES
    for name in files:
        digest.update(name.encode() + b"\0" + (directory / name).read_bytes())
    key = digest.hexdigest()[:16]
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key]
        target = cache_dir() / f"sil-{key}" / f"pad_sil{_so_suffix()}"
        if not target.exists():
            compile_library(
                [
                    *(SOURCE_DIR / s for s in CORE_SOURCES),
                    SOURCE_DIR / ("pad_sil_q.c" if fixed_point else "pad_sil.c"),
                    directory / files[0],
                ],
                [directory, SOURCE_DIR],
                target,
                [hash_define(source_hash()), *defines],
                link_all=True,
            )
        lib = _load(target)
        _LOADED[key] = lib
        return lib


#: what a firmware directory holds (``pad-design tune --header DIR/pad_gains.h --reference-c DIR``)
FIRMWARE_FILES = ("pad_controller.c", "pad_controller.h", "pad_gains.h")
#: and a fixed-point one (``--format qN``)
FIRMWARE_Q_FILES = ("pad_controller_q.c", "pad_controller_q.h", "pad_gains.h")


def is_built() -> bool:
    """True when :func:`core_library` loads without compiling."""
    digest = source_hash()
    if digest in _LOADED or (cache_dir() / f"core-{digest}").exists():
        return True
    path = _installed_build()
    return path is not None and _load(path).pad_core_source_hash().decode() == digest
