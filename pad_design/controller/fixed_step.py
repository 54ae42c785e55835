"""The controller step in exact integer arithmetic (:class:`FixedPointController`).

Q-format voltages and gains, an exact electric angle in half counts, and a Q30
sine/cosine from the same polynomial as :func:`pad_design.controller.float_step.sincos_f32`;
the generated fixed-point C controller mirrors it operation for operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pad_design.controller.alignment import cordic_atan2_turns
from pad_design.controller.float_step import (
    DELTA_UNKNOWN,
    SINCOS_F32_CONSTANTS,
    clear_fault,
    count_delta,
    fault_f32,
    hold_update,
    ramp_hold,
    stop_turning,
)
from pad_design.qformat import (
    DEFAULT_MAX_QUANTISATION_ERROR,
    INT32_MAX,
    INT32_MIN,
    round_half_away,
)

#: a :class:`pad_design.controller.SpeedController` (not imported: speed_controller
#: imports this module, never the reverse)
SpeedController = Any

__all__ = [
    "FixedPointController",
    "FixedPointState",
    "round_shift",
    "sincos_q30",
    "sincos_q30_constants",
]

# Fixed point
# ============================================================================

#: Q format of sin/cos and the reduced angle (1.0 = 2^30 fits int32)
SINCOS_Q_BITS = 30
#: Q format of the 2π constant that turns a binary angle into radians
TWO_PI_Q_BITS = 28

#: C name stem -> value of the fixed-point sine/cosine constants (the sincos_f32 polynomial)
_SINCOS_Q_SOURCES = {
    "PAD_Q30_S1": SINCOS_F32_CONSTANTS["PAD_S1"],
    "PAD_Q30_S2": SINCOS_F32_CONSTANTS["PAD_S2"],
    "PAD_Q30_S3": SINCOS_F32_CONSTANTS["PAD_S3"],
    "PAD_Q30_C1": SINCOS_F32_CONSTANTS["PAD_C1"],
    "PAD_Q30_C2": SINCOS_F32_CONSTANTS["PAD_C2"],
    "PAD_Q30_C3": SINCOS_F32_CONSTANTS["PAD_C3"],
}


def sincos_q30_constants() -> dict[str, int]:
    """Integer constants of :func:`sincos_q30`, by C name.

    The Cephes coefficients of :func:`sincos_f32` in Q30 and 2π in Q28, rounded
    by :func:`pad_design.qformat.quantise` (half away from zero).
    """
    from pad_design.qformat import quantise

    out = {
        name: quantise(name, float(v), SINCOS_Q_BITS).integer
        for name, v in _SINCOS_Q_SOURCES.items()
    }
    out["PAD_Q28_TWO_PI"] = quantise("PAD_Q28_TWO_PI", 2.0 * math.pi, TWO_PI_Q_BITS).integer
    return out


def load_angle_counts_q(controller, d_counts: np.ndarray) -> np.ndarray:
    """The load angle e₁ in shaft counts from ``d_counts`` (fixed-point step): the Q30
    sine and cosine of d, the CORDIC arctangent, and turns·CPR/(k·2^32) rounded half up."""
    cpr, k = controller.counts_per_rev, controller.gear_ratio
    d = np.asarray(d_counts, np.int64)
    half = 2 * np.mod(np.mod(d, cpr) * k, cpr)  # half counts of 2π/(2 CPR), from 0
    turns = ((np.mod(half, 2 * cpr) << 32) + cpr) // (2 * cpr) & 0xFFFFFFFF
    s, co = sincos_q30(turns)
    e1 = cordic_atan2_turns(s, controller.align_inv_ratio_q30 - co)
    num = e1 * cpr
    den = k << 32
    return (2 * num + den) // (2 * den)


def round_shift(x: np.ndarray, shift: int) -> np.ndarray:
    """``floor((x + 2^(shift−1)) / 2^shift)``: divide by 2^shift, rounding half up.

    The one rounding rule of the fixed-point step (int64 in, int64 out).
    """
    x = np.asarray(x, np.int64)
    return (x + (np.int64(1) << np.int64(shift - 1))) >> np.int64(shift)


def _round_shift0(x: np.ndarray, r: np.ndarray, shift: int) -> np.ndarray:
    """``round_shift(x·r, shift)``, and ``x·r`` itself for a shift of 0."""
    return x * r if shift == 0 else round_shift(x * r, shift)


def _sat32(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, INT32_MIN), INT32_MAX)


def sincos_q30(turns_q32: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine in Q30 of a binary angle (uint32: 2^32 = one turn), int64 arrays.

    The quadrant is ``q = floor(4·turns + ½)`` (as :func:`sincos_f32`), read
    from the top two bits of ``turns + 2^29``; the rest is the reduced angle
    ``r ∈ [−π/4, π/4)``, converted to Q30 radians with 2π in Q28. Sine and
    cosine of r are the Cephes polynomials of :func:`sincos_f32`, evaluated in
    Q30 in the same order, every product rounded by :func:`round_shift`. The
    result is within 1.3·10⁻⁸ of the true sine and cosine (polynomial error
    5.6·10⁻⁹ plus eight roundings of 2⁻³¹).
    """
    k = sincos_q30_constants()
    qb = SINCOS_Q_BITS
    u = (np.asarray(turns_q32, np.int64) + (1 << 29)) & 0xFFFFFFFF
    quadrant = u >> 30
    r_q32 = (u & 0x3FFFFFFF) - (1 << 29)  # [-2^29, 2^29): 1/8 turn = π/4
    r = round_shift(r_q32 * k["PAD_Q28_TWO_PI"], 32 + TWO_PI_Q_BITS - qb)
    z = round_shift(r * r, qb)
    t = round_shift(k["PAD_Q30_S3"] * z, qb) + k["PAD_Q30_S2"]
    t = round_shift(t * z, qb) + k["PAD_Q30_S1"]
    t = round_shift(t * z, qb)
    s = round_shift(t * r, qb) + r
    t = round_shift(k["PAD_Q30_C3"] * z, qb) + k["PAD_Q30_C2"]
    t = round_shift(t * z, qb) + k["PAD_Q30_C1"]
    t = round_shift(t * z, qb)
    t = round_shift(t * z, qb)
    c = t - round_shift(z, 1) + (1 << qb)
    sin = np.where(quadrant == 0, s, np.where(quadrant == 1, c, np.where(quadrant == 2, -s, -c)))
    cos = np.where(quadrant == 0, c, np.where(quadrant == 1, -s, np.where(quadrant == 2, -c, s)))
    return sin, cos


@dataclass
class FixedPointState:
    """Mutable state of a batch of fixed-point controllers (int64 arrays of shape ``(batch,)``).

    ``integrator_q`` is the integrator I in Q\\ *N* volts (always within int32).
    """

    integrator_q: np.ndarray
    last_counts: np.ndarray
    position: np.ndarray
    offset: np.ndarray
    fault: np.ndarray
    hold: np.ndarray
    hold_frac: np.ndarray
    hold_rate: np.ndarray
    stuck: np.ndarray
    stall: np.ndarray
    last_delta: np.ndarray

    def clear_fault(self) -> None:
        """Clear the faults as ``pad_ctrl_q_clear_fault`` does
        (:func:`~.float_step.clear_fault`)."""
        moving = stop_turning(self.fault, self.hold_rate)  # refused: the stop turns
        self.fault = clear_fault(self.fault, self.hold_rate)
        self.stuck = np.where(moving, self.stuck, 0)
        self.stall = np.where(moving, self.stall, 0)


@dataclass(frozen=True)
class FixedPointController:
    """The controller step of :class:`SpeedController` in exact integer arithmetic.

    Build it with :meth:`SpeedController.fixed_point`. Number formats (N = ``q_bits``):

    ========================  ==============================  ====================
    quantity                  format                          stored as
    ========================  ==============================  ====================
    counts, count difference  integer counts                  uint32 / int32
    Ω_ref, Ω_meas, e          Q\\ *N*  rad/s                   int32 (e saturated)
    Ki·T_s, Kp                Q\\ *N*  V·s/rad                 int32 constants
    I, V_q, V_d, V_x, V_y     Q\\ *N*  V                       int32
    limits                    Q\\ *N*  V                       int32 constants
    speed scale               Q\\ *N*  rad/s per count         int32 constant
    electric angle            binary angle, 2^32 = 1 turn     uint32
    reduced angle, sin, cos   Q30                             int32
    2π                        Q28                             int32 constant
    ========================  ==============================  ====================

    Products are formed in int64 and brought back by :func:`round_shift`
    (round half up); sums are int64, then saturated or clamped to int32.

    The step (the float step's stages, same order):

    1. ``delta`` = the counter's increment (its width and modulus, times the
       direction), a fault latched when ``|delta|`` exceeds the plausible limit
       (then every output is 0 and I holds),
       ``e = sat32(Ω_ref − delta·SPEED_SCALE)`` (the product is already Q\\ *N*);
    2. ``p = sat32(rs(Kp·e, N))``, ``I ← clamp(I + rs(Ki·T_s·e, N), lo, hi)``
       with ``lo = max(−V_q,lim − p, INT32_MIN)``, ``hi = min(V_q,lim − p, INT32_MAX)``
       (clamping anti-windup), then ``I ← clamp(I, ±V_q,lim)`` (the integrator bounded),
       ``V_q = clamp(p + I, ±V_q,lim)``;
    3. the tracked position ``θ ← (θ + delta) mod CPR`` and the electric angle exactly,
       in half counts of 2π/(2·CPR), with the alignment offset o:
       ``a = 2·((θ + o mod CPR)·k mod CPR) + k + clamp(delta·k·(2d + 1), ±CPR)``, which is
       α = kθ at the middle of the count plus the advance Ω_meas·k·(d + ½)·T_s
       clamped to ±π (the advance term is 0 without angle compensation); then the binary angle
       ``round((a mod 2CPR)·2^32 / 2CPR)``;
    4. :func:`sincos_q30`, ``V_x = rs(cos·V_d − sin·V_q, 30)``,
       ``V_y = rs(sin·V_d + cos·V_q, 30)``, each clamped to ±V_lim; with a V_d schedule,
       V_d is :meth:`vd_schedule_q` of (delta, V_q), the float step's bilinear table in
       Q\\ *N* with its fractions as shifts.

    It differs from the float step by the quantisation of the constants
    (≤ ½ LSB each), the roundings (≤ ½ LSB per rounded product), the float
    step's own float32 rounding, and, far outside the operating range, the
    saturation of e at ±2^(31−N) rad/s and of p and I at the int32 range.

    Attributes
    ----------
    controller
        The float controller it parameterises.
    q_bits
        N: the Q format of voltages, gains and speeds.
    ints
        The integer constants by :attr:`SpeedController.constants` key
        (``ki_ts``, ``kp``, ``vd``, ``vq_limit``, ``v_limit``, ``speed_scale``, ...).
    vd_table_q
        The V_d schedule's table in Q\\ *N* (int64, speed-major), empty without one.
    """

    controller: SpeedController
    q_bits: int
    ints: dict[str, int] = field(repr=False)
    vd_table_q: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)

    @classmethod
    def from_controller(
        cls,
        controller: SpeedController,
        q_bits: int,
        max_rel_error: float = DEFAULT_MAX_QUANTISATION_ERROR,
    ) -> FixedPointController:
        """See :meth:`SpeedController.fixed_point`."""
        from pad_design.errors import InputError
        from pad_design.qformat import quantised_constants

        cpr, k, d = controller.counts_per_rev, controller.gear_ratio, controller.delay_samples
        if not (1 <= cpr < 2**30 and cpr * k < 2**32 and k * (2 * d + 1) < 2**31):
            raise InputError(
                f"counts_per_rev = {cpr}, gear_ratio = {k}, delay = {d}: the fixed-point step "
                "needs CPR < 2^30, CPR*k < 2^32 and k*(2*delay + 1) < 2^31"
            )
        q = quantised_constants(controller, q_bits, max_rel_error)
        table = np.zeros(0, np.int64)
        sch = controller.vd_schedule
        if sch is not None:
            shift = int(q_bits) + int(math.log2(sch.vq_step_v))
            if not 1 <= shift <= 40:
                raise InputError(
                    f"V_d schedule: a V_q step of {sch.vq_step_v:g} V is 2^{shift} LSB in "
                    f"Q{q_bits}; the fixed-point step needs 2^1 … 2^40"
                )
            table = round_half_away(sch.flat_f32().astype(np.float64) * 2.0**q_bits)
            table = table.astype(np.int64)
            if np.any(np.abs(table) > INT32_MAX):
                raise InputError(f"V_d schedule: the table overflows Q{q_bits} (int32)")
        return cls(controller, int(q_bits), {key: v.integer for key, v in q.items()}, table)

    @property
    def vq_shift(self) -> int:
        """log2 of the schedule's V_q step in LSB of Q\\ *N* (N + log2 step)."""
        return self.q_bits + int(math.log2(self.controller.vd_schedule.vq_step_v))

    def vd_schedule_q(self, delta: np.ndarray, v_q: np.ndarray) -> np.ndarray:
        """V_d in Q\\ *N* from the schedule at (|delta|, |V_q|): bilinear, the fractions
        r/2^s brought back by :func:`round_shift` (the float step's table and grid)."""
        sch = self.controller.vd_schedule
        n_s, n_q = sch.shape
        t = self.vd_table_q
        s, sq = sch.speed_shift, self.vq_shift
        a = np.abs(np.asarray(delta, np.int64))
        i_s = np.minimum(a >> s, n_s - 2)
        r_s = np.minimum(a - (i_s << s), np.int64(1) << s)
        b = np.abs(np.asarray(v_q, np.int64))
        i_q = np.minimum(b >> sq, n_q - 2)
        r_q = np.minimum(b - (i_q << sq), np.int64(1) << sq)
        base = i_s * n_q + i_q
        lo = t[base] + round_shift((t[base + 1] - t[base]) * r_q, sq)
        hi = t[base + n_q] + round_shift((t[base + n_q + 1] - t[base + n_q]) * r_q, sq)
        return lo + (_round_shift0(hi - lo, r_s, s))

    @property
    def lsb(self) -> float:
        """The value of one LSB of Q\\ *N*, 2^−N."""
        return 2.0**-self.q_bits

    def to_q(self, x: np.ndarray | float) -> np.ndarray:
        """Round values to Q\\ *N* integers (half away from zero), saturated to int32; NaN
        gives the most negative (as the core's ``pad_core_to_q``): the step's reference
        fault."""
        y = np.asarray(x, np.float64) * 2.0**self.q_bits
        y = np.clip(np.where(np.isnan(y), -np.inf, y), INT32_MIN - 1.0, INT32_MAX + 1.0)
        return _sat32(round_half_away(y).astype(np.int64))

    def init_state(
        self,
        batch: int = 1,
        counts: np.ndarray | int = 0,
        integrator_q: np.ndarray | int = 0,
        position: np.ndarray | int | None = None,
        offset: np.ndarray | int = 0,
    ) -> FixedPointState:
        """A fresh state: ``batch`` controllers, the counter at ``counts``, integrator in Q\\ *N*
        (position, offset and fault as :meth:`SpeedController.init_state`)."""
        counts = np.broadcast_to(np.asarray(counts, np.int64), (batch,)).copy()
        pos = counts if position is None else np.asarray(position, np.int64)
        cpr = self.controller.counts_per_rev
        return FixedPointState(
            integrator_q=np.broadcast_to(np.asarray(integrator_q, np.int64), (batch,)).copy(),
            last_counts=counts,
            position=np.broadcast_to(np.mod(pos, cpr), (batch,)).copy(),
            offset=np.broadcast_to(np.asarray(offset, np.int64), (batch,)).copy(),
            fault=np.zeros(batch, np.uint8),
            hold=np.zeros(batch, np.int64),
            hold_frac=np.zeros(batch, np.int64),
            hold_rate=np.zeros(batch, np.int64),
            stuck=np.zeros(batch, np.int64),
            stall=np.zeros(batch, np.int64),
            last_delta=np.full(batch, DELTA_UNKNOWN, np.int64),
        )

    def angle_turns_q32(self, counts: np.ndarray, delta: np.ndarray | None) -> np.ndarray:
        """Step 3: the output angle as a binary angle (2^32 = one electric turn), exact
        (``delta`` None: without the delay's advance, as the fault's hold)."""
        c = self.controller
        cpr, k = c.counts_per_rev, c.gear_ratio
        m = np.mod(np.asarray(counts, np.int64), cpr)
        half_counts = 2 * ((m * k) % cpr) + k  # + half a count: the middle of the count
        if c.angle_compensation and delta is not None:
            adv = np.asarray(delta, np.int64) * (k * (2 * c.delay_samples + 1))
            half_counts = half_counts + np.minimum(np.maximum(adv, -cpr), cpr)
        a = np.mod(half_counts, 2 * cpr)
        return ((a << 32) + cpr) // (2 * cpr) & 0xFFFFFFFF

    def align_step(self, state: FixedPointState, align, counts: np.ndarray):
        """One alignment sample in Q\\ *N* (as :meth:`SpeedController.align_step`): returns
        (V_x, V_y) in Q\\ *N* and the status."""
        from pad_design.controller.alignment import align_logic

        c = self.controller
        status, steps, which, low = align_logic(c, state, align, counts, load_angle_counts_q)
        step = np.where(which == 1, c.align_direction_step_turns, c.align_step_turns)
        start = self.angle_turns_q32(align.base, None)
        s, co = sincos_q30((start + np.asarray(steps, np.int64) * step) & 0xFFFFFFFF)
        vlim = np.where(low, self.align_low_v_q, self.ints["v_limit"])
        return (
            round_shift(co * vlim, SINCOS_Q_BITS),
            round_shift(s * vlim, SINCOS_Q_BITS),
            status,
        )

    @property
    def align_low_v_q(self) -> int:
        """The alignment's second rest voltage in Q\\ *N*, rounded half away from zero."""
        from pad_design.controller.alignment import ALIGN_LOW_RATIO

        v = ALIGN_LOW_RATIO * self.controller.v_limit_v * 2.0**self.q_bits
        return int(round_half_away(np.float64(v)))

    def alignment_output(self, n: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """The alignment's (V_x, V_y) in Q\\ *N* at sample ``n`` (as the float step's)."""
        c = self.controller
        n = np.asarray(n, np.int64)
        turns = np.where(n < c.align_sweep_samples, (n * c.align_step_turns) & 0xFFFFFFFF, 0)
        s, co = sincos_q30(turns)
        vlim = self.ints["v_limit"]
        return round_shift(co * vlim, SINCOS_Q_BITS), round_shift(s * vlim, SINCOS_Q_BITS)

    def step(
        self, state: FixedPointState, counts: np.ndarray, omega_ref_q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control period: counts and Ω_ref (Q\\ *N* rad/s) in; (V_x, V_y, V_q) in Q\\ *N* V.

        Parameters
        ----------
        state
            Controller state, updated in place.
        counts
            Encoder position (counts since power-up, any integer) per batch member.
        omega_ref_q
            Shaft speed reference in Q\\ *N* rad/s (int32 range).

        Returns
        -------
        v_x_q, v_y_q, v_q_q : numpy.ndarray
            int64 arrays holding int32 values.
        """
        n, i, c = self.q_bits, self.ints, self.controller
        lim, vlim = i["vq_limit"], i["v_limit"]
        # 1. the count increment (the counter's width/modulus, direction), the faults (as
        #    the float step's; the reference's: a saturated Q value), the tracked position
        counts = np.asarray(counts, np.int64)
        ref_q = np.asarray(omega_ref_q, np.int64)
        delta = count_delta(
            state.last_counts, counts, c.counter_bits, c.counter_modulus, c.encoder_direction
        )
        state.last_counts = counts.copy()
        fault_new, state.stuck, state.stall = fault_f32(
            state.fault, state.stuck, state.stall, state.integrator_q, delta, state.last_delta,
            ref_q, c.max_delta, c.max_delta_change, i["stuck_vq"], i["stuck_ref_min"],
            c.stuck_samples, c.stall_samples, ref_bad=(ref_q <= INT32_MIN) | (ref_q >= INT32_MAX),
        )  # fmt: skip
        prev_delta = state.last_delta
        state.last_delta = delta.copy()
        cpr = c.counts_per_rev
        state.hold, state.hold_frac, state.hold_rate = hold_update(
            state.fault, fault_new, state.position, state.offset, prev_delta, state.hold,
            state.hold_frac, state.hold_rate, cpr, c.max_delta, c.stop_decel_q16,
        )  # fmt: skip
        state.fault = fault_new
        state.position = np.mod(state.position + delta, cpr)
        # a reference fault: the loop stays closed on the stop's ramp (as the float step)
        ramp, state.hold, state.hold_frac = ramp_hold(
            fault_new, state.position, state.offset, state.hold, state.hold_frac, cpr
        )
        fault = (fault_new != 0) & ~ramp
        delta = np.where(fault, 0, delta)
        ref = np.where(ramp, round_shift(state.hold_rate * i["speed_scale"], 16), ref_q)
        ref = np.where(fault, 0, np.minimum(np.maximum(ref, -i["ref_max"]), i["ref_max"]))
        # while the loop runs, hold_rate keeps the reference's rate (a reference fault's
        # stop starts there): ref·2^16 / speed_scale, truncated as C's division
        run_rate = np.sign(ref) * ((np.abs(ref) << 16) // i["speed_scale"])
        state.hold_rate = np.where(fault | ramp, state.hold_rate, run_rate)
        err = _sat32(ref - delta * i["speed_scale"])
        # 2. speed law with clamping anti-windup, the integrator bounded by the limit
        p = _sat32(round_shift(i["kp"] * err, n))
        integ = state.integrator_q + round_shift(i["ki_ts"] * err, n)
        lo = np.maximum(-lim - p, INT32_MIN)
        hi = np.minimum(lim - p, INT32_MAX)
        integ = np.minimum(np.maximum(np.minimum(np.maximum(integ, lo), hi), -lim), lim)
        state.integrator_q = np.where(fault, state.integrator_q, integ)
        v_q = np.minimum(np.maximum(p + state.integrator_q, -lim), lim)
        # 3.-4. exact electric angle, sin/cos in Q30, transform (12), limit
        s, co = sincos_q30(self.angle_turns_q32(state.position + state.offset, delta))
        v_d = i["vd"] if c.vd_schedule is None else self.vd_schedule_q(delta, v_q)
        v_x = round_shift(co * v_d - s * v_q, SINCOS_Q_BITS)
        v_y = round_shift(s * v_d + co * v_q, SINCOS_Q_BITS)
        v_x = np.minimum(np.maximum(v_x, -vlim), vlim)
        v_y = np.minimum(np.maximum(v_y, -vlim), vlim)
        # the fault's reaction: V_d = hold_v along the latched angle, V_q = 0
        h_s, h_c = sincos_q30(self.angle_turns_q32(state.hold, None))
        h_x = np.minimum(np.maximum(round_shift(h_c * i["hold_v"], SINCOS_Q_BITS), -vlim), vlim)
        h_y = np.minimum(np.maximum(round_shift(h_s * i["hold_v"], SINCOS_Q_BITS), -vlim), vlim)
        zero = np.zeros_like(v_q)
        return np.where(fault, h_x, v_x), np.where(fault, h_y, v_y), np.where(fault, zero, v_q)
