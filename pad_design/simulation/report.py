"""Pull-out margins of a simulated run: :class:`PulloutReport`."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pad_design.params import Load
from pad_design.simulation.integrate import SimulationResult

__all__ = [
    "PulloutReport",
    "lever_peak_angle_rad",
    "pullout_report",
    "speed_through_run",
    "tooth_speed_ratio",
]

#: a run has stalled when its mean speed over the last tenth is below this share of the target
STALL_SPEED_FRACTION = 0.5
#: a run tracks when its mean speed over the last tenth is within this share of the target
TRACKING_TOLERANCE = 0.05
#: … and when, once settled, its speed over every tooth stays within this share of it
SPEED_BAND = 0.10


def tooth_speed_ratio(
    t_s: np.ndarray, theta: np.ndarray, target_rad_s: float, k: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The speed over one tooth's travel at the target (2π/k of shaft angle, the mesh
    ripple's period) ending at each record, over the target: (t, θ, ratio) at the records
    a whole window after the start (empty arrays when the run is shorter)."""
    window = 2 * math.pi / (k * abs(target_rad_s))
    sel = t_s >= t_s[0] + window
    back = np.interp(t_s[sel] - window, t_s, theta)
    return t_s[sel], theta[sel], (theta[sel] - back) / window / target_rad_s


def speed_through_run(
    t_s: np.ndarray, theta: np.ndarray, target_rad_s: float, k: float, band: float = SPEED_BAND
) -> tuple[float, float, float, float, float]:
    """The speed through the run, tooth by tooth: (settled at s, worst low ratio, worst high
    ratio, t of the worst, θ of the worst).

    The speed is :func:`tooth_speed_ratio`'s; the run has
    settled at the first record where that ratio is within ``band``; the worst ratios
    are over every record after it. (NaN, …) when it never settles; the worst is the one
    furthest from 1. Independent of where a lever's zero is: every tooth counts.
    """
    nan5 = (math.nan,) * 5
    if not (math.isfinite(target_rad_s) and target_rad_s != 0) or t_s.size < 3:
        return nan5
    t_end, angle_end, ratio = tooth_speed_ratio(t_s, theta, target_rad_s, k)
    inside = np.flatnonzero(np.abs(ratio - 1) <= band)
    if inside.size == 0:
        return nan5
    after = ratio[inside[0] :]
    times, angles = t_end[inside[0] :], angle_end[inside[0] :]
    i = int(np.argmax(np.abs(after - 1)))
    return (
        float(times[0]),
        float(after.min()),
        float(after.max()),
        float(times[i]),
        float(angles[i]),
    )


def lever_peak_angle_rad(load: Load, theta_start_rad: float) -> float:
    """The first shaft angle ≥ the start at which the lever brakes hardest (horizontal).

    The lever's torque is ``−m g L cos(θ − θ0)``: its largest braking torque is at
    θ = θ0 + 2πn. NaN when the load has no lever.
    """
    if load.lever_mass_kg <= 0:
        return math.nan
    th0 = load.lever_zero_angle_rad
    return th0 + 2 * math.pi * math.ceil((theta_start_rad - th0) / (2 * math.pi))


@dataclass(frozen=True)
class PulloutReport:
    """Margins of one run against pull-out, with a verdict.

    Attributes
    ----------
    min_normal_force_n
        Smallest contact force F_N over every substep (the margin to zero).
    delta_alpha_min_e_rad, delta_alpha_max_e_rad
        Envelope of Δα = (angle of the applied voltage) − kθ, electric rad.
    delta_alpha_min_mech_rad, delta_alpha_max_mech_rad
        The same envelope in mechanical rad (÷ k).
    teeth_slipped
        Tooth skips, every direction counted (one tooth = 2π electric = 1/k rev).
    pulled_out
        The pull-out verdict: a tooth slipped (synchronism lost).
    tracking
        The tracking verdict: the final speed within ``TRACKING_TOLERANCE`` of the target,
        and once settled the speed over every tooth within ``SPEED_BAND`` of it
        (:func:`speed_through_run`; vector mode with a recorded θ).
    stalled
        Mean speed over the last tenth of the run below half the target speed.
    contact_losses
        How often the ring left the gear (and dropped back, or slipped).
    lever_peak_reached
        The shaft passed the lever's angle of largest braking torque (None: no lever).
    time_in_limit_s
        Time the applied voltage spent at the amplifier/V_q limit.
    final_speed_rad_s, target_speed_rad_s
        Mean speed over the last tenth of the run, and the commanded speed.
    first_slip_angle_rad
        Shaft angle at the first tooth skip (NaN: none). Near open-loop pull-out the contact
        grazes and this angle is chaotic (it moves with the step size).
    settled_s, speed_ratio_min, speed_ratio_max, worst_t_s, worst_theta_rad
        :func:`speed_through_run`: when the tooth-averaged speed first came within
        ``SPEED_BAND`` of the target, its extremes after that (a share of the target) and
        where the worst was (NaN: not measured, or never settled).
    stall_angle_rad
        When the shaft stopped (stalled or slipped, and first fell back by more than a
        tooth): the furthest angle it had reached then, in the direction of the target —
        Fig. 8's stall angle, which converges with the step (NaN otherwise, or no recorded
        θ).
    passed
        No pull-out and the speed tracked.
    reasons
        Why it failed (empty when it passed).
    warnings
        Margins used up without pull-out (e.g. the ring left the gear within a
        ZOH period and dropped back into the same tooth gap).
    """

    mode: str
    min_normal_force_n: float
    delta_alpha_min_e_rad: float
    delta_alpha_max_e_rad: float
    delta_alpha_min_mech_rad: float
    delta_alpha_max_mech_rad: float
    teeth_slipped: int
    pulled_out: bool
    tracking: bool
    stalled: bool
    time_in_limit_s: float
    duration_s: float
    final_speed_rad_s: float
    target_speed_rad_s: float
    first_slip_angle_rad: float
    contact_losses: int
    lever_peak_reached: bool | None
    passed: bool
    reasons: tuple[str, ...]
    warnings: tuple[str, ...] = ()
    stall_angle_rad: float = math.nan
    settled_s: float = math.nan
    speed_ratio_min: float = math.nan
    speed_ratio_max: float = math.nan
    worst_t_s: float = math.nan
    worst_theta_rad: float = math.nan

    def to_dict(self) -> dict:
        """Plain values (for CSV/JSON)."""
        d = asdict(self)
        d["reasons"] = "; ".join(self.reasons)
        d["warnings"] = "; ".join(self.warnings)
        return d

    def format(self) -> str:
        """Human-readable summary, one quantity per line."""
        verdict = "PASS" if self.passed else "FAIL: " + "; ".join(self.reasons)
        ratio = (
            self.final_speed_rad_s / self.target_speed_rad_s
            if self.target_speed_rad_s
            else math.nan
        )
        pull = (
            f"yes: {self.teeth_slipped} teeth slipped (first at θ = "
            f"{self.first_slip_angle_rad:.3f} rad)"
            if self.pulled_out
            else "no (synchronism kept"
            + (
                f"; the ring left the gear {self.contact_losses} time(s))"
                if self.contact_losses
                else ")"
            )
        )
        track = f"{'yes' if self.tracking else 'no'} (final speed {ratio:.1%} of the target"
        if math.isfinite(self.speed_ratio_min):
            track += (
                f"; after settling at {self.settled_s:.3g} s, every tooth "
                f"{self.speed_ratio_min:.1%}–{self.speed_ratio_max:.1%}, the worst at "
                f"t = {self.worst_t_s:.3g} s, θ = {self.worst_theta_rad:.3f} rad)"
            )
        else:
            track += ")"
        return "\n".join(
            [
                f"mode                 {self.mode}",
                f"min F_N              {self.min_normal_force_n * 1e3:.3f} mN",
                f"Δα envelope          [{self.delta_alpha_min_e_rad:+.3f}, "
                f"{self.delta_alpha_max_e_rad:+.3f}] rad electric  "
                f"([{self.delta_alpha_min_mech_rad * 1e3:+.3f}, "
                f"{self.delta_alpha_max_mech_rad * 1e3:+.3f}] mrad mechanical)",
                f"teeth slipped        {self.teeth_slipped}",
                f"pull-out             {pull}",
                f"tracking             {track}",
                f"final speed          {self.final_speed_rad_s:.4g} rad/s "
                f"(target {self.target_speed_rad_s:.4g} rad/s)",
                "stalled              "
                + (
                    f"yes, the shaft stopped at θ = {self.stall_angle_rad:.3f} rad"
                    if math.isfinite(self.stall_angle_rad)
                    else ("yes" if self.stalled else "no")
                ),
                f"time in limit        {self.time_in_limit_s * 1e3:.1f} ms of "
                f"{self.duration_s * 1e3:.1f} ms",
                *(f"warning              {w}" for w in self.warnings),
                f"verdict              {verdict}",
            ]
        )


def _whole_teeth_speed(t_s: np.ndarray, theta: np.ndarray, k: float, fallback: float) -> float:
    """Mean speed over the last whole number of teeth in the window (the gearing's ripple
    repeats every tooth, 2π/k of shaft angle), the start interpolated between records, so
    that the figure does not depend on where the window cuts the ripple or on the record
    rate; ``fallback`` when the window holds no whole tooth or the shaft turned back."""
    travel = np.abs(theta[-1] - theta)  # angle still to go, decreasing to 0 if monotonic
    if np.any(np.diff(travel) > 0):
        return fallback
    teeth = math.floor(travel[0] * k / (2 * math.pi))
    if teeth < 1:
        return fallback
    angle = teeth * 2 * math.pi / k
    t_start = float(np.interp(-angle, -travel, t_s))  # travel decreases: interp on its negative
    return float(np.sign(theta[-1] - theta[0]) * angle / (t_s[-1] - t_start))


def pullout_report(
    result: SimulationResult,
    index: int = 0,
    target_speed_rad_s: float | None = None,
    load: Load | None = None,
) -> PulloutReport:
    """The :class:`PulloutReport` of member ``index`` of ``result``.

    ``target_speed_rad_s`` defaults to the drive's speed reference at the end
    (vector mode); pass the synchronous speed 2π f / k for the open loop. The
    final speed is the mean over the last whole teeth within the last tenth of the run
    (the gearing ripple repeats every tooth), from the recorded shaft angle (needs
    ``record_every`` ≥ 1), else from the final state; with a
    lever ``load`` and more than a turn run, the mean over the last whole turn (the
    lever's torque repeats every turn). With a lever, the report also says whether
    the shaft passed the lever's angle of largest braking torque, and warns when it
    did not (the run proves nothing then).
    """
    k = result.gear_ratio
    lever = load is not None and load.lever_mass_kg > 0
    if target_speed_rad_s is None:
        ref = result.omega_ref_rad_s
        target_speed_rad_s = float(ref[index]) if ref is not None else math.nan
    t = result.t_s
    turned = (
        t.size >= 2 and abs(result["theta"][-1, index] - result["theta"][0, index]) > 2 * math.pi
    )
    if lever and turned:  # the lever's torque repeats every turn: the mean over the last one
        th_all = result["theta"][:, index]
        last_turn = np.flatnonzero(np.abs(th_all - th_all[-1]) >= 2 * math.pi)[-1]
        final = float((th_all[-1] - th_all[last_turn]) / (t[-1] - t[last_turn]))
    elif t.size >= 2:
        sel = t >= t[-1] - 0.1 * result.duration_s
        th = result["theta"][sel, index]
        span = t[sel][-1] - t[sel][0]
        final = float((th[-1] - th[0]) / span) if span > 0 else float(result["omega"][-1, index])
        final = _whole_teeth_speed(t[sel], th, k, final)
    else:
        omega_row = 5 if result.final_state.shape[0] >= 6 else 1
        final = float(result.final_state[omega_row, index])
    stalled = bool(
        math.isfinite(target_speed_rad_s)
        and abs(target_speed_rad_s) > 0
        and final * np.sign(target_speed_rad_s) < STALL_SPEED_FRACTION * abs(target_speed_rad_s)
    )
    min_fn = float(result.min_normal_force_n[index])
    slipped = int(result.teeth_slipped_abs[index])
    final_ok = bool(
        math.isfinite(target_speed_rad_s)
        and abs(final - target_speed_rad_s) <= TRACKING_TOLERANCE * abs(target_speed_rad_s)
    )
    through = (math.nan,) * 5
    if result.mode == "vector" and t.size >= 3:
        through = speed_through_run(t, result["theta"][:, index], target_speed_rad_s, k)
    settled_s, r_lo, r_hi, worst_t, worst_th = through
    band_ok = not math.isfinite(r_lo) or (r_lo >= 1 - SPEED_BAND and r_hi <= 1 + SPEED_BAND)
    tracking = final_ok and band_ok
    reasons = []
    if slipped:
        reasons.append(f"pull-out: {slipped} teeth slipped")
    if not final_ok:
        reasons.append(
            f"does not track: speed {final:.3g} rad/s against {target_speed_rad_s:.3g} rad/s"
        )
    elif not band_ok:
        worst = r_lo if abs(r_lo - 1) >= abs(r_hi - 1) else r_hi
        reasons.append(
            f"does not hold the speed: after settling at {settled_s:.3g} s a tooth ran at "
            f"{worst:.1%} of the target (band ±{SPEED_BAND:.0%}) at t = {worst_t:.3g} s, "
            f"θ = {worst_th:.3f} rad"
        )
    losses = int(result.contact_losses[index])
    warnings = (
        (
            f"the ring left the gear {losses} time(s), {result.time_free_s[index] * 1e3:.3g} ms "
            "in all, and re-engaged on the same tooth",
        )
        if (losses and not slipped)
        else ()
    )
    peak_reached = None
    if load is not None and load.lever_mass_kg > 0 and result.t_s.size:
        theta = result["theta"][:, index]
        peak = lever_peak_angle_rad(load, float(theta[0]))
        peak_reached = bool(np.max(theta) >= peak)
        if not peak_reached and not slipped:  # a stall before the peak is the stall itself
            warnings = (
                *warnings,
                f"the lever never reached its worst angle (θ = {peak:.3g} rad; the shaft got "
                f"to {np.max(theta):.3g} rad): the run is too short to show a pull-out under "
                "the peak torque; run longer",
            )
    if stalled:
        reasons.append(f"stalled (below {STALL_SPEED_FRACTION:.0%} of the target)")
    da_lo = float(result.delta_alpha_min_rad[index])
    da_hi = float(result.delta_alpha_max_rad[index])
    stall_angle = math.nan
    if (stalled or slipped) and result.t_s.size:  # stopped, and fell back from there
        forward = -1.0 if math.isfinite(target_speed_rad_s) and target_speed_rad_s < 0 else 1.0
        ahead = forward * result["theta"][:, index]
        furthest = np.maximum.accumulate(ahead)
        fell = np.flatnonzero(furthest - ahead > 2 * math.pi / k)  # back by more than a tooth
        if fell.size:
            stall_angle = forward * float(furthest[fell[0]])
    return PulloutReport(
        mode=result.mode,
        min_normal_force_n=min_fn,
        delta_alpha_min_e_rad=da_lo,
        delta_alpha_max_e_rad=da_hi,
        delta_alpha_min_mech_rad=da_lo / k,
        delta_alpha_max_mech_rad=da_hi / k,
        teeth_slipped=slipped,
        pulled_out=bool(slipped),
        tracking=tracking,
        stalled=stalled,
        time_in_limit_s=float(result.time_in_limit_s[index]),
        duration_s=result.duration_s,
        final_speed_rad_s=final,
        target_speed_rad_s=float(target_speed_rad_s),
        first_slip_angle_rad=float(result.theta_first_slip_rad[index]),
        contact_losses=losses,
        lever_peak_reached=peak_reached,
        passed=not slipped and tracking,
        reasons=tuple(reasons),
        warnings=warnings,
        stall_angle_rad=stall_angle,
        settled_s=settled_s,
        speed_ratio_min=r_lo,
        speed_ratio_max=r_hi,
        worst_t_s=worst_t,
        worst_theta_rad=worst_th,
    )
