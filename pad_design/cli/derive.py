"""``pad-design derive``: print the derived equations and the misprint table."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``derive`` subcommand."""
    p = sub.add_parser(
        "derive",
        help="derive eqs. (6)-(13) from the Lagrangian (sympy) and list the paper's misprints",
        description="Derive the PAD equations (6)-(13) symbolically from the "
        "Lagrangians (3), constraints (4) and Rayleigh function (5), and compare "
        "each printed term of the paper with the derivation.",
    )
    p.add_argument(
        "--format",
        choices=("text", "latex", "markdown"),
        default="text",
        help="output format (default: text)",
    )
    p.add_argument(
        "--output", "-o", metavar="FILE", help="write to FILE (atomically) instead of stdout"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Render and print (or write) the derivation."""
    from pad_design.symbolic.report import render

    text = render(args.format)
    if args.output:
        from pad_design.io import atomic_write_text

        atomic_write_text(args.output, text)
        print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
