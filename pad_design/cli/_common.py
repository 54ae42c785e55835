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


def controller_for(params, bandwidth_hz: float, vd_v: float):
    """The tuned controller (PI when the load adds inertia) at ``vd_v``."""
    from pad_design.simulation.drive import tuned_controller

    kind = "pi" if params.load.total_inertia_kgm2 > 0 else "i"
    return tuned_controller(params, bandwidth_hz, vd_v=vd_v, controller=kind)[0]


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
