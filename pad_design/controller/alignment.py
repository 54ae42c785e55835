"""The alignment: the encoder's electric offset found with the rotor at rest, and the
counter's direction checked, as a per-sample state machine (the firmware's
``pad_ctrl_align_step``, float and fixed point, mirrors it line for line).

An incremental encoder powers up anywhere, so α = kθ needs an offset. The voltage
vector, at the amplifier limit, first turns ``align_turns`` electric turns in open loop
(the PAD runs synchronous there, whatever its start) and stops at electric angle 0.
The rotor then swings about the vector (a lightly damped detent: with a lever's inertia
it rings for about a second), so the offset is read only once the counter has not moved
for ``align_rest_s`` (``PHASE_SETTLE``; ``align_timeout_s`` without rest raises
``FAULT_ALIGNMENT``). Then the vector turns a quarter of an electric turn
forward (``PHASE_MOVE``) and, at rest again, the counter must have moved forward by at
least half of the CPR/(4k) counts that turn is: otherwise the encoder is wired the other
way (or does not count) and ``FAULT_DIRECTION`` latches. On success the
fault word, the integrator and the stuck count are cleared and the loop may close.

A load torque τ holds the rotor behind the vector by e₁ = asin(τ / (k N ρ V)) electric
(the detent: up to 53° under the paper's lever at the amplifier limit), which a single rest
position cannot tell from the offset. So the rest is read twice (``PHASE_SETTLE`` at
V_limit, ``PHASE_SETTLE_LOW`` at r·V_limit, r = ``ALIGN_LOW_RATIO``): with d the
electric angle the rotor fell back by, sin(e₁ + d) = sin(e₁)/r gives, exactly,

    tan e₁ = sin d / (1/r − cos d),

and the offset is read at the rotor, e₁ behind the vector (:func:`load_angle_counts_f32`,
``pad_design.controller.fixed_step.load_angle_counts_q``: a CORDIC arctangent).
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
    "PHASE_DONE",
    "PHASE_FAILED_AT_TEST",
    "PHASE_FAILED_AT_ZERO",
    "PHASE_MOVE",
    "PHASE_SETTLE",
    "PHASE_SETTLE_LOW",
    "PHASE_SWEEP",
    "AlignmentState",
    "align_logic",
    "align_output_f32",
    "alignment_defines",
    "atan_f32",
    "cordic_atan2_turns",
    "direction_counts",
    "load_angle_counts_f32",
]

#: what an alignment step returns
ALIGN_RUNNING, ALIGN_DONE, ALIGN_FAILED = 0, 1, 2
#: the phases (``AlignmentState.phase``)
PHASE_DONE, PHASE_SWEEP, PHASE_SETTLE, PHASE_MOVE = 0, 1, 2, 3
#: failed, holding the vector at electric 0 / at the test angle
PHASE_FAILED_AT_ZERO, PHASE_FAILED_AT_TEST = 4, 5
#: the second rest, at ALIGN_LOW_RATIO of the limit
PHASE_SETTLE_LOW = 6
#: the second rest's voltage, a fraction of the limit: low enough that the load angle
#: grows measurably, high enough that the detent still carries the rated load
#: (k N ρ · 0.85 · 50 V = 15.7 mN·m on the preset, above its 15)
ALIGN_LOW_RATIO = 0.85
#: the CORDIC arctangent's iterations (its last angle 2^-23 rad: below a count)
CORDIC_STEPS = 24
#: atan(2^-i) as binary angles (2^32 = one turn), the CORDIC's table
ATAN_TURNS_Q32 = tuple(
    round(math.atan(2.0**-i) / (2 * math.pi) * 2**32) for i in range(CORDIC_STEPS)
)
#: Cephes single-precision atanf: the range reduction's bounds and the polynomial
ATAN_F32_CONSTANTS = {
    "PAD_TAN_3PI_8": F32(2.414213562373095),
    "PAD_TAN_PI_8": F32(0.4142135623730950),
    "PAD_PIO2_F": F32(math.pi / 2),
    "PAD_PIO4_F": F32(math.pi / 4),
    "PAD_AT1": F32(8.05374449538e-2),
    "PAD_AT2": F32(1.38776856032e-1),
    "PAD_AT3": F32(1.99777106478e-1),
    "PAD_AT4": F32(3.33329491539e-1),
}


@dataclass
class AlignmentState:
    """A batch of alignments (int64 arrays of shape ``(batch,)``): the phase, the samples
    in it, the samples at rest, the position (counts) of the first rest, and the base: the
    vector turns about the electric angle of ``base`` counts (0 from power-up; the fault
    reaction's hold position for a re-alignment)."""

    phase: np.ndarray
    n: np.ndarray
    rest: np.ndarray
    mark: np.ndarray
    base: np.ndarray

    @classmethod
    def start(cls, batch: int) -> AlignmentState:
        """A fresh alignment for ``batch`` controllers (the sweep's first sample next)."""
        zeros = np.zeros(batch, np.int64)
        return cls(np.full(batch, PHASE_SWEEP, np.int64), zeros.copy(), zeros.copy(),
                   zeros.copy(), zeros)  # fmt: skip

    @classmethod
    def from_hold(cls, state) -> AlignmentState:
        """A re-alignment after a fault (``pad_ctrl_align_from_hold``): the rotor sits in
        the fault reaction's detent, so there is no sweep; the rests are read with the
        vector where the hold left it (``state.hold``), and a load stays held."""
        hold = np.asarray(state.hold, np.int64)
        zeros = np.zeros(hold.shape, np.int64)
        return cls(np.full(hold.shape, PHASE_SETTLE, np.int64), zeros.copy(), zeros.copy(),
                   zeros, hold.copy())  # fmt: skip


def _signed_mod(x: np.ndarray, cpr: int) -> np.ndarray:
    """x modulo CPR into [−CPR/2, CPR/2)."""
    return np.mod(x + cpr // 2, cpr) - cpr // 2


def atan_f32(t: np.ndarray) -> np.ndarray:
    """arctan(t) for t ≥ 0 in float32 (Cephes atanf), as ``pad_atanf`` computes it."""
    c = ATAN_F32_CONSTANTS
    t = np.asarray(t, F32)
    big, mid = t > c["PAD_TAN_3PI_8"], t > c["PAD_TAN_PI_8"]
    safe = np.where(big, t, F32(1.0))
    x = np.where(big, F32(-1.0) / safe, np.where(mid, (t - F32(1.0)) / (t + F32(1.0)), t))
    y0 = np.where(big, c["PAD_PIO2_F"], np.where(mid, c["PAD_PIO4_F"], F32(0.0)))
    z = x * x
    poly = (((c["PAD_AT1"] * z - c["PAD_AT2"]) * z + c["PAD_AT3"]) * z - c["PAD_AT4"]) * z * x
    return y0 + (poly + x)


def load_angle_counts_f32(controller, d_counts: np.ndarray) -> np.ndarray:
    """The load angle e₁ in shaft counts from the fall-back ``d_counts`` (float32 step):
    tan e₁ = sin d / (1/r − cos d), rounded half up to a count."""
    c = controller.constants
    k = controller.gear_ratio
    d = np.asarray(d_counts, np.int64)
    s, co = sincos_core_f32(F32(d * k) * c["angle_scale"])
    den = controller.align_inv_ratio_f32 - co  # > 0: 1/r > 1
    e1 = atan_f32(np.abs(s) / den)
    e1 = np.where(s < 0, -e1, e1)
    counts = e1 * controller.align_counts_per_electric_rad_f32
    return np.floor(counts + F32(0.5)).astype(np.int64)


def _floor_shift(v, s: int):
    return np.asarray(v, np.int64) >> s


def cordic_atan2_turns(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """atan2(y, x) for x > 0 as a signed binary angle (2^32 = one turn), by CORDIC in
    integers (``pad_q_atan2_turns``): x, y int64, |x|, |y| < 2^32."""
    x, y = np.asarray(x, np.int64), np.asarray(y, np.int64)
    ang = np.zeros(np.broadcast(x, y).shape, np.int64)
    for i, a in enumerate(ATAN_TURNS_Q32):
        xs, ys = _floor_shift(x, i), _floor_shift(y, i)
        up = y >= 0
        x, y = np.where(up, x + ys, x - ys), np.where(up, y - xs, y + xs)
        ang = np.where(up, ang + a, ang - a)
    return ang


def align_logic(controller, state, align: AlignmentState, counts: np.ndarray, load_angle):
    """One alignment sample's integer logic, shared by the float and the fixed-point step.

    Updates ``state`` (a :class:`~.speed_controller.ControllerState` or
    :class:`~.fixed_step.FixedPointState`: the counter, the tracked position, and at the
    end the offset, the fault word, the integrator and the stuck count) and ``align`` in
    place; ``load_angle`` (:func:`load_angle_counts_f32`, or the fixed-point step's
    ``load_angle_counts_q``) turns the second rest's fall-back into the load angle.
    Returns (status, angle steps, which step, low): the output's electric angle is
    ``steps`` times the sweep's step (``which`` 0) or the direction test's (``which`` 1),
    at ALIGN_LOW_RATIO of the limit where ``low``.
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
    settling = (phase == PHASE_SETTLE) | (phase == PHASE_SETTLE_LOW)
    counting = settling | ((phase == PHASE_MOVE) & (n >= n_dir))
    rest = np.where(counting, np.where(still, align.rest + 1, 0), align.rest)
    at_rest = counting & (rest >= c.align_rest_samples)
    settled = (phase == PHASE_SETTLE) & at_rest
    settled_low = (phase == PHASE_SETTLE_LOW) & at_rest
    settle_timeout = settling & ~at_rest & (n + 1 >= c.align_timeout_samples)
    tested = (phase == PHASE_MOVE) & at_rest
    moved = _signed_mod(state.position - align.mark, cpr)
    forward = 2 * moved >= c.align_direction_counts
    move_timeout = (phase == PHASE_MOVE) & ~at_rest & (n + 1 >= n_dir + c.align_timeout_samples)
    # the first rest is marked; at the second the rotor's angle, the load angle e1 behind
    # the vector, is read as electric zero
    align.mark = np.where(settled, state.position, align.mark)
    e1 = load_angle(c, _signed_mod(align.mark - state.position, cpr))
    offset = np.mod(align.base - align.mark - e1, cpr)
    state.offset = np.where(settled_low, offset, state.offset)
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
    state.stall = np.where(done, 0, state.stall)
    new_phase = np.select(
        [sweep_end, settled, settled_low, done, wrong_way | move_timeout, settle_timeout],
        [PHASE_SETTLE, PHASE_SETTLE_LOW, PHASE_MOVE, PHASE_DONE, PHASE_FAILED_AT_TEST,
         PHASE_FAILED_AT_ZERO],
        phase,
    )  # fmt: skip
    changed = new_phase != phase
    align.n = np.where(changed, 0, np.where(status == ALIGN_RUNNING, n + 1, n))
    align.rest = np.where(changed, 0, rest)
    align.phase = new_phase
    failed = (new_phase == PHASE_FAILED_AT_ZERO) | (new_phase == PHASE_FAILED_AT_TEST)
    status = np.where(done, ALIGN_DONE, np.where(failed, ALIGN_FAILED, status))
    return status, steps, which, phase == PHASE_SETTLE_LOW


def align_output_f32(controller, steps, which, low, base):
    """The alignment's (V_x, V_y) in float32: the amplifier limit (or ALIGN_LOW_RATIO of
    it where ``low``) along the electric angle of ``base`` counts plus ``steps`` times the
    sweep's (``which`` 0) or the direction test's (``which`` 1) angle step."""
    c = controller.constants
    cpr, k = controller.counts_per_rev, controller.gear_ratio
    e_counts = ((np.asarray(base, np.int64) % cpr) * k) % cpr
    start = F32(e_counts) * c["angle_scale"] + c["angle_offset"]
    step = np.where(which == 1, controller.align_direction_step_rad, controller.align_step_rad)
    s, c = sincos_core_f32(start + F32(steps) * step.astype(F32))
    amp = np.where(low, controller.align_low_v_f32, F32(controller.v_limit_v))
    return amp * c, amp * s


def direction_counts(counts_per_rev: int, gear_ratio: int) -> int:
    """The shaft counts of a quarter electric turn, CPR/(4k), rounded."""
    return max(round(counts_per_rev / (4 * gear_ratio)), 1)


QUARTER_TURN_RAD = math.pi / 2


def alignment_defines() -> dict[str, int]:
    """The status and phase numbers by the C name they get (``PAD_`` + key)."""
    names = ("ALIGN_RUNNING", "ALIGN_DONE", "ALIGN_FAILED", "PHASE_DONE", "PHASE_SWEEP",
             "PHASE_SETTLE", "PHASE_MOVE", "PHASE_FAILED_AT_ZERO", "PHASE_FAILED_AT_TEST",
             "PHASE_SETTLE_LOW")  # fmt: skip
    return {(n if n.startswith("ALIGN") else "ALIGN_" + n): globals()[n] for n in names}
