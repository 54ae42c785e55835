"""The orbit radius ρ (hence K_s ρ / N) from stall tests, through the simulator.

With the FRFs (f_x, f_y, ζ and N/M_T) and the shaft (J_eq, B, G = k N ρ, T_c)
identified, ρ is the one unknown left: N = G/(kρ), M_T = N/(N/M_T),
J_r = J_eq − M_T k²ρ², B_visc = B − k² d ρ² (:func:`candidate_motor`). A larger ρ at the
same G means a weaker contact (N V_d against K_s ρ), so more of the tests stall. Each
test is simulated as the bench ran it (:class:`~pad_design.simulation.model.PadModel`
with its constant load, the speed ramped from rest over ``ramp_s``; vector control with
the toolkit's integral controller at ``bandwidth_hz`` and the test's V_d, or the
open-loop generator at its amplitude), and *stalled* is the simulator's verdict (a tooth
slipped, or the shaft stopped: :func:`stalled`). The radii at which the simulated
outcomes match the observed ones form an interval (the outcomes flip one by one as ρ
grows): bisection finds the radius at which as many tests stall as were observed, and
then the edges of the interval around it. The edges allow one more mismatch per test
series (drive, load, frequency) than the best radius: a series locates its boundary to
one step of its grid, and the other fitted values shift the simulated boundary by about
that much. When no radius
matches every test, the radii with the fewest mismatches are reported, and the
mismatch is a problem. The bracket's width is the test grid's resolution: tests near
the boundary (V_d steps of 0.5 V, say) narrow it.

A stall, not a loss of contact, is what a bench sees: the simulator shows the ring
bouncing off the teeth well before it slips one (``PulloutReport.warnings``), so the
sampled criterion the tuner uses (F_N ≥ 0 over a hold) is a stricter one than these
tests measure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pad_design import _equations as eq
from pad_design.identification.bench_data import StallPoint
from pad_design.params import PadParams

__all__ = ["ThresholdFit", "candidate_motor", "fit_threshold", "stalled"]

#: bisection steps per edge (the centre gets three more)
BISECTIONS = 6
#: more mismatched tests than this fraction at the best radius make the fit poor
MAX_MISMATCH_FRACTION = 0.10


def stalled(report) -> bool:
    """A bench's "stalled": a tooth slipped or the shaft stopped.

    ``report`` is a :class:`~pad_design.simulation.report.PulloutReport`.
    """
    return bool(report.pulled_out or report.stalled)


def candidate_motor(
    base: PadParams, rho_m: float, *, modes: dict[str, float], shaft: dict[str, float]
) -> PadParams:
    """The motor with orbit radius ``rho_m`` and everything else the fits fixed.

    ``modes``: ``f_x_hz, f_y_hz, zeta_x, zeta_y, n_per_mt``; ``shaft``:
    ``inertia_kgm2`` (J_eq), ``damping_nms`` (B total), ``torque_constant_nm_per_v``,
    ``coulomb_nm``. M_T is split between benders and ring as in ``base`` (only M_T enters
    the model). Raises :class:`~pad_design.errors.ParameterError` when ``rho_m`` leaves
    J_r or B_visc ≤ 0.
    """
    m = base.motor
    k = m.gear_ratio
    # G = k N ρ is linear in N: the derivation's G at N = 1 (eq. (13b)) gives N
    n = shaft["torque_constant_nm_per_v"] / eq.rigid_coefficients(k, rho_m, 0.0, 0.0, 1.0, 0.0)[2]
    m_t = n / modes["n_per_mt"]
    share = m.actuator_mass_kg / m.total_mass_kg
    w_x, w_y = 2 * math.pi * modes["f_x_hz"], 2 * math.pi * modes["f_y_hz"]
    d_mean = 0.5 * (2 * modes["zeta_x"] * m_t * w_x + 2 * modes["zeta_y"] * m_t * w_y)
    ring = eq.rigid_coefficients(k, rho_m, m_t, 0.0, n, d_mean)  # the ring's J and B shares
    return base.replace(
        motor={
            "orbit_radius_m": rho_m,
            "force_factor_n_per_v": n,
            "actuator_mass_kg": share * m_t,
            "ring_mass_kg": (1 - share) * m_t,
            "f_x_hz": modes["f_x_hz"],
            "f_y_hz": modes["f_y_hz"],
            "zeta_x": modes["zeta_x"],
            "zeta_y": modes["zeta_y"],
            "shaft_inertia_kgm2": shaft["inertia_kgm2"] - ring[0],
            "viscous_nms": shaft["damping_nms"] - ring[1],
            "coulomb_nm": max(shaft["coulomb_nm"], 0.0),
        }
    )


def largest_radius_m(base: PadParams, modes: dict[str, float], shaft: dict[str, float]) -> float:
    """The largest ρ that leaves J_r and B_visc positive (and within the field's range)."""
    k = base.motor.gear_ratio
    a, g = modes["n_per_mt"], shaft["torque_constant_nm_per_v"]
    zeta_w = 0.5 * (
        modes["zeta_x"] * 2 * math.pi * modes["f_x_hz"]
        + modes["zeta_y"] * 2 * math.pi * modes["f_y_hz"]
    )
    by_inertia = shaft["inertia_kgm2"] * a / (g * k)  # J_r = J_eq − G k ρ / (N/M_T)
    by_damping = shaft["damping_nms"] * a / (2 * k * g * zeta_w)
    return 0.98 * min(by_inertia, by_damping, 0.999e-3)


@dataclass(frozen=True)
class ThresholdFit:
    """The orbit radius the stall tests allow.

    Attributes
    ----------
    rho_bracket_m
        (lo, hi): the radii whose simulated outcomes match the tests best (NaN on a
        side no test bounds).
    mismatches
        Tests the best radii still get wrong (0: all matched).
    scan
        (ρ, mismatches) of every radius simulated.
    points
        The tests.
    problems
        Contradictions and missing bounds.
    """

    rho_bracket_m: tuple[float, float]
    mismatches: int
    scan: list[tuple[float, int]] = field(repr=False)
    points: list[StallPoint] = field(repr=False)
    problems: tuple[str, ...] = ()

    @property
    def determined(self) -> bool:
        """Both sides bounded."""
        lo, hi = self.rho_bracket_m
        return bool(np.isfinite(lo) and np.isfinite(hi))

    @property
    def rho_m(self) -> float:
        """The bracket's geometric middle (NaN when not determined)."""
        lo, hi = self.rho_bracket_m
        return math.sqrt(lo * hi) if self.determined else math.nan


def simulate_tests(
    params: PadParams,
    points: list[StallPoint],
    *,
    bandwidth_hz: float = 13.0,
    duration_s: float = 0.4,
    ramp_s: float = 0.1,
) -> np.ndarray:
    """The simulated outcome (True: stalled) of every test on the motor ``params``."""
    from dataclasses import replace

    from pad_design.simulation.drive import OpenLoopDrive, VectorDrive, frequency_ramp
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.simulation.report import pullout_report
    from pad_design.tuning import design_controller

    k = params.motor.gear_ratio
    out = np.zeros(len(points), bool)
    for kind in ("vector", "open"):
        idx = [i for i, pt in enumerate(points) if pt.drive == kind]
        if not idx:
            continue
        pts = [points[i] for i in idx]
        loads = [replace(params.load, torque_nm=-pt.load_nm) for pt in pts]
        f = np.array([pt.frequency_hz for pt in pts])
        v = np.array([pt.voltage_v for pt in pts])
        model = PadModel(params, len(pts), loads=loads)
        if kind == "vector":
            ref = 2 * math.pi * f / k
            drive = VectorDrive(
                design_controller(params, bandwidth_hz),
                lambda t, ref=ref: ref * min(t / ramp_s, 1.0),
                vd_v=v,
            )
        else:
            drive = OpenLoopDrive(
                v,
                frequency_ramp(f, 0.0, ramp_s),
                params.drive.sample_time_s,
                k,
                params.drive.voltage_limit_v,
            )
        res = simulate(model, drive, duration_s, record_every=8)
        for j, i in enumerate(idx):
            rep = pullout_report(res, j, target_speed_rad_s=2 * math.pi * f[j] / k, load=loads[j])
            out[i] = stalled(rep)
    return out


def fit_threshold(
    points: list[StallPoint],
    base: PadParams,
    *,
    modes: dict[str, float],
    shaft: dict[str, float],
    bandwidth_hz: float = 13.0,
) -> ThresholdFit:
    """Bracket ρ from the stall tests (module docstring).

    Parameters
    ----------
    points
        The stall tests (:func:`~pad_design.identification.bench_data.read_stall`).
    base
        Gear ratio, sample rate, delay, encoder, limits and transmission error of the drive.
    modes
        ``f_x_hz, f_y_hz, zeta_x, zeta_y, n_per_mt`` from the FRF fits.
    shaft
        ``inertia_kgm2, damping_nms, torque_constant_nm_per_v, coulomb_nm`` (shaft fit).
    bandwidth_hz
        The speed loop the vector-control tests ran with (integral controller).
    """
    observed = np.array([pt.stalled for pt in points])
    rho_max = largest_radius_m(base, modes, shaft)
    rho_min = rho_max * 1e-3
    cache: dict[float, np.ndarray] = {}

    def predicted(rho: float) -> np.ndarray:
        if rho not in cache:
            params = candidate_motor(base, rho, modes=modes, shaft=shaft)
            cache[rho] = simulate_tests(params, points, bandwidth_hz=bandwidth_hz)
        return cache[rho]

    def mismatches(rho: float) -> int:
        return int(np.sum(predicted(rho) != observed))

    # 1. the radius at which as many tests stall as observed (the count grows with ρ)
    lo_r, hi_r = rho_min, rho_max
    for _ in range(BISECTIONS + 3):
        mid = math.sqrt(lo_r * hi_r)
        if np.sum(predicted(mid)) < np.sum(observed):
            lo_r = mid
        else:
            hi_r = mid
    centre = min(cache, key=lambda r: (mismatches(r), abs(math.log(r / math.sqrt(lo_r * hi_r)))))
    best = mismatches(centre)

    # 2. the edges, by bisection from the centre outwards: the radii within one test step
    # of the best match, i.e. at most one more mismatch per test series (drive, load,
    # frequency), since each series locates its boundary only to one step of its grid
    series = len({(pt.drive, pt.load_nm, pt.frequency_hz) for pt in points})
    allowed = best + series

    def edge(inside: float, outside: float) -> float:
        if mismatches(outside) <= allowed:
            return math.nan  # the data do not bound this side within the admissible range
        for _ in range(BISECTIONS):
            mid = math.sqrt(inside * outside)
            if mismatches(mid) <= allowed:
                inside = mid
            else:
                outside = mid
        return outside

    lo = edge(centre, rho_min)
    hi = edge(centre, rho_max)
    problems = []
    if best > MAX_MISMATCH_FRACTION * len(points):
        problems.append(
            f"the stall tests: no orbit radius reproduces every test with the identified "
            f"model ({best} of {len(points)} mismatched at best, at most "
            f"{MAX_MISMATCH_FRACTION:.0%}): check the loads, V_d and frequencies of the table"
        )
    if not math.isfinite(lo):
        problems.append(
            "the stall tests: even the smallest admissible ρ reproduces them: add tests "
            "that carry at low V_d to bound ρ from below"
        )
    if not math.isfinite(hi):
        problems.append(
            "the stall tests: even the largest admissible ρ reproduces them: add tests "
            "that stall to bound ρ from above"
        )
    scan = sorted((r, mismatches(r)) for r in cache)
    return ThresholdFit((lo, hi), best, scan, points, tuple(problems))
