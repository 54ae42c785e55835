"""Load-aware tuning: a speed band held through a lever's torque profile.

A lever's gravity torque ``T(θ) = −m g L cos(θ − θ0)`` is, to the speed loop, two things
(docs/tuning.md, "Under a lever"):

* a **stiffness** ``k_s = dT/dθ = m g L sin(θ − θ0)`` that sweeps [−m g L, m g L] every
  turn; where it is positive (θ − θ0 in (0, π): the torque grows in the direction of
  motion) it is a negative spring, and the loop holds only with more position stiffness
  than that (G·Ki > m g L, quasi-statically);
* a **disturbance** at the shaft speed Ω. With V_q = Kp e_Ω + Ki e_θ on the rigid shaft
  J Ω̇ = G V_q − B Ω + T, the position error obeys J ë + (B + G Kp) ė + G Ki e = −T(t), so
  the speed ripple the lever leaves, relative to the speed, is the first harmonic ::

      r(Ω) = |ė|/Ω = m g L / |G Ki − J Ω² + j Ω (B + G Kp)|                         (★)

  — independent of the speed when Ω is low: the integral action's position stiffness
  G·Ki sets it.

So a band ``speed_band`` on r fixes a floor on Ki: ``G Ki ≥ LOAD_MARGIN · m g L /
speed_band + J Ω_max²`` (the Kp term only helps), and :func:`design_for_band` keeps the
requested crossover by solving Kp for it with that Ki. :func:`verify_load_stiffness`
then checks the sampled loop (the period map of :mod:`pad_design.sampled_plant`, the
lever's stiffness closed around its θ → t_load path) at the stiffness range's ends and
middle: stable, Ms within the criteria, and r within the band at each grid speed. The
simulator shows it through full turns (tests/test_load_tuning.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pad_design.controller import SpeedController
from pad_design.errors import InputError
from pad_design.loop import DiscreteLoop
from pad_design.model import rigid_coefficients
from pad_design.params import PadParams
from pad_design.plant import INPUTS, OUTPUTS
from pad_design.sampled_plant import SampledPlant, sampled_plant_matrices
from pad_design.verification import Criteria, loop_grid

__all__ = [
    "DEFAULT_SPEED_BAND",
    "LOAD_MARGIN",
    "StiffnessPoint",
    "design_for_band",
    "ki_floor",
    "lever_ripple",
    "verify_load_stiffness",
    "with_stiffness",
]

#: the speed band a lever's run must keep by default (±10 % of the reference)
DEFAULT_SPEED_BAND = 0.10
#: the floor's margin on the first-harmonic ripple (star), for what the count
#: quantisation, the lever's higher harmonics and the contact's nonlinearity add to it
LOAD_MARGIN = 1.5


def _shaft_speeds(params: PadParams, speeds_hz: Sequence[float]) -> np.ndarray:
    return 2 * math.pi * np.asarray(speeds_hz, float) / params.motor.gear_ratio


def lever_ripple(
    params: PadParams, controller: SpeedController, speeds_hz: Sequence[float]
) -> np.ndarray:
    """The speed ripple the lever leaves at each electric speed (the module's closed form),
    as a share of the speed.

    0 without a lever. First harmonic of the rigid shaft with the PI's position and speed
    stiffness; the sampled loop's phase lag at Ω (a fraction of a degree below 1 Hz
    shaft) is left out.
    """
    mgl = params.load.lever_torque_amplitude_nm
    w = _shaft_speeds(params, speeds_hz)
    if mgl <= 0:
        return np.zeros_like(w)
    rc = rigid_coefficients(params)
    g = rc.torque_constant_nm_per_v
    z = (
        g * controller.ki_v_per_rad
        - rc.inertia_kgm2 * w**2
        + 1j * w * (rc.damping_nms + g * controller.kp_v_s_per_rad)
    )
    return mgl / np.abs(z)


def ki_floor(params: PadParams, speed_band: float, top_speed_hz: float) -> float:
    """A Ki (V/rad) whose ripple (the closed form) is within ``speed_band`` / LOAD_MARGIN at
    every speed up to ``top_speed_hz`` electric whatever Kp ≥ 0 (the damping terms left
    out only help; 0 without a lever)."""
    band = _band(speed_band)
    mgl = params.load.lever_torque_amplitude_nm
    if mgl <= 0:
        return 0.0
    rc = rigid_coefficients(params)
    w_top = float(_shaft_speeds(params, [top_speed_hz])[0])
    return (LOAD_MARGIN * mgl / band + rc.inertia_kgm2 * w_top**2) / rc.torque_constant_nm_per_v


def _band(speed_band: float) -> float:
    if isinstance(speed_band, bool) or not isinstance(speed_band, (int, float)):
        raise InputError(f"speed band {speed_band!r} must be a number in (0, 1)")
    if not (math.isfinite(speed_band) and 0 < speed_band < 1):
        raise InputError(
            f"speed band {speed_band!r} must be in (0, 1): a share of the reference "
            "(0.1 for ±10 %)"
        )
    return float(speed_band)


def design_for_band(
    params: PadParams,
    controller: SpeedController,
    bandwidth_hz: float,
    speed_band: float,
    top_speed_hz: float,
    design_speed_hz: float = 0.0,
) -> SpeedController:
    """``controller`` (a PI designed for ``bandwidth_hz``) with Ki raised to the lever's floor
    (:func:`ki_floor`) and Kp solved again so the loop still crosses at ``bandwidth_hz``.

    Unchanged when its Ki already meets the floor (no lever, or a light one). When Ki
    alone already crosses above the bandwidth, Kp is 0 and the crossover is higher (the
    band asks for it; the report says the achieved crossover).
    """
    floor = ki_floor(params, speed_band, top_speed_hz)
    if controller.ki_v_per_rad >= floor:
        return controller
    plant = sampled_plant_matrices(params, 2 * math.pi * design_speed_hz, vd_v=controller.vd_v)
    w = np.array([2 * math.pi * bandwidth_hz])
    p = abs(plant.response("theta", "v_q", w)[0])

    def factor(ki: float, kp: float) -> complex:
        ctl = replace(controller, ki_v_per_rad=ki, kp_v_s_per_rad=kp)
        return complex(DiscreteLoop(plant, ctl).factor_response(w)[0])

    u = factor(floor, 0.0)
    v = factor(floor, 1.0) - u  # K(z) is linear in Kp for a fixed Ki
    # |u + Kp v| |P| = 1: a quadratic in Kp, the positive root
    qa, qb, qc = abs(v) ** 2, 2 * (u * v.conjugate()).real, abs(u) ** 2 - 1 / p**2
    disc = qb * qb - 4 * qa * qc
    kp = max((-qb + math.sqrt(disc)) / (2 * qa), 0.0) if disc >= 0 and qc < 0 else 0.0
    return replace(controller, ki_v_per_rad=float(floor), kp_v_s_per_rad=float(kp))


def with_stiffness(plant: SampledPlant, stiffness_nm_per_rad: float) -> SampledPlant:
    """``plant`` with a load torque ``k_s · θ`` closed around its θ → t_load path (positive
    ``k_s``: the torque grows with θ, a negative spring)."""
    i, o = INPUTS.index("t_load"), OUTPUTS.index("theta")
    if plant.d[o, i] != 0:
        raise InputError("the sampled plant has a direct t_load → θ term; cannot close it")
    k = float(stiffness_nm_per_rad)
    a = plant.a + k * np.outer(plant.b[:, i], plant.c[o])
    c = plant.c + k * np.outer(plant.d[:, i], plant.c[o])
    return replace(plant, a=a, c=c)


@dataclass(frozen=True)
class StiffnessPoint:
    """The sampled loop at one grid speed and one lever stiffness.

    ``stable``: every closed-loop pole inside the unit circle; ``ms``: the peak of
    |1/(1 + L)| on the dense grid; ``ripple``: the lever's speed ripple at that speed (the
    module's closed form).
    """

    f_e_hz: float
    stiffness_nm_per_rad: float
    stable: bool
    ms: float
    ripple: float
    ms_max: float
    speed_band: float

    @property
    def passed(self) -> bool:
        """Stable, Ms within the criteria, the ripple within the band."""
        return self.stable and self.ms <= self.ms_max and self.ripple <= self.speed_band

    def failure(self) -> str:
        """What failed, with the numbers."""
        where = (
            f"under the lever's stiffness {self.stiffness_nm_per_rad * 1e3:+.3g} mN·m/rad at "
            f"{self.f_e_hz:g} Hz electric"
        )
        if not self.stable:
            return f"load: the loop is unstable {where}"
        if self.ms > self.ms_max:
            return f"load: Ms {self.ms:.3g} > {self.ms_max:g} {where}"
        return (
            f"load: the lever leaves a speed ripple of {self.ripple:.1%} > the band "
            f"{self.speed_band:.0%} at {self.f_e_hz:g} Hz electric (raise Ki: PI)"
        )


def verify_load_stiffness(
    params: PadParams,
    controller: SpeedController,
    speeds_hz: Sequence[float],
    criteria: Criteria,
    speed_band: float = DEFAULT_SPEED_BAND,
) -> list[StiffnessPoint]:
    """The sampled loop over the lever's stiffness range at each grid speed ([] without
    a lever): k_s ∈ {−m g L, 0, +m g L}."""
    band = _band(speed_band)
    mgl = params.load.lever_torque_amplitude_nm
    if mgl <= 0:
        return []
    ripple = lever_ripple(params, controller, speeds_hz)
    out = []
    for f_e, r in zip(speeds_hz, ripple, strict=True):
        base = sampled_plant_matrices(params, 2 * math.pi * f_e, vd_v=controller.vd_v)
        w = loop_grid(params, f_e)
        for k_s in (-mgl, 0.0, mgl):
            loop = DiscreteLoop(with_stiffness(base, k_s), controller)
            poles = loop.closed_loop_poles()
            stable = bool(np.all(np.abs(poles) < 1.0))
            ms = float(np.max(np.abs(1.0 / (1.0 + loop.response(w)))))
            out.append(
                StiffnessPoint(float(f_e), k_s, stable, ms, float(r), criteria.ms_max, band)
            )
    return out
