"""The speed controller's settings, state and step (:class:`SpeedController`).

The arithmetic is :mod:`pad_design.controller.float_step`; this module binds it to
a parameter set (gains, limits, encoder and delay scalings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from pad_design.controller.alignment import (
    ALIGN_LOW_RATIO,
    QUARTER_TURN_RAD,
    AlignmentState,
    align_logic,
    align_output_f32,
    direction_counts,
    load_angle_counts_f32,
)
from pad_design.controller.float_step import (
    DELTA_UNKNOWN,
    F32,
    clear_fault,
    electric_angle_f32,
    sincos_core_f32,
    speed_law_f32,
    step_f32,
    stop_turning,
)
from pad_design.controller.vd_schedule import VdSchedule
from pad_design.model import rigid_coefficients
from pad_design.params import PadParams, max_counts_per_sample

if TYPE_CHECKING:  # fixed_step refers back to SpeedController (annotation only)
    from pad_design.controller.fixed_step import FixedPointController

__all__ = [
    "ControllerState",
    "SpeedController",
    "fault_stop_decel_q16",
    "max_delta_change_counts",
]

#: the stuck-encoder check runs only while the reference asks for this many counts per
#: stuck window (so that a held load at rest never trips it)
STUCK_WINDOW_COUNTS = 4
#: the encoder-jump threshold on the count rate: this factor on the verified top rate (a
#: transient overshoots the range: a full load let go), plus GLITCH_MARGIN_COUNTS (the
#: count quantisation and the speed ripple)
OVERSPEED_FACTOR = 2.0
GLITCH_MARGIN_COUNTS = 2
#: and on its change in a sample: this factor on what the torque can do, plus the margin
ACCELERATION_FACTOR = 1.5


#: the fault reaction's deceleration without a parameter set: 1 count per sample in 0.1 s
DEFAULT_STOP_DECEL_Q16 = 164


def fault_stop_decel_q16(params: PadParams) -> int:
    """The fault reaction's deceleration: half of what the amplifier limit's torque
    k N ρ V_limit leaves over the rated load (at least a tenth of that torque), over the
    inertia, in counts per sample² × 2^16 (≥ 1)."""
    m, d, rc = params.motor, params.drive, rigid_coefficients(params)
    torque = rc.torque_constant_nm_per_v * d.voltage_limit_v
    spare = max(0.5 * (torque - abs(m.rated_torque_nm)), 0.1 * torque)
    per_sample = spare / rc.inertia_kgm2 * d.sample_time_s**2 * d.counts_per_rev
    return max(round(per_sample / (2 * math.pi) * 65536), 1)


def max_delta_change_counts(params: PadParams) -> int:
    """The largest change of the count increment in one sample the motor can make: the
    amplifier limit's torque k N ρ V_limit plus the rated load over the inertia (shaft,
    ring reflected, load), times T_s² CPR / 2π, times ``ACCELERATION_FACTOR``, plus
    ``GLITCH_MARGIN_COUNTS`` (a count's quantisation moves Δcounts by ±1 each side)."""
    m, d, rc = params.motor, params.drive, rigid_coefficients(params)
    torque = rc.torque_constant_nm_per_v * d.voltage_limit_v + abs(m.rated_torque_nm)
    per_sample = torque / rc.inertia_kgm2 * d.sample_time_s**2 * d.counts_per_rev / (2 * math.pi)
    return math.ceil(ACCELERATION_FACTOR * per_sample) + GLITCH_MARGIN_COUNTS


#: step_f32's schedule arguments when V_d is the set-point (the speed shift −1: no table)
_NO_SCHEDULE = (np.zeros(4, F32), 2, -1, F32(0.0))
#: the largest float32 (the "no clamp" of the reference, printable in C)
FLOAT32_MAX = float(np.finfo(np.float32).max)


@dataclass
class ControllerState:
    """Mutable state of a batch of controllers (arrays of shape ``(batch,)``).

    ``position`` is the shaft position mod CPR, tracked through the count increments
    (so counter wraps, faults and re-initialisation keep it); ``offset`` the electric
    offset the alignment found (counts); ``fault`` the fault word (uint8 bits,
    ``FAULT_NAMES``; 0 clear), ``hold`` the position (from the
    electric zero) latched with it, ``stuck`` the stuck-encoder sample count.
    """

    integrator_v: np.ndarray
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
        """Clear the faults as ``pad_ctrl_clear_fault`` does (:func:`~.float_step.clear_fault`):
        an encoder fault leaves ``FAULT_NEEDS_ALIGNMENT``."""
        moving = stop_turning(self.fault, self.hold_rate)  # refused: the stop turns
        self.fault = clear_fault(self.fault, self.hold_rate)
        self.stuck = np.where(moving, self.stuck, 0)
        self.stall = np.where(moving, self.stall, 0)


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
    encoder_direction, counter_bits, counter_modulus
        The counter: +1/−1 counts per forward count, its width (16 or 32) and its
        modulus (0: free-running; N: it counts 0 … N − 1).
    max_delta_counts
        The largest plausible count increment per sample; a larger one latches the
        encoder-jump fault (0: one electric turn, CPR/k; ``pad_design.tune`` sets
        it from the verified top speed, :meth:`with_speed_range`).
    max_delta_change_counts
        The largest plausible change of the count increment from one sample to the next;
        a larger one latches the encoder-jump fault (0: no such check; ``from_params``:
        ``max_delta_change_counts``, what the amplifier limit's torque plus the rated
        load can do to the inertia in a sample).
    fault_stop_decel_q16
        The fault reaction's deceleration of its open-loop vector, counts per sample² ×
        2^16 (0: ``DEFAULT_STOP_DECEL_Q16``; ``from_params``:
        ``fault_stop_decel_q16``, half the torque the limit leaves over the rated load).
    omega_ref_max_rad_s
        The step clamps the speed reference to ±this (the verified range; ``inf``:
        no clamp).
    fault_hold_v
        The fault reaction: V_d held along the electric angle of the fault, V_q = 0, so
        that the ring stays in mesh as a detent (None: the amplifier limit); 0 writes
        every output 0 (which drops a hanging load).
    stuck_vq_v, stuck_time_s
        The stuck-encoder fault: no count for ``stuck_time_s`` while |integrator| >
        ``stuck_vq_v`` and |Ω_ref| asks for at least ``STUCK_WINDOW_COUNTS``
        counts in that time (``from_params``: twice the Coulomb breakaway V_q,
        2·T_C/(k N ρ)).
    stall_time_s
        The stall fault: no count in the reference's direction for this long while the loop
        pushes (a load it cannot carry; the paper's lever released horizontal drives the
        shaft back for 0.16 s before the loop catches it).
    vd_schedule
        A V_d schedule (:class:`~pad_design.controller.vd_schedule.VdSchedule`): each
        step takes V_d from it at (|Ω_meas|, |V_q|) instead of ``vd_v``, V_q being the
        step's own limited output;
        the V_q limit is then the one at the table's largest V_d, so that the two never
        depend on each other within a step. None: V_d is ``vd_v``.
    align_frequency_hz, align_turns, align_hold_s
        The alignment's sweep (:mod:`~pad_design.controller.alignment`): the voltage
        vector, at the amplifier limit, turns ``align_turns`` electric turns at
        ``align_frequency_hz`` in open loop (the PAD runs synchronous there, whatever
        its start); ``align_hold_s`` is the fixed hold at electric angle 0 of
        :meth:`alignment_output` (the simulator's ``pad_design.simulation.drive.AlignmentDrive``).
    align_rest_s, align_timeout_s, align_direction_s
        The alignment's state machine (:meth:`align_step`): the rotor counts as at rest
        after ``align_rest_s`` without a count; ``align_timeout_s`` without rest is the
        alignment fault; the direction test turns the vector a quarter electric turn
        forward in ``align_direction_s``.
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
    encoder_direction: int = 1
    counter_bits: int = 32
    counter_modulus: int = 0
    max_delta_counts: int = 0
    max_delta_change_counts: int = 0
    fault_stop_decel_q16: int = 0
    omega_ref_max_rad_s: float = math.inf
    fault_hold_v: float | None = None
    stuck_vq_v: float = 0.0
    stuck_time_s: float = 0.025
    stall_time_s: float = 0.3
    align_frequency_hz: float = 10.0
    align_turns: int = 2
    align_hold_s: float = 0.1
    align_rest_s: float = 0.05
    align_timeout_s: float = 3.0
    align_direction_s: float = 0.02
    vd_schedule: VdSchedule | None = None

    @classmethod
    def from_params(
        cls,
        params: PadParams,
        ki_v_per_rad: float,
        kp_v_s_per_rad: float = 0.0,
        vd_v: float | None = None,
    ) -> SpeedController:
        """Build the controller for a parameter set and gains."""
        d, m = params.drive, params.motor
        torque_per_v = rigid_coefficients(params).torque_constant_nm_per_v  # G = k N ρ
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
            encoder_direction=d.encoder_direction,
            counter_bits=d.counter_bits,
            counter_modulus=d.counter_modulus,
            stuck_vq_v=2.0 * m.coulomb_nm / torque_per_v,
            max_delta_change_counts=max_delta_change_counts(params),
            fault_stop_decel_q16=fault_stop_decel_q16(params),
        )

    # ---- the float32 constants the step uses (also printed into the C header) ----
    @cached_property
    def constants(self) -> dict[str, np.float32]:
        """Every float32 constant of the step, by name (the C header prints these)."""
        return {key: F32(value) for key, value in self.design_constants.items()}

    @cached_property
    def design_constants(self) -> dict[str, float]:
        """The same constants in float64 as designed (what Q formats are rounded from)."""
        vd_top = self.vd_v if self.vd_schedule is None else self.vd_schedule.max_v
        vq_lim = (
            math.sqrt(max(self.v_limit_v**2 - vd_top**2, 0.0))
            if self.limit_strategy == "circle"
            else self.v_limit_v
        )
        adv = (
            self.gear_ratio * (self.delay_samples + 0.5) * self.ts_s
            if self.angle_compensation
            else 0.0
        )
        return {
            "ki_ts": float(self.ki_v_per_rad * self.ts_s),
            "kp": float(self.kp_v_s_per_rad),
            "vd": float(self.vd_v),
            "vq_limit": float(vq_lim),
            "v_limit": float(self.v_limit_v),
            "speed_scale": 2.0 * math.pi / (self.counts_per_rev * self.ts_s),
            "angle_scale": 2.0 * math.pi / self.counts_per_rev,
            "advance_s": float(adv),
            "angle_offset": math.pi * self.gear_ratio / self.counts_per_rev,
            "hold_v": float(self.v_limit_v if self.fault_hold_v is None else self.fault_hold_v),
            "ref_max": min(float(self.omega_ref_max_rad_s), FLOAT32_MAX),
            "stuck_vq": float(self.stuck_vq_v),
            "stuck_ref_min": STUCK_WINDOW_COUNTS
            * (2.0 * math.pi / (self.counts_per_rev * self.ts_s))
            / self.stuck_samples,
        }

    @property
    def stall_samples(self) -> int:
        """Samples without forward progress that raise the stall fault (≥ 1)."""
        return max(round(self.stall_time_s / self.ts_s), 1)

    @property
    def stuck_samples(self) -> int:
        """Samples without a count that raise the stuck-encoder fault (≥ 1)."""
        return max(round(self.stuck_time_s / self.ts_s), 1)

    def vd_at(self, omega_rad_s: float, vq_v: float) -> float:
        """The V_d (V) the step applies at shaft speed ``omega_rad_s`` and V_q ``vq_v``.

        The set-point, or the schedule's value at the count rate the encoder reads at
        that speed (the whole counts per sample below it: the table is read at the
        measured, quantised speed).
        """
        if self.vd_schedule is None:
            return float(self.vd_v)
        counts = math.floor(abs(omega_rad_s) / float(self.constants["speed_scale"]) + 1e-9)
        return float(self.vd_schedule.vd_v(counts, vq_v))

    @property
    def vq_limit_v(self) -> float:
        """The V_q limit of the limiting strategy at this V_d."""
        return float(self.constants["vq_limit"])

    def init_state(
        self,
        batch: int = 1,
        counts: np.ndarray | int = 0,
        integrator_v: np.ndarray | float = 0.0,
        position: np.ndarray | int | None = None,
        offset: np.ndarray | int = 0,
    ) -> ControllerState:
        """A fresh state for ``batch`` controllers, with the counter reading ``counts``.

        ``position`` is the shaft position (counts, any integer; default: the counter
        reading taken as the position since power-up) and ``offset`` the alignment's
        electric offset; the fault is clear.
        """
        counts = np.broadcast_to(np.asarray(counts, np.int64), (batch,)).copy()
        pos = counts if position is None else np.asarray(position, np.int64)
        return ControllerState(
            integrator_v=np.broadcast_to(np.asarray(integrator_v, F32), (batch,)).copy(),
            last_counts=counts,
            position=np.broadcast_to(np.mod(pos, self.counts_per_rev), (batch,)).copy(),
            offset=np.broadcast_to(np.asarray(offset, np.int64), (batch,)).copy(),
            fault=np.zeros(batch, np.uint8),
            hold=np.zeros(batch, np.int64),
            hold_frac=np.zeros(batch, np.int64),
            hold_rate=np.zeros(batch, np.int64),
            stuck=np.zeros(batch, np.int64),
            stall=np.zeros(batch, np.int64),
            last_delta=np.full(batch, DELTA_UNKNOWN, np.int64),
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
        """Step 3: the output angle α (float32, rad) from a position (counts from the
        electric zero), advanced for the delay."""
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
        """The constant arguments of :func:`~.float_step.step_f32`, in its order."""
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
            self.counter_bits,
            self.counter_modulus,
            self.encoder_direction,
            self.max_delta,
            self.max_delta_change,
            self.stop_decel_q16,
            c["hold_v"],
            c["ref_max"],
            c["stuck_vq"],
            c["stuck_ref_min"],
            self.stuck_samples,
            self.stall_samples,
            *self.schedule_constants,
        )

    @cached_property
    def vd_override_constants(self) -> tuple:
        """:attr:`step_constants` for a V_d given with each step (its slot, index 4, is then
        replaced by the value): the schedule's table is left out."""
        return (*self.step_constants[:-4], *_NO_SCHEDULE)

    @cached_property
    def schedule_constants(self) -> tuple:
        """The V_d schedule's arguments of :func:`~.float_step.step_f32` (table, V_q nodes,
        speed shift, V_q scale); the shift is −1 without a schedule."""
        sch = self.vd_schedule
        if sch is None:
            return _NO_SCHEDULE
        return (sch.flat_f32(), sch.shape[1], sch.speed_shift, F32(sch.vq_scale))

    def with_speed_range(self, top_electric_hz: float) -> SpeedController:
        """This controller for a verified speed range |f_e| ≤ ``top_electric_hz``: the
        reference clamped to it (Ω = 2π f_e / k) and the encoder-jump threshold set to
        ``GLITCH_RATE_FACTOR`` times its count rate plus ``GLITCH_MARGIN_COUNTS``
        (never above one electric turn)."""
        from dataclasses import replace

        top = abs(float(top_electric_hz))
        omega = 2.0 * math.pi * top / self.gear_ratio
        rate = omega * self.counts_per_rev * self.ts_s / (2.0 * math.pi)  # counts/sample
        threshold = math.ceil(OVERSPEED_FACTOR * rate) + GLITCH_MARGIN_COUNTS
        turn = max_counts_per_sample(self.counts_per_rev, self.gear_ratio)
        return replace(self, max_delta_counts=min(threshold, turn), omega_ref_max_rad_s=omega)

    @property
    def stop_decel_q16(self) -> int:
        """The fault reaction's deceleration (counts per sample² × 2^16, ≥ 1)."""
        return max(int(self.fault_stop_decel_q16 or DEFAULT_STOP_DECEL_Q16), 1)

    @property
    def max_delta_change(self) -> int:
        """The fault threshold on the change of Δcounts per sample (the int32 maximum when
        there is none)."""
        return self.max_delta_change_counts or 2**31 - 1

    @property
    def max_delta(self) -> int:
        """The fault threshold on |Δcounts| per sample (default one electric turn)."""
        return self.max_delta_counts or max_counts_per_sample(self.counts_per_rev, self.gear_ratio)

    @property
    def align_sweep_samples(self) -> int:
        """Samples of the alignment's open-loop sweep (a whole number of turns)."""
        return round(self.align_turns / (self.align_frequency_hz * self.ts_s))

    @property
    def alignment_samples(self) -> int:
        """Samples of the whole alignment (the sweep, then the hold at electric zero)."""
        return self.align_sweep_samples + round(self.align_hold_s / self.ts_s)

    @property
    def align_step_rad(self) -> np.float32:
        """The sweep's electric angle step per sample, 2π·f·T_s·(whole turns), float32."""
        return F32(2 * math.pi * self.align_turns / self.align_sweep_samples)

    @property
    def align_step_turns(self) -> int:
        """The sweep's step as a binary angle (2^32 = one turn), for the integer step."""
        return round(2**32 * self.align_turns / self.align_sweep_samples) % 2**32

    @property
    def align_rest_samples(self) -> int:
        """Samples without a count that make the rotor at rest (≥ 1)."""
        return max(round(self.align_rest_s / self.ts_s), 1)

    @property
    def align_timeout_samples(self) -> int:
        """Samples of a phase without rest that raise the alignment fault."""
        return max(round(self.align_timeout_s / self.ts_s), 1)

    @property
    def align_direction_samples(self) -> int:
        """Samples of the direction test's quarter turn (≥ 1)."""
        return max(round(self.align_direction_s / self.ts_s), 1)

    @property
    def align_direction_counts(self) -> int:
        """The shaft counts of a quarter electric turn, CPR/(4k) rounded, at least 1; the
        direction test passes when the counter moved forward by at least half of it."""
        return direction_counts(self.counts_per_rev, self.gear_ratio)

    @property
    def align_direction_step_rad(self) -> np.float32:
        """The direction test's electric angle step per sample, (π/2)/samples, float32."""
        return F32(QUARTER_TURN_RAD / self.align_direction_samples)

    @property
    def align_direction_step_turns(self) -> int:
        """The same step as a binary angle (2^32 = one turn), for the integer step."""
        return round(2**32 / (4 * self.align_direction_samples)) % 2**32

    def align_step(
        self, state: ControllerState, align: AlignmentState, counts: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One sample of the alignment (:mod:`~pad_design.controller.alignment`):
        returns (V_x, V_y, status) with status ``ALIGN_RUNNING``, ``ALIGN_DONE`` (the
        loop may close from the next sample) or ``ALIGN_FAILED`` (a fault latched: the
        output stays at the vector of the failure). ``state`` is initialised for the
        alignment with :meth:`init_state` (the counter now, the tracked position)."""
        status, steps, which, low = align_logic(self, state, align, counts,
                                                load_angle_counts_f32)  # fmt: skip
        v_x, v_y = align_output_f32(self, steps, which, low, align.base)
        return v_x, v_y, status

    @property
    def align_low_v_f32(self) -> np.float32:
        """The alignment's second rest voltage, ALIGN_LOW_RATIO of the limit (float32)."""
        return F32(ALIGN_LOW_RATIO * self.v_limit_v)

    @property
    def align_inv_ratio_f32(self) -> np.float32:
        """1/ALIGN_LOW_RATIO in float32 (the load angle's 1/r)."""
        return F32(1.0 / ALIGN_LOW_RATIO)

    @property
    def align_inv_ratio_q30(self) -> int:
        """1/ALIGN_LOW_RATIO in Q30 (the fixed-point step's)."""
        return round(2**30 / ALIGN_LOW_RATIO)

    @property
    def align_counts_per_electric_rad_f32(self) -> np.float32:
        """Shaft counts per electric radian, CPR/(2π k), in float32."""
        return F32(self.counts_per_rev / (2 * math.pi * self.gear_ratio))

    def alignment_output(self, n: np.ndarray | int) -> tuple[np.ndarray, np.ndarray]:
        """The alignment's (V_x, V_y) at sample ``n`` (float32; V_q is 0).

        An incremental encoder powers up anywhere, so α = kθ needs an offset. A fixed
        vector would not find it from every start (beyond about ±70° the contact
        force N·V·cos(Δ) falls below K_sρ and the ring lets go); the open loop does:
        the vector, at the amplifier limit, turns at ``align_frequency_hz`` (the PAD
        runs synchronous there) and stops at electric angle 0, and the rotor's d
        axis follows it there. Then :meth:`alignment_offset`.
        """
        s, c = sincos_core_f32(self.alignment_angle(n))
        amp = F32(self.v_limit_v)
        return amp * c, amp * s

    def alignment_angle(self, n: np.ndarray | int) -> np.ndarray:
        """The electric angle of the alignment's voltage at sample ``n`` (float32 rad)."""
        n = np.asarray(n, np.int64)
        psi = np.where(n < self.align_sweep_samples, n.astype(F32) * self.align_step_rad, F32(0))
        return np.asarray(psi, F32)

    def alignment_offset(self, position: np.ndarray | int) -> np.ndarray:
        """The electric offset (counts) after the alignment: the tracked ``position``
        then reads electric zero, ``(−position) mod CPR``."""
        return np.mod(-np.asarray(position, np.int64), self.counts_per_rev)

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
            The step function: :func:`~.float_step.step_f32` (numpy), or the
            firmware's C step in the simulator's core
            (:func:`pad_design.simulation.kernel.controller_step`).
        vd_v
            V_d for this step, per member (default the set-point ``vd_v``, or the
            schedule's); the V_q limit stays the controller's.
        """
        counts = np.asarray(counts, np.int64)
        omega_ref = np.asarray(omega_ref, F32)
        constants = self.step_constants
        if vd_v is not None:  # a V_d per member and sample instead of the set-point
            vd = np.ascontiguousarray(np.broadcast_to(np.asarray(vd_v, F32), counts.shape))
            constants = (*constants[:4], vd, *self.vd_override_constants[5:])
        (
            v_x,
            v_y,
            v_q,
            state.integrator_v,
            state.position,
            state.fault,
            state.hold,
            state.hold_frac,
            state.hold_rate,
            state.stuck,
            state.stall,
            state.last_delta,
        ) = impl(
            state.integrator_v,
            state.last_counts,
            state.position,
            state.offset,
            state.fault,
            state.hold,
            state.hold_frac,
            state.hold_rate,
            state.stuck,
            state.stall,
            state.last_delta,
            counts,
            omega_ref,
            *constants,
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
    def fixed_point(self, q_bits: int, max_rel_error: float = 1e-3) -> FixedPointController:
        """The same step in exact integer arithmetic with Q\\ *q_bits* voltages and gains.

        The integer constants are those of the ``--format q<q_bits>`` header
        (:func:`pad_design.qformat.quantised_constants`: each
        :attr:`design_constants` entry rounded by :func:`pad_design.qformat.quantise`).

        Raises
        ------
        InputError
            A constant rounds to zero, overflows 32 bits or is off by more than
            ``max_rel_error`` in Q\\ *q_bits*, or the encoder scaling does not fit the
            64-bit intermediates.
        """
        from pad_design.controller.fixed_step import FixedPointController

        return FixedPointController.from_controller(self, q_bits, max_rel_error)
