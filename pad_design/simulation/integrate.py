"""Batched fixed-step RK4 of the sampled-data loop, with decimated recording.

Per control period T_s: the drive samples the shaft angle and returns the
voltage held over the period (zero-order hold), then ``substeps`` RK4 steps
of size ``h = T_s / substeps`` advance every batch member at once (arrays
``(state, batch)``, stage buffers reused in place). The contact quantities of
each substep's first stage give the run's minimum F_N, mesh saturation and
tooth-slip count without storing substeps; channels are recorded every
``record_every`` periods only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pad_design.errors import InputError

__all__ = ["SimulationResult", "rk4_step", "simulate"]


def rk4_step(
    model,
    t_s: float,
    x: np.ndarray,
    h_s: float,
    v_x: np.ndarray,
    v_y: np.ndarray,
    k: np.ndarray,
    xt: np.ndarray,
) -> dict[str, np.ndarray]:
    """One classical RK4 step of ``model.rhs`` in place on ``x``.

    ``k`` is a ``(4, n_state, batch)`` buffer and ``xt`` a ``(n_state, batch)``
    buffer. Returns the contact quantities of the first stage (at ``t_s``, ``x``).
    """
    cf = model.rhs(t_s, x, v_x, v_y, k[0])
    np.multiply(k[0], 0.5 * h_s, out=xt)
    xt += x
    model.rhs(t_s + 0.5 * h_s, xt, v_x, v_y, k[1])
    np.multiply(k[1], 0.5 * h_s, out=xt)
    xt += x
    model.rhs(t_s + 0.5 * h_s, xt, v_x, v_y, k[2])
    np.multiply(k[2], h_s, out=xt)
    xt += x
    model.rhs(t_s + h_s, xt, v_x, v_y, k[3])
    k[1] += k[2]
    k[1] *= 2.0
    k[1] += k[0]
    k[1] += k[3]
    x += (h_s / 6.0) * k[1]
    return cf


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
    if not (isinstance(substeps, int) and substeps >= 1):
        raise InputError(f"substeps = {substeps!r}; it must be a whole number ≥ 1")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(f"duration = {duration_s!r} s; it must be > 0")
    ts = drive.ts_s
    n_total = max(round(duration_s / ts), 1)
    h = ts / substeps
    batch = model.batch
    x = model.initial_state(theta0_rad, omega0_rad_s, drive.initial_vd_v)
    theta_row = 4 if x.shape[0] >= 6 else 0
    omega_row = theta_row + 1
    drive.start(x[theta_row].copy())
    k_buf = np.empty((4, *x.shape))
    xt = np.empty_like(x)
    k_gear = float(model.k)
    rho = model.params.motor.orbit_radius_m

    min_fn = np.full(batch, np.inf)
    slips = np.zeros(batch, np.int64)
    slips_abs = np.zeros(batch, np.int64)
    sat_steps = np.zeros(batch, np.int64)
    limit_steps = np.zeros(batch, np.int64)
    da_min = np.full(batch, np.inf)
    da_max = np.full(batch, -np.inf)
    theta_slip = np.full(batch, np.nan)
    e_prev = None
    names = ("theta", "omega", "f_n", "delta_alpha", "v_x", "v_y", "v_q", "mesh_error", "r")
    rec: dict[str, list[np.ndarray]] = {n: [] for n in names}
    rec_t: list[float] = []
    vector = drive.mode == "vector"
    for n in range(n_total):
        t = n * ts
        theta = x[theta_row]
        out = drive.sample(n, t, theta)
        da = out.angle_rad - k_gear * theta
        if vector:
            da = math.pi - np.mod(math.pi - da, 2 * math.pi)
        np.minimum(da_min, da, out=da_min)
        np.maximum(da_max, da, out=da_max)
        limit_steps += out.in_limit
        keep = bool(record_every) and n % record_every == 0
        if keep:
            rec_t.append(t)
            rec["theta"].append(theta.copy())
            rec["omega"].append(x[omega_row].copy())
            rec["delta_alpha"].append(da)
            rec["v_x"].append(out.v_x)
            rec["v_y"].append(out.v_y)
            rec["v_q"].append(out.v_q_cmd)
        for s in range(substeps):
            cf = rk4_step(model, t + s * h, x, h, out.v_x, out.v_y, k_buf, xt)
            if s == 0 and keep:  # contact quantities at the sample instant
                for name, key in (("f_n", "f_n"), ("mesh_error", "e"), ("r", "r")):
                    rec[name].append(np.array(cf[key], float))
            np.minimum(min_fn, cf["f_n"], out=min_fn)
            sat_steps += cf["saturated"]
            e = cf["e"]
            if e_prev is not None:
                jump = e - e_prev
                wrapped = (np.abs(jump) > math.pi) & (cf["r"] > 0.5 * rho)
                if wrapped.any():
                    # e fell from +π to −π: the ring moved one tooth ahead of the shaft
                    step = np.where(wrapped, -np.sign(jump), 0).astype(np.int64)
                    slips += step
                    slips_abs += np.abs(step)
                    first = wrapped & np.isnan(theta_slip)
                    theta_slip[first] = x[theta_row][first]
            e_prev = e
        if on_sample is not None and n % 100 == 0:
            on_sample(n, n_total)
    channels = (
        {n: np.array(v) for n, v in rec.items()}
        if rec_t
        else {n: np.empty((0, batch)) for n in names}
    )
    ref = getattr(drive, "speed_ref", None)
    omega_ref = None
    if ref is not None:
        omega_ref = np.broadcast_to(
            np.asarray(ref(n_total * ts) if callable(ref) else ref, float), (batch,)
        ).copy()
    return SimulationResult(
        mode=drive.mode,
        gear_ratio=int(model.k),
        ts_s=ts,
        substeps=substeps,
        duration_s=n_total * ts,
        t_s=np.array(rec_t),
        channels=channels,
        min_normal_force_n=min_fn,
        teeth_slipped=slips,
        teeth_slipped_abs=slips_abs,
        mesh_saturated_s=sat_steps * h,
        time_in_limit_s=limit_steps * ts,
        theta_first_slip_rad=theta_slip,
        delta_alpha_min_rad=da_min,
        delta_alpha_max_rad=da_max,
        final_state=x.copy(),
        omega_ref_rad_s=omega_ref,
    )
