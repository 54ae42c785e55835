"""Pull-out maps: batches of operating points (voltage × frequency × load × mode)."""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pad_design.params import Load, PadParams
from pad_design.simulation.drive import OpenLoopDrive, VectorDrive, frequency_ramp
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import PulloutReport, pullout_report

__all__ = ["OperatingPoint", "pullout_map"]


@dataclass(frozen=True)
class OperatingPoint:
    """One map point: mode, voltage (open: amplitude; vector: V_d), electric frequency, load."""

    mode: str
    voltage_v: float
    frequency_hz: float
    load: Load
    load_label: str


def pullout_map(
    params: PadParams,
    voltages_v: Sequence[float],
    frequencies_hz: Sequence[float],
    loads: Sequence[tuple[str, Load]],
    modes: Sequence[str] = ("open",),
    *,
    duration_s: float = 0.5,
    ramp_s: float = 0.1,
    controller=None,
    progress: bool = False,
    record_every: int = 8,
) -> list[tuple[OperatingPoint, PulloutReport, np.ndarray, np.ndarray]]:
    """Simulate every combination and return (point, report, θ(t), Δα(t)) per point.

    Open-loop points are batched together (one batch per load inertia); vector
    points form one batch per V_d (the controller's V_d is a scalar). The
    frequency (electric) or speed reference is ramped from 0 over ``ramp_s``.
    ``controller`` is a function ``vd_v -> SpeedController`` for vector mode.
    """
    points = [
        OperatingPoint(m, float(v), float(f), ld, lab)
        for m, v, f, (lab, ld) in itertools.product(modes, voltages_v, frequencies_hz, loads)
    ]
    groups: dict[tuple, list[int]] = {}
    for i, pt in enumerate(points):
        key = (pt.mode, pt.voltage_v if pt.mode == "vector" else None)
        groups.setdefault(key, []).append(i)
    out: list = [None] * len(points)
    k = params.motor.gear_ratio
    done = 0
    for (mode, vd), idx in groups.items():
        members = [points[i] for i in idx]
        f = np.array([pt.frequency_hz for pt in members])
        model = PadModel(params, len(members), loads=[pt.load for pt in members])
        if mode == "open":
            drive = OpenLoopDrive(
                np.array([pt.voltage_v for pt in members]),
                frequency_ramp(f, 0.0, ramp_s),
                params.drive.sample_time_s,
                k,
                params.drive.voltage_limit_v,
            )
        else:
            ref = 2 * math.pi * f / k
            drive = VectorDrive(controller(vd), lambda t, ref=ref: ref * min(t / ramp_s, 1.0))

        size = len(members)

        def tick(n, n_total, done=done, size=size):
            if progress:
                frac = (done + size * n / n_total) / len(points)
                bar = "#" * int(30 * frac)
                print(f"\r[{bar:<30}] {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

        res = simulate(model, drive, duration_s, record_every=record_every, on_sample=tick)
        for j, i in enumerate(idx):
            rep = pullout_report(
                res, j, target_speed_rad_s=2 * math.pi * f[j] / k, load=points[i].load
            )
            out[i] = (points[i], rep, res["theta"][:, j].copy(), res["delta_alpha"][:, j].copy())
        done += len(members)
    if progress:
        print(f"\r[{'#' * 30}] 100.0 %", file=sys.stderr)
    return out
