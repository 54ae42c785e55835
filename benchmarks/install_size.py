"""Disk size of pad-design's runtime dependencies, as installed in this environment.

Prints each distribution's installed size (from its RECORD) and the total, so the
README's install-size figure is measured, not guessed. Run: ``python benchmarks/install_size.py``.
"""

from __future__ import annotations

import importlib.metadata as md
import re
from pathlib import Path


def installed_bytes(dist: md.Distribution) -> int:
    """Sum of the file sizes a distribution installed (its RECORD)."""
    total = 0
    for f in dist.files or ():
        path = Path(dist.locate_file(f))
        if path.is_file():
            total += path.stat().st_size
    return total


def runtime_closure(name: str) -> list[str]:
    """The distribution and everything it requires at runtime (no extras), by name."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        n = re.split(r"[\s<>=!;\[(~]", todo.pop(), maxsplit=1)[0].lower().replace("_", "-")
        if n in seen:
            continue
        try:
            dist = md.distribution(n)
        except md.PackageNotFoundError:
            continue
        seen.add(n)
        for req in dist.requires or ():
            if "extra ==" not in req:
                todo.append(req)
    return sorted(seen)


def main() -> None:
    names = runtime_closure("pad-design")
    sizes = {n: installed_bytes(md.distribution(n)) for n in names}
    for n, b in sorted(sizes.items(), key=lambda kv: -kv[1]):
        print(f"{n:28s} {b / 2**20:8.1f} MiB")
    total = sum(sizes.values())
    numba = sizes.get("numba", 0) + sizes.get("llvmlite", 0)
    print(f"{'total':28s} {total / 2**20:8.1f} MiB ({len(names)} distributions)")
    print(f"{'numba + llvmlite':28s} {numba / 2**20:8.1f} MiB ({numba / total:.0%} of it)")


if __name__ == "__main__":
    main()
