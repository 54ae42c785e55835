"""Regenerate every committed generated file: ``python -m pad_design.regenerate``.

The derivation's (``pad_design/_equations.py``, the renderings;
:mod:`pad_design.symbolic.regenerate`) and the simulator core's C sources printed from
the project's single sources: ``csrc/pad_equations.h`` (the same equations, by sympy's C
printer), ``csrc/pad_layout.h`` (:mod:`pad_design.simulation.layout`) and
``csrc/pad_controller.c/.h`` and ``csrc/pad_controller_q.c/.h`` (the firmware's
reference steps, float and fixed point, as ``--reference-c`` ships them).
``tests/test_generated.py`` fails when any of them is stale.
"""

from __future__ import annotations

from pathlib import Path

from pad_design.io import atomic_write_text

CORE_DIR = Path(__file__).resolve().parent / "simulation" / "csrc"


def core_sources() -> dict[Path, str]:
    """The generated files of the simulator core, by path, as they must read now."""
    from pad_design.firmware.reference import reference_sources
    from pad_design.simulation.layout import c_header
    from pad_design.symbolic.codegen import generate_c_header

    out = {
        CORE_DIR / "pad_equations.h": generate_c_header(),
        CORE_DIR / "pad_layout.h": c_header(),
    }
    out.update({CORE_DIR / name: text for name, text in reference_sources().items()})
    out.update({CORE_DIR / name: text for name, text in reference_sources(24).items()})
    return out


def main() -> None:
    """Write every generated file and print its path."""
    from pad_design.symbolic import regenerate

    regenerate.main()
    for path, text in core_sources().items():
        atomic_write_text(path, text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
