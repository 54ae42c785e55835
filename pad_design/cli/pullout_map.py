"""``pad-design pullout-map``: pull-out over voltage × frequency × load (× mode)."""

from __future__ import annotations

import argparse
import math
import sys

from pad_design.cli._common import LOAD_HELP, add_common, add_output_options, add_scale_options


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``pullout-map`` subcommand."""
    p = sub.add_parser(
        "pullout-map",
        help="sweep voltage × frequency × load (× mode) for pull-out",
        description="Simulate a grid of operating points in batches "
        "and report which pull out (teeth slip) or do not track. Exit 1 when any does.",
    )
    p.add_argument("--modes", default="open", help="comma list of open, vector (default open)")
    p.add_argument(
        "--voltages",
        default="60Vpp,70Vpp,80Vpp,90Vpp,100Vpp",
        help="comma list: open-loop amplitudes; V_d values in vector mode",
    )
    p.add_argument("--frequencies", default="20Hz,100Hz", help="electric frequencies")
    p.add_argument(
        "--loads", default="lever:mass=30g,length=5cm", help="semicolon list; each " + LOAD_HELP
    )
    add_common(p)
    p.add_argument("--csv", metavar="FILE", help="write one row per point")
    p.add_argument(
        "--cost",
        action="store_true",
        help="also report each point's voltage cost (RMS V and I, reactive power) in the "
        "CSV/JSON (records every sample: more memory)",
    )
    add_scale_options(p)
    add_output_options(p, "write delta_alpha.png and stall_map.png into DIR")
    p.set_defaults(run=run)


def _list(text: str, dimension: str, name: str) -> list[float]:
    from pad_design.errors import InputError
    from pad_design.units import parse_quantity

    items = [s for s in text.split(",") if s.strip()]
    if not items:
        raise InputError(f"{name}: empty list")
    return [parse_quantity(s, dimension, name=name, allow_zero=False) for s in items]


def run(args: argparse.Namespace) -> int:
    """Run the map, print a table, write CSV/JSON/plots; 1 when any point fails."""
    from pad_design.cli._common import (
        announce_compile,
        check_outputs,
        command_line,
        controller_for,
        default_duration_s,
        make_dir,
        parse_load,
        progress_bar,
        say,
        scheduler_client,
        write_csv,
        write_json,
    )
    from pad_design.errors import InputError
    from pad_design.params import load_params
    from pad_design.simulation.sweep import pullout_map
    from pad_design.units import parse_quantity

    check_outputs(
        args,
        ("--csv", args.csv),
        ("--parquet", args.parquet),
        inputs=(("--params", args.params),),
        plot_names=("delta_alpha.png", "stall_map.png"),
    )
    params = load_params(args.params)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in ("open", "vector")]
    if bad or not modes:
        raise InputError(f"--modes {args.modes!r}: allowed open, vector")
    volts = _list(args.voltages, "voltage", "--voltages")
    freqs = _list(args.frequencies, "frequency", "--frequencies")
    loads = [parse_load(s, params.load) for s in args.loads.split(";") if s.strip()]
    if not loads:
        raise InputError(f"--loads {args.loads!r}: no load given; e.g. 15mNm;lever:mass=30g")
    if args.duration is not None:
        duration = parse_quantity(args.duration, "time", name="--duration", allow_zero=False)
    else:  # long enough for the slowest point to pass each lever's worst angle
        slowest = 2 * math.pi * min(freqs) / params.motor.gear_ratio
        duration = max(default_duration_s(ld, slowest, 0.1) for _, ld in loads)
    bw = parse_quantity(args.bandwidth, "frequency", name="--bandwidth", allow_zero=False)
    lim = params.drive.voltage_limit_v
    if max(volts) > lim:
        raise InputError(
            f"--voltages: {max(volts):.6g} V peak exceeds the amplifier limit {lim:g} V peak "
            f"({2 * lim:g} Vpp; open-loop amplitudes and V_d alike)"
        )
    ctrl_by_load = {}

    def controller(vd):
        # one controller per V_d; PI if any load adds inertia (tuned for the heaviest)
        heavy = max((ld for _, ld in loads), key=lambda ld: ld.total_inertia_kgm2)
        if vd not in ctrl_by_load:
            ctrl_by_load[vd] = controller_for(params.replace(load=heavy), bw, vd)
        return ctrl_by_load[vd]

    client = scheduler_client(args)  # connected before any work
    try:
        rows = pullout_map(
            params,
            volts,
            freqs,
            loads,
            modes,
            duration_s=duration,
            controller=controller,
            progress=progress_bar(args, "pullout-map"),
            cost=args.cost,
            on_start=lambda: announce_compile(args),
            keep_traces=args.plot is not None,
            parquet=args.parquet,
            scheduler=client,
        )
    finally:
        if client is not None:
            client.close()
    if args.parquet:
        say(args, f"wrote {args.parquet}")
    say(
        args,
        f"{'mode':6} {'V (pk)':>7} {'f_e Hz':>7} {'load':28} {'min F_N mN':>10} "
        f"{'slips':>5} {'stall θ rad':>11} {'pull-out':>8} {'tracks':>6} {'peak':>4}  verdict",
    )
    short = 0
    for pt, rep, _theta, _da in rows:
        peak = {None: "—", True: "yes", False: "NO"}[rep.lever_peak_reached]
        short += rep.lever_peak_reached is False and not rep.pulled_out
        say(
            args,
            f"{pt.mode:6} {pt.voltage_v:7.1f} {pt.frequency_hz:7.1f} {pt.load_label[:28]:28} "
            f"{rep.min_normal_force_n * 1e3:10.2f} {rep.teeth_slipped:5d} "
            f"{rep.first_slip_angle_rad:11.3f} {'yes' if rep.pulled_out else 'no':>8} "
            f"{'yes' if rep.tracking else 'no':>6} {peak:>4}  "
            f"{'PASS' if rep.passed else 'FAIL'}",
        )
    if short:
        print(
            f"warning: {short} point(s) never brought the lever to its worst angle: "
            "the run is too short to show a pull-out under the peak torque; run longer",
            file=sys.stderr,
        )
    records = rows.records()
    if args.csv:
        write_csv(args.csv, list(records[0]), [list(r.values()) for r in records])
        say(args, f"wrote {args.csv}")
    if args.json:
        write_json(args, {"command_line": command_line(args), "points": records})
    if args.plot:
        from pad_design.io import save_figure

        directory = make_dir(args.plot)
        for name, ax in (
            ("delta_alpha.png", rows.plot_delta_alpha()),
            ("stall_map.png", rows.plot_stall_map()),
        ):
            say(args, f"wrote {save_figure(ax.figure, directory / name)}")
    return 0 if rows.passed else 1
