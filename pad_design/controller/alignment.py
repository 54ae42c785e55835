"""The alignment: the encoder's electric offset found with the rotor at rest, and the
counter's direction checked, as a per-sample state machine (the firmware's
``pad_ctrl_align_step``, float and fixed point, mirrors it line for line).

An incremental encoder powers up anywhere, so α = kθ needs an offset. The voltage
vector, at the amplifier limit, first turns ``align_turns`` electric turns in open loop
(the PAD runs synchronous there, whatever its start) and stops at electric angle 0.
The rotor then swings about the vector (a lightly damped detent: with a lever's inertia
it rings for about a second), so the offset is read only once the counter has not moved
for ``align_rest_s`` (:data:`PHASE_SETTLE`; ``align_timeout_s`` without rest raises
:data:`~.float_step.FAULT_ALIGNMENT`). Then the vector turns a quarter of an electric turn
forward (:data:`PHASE_MOVE`) and, at rest again, the counter must have moved forward by at
least half of the CPR/(4k) counts that turn is: otherwise the encoder is wired the other
way (or does not count) and :data:`~.float_step.FAULT_DIRECTION` latches. On success the
fault word, the integrator and the stuck count are cleared and the loop may close.

A load torque τ shifts the rest position behind the vector by asin(τ / (k N ρ V_limit))
electric (the detent's stiffness): the offset then carries that error; align with the
load at its smallest torque (a lever hanging) where that matters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pad_design.controller.float_step import (
    F32,
    FAULT_ALIGNMENT,
    FAULT_DIRECTION,
    count_delta,
    sincos_core_f32,
)

__all__ = [
    "ALIGN_DONE",
    "ALIGN_FAILED",
    "ALIGN_RUNNING",
    "AlignmentState",
    "PHASE_DONE",
    "PHASE_FAILED_AT_TEST",
    "PHASE_FAILED_AT_ZERO",
    "PHASE_MOVE",
    "PHASE_SETTLE",
    "PHASE_SWEEP",
    "align_logic",
    "align_output_f32",
    "alignment_defines",
    "direction_counts",
]

#: what an alignment step returns
ALIGN_RUNNING, ALIGN_DONE, ALIGN_FAILED = 0, 1, 2
#: the phases (``AlignmentState.phase``)
PHASE_DONE, PHASE_SWEEP, PHASE_SETTLE, PHASE_MOVE = 0, 1, 2, 3
#: failed, holding the vector at electric 0 / at the test angle
PHASE_FAILED_AT_ZERO, PHASE_FAILED_AT_TEST = 4, 5


@dataclass
class AlignmentState:
    """A batch of alignments (int64 arrays of shape ``(batch,)``): the phase, the samples
    in it, the samples at rest, and the position (counts) where the offset was read."""

    phase: np.ndarray
    n: np.ndarray
    rest: np.ndarray
    mark: np.ndarray

    @classmethod
    def start(cls, batch: int) -> AlignmentState:
        """A fresh alignment for ``batch`` controllers (the sweep's first sample next)."""
        zeros = np.zeros(batch, np.int64)
        return cls(np.full(batch, PHASE_SWEEP, np.int64), zeros.copy(), zeros.copy(), zeros)


def _signed_mod(x: np.ndarray, cpr: int) -> np.ndarray:
    """x modulo CPR into [−CPR/2, CPR/2)."""
    return np.mod(x + cpr // 2, cpr) - cpr // 2


def align_logic(controller, state, align: AlignmentState, counts: np.ndarray):
    """One alignment sample's integer logic, shared by the float and the fixed-point step.

    Updates ``state`` (a :class:`~.speed_controller.ControllerState` or
    :class:`~.fixed_step.FixedPointState`: the counter, the tracked position, and at the
    end the offset, the fault word, the integrator and the stuck count) and ``align`` in
    place. Returns (status, angle steps, which step): the output's electric angle is
    ``steps`` times the sweep's step (``which`` 0) or the direction test's (``which`` 1).
    """
    c = controller
    cpr = c.counts_per_rev
    counts = np.asarray(counts, np.int64)
    delta = count_delta(
        state.last_counts, counts, c.counter_bits, c.counter_modulus, c.encoder_direction
    )
    state.last_counts = counts.copy()
    state.last_delta = np.asarray(delta, np.int64).copy()
    state.position = np.mod(state.position + delta, cpr)
    phase, n = align.phase, align.n
    n_dir = c.align_direction_samples
    # the output of this sample, from the phase as it stands
    steps = np.where(
        phase == PHASE_SWEEP,
        n,
        np.where(
            phase == PHASE_MOVE,
            np.minimum(n, n_dir),
            np.where(phase == PHASE_FAILED_AT_TEST, n_dir, 0),
        ),
    )
    which = np.where((phase == PHASE_MOVE) | (phase == PHASE_FAILED_AT_TEST), 1, 0)
    status = np.where(
        (phase == PHASE_FAILED_AT_ZERO) | (phase == PHASE_FAILED_AT_TEST),
        ALIGN_FAILED,
        np.where(phase == PHASE_DONE, ALIGN_DONE, ALIGN_RUNNING),
    )
    still = delta == 0
    # the sweep: on to the settle after its last sample
    sweep = phase == PHASE_SWEEP
    sweep_end = sweep & (n + 1 >= c.align_sweep_samples)
    # at rest: counted in the settle, and in the test move once the vector stopped
    counting = (phase == PHASE_SETTLE) | ((phase == PHASE_MOVE) & (n >= n_dir))
    rest = np.where(counting, np.where(still, align.rest + 1, 0), align.rest)
    at_rest = counting & (rest >= c.align_rest_samples)
    settled = (phase == PHASE_SETTLE) & at_rest
    settle_timeout = (phase == PHASE_SETTLE) & ~at_rest & (n + 1 >= c.align_timeout_samples)
    tested = (phase == PHASE_MOVE) & at_rest
    moved = _signed_mod(state.position - align.mark, cpr)
    forward = 2 * moved >= c.align_direction_counts
    move_timeout = (phase == PHASE_MOVE) & ~at_rest & (n + 1 >= n_dir + c.align_timeout_samples)
    # the offset that makes the rest position read electric zero
    state.offset = np.where(settled, np.mod(-state.position, cpr), state.offset)
    align.mark = np.where(settled, state.position, align.mark)
    done = tested & forward
    wrong_way = tested & ~forward
    fault = np.asarray(state.fault, np.uint8)
    fault = np.where(settle_timeout | move_timeout, fault | FAULT_ALIGNMENT, fault)
    fault = np.where(wrong_way, fault | FAULT_DIRECTION, fault)
    state.fault = np.where(done, 0, fault).astype(np.uint8)
    integ_name = "integrator_v" if hasattr(state, "integrator_v") else "integrator_q"
    integ = getattr(state, integ_name)
    setattr(state, integ_name, np.where(done, np.zeros_like(integ), integ))
    state.stuck = np.where(done, 0, state.stuck)
    new_phase = np.select(
        [sweep_end, settled, done, wrong_way | move_timeout, settle_timeout],
        [PHASE_SETTLE, PHASE_MOVE, PHASE_DONE, PHASE_FAILED_AT_TEST, PHASE_FAILED_AT_ZERO],
        phase,
    )
    changed = new_phase != phase
    align.n = np.where(changed, 0, np.where(status == ALIGN_RUNNING, n + 1, n))
    align.rest = np.where(changed, 0, rest)
    align.phase = new_phase
    status = np.where(done, ALIGN_DONE, np.where(new_phase >= PHASE_FAILED_AT_ZERO,
                                                  ALIGN_FAILED, status))  # fmt: skip
    return status, steps, which


def align_output_f32(controller, steps: np.ndarray, which: np.ndarray):
    """The alignment's (V_x, V_y) in float32: the amplifier limit along ``steps`` times the
    sweep's (``which`` 0) or the direction test's (``which`` 1) angle step."""
    step = np.where(which == 1, controller.align_direction_step_rad, controller.align_step_rad)
    s, c = sincos_core_f32(F32(steps) * step.astype(F32))
    amp = F32(controller.v_limit_v)
    return amp * c, amp * s


def direction_counts(counts_per_rev: int, gear_ratio: int) -> int:
    """The shaft counts of a quarter electric turn, CPR/(4k), rounded."""
    return max(round(counts_per_rev / (4 * gear_ratio)), 1)


QUARTER_TURN_RAD = math.pi / 2


def alignment_defines() -> dict[str, int]:
    """The status and phase numbers by the C name they get (``PAD_`` + key)."""
    names = ("ALIGN_RUNNING", "ALIGN_DONE", "ALIGN_FAILED", "PHASE_DONE", "PHASE_SWEEP",
             "PHASE_SETTLE", "PHASE_MOVE", "PHASE_FAILED_AT_ZERO", "PHASE_FAILED_AT_TEST")  # fmt: skip
    return {(n if n.startswith("ALIGN") else "ALIGN_" + n): globals()[n] for n in names}
