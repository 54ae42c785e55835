"""``pad-design tune``: tune the speed controller for a crossover and verify it.

``run`` is structured as parse → tune/verify (API) → print → write outputs, so
further outputs (e.g. a firmware header) are one more step at the end.
"""

from __future__ import annotations

import argparse

from pad_design.cli._common import (
    add_output_options,
    check_outputs,
    make_dir,
    parse_band,
    say,
    write_json,
)
from pad_design.cli._common import command_line as cli_command_line
from pad_design.cli.firmware_options import (
    add_header_options,
    check_header_options,
    check_reference_output,
    counter_settings,
    prepare_header_outputs,
    reference_file_names,
    write_header_outputs,
)

DEFAULT_SPEEDS = "0,100,200,300,400,500Hz"


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` subcommand."""
    p = sub.add_parser(
        "tune",
        help="tune the speed controller for a crossover and verify it over a speed grid",
        description="Solve the speed-controller gain for a gain crossover of the sampled open "
        "loop (ZOH + computation delay) and verify it at every speed of a grid: every crossing, "
        "PM, GM, delay margin, Ms, closed-loop bandwidth and stability, then speed and "
        "load steps, and the contact margin over each sample hold with the smallest V_d. "
        "Exit 0 verified, 1 criteria not met, 2 bad input.",
    )
    p.add_argument(
        "--bandwidth",
        required=True,
        metavar="F",
        help="gain-crossover frequency of the discrete loop, e.g. 13Hz (0 < F ≤ fs/10)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="parameter file (TOML); default: the embedded pad7344 preset",
    )
    p.add_argument(
        "--fs", metavar="F", help="sample rate, e.g. 4kHz (default: from the parameters)"
    )
    p.add_argument(
        "--controller",
        choices=("i", "pi"),
        default="i",
        help="i: the paper's integral controller (default); pi: Kp/Ki = J/B",
    )
    p.add_argument(
        "--speeds",
        metavar="LIST",
        default=DEFAULT_SPEEDS,
        help=f"electric speeds of the verification grid (default {DEFAULT_SPEEDS}); "
        "the unit after the last value applies to all",
    )
    p.add_argument(
        "--phase-margin",
        metavar="DEG",
        default="45deg",
        help="minimum phase margin (default 45deg)",
    )
    p.add_argument(
        "--gain-margin", metavar="DB", default="6dB", help="minimum gain margin in dB (default 6)"
    )
    p.add_argument(
        "--max-sensitivity",
        metavar="MS",
        default="2",
        help="maximum sensitivity peak Ms (default 2)",
    )
    p.add_argument(
        "--contact-margin",
        metavar="F",
        default="20mN",
        help="contact margin F_N,min the set V_d must keep over every sample "
        "hold at every grid speed under the parameters' load (default 20mN)",
    )
    p.add_argument(
        "--vd-schedule",
        action="store_true",
        help="design a V_d schedule (the smallest V_d that keeps the contact margin at "
        "each speed and |V_q|, at most the set-point), verify the loop and the contact "
        "with it, and put its table in the header",
    )
    p.add_argument(
        "--speed-band",
        default=None,
        metavar="BAND",
        help="with a lever in the parameters: the speed band (e.g. 10%%) the loop keeps "
        "through the lever's torque profile; a PI gets the integral gain it needs (Kp "
        "solved again for the bandwidth), and either controller is verified over the "
        "lever's stiffness range. Larger gains step V_q harder on each encoder count",
    )
    add_output_options(p, "write bode.png, nyquist.png and steps.png into DIR")
    add_header_options(p)  # --header, --format, --header-json, --reference-c
    p.set_defaults(run=run)


def _parse_speeds(text: str) -> list[float]:
    from pad_design.errors import InputError
    from pad_design.units import parse_quantity

    parts = [s.strip() for s in text.split(",")]
    if not parts or any(not s for s in parts):
        raise InputError(f"--speeds: cannot read {text!r}; give e.g. {DEFAULT_SPEEDS}")
    last = parts[-1]
    unit = last.lstrip("0123456789.+-eE ")
    values = []
    for s in parts:
        has_unit = s.lstrip("0123456789.+-eE ") != ""
        values.append(
            parse_quantity(s if has_unit else f"{s} {unit}", "frequency", name="--speeds")
        )
    return values


def run(args: argparse.Namespace) -> int:
    """Parse, tune and verify, print the table, write the outputs; return the exit code."""
    import math

    from pad_design.params import load_params
    from pad_design.tuning import tune
    from pad_design.units import parse_quantity
    from pad_design.verification import Criteria

    # ---- parse
    params = load_params(args.params)
    if args.fs is not None:
        fs_hz = parse_quantity(args.fs, "frequency", name="--fs", allow_zero=False)
        params = params.replace(drive={"sample_rate_hz": fs_hz})
    if counter := counter_settings(args):
        params = params.replace(drive=counter)
    bandwidth_hz = parse_quantity(
        args.bandwidth, "frequency", name="--bandwidth", allow_negative=True
    )
    speeds_hz = _parse_speeds(args.speeds)
    pm_deg = math.degrees(
        parse_quantity(args.phase_margin, "angle", name="--phase-margin", allow_zero=False)
    )
    criteria = Criteria(
        pm_min_deg=pm_deg,
        gm_min_db=parse_quantity(args.gain_margin, "gain_db", name="--gain-margin"),
        ms_max=parse_quantity(
            args.max_sensitivity, "dimensionless", name="--max-sensitivity", allow_zero=False
        ),
    )
    contact_margin_n = parse_quantity(args.contact_margin, "force", name="--contact-margin")
    speed_band = None if args.speed_band is None else parse_band(args.speed_band)
    command_line = cli_command_line(args)
    check_header_options(args)
    check_reference_output(args, params.drive.output_updates)
    check_outputs(  # before the work, so no output is left half done
        args,
        ("--header", args.header),
        ("--header-json", args.header_json),
        *(("--reference-c", p) for p in reference_file_names(args)),
        inputs=(("--params", args.params),),
        plot_names=("bode.png", "nyquist.png", "steps.png"),
    )

    # ---- tune and verify
    result = tune(
        params,
        bandwidth_hz,
        args.controller,
        speeds_hz,
        criteria,
        command_line=command_line,
        contact_margin_n=contact_margin_n,
        vd_schedule=args.vd_schedule,
        speed_band=speed_band,
    )

    # ---- print
    say(args, result.table().rstrip("\n"))

    # ---- render every output, then write: a refused header leaves nothing written
    if args.header is not None and not result.passed and not args.allow_unverified:
        import sys

        print(
            "pad-design tune: no output written: the design fails verification (the table "
            "says where); --allow-unverified writes a header that refuses to build unless "
            "the firmware defines PAD_ALLOW_UNVERIFIED_GAINS",
            file=sys.stderr,
        )
        return 1
    header_files = prepare_header_outputs(args, result, command_line)
    if args.json:
        write_json(args, result.to_json())
    if args.plot:
        from pad_design.plotting.loop import write_plots

        for path in write_plots(result, make_dir(args.plot)):
            say(args, f"wrote {path}")
    if header_files:
        for path in write_header_outputs(args, result, command_line):
            say(args, f"wrote {path}")
    return 0 if result.passed else 1
