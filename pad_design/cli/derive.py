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
    p.add_argument(
        "--rederive",
        action="store_true",
        help="run the sympy derivation now (about 8 s) instead of printing the committed "
        "result (which the test suite checks against it)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but the derivation")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print (or write) the derivation: the committed rendering, or sympy's with --rederive."""
    if args.rederive:
        from pad_design.symbolic.report import render

        text = render(args.format)
    else:
        from importlib import resources

        suffix = {"text": "txt", "latex": "tex", "markdown": "md"}[args.format]
        text = (
            resources.files("pad_design.data").joinpath(f"derivation.{suffix}").read_text("utf-8")
        )
    if args.output:
        from pad_design.io import atomic_write_text

        atomic_write_text(args.output, text)
        if not args.quiet:
            print(f"wrote {args.output}")
    else:
        print(text, end="")
    return 0
