"""The firmware options of ``pad-design tune``: ``--header``, ``--format``, ``--header-json``,
``--reference-c`` (argparse stays in the CLI package; the firmware package writes).

``pad_design.cli.tune`` calls :func:`add_header_options` in ``register`` and
:func:`write_header_outputs` in ``run`` once the tuning is done.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pad_design.tuning import TuningResult

__all__ = [
    "add_header_options",
    "check_header_options",
    "check_reference_output",
    "prepare_header_outputs",
    "reference_file_names",
    "write_header_outputs",
]


def add_header_options(parser: argparse.ArgumentParser) -> None:
    """Add the header options to a subcommand's parser."""
    g = parser.add_argument_group("firmware header")
    g.add_argument(
        "--header",
        metavar="FILE",
        help="write the C gain header (e.g. pad_gains.h) for the tuned controller",
    )
    g.add_argument(
        "--format",
        default="float",
        metavar="float|q24|qN",
        help="number format of the header's loop constants: float (default), or "
        "Q format qN (1 <= N <= 30) written as 32-bit integers as well",
    )
    g.add_argument(
        "--header-json", metavar="FILE", help="write the header's numbers as JSON (needs --header)"
    )
    g.add_argument(
        "--reference-c",
        metavar="DIR",
        help="write the reference C controller into DIR: pad_controller.c/.h (float32), "
        "or pad_controller_q.c/.h (integer) with --format qN",
    )


def check_header_options(args: argparse.Namespace) -> int | None:
    """Validate the header options before any work; returns the Q bits (None: float).

    Raises
    ------
    InputError
        A bad ``--format``, ``--format``/``--header-json``/``--reference-c``
        without ``--header``, or ``--reference-c`` naming something that exists and
        is not a directory (a missing directory is created when writing).
        (With ``--format qN``, ``--reference-c`` writes the fixed-point
        controller.)
    """
    from pad_design.errors import InputError
    from pad_design.qformat import parse_format

    q_bits = parse_format(args.format)
    if args.header is None:
        if args.header_json or args.reference_c or args.format != "float":
            raise InputError("--format, --header-json and --reference-c need --header FILE")
        return q_bits
    from pad_design.io import check_writable

    check_writable(args.header, "--header")
    if args.header_json:
        check_writable(args.header_json, "--header-json")
    ref = None if args.reference_c is None else Path(args.reference_c)
    if ref is not None and ref.exists() and not ref.is_dir():
        raise InputError(f"--reference-c {args.reference_c!r} exists and is not a directory")
    return q_bits


def check_reference_output(args: argparse.Namespace, output_updates: int) -> None:
    """Refuse ``--reference-c`` for a drive with more than one output update per period.

    The reference controller writes V_x, V_y once per period; gains verified with a
    faster output stage need that stage in the firmware, which it does not have.
    """
    from pad_design.errors import InputError

    if args.reference_c is not None and output_updates != 1:
        raise InputError(
            f"--reference-c: drive.output_updates = {output_updates}, but the reference "
            "controller writes V_x, V_y once per period; allowed: output_updates = 1 "
            "(the header alone may be written)"
        )


def prepare_header_outputs(
    args: argparse.Namespace, result: TuningResult, command: str
) -> list[tuple[str, str]]:
    """Render everything the header options ask for: ``(path, text)`` pairs, nothing written.

    Raises
    ------
    InputError
        A bad ``--format``, ``--header-json`` or ``--reference-c`` without
        ``--header``, or gains that cannot be represented in the Q format.
    """
    from pad_design.firmware.header import HeaderInputs, render_header_files
    from pad_design.firmware.reference import reference_sources

    q_bits = check_header_options(args)
    if args.header is None:
        return []
    inputs = HeaderInputs.from_tuning(result, command)
    check_reference_output(args, inputs.controller.output_updates)
    if args.reference_c is not None and q_bits is not None:
        inputs.controller.fixed_point(q_bits)  # refuse before writing anything
    text, sidecar = render_header_files(inputs, q_bits, with_json=args.header_json is not None)
    out = [(args.header, text)]
    if sidecar is not None:
        out.append((args.header_json, sidecar))
    if args.reference_c is not None:
        out += [
            (str(Path(args.reference_c) / name), src)
            for name, src in reference_sources(q_bits).items()
        ]
    return out


def reference_file_names(args: argparse.Namespace) -> list[str]:
    """The files ``--reference-c DIR`` will write (for the same-file check)."""
    from pad_design.firmware.reference import Q_SOURCE_NAMES, SOURCE_NAMES
    from pad_design.qformat import parse_format

    if args.reference_c is None:
        return []
    names = SOURCE_NAMES if parse_format(args.format) is None else Q_SOURCE_NAMES
    return [str(Path(args.reference_c) / n) for n in names]


def write_header_outputs(
    args: argparse.Namespace, result: TuningResult, command: str
) -> list[str]:
    """Write what the header options ask for from a tuning result; returns the paths written.

    Everything is rendered (and refused, if it must be) before the first write.
    """
    from pad_design.errors import InputError
    from pad_design.io import atomic_write_text

    pending = prepare_header_outputs(args, result, command)
    if args.reference_c is not None and pending:
        try:
            Path(args.reference_c).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(
                f"--reference-c: cannot create {args.reference_c!r}: {exc.strerror}"
            ) from None
    for path, text in pending:
        atomic_write_text(path, text)
    return [path for path, _ in pending]
