"""Discrete-aware tuning of the speed controller for a requested crossover frequency.

About 440 lines: the gain solution and the result object (its report formatting is
:mod:`pad_design.tuning_report`, its figures :mod:`pad_design.plotting.loop`).

The gain is solved on the sampled loop ``L(z) = C(z)(1 − z⁻¹)/T_s · z^(−d) · P_θ(z)``
(:class:`pad_design.loop.DiscreteLoop`) so that ``|L(e^{jω_c T_s})| = 1`` at the
requested ω_c, at the design speed (default standstill). Both controllers are
linear in Ki for a fixed Kp/Ki, so the gain follows directly from the loop
evaluated with Ki = 1:

* ``"i"``: the paper's integral controller V_q = Ki ∫(Ω_ref − Ω) dt (sec. IV-B);
  with the backward-difference speed this is the position loop Ki·(θ_ref − θ);
* ``"pi"``: Kp/Ki = J/B, which cancels the mechanical pole B/J of the shaft
  (13b); useful when a lever or added inertia drops that pole below the crossover.

The result is verified over the speed grid by :func:`pad_design.verification.verify`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pad_design.contact import (
    DEFAULT_CONTACT_MARGIN_N,
    ContactPoint,
    contact_margins,
    design_load_torque_nm,
)
from pad_design.controller import SpeedController
from pad_design.errors import InfeasibleError, InputError
from pad_design.load_tuning import (
    StiffnessPoint,
    design_for_band,
    verify_load_stiffness,
)
from pad_design.loop import DiscreteLoop
from pad_design.margins import LoopMargins, loop_margins
from pad_design.model import RigidCoefficients, rigid_coefficients
from pad_design.params import PadParams
from pad_design.plant import asymmetry_stiffness_nm_per_rad
from pad_design.sampled_plant import sampled_plant_matrices
from pad_design.units import as_real
from pad_design.vd_schedule import (
    VdScheduleCheck,
    design_vd_schedule,
    verify_vd_schedule,
    with_vd_schedule,
)
from pad_design.verification import (
    DEFAULT_SPEEDS_HZ,
    SETTLING_BAND,
    STEP_ELECTRIC_HZ,
    Criteria,
    SpeedPoint,
    horizon_s,
    loop_grid,
    simulate_steps,
    time_to_band_s,
    verify,
)

__all__ = [
    "CONTROLLERS",
    "TuningResult",
    "bandwidth_for_settling",
    "design_controller",
    "max_bandwidth_hz",
    "settling_time_s",
    "tune",
]

CONTROLLERS = {"i": "integral", "pi": "PI (Kp/Ki = J/B)"}
#: the largest crossover accepted, as a fraction of the sample rate
BANDWIDTH_CAP_FRACTION = 0.1
#: the largest verification grid (each speed costs a period-map linearisation)
MAX_GRID_SPEEDS = 200


def max_bandwidth_hz(params: PadParams) -> float:
    """The largest crossover the tuner accepts: f_s / 10."""
    return BANDWIDTH_CAP_FRACTION * params.drive.sample_rate_hz


def _check_bandwidth(params: PadParams, bandwidth_hz: float) -> None:
    cap = max_bandwidth_hz(params)
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise InputError(
            f"bandwidth {bandwidth_hz:g} Hz must be > 0; the largest feasible "
            f"bandwidth is {cap:g} Hz (f_s/10)"
        )
    if bandwidth_hz > cap:
        raise InfeasibleError(
            f"bandwidth {bandwidth_hz:.10g} Hz is above f_s/10 = {cap:.10g} Hz at "
            f"f_s = {params.drive.sample_rate_hz:g} Hz; the largest feasible "
            f"bandwidth is {cap:g} Hz"
        )


def design_controller(
    params: PadParams, bandwidth_hz: float, controller: str = "i", design_speed_hz: float = 0.0
) -> SpeedController:
    """The controller whose sampled loop crosses |L| = 1 at ``bandwidth_hz``.

    Parameters
    ----------
    params
        Parameter set.
    bandwidth_hz
        Requested gain-crossover frequency of the discrete open loop (Hz).
    controller
        ``"i"`` (integral) or ``"pi"`` (Kp/Ki = J/B).
    design_speed_hz
        Electric speed at which the loop is solved (Hz).

    Returns
    -------
    SpeedController
    """
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise InputError(f"controller {controller!r} is not one of {', '.join(CONTROLLERS)}")
    bandwidth_hz = as_real(bandwidth_hz, "bandwidth_hz")
    _check_bandwidth(params, bandwidth_hz)
    rc = rigid_coefficients(params)
    ratio_s = rc.inertia_kgm2 / rc.damping_nms if controller == "pi" else 0.0
    unit = SpeedController.from_params(params, 1.0, ratio_s)
    omega_e = 2 * math.pi * design_speed_hz
    loop = DiscreteLoop(sampled_plant_matrices(params, omega_e, vd_v=unit.vd_v), unit)
    gain_at_unit = abs(loop.response(np.array([2 * math.pi * bandwidth_hz]))[0])
    ki = 1.0 / gain_at_unit  # |L| is linear in Ki for a fixed Kp/Ki
    return SpeedController.from_params(params, ki, ki * ratio_s)


def design_margins(
    params: PadParams, controller: SpeedController, design_speed_hz: float = 0.0
) -> LoopMargins:
    """Margins of the discrete loop at the design speed (the loop the gain is solved on).

    Used by :func:`tune` and by the firmware header, e.g. to recompute the
    crossover after the gains are quantised.
    """
    plant = sampled_plant_matrices(params, 2 * math.pi * design_speed_hz, vd_v=controller.vd_v)
    loop = DiscreteLoop(plant, controller)
    return loop_margins(loop.response, loop_grid(params, design_speed_hz), nyquist=True)


def _fmt(x: float, spec: str, none: str = "—") -> str:
    return none if x is None or not math.isfinite(x) else format(x, spec)


def _num(x: float | None) -> float | None:
    """JSON-safe float (NaN and ±inf become null)."""
    return float(x) if x is not None and math.isfinite(x) else None


def _hz(w_rad_s: float) -> float:
    return w_rad_s / (2 * math.pi)


@dataclass
class TuningResult:
    """A tuned and verified speed controller, with everything a report or header needs.

    Attributes
    ----------
    params
        The parameter set tuned for.
    controller
        The tuned :class:`~pad_design.controller.SpeedController` (gains, limits, scalings).
    controller_kind
        ``"i"`` or ``"pi"``.
    bandwidth_hz
        The requested gain crossover.
    design_speed_hz
        Electric speed at which the gain was solved.
    design_margins
        Margins of the loop at the design speed (its ``crossover_w_rad_s`` is the
        achieved crossover).
    points
        Verification at each grid speed.
    criteria
        Pass criteria used.
    asymmetry_stiffness_nm_per_rad
        Amplitude k²ρ²|K_x − K_y| of the 2α stiffness of the x/y asymmetry.
    contact
        The sampled contact margin at each grid speed under the design load
        (:func:`pad_design.contact.contact_margins`); a point below the margin fails.
    contact_rated
        The same at the motor's rated torque (braking), for information.
    command_line
        The command line that produced this result (None from the API).
    vd_schedule_check
        With ``tune(..., vd_schedule=True)``: the V_d schedule against the contact margin
        on a dense grid (:class:`pad_design.vd_schedule.VdScheduleCheck`); None otherwise.
    load_stiffness
        With a lever: the loop at each grid speed over the lever's stiffness range
        (:class:`pad_design.load_tuning.StiffnessPoint`); a failed point fails the design.
    speed_band
        The speed band the lever's ripple is held to (a share of the reference), None
        when not asked.
    """

    params: PadParams
    controller: SpeedController
    controller_kind: str
    bandwidth_hz: float
    design_speed_hz: float
    design_margins: LoopMargins
    points: list[SpeedPoint]
    criteria: Criteria
    asymmetry_stiffness_nm_per_rad: float
    contact: list[ContactPoint] = field(default_factory=list)
    contact_rated: list[ContactPoint] = field(default_factory=list)
    command_line: str | None = None
    vd_schedule_check: VdScheduleCheck | None = None
    load_stiffness: list[StiffnessPoint] = field(default_factory=list)
    speed_band: float | None = None
    rigid: RigidCoefficients = field(init=False)

    def __post_init__(self) -> None:
        self.rigid = rigid_coefficients(self.params)

    @property
    def crossover_hz(self) -> float:
        """Achieved gain crossover of the discrete loop at the design speed (Hz)."""
        return _hz(self.design_margins.crossover_w_rad_s)

    @property
    def passed(self) -> bool:
        """True when every grid point is stable, meets every criterion and keeps contact
        (and a V_d schedule, if designed, keeps it wherever the constant V_d does)."""
        schedule_ok = self.vd_schedule_check is None or self.vd_schedule_check.passed
        return (
            all(p.passed for p in self.points)
            and all(c.passed for c in self.contact)
            and all(p.passed for p in self.load_stiffness)
        ) and schedule_ok

    @property
    def failures(self) -> list[str]:
        """Every failed criterion, naming the speed and frequency (or the load)."""
        out = [f for p in self.points for f in p.failures]
        out += [c.failure() for c in self.contact if not c.passed]
        out += [p.failure() for p in self.load_stiffness if not p.passed]
        chk = self.vd_schedule_check
        if chk is not None and not chk.passed:
            out.append(
                f"V_d schedule: engagement margin {chk.worst_margin_n * 1e3:.3g} mN at "
                f"{chk.worst_speed_hz:.4g} Hz electric, |V_q| {chk.worst_vq_v:.3g} V "
                f"(asked {chk.margin_n * 1e3:.3g} mN)"
            )
        return out

    @property
    def count_ripple_v(self) -> float:
        """V_q step that one encoder count of Ω_meas causes, (Kp + Ki·T_s)·2π/(CPR·T_s) (V)."""
        c = self.controller
        one_count_rad_s = 2 * math.pi / (c.counts_per_rev * c.ts_s)
        return (c.kp_v_s_per_rad + c.ki_v_per_rad * c.ts_s) * one_count_rad_s

    @property
    def controller_label(self) -> str:
        """The controller kind in words (``"integral"``, ``"PI (Kp/Ki = J/B)"``)."""
        return CONTROLLERS[self.controller_kind]

    def crossover_of_hz(self, controller: SpeedController) -> float:
        """Crossover (Hz) of ``controller`` on this result's design loop and grid.

        The firmware header uses it for the crossover after the gains are quantised.
        """
        margins = design_margins(self.params, controller, self.design_speed_hz)
        return margins.crossover_w_rad_s / (2 * math.pi)

    @property
    def settling_band_rad_s(self) -> float:
        """Half-width of the 2 % settling band of the verification's speed step (rad/s)."""
        step = next((p.step for p in self.points if p.step), None)
        return SETTLING_BAND * step.step_rad_s if step else math.nan

    @property
    def encoder_resolves_settling(self) -> bool:
        """True when one encoder count per sample is within the 2 % settling band.

        When it is not (the preset: 0.63 rad/s against 0.07 rad/s), the last 2 % of a
        step is below what Ω_meas resolves: the speed sits on whole count rates, the
        angle prediction's quantisation locks it there for a while (V_d's synchronous
        stiffness, docs/tuning.md), and the bench settles later than the linear
        figure. With an encoder that resolves the band the simulator settles within
        10 % of the linear figure at 0–700 Hz electric
        (tests/test_engaged_plant_vs_simulator.py).
        """
        c = self.controller
        return 2 * math.pi / (c.counts_per_rev * c.ts_s) <= self.settling_band_rad_s

    def _slack(self, p: SpeedPoint) -> float:
        if not p.stable:
            return -math.inf
        c, m = self.criteria, p.margins
        gm_db = m.gm_db if math.isfinite(m.gm_db) else math.inf
        gm_slack = gm_db / c.gm_min_db - 1 if c.gm_min_db > 0 else (gm_db >= 0) - 1.0
        return min(m.pm_deg / c.pm_min_deg - 1, gm_slack, c.ms_max / m.ms - 1)

    @property
    def worst(self) -> SpeedPoint:
        """The grid point with the least relative slack to the criteria."""
        return min(self.points, key=self._slack)

    @property
    def settling_s(self) -> float:
        """2 % settling time of the speed step at the design speed (or the first grid point)."""
        point = next((p for p in self.points if p.f_e_hz == self.design_speed_hz), self.points[0])
        return point.step.settling_s if point.step else math.nan

    # ------------------------------------------------------------------ report
    def plot_bode(self, axes=None):
        """Bode of the loop at every grid speed, crossover, PM and GM marked; returns the axes.

        See :func:`pad_design.plotting.loop.plot_bode` (matplotlib is imported here).
        """
        from pad_design.plotting.loop import plot_bode

        return plot_bode(self, axes)

    def plot_nyquist(self, ax=None):
        """Nyquist of the loop at every grid speed with the 1/Ms circle; returns the axes."""
        from pad_design.plotting.loop import plot_nyquist

        return plot_nyquist(self, ax)

    def plot_steps(self, axes=None):
        """Speed-reference and load steps (linear) with the ±2 % band; returns the axes."""
        from pad_design.plotting.loop import plot_steps

        return plot_steps(self, axes)

    def table(self) -> str:
        """A readable report: gains, crossover, margins per speed, pass/fail, worst point."""
        from pad_design.tuning_report import report_table

        return report_table(self)

    def to_json(self) -> dict[str, Any]:
        """The table plus plant, gains and per-speed margins; SI, the unit named in each key."""
        from pad_design.tuning_report import report_json

        return report_json(self)


def _check_speeds(params: PadParams, speeds_hz: Sequence[float]) -> tuple[float, ...]:
    if isinstance(speeds_hz, (str, bytes)) or not hasattr(speeds_hz, "__len__"):
        raise InputError(
            f"speeds_hz must be a sequence of electric speeds (Hz), got {speeds_hz!r}"
        )
    if len(speeds_hz) > MAX_GRID_SPEEDS:
        raise InputError(
            f"the speed grid has {len(speeds_hz)} speeds; at most {MAX_GRID_SPEEDS} "
            "(each costs a period-map linearisation and a margin search)"
        )
    speeds = tuple(as_real(s, "speed in the grid (Hz)") for s in speeds_hz)
    nyquist_hz = 0.5 * params.drive.sample_rate_hz
    if not speeds:
        raise InputError("the speed grid is empty; give at least one electric speed ≥ 0 Hz")
    for s in speeds:
        if not 0 <= s <= nyquist_hz:
            raise InputError(
                f"speed {s:.10g} Hz in the grid must be ≥ 0 and at most f_s/2 = "
                f"{nyquist_hz:.10g} Hz electric (the sampled loop cannot follow a faster "
                "electric angle)"
            )
    return speeds


def _check_criteria(criteria: Criteria) -> None:
    for name in ("pm_min_deg", "gm_min_db", "ms_max"):
        as_real(getattr(criteria, name), f"criteria.{name}")
    if not 0 < criteria.pm_min_deg < 180:
        raise InputError(f"phase margin {criteria.pm_min_deg:g}° must be in (0°, 180°)")
    if not (math.isfinite(criteria.gm_min_db) and criteria.gm_min_db >= 0):
        raise InputError(f"gain margin {criteria.gm_min_db:g} dB must be finite and ≥ 0 dB")
    if not (math.isfinite(criteria.ms_max) and criteria.ms_max > 1):
        raise InputError(f"sensitivity peak {criteria.ms_max:g} must be finite and > 1")


def tune(
    params: PadParams,
    bandwidth_hz: float = 13.0,
    controller: str = "i",
    speeds_hz: Sequence[float] = DEFAULT_SPEEDS_HZ,
    criteria: Criteria | None = None,
    design_speed_hz: float = 0.0,
    command_line: str | None = None,
    contact_margin_n: float = DEFAULT_CONTACT_MARGIN_N,
    vd_schedule: bool = False,
    speed_band: float | None = None,
) -> TuningResult:
    """Tune the speed controller for a crossover and verify it over a speed grid.

    Parameters
    ----------
    params
        Parameter set (e.g. :func:`pad_design.params.preset`).
    bandwidth_hz
        Requested gain crossover of the discrete open loop (Hz), 0 < f ≤ f_s/10.
    controller
        ``"i"`` (the paper's integral controller) or ``"pi"``.
    speeds_hz
        Electric speeds of the verification grid (Hz).
    criteria
        Pass criteria (defaults PM ≥ 45°, GM ≥ 6 dB, Ms ≤ 2).
    design_speed_hz
        Electric speed at which the gain is solved (default standstill).
    command_line
        Recorded in the result (for reports and headers).
    contact_margin_n
        Contact margin F_N,min (N) the set V_d must keep over every
        sample hold at every grid speed under the design load
        (:func:`pad_design.contact.design_load_torque_nm`).
    vd_schedule
        Also design a V_d schedule (:func:`pad_design.vd_schedule.design_vd_schedule`:
        the smallest V_d that keeps ``contact_margin_n`` at each speed and |V_q| up to
        the grid's top speed, never above the set-point), give it to the controller,
        verify the loop and the contact with the V_d it applies, and check the table on
        a dense grid (:attr:`TuningResult.vd_schedule_check`).
    speed_band
        With a lever in the parameters: the share of the reference the speed must keep
        through the lever's torque profile (e.g. 0.1, ±10 %; default None: not asked).
        A PI gets the integral gain the band needs
        (:func:`pad_design.load_tuning.design_for_band`, Kp solved again for the
        crossover); either controller is verified over the lever's stiffness range
        (:func:`pad_design.load_tuning.verify_load_stiffness`). Opt-in while the step
        measures speed by count differences: the larger gains step V_q harder on each
        count (docs/tuning.md, "Under a lever").

    Returns
    -------
    TuningResult

    Raises
    ------
    InputError
        For a bandwidth ≤ 0, an unknown controller or a bad speed grid.
    InfeasibleError
        For a bandwidth above f_s/10 (the message gives the largest feasible one).

    Examples
    --------
    >>> import pad_design as pd
    >>> result = pd.tune(pd.preset(), bandwidth_hz=13.0)
    >>> result.passed, round(result.crossover_hz, 1)
    (True, 13.0)
    >>> print(result.table())  # doctest: +SKIP
    """
    if not isinstance(params, PadParams):
        raise InputError(f"params must be a PadParams (pad_design.preset()), got {params!r}")
    bandwidth_hz = as_real(bandwidth_hz, "bandwidth_hz")
    design_speed_hz = as_real(
        design_speed_hz,
        "design_speed_hz (electric Hz)",
        lo=0.0,
        hi=0.5 * params.drive.sample_rate_hz,
    )
    contact_margin_n = as_real(contact_margin_n, "contact_margin_n (N)", lo=0.0)
    speeds = _check_speeds(params, speeds_hz)
    criteria = criteria or Criteria()
    if not isinstance(criteria, Criteria):
        raise InputError(f"criteria must be a Criteria, got {criteria!r}")
    _check_criteria(criteria)
    ctrl = design_controller(params, bandwidth_hz, controller, design_speed_hz)
    if speed_band is not None and controller == "pi":  # the band's floor on Ki
        ctrl = design_for_band(
            params, ctrl, bandwidth_hz, speed_band, max(speeds), design_speed_hz
        )
    # the step clamps the reference to the verified range and flags count jumps beyond it:
    # the grid's top plus the time-domain step test's STEP_ELECTRIC_HZ above each speed
    ctrl = ctrl.with_speed_range(max(abs(s) for s in speeds) + STEP_ELECTRIC_HZ)
    check = None
    if vd_schedule:
        top = max(speeds)
        ctrl = with_vd_schedule(
            ctrl, design_vd_schedule(params, ctrl, max(top, 1.0), contact_margin_n)
        )
        check = verify_vd_schedule(params, ctrl, max(top, 1.0), contact_margin_n)
    margins_at_design = design_margins(params, ctrl, design_speed_hz)
    points = verify(params, ctrl, speeds, criteria)
    stiffness = (
        [] if speed_band is None
        else verify_load_stiffness(params, ctrl, speeds, criteria, speed_band)
    )  # fmt: skip
    contact = contact_margins(params, ctrl, speeds, contact_margin_n)
    rated_nm = -params.motor.rated_torque_nm
    contact_rated = (
        contact_margins(params, ctrl, speeds, contact_margin_n, rated_nm)
        if rated_nm != design_load_torque_nm(params)
        else []
    )
    return TuningResult(
        params,
        ctrl,
        controller,
        float(bandwidth_hz),
        float(design_speed_hz),
        margins_at_design,
        points,
        criteria,
        asymmetry_stiffness_nm_per_rad(params),
        contact,
        contact_rated,
        command_line,
        check,
        stiffness,
        None if speed_band is None else float(speed_band),
    )


def settling_time_s(
    params: PadParams, bandwidth_hz: float, controller: str = "i", duration_s: float | None = None
) -> float:
    """2 % settling time of the speed step at standstill for a tuned ``bandwidth_hz``.

    NaN when the response has not settled within ``duration_s`` (default
    :func:`pad_design.verification.horizon_s` of the crossover).
    """
    ctrl = design_controller(params, bandwidth_hz, controller)
    loop = DiscreteLoop(sampled_plant_matrices(params, 0.0, vd_v=ctrl.vd_v), ctrl)
    duration_s = horizon_s(2 * math.pi * bandwidth_hz) if duration_s is None else duration_s
    sim = simulate_steps([loop], ctrl, duration_s, omega_step_rad_s=1.0)
    return time_to_band_s(sim["t_s"], sim["speed_rad_s"][0], 1.0, SETTLING_BAND)


def bandwidth_for_settling(params: PadParams, settling_s: float, controller: str = "i") -> float:
    """The crossover (Hz) whose tuned loop settles a speed step within 2 % in ``settling_s``.

    Solved with brentq on the simulated settling time at standstill
    (:func:`settling_time_s`, simulated over 3 × ``settling_s``), within a factor 4 of
    the first-order estimate ln(50)/(2π t_s) (capped at f_s/10).
    """
    from scipy.optimize import brentq

    if not (math.isfinite(settling_s) and settling_s > 0):
        raise InputError(f"settling time {settling_s:g} s must be > 0")

    def excess(f_hz: float) -> float:
        t = settling_time_s(params, f_hz, controller, 3 * settling_s)
        return (t if math.isfinite(t) else 3 * settling_s) - settling_s

    # first-order guess ω_c ≈ ln(50)/t_s; bracket a factor 4 around it
    guess_hz = math.log(1 / SETTLING_BAND) / (2 * math.pi * settling_s)
    lo, hi = max(guess_hz / 4, 0.05), min(4 * guess_hz, max_bandwidth_hz(params))
    if not (excess(lo) > 0 > excess(hi)):
        raise InfeasibleError(f"no bandwidth in [{lo:g}, {hi:g}] Hz settles in {settling_s:g} s")
    return float(brentq(excess, lo, hi, xtol=1e-3))
