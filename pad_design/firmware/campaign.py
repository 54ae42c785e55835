"""The fault campaign: named faults injected into the simulated rig, in closed loop, on the
controller step as Python runs it and as the firmware's C runs it (float or Q\\ *N*).

Every scenario starts from the paper's Fig. 8 rig (the 30 g lever of 5 cm hanging at
θ = 0, a PI tuned for 20 Hz, V_d = 10 V, the speed ramped to 100 Hz electric in 0.2 s),
injects one fault, and lets a supervisor do what firmware does: 0.1 s after a fault
latches it clears it (``pad_ctrl_clear_fault``); when the clear asks for an alignment
(an encoder fault) it runs one (``pad_ctrl_align_step``) and closes the loop again; each
time the loop closes again the set-point ramps up anew from 0, as at the start. After
``MAX_CLEARS`` clears the fault stays latched: the safe state.

The pass criteria (:class:`CampaignCriteria`), printed with the table:

* **no runaway**: |Ω| never above 1.5 |Ω_ref| plus one count per sample;
* **at most one tooth slipped**;
* a scenario no drive can hold (a load beyond the torque, the lever's peak on half the
  supply) is judged by its end instead: the fault latched, or recovered without a slip;
* the alignment scenarios are judged from the loop's first closing: no drive holds a
  load before it knows its angle (the teeth a released lever slips while the alignment
  searches are reported, not judged);
* **a fault latched when, and only when, the scenario warrants it**;
* **recovered**: a holdable scenario ends in closed loop, its mean speed over the run's
  last shaft turn (at the reference; the lever's torque averages out over a turn) within
  20 % of the reference; the time from the injection to the loop closed for good is
  reported.

Written here rather than with a test framework's parametrisation because users run it:
``pad-design faults`` (table, JSON, plots, exit 1 when a scenario fails) and
:func:`fault_campaign`.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from pad_design.controller.alignment import (
    AlignmentState,
)
from pad_design.controller.float_step import (
    FAULT_NEEDS_ALIGNMENT,
    fault_names,
    step_f32,
)
from pad_design.errors import InputError
from pad_design.params import Load, PadParams, preset

__all__ = [
    "CLEAR_DELAY_S",
    "MAX_CLEARS",
    "SCENARIOS",
    "CampaignCriteria",
    "FaultCampaign",
    "Scenario",
    "ScenarioResult",
    "fault_campaign",
]

#: the supervisor clears a latched fault this long after it latched
CLEAR_DELAY_S = 0.1
#: and gives up (the fault stays latched: the safe state) after this many clears
MAX_CLEARS = 3
#: the rig: Fig. 8's lever (30 g at 5 cm, hanging at θ = 0), 100 Hz electric
LEVER = Load(0.0, 0.0, 0.03, 0.05, math.pi / 2)
REFERENCE_HZ = 100.0
#: the PI's crossover: the 13 Hz design's position stiffness G·Ki (12 mN·m/rad) is weaker
#: than the lever's 14.7 mN·m, and its speed swings to 1.72 x the reference with no fault at
#: all (notes sec. 7); at 20 Hz the swing is 1.47 x, within the runaway criterion
BANDWIDTH_HZ = 20.0
RAMP_S = 0.2
#: long enough for a re-alignment (~1.1 s from the injection), the set-point's ramp and a
#: full turn (1.8 s) after it, over which the recovery is judged
DURATION_S = 5.0
T_INJECT_S = 1.5


@dataclass(frozen=True)
class Scenario:
    """One injected fault.

    Parameters
    ----------
    name, models
        Its name and what it models (one line each).
    expect
        ``"fault"``: a fault must latch; ``"none"``: none may; ``"either"``.
    holdable
        False: no controller can hold it; the run must then end with the fault latched.
    drive
        Drive settings of this scenario's rig (``PadParams.replace(drive=...)``).
    encoder_zero_counts
        What the counter reads at θ = 0 (near a wrap: the wrap scenarios).
    theta0_rad
        The shaft angle at the start (the lever's angle from hanging).
    align
        The run starts with the alignment instead of an aligned controller.
    window_s
        The injection's length, from ``t_inject_s`` (0: one sample).
    ref_value
        The speed reference during the window (NaN, ±inf).
    glitch_counts
        Added to the counter's reading for one sample.
    stuck
        The reading frozen during the window.
    reversed_encoder
        The counter counts down as the shaft turns forward (the whole run).
    supply_factor
        The amplifiers' limit times this during the window.
    channel_rail
        Channel x driven to its +limit during the window.
    torque_nm
        An extra load torque from the injection on (N·m).
    t_inject_s
        When the fault is injected (default ``T_INJECT_S``, where the lever's torque is
        near its assisting peak); ``dataclasses.replace`` a scenario to move it.
    """

    name: str
    models: str
    expect: str = "none"
    holdable: bool = True
    drive: tuple[tuple[str, object], ...] = ()
    encoder_zero_counts: int = 0
    theta0_rad: float = 0.0
    align: bool = False
    window_s: float = 0.0
    ref_value: float | None = None
    glitch_counts: int = 0
    stuck: bool = False
    reversed_encoder: bool = False
    supply_factor: float = 1.0
    channel_rail: bool = False
    torque_nm: float = 0.0
    t_inject_s: float = T_INJECT_S


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("nominal", "no fault: the rig as it is (the reference run)"),
    Scenario("ref_nan", "a NaN speed reference for 10 ms (a broken set-point path)",
             "fault", window_s=0.01, ref_value=math.nan),
    Scenario("ref_+inf", "+inf speed reference for 10 ms", "fault", window_s=0.01,
             ref_value=math.inf),
    Scenario("ref_-inf", "-inf speed reference for 10 ms", "fault", window_s=0.01,
             ref_value=-math.inf),
    Scenario("glitch_1", "one reading 1 count off (noise: not detectable, harmless)",
             glitch_counts=1),
    Scenario("glitch_40", "one reading 40 counts off (beyond the verified top rate)",
             "fault", glitch_counts=40),
    Scenario("glitch_225", "one reading an electric turn off", "fault", glitch_counts=225),
    Scenario("glitch_10000", "one reading a quarter revolution off", "fault",
             glitch_counts=10_000),
    Scenario("stuck_10ms", "the reading frozen for 10 ms (shorter than the stuck check)",
             "either", window_s=0.01, stuck=True),
    Scenario("stuck_100ms", "the reading frozen for 100 ms", "fault", window_s=0.1,
             stuck=True),
    Scenario("reversed", "the encoder wired backwards, found by the alignment", "fault",
             holdable=False, align=True, reversed_encoder=True),
    Scenario("wrap_16bit", "a 16-bit counter, crossing its wrap under load",
             drive=(("counter_bits", 16),), encoder_zero_counts=2**15 - 3000),
    Scenario("wrap_32bit", "a 32-bit counter starting 3000 counts below 2^31",
             encoder_zero_counts=2**31 - 3000),
    Scenario("modulus_cpr", "a counter that counts 0 .. CPR-1 (eQEP QPOSMAX = CPR-1)",
             drive=(("counter_modulus", 40_000),), encoder_zero_counts=39_000),
    Scenario("align_0deg", "the alignment with the lever hanging (θ0 = 0)", align=True),
    Scenario("align_45deg", "the alignment with the lever released at 45°", align=True,
             theta0_rad=math.pi / 4),
    Scenario("align_90deg", "the alignment with the lever released horizontal", align=True,
             theta0_rad=math.pi / 2),
    Scenario("channel_rail", "channel x at its +limit for 5 ms (a stuck amplifier)",
             "either", window_s=0.005, channel_rail=True),
    Scenario("supply_half", "the amplifiers' limit halved for 50 ms, the lever at its peak "
             "(25 V carry 9.3 mN·m of its 14.7)", "either", holdable=False, window_s=0.05,
             supply_factor=0.5),
    Scenario("over_torque", "a 30 mN·m load step: twice what the motor can give", "fault",
             holdable=False, torque_nm=-0.03),
)  # fmt: skip


#: the step implementations: the numpy step, the firmware's C (the core's built-in
#: pad_controller.c, or a directory's)
STEPS = ("python", "c")
#: the supervisor's modes of a member
_RUN, _ALIGN, _FAILED = 0, 1, 2


@dataclass(frozen=True)
class CampaignCriteria:
    """The campaign's pass criteria (see the module's docstring)."""

    runaway_factor: float = 1.5
    max_teeth_slipped: int = 1
    # the lever swings the speed 0.6-1.47 x the reference within a turn in the nominal run:
    # the mean is judged over the run's last turn (at the reference), where the lever's
    # torque averages out, and only that window, so the verdict does not hang on its phase
    recovered_band: float = 0.2

    def lines(self) -> list[str]:
        """The criteria as printed with the table."""
        return [
            f"no runaway: |Omega| <= {self.runaway_factor:g} |Omega_ref| + one count per sample",
            f"teeth slipped <= {self.max_teeth_slipped} (alignments: from the loop's first "
            "closing)",
            "a scenario no drive can hold: the fault latched at the end, or recovered "
            "without a slip",
            "a fault latched when, and only when, the scenario warrants it",
            "recovered: closed loop at the end, mean speed over the run's last shaft turn "
            f"within {self.recovered_band:.0%} of the reference",
        ]


class SupervisedDrive:
    """The rig of the campaign: the controller's step (or its alignment) each sample, the
    faults injected at the counter, the reference and the amplifiers, and the supervisor
    that clears and re-aligns; a member per scenario (all with the same controller)."""

    mode = "vector"

    def __init__(self, controller, scenarios, step="python", q_bits=None, firmware=None):
        from pad_design.simulation import kernel

        self.controller, self.scenarios = controller, tuple(scenarios)
        self.step_kind, self.firmware = step, firmware
        self.fixed = None if q_bits is None else controller.fixed_point(q_bits)
        self.ts_s = controller.ts_s
        self.initial_vd_v = controller.vd_v
        self.top_rad_s = 2 * math.pi * REFERENCE_HZ / controller.gear_ratio
        self.speed_ref = self.top_rad_s
        self._kernel = kernel
        s = self.scenarios
        self.zero = np.array([x.encoder_zero_counts for x in s], np.int64)
        self.wiring = np.array([-1 if x.reversed_encoder else 1 for x in s], np.int64)
        # the injections per member, as arrays (the per-sample work stays vectorised)
        self.lo = np.array([round(x.t_inject_s / self.ts_s) for x in s], np.int64)
        self.hi = self.lo + np.array([max(round(x.window_s / self.ts_s), 1) for x in s])
        self.glitch = np.array([x.glitch_counts for x in s], np.int64)
        self.stuck = np.array([x.stuck for x in s])
        self.bad_ref = np.array([x.ref_value is not None for x in s])
        self.ref_value = np.array([0.0 if x.ref_value is None else x.ref_value for x in s],
                                  np.float32)  # fmt: skip
        self.rail = np.array([x.channel_rail for x in s])
        self.supply = np.array([x.supply_factor for x in s])

    # ---- the counter as wired, and the faults injected into it
    def _counter(self, theta):
        shaft = np.floor(theta * (self.controller.counts_per_rev / (2 * math.pi))).astype(np.int64)
        return shaft * self.wiring * self.controller.encoder_direction + self.zero

    def start(self, theta0_rad: np.ndarray) -> None:
        """Reset the run: aligned members with the offset of the true zero, the others at
        the start of their alignment."""
        ctl, b = self.controller, theta0_rad.shape[0]
        self.batch = b
        c0 = self._counter(theta0_rad)
        pos0 = c0 * ctl.encoder_direction
        offset = np.mod(-self.zero * ctl.encoder_direction, ctl.counts_per_rev)
        make = ctl.init_state if self.fixed is None else self.fixed.init_state
        self.state = make(b, counts=c0, position=pos0, offset=offset)
        self.mode_now = np.array([_ALIGN if x.align else _RUN for x in self.scenarios])
        self.state.offset = np.where(self.mode_now == _ALIGN, 0, self.state.offset)
        self.align = AlignmentState.start(b)
        self.frozen = c0.copy()
        self.since = np.full(b, np.nan)
        self.clears = np.zeros(b, np.int64)
        self.resumed = np.zeros(b)  # when the loop last closed after a fault
        # before t = 0 the drive held V_d along the measured angle (the aligned members)
        alpha = np.asarray(ctl.electric_angle(self.state.position + self.state.offset,
                                              np.zeros(b, np.float32)), float)  # fmt: skip
        held = np.where(self.mode_now == _RUN, ctl.vd_v, 0.0)
        hold = (held * np.cos(alpha), held * np.sin(alpha), np.zeros(b))
        self.queue = deque([hold] * ctl.delay_samples)
        self.log_fault: list[np.ndarray] = []
        self.log_mode: list[np.ndarray] = []
        self.log_stall: list[np.ndarray] = []  # the stall count, per sample

    def _reading(self, n, theta):
        counts = self._counter(theta) + np.where(n == self.lo, self.glitch, 0)
        self.frozen = np.where(self.stuck & (n == self.lo), counts, self.frozen)
        return np.where(self.stuck & (self.lo <= n) & (n < self.hi), self.frozen, counts)

    def _reference(self, n, t_s):
        # the set-point ramps up at the start and again each time the loop closes after a
        # fault (a clear, or an alignment's end), as a drive's ramp generator does
        ramp = np.minimum((t_s - self.resumed) / RAMP_S, 1.0)
        ref = (self.top_rad_s * ramp).astype(np.float32)
        return np.where(self.bad_ref & (self.lo <= n) & (n < self.hi), self.ref_value, ref)

    def _supervise(self, counts):
        """Clear a fault CLEAR_DELAY_S after it latched (at most MAX_CLEARS times); an
        encoder fault's clear starts a re-alignment from the hold
        (``pad_ctrl_align_from_hold``)."""
        st, t = self.state, self._t
        run = self.mode_now == _RUN
        faulted = run & (st.fault != 0)
        self.since = np.where(faulted & np.isnan(self.since), t, self.since)
        due = faulted & (t - self.since >= CLEAR_DELAY_S - 1e-12) & (self.clears < MAX_CLEARS)
        if not due.any():
            return
        before = st.fault.copy()
        st.clear_fault()
        st.fault = np.where(due, st.fault, before).astype(np.uint8)
        due &= st.fault != before  # refused while the reaction's stop still turns
        self.clears += due
        self.resumed = np.where(due, t, self.resumed)
        self.since = np.where(due, np.nan, self.since)
        realign = due & ((st.fault & FAULT_NEEDS_ALIGNMENT) != 0)
        if realign.any():
            self.mode_now = np.where(realign, _ALIGN, self.mode_now)
            fresh = AlignmentState.from_hold(st)
            for name in ("phase", "n", "rest", "mark", "base"):
                setattr(self.align, name, np.where(realign, getattr(fresh, name),
                                                   getattr(self.align, name)))  # fmt: skip

    def _copy(self):
        return replace(self.state, **{
            f: np.array(getattr(self.state, f), copy=True)
            for f in self.state.__dataclass_fields__
        })  # fmt: skip

    def _closed_loop(self, state, counts, ref):
        ctl, k = self.controller, self._kernel
        if self.fixed is None:
            impl = step_f32
            if self.step_kind == "c":
                from functools import partial

                impl = partial(k.controller_step, firmware=self.firmware)
            return ctl.step(state, counts, ref, impl=impl)
        if self.step_kind == "c":
            return k.q_controller_step(self.fixed, state, counts, ref, firmware=self.firmware)
        q = self.fixed
        out = q.step(state, counts, q.to_q(ref))
        return tuple(np.float32(np.asarray(o, np.float64) * q.lsb) for o in out)

    def _alignment(self, state, counts):
        ctl, k = self.controller, self._kernel
        if self.step_kind == "c":
            v_x, v_y, status = k.align_step(ctl, state, self.align, counts, fixed=self.fixed,
                                            firmware=self.firmware)  # fmt: skip
            return v_x, v_y, status
        if self.fixed is None:
            return ctl.align_step(state, self.align, counts)
        v_x, v_y, status = self.fixed.align_step(state, self.align, counts)
        lsb = self.fixed.lsb
        return np.float32(v_x * lsb), np.float32(v_y * lsb), status

    def sample(self, n: int, t_s: float, theta_rad: np.ndarray):
        """One sample: read, supervise, step (or align), inject at the amplifiers."""
        from pad_design.simulation.drive import DriveSample

        self._t = t_s
        counts = self._reading(n, theta_rad)
        self._supervise(counts)
        ref = self._reference(n, t_s)
        run = self.mode_now == _RUN
        run_state, align_state = self._copy(), self._copy()
        v_x, v_y, v_q = (np.asarray(v, float) for v in self._closed_loop(run_state, counts, ref))
        a_x, a_y, status = self._alignment(align_state, counts)
        for f in self.state.__dataclass_fields__:
            setattr(self.state, f, np.where(run, getattr(run_state, f), getattr(align_state, f)))
        self.state.fault = self.state.fault.astype(np.uint8)
        v_x = np.where(run, v_x, a_x)
        v_y = np.where(run, v_y, a_y)
        v_q = np.where(run, v_q, 0.0)
        done = ~run & (status == 1)
        failed = ~run & (status == 2)
        self.mode_now = np.where(done, _RUN, np.where(failed, _FAILED, self.mode_now))
        self.resumed = np.where(done, t_s, self.resumed)
        # the amplifiers: a channel at its rail, the supply's limit lowered
        lim = self.controller.v_limit_v
        now = (self.lo <= n) & (n < self.hi)
        v_x = np.where(now & self.rail, lim, v_x)
        cap = np.where(now, lim * self.supply, np.inf)
        v_x, v_y = np.clip(v_x, -cap, cap), np.clip(v_y, -cap, cap)
        self.log_fault.append(self.state.fault.copy())
        self.log_stall.append(self.state.stall.copy())
        self.log_mode.append(self.mode_now.copy())
        self.queue.append((v_x, v_y, v_q))
        o_x, o_y, o_q = self.queue.popleft()
        in_limit = (np.abs(o_x) >= lim) | (np.abs(o_y) >= lim)
        return DriveSample(o_x, o_y, np.arctan2(o_y, o_x), in_limit, o_q)


@dataclass(frozen=True)
class ScenarioResult:
    """One scenario's run and verdict."""

    scenario: Scenario
    step: str
    passed: bool
    reasons: tuple[str, ...]
    max_speed_ratio: float
    teeth_slipped: int
    contact_losses: int
    faults_seen: tuple[str, ...]
    fault_at_end: tuple[str, ...]
    closed_loop_at_end: bool
    mean_speed_ratio_end: float
    recover_s: float  # from the injection to the loop closed for good (NaN: never left it)
    t_s: np.ndarray = field(repr=False)
    speed_rad_s: np.ndarray = field(repr=False)
    fault_word: np.ndarray = field(repr=False)
    reference_rad_s: float = 0.0
    teeth_while_searching: int = 0  # an alignment's slips before the loop first closed

    def to_dict(self) -> dict:
        """The verdict as JSON-ready values (NaN as None)."""

        def num(x):
            return None if not math.isfinite(x) else float(x)

        return {
            "scenario": self.scenario.name,
            "models": self.scenario.models,
            "expect": self.scenario.expect,
            "holdable": self.scenario.holdable,
            "step": self.step,
            "passed": self.passed,
            "reasons": list(self.reasons),
            "max_speed_ratio": num(self.max_speed_ratio),
            "teeth_slipped": self.teeth_slipped,
            "contact_losses": self.contact_losses,
            "faults_seen": list(self.faults_seen),
            "fault_at_end": list(self.fault_at_end),
            "closed_loop_at_end": self.closed_loop_at_end,
            "mean_speed_ratio_end": num(self.mean_speed_ratio_end),
            "recover_s": num(self.recover_s),
            "teeth_while_searching": self.teeth_while_searching,
        }


def _verdict(sc: Scenario, step: str, criteria: CampaignCriteria, ts: float, ref: float,
             speed_scale, theta, teeth, losses, faults, modes,
             teeth_searching=0) -> ScenarioResult:  # fmt: skip
    t = np.arange(theta.size) * ts
    speed = np.diff(theta, prepend=theta[0]) / ts
    window = max(round(1e-3 / ts), 1)  # 1 ms mean: the encoder-free shaft speed
    smooth = np.convolve(speed, np.ones(window) / window, mode="same")
    closed_at = np.flatnonzero(modes == _RUN)
    judged = t >= (t[closed_at[0]] if closed_at.size else t[-1])  # after the search
    limit = criteria.runaway_factor * ref + speed_scale
    max_ratio = float(np.max(np.abs(smooth[judged])) / ref)
    teeth = int(teeth) - int(teeth_searching)
    seen_word = int(np.bitwise_or.reduce(faults))
    end_word = int(faults[-1])
    closed = bool(modes[-1] == _RUN and end_word == 0)
    tail = t > t[-1] - 2 * math.pi / ref  # the last turn at the reference
    mean_end = float(np.mean(speed[tail]) / ref)
    recovered = closed and abs(mean_end - 1) <= criteria.recovered_band
    n0 = round(sc.t_inject_s / ts)
    good = (modes == _RUN) & (faults == 0)
    bad_after = np.flatnonzero(~good[n0:])
    if bad_after.size == 0:
        recover = math.nan  # never left closed loop
    elif closed:
        recover = float((n0 + bad_after[-1] + 1) * ts - sc.t_inject_s)
    else:
        recover = math.inf
    reasons = []
    if sc.expect == "fault" and seen_word == 0:
        reasons.append("no fault latched")
    if sc.expect == "none" and seen_word != 0:
        reasons.append(f"a fault latched: {', '.join(fault_names(seen_word))}")
    if sc.holdable:
        if np.max(np.abs(smooth[judged])) > limit:
            reasons.append(f"runaway: |Omega| reached {max_ratio:.2f} x the reference")
        if teeth > criteria.max_teeth_slipped:
            reasons.append(f"{teeth} teeth slipped")
        if not closed:
            reasons.append("not back in closed loop at the end")
        elif not recovered:
            reasons.append(f"the speed at the end is {mean_end:.2f} x the reference")
    elif end_word == 0 and not (recovered and teeth <= criteria.max_teeth_slipped):
        reasons.append("cannot be held, and ends neither latched nor recovered without a slip")
    return ScenarioResult(
        sc, step, not reasons, tuple(reasons), max_ratio, teeth, int(losses),
        tuple(fault_names(seen_word)), tuple(fault_names(end_word)), closed, mean_end,
        recover, t, speed, faults, ref, int(teeth_searching),
    )  # fmt: skip


def _group(scenarios):
    groups: dict[tuple, list[Scenario]] = {}
    for sc in scenarios:
        groups.setdefault(sc.drive, []).append(sc)
    return groups


def rig_controller(params: PadParams, drive: tuple = ()):
    """The campaign's controller: a PI tuned for ``BANDWIDTH_HZ`` on Fig. 8's rig (V_d
    10 V, the lever) over 0 and 100 Hz electric, with the scenario's drive settings."""
    from pad_design.tuning import tune

    rig = params.replace(load={"lever_mass_kg": LEVER.lever_mass_kg,
                               "lever_length_m": LEVER.lever_length_m},
                         drive=dict(drive))  # fmt: skip
    return tune(rig, BANDWIDTH_HZ, controller="pi", speeds_hz=(0.0, REFERENCE_HZ)).controller


def run_scenarios(scenarios, step: str = "python", q_bits: int | None = None,
                  firmware_dir: str | os.PathLike[str] | None = None,
                  params: PadParams | None = None, criteria: CampaignCriteria | None = None,
                  duration_s: float = DURATION_S,
                  controller_fn=None) -> list[ScenarioResult]:  # fmt: skip
    """Run ``scenarios`` on one step implementation; see :func:`fault_campaign`
    (``controller_fn(params, drive)``: the controller instead of :func:`rig_controller`)."""
    from pad_design.simulation.drive import _firmware
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    params = preset() if params is None else params
    criteria = criteria or CampaignCriteria()
    out = {}
    for drive_set, group in _group(scenarios).items():
        ctl = (controller_fn or rig_controller)(params, drive_set)
        firmware = None
        if firmware_dir is not None:
            firmware = _firmware(ctl, firmware_dir, q_bits)
        kind = "c" if (step == "c" or firmware is not None) else "python"
        drive = SupervisedDrive(ctl, group, kind, q_bits, firmware)
        torques = np.array([sc.torque_nm for sc in group])
        t_on = np.array([sc.t_inject_s for sc in group])

        def torque_fn(t_s, theta, omega, torques=torques, t_on=t_on):
            return np.where(t_s >= t_on, torques, 0.0)

        model = PadModel(params, len(group), loads=LEVER,
                         torque_fn=torque_fn if np.any(torques) else None)  # fmt: skip
        theta0 = np.array([sc.theta0_rad for sc in group])
        run = simulate(model, drive, duration_s, theta0_rad=theta0)
        faults = np.array(drive.log_fault)
        modes = np.array(drive.log_mode)
        # the teeth a load slips while the drive searches for its angle (the alignment's
        # first loop closing): the same deterministic run, stopped there
        searching = np.zeros(len(group), np.int64)
        for i, sc in enumerate(group):
            closes = np.flatnonzero(modes[:, i] == _RUN)
            if sc.align and closes.size and closes[0] > 0:
                again = SupervisedDrive(ctl, group, kind, q_bits, firmware)
                prefix = simulate(model, again, closes[0] * ctl.ts_s, theta0_rad=theta0,
                                  record_every=0)  # fmt: skip
                searching[i] = prefix.teeth_slipped_abs[i]
        scale = float(ctl.constants["speed_scale"])
        for i, sc in enumerate(group):
            out[sc.name] = _verdict(
                sc, step if firmware is None else f"firmware:{firmware_dir}", criteria,
                ctl.ts_s, drive.top_rad_s, scale, run["theta"][:, i],
                run.teeth_slipped_abs[i], run.contact_losses[i], faults[:, i], modes[:, i],
                searching[i],
            )  # fmt: skip
    return [out[sc.name] for sc in scenarios]


@dataclass(frozen=True)
class FaultCampaign:
    """The campaign's verdicts: one :class:`ScenarioResult` per scenario and step."""

    results: tuple[ScenarioResult, ...]
    criteria: CampaignCriteria

    @property
    def passed(self) -> bool:
        """Every scenario passed on every step."""
        return all(r.passed for r in self.results)

    def same_verdicts(self) -> bool:
        """Every scenario got the same verdict, faults seen and teeth on every step."""
        by = {}
        for r in self.results:
            by.setdefault(r.scenario.name, set()).add(
                (r.passed, r.faults_seen, r.fault_at_end, r.teeth_slipped)
            )
        return all(len(v) == 1 for v in by.values())

    def table(self) -> str:
        """The criteria and one line per scenario and step."""
        lines = ["pass criteria:", *(f"  - {c}" for c in self.criteria.lines()), ""]
        lines.append(
            f"{'scenario':14} {'step':10} {'verdict':7} {'max|W|/ref':>10} {'slips':>5} "
            f"{'faults seen':34} {'recover s':>9}  reasons"
        )
        for r in self.results:
            rec = "-" if not math.isfinite(r.recover_s) else f"{r.recover_s:.3f}"
            lines.append(
                f"{r.scenario.name:14} {r.step[:10]:10} {'PASS' if r.passed else 'FAIL':7} "
                f"{r.max_speed_ratio:10.2f} {r.teeth_slipped:5d} "
                f"{','.join(r.faults_seen) or '-':34} {rec:>9}  {'; '.join(r.reasons)}"
            )
        lines.append("")
        lines.append(f"result: {'PASS' if self.passed else 'FAIL'}"
                     + ("" if self.same_verdicts() else " (the steps disagree)"))  # fmt: skip
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready: the criteria, the verdicts, pass."""
        return {
            "criteria": self.criteria.lines(),
            "passed": self.passed,
            "same_verdicts": self.same_verdicts(),
            "scenarios": [r.to_dict() for r in self.results],
        }

    def plot(self, names=None, axes=None):
        """Shaft speed over the reference, and the fault word, of ``names`` (default all
        of the first step); returns the figure."""
        import matplotlib.pyplot as plt

        first = self.results[0].step
        chosen = [r for r in self.results if r.step == first
                  and (names is None or r.scenario.name in names)]  # fmt: skip
        if axes is None:
            fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        else:
            fig = axes[0].figure
        for r in chosen:
            axes[0].plot(r.t_s, r.speed_rad_s / r.reference_rad_s, lw=0.7, label=r.scenario.name)
            axes[1].step(r.t_s, r.fault_word, lw=0.7)
        axes[0].axhline(self.criteria.runaway_factor, color="k", ls=":", lw=0.7)
        axes[0].set_ylabel("Ω / Ω_ref")
        axes[1].set_ylabel("fault word")
        axes[1].set_xlabel("t (s)")
        axes[0].legend(fontsize=6, ncol=3)
        return fig


def fault_campaign(
    scenarios=None,
    steps=STEPS,
    q_bits: int | None = None,
    firmware_dir: str | os.PathLike[str] | None = None,
    params: PadParams | None = None,
    criteria: CampaignCriteria | None = None,
    duration_s: float = DURATION_S,
) -> FaultCampaign:
    """Inject every scenario into the simulated rig in closed loop and judge it.

    Parameters
    ----------
    scenarios
        :class:`Scenario` objects or names (default ``SCENARIOS``).
    steps
        ``"python"`` (the numpy step) and/or ``"c"`` (the firmware's C in the core).
    q_bits
        Run the fixed-point twin (Q\\ *q_bits*) instead of the float32 step.
    firmware_dir
        A firmware directory (``tune --header DIR/pad_gains.h --reference-c DIR``, float
        or ``--format qN`` with ``q_bits``) whose C step and alignment run instead: the
        rig's controller settings (loop rate, encoder, delay) must match its header.
    params
        The motor (default the preset).

    Returns
    -------
    FaultCampaign

    Raises
    ------
    InputError
        An unknown scenario or step.
    """
    known = {s.name: s for s in SCENARIOS}
    chosen = []
    for s in SCENARIOS if scenarios is None else scenarios:
        if isinstance(s, str):
            if s not in known:
                raise InputError(f"scenario {s!r} is not one of {', '.join(known)}")
            s = known[s]
        chosen.append(s)
    if not chosen:
        raise InputError("no scenario given")
    steps = (steps,) if isinstance(steps, str) else tuple(steps)
    bad = [s for s in steps if s not in STEPS]
    if bad or not steps:
        raise InputError(f"steps {bad or steps!r}: allowed {', '.join(STEPS)}")
    if firmware_dir is not None:
        steps = ("c",)
    criteria = criteria or CampaignCriteria()
    results = []
    for step in steps:
        results += run_scenarios(chosen, step, q_bits, firmware_dir, params, criteria,
                                 duration_s)  # fmt: skip
    return FaultCampaign(tuple(results), criteria)
