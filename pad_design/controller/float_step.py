"""The float32 controller step as pure array functions: THE controller arithmetic.

:class:`pad_design.controller.SpeedController` calls them with numpy; the firmware's C
mirrors them operation for operation, and the simulator's core runs that C step
(:mod:`pad_design.simulation.kernel`; tests/test_core.py checks them bit for bit).
The sine and cosine are our own (Cephes single-precision polynomials, not ``np.sin``)
so that Python and C agree to the bit.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "DELTA_UNKNOWN",
    "F32",
    "FAULT_ALIGNMENT",
    "FAULT_DIRECTION",
    "FAULT_ENCODER",
    "FAULT_ENCODER_JUMP",
    "FAULT_ENCODER_STUCK",
    "FAULT_NAMES",
    "FAULT_NEEDS_ALIGNMENT",
    "FAULT_REFERENCE",
    "FAULT_STALL",
    "SINCOS_F32_CONSTANTS",
    "clear_fault",
    "count_delta",
    "electric_angle_f32",
    "fault_f32",
    "fault_names",
    "hold_output_f32",
    "hold_update",
    "measure_f32",
    "ramp_hold",
    "ramp_speed_f32",
    "reference_rate_f32",
    "sincos_core_f32",
    "sincos_f32",
    "speed_law_f32",
    "step_f32",
    "stop_turning",
    "vd_schedule_f32",
]

F32 = np.float32
_TWO_OVER_PI = F32(2.0 / math.pi)
_PIO2_HI = F32(1.5707963705062866)  # float32 nearest π/2
_PIO2_LO = F32(-4.371139000186243e-08)  # π/2 − _PIO2_HI
# Cephes single-precision minimax coefficients on [−π/4, π/4]
_S1, _S2, _S3 = F32(-1.6666654611e-1), F32(8.3321608736e-3), F32(-1.9515295891e-4)
_C1, _C2, _C3 = F32(4.166664568298827e-2), F32(-1.388731625493765e-3), F32(2.443315711809948e-5)
_HALF, _ONE = F32(0.5), F32(1.0)
#: the constants of :func:`sincos_f32` by the name the C reference gives them
SINCOS_F32_CONSTANTS = {
    "PAD_TWO_OVER_PI": _TWO_OVER_PI,
    "PAD_PIO2_HI": _PIO2_HI,
    "PAD_PIO2_LO": _PIO2_LO,
    "PAD_S1": _S1,
    "PAD_S2": _S2,
    "PAD_S3": _S3,
    "PAD_C1": _C1,
    "PAD_C2": _C2,
    "PAD_C3": _C3,
    "PAD_HALF": _HALF,
    "PAD_ONE": _ONE,
}


_PI = F32(math.pi)

# ---- the fault word (pad_ctrl_state_t.fault; the C header prints the same bits) ----------
#: the speed reference is not finite (the fixed-point step: its Q value saturated)
FAULT_REFERENCE = 1
#: a count increment larger than the verified top speed allows (a glitch, a lost count)
FAULT_ENCODER_JUMP = 2
#: no count for ``stuck_samples`` while the loop pushes and the reference asks for motion
FAULT_ENCODER_STUCK = 4
#: the alignment's test move turned the counter the wrong way, or not at all
FAULT_DIRECTION = 8
#: the alignment did not come to rest in time
FAULT_ALIGNMENT = 16
#: an encoder fault was cleared: the step holds until an alignment ends
FAULT_NEEDS_ALIGNMENT = 32
#: no progress in the reference's direction for ``stall_samples`` while the loop pushes:
#: a load the drive cannot carry (the angle is still right: clearing closes the loop)
FAULT_STALL = 64
#: the faults after which the electric angle cannot be trusted: clearing them asks for an
#: alignment (:func:`clear_fault`)
FAULT_ENCODER = FAULT_ENCODER_JUMP | FAULT_ENCODER_STUCK | FAULT_DIRECTION | FAULT_ALIGNMENT
#: ``last_delta`` before the first step (after ``pad_ctrl_init``): no change to check
DELTA_UNKNOWN = -(2**31)
#: bit -> name, in bit order
FAULT_NAMES = {
    FAULT_REFERENCE: "reference",
    FAULT_ENCODER_JUMP: "encoder_jump",
    FAULT_ENCODER_STUCK: "encoder_stuck",
    FAULT_DIRECTION: "direction",
    FAULT_ALIGNMENT: "alignment",
    FAULT_NEEDS_ALIGNMENT: "needs_alignment",
    FAULT_STALL: "stall",
}


def fault_names(word: int) -> list[str]:
    """The names of the bits set in a fault word (``[]`` when clear)."""
    return [name for bit, name in FAULT_NAMES.items() if int(word) & bit]


def clear_fault(fault, hold_rate):
    """What clearing leaves of a fault word (as ``pad_ctrl_clear_fault``): nothing after a
    reference fault (the angle was tracked throughout, the loop closes again at once),
    ``FAULT_NEEDS_ALIGNMENT`` after an encoder fault (the angle is not trusted until
    an alignment ends); the word unchanged while the reaction's stop still turns the
    vector (``hold_rate`` ≠ 0: the shaft is not at rest yet)."""
    fault = np.asarray(fault, np.uint8)
    needs = (fault & (FAULT_ENCODER | FAULT_NEEDS_ALIGNMENT)) != 0
    cleared = np.where(needs, np.uint8(FAULT_NEEDS_ALIGNMENT), np.uint8(0))
    return np.where(stop_turning(fault, hold_rate), fault, cleared).astype(np.uint8)


def stop_turning(fault, hold_rate):
    """A fault's stop still turns (a clear is refused, as ``pad_ctrl_clear_fault``): a
    fault latched and its rate not 0 (while the loop runs, ``hold_rate`` keeps the
    reference's rate: not a stop)."""
    return (np.asarray(fault) != 0) & (np.asarray(hold_rate) != 0)


# ---- the float32 step as pure array functions --------------------------------------------
# These functions are THE controller arithmetic. SpeedController's methods call them
# with numpy; the firmware's C mirrors them operation for operation, and the simulator's
# core runs that C step (pad_design.simulation.kernel). Arguments are float32/int64
# arrays of shape (batch,) and float32 scalars, or scalars: hence casts by the scalar
# type (``F32(x)``, which casts arrays too) rather than ``.astype``.


def count_delta(last_counts, counts, counter_bits, counter_modulus, direction):
    """Step 1a: the shaft's count increment from two counter readings, wrap-safe.

    A free-running counter (``counter_modulus`` 0) wraps at 2^counter_bits: the
    difference is taken modulo 2^bits into [−2^(bits−1), 2^(bits−1)); a counter
    that counts 0 … modulus − 1 (eQEP with QPOSMAX = CPR − 1) modulo the modulus into
    [−modulus/2, modulus/2). ``direction`` (±1) turns counter counts into shaft counts.
    """
    raw = counts - last_counts
    if counter_modulus > 0:
        d = raw % counter_modulus
        d = np.where(d >= (counter_modulus + 1) // 2, d - counter_modulus, d)
    else:
        half = np.int64(1) << np.int64(counter_bits - 1)
        d = ((raw + half) % (half + half)) - half
    return d * direction


def measure_f32(delta: np.ndarray, speed_scale: np.float32):
    """Step 1b: Ω_meas = Δcounts · speed_scale (the increment is an int32)."""
    return F32(np.int32(delta)) * speed_scale


def fault_f32(fault, stuck, stall, integ, delta, last_delta, omega_ref, max_delta, max_change,
              stuck_vq, stuck_ref_min, stuck_samples, stall_samples, ref_bad=None):  # fmt: skip
    """Step 1c: (fault word, stuck count, stall count) after this sample's checks.

    The rules of both steps: the fixed-point step passes its Q values (integrator,
    reference and thresholds in Q\\ *N*) and ``ref_bad``, its saturated-reference test
    (default: the reference is not finite).

    A count increment beyond ``max_delta`` (twice the verified top speed plus a margin),
    or one that differs from the last by more than ``max_change`` (more than the motor's
    torque can accelerate its inertia in a sample, ``DELTA_UNKNOWN`` skips it) raises
    ``FAULT_ENCODER_JUMP``; a non-finite reference ``FAULT_REFERENCE``; and
    while the loop pushes (|integrator| > ``stuck_vq``, twice the Coulomb breakaway V_q)
    and the reference asks for motion (|Ω_ref| ≥ ``stuck_ref_min``): ``stuck_samples`` in a
    row without a count (a frozen counter) ``FAULT_ENCODER_STUCK``, and ``stall_samples``
    in a row without a count in the reference's direction (a load that holds the shaft or
    drives it back) ``FAULT_STALL``. Bits latch.
    """
    push = (np.abs(integ) > stuck_vq) & (np.abs(omega_ref) >= stuck_ref_min)
    stuck_new = np.where(push & (delta == 0), np.minimum(stuck + 1, stuck_samples), 0)
    backward = push & np.where(omega_ref > 0, delta <= 0, delta >= 0)  # no count forward
    stall_new = np.where(backward, np.minimum(stall + 1, stall_samples), 0)
    change = np.abs(np.asarray(delta, np.int64) - last_delta)
    jump = (np.abs(delta) > max_delta) | ((last_delta != DELTA_UNKNOWN) & (change > max_change))
    bits = (
        np.where(jump, FAULT_ENCODER_JUMP, 0)
        | np.where(~np.isfinite(omega_ref) if ref_bad is None else ref_bad, FAULT_REFERENCE, 0)
        | np.where(stuck_new >= stuck_samples, FAULT_ENCODER_STUCK, 0)
        | np.where(stall_new >= stall_samples, FAULT_STALL, 0)
    )
    return (np.asarray(fault, np.uint8) | bits).astype(np.uint8), stuck_new, stall_new


def hold_update(fault, fault_new, position, offset, prev_delta, hold, hold_frac, hold_rate,
                cpr, max_delta, decel_q16):  # fmt: skip
    """The fault reaction's vector position (integers, the same in every step): latched at
    the last trusted position (``position`` + ``offset``, counts from the electric zero)
    with the last trusted count rate, it then turns in open loop, the rate brought to 0 by
    ``decel_q16`` (counts per sample², × 2^16) each sample: the PAD follows a turning vector
    synchronously (the alignment's sweep), so the shaft is stopped, not caught at speed by a
    detent it would slip through, and then held by it. Returns (hold, hold_frac, hold_rate):
    counts mod CPR, the fraction × 2^16 in [0, 2^16), the rate × 2^16.

    ``fault``, ``fault_new``: the fault word before and after this sample's checks. A
    reference fault alone starts the stop at the last good reference (``hold_rate`` holds
    its rate while the loop runs: ``reference_rate_f32``), so that the loop, which stays
    closed on it (``ramp_speed_f32``), sees no step in its error."""
    prev = np.asarray(prev_delta, np.int64)
    faulted = fault_new != 0
    fresh = (np.asarray(fault) == 0) & faulted
    rate0 = np.where(prev == DELTA_UNKNOWN, 0, np.clip(prev, -max_delta, max_delta)) * 65536
    rate0 = np.where(fault_new == FAULT_REFERENCE, hold_rate, rate0)
    hold = np.where(fresh, (position + offset) % cpr, hold)
    hold_frac = np.where(fresh, 0, hold_frac)
    hold_rate = np.where(fresh, rate0, hold_rate)
    slower = np.where(
        hold_rate > 0, np.maximum(hold_rate - decel_q16, 0), np.minimum(hold_rate + decel_q16, 0)
    )
    rate = np.where(faulted, slower, hold_rate)
    acc = hold_frac + rate
    hold = np.where(faulted, (hold + np.floor_divide(acc, 65536)) % cpr, hold)
    hold_frac = np.where(faulted, np.mod(acc, 65536), hold_frac)
    return hold, hold_frac, rate


def ramp_hold(fault_new, position_new, offset, hold, hold_frac, cpr):
    """A reference fault alone (``ramp``, returned first) keeps the loop closed on the stop's
    ramp; its hold follows the tracked shaft, where an encoder fault's open-loop stop
    would start (``pad_ramp_advance`` in C). Returns (ramp, hold, hold_frac)."""
    ramp = np.asarray(fault_new) == FAULT_REFERENCE
    return (
        ramp,
        np.where(ramp, (position_new + offset) % cpr, hold),
        np.where(ramp, 0, hold_frac),
    )


def reference_rate_f32(ref, speed_scale):
    """The reference's count rate × 2^16 (truncated), kept in ``hold_rate`` while the loop
    runs: where a reference fault's stop starts (:func:`hold_update`)."""
    return np.trunc(ref * (F32(65536.0) / speed_scale)).astype(np.int64)


def ramp_speed_f32(hold_rate, speed_scale):
    """The stop's speed (rad/s) for a reference fault: its rate (counts per sample × 2^16,
    :func:`hold_update`) times the speed scale; the loop tracks it to rest."""
    return (F32(hold_rate) * speed_scale) * F32(1.0 / 65536.0)


def hold_output_f32(hold, cpr, k, angle_scale, angle_offset, hold_v, v_lim):
    """The fault reaction's output: V_d = ``hold_v`` along the electric angle of the hold
    position (:func:`hold_update`), V_q = 0 (``hold_v`` 0: every output 0, which lets a
    hanging load fall)."""
    e_counts = ((hold % cpr) * k) % cpr
    s, c = sincos_core_f32(F32(e_counts) * angle_scale + angle_offset)
    return (
        np.minimum(np.maximum(c * hold_v, -v_lim), v_lim),
        np.minimum(np.maximum(s * hold_v, -v_lim), v_lim),
    )


def vd_schedule_f32(delta, v_q, table, n_vq, speed_shift, vq_scale):
    """Step 2b: V_d from the schedule (:class:`~.vd_schedule.VdSchedule`), bilinear.

    The speed node is |Δcounts| >> ``speed_shift`` (the step 2^shift counts per sample)
    and the V_q node floor(|V_q|·``vq_scale``), with V_q this sample's (limited)
    output; past the last node the edge value holds. ``table`` is float32,
    speed-major, ``n_vq`` V_q nodes per speed. The scalings are powers of two, so
    every fraction is exact.
    """
    n_s = table.size // n_vq
    a = np.abs(delta)
    node = np.int64(1) << np.int64(speed_shift)
    i_s = np.minimum(a >> np.int64(speed_shift), n_s - 2)
    f_s = np.minimum(F32(a - i_s * node) * (F32(1.0) / F32(node)), F32(1.0))
    x = np.abs(v_q) * vq_scale
    i_q = np.int64(np.minimum(np.floor(x), F32(n_vq - 2)))
    f_q = np.minimum(x - F32(i_q), F32(1.0))
    base = i_s * n_vq + i_q
    t00, t01 = table[base], table[base + 1]
    t10, t11 = table[base + n_vq], table[base + n_vq + 1]
    lo = t00 + (t01 - t00) * f_q
    hi = t10 + (t11 - t10) * f_q
    return lo + (hi - lo) * f_s


def speed_law_f32(integ, omega_meas, omega_ref, ki_ts, kp, vq_lim):
    """Step 2: (V_q, new integrator) with clamping anti-windup.

    The clamp keeps ``p + I`` within ±V_q,limit up to rounding; the final clamp
    removes that rounding (the C does the same).
    """
    err = omega_ref - omega_meas
    p = kp * err
    # clamping anti-windup, and the integrator itself bounded by the limit (a PI whose
    # error jumps would otherwise wind I up to ±(limit + |p|))
    integ_new = np.minimum(np.maximum(integ + ki_ts * err, -vq_lim - p), vq_lim - p)
    integ_new = np.minimum(np.maximum(integ_new, -vq_lim), vq_lim)
    return np.minimum(np.maximum(p + integ_new, -vq_lim), vq_lim), integ_new


def electric_angle_f32(position, omega_meas, cpr, k, angle_scale, advance_s, angle_offset):
    """Step 3: α = (k·position mod CPR)·2π/CPR in integers, the clamped delay advance, and
    half a count: floor() quantisation leaves θ in [counts, counts + 1), so the
    unbiased estimate is the middle of the count (k·π/CPR electric).

    ``position`` is the shaft position in counts from the electric zero (the tracked
    position plus the alignment offset), any integer."""
    e_counts = ((position % cpr) * k) % cpr
    adv = np.minimum(np.maximum(omega_meas * advance_s, -_PI), _PI)
    return (F32(e_counts) * angle_scale + adv) + angle_offset


def step_f32(
    integ,
    last_counts,
    position,
    offset,
    fault,
    hold,
    hold_frac,
    hold_rate,
    stuck,
    stall,
    last_delta,
    counts,
    omega_ref,
    ki_ts,
    kp,
    vq_lim,
    v_lim,
    vd,
    speed_scale,
    angle_scale,
    advance_s,
    angle_offset,
    cpr,
    k,
    counter_bits,
    counter_modulus,
    direction,
    max_delta,
    max_change,
    stop_decel,
    hold_v,
    ref_max,
    stuck_vq,
    stuck_ref_min,
    stuck_samples,
    stall_samples,
    vd_table,
    vd_n_vq,
    vd_speed_shift,
    vd_vq_scale,
):
    """One period: returns (V_x, V_y, V_q, integrator, position, fault, hold, hold_frac,
    hold_rate, stuck, stall, last_delta).

    ``position`` is the shaft position mod CPR, tracked through every increment, faulted
    or not (so that a fault's clear finds the angle right); ``offset`` the alignment's
    electric offset (counts); ``fault`` the fault word (``FAULT_NAMES``), ``hold``
    the position (from the electric zero) latched when it was raised, ``stuck`` the
    stuck-encoder count (:func:`fault_f32`). While faulted the integrator holds and the
    output is the hold (:func:`hold_output_f32`). The reference is clamped to
    ±``ref_max`` (the verified speed range). With ``vd_speed_shift`` ≥ 0, V_d comes
    from the schedule ``vd_table`` (:func:`vd_schedule_f32`) instead of ``vd``.
    """
    delta = count_delta(last_counts, counts, counter_bits, counter_modulus, direction)
    fault_new, stuck_new, stall_new = fault_f32(
        fault, stuck, stall, integ, delta, last_delta, omega_ref, max_delta, max_change,
        stuck_vq, stuck_ref_min, stuck_samples, stall_samples,
    )  # fmt: skip
    last_delta_new = np.asarray(delta, np.int64)
    faulted = fault_new != 0
    # the reaction starts from the last trusted sample: the position before this increment
    hold_new, frac_new, rate_new = hold_update(
        fault, fault_new, position, offset, last_delta, hold, hold_frac, hold_rate, cpr,
        max_delta, stop_decel,
    )  # fmt: skip
    position_new = (position + delta) % cpr
    # a reference fault leaves the counter trusted: the loop stays closed (damped) on the
    # stop's ramp
    ramp, hold_new, frac_new = ramp_hold(fault_new, position_new, offset, hold_new,
                                         frac_new, cpr)  # fmt: skip
    faulted = faulted & ~ramp
    delta = np.where(faulted, 0, delta)
    omega_meas = measure_f32(delta, speed_scale)
    ref = np.where(faulted, F32(0.0), omega_ref)
    ref = np.where(ramp, ramp_speed_f32(rate_new, speed_scale), ref)
    ref = np.minimum(np.maximum(ref, -ref_max), ref_max)
    v_q, integ_new = speed_law_f32(integ, omega_meas, ref, ki_ts, kp, vq_lim)
    rate_new = np.where(faulted | ramp, rate_new, reference_rate_f32(ref, speed_scale))
    if vd_speed_shift >= 0:
        vd_now = vd_schedule_f32(delta, v_q, vd_table, vd_n_vq, vd_speed_shift, vd_vq_scale)
    else:
        vd_now = vd  # a scalar set-point, or V_d per member
    integ_new = np.where(faulted, integ, integ_new)
    alpha = electric_angle_f32(
        position_new + offset, omega_meas, cpr, k, angle_scale, advance_s, angle_offset
    )
    s, c = sincos_core_f32(alpha)
    v_x = c * vd_now - s * v_q
    v_y = s * vd_now + c * v_q
    h_x, h_y = hold_output_f32(hold_new, cpr, k, angle_scale, angle_offset, hold_v, v_lim)
    return (
        np.where(faulted, h_x, np.minimum(np.maximum(v_x, -v_lim), v_lim)),
        np.where(faulted, h_y, np.minimum(np.maximum(v_y, -v_lim), v_lim)),
        np.where(faulted, F32(0.0), v_q),
        integ_new,
        position_new,
        fault_new,
        hold_new,
        frac_new,
        rate_new,
        stuck_new,
        stall_new,
        last_delta_new,
    )


def sincos_f32(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine in float32, reproducible bit for bit by the generated C.

    Quadrant reduction with a two-term π/2 and Cephes polynomials; accurate
    to about 2 ulp for |angle| < 100 rad.
    """
    return sincos_core_f32(np.asarray(angle, dtype=F32))


def sincos_core_f32(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sincos_f32` on a float32 array (the form the compiled simulator calls)."""
    n = np.floor(x * _TWO_OVER_PI + _HALF)  # float32 in, float32 out
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    z = r * r
    s = ((_S3 * z + _S2) * z + _S1) * z * r + r
    c = ((_C3 * z + _C2) * z + _C1) * z * z - _HALF * z + _ONE
    q = np.int64(n)
    # quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s); negation is exact
    odd = (q & 1) == 1
    s1, c1 = np.where(odd, c, s), np.where(odd, -s, c)
    upper = (q & 2) == 2
    return np.where(upper, -s1, s1), np.where(upper, -c1, c1)
