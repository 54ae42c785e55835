"""The linear dq-frame plant of the engaged PAD (continuous), and the free ring.

**Continuous engaged plant** (:func:`dq_plant`). While the ring is in contact it
is held at r = ρ and its orbit angle is locked to kθ, so its mass is already in
J_eq = J_r + M_T k²ρ² and the free-ring 720/740 Hz mode is *not* in the torque
path (notes §6). The engaged plant is the linearisation of the derived model
(13) at the shaft speed Ω0 = ω_e/k: ``J Ω̇ + B Ω = G v_q + T_load``, ``θ̇ = Ω``,
``F_N = N v_d + (∂F_N/∂Ω) Ω`` with J, B, G from
:func:`pad_design.model.rigid_coefficients` and the sensitivities from the
generated :func:`pad_design._equations.normal_force_sensitivities` (the
centrifugal term of (13a)). The resonances enter through K_s = M_T ω_r² in F_N
and the x/y asymmetry (a 2ω_e stiffness k²ρ²(K_x − K_y)cos 2α, bounded by a
small-gain index in :mod:`pad_design.verification`, with the gearing's transmission
error, :func:`mesh_stiffness_nm_per_rad`); the rotor-removed ring is
its own plant, :func:`free_ring_plant`.

The sampled form of the same plant, as the drive samples it, is
:mod:`pad_design.sampled_plant`.

Inputs ``v_d, v_q`` (V), ``t_load`` (N·m); outputs ``f_n`` (N), ``omega`` (rad/s),
``theta`` (rad).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pad_design import _equations as eq
from pad_design.model import gear_angle, rigid_coefficients
from pad_design.params import PadParams

if TYPE_CHECKING:  # python-control imports matplotlib: only when a system is asked for
    import control

__all__ = [
    "INPUTS",
    "OUTPUTS",
    "asymmetry_stiffness_nm_per_rad",
    "dq_plant",
    "dq_plant_matrices",
    "free_ring_plant",
    "free_ring_plant_matrices",
    "mesh_stiffness_nm_per_rad",
    "system_name",
]

INPUTS = ("v_d", "v_q", "t_load")
OUTPUTS = ("f_n", "omega", "theta")
STATES = ("omega", "theta")


def system_name(prefix: str, omega_e_rad_s: float) -> str:
    """A python-control system name that carries the electric speed (``pad_dq_fe100Hz``)."""
    f_e_hz = omega_e_rad_s / (2 * np.pi)
    return f"{prefix}_fe{f_e_hz:.6g}Hz".replace(".", "p")


# ---------------------------------------------------------------------------- continuous
def dq_plant_matrices(
    params: PadParams, omega_e_rad_s: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of :func:`dq_plant` as numpy arrays; states (Ω, θ)."""
    rc = rigid_coefficients(params)
    m = params.motor
    dfn_dvd, dfn_domega = eq.normal_force_sensitivities(
        omega_e_rad_s / m.gear_ratio,
        m.gear_ratio,
        m.orbit_radius_m,
        m.total_mass_kg,
        m.force_factor_n_per_v,
    )
    j, b, g = rc.inertia_kgm2, rc.damping_nms, rc.torque_constant_nm_per_v
    a_mat = np.array([[-b / j, 0.0], [1.0, 0.0]])
    b_mat = np.array([[0.0, g / j, 1.0 / j], [0.0, 0.0, 0.0]])
    c_mat = np.array([[float(dfn_domega), 0.0], [1.0, 0.0], [0.0, 1.0]])
    d_mat = np.zeros((3, 3))
    d_mat[0, 0] = float(dfn_dvd)
    return a_mat, b_mat, c_mat, d_mat


def dq_plant(params: PadParams, omega_e_rad_s: float = 0.0) -> control.StateSpace:
    """The continuous engaged plant in the dq frame at electric speed ``omega_e_rad_s``.

    The linearisation of the derived rigid model (13) with an ideal modulator
    (the applied dq voltage is the commanded one); the sample hold is in
    :func:`~pad_design.sampled_plant.sampled_plant`.

    Parameters
    ----------
    params
        Parameter set.
    omega_e_rad_s
        Electric angular speed ω_e = k Ω0 of the operating point (rad/s).

    Returns
    -------
    control.StateSpace
        States ``omega, theta``; inputs ``v_d, v_q, t_load``; outputs
        ``f_n, omega, theta`` (small-signal deviations). ``f_n`` has the
        feedthrough N from ``v_d`` and the centrifugal sensitivity 2k²M_TρΩ0.

    Examples
    --------
    >>> import math
    >>> from pad_design.params import preset
    >>> sys = dq_plant(preset(), 2 * math.pi * 100.0)
    >>> sys.input_labels, sys.output_labels
    (['v_d', 'v_q', 't_load'], ['f_n', 'omega', 'theta'])
    """
    import control

    a, b, c, d = dq_plant_matrices(params, omega_e_rad_s)
    return control.ss(
        a,
        b,
        c,
        d,
        inputs=list(INPUTS),
        outputs=list(OUTPUTS),
        states=list(STATES),
        name=system_name("pad_dq", omega_e_rad_s),
    )


def free_ring_plant_matrices(params: PadParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of :func:`free_ring_plant`: states (u_x, u_y, u̇_x, u̇_y).

    Columns are read off the generated ``ring_acceleration`` (linear in its
    arguments) at unit vectors, so no equation is retyped.
    """
    m = params.motor
    args = (
        m.total_mass_kg,
        m.stiffness_x_n_per_m,
        m.stiffness_y_n_per_m,
        m.force_factor_n_per_v,
        m.damping_x_ns_per_m,
        m.damping_y_ns_per_m,
    )
    basis = np.eye(6)  # u_x, u_y, u̇_x, u̇_y, v_x, v_y
    acc = np.array(
        [eq.ring_acceleration(*col[:4], col[4], col[5], 0.0, 0.0, *args) for col in basis.T]
    ).T  # (2, 6): ∂(a_x, a_y)/∂(state, input)
    a = np.zeros((4, 4))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, :] = acc[:, :4]
    b = np.zeros((4, 2))
    b[2:4, :] = acc[:, 4:]
    c = np.zeros((2, 4))
    c[:, 0:2] = np.eye(2)
    return a, b, c


def free_ring_plant(params: PadParams) -> control.StateSpace:
    """The ring on its benders with the rotor removed (stationary x/y frame).

    The test of sec. IV-B: its x and y responses peak at f_x = 720 Hz and
    f_y = 740 Hz with the modal damping ζ_x, ζ_y. Inputs ``v_x, v_y`` (V),
    outputs ``u_x, u_y`` (m).
    """
    import control

    a, b, c = free_ring_plant_matrices(params)
    return control.ss(
        a,
        b,
        c,
        np.zeros((2, 2)),
        inputs=["v_x", "v_y"],
        outputs=["u_x", "u_y"],
        states=["u_x", "u_y", "udot_x", "udot_y"],
        name="pad_free_ring",
    )


def asymmetry_stiffness_nm_per_rad(params: PadParams) -> float:
    """|∂T/∂θ| amplitude of the x/y asymmetry torque: k²ρ²|K_x − K_y| (N·m/rad).

    The generated (13b) carries ``kρ²(K_x − K_y) sin(2kθ)/2``; its θ-derivative
    is a stiffness modulated at 2α, read here from the generated function.
    """
    m = params.motor
    k, rho = m.gear_ratio, m.orbit_radius_m
    j = 1.0  # dΩ/dt with J = 1 is the torque

    def torque(theta: float) -> float:
        # J_r chosen so that J_eq = 1: the generated function returns the torque itself
        return float(
            eq.shaft_acceleration_dq(
                0.0,
                theta,
                0.0,
                0.0,
                0.0,
                k,
                rho,
                m.total_mass_kg,
                j - k**2 * m.total_mass_kg * rho**2,
                m.stiffness_x_n_per_m,
                m.stiffness_y_n_per_m,
                0.0,
                0.0,
            )
        )

    h = 1e-4 / k
    return abs(torque(h) - torque(-h)) / (2 * h)


def mesh_stiffness_nm_per_rad(
    params: PadParams, vd_v: float, vq_v: float, omega_e_rad_s: float = 0.0
) -> float:
    """|∂T/∂θ| amplitude of the torque ripple of the gearing's transmission error (N·m/rad).

    With the mesh α = A(θ) = kθ + ε sin(kθ + φ_ε) (:func:`pad_design.model.gear_angle`)
    the vector the controller places at kθ is off the ring's angle by ε sin(kθ + φ_ε),
    and the gear ratio κ = A'(θ) ripples: the engaged torque
    κNρ(V_q cos e − V_d sin e) − M_T κκ'ρ²Ω² varies over each tooth, a stiffness of
    amplitude ≈ kGε√(V_d² + V_q²) at the electric period. Read here from the generated
    :func:`pad_design._equations.engaged_shaft_acceleration` (symmetric axes, the
    asymmetry is :func:`asymmetry_stiffness_nm_per_rad`) over one electric period.

    Parameters
    ----------
    params
        Parameter set (``motor.transmission_error_rad``, ``_phase_rad``).
    vd_v, vq_v
        The operating point's V_d and V_q (V), in the controller's frame at kθ.
    omega_e_rad_s
        Electric speed (rad/s) of the operating point (the κκ'Ω² term).
    """
    m = params.motor
    k, rho, m_t = m.gear_ratio, m.orbit_radius_m, m.total_mass_kg
    eps, phase = m.transmission_error_rad, m.transmission_error_phase_rad
    if eps == 0.0:
        return 0.0
    k_s = m.stiffness_mean_n_per_m

    def torque(theta: np.ndarray) -> np.ndarray:
        alpha, kappa, kappa_p = gear_angle(theta, k, eps, phase)
        v_x, v_y = eq.dq_to_xy(vd_v, vq_v, k * theta)
        j_r = 1.0 - m_t * kappa**2 * rho**2  # J_eq = 1: the generated Ω̇ is the torque
        omega = omega_e_rad_s / k
        args = (omega, alpha, kappa, kappa_p, v_x, v_y, 0.0, rho, m_t, j_r, k_s, k_s)
        return eq.engaged_shaft_acceleration(*args, m.force_factor_n_per_v, 0.0)

    theta = (np.linspace(0.0, 2 * np.pi, 256, endpoint=False) - phase) / k
    h = 1e-5 / k
    return float(np.max(np.abs(torque(theta + h) - torque(theta - h))) / (2 * h))
