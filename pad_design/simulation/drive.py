"""The sampled drive electronics: vector control and the open-loop generator.

Both run at the control rate f_s with a zero-order hold: the voltage computed
at sample n is held over a whole period. The vector drive reads a simulated
encoder (``counts = floor(θ · CPR / 2π)``), calls the one controller
implementation :meth:`pad_design.controller.SpeedController.step` (float32,
limiting strategy and anti-windup inside), and applies its output
``delay_samples`` periods later. The open-loop drive is the paper's sine
generator: fixed amplitude, frequency steps or ramps (Fig. 4), no feedback,
sampled and held like the DSP output of the rig.

Each drive's ``plan`` hands the started drive to the compiled whole-trajectory loop
(:class:`KernelPlan`: its state, constants, output queue and tabulated schedules);
its ``sample`` is the same drive stepped from Python, one period at a time (the
reference the compiled loop is tested against, and the path of the options the
compiled loop does not take).
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pad_design import _equations as eq
from pad_design.controller import SpeedController
from pad_design.errors import InputError

__all__ = [
    "AlignmentDrive",
    "DriveSample",
    "KernelPlan",
    "OpenLoopDrive",
    "Ramp",
    "Step",
    "VectorDrive",
    "VoltageDrive",
    "VqDrive",
    "frequency_ramp",
    "frequency_step",
    "tabulate",
    "tuned_controller",
]

#: a schedule: ``value(t_s) -> array of shape (batch,)``, or a constant/array
Schedule = Callable[[float], np.ndarray] | float | np.ndarray


def _evaluate(schedule: Schedule, t_s: float, batch: int) -> np.ndarray:
    value = schedule(t_s) if callable(schedule) else schedule
    if np.ndim(value) == 0:  # the common case; np.full is much cheaper than broadcast_to
        return np.full(batch, float(value))
    return np.broadcast_to(np.asarray(value, float), (batch,))


class Step:
    """A value ``before`` until ``t_step_s``, then ``value`` (callable ``fn(t_s)``).

    Tabulated exactly for the compiled loop (:meth:`tabulate`); see :func:`frequency_step`.
    """

    def __init__(self, value: float | np.ndarray, t_step_s: float, before: float = 0.0) -> None:
        self.value = np.asarray(value, float)
        self.t_step_s = float(t_step_s)
        self.before = float(before)

    def __call__(self, t_s: float) -> np.ndarray:
        return self.value if t_s >= self.t_step_s else np.full_like(self.value, self.before)

    def tabulate(self, ts_s: float, n_total: int, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """(table, scale) of the values at t = n·T_s (see :func:`tabulate`)."""
        if self.before != 0.0:  # before + (value − before)·1 is not value to the bit
            return _tabulate_calls(self, ts_s, n_total, batch)
        after = (np.arange(n_total) * ts_s >= self.t_step_s).astype(float)
        return after[:, None], _per_member(self.value, batch)


class Ramp:
    """A value ramped linearly from 0 at ``t_start_s`` to ``value`` at ``t_end_s``, then held
    (callable ``fn(t_s)``). Tabulated exactly for the compiled loop (:meth:`tabulate`)."""

    def __init__(self, value: float | np.ndarray, t_start_s: float, t_end_s: float) -> None:
        if not t_end_s > t_start_s:
            raise InputError(f"ramp end {t_end_s:g} s must be after its start {t_start_s:g} s")
        self.value = np.asarray(value, float)
        self.t_start_s, self.t_end_s = float(t_start_s), float(t_end_s)

    def _factor(self, t_s: float) -> float:
        return min(max((t_s - self.t_start_s) / (self.t_end_s - self.t_start_s), 0.0), 1.0)

    def __call__(self, t_s: float) -> np.ndarray:
        return self.value * self._factor(t_s)

    def tabulate(self, ts_s: float, n_total: int, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """(table, scale) of the values at t = n·T_s (see :func:`tabulate`)."""
        t = np.arange(n_total) * ts_s  # the same IEEE operations as _factor, elementwise
        factor = np.minimum(
            np.maximum((t - self.t_start_s) / (self.t_end_s - self.t_start_s), 0.0), 1.0
        )
        return factor[:, None], _per_member(self.value, batch)


def frequency_step(
    f_hz: float | np.ndarray, t_step_s: float, f0_hz: float = 0.0
) -> Callable[[float], np.ndarray]:
    """Electric frequency f0 until ``t_step_s``, then ``f_hz`` (the paper's Fig. 4 test)."""
    return Step(f_hz, t_step_s, f0_hz)


def frequency_ramp(
    f_hz: float | np.ndarray, t_start_s: float, t_end_s: float
) -> Callable[[float], np.ndarray]:
    """Electric frequency ramped linearly from 0 at ``t_start_s`` to ``f_hz`` at ``t_end_s``."""
    return Ramp(f_hz, t_start_s, t_end_s)


def _per_member(value: float | np.ndarray, batch: int) -> np.ndarray:
    return np.ascontiguousarray(np.broadcast_to(np.asarray(value, float), (batch,)))


#: a schedule tabulated sample by sample may take at most this much memory
MAX_TABLE_BYTES = 2**30


def _tabulate_calls(schedule, ts_s: float, n_total: int, batch: int):
    rows = [np.asarray(schedule(n * ts_s), float) for n in range(n_total)]
    if all(r.ndim == 0 for r in rows):
        return np.array(rows, float)[:, None], np.ones(batch)
    if n_total * batch * 8 > MAX_TABLE_BYTES:
        return None
    return np.array([np.broadcast_to(r, (batch,)) for r in rows]), np.ones(batch)


def tabulate(
    schedule: Schedule, ts_s: float, n_total: int, batch: int
) -> tuple[np.ndarray, np.ndarray] | None:
    """A schedule's values at the samples t = n·T_s, n < ``n_total``, for the compiled loop.

    Returns ``(table, scale)``: the value of member b at sample n is
    ``scale[b] · table[min(n, rows − 1), b if the table has a column per member else 0]``,
    equal to the bit to what the schedule returns. Constants take one row, :class:`Ramp`
    and :class:`Step` one column; another callable is called once per sample (None when
    that table would exceed ``MAX_TABLE_BYTES``: the run then steps in Python).
    """
    if hasattr(schedule, "tabulate"):
        return schedule.tabulate(ts_s, n_total, batch)
    if callable(schedule):
        return _tabulate_calls(schedule, ts_s, n_total, batch)
    value = np.asarray(schedule, float)
    if value.ndim == 0:
        return value.reshape(1, 1), np.ones(batch)
    return _per_member(value, batch)[None, :].copy(), np.ones(batch)


@dataclass
class KernelPlan:
    """A started drive in the terms of the compiled whole-trajectory loop
    (``pad_design.simulation.kernel.run_periods_parallel``); layout in
    ``pad_design.simulation.layout`` (``DRIVE_*``, ``D_*``, ``CS_*``, ``Q_*``)."""

    kind: int
    constants: np.ndarray
    step_constants: tuple
    vd_step_constants: tuple
    cstate: np.ndarray
    integrator: np.ndarray
    fault: np.ndarray
    schedules: tuple
    queue: np.ndarray
    psi: np.ndarray
    firmware: object = None
    """A firmware library whose step runs instead of the built-in one (or None)."""
    fixed: object = None
    """The fixed-point twin whose step runs instead of the float one (or None)."""
    q_integrator: np.ndarray | None = None
    """Its integrator (int32, Q\\ *N*)."""

    def write_back(self, drive, psi: np.ndarray) -> None:
        """Leave ``drive`` as the per-period loop leaves it: the controller's state (or
        the generator's phase ``psi``) at the end of the run."""
        from pad_design.simulation import layout as lay

        state = getattr(drive, "state", None)
        if self.kind == lay.DRIVE_VECTOR and state is not None:
            state.integrator_v, state.fault = self.integrator.copy(), self.fault.copy()
            state.last_counts = self.cstate[lay.CS_LAST].copy()
            state.position = self.cstate[lay.CS_POSITION].copy()
            state.hold = self.cstate[lay.CS_HOLD].copy()
            state.stuck = self.cstate[lay.CS_STUCK].copy()
            state.last_delta = self.cstate[lay.CS_LAST_DELTA].copy()
            state.hold_frac = self.cstate[lay.CS_HOLD_FRAC].copy()
            state.hold_rate = self.cstate[lay.CS_HOLD_RATE].copy()
            state.stall = self.cstate[lay.CS_STALL].copy()
            if self.fixed is not None:
                q = drive.q_state
                q.integrator_q = self.q_integrator.astype(np.int64)
                q.fault, q.last_counts = self.fault.copy(), state.last_counts.copy()
                q.position, q.hold = state.position.copy(), state.hold.copy()
                q.stuck, q.last_delta = state.stuck.copy(), state.last_delta.copy()
                q.hold_frac, q.hold_rate = state.hold_frac.copy(), state.hold_rate.copy()
                q.stall = state.stall.copy()
        elif self.kind == lay.DRIVE_OPEN:
            drive.psi = psi.copy()


_UNUSED = (np.zeros((1, 1)), np.zeros(1))


def _no_step() -> tuple:
    """Step constants for drives without a controller: a preset controller's (unused; the
    core's run reads a gains structure for every drive kind)."""
    from pad_design.params import preset

    return SpeedController.from_params(preset(), ki_v_per_rad=0.0).step_constants


def _plan(kind, batch, schedules, queue=(), *, v_limit=math.inf, vq_limit=math.inf,
          cpr_over_2pi=0.0, two_pi_ts=0.0, use_vd=False, use_vq=False,
          controller=None, state=None, zero=0, psi=None, firmware=None):  # fmt: skip
    from pad_design.simulation import layout as lay

    if any(s is None for s in schedules):
        return None
    dc = np.zeros(lay.D_COUNT)
    dc[lay.D_CPR_OVER_2PI], dc[lay.D_V_LIMIT] = cpr_over_2pi, v_limit  # D_K: the model's
    dc[lay.D_VQ_LIMIT], dc[lay.D_TWO_PI_TS] = vq_limit, two_pi_ts
    dc[lay.D_USE_VD], dc[lay.D_USE_VQ] = float(use_vd), float(use_vq)
    cstate = np.zeros((lay.CS_COUNT, batch), np.int64)
    if state is not None:
        cstate[lay.CS_LAST], cstate[lay.CS_POSITION] = state.last_counts, state.position
        cstate[lay.CS_OFFSET] = state.offset
        cstate[lay.CS_HOLD], cstate[lay.CS_STUCK] = state.hold, state.stuck
        cstate[lay.CS_LAST_DELTA] = state.last_delta
        cstate[lay.CS_HOLD_FRAC], cstate[lay.CS_HOLD_RATE] = state.hold_frac, state.hold_rate
        cstate[lay.CS_STALL] = state.stall
        cstate[lay.CS_ZERO] = zero
        cstate[lay.CS_DIRECTION] = controller.encoder_direction
        sc, sc_vd = controller.step_constants, controller.vd_override_constants
        integ, fault = state.integrator_v.copy(), state.fault.astype(np.uint8)
    else:
        sc = sc_vd = _no_step()
        integ, fault = np.zeros(batch, np.float32), np.zeros(batch, np.uint8)
    q = np.zeros((lay.Q_COUNT, len(queue), batch))
    for j, held in enumerate(queue):
        q[lay.Q_V_X, j], q[lay.Q_V_Y, j], q[lay.Q_ANGLE, j] = held.v_x, held.v_y, held.angle_rad
        q[lay.Q_LIMIT, j], q[lay.Q_V_Q, j] = held.in_limit, held.v_q_cmd
    tables = []
    for s in (*schedules, *([_UNUSED] * (3 - len(schedules)))):
        tables += [np.ascontiguousarray(s[0], float), np.ascontiguousarray(s[1], float)]
    return KernelPlan(
        kind, dc, sc, sc_vd, cstate, integ, fault, tuple(tables), q,
        np.zeros(batch) if psi is None else np.asarray(psi, float).copy(), firmware,
    )  # fmt: skip


def _firmware(controller: SpeedController, directory, q_bits: int | None = None):
    """The core with ``directory``'s step, built for ``controller``'s drive settings (and
    ``q_bits``: a ``--format qN`` directory)."""
    from pathlib import Path

    from pad_design.simulation import build

    path = Path(directory)
    if not path.is_dir():
        raise InputError(f"firmware_dir {str(directory)!r} is not a directory")
    files = build.FIRMWARE_FILES if q_bits is None else build.FIRMWARE_Q_FILES
    missing = [name for name in files if not (path / name).is_file()]
    if missing:
        fmt = "" if q_bits is None else f" --format q{q_bits}"
        raise InputError(
            f"firmware_dir {str(directory)!r} has no {', '.join(missing)}: it needs "
            f"{', '.join(files)} (pad-design tune --header DIR/pad_gains.h{fmt} "
            "--reference-c DIR writes them)"
        )
    fs_hz = 1.0 / controller.ts_s
    defines = [
        f"PAD_FIRMWARE_LOOP_HZ={round(fs_hz)}",
        f"PAD_FIRMWARE_ENCODER_CPR={controller.counts_per_rev}",
        f"PAD_FIRMWARE_COUNTER_BITS={controller.counter_bits}",
        f"PAD_FIRMWARE_DELAY_SAMPLES={controller.delay_samples}",
        *([] if q_bits is None else [f"PAD_FIRMWARE_Q_BITS={q_bits}"]),
    ]
    try:
        return build.firmware_library(path, defines, fixed_point=q_bits is not None)
    except build.CompileError as exc:
        raise InputError(f"firmware_dir {str(directory)!r} does not build: {exc}") from None


@dataclass
class DriveSample:
    """What the drive applies over one control period (arrays of shape (batch,))."""

    v_x: np.ndarray
    v_y: np.ndarray
    angle_rad: np.ndarray
    """Electric angle of the applied voltage vector (unwrapped for the open loop)."""
    in_limit: np.ndarray
    """The applied voltage is limited (V_q or a channel at its limit)."""
    v_q_cmd: np.ndarray
    """V_q computed by the controller (NaN in open loop)."""


class VectorDrive:
    """Sampled vector (dq) speed control around :class:`~pad_design.controller.SpeedController`.

    Parameters
    ----------
    controller
        The discrete controller (gains, V_d, limits, strategy, delay).
    speed_ref_rad_s
        Shaft speed reference: constant, per-member array, or ``fn(t_s)``.
    encoder_zero_counts
        What the counter reads at θ = 0 (an incremental encoder powers up anywhere):
        the counter reads ``floor(θ·CPR/2π)·direction + encoder_zero_counts``.
    offset_counts
        The controller's electric offset (counts), e.g. from
        :meth:`~pad_design.controller.SpeedController.alignment_offset`.
    vd_v
        V_d per member (constant, array or ``fn(t_s)``) instead of the controller's
        set-point: a batch at several V_d with one controller (stall tests).
    firmware_dir
        A firmware directory (``pad_controller.c``, ``pad_controller.h``, ``pad_gains.h``:
        what ``pad-design tune --header DIR/pad_gains.h --reference-c DIR`` writes, or the
        user's edit of it) whose step runs in the loop instead of the built-in one:
        software in the loop. It is compiled with the ``PAD_FIRMWARE_*`` settings of
        ``controller`` (loop rate, encoder, counter, delay), which the header checks;
        the gains are the header's. A compile error raises :class:`~pad_design.errors.InputError`
        with the compiler's first error line.
    q_bits
        Run the controller's fixed-point twin (``--format q<q_bits>``: the firmware's
        ``pad_controller_q.c`` in the core, :class:`~pad_design.controller.FixedPointController`
        in the per-period loop) instead of the float32 step; the speed reference is
        rounded to Q\\ *N* and the outputs are the Q\\ *N* volts.
    """

    mode = "vector"

    def __init__(
        self,
        controller: SpeedController,
        speed_ref_rad_s: Schedule,
        *,
        encoder_zero_counts: np.ndarray | int = 0,
        offset_counts: np.ndarray | int = 0,
        vd_v: Schedule | None = None,
        firmware_dir: str | os.PathLike[str] | None = None,
        q_bits: int | None = None,
    ) -> None:
        if controller.counts_per_rev * controller.gear_ratio >= 2**32:
            raise InputError(
                f"counts per revolution × gear ratio = "
                f"{controller.counts_per_rev * controller.gear_ratio} does not fit 32 bits: the "
                "firmware's step computes (counts mod CPR)·k in uint32 (allowed < 2^32)"
            )
        self.controller = controller
        self.vd_v = vd_v
        self.firmware_dir = firmware_dir
        self.firmware = (
            None if firmware_dir is None else _firmware(controller, firmware_dir, q_bits)
        )
        if self.firmware is not None and vd_v is not None:
            raise InputError(
                "vd_v: a firmware step takes its V_d from its own pad_gains.h; give one or "
                "the other"
            )
        #: the fixed-point twin whose step runs instead of the float one (or None)
        self.fixed = None if q_bits is None else controller.fixed_point(q_bits)
        if self.fixed is not None and vd_v is not None:
            raise InputError("q_bits: the fixed-point step runs with its own V_d, not vd_v")
        if not callable(speed_ref_rad_s) and not np.all(np.isfinite(speed_ref_rad_s)):
            raise InputError(f"speed_ref_rad_s = {speed_ref_rad_s!r} must be finite")
        self.encoder_zero_counts = np.asarray(encoder_zero_counts, np.int64)
        self.offset_counts = np.asarray(offset_counts, np.int64)
        self.speed_ref = speed_ref_rad_s
        self.ts_s = controller.ts_s
        self.cpr = controller.counts_per_rev
        self.k = controller.gear_ratio
        self.initial_vd_v = controller.vd_v

    def counts(self, theta_rad: np.ndarray) -> np.ndarray:
        """The counter: ``floor(θ · CPR / 2π)`` times the direction, plus the zero (int64)."""
        shaft = np.floor(theta_rad * (self.cpr / (2 * math.pi))).astype(np.int64)
        return shaft * self.controller.encoder_direction + self.encoder_zero_counts

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset for a run starting at shaft angle ``theta0_rad`` (one per member).

        The outputs queued for the first ``delay`` periods are the V_d vector
        along the measured electric angle (the drive was holding the contact
        before t = 0).
        """
        from functools import partial

        from pad_design.simulation.kernel import controller_step  # the C core: simulation only

        # the firmware's step: the core's built-in pad_controller.c, or firmware_dir's
        self._step_impl = partial(controller_step, firmware=self.firmware)
        batch = theta0_rad.shape[0]
        self.batch = batch
        c0 = self.counts(theta0_rad)
        # the firmware's position since power-up: the counter times the direction
        pos0 = c0 * self.controller.encoder_direction
        self.state = self.controller.init_state(
            batch, counts=c0, position=pos0, offset=self.offset_counts
        )
        if self.fixed is not None:
            self.q_state = self.fixed.init_state(
                batch, counts=c0, position=pos0, offset=self.offset_counts
            )
        alpha0 = self.controller.electric_angle(
            self.state.position + self.state.offset, np.zeros(batch, np.float32)
        )
        vd0 = self.controller.vd_v if self.vd_v is None else _evaluate(self.vd_v, 0.0, batch)
        v_x, v_y = eq.dq_to_xy(vd0, 0.0, alpha0.astype(float))
        m = self.controller.output_updates
        if m > 1:
            v_x, v_y = np.tile(v_x, (m, 1)), np.tile(v_y, (m, 1))
        hold = DriveSample(
            np.asarray(v_x, float),
            np.asarray(v_y, float),
            np.asarray(alpha0, float),
            np.zeros(batch, bool),
            np.zeros(batch),
        )
        self.queue: deque[DriveSample] = deque([hold] * self.controller.delay_samples)
        self._vd_now: np.ndarray | None = None

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray) -> DriveSample:
        """Run the controller at sample n and return the output applied now (after the delay).

        With ``output_updates`` = m > 1 the output is m vectors, ``v_x``, ``v_y`` of
        shape (m, batch): the step's vector (for the middle of the period) turned by
        the measured angle increment k·Δcounts·2π/CPR times ((j + ½)/m − ½), each
        clipped at the amplifier limit, held for T_s/m in turn.
        """
        ref = _evaluate(self.speed_ref, t_s, self.batch)
        if self.vd_v is not None:
            self._vd_now = _evaluate(self.vd_v, t_s, self.batch)
        counts = self.counts(theta_rad)
        last = self.state.last_counts
        if self.fixed is None:
            v_x, v_y, v_q = self.controller.step(
                self.state, counts, ref, impl=self._step_impl, vd_v=self._vd_now
            )
        elif self.firmware is not None:  # a fixed-point firmware directory's step
            from pad_design.simulation.kernel import q_controller_step

            ref32 = np.asarray(ref, np.float32)
            v_x, v_y, v_q = q_controller_step(self.fixed, self.q_state, counts, ref32,
                                              firmware=self.firmware)  # fmt: skip
            self.state.last_counts = counts.copy()
        else:  # the fixed-point twin, the reference the core's pad_controller_q.c matches
            q = self.fixed
            out = q.step(self.q_state, counts, q.to_q(np.asarray(ref, np.float32)))
            v_x, v_y, v_q = (np.float32(np.asarray(o, np.float64) * q.lsb) for o in out)
            self.state.last_counts = counts.copy()
        vq_limit, v_limit = self.limits()
        in_limit = (np.abs(v_q) >= vq_limit) | (np.abs(v_x) >= v_limit) | (np.abs(v_y) >= v_limit)
        v_x = v_x.astype(float)
        v_y = v_y.astype(float)
        angle = np.arctan2(v_y, v_x)
        m = self.controller.output_updates
        if m > 1:
            ctl = self.controller
            step = (
                (counts - last).astype(np.int32)
                * ctl.encoder_direction
                * (2 * math.pi * self.k / self.cpr)
                if ctl.angle_compensation
                else np.zeros(self.batch)
            )
            turn = step[None, :] * ((np.arange(m)[:, None] + 0.5) / m - 0.5)
            lim = ctl.v_limit_v
            v_x, v_y = (np.clip(v, -lim, lim) for v in eq.dq_to_xy(v_x, v_y, turn))
            angle = np.arctan2(v_y[0], v_x[0])
        out = DriveSample(v_x, v_y, angle, in_limit, v_q.astype(float))
        self.queue.append(out)
        return self.queue.popleft()

    def limits(self) -> tuple[float, float]:
        """(|V_q| limit, channel limit) in volts as the step applies them (the Q\\ *N*
        values of the fixed-point twin)."""
        if self.fixed is not None:
            q = self.fixed
            return q.ints["vq_limit"] * q.lsb, q.ints["v_limit"] * q.lsb
        c = self.controller.constants
        return float(c["vq_limit"]), float(c["v_limit"])

    def plan(self, n_total: int) -> KernelPlan | None:
        """This started drive for the compiled loop over ``n_total`` samples (None: it steps
        in Python, as with ``output_updates`` > 1)."""
        from pad_design.simulation import layout as lay

        ctl = self.controller
        if ctl.output_updates > 1:
            return None
        b = self.batch
        scheds = [tabulate(self.speed_ref, self.ts_s, n_total, b)]
        scheds.append(_UNUSED if self.vd_v is None else tabulate(self.vd_v, self.ts_s, n_total, b))
        vq = getattr(self, "vq_v", None)
        scheds.append(_UNUSED if vq is None else tabulate(vq, self.ts_s, n_total, b))
        vq_limit, v_limit = self.limits()
        plan = _plan(
            lay.DRIVE_VECTOR, b, scheds, self.queue, v_limit=v_limit,
            vq_limit=vq_limit, cpr_over_2pi=self.cpr / (2 * math.pi),
            use_vd=self.vd_v is not None, use_vq=vq is not None, controller=ctl,
            state=self.state, zero=self.encoder_zero_counts, firmware=self.firmware,
        )  # fmt: skip
        if plan is not None and self.fixed is not None:
            plan.fixed = self.fixed
            plan.q_integrator = self.q_state.integrator_q.astype(np.int32)
        return plan


class VqDrive(VectorDrive):
    """Vector drive with the speed loop opened: V_d and a commanded V_q imposed at the rotor angle.

    Everything but the speed law is the vector drive's (encoder, electric angle
    and its advance, inverse transform (12), limits, delay): the controller is
    the given one with zero gains, and its integrator is set to the commanded
    V_q before each step, so that :meth:`~pad_design.controller.SpeedController.step` returns it
    (limited). Used to identify the plant from V_q to the speed.

    Parameters
    ----------
    controller
        Supplies V_d, limits, scalings and delay (its gains are not used).
    vq_v
        Commanded V_q: constant, per-member array or ``fn(t_s)``.
    vd_v
        Commanded V_d (default the controller's set-point): constant, array or ``fn(t_s)``.
    encoder_zero_counts, offset_counts
        As for :class:`VectorDrive`.
    """

    def __init__(
        self,
        controller: SpeedController,
        vq_v: Schedule,
        vd_v: Schedule | None = None,
        *,
        encoder_zero_counts: np.ndarray | int = 0,
        offset_counts: np.ndarray | int = 0,
    ) -> None:
        from dataclasses import replace

        super().__init__(
            replace(controller, ki_v_per_rad=0.0, kp_v_s_per_rad=0.0),
            0.0,
            encoder_zero_counts=encoder_zero_counts,
            offset_counts=offset_counts,
        )
        self.vq_v = vq_v
        self.vd_v = vd_v  # (the built-in step: a firmware's gains would close the loop)

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset for a run: the outputs queued for the first ``delay`` periods are the
        commanded V_d, V_q of t = 0 along the measured electric angle (the drive was
        already applying its first command, as in a log that starts mid-run)."""
        super().start(theta0_rad)
        if not self.queue:
            return
        vd = self.controller.vd_v if self.vd_v is None else _evaluate(self.vd_v, 0.0, self.batch)
        vq = _evaluate(self.vq_v, 0.0, self.batch)
        alpha0 = self.queue[0].angle_rad
        v_x, v_y = eq.dq_to_xy(vd, vq, alpha0)
        m = self.controller.output_updates
        if m > 1:
            v_x, v_y = np.tile(v_x, (m, 1)), np.tile(v_y, (m, 1))
        lim = self.controller.v_limit_v
        v_x = np.clip(np.asarray(v_x, float), -lim, lim)
        v_y = np.clip(np.asarray(v_y, float), -lim, lim)
        hold = DriveSample(
            v_x,
            v_y,
            np.arctan2(v_y, v_x) if m == 1 else np.arctan2(v_y[0], v_x[0]),
            np.zeros(self.batch, bool),
            np.broadcast_to(vq, (self.batch,)).astype(float),
        )
        self.queue = deque([hold] * len(self.queue))

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray) -> DriveSample:
        """Impose the commanded V_d, V_q for sample n and return the output applied now."""
        self.state.integrator_v = _evaluate(self.vq_v, t_s, self.batch).astype(np.float32)
        return super().sample(n, t_s, theta_rad)  # which applies vd_v


class OpenLoopDrive:
    """The open-loop two-phase sine generator (no feedback), sampled and held.

    ``V_x = V cos ψ, V_y = V sin ψ`` with ``ψ_{n+1} = ψ_n + 2π f(t_n) T_s`` and
    ``ψ_0 = kθ₀`` (the voltage first holds the ring in contact, then the
    frequency is set, as in the paper's Fig. 4 test).

    Parameters
    ----------
    amplitude_v
        Peak amplitude V per channel (constant or per member).
    frequency_hz
        Electric frequency: constant, per-member array or ``fn(t_s)``
        (see :func:`frequency_step`, :func:`frequency_ramp`).
    ts_s
        Sample period of the generator.
    gear_ratio
        k, for the initial phase.
    v_limit_v
        Amplifier limit per channel (peak); each channel is clipped at it.
    """

    mode = "open"

    def __init__(
        self,
        amplitude_v: float | np.ndarray,
        frequency_hz: Schedule,
        ts_s: float,
        gear_ratio: int,
        v_limit_v: float = math.inf,
    ) -> None:
        self.amplitude = amplitude_v
        self.frequency = frequency_hz
        self.ts_s = ts_s
        self.k = gear_ratio
        self.v_limit_v = v_limit_v
        self.initial_vd_v = amplitude_v

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset the phase to kθ₀ (the ring sits at A(θ₀), ε sin(kθ₀ + φ_ε) from it)."""
        self.batch = theta0_rad.shape[0]
        self.psi = self.k * np.asarray(theta0_rad, float).copy()
        self.amp = np.broadcast_to(np.asarray(self.amplitude, float), (self.batch,))

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray) -> DriveSample:
        """The voltage held over period n; advance the phase."""
        psi = self.psi.copy()
        v_x = self.amp * np.cos(psi)
        v_y = self.amp * np.sin(psi)
        in_limit = (np.abs(v_x) > self.v_limit_v) | (np.abs(v_y) > self.v_limit_v)
        v_x = np.clip(v_x, -self.v_limit_v, self.v_limit_v)
        v_y = np.clip(v_y, -self.v_limit_v, self.v_limit_v)
        self.psi += 2 * math.pi * self.ts_s * _evaluate(self.frequency, t_s, self.batch)
        return DriveSample(v_x, v_y, psi, in_limit, np.full(self.batch, np.nan))

    def plan(self, n_total: int) -> KernelPlan:
        """This started drive for the compiled loop over ``n_total`` samples."""
        from pad_design.simulation import layout as lay

        b = self.batch
        return _plan(
            lay.DRIVE_OPEN, b,
            [tabulate(self.frequency, self.ts_s, n_total, b), tabulate(self.amp, self.ts_s, 1, b)],
            v_limit=self.v_limit_v, two_pi_ts=2 * math.pi * self.ts_s, psi=self.psi,
        )  # fmt: skip


class VoltageDrive:
    """Apply given stationary-frame voltages V_x(t), V_y(t), sampled and held (no feedback).

    For the rotor-removed frequency-response test (an excitation on one channel) and
    for replaying the voltages of a logged run. Each channel is clipped at ``v_limit_v``.

    Parameters
    ----------
    v_x_v, v_y_v
        Voltage per channel: constant, per-member array or ``fn(t_s)`` (V).
    ts_s
        Sample (hold) period of the output.
    v_limit_v
        Amplifier limit per channel (peak).
    """

    mode = "open"

    def __init__(
        self, v_x_v: Schedule, v_y_v: Schedule, ts_s: float, v_limit_v: float = math.inf
    ) -> None:
        if not (isinstance(ts_s, (int, float)) and ts_s > 0 and math.isfinite(ts_s)):
            raise InputError(f"ts_s = {ts_s!r} s; it must be a finite number > 0")
        self.v_x_v, self.v_y_v = v_x_v, v_y_v
        self.ts_s = float(ts_s)
        self.v_limit_v = v_limit_v
        self.initial_vd_v = 0.0

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset for a run (the voltages depend on time only)."""
        self.batch = theta0_rad.shape[0]

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray) -> DriveSample:
        """The voltage held over period n."""
        v_x = np.clip(_evaluate(self.v_x_v, t_s, self.batch), -self.v_limit_v, self.v_limit_v)
        v_y = np.clip(_evaluate(self.v_y_v, t_s, self.batch), -self.v_limit_v, self.v_limit_v)
        in_limit = (np.abs(v_x) >= self.v_limit_v) | (np.abs(v_y) >= self.v_limit_v)
        return DriveSample(v_x, v_y, np.arctan2(v_y, v_x), in_limit, np.full(self.batch, np.nan))

    def plan(self, n_total: int) -> KernelPlan:
        """This started drive for the compiled loop over ``n_total`` samples."""
        from pad_design.simulation import layout as lay

        b = self.batch
        return _plan(
            lay.DRIVE_VOLTAGE, b,
            [tabulate(v, self.ts_s, n_total, b) for v in (self.v_x_v, self.v_y_v)],
            v_limit=self.v_limit_v,
        )  # fmt: skip


class AlignmentDrive:
    """The controller's alignment (:meth:`~pad_design.controller.SpeedController.alignment_output`)
    as a drive: the open-loop sweep, then the hold at electric angle 0."""

    mode = "open"

    def __init__(self, controller: SpeedController) -> None:
        self.controller = controller
        self.ts_s = controller.ts_s
        self.initial_vd_v = controller.vd_v

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset for a run (the alignment starts wherever the shaft is)."""
        self.batch = theta0_rad.shape[0]

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray) -> DriveSample:
        """The alignment output of sample n, the same for every member."""
        v_x, v_y = self.controller.alignment_output(n)
        psi = float(self.controller.alignment_angle(n))
        ones = np.ones(self.batch)
        return DriveSample(
            float(v_x) * ones,
            float(v_y) * ones,
            psi * ones,
            np.zeros(self.batch, bool),
            np.full(self.batch, np.nan),
        )


def tuned_controller(
    params,
    bandwidth_hz: float = 13.0,
    vd_v: float | None = None,
    controller: str = "i",
    speed_band: float | None = None,
) -> tuple[SpeedController, float]:
    """The tuned speed controller for ``params`` and the 2 % settling time its tuning reports.

    A thin wrapper over :func:`pad_design.tuning.tune` (``controller`` is
    ``"i"``, the paper's integral controller, or ``"pi"``, which cancels the
    mechanical pole: use it with the lever's inertia). ``vd_v`` overrides the
    V_d set-point of ``params`` first; ``speed_band`` is :func:`~pad_design.tuning.tune`'s.
    """
    from pad_design.tuning import tune

    if vd_v is not None:
        params = params.replace(drive={"vd_setpoint_v": float(vd_v)})
    result = tune(params, bandwidth_hz=bandwidth_hz, controller=controller, speed_band=speed_band)
    return result.controller, float(result.settling_s)
