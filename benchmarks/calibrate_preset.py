"""Calibrate the uncertain PAD 7344 values against the paper's claims, and report every claim.

Run: ``python benchmarks/calibrate_preset.py`` (a few minutes; not part of the tests).

What it fits (two values, each fixed by one claim, iterated because they interact):

1. the torque constant G = kNρ, so that under the paper's lever (30 g at 5 cm) the
   open loop at 20 Hz stalls below 90 Vpp and carries the lever at 90 Vpp and above
   (Fig. 8): G is solved (brentq) for a simulated stall threshold of 85 Vpp, the
   threshold itself found by bisection on the amplitude;
2. the orbit radius ρ (with N = G/(kρ)): the largest ρ not above the inferred 25 µm
   whose engagement margin over one sample hold (sampled (13a), ``pad_design.contact``)
   keeps the default margin under the lever at 100 Hz with V_d = 10 V (Fig. 8, closed
   loop) — the paper's vector-control run, which the first preset could not carry;
   rounded down to 0.1 µm, so that the preset keeps the margin it was fitted to.

Everything else keeps its provenance. Then each claim of the paper is evaluated in the
simulator and printed with its verdict; where two claims cannot hold together with the
model as it is, the numbers say so (docs/validation.md carries the table).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import brentq

from pad_design.contact import DEFAULT_CONTACT_MARGIN_N, hold_margins
from pad_design.params import Load, PadParams, preset
from pad_design.sampled_plant import operating_point
from pad_design.simulation.drive import (
    OpenLoopDrive,
    VectorDrive,
    frequency_ramp,
    frequency_step,
    tuned_controller,
)
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import pullout_report

LEVER = Load(
    torque_nm=0.0,
    inertia_kgm2=0.0,
    lever_mass_kg=0.03,
    lever_length_m=0.05,
    lever_zero_angle_rad=math.pi / 2,
)


def with_g_rho(p: PadParams, g_nm_per_v: float, rho_m: float) -> PadParams:
    k = p.motor.gear_ratio
    return p.replace(
        motor={"orbit_radius_m": rho_m, "force_factor_n_per_v": g_nm_per_v / (k * rho_m)}
    )


def open_loop_stalls(p: PadParams, vpp: np.ndarray, f_hz: float = 20.0) -> np.ndarray:
    """Which amplitudes slip a tooth under the lever before it passes its peak torque."""
    k = p.motor.gear_ratio
    duration = 1.7 * math.pi / (2 * math.pi * f_hz / k)  # the shaft turns 1.7π: past the peak
    drive = OpenLoopDrive(
        vpp / 2,
        frequency_step(np.full(vpp.size, f_hz), 0.005),
        p.drive.sample_time_s,
        k,
        p.drive.voltage_limit_v,
    )
    res = simulate(PadModel(p, vpp.size, loads=LEVER), drive, duration, record_every=0)
    return res.teeth_slipped_abs > 0


def stall_threshold_vpp(p: PadParams, lo: float = 40.0, hi: float = 100.0) -> float:
    """Smallest Vpp that carries the lever at 20 Hz (bisection to 0.25 V, batched)."""
    for _ in range(4):  # 8 amplitudes per round: 60 V → 0.1 V in four rounds
        grid = np.linspace(lo, hi, 8)
        stalls = open_loop_stalls(p, grid)
        if stalls.all():
            return math.inf
        i = int(np.argmax(~stalls))
        lo, hi = (grid[i - 1], grid[i]) if i > 0 else (grid[0], grid[0])
        if hi - lo < 0.25:
            break
    return float(hi)


def closed_loop_margin(p: PadParams, vd_v: float = 10.0, f_hz: float = 100.0) -> float:
    """Engagement margin (N) over a hold at V_d under the lever's peak torque."""
    w_e = 2 * math.pi * f_hz
    load = -LEVER.lever_torque_amplitude_nm
    lever_p = p.replace(load={"lever_mass_kg": LEVER.lever_mass_kg})
    vq = operating_point(lever_p, w_e, vd_v, load).vq_v
    return hold_margins(lever_p, w_e, vd_v, vq, load)[1]


def _threshold_excess(g: float, p: PadParams, rho: float) -> float:
    return stall_threshold_vpp(with_g_rho(p, g, rho)) - 85.0


def _margin_excess(rho: float, p: PadParams, g: float) -> float:
    return closed_loop_margin(with_g_rho(p, g, rho)) - DEFAULT_CONTACT_MARGIN_N


def calibrate(p: PadParams, rounds: int = 2) -> PadParams:
    k = p.motor.gear_ratio
    g = k * p.motor.force_factor_n_per_v * p.motor.orbit_radius_m
    rho = p.motor.orbit_radius_m
    for r in range(rounds):
        g = brentq(_threshold_excess, 0.8 * g, 1.3 * g, args=(p, rho), xtol=2e-6)
        rho = (
            25e-6
            if _margin_excess(25e-6, p, g) >= 0
            else brentq(_margin_excess, 5e-6, 25e-6, args=(p, g), xtol=1e-8)
        )
        rho = math.floor(rho * 1e7) / 1e7  # down to 0.1 µm: the preset keeps its margin
        q = with_g_rho(p, g, rho)
        print(
            f"round {r + 1}: G {g:.4e} N·m/V, ρ {rho * 1e6:.2f} µm, N "
            f"{q.motor.force_factor_n_per_v:.4f} N/V, K_sρ/N "
            f"{q.motor.stiffness_mean_n_per_m * rho / q.motor.force_factor_n_per_v:.2f} V"
        )
    return with_g_rho(p, g, rho)


def claims(p: PadParams) -> None:
    """Evaluate and print the paper's claims for ``p``."""
    k = p.motor.gear_ratio
    m = p.motor
    print(f"\nclaims for ρ {m.orbit_radius_m * 1e6:.2f} µm, N {m.force_factor_n_per_v:.4f} N/V")
    # Fig. 8 open loop, 20 Hz
    vpp = np.array([60.0, 70.0, 80.0, 90.0, 100.0])
    print(
        "  Fig. 8 open loop 20 Hz, stalls at 60/70/80/90/100 Vpp:", list(open_loop_stalls(p, vpp))
    )
    # Fig. 8 open loop, 100 Hz: a frequency step cannot start the lever's inertia
    print(
        "  Fig. 8 open loop 100 Hz (frequency step), stalls:",
        list(open_loop_stalls(p, vpp, 100.0)),
    )
    # Fig. 8 closed loop, V_d = 10 V, 100 Hz, the lever, 3 s (through the peak torque)
    lever_p = p.replace(load={"lever_mass_kg": 0.03})
    ctrl, _ = tuned_controller(lever_p, 13.0, controller="pi")
    ref = 2 * math.pi * 100 / k
    res = simulate(
        PadModel(p, 1, loads=LEVER), VectorDrive(ctrl, lambda t: ref * min(t / 0.2, 1.0)), 3.0
    )
    th = res["theta"][:, 0]
    print(
        f"  Fig. 8 closed loop V_d 10 V: slips {res.teeth_slipped_abs[0]}, contact losses "
        f"{res.contact_losses[0]}, shaft {th[-1]:.2f} rad (peak torque at π), margin "
        f"{closed_loop_margin(p) * 1e3:.1f} mN"
    )
    # Fig. 7: 500 Hz, the lever, V_d = 50 V, V_q limited (channel strategy)
    fig7 = fig7_under_lever(p, LEVER)
    print(
        f"  Fig. 7: slips {fig7['slips']}, losses {fig7['losses']}, Δα within ±"
        f"{fig7['delta_alpha_rad']:.2f} rad, speed {fig7['min']:.2f}..{fig7['max']:.2f} of the "
        f"reference (never reverses: {fig7['min'] > 0}), each turn's peak "
        f"{fig7['turn_peak_min']:.3f}..{fig7['turn_peak_max']:.3f}, in limit "
        f"{fig7['in_limit']:.0%} of the run"
    )
    # conclusion: open loop at full load does not start above ≈ 67 rpm (200 Hz electric)
    f = np.array([20.0, 50.0, 100.0, 200.0, 250.0, 300.0])
    for how, sched in (
        ("step", frequency_step(f, 0.005)),
        ("0.5 s ramp", frequency_ramp(f, 0.0, 0.5)),
    ):
        starts = open_loop_starts(p, LEVER, f, sched)
        print(f"  open loop 100 Vpp at full load, {how}: starts {starts}")
    # the lever's inertia, at the same m g L: which claims it decides
    print("  the lever's geometry at m g L = 14.7 mN·m (length, mass, inertia):")
    mgl = LEVER.lever_mass_kg * LEVER.lever_length_m
    for length in (0.05, 0.02, 0.01, 0.005, 0.003):
        lever = replace(LEVER, lever_mass_kg=mgl / length, lever_length_m=length)
        starts = open_loop_starts(p, lever, f, frequency_step(f, 0.005))
        top = max((x for x, ok in starts.items() if ok), default=0)
        r7 = fig7_under_lever(p, lever)
        # Fig. 7 holds: no slip, the shaft never stops, and in every turn the speed comes
        # back to 168 rpm and is held there ("recovers and maintains the expected value"),
        # not thrown past it by the lever's assisting half
        ok7 = (
            r7["slips"] == 0
            and r7["min"] > 0.02
            and r7["turn_peak_min"] > 0.985
            and r7["turn_peak_max"] < 1.1
        )
        print(
            f"    {length * 100:4.1f} cm, {mgl / length * 1e3:5.0f} g, "
            f"J {lever.total_inertia_kgm2:.1e} kg·m²: open loop starts from a step up to "
            f"{top:g} Hz; Fig. 7 {'holds' if ok7 else 'fails'} (speed "
            f"{r7['min']:.2f}..{r7['max']:.2f} of the reference, each turn's peak from "
            f"{r7['turn_peak_min']:.3f}, slips {r7['slips']})"
        )


def open_loop_starts(p: PadParams, lever: Load, f_hz: np.ndarray, schedule) -> dict[int, bool]:
    """Which frequencies the open loop at 100 Vpp starts under ``lever`` (3 s: tracks it)."""
    k, ts = p.motor.gear_ratio, p.drive.sample_time_s
    drive = OpenLoopDrive(np.full(f_hz.size, 50.0), schedule, ts, k, 50.0)
    res = simulate(PadModel(p, f_hz.size, loads=lever), drive, 3.0, record_every=8)
    return {
        int(x): pullout_report(res, i, target_speed_rad_s=2 * math.pi * x / k).passed
        for i, x in enumerate(f_hz)
    }


def fig7_under_lever(p: PadParams, lever: Load) -> dict[str, float]:
    """Fig. 7 with the lever: 500 Hz, V_d = 50 V, ``channel`` limit, a 13 Hz PI, 4 s."""
    k, ts = p.motor.gear_ratio, p.drive.sample_time_s
    lp = p.replace(
        load={"lever_mass_kg": lever.lever_mass_kg, "lever_length_m": lever.lever_length_m},
        drive={"limit_strategy": "channel", "vd_setpoint_v": 50.0},
    )
    ctrl, _ = tuned_controller(lp, 13.0, controller="pi")
    # the speed-range protection off: the question is what the lever does to the shaft
    ctrl = replace(ctrl, max_delta_counts=0, omega_ref_max_rad_s=math.inf)
    ref = 2 * math.pi * 500 / k
    res = simulate(
        PadModel(p, 1, loads=lever), VectorDrive(ctrl, lambda t: ref * min(t / 0.5, 1.0)), 4.0
    )
    t, th = res.t_s, res["theta"][:, 0]
    n = round(1 / (500 * ts))  # one electric period: the mean speed an encoder shows
    w = (th[n:] - th[:-n]) / (n * ts) / ref
    tw = t[: w.size]
    after = tw > 1.0
    turns = np.floor((th[: w.size] - th[np.searchsorted(tw, 1.0)]) / (2 * math.pi))
    peaks = [w[after & (turns == m)].max() for m in np.unique(turns[after]) if m < turns[-1]]
    return {
        "slips": int(res.teeth_slipped_abs[0]),
        "losses": int(res.contact_losses[0]),
        "delta_alpha_rad": float(np.max(np.abs(res["delta_alpha"][t > 1.0, 0]))),
        "min": float(w[after].min()),
        "max": float(w[after].max()),
        "turn_peak_min": float(min(peaks)) if peaks else math.nan,
        "turn_peak_max": float(max(peaks)) if peaks else math.nan,
        "in_limit": float(res.time_in_limit_s[0] / res.duration_s),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--claims-only", action="store_true", help="evaluate the preset as it is")
    args = ap.parse_args()
    t0 = time.perf_counter()
    p = preset()
    if not args.claims_only:
        p = calibrate(p)
    claims(p)
    print(f"\n[{time.perf_counter() - t0:.0f} s]")


if __name__ == "__main__":
    main()
