"""The contact margin of the engaged drive under the sample hold: the sampled form of (13a).

The amplifiers hold ``V_xy = R(α̂_n)(V_d, V_q)`` for a whole period while the
rotor turns ω_e T_s, so the d-axis voltage the ring feels is not V_d but
``V_d cos ψ − V_q sin ψ`` with ψ = α̂ − kθ(t) sweeping an interval over the hold
(:func:`pad_design._equations.normal_force_hold`, derived). The derivation
shows F_N(ψ) has its only extremum for |ψ| < π/2 at ψ = −atan(V_q/V_d), a
maximum; so over the hold the minimum is at one end of the ψ interval.

The interval (:func:`psi_interval`), for a command computed at sample n and
applied from n + d:

* the hold: ψ = ω_e((a − d)T_s − τ) for τ in [0, T_s], with a = d + ½ when the
  angle compensation advances the angle by Ω_meas k (d + ½) T_s, else a = 0; with
  ``drive.output_updates`` = m > 1 updates per period, each centred on its T_s/m,
  ψ spans ±ω_e T_s/(2m) and the largest advance is a = d + (m − ½)/m;
* the encoder: counts are floor(θ·CPR/2π) and the controller takes the middle
  of the count, so the angle read is off by (½ − f_n) of one count
  δ_c = 2πk/CPR (electric), f_n ∈ [0, 1); the advance uses Ω_meas from two such
  readings: the angle error is ``δ_c(½ − (1 + a) f_n + a f_{n−1})`` ∈
  [−(a + ½)δ_c, (a + ½)δ_c];
* the mesh: the ring sits at A(θ) = kθ + ε sin(kθ + φ_ε), not at kθ
  (:func:`pad_design.model.gear_angle`), so ψ measured from the ring is wider by ±ε,
  and the centrifugal term M_T κ²Ω²ρ has κ as low as k(1 − ε);
* the stiffness: the worst of K_x, K_y (the (13a) term at α = 0 and α = π/2).

The radial constraint is unilateral: the ring leaves the gear where F_N would
turn negative (the simulator separates exactly there), so the *engagement
margin* is F_N itself. The tangential tooth force F_t = λ_g/ρ (generated
``tooth_torque`` under the load) is reported beside it; a flank wedge that
would ask F_N ≥ |F_t| tan β needs a flank-sliding contact the model does not have.

The speed that the computation delay lets change during d + 1 periods is not
included (second order in the acceleration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pad_design import _equations as eq
from pad_design.controller import SpeedController
from pad_design.params import PadParams
from pad_design.sampled_plant import operating_point

__all__ = [
    "DEFAULT_CONTACT_MARGIN_N",
    "ContactPoint",
    "contact_margins",
    "design_load_torque_nm",
    "hold_margins",
    "psi_interval",
    "smallest_vd",
]

#: default engagement margin (N), about 3 % of the preset's spring preload K_s ρ: the worst
#: case (the encoder band's ends, the stiffer axis) is already in the minimum; this
#: covers what the margin leaves out (the speed change over the delay, parameter error)
DEFAULT_CONTACT_MARGIN_N = 0.02


def psi_interval(
    params: PadParams,
    omega_e_rad_s: float,
    *,
    encoder_error: bool = True,
    mesh_error: bool = True,
) -> tuple[float, float]:
    """The range (ψ_min, ψ_max) in electric rad of the held vector's angle ahead of the ring.

    See the module docstring; ``encoder_error=False`` leaves out the encoder's band and
    ``mesh_error=False`` the transmission error (both False: the hold alone).
    """
    d = params.drive
    ts, delay, m = d.sample_time_s, d.delay_samples, d.output_updates
    if d.angle_compensation:  # each of the m updates is centred on its share of the hold
        half = 0.5 * omega_e_rad_s * ts / m
        ends = (half, -half)
        adv = delay + (m - 0.5) / m  # the largest advance, the last update's
    else:  # the vector stays at the angle read: the whole period behind it
        ends = (-omega_e_rad_s * delay * ts, -omega_e_rad_s * (delay + 1) * ts)
        adv = 0.0
    lo, hi = min(ends), max(ends)
    if encoder_error:
        count = 2 * math.pi * params.motor.gear_ratio / d.counts_per_rev
        lo -= (adv + 0.5) * count
        hi += (adv + 0.5) * count
    if mesh_error:
        lo -= params.motor.transmission_error_rad
        hi += params.motor.transmission_error_rad
    return lo, hi


def hold_margins(
    params: PadParams,
    omega_e_rad_s: float,
    vd_v: float,
    vq_v: float,
    load_torque_nm: float = 0.0,
    *,
    encoder_error: bool = True,
    mesh_error: bool = True,
) -> tuple[float, float]:
    """(F_N,min, engagement margin min) in N over one hold at the worst angle.

    The margin is F_N (the unilateral constraint); both are returned so that a
    criterion with the tooth force can join where the contact model has one.

    Parameters
    ----------
    params
        Parameter set.
    omega_e_rad_s
        Electric speed (rad/s); the centrifugal term uses Ω = ω_e/k.
    vd_v, vq_v
        Commanded V_d, V_q (V).
    load_torque_nm
        Load on the shaft (N·m); not used by the rigid-teeth criterion.
    encoder_error, mesh_error
        Include the encoder's one-count error band and the transmission error
        (default), or leave them out (both False: the hold alone).
    """
    del load_torque_nm  # the rigid-teeth criterion is F_N alone (module docstring)
    m = params.motor
    k = m.gear_ratio
    lo, hi = psi_interval(
        params, omega_e_rad_s, encoder_error=encoder_error, mesh_error=mesh_error
    )
    psi = np.array([lo, hi, lo, hi])
    theta = np.array([0.0, 0.0, 0.5 * math.pi, 0.5 * math.pi]) / k  # the K_x and K_y angles
    slowest = 1.0 - m.transmission_error_rad if mesh_error else 1.0  # κ = k(1 − ε) at worst
    f_n = eq.normal_force_hold(
        omega_e_rad_s / k * slowest,
        theta,
        vd_v,
        vq_v,
        psi,
        k,
        m.orbit_radius_m,
        m.total_mass_kg,
        m.stiffness_x_n_per_m,
        m.stiffness_y_n_per_m,
        m.force_factor_n_per_v,
    )
    fn_min = float(np.min(f_n))
    return fn_min, fn_min


def smallest_vd(
    params: PadParams,
    omega_e_rad_s: float,
    vq_v: float,
    margin_n: float = DEFAULT_CONTACT_MARGIN_N,
    load_torque_nm: float = 0.0,
    *,
    encoder_error: bool = True,
    mesh_error: bool = True,
) -> float:
    """The smallest V_d (V) whose engagement margin over a hold is ≥ ``margin_n`` (inf if none).

    V_q is held fixed: the hold is symmetric about the rotor's d axis under the
    angle compensation, so the V_q a load needs hardly depends on V_d.
    """
    v_lim = params.drive.voltage_limit_v

    def excess(vd: float) -> float:
        return (
            hold_margins(
                params,
                omega_e_rad_s,
                vd,
                vq_v,
                load_torque_nm,
                encoder_error=encoder_error,
                mesh_error=mesh_error,
            )[1]
            - margin_n
        )

    if excess(0.0) >= 0:
        return 0.0
    if excess(v_lim) < 0:
        return math.inf
    return float(brentq(excess, 0.0, v_lim, xtol=1e-6))


def design_load_torque_nm(params: PadParams) -> float:
    """The constant load plus the lever's worst braking torque −m g L (N·m)."""
    return params.load.torque_nm - params.load.lever_torque_amplitude_nm


@dataclass(frozen=True)
class ContactPoint:
    """The contact margin at one speed, for the design load and at the V_q limit.

    Attributes
    ----------
    f_e_hz
        Electric speed (Hz).
    load_torque_nm
        The design load (N·m, negative brakes): :func:`design_load_torque_nm`.
    vq_load_v
        V_q the drive needs at this speed under the design load (V).
    fn_min_load_n
        F_N,min over a hold at ``vq_load_v`` and the set V_d (N).
    margin_load_n
        The engagement margin min (= F_N,min for rigid teeth) there (N).
    vq_limit_v
        The controller's V_q limit (V).
    margin_limit_n
        The engagement margin min at the V_q limit and the set V_d (N).
    vd_v
        The set V_d (V).
    vd_min_v
        The smallest V_d whose margin is ≥ ``margin_n`` at ``vq_load_v`` (V; inf if none).
    margin_n
        The required engagement margin (N).
    """

    f_e_hz: float
    load_torque_nm: float
    vq_load_v: float
    fn_min_load_n: float
    margin_load_n: float
    vq_limit_v: float
    margin_limit_n: float
    vd_v: float
    vd_min_v: float
    margin_n: float

    @property
    def carries_load(self) -> bool:
        """The V_q the design load needs is within the controller's V_q limit."""
        return bool(abs(self.vq_load_v) <= self.vq_limit_v)

    @property
    def passed(self) -> bool:
        """The drive carries the design load and the set V_d keeps the engagement margin."""
        return self.carries_load and bool(self.margin_load_n >= self.margin_n)

    def failure(self) -> str | None:
        """One line naming speed and load when the drive cannot carry the design load, or
        the set V_d is below the smallest V_d."""
        if self.passed:
            return None
        if not self.carries_load:
            return (
                f"load: {self.load_torque_nm * 1e3:.3g} mN·m at {self.f_e_hz:g} Hz electric "
                f"needs V_q {self.vq_load_v:.3g} V, above the V_q limit {self.vq_limit_v:.3g} V: "
                "the drive cannot carry it (less speed or load, a higher voltage limit, or a "
                "lower V_d with circle limiting)"
            )
        need = (
            "no V_d within the limit"
            if math.isinf(self.vd_min_v)
            else (f"V_d ≥ {self.vd_min_v:.3g} V")
        )
        return (
            f"contact: V_d {self.vd_v:g} V leaves an engagement margin of "
            f"{self.margin_load_n:.3g} N < {self.margin_n:g} N at {self.f_e_hz:g} Hz electric "
            "under a load of "
            f"{self.load_torque_nm * 1e3:.3g} mN·m (V_q {self.vq_load_v:.3g} V); needs {need}"
        )


def contact_margins(
    params: PadParams,
    controller: SpeedController,
    speeds_hz: Sequence[float],
    margin_n: float = DEFAULT_CONTACT_MARGIN_N,
    load_torque_nm: float | None = None,
) -> list[ContactPoint]:
    """The contact margin at each electric speed of ``speeds_hz``.

    Parameters
    ----------
    params
        Parameter set (the load, the sampling, the encoder).
    controller
        Supplies V_d (its set-point, or its schedule's value at each speed and V_q) and
        the V_q limit.
    speeds_hz
        Electric speeds (Hz).
    margin_n
        The engagement margin the drive must keep (N).
    load_torque_nm
        Design load (default :func:`design_load_torque_nm`).
    """
    load = design_load_torque_nm(params) if load_torque_nm is None else float(load_torque_nm)
    out = []
    for f_e in speeds_hz:
        w = 2 * math.pi * f_e
        k = params.motor.gear_ratio
        lim = controller.vq_limit_v
        vq = operating_point(params, w, controller.vd_v, load).vq_v
        vd = controller.vd_at(w / k, vq)
        if vd != controller.vd_v:  # a schedule: the orbit at the V_d it applies
            vq = operating_point(params, w, vd, load).vq_v
            vd = controller.vd_at(w / k, vq)
        fn_min, margin = hold_margins(params, w, vd, vq, load)
        out.append(
            ContactPoint(
                f_e_hz=float(f_e),
                load_torque_nm=load,
                vq_load_v=vq,
                fn_min_load_n=fn_min,
                margin_load_n=margin,
                vq_limit_v=lim,
                margin_limit_n=min(
                    hold_margins(params, w, controller.vd_at(w / k, lim), s * lim, load)[1]
                    for s in (1, -1)
                ),
                vd_v=vd,
                vd_min_v=smallest_vd(params, w, vq, margin_n, load),
                margin_n=float(margin_n),
            )
        )
    return out
