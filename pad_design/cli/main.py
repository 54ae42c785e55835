"""``pad-design``: the command-line entry point.

Each subcommand lives in its own module with ``register(subparsers)`` and
``run(args) -> int``; heavy imports happen inside ``run``, so ``--help``
stays fast. Every :class:`~pad_design.errors.PadDesignError` becomes one
line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

from pad_design import __version__
from pad_design.errors import PadDesignError

#: subcommand modules, in the order --help lists them
COMMANDS = ("derive", "tune", "simulate", "pullout_map", "warm_up")


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (exit code 2).

    Values such as ``-13Hz`` are read as (negative) values, not as unknown
    options, so that the quantity parser can say what is wrong with them.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser, used by ``main`` and by the docs' CLI reference."""
    parser = _Parser(
        prog="pad-design",
        description="Design, verify and ship the vector speed control of a piezoelectric "
        "actuator drive (Noliac PAD 7344 preset embedded).",
    )
    parser.add_argument("--version", action="version", version=f"pad-design {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"pad_design.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 check failed, 2 bad input)."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv  # the command as given, for the reports' provenance
    try:
        return int(args.run(args) or 0)
    except PadDesignError as exc:
        print(f"pad-design {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pad-design: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
