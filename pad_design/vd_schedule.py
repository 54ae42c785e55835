"""Design and verify a V_d schedule: the smallest V_d that keeps the contact, per operating point.

The paper's reason for vector control is to avoid pull-out *and* to keep the applied
voltage — and with it the reactive current of the capacitive benders — low: "V_d is
used to ensure the contact and should be minimal" (sec. III). The sampled contact
margin (:mod:`pad_design.contact`) gives the smallest V_d for each speed and |V_q|;
this module tabulates it on the controller's grid
(:class:`~pad_design.controller.vd_schedule.VdSchedule`), capped at the constant
set-point (the schedule never needs
more than a constant V_d), and checks the table the step interpolates on a dense grid
of every count rate and |V_q|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pad_design.contact import (
    DEFAULT_CONTACT_MARGIN_N,
    design_load_torque_nm,
    hold_margins,
    smallest_vd,
)
from pad_design.controller import SpeedController
from pad_design.controller.vd_schedule import VdSchedule
from pad_design.errors import InputError
from pad_design.params import PadParams

__all__ = ["VdScheduleCheck", "design_vd_schedule", "verify_vd_schedule", "with_vd_schedule"]

#: the V_q node spacing (V), a power of two: 13 intervals cover the preset's 49 V
DEFAULT_VQ_STEP_V = 4.0
#: speed nodes (at least), spaced by a power of two of counts per sample
DEFAULT_SPEED_NODES = 5


def _speed_step_counts(controller: SpeedController, max_speed_hz: float, nodes: int) -> int:
    counts = (
        2
        * math.pi
        * max_speed_hz
        / controller.gear_ratio
        / float(controller.constants["speed_scale"])
    )
    step = max(counts / max(nodes - 1, 1), 1.0)
    return 1 << max(math.ceil(math.log2(step)), 0)


def design_vd_schedule(
    params: PadParams,
    controller: SpeedController,
    max_speed_hz: float,
    margin_n: float = DEFAULT_CONTACT_MARGIN_N,
    *,
    load_torque_nm: float | None = None,
    vq_step_v: float = DEFAULT_VQ_STEP_V,
    speed_nodes: int = DEFAULT_SPEED_NODES,
) -> VdSchedule:
    """The V_d schedule of ``controller`` from the sampled contact margin.

    Each node is the smallest V_d (:func:`pad_design.contact.smallest_vd`) that keeps
    ``margin_n`` over a sample hold at the node's |V_q| and at one count per sample
    above the node's speed (the step reads the schedule at the measured, whole-count
    speed, which lags the true one by up to a count), capped at the controller's
    set-point ``vd_v``: where even that is short, the constant V_d is short too, and
    :func:`verify_vd_schedule` says where.

    Parameters
    ----------
    params
        Parameter set (sampling, encoder, motor).
    controller
        The tuned controller (its encoder scaling, V_q limit and set-point).
    max_speed_hz
        Highest electric speed (Hz) the table must cover (tune's grid top).
    margin_n
        Engagement margin to keep (N).
    load_torque_nm
        Load of the hold's worst case (default :func:`pad_design.contact.design_load_torque_nm`;
        the contact criterion itself depends on V_q, not on the load).
    vq_step_v, speed_nodes
        The grid: V_q step (a power of two, V) and the least number of speed nodes.

    Raises
    ------
    InputError
        A non-finite or non-positive speed or step.
    """
    if not (math.isfinite(max_speed_hz) and max_speed_hz > 0):
        raise InputError(f"V_d schedule: the top speed must be > 0 Hz, got {max_speed_hz!r}")
    load = design_load_torque_nm(params) if load_torque_nm is None else float(load_torque_nm)
    n_step = _speed_step_counts(controller, max_speed_hz, speed_nodes)
    scale = float(controller.constants["speed_scale"])
    k = controller.gear_ratio
    top_counts = 2 * math.pi * max_speed_hz / k / scale
    n_s = max(math.ceil(top_counts / n_step) + 1, 2)
    vq_top = controller.vq_limit_v
    n_q = max(math.ceil(vq_top / vq_step_v) + 1, 2)
    table = np.empty((n_s, n_q))
    for i in range(n_s):
        w_e = k * (i * n_step + 1) * scale  # one count above the node: the true speed
        for j in range(n_q):
            vd = smallest_vd(params, w_e, j * vq_step_v, margin_n, load)
            table[i, j] = min(vd, controller.vd_v)
    # bilinear interpolation between nodes can dip below the need (next to the cap, or
    # where the need bends): raise the corners of every cell the dense check finds short
    n_force = params.motor.force_factor_n_per_v
    for round_ in range(_REPAIR_ROUNDS):
        sch = VdSchedule(n_step, float(vq_step_v), tuple(map(tuple, table)))
        short = _short_points(params, replace(controller, vd_schedule=sch), max_speed_hz, margin_n)
        if not short:
            return sch
        worst: dict[tuple[int, int], float] = {}  # the largest deficit in each cell
        for counts, vq, deficit_n in short:
            cell = (min(counts // n_step, n_s - 2), min(int(vq // vq_step_v), n_q - 2))
            worst[cell] = max(worst.get(cell, 0.0), deficit_n)
        for (i, j), deficit_n in worst.items():
            corners = table[i : i + 2, j : j + 2]
            if round_ >= _REPAIR_ROUNDS - 2:  # still short: the whole cell at the cap (safe)
                corners[...] = controller.vd_v
                continue
            raise_v = deficit_n / (0.9 * n_force) + 1e-3  # ∂F_N/∂V_d = N cos ψ ≥ 0.9 N here
            np.minimum(corners + raise_v, controller.vd_v, out=corners)
    sch = VdSchedule(n_step, float(vq_step_v), tuple(map(tuple, table)))
    if _short_points(params, replace(controller, vd_schedule=sch), max_speed_hz, margin_n):
        raise InputError(  # pragma: no cover - a cell at the cap keeps what the cap keeps
            "V_d schedule: the table could not be made to keep the margin at every grid point"
        )
    return sch


#: rounds of the corner repair of :func:`design_vd_schedule` (the last two set a cell that
#: is still short to the set-point, which keeps the margin wherever the constant V_d does)
_REPAIR_ROUNDS = 8
#: |V_q| values per count rate of the dense check
_VQ_POINTS = 33


def _dense_grid(controller: SpeedController, max_speed_hz: float):
    """(count rate, electric speed, |V_q|) over every count rate, at both ends of the true
    speeds that read it (the hold's dip grows with speed, the centrifugal term's help
    too: either end can be the worst), and |V_q| on a grid and at every node."""
    scale = float(controller.constants["speed_scale"])
    k = controller.gear_ratio
    top = math.ceil(2 * math.pi * max_speed_hz / k / scale)
    sch = controller.vd_schedule
    nodes = sch.vq_nodes_v() if sch is not None else np.array([])
    vqs = np.union1d(np.linspace(0.0, controller.vq_limit_v, _VQ_POINTS), nodes)
    for counts in range(top + 1):
        for end in (0.0, 0.999):
            w_e = k * (counts + end) * scale
            for vq in vqs[vqs <= controller.vq_limit_v]:
                yield counts, w_e, float(vq)


def _short_points(params, controller, max_speed_hz, margin_n):
    """(counts, |V_q|, deficit in N) where the schedule misses the margin the cap keeps."""
    sch = controller.vd_schedule
    out = []
    for counts, w_e, vq in _dense_grid(controller, max_speed_hz):
        m = hold_margins(params, w_e, float(sch.vd_v(counts, vq)), vq)[1]
        if m < margin_n and hold_margins(params, w_e, controller.vd_v, vq)[1] >= margin_n:
            out.append((counts, vq, margin_n - m))
    return out


def with_vd_schedule(controller: SpeedController, schedule: VdSchedule) -> SpeedController:
    """The controller with ``schedule`` for its V_d (its V_q limit follows the table)."""
    return replace(controller, vd_schedule=schedule)


@dataclass(frozen=True)
class VdScheduleCheck:
    """The schedule against the contact margin on a dense grid.

    Attributes
    ----------
    margin_n
        The margin asked for (N).
    worst_margin_n
        Smallest engagement margin over the grid points where the constant V_d keeps it.
    worst_speed_hz, worst_vq_v
        Where it is.
    capped_short
        (electric Hz, |V_q| V) points where the set-point itself is short of the
        margin (the constant V_d fails there too; the schedule holds the set-point).
    largest_saving_v
        The most V_d the schedule saves against the constant set-point (V).
    """

    margin_n: float
    worst_margin_n: float
    worst_speed_hz: float
    worst_vq_v: float
    capped_short: tuple[tuple[float, float], ...]
    largest_saving_v: float

    @property
    def passed(self) -> bool:
        """The schedule keeps the margin wherever the constant V_d does."""
        return self.worst_margin_n >= self.margin_n - 1e-6


def verify_vd_schedule(
    params: PadParams,
    controller: SpeedController,
    max_speed_hz: float,
    margin_n: float = DEFAULT_CONTACT_MARGIN_N,
) -> VdScheduleCheck:
    """Check ``controller.vd_schedule`` at every count rate up to ``max_speed_hz``, at both
    ends of the true speeds that read it, and at 33 values of |V_q| up to the limit and
    every node, with the V_d the float32 step reads.

    Raises
    ------
    InputError
        The controller has no schedule.
    """
    sch = controller.vd_schedule
    if sch is None:
        raise InputError("verify_vd_schedule: the controller has no V_d schedule")
    worst = (math.inf, math.nan, math.nan)
    short = []
    for counts, w_e, vq in _dense_grid(controller, max_speed_hz):
        f_e = w_e / (2 * math.pi)
        if hold_margins(params, w_e, controller.vd_v, vq)[1] < margin_n:
            short.append((f_e, vq))  # the constant V_d misses the margin here too
            continue
        vd = float(sch.vd_v(counts, vq))
        m = hold_margins(params, w_e, vd, vq)[1]
        if m < worst[0]:
            worst = (m, f_e, vq)
    saving = float(controller.vd_v - np.min(sch.table_v))
    return VdScheduleCheck(float(margin_n), *worst, tuple(short), saving)
