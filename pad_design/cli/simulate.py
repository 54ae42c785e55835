"""``pad-design simulate``: one nonlinear run of the sampled drive, with its pull-out report."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from pad_design.cli._common import (
    LOAD_HELP,
    add_common,
    add_output_options,
    announce_compile,
    check_outputs,
    command_line,
    controller_for,
    default_duration_s,
    electric_hz,
    make_dir,
    parse_band,
    parse_load,
    progress_bar,
    say,
    write_csv,
    write_json,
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
    p.add_argument("--voltage", help="open-loop amplitude (--mode open; default 100Vpp)")
    p.add_argument("--vd", help="V_d of vector control (--mode vector; default the parameters')")
    p.add_argument(
        "--speed-band",
        default=None,
        metavar="BAND",
        help="with a lever (--mode vector): design the PI for this speed band through the "
        "lever's torque profile (e.g. 10%%), as tune --speed-band does",
    )
    p.add_argument(
        "--vd-schedule",
        action="store_true",
        help="vector control with a V_d schedule (the smallest V_d that keeps the contact "
        "margin at each speed and |V_q|, at most --vd), as tune --vd-schedule designs it",
    )
    p.add_argument(
        "--firmware",
        metavar="DIR",
        help="run the step of the firmware in DIR (pad_controller.c/.h and pad_gains.h, as "
        "tune --header DIR/pad_gains.h --reference-c DIR writes them, or your edit) in the "
        "loop instead of the built-in one (--mode vector); it is compiled with the system C "
        "compiler, a compile error exits 2",
    )
    p.add_argument(
        "--format",
        default="float",
        help="the controller step that runs (--mode vector): float (default, the float32 "
        "step) or qN, its fixed-point twin (pad_controller_q.c; with --firmware, a "
        "--format qN directory)",
    )
    p.add_argument("--load", default="none", help=LOAD_HELP)
    p.add_argument("--ramp", default="0.1s", help="ramp time of the frequency/speed (0: step)")
    p.add_argument(
        "--load-ramp",
        default="0s",
        help="ramp time of a constant load torque from 0 (default 0s: applied at once), so a "
        "brake does not hit a shaft that is still at V_q = 0",
    )
    add_common(p)
    p.add_argument(
        "--csv",
        metavar="FILE",
        help="write the recorded channels as CSV, with the encoder counts and V_d (the drive "
        "log format identify reads)",
    )
    add_output_options(p, "write run.png (speed, Δα in electric rad, F_N) into DIR")
    p.set_defaults(run=run)


def _check_vq_room(params, ctrl, vd_v: float, vd_text: str | None, f_e_hz: float) -> None:
    """Refuse a V_d that leaves V_q no room (circle limiting at the amplifier limit); say
    when V_q's limit is below what the load's largest braking torque needs at the run's
    speed (the sampled plant's operating point, as tune's verification finds it)."""
    from pad_design.contact import design_load_torque_nm
    from pad_design.errors import InfeasibleError
    from pad_design.sampled_plant import operating_point

    d = params.drive
    if ctrl.vq_limit_v <= 0:
        raise InputError(
            f"--vd {vd_text or vd_v}: with circle limiting V_d {vd_v:g} V leaves V_q a limit of "
            f"{ctrl.vq_limit_v:g} V (|V| ≤ {d.voltage_limit_v:g} V): the motor cannot turn; "
            f'lower V_d or set drive.limit_strategy = "channel" (Fig. 7 ran at 50 V)'
        )
    need_nm = design_load_torque_nm(params)
    try:
        need_v = abs(operating_point(params, 2 * math.pi * f_e_hz, vd_v, need_nm).vq_v)
    except InfeasibleError:  # no periodic orbit to be found: the run will show it
        return
    if need_v > ctrl.vq_limit_v:
        print(
            f"note: the load's largest torque {abs(need_nm) * 1e3:.3g} mN·m needs V_q "
            f"{need_v:.3g} V at {f_e_hz:g} Hz electric, above the V_q limit "
            f"{ctrl.vq_limit_v:.3g} V at V_d {vd_v:g} V "
            f"({d.limit_strategy} limiting): the drive cannot carry it there",
            file=sys.stderr,
        )


def run(args: argparse.Namespace) -> int:
    """Simulate, print the report, write CSV/plot; 1 when it pulls out."""
    from pad_design.params import load_params
    from pad_design.simulation.drive import OpenLoopDrive, VectorDrive, frequency_ramp
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.simulation.report import pullout_report
    from pad_design.units import parse_quantity

    if args.mode == "vector" and args.voltage is not None:
        raise InputError("--voltage is the open-loop amplitude; with --mode vector give --vd")
    if args.mode == "open" and args.vd is not None:
        raise InputError("--vd is vector control's V_d; with --mode open give --voltage")
    if args.mode == "open" and args.speed_band is not None:
        raise InputError("--speed-band designs vector control's PI; it has no meaning with "
                         "--mode open")  # fmt: skip
    from pad_design.qformat import parse_format

    q_bits = parse_format(args.format)
    if args.mode == "open" and q_bits is not None:
        raise InputError(
            "--format qN is vector control's step; it has no meaning with --mode open"
        )
    if args.mode == "open" and args.firmware is not None:
        raise InputError(
            "--firmware runs a vector-control step; it has no meaning with --mode open"
        )
    if args.firmware is not None and args.vd_schedule:
        raise InputError(
            "--vd-schedule designs the built-in step's schedule; with --firmware the "
            "schedule is the one in DIR/pad_gains.h (tune --vd-schedule --header writes it)"
        )
    if args.mode == "open" and args.vd_schedule:
        raise InputError("--vd-schedule is vector control's; it has no meaning with --mode open")
    check_outputs(
        args,
        ("--csv", args.csv),
        inputs=(("--params", args.params),),
        plot_names=("run.png",),
    )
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
        band = None if args.speed_band is None else parse_band(args.speed_band)
        ctrl = controller_for(params, bw, vd, band)
        _check_vq_room(params, ctrl, vd, args.vd, f_e)
        if args.vd_schedule:  # covering the run's speed with room to spare
            from pad_design.vd_schedule import design_vd_schedule, with_vd_schedule

            top_hz = max(1.25 * abs(f_e), 100.0)
            ctrl = with_vd_schedule(ctrl, design_vd_schedule(params, ctrl, top_hz))
        try:
            drive = VectorDrive(
                ctrl,
                (lambda t: ref * min(t / ramp, 1.0)) if ramp > 0 else ref,
                firmware_dir=args.firmware,
                q_bits=q_bits,
            )
        except InputError as exc:  # the API's name for the option, as the CLI spells it
            raise InputError(str(exc).replace("firmware_dir", "--firmware", 1)) from None
    else:
        voltage = args.voltage or "100Vpp"
        amp = parse_quantity(voltage, "voltage", name="--voltage", allow_zero=False)
        lim = params.drive.voltage_limit_v
        if amp > lim:
            raise InputError(
                f"--voltage {voltage}: {amp:g} V peak exceeds the amplifier limit "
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

    bar = progress_bar(args, "simulate")
    res = simulate(
        PadModel(params, torque_fn=torque_fn),
        drive,
        duration,
        on_sample=None if bar is None else (lambda n, n_total: bar(n / n_total)),
        on_start=lambda: announce_compile(args),
    )
    if bar is not None:
        bar(1.0)
    rep = pullout_report(res, 0, target_speed_rad_s=ref, load=load)
    from pad_design.simulation.cost import voltage_cost

    # the cost after the start-up ramps, while the drive does what it was asked
    cost = voltage_cost(res, params, 0, start_s=min(max(ramp, load_ramp), 0.5 * duration))
    say(
        args,
        f"{args.mode} drive, {f_e:g} Hz electric ({ref:.4g} rad/s), load {label}, "
        f"{res.duration_s:g} s",
    )
    say(args, rep.format())
    sch = drive.controller.vd_schedule if args.mode == "vector" else None
    if sch is not None:
        say(
            args,
            f"V_d schedule          {min(map(min, sch.table_v)):.3g} to {sch.max_v:.3g} V "
            f"over {sch.shape[0]} speed × {sch.shape[1]} |V_q| nodes (at most --vd)",
        )
    say(args, cost.format())
    if args.csv:  # the channels, and the counts and V_d a firmware log would carry
        names = list(res.channels)
        d = params.drive
        theta = res["theta"][:, 0]
        counts = np.floor(theta * d.counts_per_rev / (2 * math.pi)).astype(np.int64)
        counts = counts * d.encoder_direction
        if args.mode != "vector":
            v_d = np.full(theta.shape, math.nan)
        elif sch is None:
            v_d = np.full(theta.shape, drive.controller.vd_v)
        else:  # the schedule at the shaft's speed and the V_q the step computed
            v_d = np.array(
                [
                    drive.controller.vd_at(w, q)
                    for w, q in zip(res["omega"][:, 0], res["v_q"][:, 0], strict=False)
                ]
            )
        rows = [
            [
                f"{t:.6g}",
                *(f"{res[n][i, 0]:.9g}" for n in names),
                int(counts[i]),
                float(f"{v_d[i]:.9g}"),
            ]
            for i, t in enumerate(res.t_s)
        ]
        write_csv(args.csv, ["t_s", *names, "counts", "v_d"], rows)
        say(args, f"wrote {args.csv}")
    if args.json:
        write_json(
            args,
            {
                "command_line": command_line(args),
                "label": label,
                **rep.to_dict(),
                "voltage_cost": cost.to_dict(),
                "vd_schedule_v": None if sch is None else [list(r) for r in sch.table_v],
            },
        )
    if args.plot:
        from pad_design.io import save_figure

        axes = res.plot(title=f"{args.mode}, {f_e:g} Hz electric, load {label}")
        path = save_figure(axes[0].figure, make_dir(args.plot) / "run.png")
        say(args, f"wrote {path}")
    return 0 if rep.passed else 1
