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
    "counter_settings",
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
        "--max-quantisation-error",
        default="1e-3",
        metavar="REL",
        help="largest relative error a Q format may give any loop constant (default 1e-3)",
    )
    g.add_argument(
        "--counter-bits",
        choices=("16", "32"),
        help="width of the firmware's position counter (default: the parameters', 32)",
    )
    g.add_argument(
        "--counter-modulus",
        metavar="N",
        help="the counter counts 0 .. N-1 (e.g. eQEP with QPOSMAX = CPR-1); 0: free-running",
    )
    g.add_argument(
        "--encoder-direction",
        choices=("1", "-1"),
        help="-1 when the counter counts down as the shaft turns forward",
    )
    g.add_argument(
        "--prefix",
        default="PAD_",
        help="prefix of the header's macros and include guard, e.g. M1_ for a second axis "
        "(default PAD_; the reference C needs PAD_)",
    )
    g.add_argument(
        "--allow-unverified",
        action="store_true",
        help="write the header of a design that fails verification; it then refuses to "
        "build unless the firmware defines PAD_ALLOW_UNVERIFIED_GAINS",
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
    from pad_design.firmware.header import check_prefix
    from pad_design.qformat import parse_format

    q_bits = parse_format(args.format)
    max_quantisation_error(args)
    check_prefix(args.prefix)
    if args.reference_c is not None and args.prefix != "PAD_":
        raise InputError(
            f"--reference-c: the reference controller reads the PAD_ macros; it cannot be "
            f"written with --prefix {args.prefix} (write the header alone, or use PAD_)"
        )
    if args.header is None:
        if (
            args.header_json
            or args.reference_c
            or args.format != "float"
            or args.allow_unverified
            or args.prefix != "PAD_"
        ):
            raise InputError(
                "--format, --header-json, --reference-c and --allow-unverified need --header FILE"
            )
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


def counter_settings(args: argparse.Namespace) -> dict[str, int]:
    """The drive fields the counter options set (validated by the parameter model)."""
    from pad_design.units import parse_quantity

    out: dict[str, int] = {}
    if args.counter_bits is not None:
        out["counter_bits"] = int(args.counter_bits)
    if args.counter_modulus is not None:
        value = parse_quantity(args.counter_modulus, "counts", name="--counter-modulus")
        out["counter_modulus"] = int(value) if value == int(value) else -1
    if args.encoder_direction is not None:
        out["encoder_direction"] = int(args.encoder_direction)
    return out


def max_quantisation_error(args: argparse.Namespace) -> float:
    """``--max-quantisation-error`` as a number in (0, 1)."""
    from pad_design.errors import InputError
    from pad_design.units import parse_quantity

    value = parse_quantity(
        args.max_quantisation_error,
        "dimensionless",
        name="--max-quantisation-error",
        allow_zero=False,
    )
    if not value < 1:
        raise InputError(f"--max-quantisation-error {value:g} must be in (0, 1)")
    return value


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
    from dataclasses import replace

    inputs = replace(
        HeaderInputs.from_tuning(result, command),
        max_quantisation_error=max_quantisation_error(args),
    )
    check_reference_output(args, inputs.controller.output_updates)
    if args.reference_c is not None and q_bits is not None:
        inputs.controller.fixed_point(q_bits, inputs.max_quantisation_error)  # refuse now
    text, sidecar = render_header_files(
        inputs,
        q_bits,
        with_json=args.header_json is not None,
        allow_unverified=args.allow_unverified,
        prefix=args.prefix,
    )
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
