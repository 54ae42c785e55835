"""``pad-design simulate``: one nonlinear run of the sampled drive, with its pull-out report."""

from __future__ import annotations

import argparse
import math

import numpy as np

from pad_design.cli._common import (
    LOAD_HELP,
    add_common,
    controller_for,
    default_duration_s,
    electric_hz,
    parse_load,
    write_text,
)
from pad_design.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser(
        "simulate",
        help="simulate the nonlinear PAD with the sampled drive and report the pull-out margins",
        description="Simulate the ring, contact, mesh and shaft with the sampled "
        "vector control or the open-loop generator; print the PulloutReport. "
        "Pull-out (teeth slipped) and tracking (final speed against the target) are "
        "separate verdicts. Exit 1 when the run pulls out or does not track.",
    )
    p.add_argument("--mode", choices=("vector", "open"), default="vector")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--speed", help="shaft speed (rpm, rad/s, rev/s); default 0.56rev/s")
    g.add_argument("--frequency", help="electric frequency (Hz)")
    p.add_argument("--voltage", default="100Vpp", help="open-loop amplitude (default 100Vpp)")
    p.add_argument("--vd", help="vector-mode V_d (default: the parameter set's)")
    p.add_argument("--load", default="none", help=LOAD_HELP)
    p.add_argument("--ramp", default="0.1s", help="ramp time of the frequency/speed (0: step)")
    p.add_argument(
        "--load-ramp",
        default="0s",
        help="ramp time of a constant load torque from 0 (default 0s: applied at once), so a "
        "brake does not hit a shaft that is still at V_q = 0",
    )
    add_common(p)
    p.add_argument("--csv", metavar="FILE", help="write the recorded channels as CSV")
    p.add_argument("--plot", metavar="FILE", help="plot speed and Δα (PNG/PDF/SVG)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Simulate, print the report, write CSV/plot; 1 when it pulls out."""
    from pad_design.io import check_writable
    from pad_design.params import load_params
    from pad_design.simulation.drive import OpenLoopDrive, VectorDrive, frequency_ramp
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.simulation.report import pullout_report
    from pad_design.units import parse_quantity

    if args.plot and not str(args.plot).lower().endswith((".png", ".pdf", ".svg")):
        raise InputError(f"--plot {args.plot!r}: the file name must end in .png, .pdf or .svg")
    for option, path in (("--csv", args.csv), ("--plot", args.plot)):
        if path:
            check_writable(path, option)  # before the run, not after it
    params = load_params(args.params)
    k = params.motor.gear_ratio
    label, load = parse_load(args.load, params.load)
    params = params.replace(load=load)
    ramp = parse_quantity(args.ramp, "time", name="--ramp")
    load_ramp = parse_quantity(args.load_ramp, "time", name="--load-ramp")
    f_e = electric_hz(args, k)
    ref = 2 * math.pi * f_e / k
    duration = (
        parse_quantity(args.duration, "time", name="--duration", allow_zero=False)
        if args.duration is not None
        else default_duration_s(load, ref, ramp)
    )
    if args.mode == "vector":
        vd = (
            parse_quantity(args.vd, "voltage", name="--vd")
            if args.vd is not None
            else params.drive.vd_setpoint_v
        )
        if vd > params.drive.voltage_limit_v:
            raise InputError(
                f"--vd {args.vd}: exceeds the {params.drive.voltage_limit_v:g} V amplifier limit"
            )
        bw = parse_quantity(args.bandwidth, "frequency", name="--bandwidth", allow_zero=False)
        ctrl = controller_for(params, bw, vd)
        drive = VectorDrive(ctrl, (lambda t: ref * min(t / ramp, 1.0)) if ramp > 0 else ref)
    else:
        amp = parse_quantity(args.voltage, "voltage", name="--voltage", allow_zero=False)
        lim = params.drive.voltage_limit_v
        if amp > lim:
            raise InputError(
                f"--voltage {args.voltage}: {amp:g} V peak exceeds the amplifier limit "
                f"{lim:g} V peak ({2 * lim:g} Vpp)"
            )
        drive = OpenLoopDrive(
            amp,
            frequency_ramp(f_e, 0.0, ramp) if ramp > 0 else f_e,
            params.drive.sample_time_s,
            k,
            params.drive.voltage_limit_v,
        )
    torque_fn = None
    if load_ramp > 0 and load.torque_nm != 0:  # the constant part ramped in, the lever as is
        torque_nm = load.torque_nm
        params = params.replace(load={"torque_nm": 0.0})

        def torque_fn(t_s, theta, omega):
            return np.full(theta.shape, torque_nm * min(t_s / load_ramp, 1.0))

    res = simulate(PadModel(params, torque_fn=torque_fn), drive, duration)
    rep = pullout_report(res, 0, target_speed_rad_s=ref, load=load)
    print(
        f"{args.mode} drive, {f_e:g} Hz electric ({ref:.4g} rad/s), load {label}, "
        f"{res.duration_s:g} s"
    )
    print(rep.format())
    if args.csv:
        names = list(res.channels)
        lines = ["t_s," + ",".join(names)]
        for i, t in enumerate(res.t_s):
            lines.append(f"{t:.6g}," + ",".join(f"{res[n][i, 0]:.9g}" for n in names))
        write_text(args.csv, "\n".join(lines) + "\n")
        print(f"wrote {args.csv}")
    if args.plot:
        from pad_design.plotting.pullout import plot_run

        plot_run(res, args.plot, title=f"{args.mode}, {f_e:g} Hz, load {label}")
        print(f"wrote {args.plot}")
    return 0 if rep.passed else 1
