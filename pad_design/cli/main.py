"""``pad-design``: the command-line entry point.

Each subcommand lives in its own module with ``register(subparsers)`` and
``run(args) -> int``; heavy imports happen inside ``run``, so ``--help``
stays fast.

Exit codes: 0 done (and verified), 1 a criterion not met (the only meaning of 1),
2 bad input or an output that cannot be written (one line on stderr, nothing on
disk changed), 3 an internal error (one line asking for a report), 130 / 143
interrupted by SIGINT / SIGTERM (temporary files removed). A closed stdout (``| head``)
ends the command quietly.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import signal
import sys
import threading
import traceback
import warnings
from pathlib import Path

from pad_design import __version__
from pad_design.errors import InputError, PadDesignError

#: subcommand modules, in the order --help lists them
COMMANDS = (
    "derive",
    "tune",
    "simulate",
    "pullout_map",
    "identify",
    "robustness",
    "faults",
    "warm_up",
)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (exit code 2).

    Values such as ``-13Hz`` are read as (negative) values, not as unknown
    options, so that the quantity parser can say what is wrong with them.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)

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


#: exit code of an internal error (a bug: please report it)
EXIT_INTERNAL = 3


class _Terminated(BaseException):
    """SIGTERM, raised where the process is so that ``finally`` blocks clean up."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised in a subprocess test
    raise _Terminated


def _check_environment() -> None:
    """Environment variables the tool reads, checked before numpy is imported."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None and not re.fullmatch(r"[0-9]{1,12}", epoch.strip()):
        raise InputError(
            f"SOURCE_DATE_EPOCH={epoch!r} is not a whole number of seconds since 1970; "
            "unset it or give e.g. SOURCE_DATE_EPOCH=1700000000"
        )


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (module docstring)."""
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv  # the command as given, for the reports' provenance
    previous = signal.getsignal(signal.SIGTERM)
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        _check_environment()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # results are checked instead
            return int(args.run(args) or 0)
    except PadDesignError as exc:
        print(f"pad-design {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # the reader went away (`| head`): say nothing more, and keep Python from
        # complaining at exit about the unflushed stdout
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # stdout/stderr themselves failed (e.g. /dev/full)
        with contextlib.suppress(OSError):
            print(
                f"pad-design {args.command}: error: cannot write output: {exc.strerror}",
                file=sys.stderr,
            )
        return 2
    except KeyboardInterrupt:
        print("pad-design: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print("pad-design: terminated", file=sys.stderr)
        return 143
    except (Exception, RecursionError) as exc:  # a bug: one line, and where to report it
        where = traceback.extract_tb(exc.__traceback__)[-1]
        print(
            f"pad-design {args.command}: internal error: {type(exc).__name__}: {exc} "
            f"(at {Path(where.filename).name}:{where.lineno}); please report it with the "
            "command line",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
