"""The V_d schedule table the controller step reads: V_d = table(|Ω_meas|, |V_q|).

The paper: "V_d is used to ensure the contact and should be minimal" (sec. III). The
smallest V_d that keeps the contact grows with the speed (the sample hold) and with
|V_q| (the torque demand), so a fixed V_d is chosen for the worst corner and wastes
voltage, and reactive current, everywhere else. A schedule gives each operating point
its own V_d, from the sampled contact margin (:mod:`pad_design.vd_schedule` designs it).

The table sits on a uniform grid whose steps are powers of two — a speed step of
2^s counts per sample, a V_q step of 2^m volts — so that the float32 step
(:func:`pad_design.controller.float_step.vd_schedule_f32`), the fixed-point step and
their C references interpolate with exact scalings and shifts, bit for bit. Beyond
the last node the table holds its edge value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pad_design.errors import InputError

__all__ = ["VdSchedule"]


def _is_power_of_two(x: float) -> bool:
    m, _ = math.frexp(x)
    return x > 0 and m == 0.5


@dataclass(frozen=True)
class VdSchedule:
    """V_d (V) on a grid of |Δcounts per sample| × |V_q|, bilinear in between.

    Attributes
    ----------
    speed_step_counts
        Speed node spacing in encoder counts per sample, a power of two (≥ 1).
    vq_step_v
        V_q node spacing (V), a power of two (e.g. 8 V).
    table_v
        ``table_v[i][j]``: V_d at |Δ| = i·speed_step_counts, |V_q| = j·vq_step_v (V);
        at least 2 × 2 nodes.
    """

    speed_step_counts: int
    vq_step_v: float
    table_v: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        s = self.speed_step_counts
        if not (isinstance(s, int) and s >= 1 and s & (s - 1) == 0):
            raise InputError(
                f"V_d schedule: speed step {s!r} counts per sample must be a power of two ≥ 1"
            )
        if not (math.isfinite(self.vq_step_v) and _is_power_of_two(float(self.vq_step_v))):
            raise InputError(
                f"V_d schedule: V_q step {self.vq_step_v!r} V must be a power of two (e.g. 8 V)"
            )
        rows = self.table_v
        if len(rows) < 2 or any(len(r) != len(rows[0]) for r in rows) or len(rows[0]) < 2:
            raise InputError("V_d schedule: the table needs at least 2 × 2 nodes, all rows equal")
        values = np.asarray(rows, float)
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise InputError("V_d schedule: every table value must be a finite V_d ≥ 0 V")

    @property
    def shape(self) -> tuple[int, int]:
        """(speed nodes, V_q nodes)."""
        return len(self.table_v), len(self.table_v[0])

    @property
    def speed_shift(self) -> int:
        """The speed step's base-2 logarithm (|Δ| >> shift is the speed node index)."""
        return int(self.speed_step_counts).bit_length() - 1

    @property
    def vq_scale(self) -> float:
        """1 / V_q step (a power of two, exact in float32)."""
        return 1.0 / self.vq_step_v

    @property
    def max_v(self) -> float:
        """The largest V_d of the table (V)."""
        return float(np.max(self.table_v))

    def flat_f32(self) -> np.ndarray:
        """The table row by row (speed-major) as float32, what the step indexes."""
        return np.ascontiguousarray(np.asarray(self.table_v, np.float32).ravel())

    def speeds_rad_s(self, speed_scale_rad_s_per_count: float) -> np.ndarray:
        """The speed nodes as shaft speeds (rad/s) for an encoder's speed scale."""
        n_s = self.shape[0]
        return np.arange(n_s) * self.speed_step_counts * speed_scale_rad_s_per_count

    def vq_nodes_v(self) -> np.ndarray:
        """The V_q nodes (V)."""
        return np.arange(self.shape[1]) * self.vq_step_v

    def vd_v(self, delta_counts: np.ndarray | float, vq_v: np.ndarray | float) -> np.ndarray:
        """V_d (V) at |Δcounts| and |V_q|, as the step computes it (the float32 arithmetic of
        :func:`pad_design.controller.float_step.vd_schedule_f32`, returned as float64)."""
        from pad_design.controller.float_step import vd_schedule_f32

        delta = np.atleast_1d(np.asarray(delta_counts)).astype(np.int64)
        v_q = np.atleast_1d(np.asarray(vq_v, np.float32))
        out = vd_schedule_f32(
            delta,
            v_q,
            self.flat_f32(),
            self.shape[1],
            self.speed_shift,
            np.float32(self.vq_scale),
        ).astype(float)
        return out if np.ndim(delta_counts) or np.ndim(vq_v) else out[0]
