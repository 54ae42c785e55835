"""Verification of a speed controller over a grid of operating speeds.

At each electric speed of the grid the sampled loop (:class:`pad_design.loop.DiscreteLoop`)
is checked in the frequency domain (every crossing, PM, GM, delay margin, Ms,
closed-loop bandwidth, with :func:`pad_design.margins.loop_margins`), for
closed-loop stability from its poles, and — only when stable — in the time
domain: a speed-reference step and a load-torque step, run by stepping the
sampled plant's matrices together with the one controller implementation
:meth:`pad_design.controller.SpeedController.speed_law` (ideal, unquantised
speed measurement from θ differences).

Two periodic terms are not part of the LTI loop. The x/y bender asymmetry K_x ≠ K_y
is, in the engaged model (13b), a torque ``kρ²(K_x − K_y) sin(2α)/2``, i.e. a
stiffness ``k²ρ²(K_x − K_y) cos(2α)`` modulated at 2ω_e; the gearing's transmission
error is a stiffness of amplitude ≈ kGε|V| modulated at ω_e
(:func:`pad_design.plant.mesh_stiffness_nm_per_rad`). Each point reports its
small-gain index ``γ = max_ν |M(e^{jνT_s})| · (k_asym + k_mesh)`` with
``M = P_θT / (1 + L)`` the closed loop from a shaft torque to θ. γ < 1 means
the periodic stiffnesses cannot destabilise the loop (small-gain theorem; a
modulation does not increase the L2 gain, and the two add at most).

The operating point of each grid speed is the one the drive holds there: the
controller's V_d and the parameter set's constant load (see
:func:`pad_design.sampled_plant.operating_point`); a point whose steady V_q exceeds the
controller's V_q limit fails.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pad_design.controller import SpeedController
from pad_design.loop import DiscreteLoop
from pad_design.margins import LoopMargins, frequency_grid, loop_margins
from pad_design.params import PadParams
from pad_design.plant import asymmetry_stiffness_nm_per_rad, mesh_stiffness_nm_per_rad
from pad_design.sampled_plant import operating_point, sampled_plant_matrices

__all__ = [
    "DEFAULT_SPEEDS_HZ",
    "Criteria",
    "LoadStepMetrics",
    "SpeedPoint",
    "StepMetrics",
    "horizon_s",
    "loop_grid",
    "simulate_steps",
    "time_to_band_s",
    "verify",
]

#: default speed grid, electric Hz (0 to 500 Hz, 6 points)
DEFAULT_SPEEDS_HZ = (0.0, 100.0, 200.0, 300.0, 400.0, 500.0)
#: speed-reference step of Fig. 6: 0.56 rev/s = 100 Hz electric
STEP_ELECTRIC_HZ = 100.0
#: load-torque step (N·m) for the disturbance test
LOAD_STEP_NM = 1e-3
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class Criteria:
    """Pass criteria applied at every grid point."""

    pm_min_deg: float = 45.0
    gm_min_db: float = 6.0
    ms_max: float = 2.0


@dataclass(frozen=True)
class StepMetrics:
    """Speed-reference step response (linear, around the operating point).

    Times in s from the step; ``settling_s`` is NaN when the response has not
    entered the ±2 % band for good within the simulated horizon.
    """

    step_rad_s: float
    rise_s: float
    settling_s: float
    overshoot_pct: float
    peak_vq_v: float
    saturated: bool


@dataclass(frozen=True)
class LoadStepMetrics:
    """Load-torque step response: the speed dip and the time to recover within 2 % of it."""

    step_nm: float
    peak_dip_rad_s: float
    recovery_s: float


@dataclass
class SpeedPoint:
    """Everything verified at one grid point (electric speed ``f_e_hz``)."""

    f_e_hz: float
    margins: LoopMargins
    stable: bool
    pole_radius_max: float
    periodic_index: float
    """Small-gain index γ of the asymmetry and mesh stiffnesses (module docstring)."""
    mesh_stiffness_nm_per_rad: float = 0.0
    """Amplitude of the transmission error's stiffness at this operating point."""
    steady_vq_v: float = math.nan
    """V_q the drive needs to hold this speed against the load and losses."""
    step: StepMetrics | None = None
    load_step: LoadStepMetrics | None = None
    failures: list[str] = field(default_factory=list)

    vq_limit_v: float = math.inf
    """The controller's V_q limit."""

    @property
    def steady_ok(self) -> bool:
        """The steady V_q is within the limit (the operating point exists)."""
        return bool(abs(self.steady_vq_v) <= self.vq_limit_v)

    @property
    def passed(self) -> bool:
        """True when stable and every criterion is met."""
        return not self.failures


def loop_grid(params: PadParams, f_e_hz: float = 0.0) -> np.ndarray:
    """Dense log frequency grid (rad/s) from 0.01 Hz to the Nyquist frequency.

    The engaged loop has no lightly damped resonance (the free-ring mode is not
    in the torque path), so a plain dense grid brackets every crossing;
    ``f_e_hz`` is accepted for the callers' symmetry and not used.
    """
    del f_e_hz
    ts = params.drive.sample_time_s
    return frequency_grid(2 * np.pi * 0.01, np.pi / ts, 4000)


def _failures(point: SpeedPoint, criteria: Criteria) -> list[str]:
    m = point.margins
    where = f"at {point.f_e_hz:g} Hz electric"
    out = []
    if not point.steady_ok:
        out.append(
            f"V_q {point.steady_vq_v:.3g} V needed to hold the speed {where} exceeds the "
            f"V_q limit {point.vq_limit_v:.3g} V"
        )
    if not point.stable:
        out.append(f"unstable {where} (closed-loop pole radius {point.pole_radius_max:.6f})")
    if not m.pm_deg >= criteria.pm_min_deg:
        out.append(
            f"PM {m.pm_deg:.1f}° < {criteria.pm_min_deg:g}° {where} "
            f"(gain crossover {m.pm_w_rad_s / (2 * np.pi):.4g} Hz)"
        )
    if not m.gm_db >= criteria.gm_min_db:
        out.append(
            f"GM {m.gm_db:.1f} dB < {criteria.gm_min_db:g} dB {where} "
            f"(phase crossover {m.gm_w_rad_s / (2 * np.pi):.4g} Hz)"
        )
    if not m.ms <= criteria.ms_max:
        out.append(
            f"Ms {m.ms:.2f} > {criteria.ms_max:g} {where} (at {m.ms_w_rad_s / (2 * np.pi):.4g} Hz)"
        )
    s = point.step
    if s is not None and not np.isfinite(s.settling_s):
        out.append(f"the speed step does not settle within the simulated horizon {where}")
    if s is not None and s.saturated:
        out.append(
            f"V_q reaches its limit {point.vq_limit_v:.3g} V in the speed step {where} "
            f"(steady {point.steady_vq_v:.3g} V + step {s.peak_vq_v:.3g} V): the linear "
            "figures do not hold"
        )
    return out


def time_to_band_s(t_s: np.ndarray, y: np.ndarray, target: float, tolerance: float) -> float:
    """The time after which ``|y − target| ≤ tolerance`` for good: the one settling rule.

    0 when ``y`` is inside from the start; NaN when its last sample is still outside
    (not settled within the record).
    """
    outside = np.flatnonzero(np.abs(np.asarray(y) - target) > tolerance)
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(t_s) - 1:
        return math.nan
    return float(t_s[outside[-1] + 1])


def _metrics(t_s: np.ndarray, y: np.ndarray, target: float) -> tuple[float, float, float]:
    """Rise 10→90 %, 2 % settling and overshoot (%) of a step response towards ``target``."""
    frac = y / target
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    rise = float(t_s[i90[0]] - t_s[i10[0]]) if i90.size and i10.size else math.nan
    settling = time_to_band_s(t_s, frac, 1.0, SETTLING_BAND)
    overshoot = max(float(frac.max()) - 1.0, 0.0) * 100.0
    return rise, settling, overshoot


def simulate_steps(
    loops: Sequence[DiscreteLoop],
    controller: SpeedController,
    duration_s: float,
    omega_step_rad_s: Sequence[float] | float = 0.0,
    load_step_nm: Sequence[float] | float = 0.0,
) -> dict[str, np.ndarray]:
    """Run the sampled loops with ``SpeedController.speed_law``, batched over ``loops``.

    At sample n the plant output θ_n gives Ω_meas = (θ_n − θ_{n−1})/T_s (ideal,
    unquantised), the controller returns V_q, and the plant (delay states
    included) advances: ``x_{n+1} = A x_n + b_q V_q + b_T T_load``. Steps are
    applied at n = 0 from rest (small-signal deviations from the operating point).

    Returns
    -------
    dict
        ``t_s`` (N,), and (batch, N) arrays ``speed_rad_s`` (the mean speed over
        the last period, Ω_meas: what the loop regulates), ``omega_rad_s`` (the
        shaft speed at the sample instants, which the ripple within the hold
        keeps slightly apart from the mean) and ``v_q_v`` (controller output).
    """
    ts = controller.ts_s
    n_steps = math.ceil(duration_s / ts)
    a = np.stack([lp.plant.a for lp in loops])
    b = np.stack([lp.plant.b for lp in loops])
    c = np.stack([lp.plant.c for lp in loops])
    batch, n = a.shape[0], a.shape[1]
    omega_ref = np.broadcast_to(np.asarray(omega_step_rad_s, float), (batch,))
    t_load = np.broadcast_to(np.asarray(load_step_nm, float), (batch,))
    bq, bt = b[:, :, 1], b[:, :, 2] * t_load[:, None]
    c_omega, c_theta = c[:, 1, :], c[:, 2, :]
    x = np.zeros((batch, n))
    state = controller.init_state(batch)
    theta_last = np.zeros(batch)
    omega = np.empty((batch, n_steps))
    speed = np.empty((batch, n_steps))
    v_q = np.empty((batch, n_steps))
    for k in range(n_steps):
        theta = np.einsum("bi,bi->b", c_theta, x)
        omega[:, k] = np.einsum("bi,bi->b", c_omega, x)
        omega_meas = (theta - theta_last) / ts
        speed[:, k] = omega_meas
        theta_last = theta
        v_q[:, k] = controller.speed_law(state, omega_meas, omega_ref)
        x = np.einsum("bij,bj->bi", a, x) + bq * v_q[:, k : k + 1] + bt
    return {
        "t_s": np.arange(n_steps) * ts,
        "speed_rad_s": speed,
        "omega_rad_s": omega,
        "v_q_v": v_q,
    }


def horizon_s(crossover_w_rad_s: float) -> float:
    """Simulated time: 12 time constants of the crossover (at least 50 ms, at most 4 s)."""
    return float(min(max(12.0 / crossover_w_rad_s, 0.05), 4.0))


def verify(
    params: PadParams,
    controller: SpeedController,
    speeds_hz: Sequence[float] = DEFAULT_SPEEDS_HZ,
    criteria: Criteria | None = None,
) -> list[SpeedPoint]:
    """Verify ``controller`` on ``params`` at each electric speed of ``speeds_hz``.

    Parameters
    ----------
    params
        Parameter set (plant, sample rate, delay).
    controller
        The controller to verify (its gains close the loop).
    speeds_hz
        Electric speeds f_e of the grid (Hz).
    criteria
        Pass criteria (defaults: PM ≥ 45°, GM ≥ 6 dB, Ms ≤ 2).

    Returns
    -------
    list of SpeedPoint
        One per grid speed, with margins, stability, step metrics (when
        stable) and the list of failed criteria.
    """
    criteria = criteria or Criteria()
    k = params.motor.gear_ratio
    asym = asymmetry_stiffness_nm_per_rad(params)
    points: list[SpeedPoint] = []
    loops: list[DiscreteLoop] = []
    for f_e in speeds_hz:
        grid = loop_grid(params, f_e)
        w_e = 2 * np.pi * f_e
        vd = controller.vd_v
        if controller.vd_schedule is not None:  # the V_d the step applies at this point
            vd = controller.vd_at(w_e / k, operating_point(params, w_e, vd).vq_v)
        plant = sampled_plant_matrices(params, w_e, vd_v=vd)
        loop = DiscreteLoop(plant, controller)
        lw = loop.response(grid)
        margins = loop_margins(loop.response, grid, nyquist=True)
        poles = loop.closed_loop_poles()
        radius = float(np.abs(poles).max())
        # small-gain index of the periodic stiffnesses (module docstring)
        op = plant.operating
        mesh = mesh_stiffness_nm_per_rad(params, op.vd_v, op.vq_v, op.omega_e_rad_s)
        m_resp = plant.response("theta", "t_load", grid) / (1 + lw)
        gamma = float(np.max(np.abs(m_resp)) * (asym + mesh))
        point = SpeedPoint(float(f_e), margins, radius < 1.0, radius, gamma, mesh)
        point.steady_vq_v = plant.operating.vq_v
        point.vq_limit_v = controller.vq_limit_v
        points.append(point)
        loops.append(loop)

    stable = [i for i, p in enumerate(points) if p.stable]
    if stable:
        wc = min(points[i].margins.crossover_w_rad_s for i in stable)
        duration = horizon_s(wc if np.isfinite(wc) else 1.0)
        step = 2 * np.pi * STEP_ELECTRIC_HZ / k
        runs = [loops[i] for i in stable]
        nst = len(stable)
        sim = simulate_steps(
            runs * 2,
            controller,
            duration,
            omega_step_rad_s=[step] * nst + [0.0] * nst,
            load_step_nm=[0.0] * nst + [-LOAD_STEP_NM] * nst,
        )
        t = sim["t_s"]
        lim = controller.vq_limit_v
        for j, i in enumerate(stable):
            y = sim["speed_rad_s"][j]
            vq = sim["v_q_v"][j]
            rise, settle, over = _metrics(t, y, step)
            peak = float(np.max(np.abs(vq)))
            # saturated: the steady V_q of the point plus the step's excursion reach the limit
            total = abs(points[i].steady_vq_v) + peak
            points[i].step = StepMetrics(
                step, rise, settle, over, peak, bool(total >= lim * (1 - 1e-6))
            )
            dip = sim["speed_rad_s"][nst + j]
            peak_dip = float(np.max(np.abs(dip)))
            rec = time_to_band_s(t, dip, 0.0, SETTLING_BAND * peak_dip)
            points[i].load_step = LoadStepMetrics(LOAD_STEP_NM, peak_dip, rec)
    for p in points:
        p.failures = _failures(p, criteria)
    return points
