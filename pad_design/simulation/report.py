"""Pull-out margins of a simulated run: :class:`PulloutReport`."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pad_design.simulation.integrate import SimulationResult

__all__ = ["PulloutReport", "pullout_report"]

#: a run has stalled when its mean speed over the last tenth is below this share of the target
STALL_SPEED_FRACTION = 0.5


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
    stalled
        Mean speed over the last tenth of the run below half the target speed.
    time_in_limit_s
        Time the applied voltage spent at the amplifier/V_q limit.
    final_speed_rad_s, target_speed_rad_s
        Mean speed over the last tenth of the run, and the commanded speed.
    first_slip_angle_rad
        Shaft angle at the first tooth skip (NaN: none), the stall angle of Fig. 8.
    passed
        No tooth slipped and no stall (pull-out is loss of synchronism).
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
    stalled: bool
    time_in_limit_s: float
    duration_s: float
    final_speed_rad_s: float
    target_speed_rad_s: float
    first_slip_angle_rad: float
    passed: bool
    reasons: tuple[str, ...]
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain values (for CSV/JSON)."""
        d = asdict(self)
        d["reasons"] = "; ".join(self.reasons)
        d["warnings"] = "; ".join(self.warnings)
        return d

    def format(self) -> str:
        """Human-readable summary, one quantity per line."""
        verdict = "PASS" if self.passed else "PULL-OUT: " + "; ".join(self.reasons)
        return "\n".join(
            [
                f"mode                 {self.mode}",
                f"min F_N              {self.min_normal_force_n * 1e3:.3f} mN",
                f"Δα envelope          [{self.delta_alpha_min_e_rad:+.3f}, "
                f"{self.delta_alpha_max_e_rad:+.3f}] rad electric  "
                f"([{self.delta_alpha_min_mech_rad * 1e3:+.3f}, "
                f"{self.delta_alpha_max_mech_rad * 1e3:+.3f}] mrad mechanical)",
                f"teeth slipped        {self.teeth_slipped}",
                f"final speed          {self.final_speed_rad_s:.4g} rad/s "
                f"(target {self.target_speed_rad_s:.4g} rad/s)",
                f"stalled              {'yes' if self.stalled else 'no'}",
                f"time in limit        {self.time_in_limit_s * 1e3:.1f} ms of "
                f"{self.duration_s * 1e3:.1f} ms",
                *(f"warning              {w}" for w in self.warnings),
                f"verdict              {verdict}",
            ]
        )


def pullout_report(
    result: SimulationResult, index: int = 0, target_speed_rad_s: float | None = None
) -> PulloutReport:
    """The :class:`PulloutReport` of member ``index`` of ``result``.

    ``target_speed_rad_s`` defaults to the drive's speed reference at the end
    (vector mode); pass the synchronous speed 2π f / k for the open loop. The
    final speed is the mean over the last tenth of the run, from the recorded
    shaft angle (needs ``record_every`` ≥ 1), else from the final state.
    """
    k = result.gear_ratio
    if target_speed_rad_s is None:
        ref = result.omega_ref_rad_s
        target_speed_rad_s = float(ref[index]) if ref is not None else math.nan
    t = result.t_s
    if t.size >= 2:
        sel = t >= t[-1] - 0.1 * result.duration_s
        th = result["theta"][sel, index]
        span = t[sel][-1] - t[sel][0]
        final = float((th[-1] - th[0]) / span) if span > 0 else float(result["omega"][-1, index])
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
    reasons = []
    if slipped:
        reasons.append(f"{slipped} teeth slipped")
    losses = int(result.contact_losses[index])
    warnings = (
        (
            f"the ring left the gear {losses} time(s), {result.time_free_s[index] * 1e3:.3g} ms "
            "in all, and re-engaged on the same tooth",
        )
        if (losses and not slipped)
        else ()
    )
    if stalled:
        reasons.append(
            f"stalled (speed {final:.3g} rad/s < {STALL_SPEED_FRACTION:.0%} of "
            f"{target_speed_rad_s:.3g} rad/s)"
        )
    da_lo = float(result.delta_alpha_min_rad[index])
    da_hi = float(result.delta_alpha_max_rad[index])
    return PulloutReport(
        mode=result.mode,
        min_normal_force_n=min_fn,
        delta_alpha_min_e_rad=da_lo,
        delta_alpha_max_e_rad=da_hi,
        delta_alpha_min_mech_rad=da_lo / k,
        delta_alpha_max_mech_rad=da_hi / k,
        teeth_slipped=slipped,
        stalled=stalled,
        time_in_limit_s=float(result.time_in_limit_s[index]),
        duration_s=result.duration_s,
        final_speed_rad_s=final,
        target_speed_rad_s=float(target_speed_rad_s),
        first_slip_angle_rad=float(result.theta_first_slip_rad[index]),
        passed=not reasons,
        reasons=tuple(reasons),
        warnings=warnings,
    )
