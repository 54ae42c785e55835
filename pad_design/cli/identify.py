"""``pad-design identify``: fit the model to bench data and write a parameter file."""

from __future__ import annotations

import argparse

from pad_design.cli._common import (
    add_output_options,
    check_outputs,
    command_line,
    make_dir,
    parse_load,
    say,
    write_json,
    write_text,
)
from pad_design.errors import InputError

PLOTS = ("frf_x.png", "frf_y.png", "logs.png", "stall.png")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``identify`` subcommand."""
    p = sub.add_parser(
        "identify",
        help="fit the model to bench data (FRFs, drive logs, stall tests) and write a "
        "parameter file",
        description="Fit f, ζ and N/K per axis to the rotor-removed responses, J_eq, B, "
        "k N ρ, the Coulomb friction and the encoder to the drive logs (output error "
        "through the simulator), and the orbit radius to the stall tests; print every "
        "value with its 95 % interval. Exit 1 when a fit is poor (the message says which "
        "and the threshold), 2 for a bad file (file, row and column named). The file "
        "formats are in docs/identification.md.",
    )
    p.add_argument("--frf-x", metavar="FILE", help="rotor-removed test of the x axis (CSV)")
    p.add_argument("--frf-y", metavar="FILE", help="rotor-removed test of the y axis (CSV)")
    p.add_argument(
        "--response",
        choices=("displacement", "velocity", "charge"),
        default="displacement",
        help="what the FRF's response is (default displacement, m)",
    )
    p.add_argument(
        "--log",
        action="append",
        default=[],
        metavar="FILE[@LOAD]",
        help="a drive log (CSV; repeat); '@LOAD' gives the run's known load, a torque "
        "('@4mNm', braking) or a lever ('@lever:mass=30g,length=5cm,zero=90deg')",
    )
    p.add_argument("--stall", metavar="FILE", help="stall tests (CSV)")
    p.add_argument(
        "--stall-bandwidth",
        default="13Hz",
        help="the speed-loop bandwidth the vector-control stall tests ran with (default 13Hz)",
    )
    p.add_argument("--params", metavar="FILE", help="base parameters (default: the preset)")
    p.add_argument("--sample-rate", help="the logs' sample rate when they have no t_s column")
    p.add_argument("--cpr", help="encoder counts per revolution (default: the parameters')")
    p.add_argument("--name", default="identified", help="name of the parameter set")
    p.add_argument("-o", "--output", metavar="FILE", help="write the parameter TOML")
    add_output_options(p, "write frf_x.png, frf_y.png, logs.png, stall.png into DIR")
    p.set_defaults(run=run)


def _split_log(text: str) -> tuple[str, str | None]:
    path, sep, load = text.partition("@")
    if not path:
        raise InputError(f"--log {text!r}: expected FILE or FILE@LOAD")
    return path, (load if sep else None)


def run(args: argparse.Namespace) -> int:
    """Identify, print the table, write the TOML/JSON/plots; 1 when a fit is poor."""
    from pad_design.identification.bench_data import NO_LOAD
    from pad_design.identification.result import identify
    from pad_design.params import load_params
    from pad_design.units import parse_quantity

    if not (args.frf_x or args.frf_y or args.log or args.stall):
        raise InputError(
            "nothing to identify: give --frf-x/--frf-y, --log or --stall (see "
            "docs/identification.md)"
        )
    logs = [_split_log(text) for text in args.log]
    inputs = [("--frf-x", args.frf_x), ("--frf-y", args.frf_y), ("--stall", args.stall)]
    inputs += [("--log", path) for path, _ in logs]
    inputs.append(("--params", args.params))
    check_outputs(args, ("--output", args.output), inputs=tuple(inputs), plot_names=PLOTS)
    base = load_params(args.params)
    if args.cpr is not None:
        cpr = parse_quantity(args.cpr, "counts", name="--cpr", allow_zero=False)
        if cpr != int(cpr) or cpr % 4:
            raise InputError(f"--cpr {args.cpr}: a whole number of counts, a multiple of 4")
        base = base.replace(drive={"encoder_ppr": int(cpr) // 4, "encoder_decoding": 4})
    rate = (
        parse_quantity(args.sample_rate, "frequency", name="--sample-rate", allow_zero=False)
        if args.sample_rate is not None
        else None
    )
    bandwidth = parse_quantity(
        args.stall_bandwidth, "frequency", name="--stall-bandwidth", allow_zero=False
    )
    runs = []
    for path, spec in logs:
        if spec is None:
            runs.append(path)
        else:
            _, load = parse_load(spec, NO_LOAD)
            runs.append((path, load))
    result = identify(
        frf_x=args.frf_x,
        frf_y=args.frf_y,
        logs=runs,
        stall=args.stall,
        base=base,
        response=args.response,
        sample_rate_hz=rate,
        name=args.name,
        stall_bandwidth_hz=bandwidth,
    )
    say(args, result.table())
    if args.output:
        write_text(args.output, result.to_toml())
        say(args, f"wrote {args.output}")
    if args.json:
        write_json(args, {"command_line": command_line(args), **result.to_dict()})
    if args.plot:
        directory = make_dir(args.plot)
        result.plot(directory)
        say(args, f"wrote the figures into {directory}")
    return 0 if result.passed else 1
