"""Regenerate the committed artefacts of the derivation.

``python -m pad_design.symbolic.regenerate`` writes ``pad_design/_equations.py``,
``derivations/equations.md`` and the three renderings ``pad-design derive``
prints without sympy (``pad_design/data/derivation.{txt,tex,md}``), atomically.
``tests/test_generated.py`` checks all are up to date.
"""

from __future__ import annotations

from pathlib import Path

from pad_design.io import atomic_write_text

PACKAGE_DIR = Path(__file__).resolve().parents[1]
REPO_DIR = PACKAGE_DIR.parent
EQUATIONS_MODULE = PACKAGE_DIR / "_equations.py"
DERIVATION_DOC = REPO_DIR / "derivations" / "equations.md"
#: ``pad-design derive --format F`` prints this committed rendering (no sympy)
RENDERED = {
    "text": PACKAGE_DIR / "data" / "derivation.txt",
    "latex": PACKAGE_DIR / "data" / "derivation.tex",
    "markdown": PACKAGE_DIR / "data" / "derivation.md",
}


def main() -> None:
    """Write both generated files and print their paths."""
    from pad_design.symbolic.codegen import generate_module
    from pad_design.symbolic.report import render

    atomic_write_text(EQUATIONS_MODULE, generate_module())
    DERIVATION_DOC.parent.mkdir(exist_ok=True)
    atomic_write_text(DERIVATION_DOC, render("markdown"))
    print(f"wrote {EQUATIONS_MODULE}\nwrote {DERIVATION_DOC}")
    for fmt, path in RENDERED.items():
        atomic_write_text(path, render(fmt))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
