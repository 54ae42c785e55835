"""Batched fixed-step RK4 of the sampled-data loop, with decimated recording.

Per control period T_s: the drive (Python, numpy; the controller step is
:meth:`pad_design.controller.SpeedController.step`, vectorised over the batch)
samples the shaft angle and returns the voltage held over the period
(zero-order hold); then one call of the compiled kernel
(:func:`pad_design.simulation.kernel.advance_period`) runs all ``substeps`` RK4
steps of size ``h = T_s / substeps`` for every batch member (arrays
``(state, batch)``, prange over the batch). The contact quantities of each
substep's first stage give the run's minimum F_N, mesh saturation and
tooth-slip count without storing substeps; channels are recorded every
``record_every`` periods into preallocated arrays.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pad_design.errors import InputError
from pad_design.simulation import kernel as _kernel

__all__ = ["PeriodStepper", "SimulationResult", "simulate"]

CHANNELS = ("theta", "omega", "f_n", "delta_alpha", "v_x", "v_y", "v_q", "mesh_error", "r")


class PeriodStepper:
    """Advance a model's batch state over whole control periods with the compiled RK4.

    Holds the kernel's scratch and the running summaries (min F_N, tooth
    skips, mesh saturation) of one run.

    Parameters
    ----------
    model
        :class:`~pad_design.simulation.model.PadModel` or ``RigidModel``.
    substeps
        RK4 steps per period.
    """

    def __init__(self, model, substeps: int) -> None:
        if not (isinstance(substeps, int) and substeps >= 1):
            raise InputError(f"substeps = {substeps!r}; it must be a whole number ≥ 1")
        self.model = model
        self.substeps = substeps
        batch, n_state = model.batch, model.n_state
        self.work = np.zeros((batch, 5, n_state))
        #: rows: min F_N, previous mesh error, shaft angle at the first skip
        self.summary = np.empty((3, batch))
        self.summary[0] = np.inf
        self.summary[1:] = np.nan
        #: rows: net teeth slipped, all skips, substeps at the wedge limit
        self.counts = np.zeros((3, batch), np.int64)
        #: (F_N, mesh error, r) at the start of the last period
        self.at_sample = np.zeros((3, batch))

    def step(self, x: np.ndarray, v_x: np.ndarray, v_y: np.ndarray, ts_s: float) -> None:
        """Advance ``x`` (C-contiguous ``(n_state, batch)``) in place by one period ``ts_s``."""
        _kernel.advance_period(
            self.model.kind,
            x,
            np.ascontiguousarray(v_x, float),
            np.ascontiguousarray(v_y, float),
            ts_s / self.substeps,
            self.substeps,
            self.model.p,
            self.model.pm,
            self.work,
            self.summary,
            self.counts,
            self.at_sample,
        )


@dataclass
class SimulationResult:
    """A batch of simulated runs: decimated channels and whole-run summaries.

    Channels have shape ``(n_records, batch)`` at times ``t_s`` (the control
    samples kept, every ``record_every``-th); summaries have shape ``(batch,)``
    and cover every substep.
    """

    mode: str
    gear_ratio: int
    ts_s: float
    substeps: int
    duration_s: float
    t_s: np.ndarray
    channels: dict[str, np.ndarray]
    min_normal_force_n: np.ndarray
    teeth_slipped: np.ndarray
    """Net teeth slipped (signed: positive when the ring runs ahead of the shaft)."""
    teeth_slipped_abs: np.ndarray
    """Every tooth skip counted once, either direction."""
    mesh_saturated_s: np.ndarray
    time_in_limit_s: np.ndarray
    theta_first_slip_rad: np.ndarray
    """Shaft angle at the first tooth skip (NaN: none): the stall angle of Fig. 8."""
    delta_alpha_min_rad: np.ndarray
    delta_alpha_max_rad: np.ndarray
    """Δα envelope in electric rad (divide by k for mechanical rad)."""
    final_state: np.ndarray
    omega_ref_rad_s: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def batch(self) -> int:
        """Number of runs."""
        return self.min_normal_force_n.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]


#: the recorded channels of one call may use at most this much memory
MAX_RECORD_BYTES = 4 * 2**30


def simulate(
    model,
    drive,
    duration_s: float,
    *,
    substeps: int = 10,
    record_every: int = 1,
    theta0_rad: np.ndarray | float = 0.0,
    omega0_rad_s: np.ndarray | float = 0.0,
    on_sample: Callable[[int, int], None] | None = None,
) -> SimulationResult:
    """Simulate the sampled drive on ``model`` for ``duration_s``.

    Parameters
    ----------
    model
        :class:`~pad_design.simulation.model.PadModel` or
        :class:`~pad_design.simulation.model.RigidModel`.
    drive
        :class:`~pad_design.simulation.drive.VectorDrive` or
        :class:`~pad_design.simulation.drive.OpenLoopDrive`.
    duration_s
        Length of the run; rounded to whole control periods.
    substeps
        RK4 steps per control period (≥ 1; the default 10 is the accuracy
        reference of the tests).
    record_every
        Keep the channels every this many control periods (0: summaries only).
    theta0_rad, omega0_rad_s
        Initial shaft angle and speed (scalars or per member).
    on_sample
        Progress callback ``fn(n, n_total)`` called every 100 periods.

    Returns
    -------
    SimulationResult
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration = {duration_s!r} s; it must be > 0")
    stepper = PeriodStepper(model, substeps)
    ts = drive.ts_s
    n_total = max(round(duration_s / ts), 1)
    batch = model.batch
    x = np.ascontiguousarray(model.initial_state(theta0_rad, omega0_rad_s, drive.initial_vd_v))
    drive.start(x[4].copy())
    k_gear = float(model.k)
    limit_steps = np.zeros(batch, np.int64)
    da_min = np.full(batch, np.inf)
    da_max = np.full(batch, -np.inf)
    n_rec = -(-n_total // record_every) if record_every else 0
    record_bytes = n_rec * batch * len(CHANNELS) * 8
    if record_bytes > MAX_RECORD_BYTES:
        raise InputError(
            f"duration {duration_s:g} s × {batch} run(s) would record "
            f"{record_bytes / 2**30:.3g} GiB (limit {MAX_RECORD_BYTES / 2**30:g} GiB); "
            "shorten the run or record less often"
        )
    ch = {name: np.empty((n_rec, batch)) for name in CHANNELS}
    vector = drive.mode == "vector"
    for n in range(n_total):
        t = n * ts
        model.sample_user_torque(t, x)
        theta = x[4]
        out = drive.sample(n, t, theta)
        da = out.angle_rad - k_gear * theta
        if vector:
            da = math.pi - np.mod(math.pi - da, 2 * math.pi)
        np.minimum(da_min, da, out=da_min)
        np.maximum(da_max, da, out=da_max)
        limit_steps += out.in_limit
        keep = bool(record_every) and n % record_every == 0
        if keep:
            j = n // record_every
            ch["theta"][j] = theta
            ch["omega"][j] = x[5]
            ch["delta_alpha"][j] = da
            ch["v_x"][j] = out.v_x
            ch["v_y"][j] = out.v_y
            ch["v_q"][j] = out.v_q_cmd
        stepper.step(x, out.v_x, out.v_y, ts)
        if keep:  # contact quantities at the sample instant
            ch["f_n"][j], ch["mesh_error"][j], ch["r"][j] = stepper.at_sample
        if on_sample is not None and n % 100 == 0:
            on_sample(n, n_total)
    ref = getattr(drive, "speed_ref", None)
    omega_ref = None
    if ref is not None:
        omega_ref = np.broadcast_to(
            np.asarray(ref(n_total * ts) if callable(ref) else ref, float), (batch,)
        ).copy()
    summary, counts = stepper.summary, stepper.counts
    return SimulationResult(
        mode=drive.mode,
        gear_ratio=int(model.k),
        ts_s=ts,
        substeps=substeps,
        duration_s=n_total * ts,
        t_s=np.arange(n_rec) * (record_every * ts) if n_rec else np.empty(0),
        channels=ch,
        min_normal_force_n=summary[0].copy(),
        teeth_slipped=counts[0].copy(),
        teeth_slipped_abs=counts[1].copy(),
        mesh_saturated_s=counts[2] * (ts / substeps),
        time_in_limit_s=limit_steps * ts,
        theta_first_slip_rad=summary[2].copy(),
        delta_alpha_min_rad=da_min,
        delta_alpha_max_rad=da_max,
        final_state=x.copy(),
        omega_ref_rad_s=omega_ref,
    )
