"""``pad-design robustness``: a tolerance study of many motors with the gains fixed."""

from __future__ import annotations

import argparse
import math

from pad_design.cli._common import (
    add_output_options,
    add_scale_options,
    announce_compile,
    check_outputs,
    command_line,
    make_dir,
    progress_bar,
    say,
    scheduler_client,
    write_csv,
    write_json,
    write_text,
)
from pad_design.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``robustness`` subcommand."""
    p = sub.add_parser(
        "robustness",
        help="tolerance study: yield, worst motors and sensitivities over many sampled motors",
        description="Sample motors within the parameters' tolerances (Latin hypercube or "
        "Sobol), verify the gains designed on the nominal set on each (PM, GM, Ms, contact "
        "margin over the speed grid) and simulate the paper's lever scenarios for all of "
        "them in one batch; print the yield with its 95 % interval, the worst motors and "
        "the parameters that drive each margin. Exit 1 when the yield is below --min-yield.",
    )
    p.add_argument("--params", metavar="FILE", help="nominal parameters (default: the preset)")
    p.add_argument("--samples", default="1000", help="number of motors (default 1000)")
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="NAME=SPEC",
        help="a field's tolerance: NAME=±15%%, NAME=±2um or NAME=LO..HI (repeat); the others "
        "from the preset value's provenance (paper ±2 %%, calibrated ±10 %%, assumed ±30 %%)",
    )
    p.add_argument("--only", action="store_true", help="vary only the --tolerance fields")
    p.add_argument("--method", choices=("lhs", "sobol"), default="lhs")
    p.add_argument("--seed", default="0", help="sampling seed (default 0)")
    p.add_argument("--bandwidth", default="13Hz", help="speed-loop crossover (default 13Hz)")
    p.add_argument(
        "--scenarios",
        default="lever_100hz,lever_500hz",
        help="nonlinear scenarios to simulate, comma-separated, or 'none' (linear checks only)",
    )
    p.add_argument("--min-yield", help="exit 1 when the yield is below this (e.g. 95%%)")
    p.add_argument(
        "--target-yield",
        help="find the largest --bandwidth (up to it) whose yield on the linear criteria is at "
        "least this (e.g. 99%%), by bisection on the same motors, then run the study there",
    )
    p.add_argument("--worst", default="5", help="how many worst motors to report (default 5)")
    p.add_argument("--worst-dir", metavar="DIR", help="write the worst motors as TOML files")
    p.add_argument("--csv", metavar="FILE", help="every motor's parameters, margins, verdicts")
    add_scale_options(p)
    add_output_options(p, "write margins.png and sensitivities.png into DIR")
    p.set_defaults(run=run)


def _count(text: str, name: str, lo: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{name} {text!r}: a whole number ≥ {lo}") from None
    if value < lo:
        raise InputError(f"{name} {text!r}: a whole number ≥ {lo}")
    return value


def _fraction(text: str | None, name: str) -> float | None:
    if text is None:
        return None
    t = text.strip()
    try:
        value = float(t[:-1]) / 100 if t.endswith("%") else float(t)
    except ValueError:
        raise InputError(f"{name} {text!r}: a fraction or a percentage") from None
    if not 0 <= value <= 1:
        raise InputError(f"{name} {text!r}: between 0 and 100 %")
    return value


def run(args: argparse.Namespace) -> int:
    """Run the study, print its table, write the outputs; 1 when below --min-yield."""
    from pad_design.params import load_params
    from pad_design.robustness import (
        SCENARIOS,
        default_tolerances,
        parse_tolerance,
        robustness_study,
    )
    from pad_design.units import parse_quantity

    samples = _count(args.samples, "--samples", 2)
    seed = _count(args.seed, "--seed", 0)
    worst = _count(args.worst, "--worst", 0)
    scenarios = (
        ()
        if args.scenarios.strip() == "none"
        else tuple(s.strip() for s in args.scenarios.split(",") if s.strip())
    )
    known = [s.name for s in SCENARIOS]
    for s in scenarios:
        if s not in known:
            raise InputError(f"--scenarios {s!r}: allowed {', '.join(known)} or none")
    min_yield = _fraction(args.min_yield, "--min-yield")
    target = _fraction(args.target_yield, "--target-yield")
    if target == 0:
        raise InputError("--target-yield 0: every bandwidth meets it; give a yield > 0")
    check_outputs(
        args,
        ("--csv", args.csv),
        ("--parquet", args.parquet),
        inputs=(("--params", args.params),),
        plot_names=("margins.png", "sensitivities.png"),
    )
    if args.worst_dir is not None and worst == 0:
        raise InputError("--worst-dir with --worst 0 writes nothing; give --worst N ≥ 1")
    params = load_params(args.params)
    bandwidth = parse_quantity(args.bandwidth, "frequency", name="--bandwidth", allow_zero=False)
    given = [parse_tolerance(t, params) for t in args.tolerance]
    names = [t.name for t in given]
    if len(set(names)) != len(names):
        raise InputError("--tolerance: a field is given twice")
    if args.only:
        if not given:
            raise InputError("--only needs at least one --tolerance")
        tolerances = given
    else:
        tolerances = [t for t in default_tolerances(params) if t.name not in names] + given
    if target is not None:
        from pad_design.robustness import tune_for_yield

        found = tune_for_yield(
            params,
            target,
            samples=samples,
            tolerances=tolerances,
            high_hz=bandwidth,
            method=args.method,
            seed=seed,
            progress=progress_bar(args, "bandwidth search"),
        )
        for bw, y in sorted(found.tried):
            say(args, f"  bandwidth {bw:8.3f} Hz: yield {y:6.1%} on the linear criteria")
        if math.isnan(found.bandwidth_hz):
            say(args, f"FAIL: no bandwidth down to 2 Hz reaches the target yield {target:.1%}")
            return 1
        bandwidth = found.bandwidth_hz
        say(args, f"largest bandwidth with a yield ≥ {target:.1%}: {bandwidth:.3g} Hz")
    bar = progress_bar(args, "robustness")
    client = scheduler_client(args)  # connected before any work
    if scenarios and client is None:
        announce_compile(args)
    try:
        result = robustness_study(
            params,
            samples=samples,
            tolerances=tolerances,
            bandwidth_hz=bandwidth,
            method=args.method,
            seed=seed,
            scenarios=scenarios,
            progress=bar,
            scheduler=client,
        )
    finally:
        if client is not None:
            client.close()
    say(args, result.table())
    try:
        sens = result.sensitivities()
    except ImportError:
        sens = None
        say(args, "sensitivities: install SALib (pip install 'pad-design[robustness]')")
    if sens:
        say(args, "largest sensitivity (RBD-FAST S1) of each margin:")
        for key, s in sens.items():
            top = sorted(s.items(), key=lambda kv: -kv[1])[:3]
            say(args, f"  {key:24s} " + ", ".join(f"{n} {v:.2f}" for n, v in top))
    if args.worst_dir is not None:
        directory = make_dir(args.worst_dir)
        for i in result.worst(worst):
            write_text(str(directory / f"motor_{i}.toml"), result.motor_toml(i))
        say(args, f"wrote the {worst} worst motors into {directory}")
    if args.csv:
        header, rows = result.rows()
        write_csv(args.csv, header, rows)
        say(args, f"wrote {args.csv}")
    if args.parquet:
        from pad_design.simulation.columnar import ParquetSink

        header, rows = result.rows()
        with ParquetSink(args.parquet) as sink:
            sink.write([dict(zip(header, row, strict=True)) for row in rows])
        say(args, f"wrote {args.parquet}")
    if args.json:
        write_json(
            args,
            {"command_line": command_line(args), **result.to_dict(), "sensitivities": sens},
        )
    if args.plot:
        directory = make_dir(args.plot)
        result.plot(directory)
        say(args, f"wrote the figures into {directory}")
    if min_yield is not None and result.yield_fraction < min_yield:
        say(args, f"FAIL: yield {result.yield_fraction:.1%} below --min-yield {min_yield:.1%}")
        return 1
    return 0
