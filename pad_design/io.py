"""Atomic file output: a failed or interrupted run never leaves a half-written
file, and an existing file is replaced only once the new content is complete."""

from __future__ import annotations

import contextlib
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from pad_design.errors import InputError

__all__ = [
    "atomic_open",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_writable",
    "json_number",
    "json_safe",
    "output_path",
    "save_figure",
]


def json_number(x: float | None) -> float | None:
    """A number for JSON: NaN and ±inf become ``None`` (null), the one rule of every output."""
    return float(x) if x is not None and math.isfinite(x) else None


def json_safe(data: Any) -> Any:
    """``data`` with every float passed through :func:`json_number` (dicts, lists, tuples)."""
    if isinstance(data, dict):
        return {k: json_safe(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [json_safe(v) for v in data]
    if isinstance(data, float):
        return json_number(data)
    return data


def output_path(path: str | os.PathLike[str], what: str = "output") -> Path:
    """The file an output to ``path`` writes: a symlink's target, never a special file.

    A regular file (or a new name) is written in place; a symlink is written through
    to its target (the link stays a link); a device, FIFO, socket or directory is
    refused, since renaming a file over it would destroy it.

    Raises
    ------
    InputError
        For a path that is not, and does not lead to, a regular file or a new name.
    """
    target = Path(os.path.realpath(path))
    if target.exists() and not target.is_file():
        kind = (
            "a directory"
            if target.is_dir()
            else "a FIFO"
            if stat.S_ISFIFO(target.stat().st_mode)
            else "a socket"
            if stat.S_ISSOCK(target.stat().st_mode)
            else "a device"
        )
        raise InputError(f"{what}: {str(path)!r} is {kind}, not a regular file; give a file name")
    return target


def check_writable(path: str | os.PathLike[str], what: str = "output") -> None:
    """Raise :class:`~pad_design.errors.InputError` now if ``path`` could not be written later.

    Commands call this for every output before doing any work, so that a bad
    path never costs a run or leaves some outputs written and others not.
    """
    target = output_path(path, what)
    directory = target.parent
    if not directory.is_dir():
        raise InputError(
            f"{what}: cannot write {str(path)!r}: directory {str(directory)!r} does not exist"
        )
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError(f"{what}: cannot write {str(path)!r}: directory is not writable")


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; rename it over ``path`` on success.

    If the body raises, the temporary file is removed and ``path`` is untouched.
    An operating-system error becomes an :class:`~pad_design.errors.InputError` naming the path.
    """
    check_writable(path)
    target = output_path(path)  # through a symlink to its target, in the target's directory
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror}") from None
    # mkstemp creates 0600; give the file the mode an ordinary open() would (or keep the old one)
    try:
        mode_bits = target.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode_bits = 0o666 & ~umask
    os.chmod(tmp, mode_bits)
    try:
        with os.fdopen(
            fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": ""})
        ) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror}") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def save_figure(figure: Any, path: str | os.PathLike[str], dpi: int = 110) -> Path:
    """Save a matplotlib figure atomically, in the format its suffix names (png, pdf, svg)."""
    import io

    suffix = Path(path).suffix.lower().lstrip(".") or "png"
    buf = io.BytesIO()
    figure.savefig(buf, format=suffix, dpi=dpi, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)
