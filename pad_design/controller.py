"""The discrete vector-control step: the one implementation of the controller.

Used by the time-domain verification, the nonlinear simulator, and as the
reference that the generated C controller is proven against bit for bit. The
arithmetic lives in the pure array functions ``measure_f32``,
``speed_law_f32``, ``electric_angle_f32``, ``sincos_core_f32`` and
``step_f32``; :class:`SpeedController` calls them with numpy, and the
simulator compiles the same functions with numba. It
computes in float32 exactly as the firmware does (a C2000's FPU is single
precision), with its own sine/cosine so that Python and C agree to the bit.

One step, at sample n (period T_s):

1. speed from encoder counts: ``Ω_meas = Δcounts · 2π / (CPR · T_s)``
   (a backward difference, wrap-safe on 32-bit counters);
2. speed law (paper sec. IV-B): ``I += Ki·T_s·(Ω_ref − Ω_meas)``,
   ``V_q = Kp·e + I`` (Kp = 0 for the paper's integral controller), with the
   integrator clamped so that V_q stays within its limit (anti-windup);
3. electric angle ``α = k θ mod 2π`` from counts, in integer arithmetic
   (CPR/k is not an integer: 224.7 counts per electric revolution), plus half
   a count (floor() quantisation reads θ half a count low on average, which
   with V_d would cost ``G V_d sin(kπ/CPR)`` of torque), advanced by
   ``Ω_meas · k · (delay + ½) · T_s`` when angle compensation is on, so that
   the dq voltage is applied at the rotor angle it was computed for;
4. the inverse transform (12) (corrected) to (V_x, V_y), and the limit.

The integral of the speed error computed this way is exactly ``Ki (θ_ref − θ)``
(backward-Euler integral of a backward-difference speed): the loop is a
proportional position loop on encoder counts.

:meth:`SpeedController.fixed_point` gives the same step in exact integer
arithmetic (:class:`FixedPointController`: Q-format voltages and gains, an
exact electric angle, Q30 sine/cosine), which the generated fixed-point C
controller mirrors operation for operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from pad_design.params import PadParams

__all__ = [
    "ControllerState",
    "FixedPointController",
    "FixedPointState",
    "SpeedController",
    "round_shift",
    "sincos_f32",
    "sincos_q30",
    "sincos_q30_constants",
]

F32 = np.float32
_TWO_OVER_PI = F32(2.0 / math.pi)
_PIO2_HI = F32(1.5707963705062866)  # float32 nearest π/2
_PIO2_LO = F32(-4.371139000186243e-08)  # π/2 − _PIO2_HI
# Cephes single-precision minimax coefficients on [−π/4, π/4]
_S1, _S2, _S3 = F32(-1.6666654611e-1), F32(8.3321608736e-3), F32(-1.9515295891e-4)
_C1, _C2, _C3 = F32(4.166664568298827e-2), F32(-1.388731625493765e-3), F32(2.443315711809948e-5)
_HALF, _ONE = F32(0.5), F32(1.0)


_PI = F32(math.pi)


# ---- the float32 step as pure array functions --------------------------------------------
# These functions are THE controller arithmetic. SpeedController's methods call them
# with numpy; the simulator compiles these same functions with numba
# (pad_design.simulation.kernel), and the firmware's C mirrors them operation for
# operation. Arguments are float32/int64 arrays of shape (batch,) and float32 scalars.


def measure_f32(last_counts: np.ndarray, counts: np.ndarray, speed_scale: np.float32):
    """Step 1: Ω_meas = Δcounts · speed_scale; the int64 → int32 cast is the 32-bit wrap."""
    delta = (counts - last_counts).astype(np.int32)
    return delta.astype(F32) * speed_scale


def speed_law_f32(integ, omega_meas, omega_ref, ki_ts, kp, vq_lim):
    """Step 2: (V_q, new integrator) with clamping anti-windup.

    The clamp keeps ``p + I`` within ±V_q,limit up to rounding; the final clamp
    removes that rounding (the C does the same).
    """
    err = omega_ref - omega_meas
    p = kp * err
    integ_new = np.minimum(np.maximum(integ + ki_ts * err, -vq_lim - p), vq_lim - p)
    return np.minimum(np.maximum(p + integ_new, -vq_lim), vq_lim), integ_new


def electric_angle_f32(counts, omega_meas, cpr, k, angle_scale, advance_s, angle_offset):
    """Step 3: α = (k·counts mod CPR)·2π/CPR in integers, the clamped delay advance, and
    half a count: floor() quantisation leaves θ in [counts, counts + 1), so the
    unbiased estimate is the middle of the count (k·π/CPR electric)."""
    e_counts = ((counts % cpr) * k) % cpr
    adv = np.minimum(np.maximum(omega_meas * advance_s, -_PI), _PI)
    return (e_counts.astype(F32) * angle_scale + adv) + angle_offset


def step_f32(
    integ,
    last_counts,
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
):
    """One period: returns (V_x, V_y, V_q, new integrator)."""
    omega_meas = measure_f32(last_counts, counts, speed_scale)
    v_q, integ_new = speed_law_f32(integ, omega_meas, omega_ref, ki_ts, kp, vq_lim)
    alpha = electric_angle_f32(counts, omega_meas, cpr, k, angle_scale, advance_s, angle_offset)
    s, c = sincos_core_f32(alpha)
    v_x = c * vd - s * v_q
    v_y = s * vd + c * v_q
    return (
        np.minimum(np.maximum(v_x, -v_lim), v_lim),
        np.minimum(np.maximum(v_y, -v_lim), v_lim),
        v_q,
        integ_new,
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
    q = n.astype(np.int64)
    # quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s); negation is exact
    odd = (q & 1) == 1
    s1, c1 = np.where(odd, c, s), np.where(odd, -s, c)
    upper = (q & 2) == 2
    return np.where(upper, -s1, s1), np.where(upper, -c1, c1)


@dataclass
class ControllerState:
    """Mutable state of a batch of controllers (arrays of shape ``(batch,)``)."""

    integrator_v: np.ndarray
    last_counts: np.ndarray


@dataclass(frozen=True)
class SpeedController:
    """Gains, limits and scalings of the vector speed controller.

    Parameters
    ----------
    ki_v_per_rad
        Integral gain Ki: V_q = Ki ∫ (Ω_ref − Ω) dt, in V per rad.
    kp_v_s_per_rad
        Proportional gain Kp in V per rad/s (0 for the integral controller).
    ts_s
        Sample time T_s.
    vd_v
        d-axis voltage set-point.
    v_limit_v
        Amplifier limit per channel (peak).
    limit_strategy
        ``"circle"``: |V_q| ≤ sqrt(limit² − V_d²), so |V| never exceeds the limit;
        ``"channel"``: |V_q| ≤ limit, then each channel clipped at ±limit.
    counts_per_rev, gear_ratio
        Encoder counts per shaft revolution (after decoding) and k.
    delay_samples
        Computation delay, used by the angle compensation.
    angle_compensation
        Advance the output angle by Ω_meas · k · (delay + ½) · T_s.
    output_updates
        dq → xy output transforms per period (``drive.output_updates``); the step
        returns the vector for the middle of the period, and a drive with faster
        output turns it by the measured angle increment between updates
        (:class:`pad_design.simulation.drive.VectorDrive`). The generated C writes
        once per period.
    """

    ki_v_per_rad: float
    kp_v_s_per_rad: float
    ts_s: float
    vd_v: float
    v_limit_v: float
    limit_strategy: str
    counts_per_rev: int
    gear_ratio: int
    delay_samples: int
    angle_compensation: bool
    output_updates: int = 1

    @classmethod
    def from_params(
        cls,
        params: PadParams,
        ki_v_per_rad: float,
        kp_v_s_per_rad: float = 0.0,
        vd_v: float | None = None,
    ) -> SpeedController:
        """Build the controller for a parameter set and gains."""
        d = params.drive
        return cls(
            ki_v_per_rad=float(ki_v_per_rad),
            kp_v_s_per_rad=float(kp_v_s_per_rad),
            ts_s=d.sample_time_s,
            vd_v=d.vd_setpoint_v if vd_v is None else float(vd_v),
            v_limit_v=d.voltage_limit_v,
            limit_strategy=d.limit_strategy,
            counts_per_rev=d.counts_per_rev,
            gear_ratio=int(params.motor.gear_ratio),
            delay_samples=d.delay_samples,
            angle_compensation=d.angle_compensation,
            output_updates=d.output_updates,
        )

    # ---- the float32 constants the step uses (also printed into the C header) ----
    @cached_property
    def constants(self) -> dict[str, np.float32]:
        """Every float32 constant of the step, by name (the C header prints these)."""
        vq_lim = (
            math.sqrt(max(self.v_limit_v**2 - self.vd_v**2, 0.0))
            if self.limit_strategy == "circle"
            else self.v_limit_v
        )
        adv = (
            self.gear_ratio * (self.delay_samples + 0.5) * self.ts_s
            if self.angle_compensation
            else 0.0
        )
        return {
            "ki_ts": F32(self.ki_v_per_rad * self.ts_s),
            "kp": F32(self.kp_v_s_per_rad),
            "vd": F32(self.vd_v),
            "vq_limit": F32(vq_lim),
            "v_limit": F32(self.v_limit_v),
            "speed_scale": F32(2.0 * math.pi / (self.counts_per_rev * self.ts_s)),
            "angle_scale": F32(2.0 * math.pi / self.counts_per_rev),
            "advance_s": F32(adv),
            "angle_offset": F32(math.pi * self.gear_ratio / self.counts_per_rev),
        }

    @property
    def vq_limit_v(self) -> float:
        """The V_q limit of the limiting strategy at this V_d."""
        return float(self.constants["vq_limit"])

    def init_state(
        self, batch: int = 1, counts: np.ndarray | int = 0, integrator_v: np.ndarray | float = 0.0
    ) -> ControllerState:
        """A fresh state for ``batch`` controllers, with the encoder at ``counts``."""
        return ControllerState(
            integrator_v=np.broadcast_to(np.asarray(integrator_v, F32), (batch,)).copy(),
            last_counts=np.broadcast_to(np.asarray(counts, np.int64), (batch,)).copy(),
        )

    def speed_law(
        self, state: ControllerState, omega_meas: np.ndarray, omega_ref: np.ndarray
    ) -> np.ndarray:
        """Step 2: update the integrator and return V_q (float32), limited.

        The integrator is clamped so that ``Kp·e + I`` stays within ±V_q,limit
        (clamping anti-windup: the integrator never runs past what the output
        can realise).
        """
        c = self.constants
        v_q, state.integrator_v = speed_law_f32(
            state.integrator_v,
            np.asarray(omega_meas, F32),
            np.asarray(omega_ref, F32),
            c["ki_ts"],
            c["kp"],
            c["vq_limit"],
        )
        return v_q

    def electric_angle(self, counts: np.ndarray, omega_meas: np.ndarray) -> np.ndarray:
        """Step 3: the output angle α (float32, rad) from counts, advanced for the delay."""
        c = self.constants
        return electric_angle_f32(
            np.asarray(counts, np.int64),
            np.asarray(omega_meas, F32),
            self.counts_per_rev,
            self.gear_ratio,
            c["angle_scale"],
            c["advance_s"],
            c["angle_offset"],
        )

    @cached_property
    def step_constants(self) -> tuple:
        """The constant arguments of :func:`step_f32`, in its order."""
        c = self.constants
        return (
            c["ki_ts"],
            c["kp"],
            c["vq_limit"],
            c["v_limit"],
            c["vd"],
            c["speed_scale"],
            c["angle_scale"],
            c["advance_s"],
            c["angle_offset"],
            self.counts_per_rev,
            self.gear_ratio,
        )

    def step(
        self,
        state: ControllerState,
        counts: np.ndarray,
        omega_ref: np.ndarray,
        *,
        impl=step_f32,
        vd_v: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control period: counts and Ω_ref in; (V_x, V_y, V_q) out (float32 arrays).

        Parameters
        ----------
        state
            Controller state, updated in place.
        counts
            Encoder position (counts since power-up, any integer) per batch member.
        omega_ref
            Shaft speed reference, rad/s.
        impl
            The step function: :func:`step_f32` (numpy), or the same function
            compiled by :mod:`pad_design.simulation.kernel`.
        vd_v
            V_d for this step, per member (default the set-point ``vd_v``); the
            V_q limit stays the set-point's.
        """
        counts = np.asarray(counts, np.int64)
        omega_ref = np.asarray(omega_ref, F32)
        constants = self.step_constants
        if vd_v is not None:  # a V_d per member and sample instead of the set-point
            vd = np.ascontiguousarray(np.broadcast_to(np.asarray(vd_v, F32), counts.shape))
            constants = (*constants[:4], vd, *constants[5:])
        v_x, v_y, v_q, state.integrator_v = impl(
            state.integrator_v, state.last_counts, counts, omega_ref, *constants
        )
        state.last_counts = counts.copy()
        return v_x, v_y, v_q

    def error_to_vq(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear speed law C(z) = Kp + Ki·T_s·z/(z − 1), as (num, den) in z (descending).

        The measurement (1 − z⁻¹)/T_s on θ and the delay z^(−d) are parts of
        the loop, not of C(z); see :mod:`pad_design.plant`.
        """
        ki_ts = self.ki_v_per_rad * self.ts_s
        kp = self.kp_v_s_per_rad
        return np.array([kp + ki_ts, -kp]), np.array([1.0, -1.0])

    # ---- the fixed-point parameterisation of the same step ----
    def fixed_point(self, q_bits: int) -> FixedPointController:
        """The same step in exact integer arithmetic with Q\\ *q_bits* voltages and gains.

        The integer constants are those of the ``--format q<q_bits>`` header
        (:func:`pad_design.qformat.quantised_constants`: each
        :attr:`constants` entry rounded by :func:`pad_design.qformat.quantise`).

        Raises
        ------
        InputError
            A constant rounds to zero or overflows 32 bits in Q\\ *q_bits*, or the
            encoder scaling does not fit the 64-bit intermediates.
        """
        return FixedPointController.from_controller(self, q_bits)


# ============================================================================
# Fixed point
# ============================================================================

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1
#: Q format of sin/cos and the reduced angle (1.0 = 2^30 fits int32)
SINCOS_Q_BITS = 30
#: Q format of the 2π constant that turns a binary angle into radians
TWO_PI_Q_BITS = 28

#: C name stem -> value of the fixed-point sine/cosine constants (the sincos_f32 polynomial)
_SINCOS_Q_SOURCES = {
    "PAD_Q30_S1": _S1,
    "PAD_Q30_S2": _S2,
    "PAD_Q30_S3": _S3,
    "PAD_Q30_C1": _C1,
    "PAD_Q30_C2": _C2,
    "PAD_Q30_C3": _C3,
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


def round_shift(x: np.ndarray, shift: int) -> np.ndarray:
    """``floor((x + 2^(shift−1)) / 2^shift)``: divide by 2^shift, rounding half up.

    The one rounding rule of the fixed-point step (int64 in, int64 out).
    """
    x = np.asarray(x, np.int64)
    return (x + (np.int64(1) << np.int64(shift - 1))) >> np.int64(shift)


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


@dataclass(frozen=True)
class FixedPointController:
    """The controller step of :class:`SpeedController` in exact integer arithmetic.

    Build it with :meth:`SpeedController.fixed_point`. Number formats (N = ``q_bits``):

    ========================  ==============================  ====================
    quantity                  format                          stored as
    ========================  ==============================  ====================
    counts, count difference  integer counts                  uint32 / int32
    Ω_ref, Ω_meas, e          Q\\ *N* rad/s                   int32 (e saturated)
    Ki·T_s, Kp                Q\\ *N* V·s/rad                 int32 constants
    I, V_q, V_d, V_x, V_y     Q\\ *N* V                       int32
    limits                    Q\\ *N* V                       int32 constants
    speed scale               Q\\ *N* rad/s per count         int32 constant
    electric angle            binary angle, 2^32 = 1 turn     uint32
    reduced angle, sin, cos   Q30                             int32
    2π                        Q28                             int32 constant
    ========================  ==============================  ====================

    Products are formed in int64 and brought back by :func:`round_shift`
    (round half up); sums are int64, then saturated or clamped to int32.

    The step (the float step's stages, same order):

    1. ``delta`` = counts − last counts (wrapped to int32),
       ``e = sat32(Ω_ref − delta·SPEED_SCALE)`` (the product is already Q\\ *N*);
    2. ``p = sat32(rs(Kp·e, N))``, ``I ← clamp(I + rs(Ki·T_s·e, N), lo, hi)``
       with ``lo = max(−V_q,lim − p, INT32_MIN)``, ``hi = min(V_q,lim − p, INT32_MAX)``
       (clamping anti-windup), ``V_q = clamp(p + I, ±V_q,lim)``;
    3. the electric angle exactly, in half counts of 2π/(2·CPR):
       ``a = 2·((θ mod CPR)·k mod CPR) + k + clamp(delta·k·(2d + 1), ±CPR)``, which is
       α = kθ at the middle of the count plus the advance Ω_meas·k·(d + ½)·T_s
       clamped to ±π (the advance term is 0 without angle compensation); then the binary angle
       ``round((a mod 2CPR)·2^32 / 2CPR)``;
    4. :func:`sincos_q30`, ``V_x = rs(cos·V_d − sin·V_q, 30)``,
       ``V_y = rs(sin·V_d + cos·V_q, 30)``, each clamped to ±V_lim.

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
    """

    controller: SpeedController
    q_bits: int
    ints: dict[str, int] = field(repr=False)

    @classmethod
    def from_controller(cls, controller: SpeedController, q_bits: int) -> FixedPointController:
        """See :meth:`SpeedController.fixed_point`."""
        from pad_design.errors import InputError
        from pad_design.qformat import quantised_constants

        cpr, k, d = controller.counts_per_rev, controller.gear_ratio, controller.delay_samples
        if not (1 <= cpr < 2**30 and cpr * k < 2**32 and k * (2 * d + 1) < 2**31):
            raise InputError(
                f"counts_per_rev = {cpr}, gear_ratio = {k}, delay = {d}: the fixed-point step "
                "needs CPR < 2^30, CPR*k < 2^32 and k*(2*delay + 1) < 2^31"
            )
        q = quantised_constants(controller, q_bits)
        return cls(controller, int(q_bits), {key: v.integer for key, v in q.items()})

    @property
    def lsb(self) -> float:
        """The value of one LSB of Q\\ *N*, 2^−N."""
        return 2.0**-self.q_bits

    def to_q(self, x: np.ndarray | float) -> np.ndarray:
        """Round values to Q\\ *N* integers (half away from zero), saturated to int32."""
        scaled = np.asarray(x, np.float64) * 2.0**self.q_bits
        return _sat32(np.copysign(np.floor(np.abs(scaled) + 0.5), scaled).astype(np.int64))

    def init_state(
        self, batch: int = 1, counts: np.ndarray | int = 0, integrator_q: np.ndarray | int = 0
    ) -> FixedPointState:
        """A fresh state: ``batch`` controllers, encoder at ``counts``, integrator in Q\\ *N*."""
        return FixedPointState(
            integrator_q=np.broadcast_to(np.asarray(integrator_q, np.int64), (batch,)).copy(),
            last_counts=np.broadcast_to(np.asarray(counts, np.int64), (batch,)).copy(),
        )

    def angle_turns_q32(self, counts: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """Step 3: the output angle as a binary angle (2^32 = one electric turn), exact."""
        c = self.controller
        cpr, k = c.counts_per_rev, c.gear_ratio
        m = np.mod(np.asarray(counts, np.int64), cpr)
        half_counts = 2 * ((m * k) % cpr) + k  # + half a count: the middle of the count
        if c.angle_compensation:
            adv = np.asarray(delta, np.int64) * (k * (2 * c.delay_samples + 1))
            half_counts = half_counts + np.minimum(np.maximum(adv, -cpr), cpr)
        a = np.mod(half_counts, 2 * cpr)
        return ((a << 32) + cpr) // (2 * cpr) & 0xFFFFFFFF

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
        v_x_q, v_y_q, v_q_q
            int64 arrays holding int32 values.
        """
        n, i = self.q_bits, self.ints
        lim, vlim = i["vq_limit"], i["v_limit"]
        # 1. speed error from counts (backward difference, 32-bit counter wrap)
        counts = np.asarray(counts, np.int64)
        delta = counts - state.last_counts
        delta = ((delta + 2**31) % 2**32) - 2**31
        state.last_counts = counts.copy()
        err = _sat32(np.asarray(omega_ref_q, np.int64) - delta * i["speed_scale"])
        # 2. speed law with clamping anti-windup
        p = _sat32(round_shift(i["kp"] * err, n))
        integ = state.integrator_q + round_shift(i["ki_ts"] * err, n)
        lo = np.maximum(-lim - p, INT32_MIN)
        hi = np.minimum(lim - p, INT32_MAX)
        state.integrator_q = np.minimum(np.maximum(integ, lo), hi)
        v_q = np.minimum(np.maximum(p + state.integrator_q, -lim), lim)
        # 3.-4. exact electric angle, sin/cos in Q30, inverse transform (12), limit
        s, co = sincos_q30(self.angle_turns_q32(counts, delta))
        v_d = i["vd"]
        v_x = round_shift(co * v_d - s * v_q, SINCOS_Q_BITS)
        v_y = round_shift(s * v_d + co * v_q, SINCOS_Q_BITS)
        v_x = np.minimum(np.maximum(v_x, -vlim), vlim)
        v_y = np.minimum(np.maximum(v_y, -vlim), vlim)
        return v_x, v_y, v_q
