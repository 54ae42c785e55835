"""``pad-design pullout-map``: pull-out over voltage × frequency × load (× mode)."""

from __future__ import annotations

import argparse
import math
import sys

from pad_design.cli._common import LOAD_HELP, add_common


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``pullout-map`` subcommand."""
    p = sub.add_parser(
        "pullout-map",
        help="sweep voltage × frequency × load (× mode) for pull-out",
        description="Simulate a grid of operating points in batches "
        "and report which pull out (teeth slip or stall).",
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
    p.add_argument("--json", metavar="FILE", help="write the reports as JSON")
    p.add_argument(
        "--plot", metavar="PREFIX", help="write PREFIX_delta_alpha.png and PREFIX_stall_map.png"
    )
    p.set_defaults(run=run)


def _list(text: str, dimension: str, name: str) -> list[float]:
    from pad_design.errors import InputError
    from pad_design.units import parse_quantity

    items = [s for s in text.split(",") if s.strip()]
    if not items:
        raise InputError(f"{name}: empty list")
    return [parse_quantity(s, dimension, name=name, allow_zero=False) for s in items]


def run(args: argparse.Namespace) -> int:
    """Run the map, print a table, write CSV/JSON/plots."""
    import json

    import numpy as np

    from pad_design.cli._common import (
        controller_for,
        default_duration_s,
        parse_load,
        write_text,
    )
    from pad_design.errors import InputError
    from pad_design.io import check_writable
    from pad_design.params import load_params
    from pad_design.simulation.sweep import pullout_map
    from pad_design.units import parse_quantity

    outputs = [("--csv", args.csv), ("--json", args.json)]
    if args.plot:
        outputs += [
            ("--plot", f"{args.plot}_delta_alpha.png"),
            ("--plot", f"{args.plot}_stall_map.png"),
        ]
    for option, path in outputs:
        if path:
            check_writable(path, option)  # before the sweep, not after it
    params = load_params(args.params)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in ("open", "vector")]
    if bad or not modes:
        raise InputError(f"--modes {args.modes!r}: allowed open, vector")
    volts = _list(args.voltages, "voltage", "--voltages")
    freqs = _list(args.frequencies, "frequency", "--frequencies")
    loads = [parse_load(s, params.load) for s in args.loads.split(";") if s.strip()]
    if args.duration is not None:
        duration = parse_quantity(args.duration, "time", name="--duration", allow_zero=False)
    else:  # long enough for the slowest point to pass each lever's worst angle
        slowest = 2 * math.pi * min(freqs) / params.motor.gear_ratio
        duration = max(default_duration_s(ld, slowest, 0.1) for _, ld in loads)
    bw = parse_quantity(args.bandwidth, "frequency", name="--bandwidth", allow_zero=False)
    if max(volts) > params.drive.voltage_limit_v and "vector" in modes:
        raise InputError(f"--voltages: V_d above the {params.drive.voltage_limit_v:g} V limit")
    ctrl_by_load = {}

    def controller(vd):
        # one controller per V_d; PI if any load adds inertia (tuned for the heaviest)
        heavy = max((ld for _, ld in loads), key=lambda ld: ld.total_inertia_kgm2)
        if vd not in ctrl_by_load:
            ctrl_by_load[vd] = controller_for(params.replace(load=heavy), bw, vd)
        return ctrl_by_load[vd]

    rows = pullout_map(
        params,
        volts,
        freqs,
        loads,
        modes,
        duration_s=duration,
        controller=controller,
        progress=True,
    )
    k = params.motor.gear_ratio
    print(
        f"{'mode':6} {'V (pk)':>7} {'f_e Hz':>7} {'load':28} {'min F_N mN':>10} "
        f"{'slips':>5} {'stall θ rad':>11} {'pull-out':>8} {'tracks':>6} {'peak':>4}  verdict"
    )
    records = []
    short = 0
    for pt, rep, _theta, _da in rows:
        peak = {None: "—", True: "yes", False: "NO"}[rep.lever_peak_reached]
        short += rep.lever_peak_reached is False and not rep.pulled_out
        print(
            f"{pt.mode:6} {pt.voltage_v:7.1f} {pt.frequency_hz:7.1f} {pt.load_label[:28]:28} "
            f"{rep.min_normal_force_n * 1e3:10.2f} {rep.teeth_slipped:5d} "
            f"{rep.first_slip_angle_rad:11.3f} {'yes' if rep.pulled_out else 'no':>8} "
            f"{'yes' if rep.tracking else 'no':>6} {peak:>4}  "
            f"{'PASS' if rep.passed else 'FAIL'}"
        )
        records.append(
            {
                "mode": pt.mode,
                "voltage_v": pt.voltage_v,
                "frequency_hz": pt.frequency_hz,
                "load": pt.load_label,
                **rep.to_dict(),
            }
        )
    if short:
        print(
            f"warning: {short} point(s) never brought the lever to its worst angle: "
            "the run is too short to show a pull-out under the peak torque; run longer",
            file=sys.stderr,
        )
    if args.csv:
        keys = list(records[0])
        lines = [",".join(keys)] + [
            ",".join(json.dumps(r[c]) if isinstance(r[c], str) else repr(r[c]) for c in keys)
            for r in records
        ]
        write_text(args.csv, "\n".join(lines) + "\n")
        print(f"wrote {args.csv}")
    if args.json:
        safe = [
            {
                key: (None if isinstance(v, float) and not np.isfinite(v) else v)
                for key, v in r.items()
            }
            for r in records
        ]  # NaN (no slip) and inf are not JSON: null
        write_text(args.json, json.dumps(safe, indent=1, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    if args.plot:
        from pad_design.plotting.pullout import plot_delta_alpha_vs_angle, plot_stall_map

        curves = [
            (
                f"{pt.mode} {2 * pt.voltage_v:g}Vpp {pt.frequency_hz:g}Hz",
                th,
                da - da[0] if pt.mode == "open" else da,
            )
            for pt, _, th, da in rows
        ]
        plot_delta_alpha_vs_angle(curves, f"{args.plot}_delta_alpha.png", k)
        plot_stall_map(
            np.array([p.voltage_v for p, *_ in rows]),
            np.array([p.frequency_hz for p, *_ in rows]),
            np.array([r.passed for _, r, *_ in rows]),
            f"{args.plot}_stall_map.png",
        )
        print(f"wrote {args.plot}_delta_alpha.png, {args.plot}_stall_map.png")
    return 0
