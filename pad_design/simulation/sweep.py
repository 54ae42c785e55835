"""Pull-out maps: batches of operating points (voltage × frequency × load × mode)."""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pad_design.errors import InputError
from pad_design.params import Load, PadParams
from pad_design.simulation.columnar import ParquetSink
from pad_design.simulation.cost import VoltageCost, voltage_cost
from pad_design.simulation.distribute import DEFAULT_CHUNK, chunks, client_for, map_chunks
from pad_design.simulation.drive import OpenLoopDrive, Ramp, VectorDrive, frequency_ramp
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import PulloutReport, pullout_report
from pad_design.units import as_real

__all__ = ["MapPoint", "OperatingPoint", "PulloutMap", "pullout_map"]


@dataclass(frozen=True)
class OperatingPoint:
    """One map point: mode, voltage (V peak; open: the amplitude, vector: V_d), f_e, load."""

    mode: str
    voltage_v: float
    frequency_hz: float
    load: Load
    load_label: str


@dataclass(frozen=True)
class MapPoint:
    """One simulated map point: where it ran, its report, θ(t) and Δα(t) (electric rad)."""

    point: OperatingPoint
    report: PulloutReport
    theta_rad: np.ndarray
    delta_alpha_rad: np.ndarray
    cost: VoltageCost | None = None
    """What the voltage cost after the ramp (with ``pullout_map(..., cost=True)``)."""

    def __iter__(self):  # unpacks as (point, report, θ, Δα)
        return iter((self.point, self.report, self.theta_rad, self.delta_alpha_rad))


def _cost_fields(cost: VoltageCost) -> dict[str, float]:
    """The cost as flat record fields (CSV columns)."""
    return {
        "v_rms_x_v": cost.v_rms_v[0],
        "v_rms_y_v": cost.v_rms_v[1],
        "i_rms_x_a": cost.i_rms_a[0],
        "i_rms_y_a": cost.i_rms_a[1],
        "apparent_power_va": cost.apparent_power_va,
        "reactive_power_var": cost.reactive_power_var,
        "active_power_w": cost.active_power_w,
        "mechanical_power_w": cost.mechanical_power_w,
    }


class PulloutMap(list):
    """The points of :func:`pullout_map` (a list of :class:`MapPoint`) with plots and records."""

    @property
    def passed(self) -> bool:
        """True when no point pulled out and every point tracked."""
        return all(m.report.passed for m in self)

    def records(self) -> list[dict[str, Any]]:
        """One flat record per point (mode, voltage, frequency, load and the report)."""
        return [
            {
                "mode": m.point.mode,
                "voltage_peak_v": m.point.voltage_v,
                "frequency_hz": m.point.frequency_hz,
                "load": m.point.load_label,
                **m.report.to_dict(),
                **(_cost_fields(m.cost) if m.cost is not None else {}),
            }
            for m in self
        ]

    def plot_stall_map(self, ax=None, title: str = ""):
        """Synchronous / pull-out over voltage × frequency with the boundary; returns the axes."""
        from pad_design.plotting.pullout import plot_stall_map

        return plot_stall_map(
            np.array([m.point.voltage_v for m in self]),
            np.array([m.point.frequency_hz for m in self]),
            np.array([m.report.passed for m in self]),
            ax=ax,
            title=title,
        )

    def plot_delta_alpha(self, ax=None):
        """Δα (electric rad) against the shaft angle, one curve per point; returns the axes."""
        from pad_design.plotting.pullout import plot_delta_alpha_vs_angle

        curves = [
            (
                f"{m.point.mode} {m.point.voltage_v:g} V pk, {m.point.frequency_hz:g} Hz",
                m.theta_rad,
                m.delta_alpha_rad - m.delta_alpha_rad[0]
                if m.point.mode == "open"
                else m.delta_alpha_rad,
            )
            for m in self
        ]
        return plot_delta_alpha_vs_angle(curves, ax=ax)


#: the largest map one call simulates, and the memory its kept traces may take
MAX_MAP_POINTS = 100_000
MAX_TRACE_BYTES = 2 * 2**30


def _check_map(
    params, voltages_v, frequencies_hz, loads, modes, duration_s, record_every, keep_traces=True
):
    """The map's arguments, checked before anything runs (the API validates like the CLI)."""
    if isinstance(modes, str) or not all(m in ("open", "vector") for m in modes) or not modes:
        raise InputError(f"modes {modes!r}: each must be 'open' or 'vector'")
    lim = params.drive.voltage_limit_v
    for name, values, hi in (
        ("voltages_v", voltages_v, lim),
        ("frequencies_hz", frequencies_hz, 0.5 * params.drive.sample_rate_hz),
    ):
        if isinstance(values, str) or not hasattr(values, "__len__") or len(values) == 0:
            raise InputError(f"{name} must be a non-empty sequence of numbers, got {values!r}")
        for v in values:
            as_real(v, f"{name} entry", lo=0.0, hi=hi)
    if isinstance(loads, str) or not hasattr(loads, "__len__") or len(loads) == 0:
        raise InputError("loads must be a non-empty sequence of (label, Load) pairs")
    for item in loads:
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], Load)):
            raise InputError(f"loads: {item!r} is not a (label, Load) pair")
    n = len(modes) * len(voltages_v) * len(frequencies_hz) * len(loads)
    if n > MAX_MAP_POINTS:
        raise InputError(
            f"the map has {n} points; at most {MAX_MAP_POINTS} in one call (split it, or "
            "call pullout_map per part)"
        )
    duration_s = as_real(duration_s, "duration_s", lo=0.0)
    if record_every and keep_traces:
        n_rec = duration_s / params.drive.sample_time_s / record_every
        trace_bytes = n * n_rec * 2 * 8  # θ and Δα kept per point
        if trace_bytes > MAX_TRACE_BYTES:
            raise InputError(
                f"{n} points × {duration_s:g} s would keep {trace_bytes / 2**30:.3g} GiB of "
                f"traces (limit {MAX_TRACE_BYTES / 2**30:g} GiB); shorten the runs, use fewer "
                "points, or record less often (record_every)"
            )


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
    progress: Callable[[float], None] | None = None,
    record_every: int = 8,
    on_start: Callable[[], None] | None = None,
    cost: bool = False,
    keep_traces: bool = True,
    parquet: str | None = None,
    scheduler=None,
    chunk_size: int = DEFAULT_CHUNK,
) -> PulloutMap:
    """Simulate every combination and return a :class:`MapPoint` per point.

    Open-loop points are batched together (one batch per load inertia); vector
    points form one batch per V_d (the controller's V_d is a scalar). The
    frequency (electric) or speed reference is ramped from 0 over ``ramp_s``.
    ``controller`` is a function ``vd_v -> SpeedController`` for vector mode.
    ``progress``, when given, is called with the fraction done (0 to 1) as the
    batches advance (the CLI drives a tqdm bar with it; the library prints nothing);
    ``on_start`` is passed to the first batch's
    :func:`~pad_design.simulation.integrate.simulate`. With ``cost`` each point also
    carries its :class:`~pad_design.simulation.cost.VoltageCost` after the ramp (the
    batch is then recorded at every sample; the kept traces stay decimated).

    Large maps: the batches run in chunks of at most ``chunk_size`` points (the memory
    of one compiled batch); ``keep_traces=False`` keeps only the reports (no θ, Δα
    traces); ``parquet`` streams every point's record to that Parquet file as the chunks
    finish (:class:`~pad_design.simulation.columnar.ParquetSink`); ``scheduler`` (a
    dask.distributed address, ``LocalCluster`` or ``Client``) runs the chunks on its
    workers (:func:`~pad_design.simulation.distribute.map_chunks`). Neither changes a
    result: each point is the same to the bit wherever and with whatever it ran.

    Examples
    --------
    Open loop under the paper's lever (30 g at 5 cm, hanging at θ = 0) at 40 and
    100 Vpp, 100 Hz electric: the first stalls, the second carries it:

    >>> import math
    >>> import pad_design as pd
    >>> p = pd.preset()
    >>> hanging = {"lever_mass_kg": 0.03, "lever_length_m": 0.05}
    >>> hanging["lever_zero_angle_rad"] = math.pi / 2
    >>> lever = p.replace(load=hanging).load
    >>> points = pd.pullout_map(p, [20.0, 50.0], [100.0], [("lever", lever)], duration_s=0.3)
    >>> [m.report.passed for m in points]
    [False, True]
    >>> points.plot_stall_map()  # doctest: +SKIP
    """
    _check_map(
        params, voltages_v, frequencies_hz, loads, modes, duration_s, record_every, keep_traces
    )
    chunks([], chunk_size)  # the chunk size checked before anything runs
    client = client_for(scheduler) if scheduler is not None else None
    try:
        return _run_map(
            params, voltages_v, frequencies_hz, loads, modes, duration_s, ramp_s, controller,
            progress, record_every, on_start, cost, keep_traces, parquet, client, chunk_size,
        )  # fmt: skip
    finally:
        if client is not None and client is not scheduler:
            client.close()


def _run_map(
    params, voltages_v, frequencies_hz, loads, modes, duration_s, ramp_s, controller,
    progress, record_every, on_start, cost, keep_traces, parquet, scheduler, chunk_size,
):  # fmt: skip
    points = [
        OperatingPoint(m, float(v), float(f), ld, lab)
        for m, v, f, (lab, ld) in itertools.product(modes, voltages_v, frequencies_hz, loads)
    ]
    groups: dict[tuple, list[int]] = {}
    for i, pt in enumerate(points):
        key = (pt.mode, pt.voltage_v if pt.mode == "vector" else None)
        groups.setdefault(key, []).append(i)
    tasks = [
        _MapChunk(
            params, mode, [points[i] for i in part], list(part),
            controller(vd) if mode == "vector" else None, duration_s, ramp_s, record_every,
            cost, keep_traces,
        )
        for (mode, vd), idx in groups.items()
        for part in chunks(idx, chunk_size)
    ]  # fmt: skip
    sink = ParquetSink(parquet) if parquet is not None else None
    out: list = [None] * len(points)
    with sink if sink is not None else contextlib.nullcontext():

        def collect(task: _MapChunk, results: list[MapPoint]) -> None:
            for i, m in zip(task.index, results, strict=True):
                out[i] = m
            if sink is not None:
                sink.write(PulloutMap(results).records())

        if scheduler is None:  # here: fine-grained progress within each chunk
            done = 0
            for t_i, task in enumerate(tasks):
                size = len(task.points)

                def tick(n, n_total, done=done, size=size):
                    progress((done + size * n / n_total) / len(points))

                collect(
                    task,
                    task.run(
                        on_sample=tick if progress is not None else None,
                        on_start=on_start if t_i == 0 else None,
                    ),
                )
                done += size
        else:
            if on_start is not None:
                on_start()
            sizes = np.cumsum([0] + [len(t.points) for t in tasks])
            results = map_chunks(
                _run_chunk,
                tasks,
                scheduler=scheduler,
                progress=None if progress is None else lambda n: progress(sizes[n] / len(points)),
            )
            for task, res in zip(tasks, results, strict=True):
                collect(task, res)
    if progress is not None:
        progress(1.0)
    return PulloutMap(out)


@dataclass(frozen=True)
class _MapChunk:
    """One compiled batch of a map: points of one mode (and one V_d in vector mode)."""

    params: PadParams
    mode: str
    points: list[OperatingPoint]
    index: list[int]
    controller: Any
    duration_s: float
    ramp_s: float
    record_every: int
    cost: bool
    keep_traces: bool

    def run(self, on_sample=None, on_start=None) -> list[MapPoint]:
        """Simulate the chunk's points in one batch and report each."""
        params, members = self.params, self.points
        k = params.motor.gear_ratio
        f = np.array([pt.frequency_hz for pt in members])
        model = PadModel(params, len(members), loads=[pt.load for pt in members])
        if self.mode == "open":
            drive = OpenLoopDrive(
                np.array([pt.voltage_v for pt in members]),
                frequency_ramp(f, 0.0, self.ramp_s),
                params.drive.sample_time_s,
                k,
                params.drive.voltage_limit_v,
            )
        else:
            drive = VectorDrive(self.controller, Ramp(2 * math.pi * f / k, 0.0, self.ramp_s))
        record_every = self.record_every
        every = 1 if self.cost else record_every
        res = simulate(
            model,
            drive,
            self.duration_s,
            record_every=every,
            on_sample=on_sample,
            on_start=on_start,
        )
        keep = slice(None, None, record_every // every if record_every else None)
        empty = np.empty(0)
        out = []
        for j, pt in enumerate(members):
            rep = pullout_report(res, j, target_speed_rad_s=2 * math.pi * f[j] / k, load=pt.load)
            spent = (
                voltage_cost(res, params.replace(load=pt.load), j, start_s=self.ramp_s)
                if self.cost
                else None
            )
            traces = (
                (res["theta"][keep, j].copy(), res["delta_alpha"][keep, j].copy())
                if self.keep_traces
                else (empty, empty)
            )
            out.append(MapPoint(pt, rep, *traces, spent))
        return out


def _run_chunk(task: _MapChunk) -> list[MapPoint]:
    """A chunk on a worker (a module-level function: what Dask pickles by reference)."""
    return task.run()
