"""Synthetic bench data from the simulator: rehearse identification on a known motor.

The tests and notebook ``05_identification`` use it to make the files a bench would:
the rotor-removed response of each axis (:class:`~pad_design.simulation.model.PadModel`
with the contact removed, a random excitation held at the analyser's rate), drive logs
(the flexible-contact model under the firmware's output path,
:class:`~pad_design.simulation.drive.VqDrive`: V_q steps, a coast-down with V_d on, a
run against a known load) and stall tests (:func:`~pad_design.simulation.sweep.pullout_map`
under vector control). The noise is a bench's: encoder quantisation (the counter is
an integer), amplifier noise on the applied voltage (the log keeps the command), a few
dropped log rows and sensor noise on the FRF response.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pad_design.io import atomic_write_text
from pad_design.params import Load, PadParams

__all__ = [
    "SCENARIOS",
    "BenchSet",
    "drive_logs",
    "rotor_removed_test",
    "stall_table",
    "write_bench",
    "write_columns",
]


def write_columns(path: str | Path, columns: dict[str, np.ndarray | list]) -> Path:
    """Write columns (equal length) as a CSV with the csv module, atomically."""
    names = list(columns)
    n = len(next(iter(columns.values())))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for i in range(n):
        w.writerow([_cell(columns[c][i]) for c in names])
    atomic_write_text(path, buf.getvalue())
    return Path(path)


def _cell(v):
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.10g}"


def rotor_removed_test(
    params: PadParams,
    axis: str = "x",
    *,
    duration_s: float = 8.0,
    sample_rate_hz: float = 20_000.0,
    amplitude_v: float = 5.0,
    response: str = "displacement",
    sensor_noise: float = 0.02,
    seed: int = 0,
) -> dict[str, np.ndarray]:
    """The rotor-removed test of one axis: random excitation and the ring's response.

    Returns the columns ``t_s``, ``v_<axis>_v`` and ``response`` (m, m/s or C) of a
    time-series file for ``--frf-x``/``--frf-y``. ``sensor_noise`` is the response
    noise's standard deviation relative to the response's.
    """
    from pad_design import _equations as eq
    from pad_design.simulation.integrate import PeriodStepper
    from pad_design.simulation.model import ContactModel, PadModel

    rng = np.random.default_rng(seed)
    n = round(duration_s * sample_rate_hz)
    ts = 1.0 / sample_rate_hz
    v = rng.normal(0.0, amplitude_v, n)
    model = PadModel(params, contact=ContactModel(enabled=False))
    stepper = PeriodStepper(model, 2)
    x = np.ascontiguousarray(model.initial_state(0.0, 0.0))
    x[:4] = 0.0
    j = 0 if axis == "x" else 1
    y = np.empty(n)
    zero = np.zeros(1)
    m = params.motor
    for i in range(n):
        u = x[j, 0]
        if response == "displacement":
            y[i] = u
        elif response == "velocity":
            y[i] = x[2 + j, 0]
        else:  # charge (7a): C V + N u, the voltage held at this sample
            q = eq.charges(0.0, v[i], v[i], 0, 0.0, m.force_factor_n_per_v, m.capacitance_f)
            y[i] = q[j] + m.force_factor_n_per_v * u
        vin = np.array([v[i]])
        stepper.step(x, vin if j == 0 else zero, zero if j == 0 else vin, ts)
    y = y + rng.normal(0.0, sensor_noise * np.std(y), n)
    return {"t_s": np.arange(n) * ts, f"v_{axis}_v": v, "response": y}


def _steps(levels: list[tuple[float, float]]):
    """A piecewise-constant schedule from (start time, value) pairs."""
    times = np.array([t for t, _ in levels])
    values = np.array([v for _, v in levels])
    return lambda t: values[np.searchsorted(times, t, side="right") - 1]


#: the logs :func:`drive_logs` makes: name -> (V_d, V_q steps (t, V), load torque N·m, s)
SCENARIOS = {
    "vq_steps": (10.0, [(0.0, 0.0), (0.05, 18.0), (0.35, 32.0), (0.65, 9.0)], 0.0, 0.9),
    "coast": (7.0, [(0.0, 26.0), (0.3, 0.0)], 0.0, 0.6),
    "loaded": (14.0, [(0.0, 0.0), (0.05, 24.0), (0.4, 38.0)], 4e-3, 0.75),
}


def drive_logs(
    params: PadParams,
    *,
    offset_counts: int = 0,
    encoder_zero_counts: int = 12_345,
    amplifier_noise_v: float = 0.3,
    dropped_rows: int = 5,
    seed: int = 0,
    scenarios: tuple[str, ...] = tuple(SCENARIOS),
) -> dict[str, tuple[dict[str, np.ndarray], Load]]:
    """Drive logs of the motor ``params`` through the firmware's output path.

    Each scenario (:data:`SCENARIOS`) runs the flexible-contact simulator with
    :class:`~pad_design.simulation.drive.VqDrive` (V_d and V_q imposed in the encoder's
    frame), the encoder ``offset_counts`` off the ring, noise on the applied V_q.
    Returns name -> (the log's columns ``t_s, counts, v_d, v_q``, the run's load).
    """
    from pad_design.controller import SpeedController
    from pad_design.simulation.drive import VqDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    rng = np.random.default_rng(seed)
    ts = params.drive.sample_time_s
    cpr = params.drive.counts_per_rev
    direction = params.drive.encoder_direction
    out = {}
    for name in scenarios:
        vd, steps, torque_nm, duration = SCENARIOS[name]
        load = Load(-torque_nm, 0.0, 0.0, 0.05, 0.0)  # a brake: torque against the motion
        n = round(duration / ts)
        noise = rng.normal(0.0, amplifier_noise_v, n + 8)
        command = _steps(steps)

        def applied(t, command=command, noise=noise):
            return command(t) + noise[min(round(t / ts), len(noise) - 1)]

        ctl = SpeedController.from_params(params, 0.0, vd_v=vd)
        drive = VqDrive(
            ctl,
            applied,
            vd,
            encoder_zero_counts=encoder_zero_counts,
            offset_counts=offset_counts,
        )
        run = simulate(PadModel(params, loads=load), drive, duration, substeps=10)
        theta = run["theta"][:, 0]
        counts = np.floor(theta * cpr / (2 * math.pi)).astype(np.int64) * direction + (
            encoder_zero_counts
        )
        t = run.t_s
        keep = np.ones(t.size, bool)
        keep[rng.choice(np.arange(10, t.size - 10), dropped_rows, replace=False)] = False
        cols = {
            "t_s": t[keep],
            "counts": counts[keep],
            "v_d": np.full(t.size, vd)[keep],
            "v_q": np.array([command(ti) for ti in t])[keep],
        }
        out[name] = (cols, load)
    return out


def stall_table(
    params: PadParams,
    *,
    vd_values_v: tuple[float, ...] | None = None,
    frequencies_hz: tuple[float, ...] = (100.0, 300.0),
    loads_nm: tuple[float, ...] = (5e-3,),
    duration_s: float = 0.4,
    bandwidth_hz: float = 13.0,
) -> dict[str, list]:
    """Stall tests under vector control: did the drive carry each load at each V_d?

    The integral controller at ``bandwidth_hz`` at every V_d of the grid, electric
    frequency and constant load (N·m, braking), simulated as
    :func:`~pad_design.identification.stall.simulate_tests` does (the same simulator the
    fit uses, on the true motor). The default V_d grid is 25 steps from 0.15 to 0.75 of
    the motor's K_s ρ / N, where the simulated stalls begin (an operator lowers V_d
    until the drive stalls). Returns the columns of a ``--stall`` file.
    """
    if vd_values_v is None:
        m = params.motor
        c = m.stiffness_mean_n_per_m * m.orbit_radius_m / m.force_factor_n_per_v
        vd_values_v = tuple(np.round(np.linspace(0.15, 0.75, 25) * c, 3))
    from pad_design.identification.bench_data import StallPoint
    from pad_design.identification.stall import simulate_tests

    points = [
        StallPoint(load, f, vd, "vector", False)
        for load in loads_nm
        for f in frequencies_hz
        for vd in vd_values_v
    ]
    outcome = simulate_tests(params, points, bandwidth_hz=bandwidth_hz, duration_s=duration_s)
    return {
        "load_nm": [pt.load_nm for pt in points],
        "frequency_hz": [pt.frequency_hz for pt in points],
        "voltage_v": [pt.voltage_v for pt in points],
        "drive": [pt.drive for pt in points],
        "stalled": [bool(o) for o in outcome],
    }


@dataclass(frozen=True)
class BenchSet:
    """The files :func:`write_bench` wrote and the options ``identify`` needs for them."""

    frf_x: Path
    frf_y: Path
    logs: dict[str, tuple[Path, Load]]
    stall: Path | None

    def cli_arguments(self) -> list[str]:
        """The ``pad-design identify`` arguments for these files."""
        args = ["--frf-x", str(self.frf_x), "--frf-y", str(self.frf_y)]
        for path, load in self.logs.values():
            spec = f"@{-load.torque_nm * 1e3:.10g}mNm" if load.torque_nm else ""
            args += ["--log", f"{path}{spec}"]
        if self.stall is not None:
            args += ["--stall", str(self.stall)]
        return args


def write_bench(
    params: PadParams,
    directory: str | Path,
    *,
    offset_counts: int = 0,
    stall: bool = True,
    seed: int = 0,
) -> BenchSet:
    """Write a whole synthetic bench session for ``params`` into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    frf = {}
    for i, axis in enumerate("xy"):
        frf[axis] = write_columns(
            d / f"frf_{axis}.csv", rotor_removed_test(params, axis, seed=seed + i)
        )
    logs = {}
    for name, (cols, load) in drive_logs(params, offset_counts=offset_counts, seed=seed).items():
        logs[name] = (write_columns(d / f"{name}.csv", cols), load)
    stall_path = write_columns(d / "stall.csv", stall_table(params)) if stall else None
    return BenchSet(frf["x"], frf["y"], logs, stall_path)
