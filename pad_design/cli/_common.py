"""Helpers shared by the CLI subcommands (private to :mod:`pad_design.cli`).

Parsing of the options ``simulate`` and ``pullout-map`` share, the default run
length, the controller a run uses, the command line for provenance, and the
atomic write of text outputs.
"""

from __future__ import annotations

import argparse
import math
import shlex

from pad_design.errors import InputError

LOAD_HELP = (
    "load: a torque ('15mNm', positive brakes the shaft) or a lever "
    "'lever:mass=30g,length=5cm[,zero=90deg]' (horizontal at θ = zero)"
)


def add_common(p: argparse.ArgumentParser) -> None:
    """Options shared by ``simulate`` and ``pullout-map``."""
    p.add_argument("--params", metavar="FILE", help="parameter TOML (default: embedded preset)")
    p.add_argument(
        "--duration",
        default=None,
        help="run length (default 0.5s; with a lever long enough to pass its worst angle)",
    )
    p.add_argument(
        "--bandwidth",
        default="13Hz",
        help="speed-loop crossover for vector mode (default 13Hz; PI with a lever)",
    )


def parse_load(text: str, base):
    """``none``, a torque, or ``lever:mass=..,length=..[,zero=..]`` → (label, Load)."""
    from dataclasses import replace

    from pad_design.units import parse_quantity

    text = text.strip()
    if text in ("", "none", "0"):
        return "none", base
    if text.startswith("lever:"):
        fields = {}
        for part in text[6:].split(","):
            key, sep, value = part.partition("=")
            if not sep or key.strip() not in ("mass", "length", "zero"):
                raise InputError(f"--load {text!r}: expected lever:mass=..,length=..[,zero=..]")
            fields[key.strip()] = value.strip()
        if "mass" not in fields:
            raise InputError(f"--load {text!r}: the lever needs mass=...")
        mass = parse_quantity(fields["mass"], "mass", name="--load mass", allow_zero=False)
        length = parse_quantity(
            fields.get("length", "5cm"), "length", name="--load length", allow_zero=False
        )
        zero = parse_quantity(
            fields.get("zero", "90deg"), "angle", name="--load zero", allow_negative=True
        )
        return text, replace(
            base, lever_mass_kg=mass, lever_length_m=length, lever_zero_angle_rad=zero
        )
    torque = parse_quantity(text, "torque", name="--load", allow_negative=True)
    return text, replace(base, torque_nm=-torque)


def default_duration_s(load, ref_rad_s: float, ramp_s: float, minimum_s: float = 0.5) -> float:
    """0.5 s, or with a lever long enough to pass its worst angle by a quarter turn."""
    from pad_design.simulation.report import lever_peak_angle_rad

    if load.lever_mass_kg <= 0 or ref_rad_s <= 0:
        return minimum_s
    beyond = lever_peak_angle_rad(load, 0.0) + 0.5 * math.pi  # from θ = 0 at the start
    return max(minimum_s, ramp_s + 1.2 * beyond / ref_rad_s)


def electric_hz(args, k: int) -> float:
    """The electric frequency from --speed or --frequency (default 0.56 rev/s)."""
    from pad_design.units import parse_quantity

    if args.frequency is not None:
        return parse_quantity(args.frequency, "frequency", name="--frequency", allow_zero=False)
    speed = parse_quantity(
        args.speed or "0.56rev/s", "angular_speed", name="--speed", allow_zero=False
    )
    return speed * k / (2 * math.pi)


def controller_for(params, bandwidth_hz: float, vd_v: float, speed_band: float | None = None):
    """The tuned controller (PI when the load adds inertia) at ``vd_v`` (``speed_band``:
    the lever's band, ``tune --speed-band``)."""
    from pad_design.simulation.drive import tuned_controller

    kind = "pi" if params.load.total_inertia_kgm2 > 0 else "i"
    return tuned_controller(
        params, bandwidth_hz, vd_v=vd_v, controller=kind, speed_band=speed_band
    )[0]


def parse_band(text: str) -> float:
    """``10%`` or ``0.1``: a share in (0, 1)."""
    from pad_design.errors import InputError

    raw = text.strip()
    try:
        value = float(raw[:-1]) / 100 if raw.endswith("%") else float(raw)
    except ValueError:
        raise InputError(
            f"--speed-band {text!r}: a share of the reference, e.g. 10% or 0.1"
        ) from None
    if not (value == value and 0 < value < 1):
        raise InputError(f"--speed-band {text!r} must be in (0 %, 100 %), e.g. 10%")
    return value


def write_csv(path: str, header: list[str], rows: list[list[object]]) -> None:
    """Write a CSV atomically with the csv module: NaN and ±inf as empty cells, booleans
    as ``true``/``false`` (no Python literals)."""
    import csv
    import io

    def cell(v: object) -> object:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float) and not math.isfinite(v):
            return ""
        return v

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([cell(v) for v in row] for row in rows)
    write_text(path, buf.getvalue())


def make_dir(path: str):
    """Create the ``--plot`` directory (and parents); an OS failure is one line (exit 2)."""
    from pathlib import Path

    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--plot: cannot create directory {path!r}: {exc.strerror}") from None
    return Path(path)


def write_text(path: str, text: str) -> None:
    """Write an output atomically; an OS failure becomes a one-line error (exit 2).

    The file is replaced only once the new content is complete
    (:func:`pad_design.io.atomic_write_text`): a failed write leaves it untouched.
    """
    from pad_design.io import atomic_write_text

    atomic_write_text(path, text)


def command_line(args: argparse.Namespace) -> str:
    """The command as it was given to :func:`pad_design.cli.main.main` (for provenance).

    ``main(argv)`` stores its argv on the namespace, so that a run from a notebook
    or a test records its own arguments, not the Python process's ``sys.argv``.
    """
    return shlex.join(["pad-design", *getattr(args, "argv", [])])


def add_output_options(p: argparse.ArgumentParser, plot_help: str) -> None:
    """``--json FILE|-``, ``--plot DIR`` and ``--quiet``: the same on every subcommand."""
    p.add_argument("--json", metavar="FILE", help="write the result as JSON (SI); '-': stdout")
    p.add_argument("--plot", metavar="DIR", help=plot_help)
    p.add_argument("--quiet", action="store_true", help="print nothing; use the exit code")


def add_scale_options(p: argparse.ArgumentParser) -> None:
    """``--scheduler ADDRESS`` and ``--parquet FILE``: studies on a Dask cluster, streamed."""
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on a dask.distributed cluster (e.g. tcp://10.0.0.5:8786; "
        "needs pad-design[distributed]); the results are the same as here",
    )
    p.add_argument(
        "--parquet",
        metavar="FILE",
        help="write every row to a Parquet file (pandas.read_parquet), streamed chunk by chunk",
    )


def scheduler_client(args: argparse.Namespace):
    """Connect to ``--scheduler`` now (before any work), or None; a clear error if not."""
    if getattr(args, "scheduler", None) is None:
        return None
    from pad_design.simulation.distribute import client_for

    return client_for(args.scheduler)


def check_outputs(
    args: argparse.Namespace,
    *files: tuple[str, str | None],
    inputs: tuple[tuple[str, str | None], ...] = (),
    plot_names: tuple[str, ...] = (),
) -> None:
    """Check every output before any work: ``--json`` (unless '-'), ``--plot DIR``, files.

    No two paths of the command (outputs, the files ``--plot DIR`` will hold, and the
    ``inputs``) may be the same file: an output never overwrites an input or another
    output.

    Raises
    ------
    InputError
        An output that could not be written (missing directory, a directory in the
        way, a device, FIFO or socket, no permission), ``--plot`` naming an existing
        file, or two options naming the same file.
    """
    import os
    from pathlib import Path

    from pad_design.io import check_writable

    named: list[tuple[str, str]] = []
    if getattr(args, "json", None) not in (None, "-"):
        named.append(("--json", args.json))
    plot = getattr(args, "plot", None)
    if plot is not None:
        named += [("--plot", str(Path(plot) / name)) for name in plot_names]
    named += [(option, path) for option, path in files if path]
    outputs = len(named)
    named += [(option, path) for option, path in inputs if path]
    seen: dict[str, str] = {}
    for option, path in named:  # first: a clash is the clearer message
        key = os.path.realpath(path)
        if key in seen and seen[key] != option:
            raise InputError(
                f"{seen[key]} and {option} name the same file {path!r}; give each its own"
            )
        if key in seen:
            raise InputError(f"{option} names {path!r} twice")
        seen[key] = option
    if plot is not None:
        if Path(plot).exists() and not Path(plot).is_dir():
            raise InputError(f"--plot {plot!r} exists and is not a directory; give a directory")
        parent = Path(plot).resolve().parent
        if not parent.is_dir():
            raise InputError(f"--plot {plot!r}: directory {str(parent)!r} does not exist")
    for option, path in named[:outputs]:
        if option != "--plot":
            check_writable(path, option)


def write_json(args: argparse.Namespace, data: object) -> None:
    """Write ``data`` as JSON to ``--json`` (stdout for '-'), NaN and ±inf as null."""
    import json
    import sys

    from pad_design.io import atomic_write_text, json_safe

    text = json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"
    if args.json == "-":
        sys.stdout.write(text)
        return
    atomic_write_text(args.json, text)
    say(args, f"wrote {args.json}")


def say(args: argparse.Namespace, text: str) -> None:
    """Print a line unless ``--quiet`` (or the JSON goes to stdout: keep it clean)."""
    if not getattr(args, "quiet", False) and getattr(args, "json", None) != "-":
        print(text)


def progress_bar(args: argparse.Namespace, what: str):
    """A ``fraction -> None`` callback drawing a tqdm bar on a terminal; None otherwise.

    Nothing is drawn with ``--quiet`` or when stderr is not a terminal (logs, CI).
    """
    import sys

    if getattr(args, "quiet", False) or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    bar = tqdm(total=1000, desc=what, file=sys.stderr, leave=False, unit="‰")

    def update(fraction: float) -> None:
        bar.update(max(0, round(1000 * fraction) - bar.n))
        if fraction >= 1.0:
            bar.close()

    return update


def announce_compile(args: argparse.Namespace) -> None:
    """One line on stderr when the simulator's core must be built first (its sources
    changed since the install: about a second)."""
    import sys

    if getattr(args, "quiet", False):
        return
    from pad_design.simulation.kernel import is_compiled

    if not is_compiled():
        print(
            "pad-design: building the simulator's C core from its sources (they changed "
            "since the install; about a second)",
            file=sys.stderr,
        )
