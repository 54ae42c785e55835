"""The engaged rigid model bound to a parameter set.

Thin wrappers that pass the parameters to the functions printed from the
derivation (:mod:`pad_design._equations`); no equation is written here.
Also the load models, which are inputs to the model rather than part of the
derivation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pad_design import _equations as eq
from pad_design.params import STANDARD_GRAVITY_M_S2, Load, Motor, PadParams

__all__ = [
    "RigidCoefficients",
    "gear_angle",
    "load_torque",
    "normal_force_dq",
    "rigid_coefficients",
    "shaft_acceleration_dq",
]


@dataclass(frozen=True)
class RigidCoefficients:
    """Coefficients of the engaged shaft equation ``J Ω̇ + B Ω = G V_q + T``.

    Attributes
    ----------
    inertia_kgm2
        J_r + M_T k² ρ² plus the load's added and lever inertia.
    damping_nms
        Bender damping reflected to the shaft (k² d ρ²) plus the viscous loss B.
    torque_constant_nm_per_v
        G = k N ρ.
    ring_damping_nms
        The k² d ρ² part of ``damping_nms``.
    """

    inertia_kgm2: float
    damping_nms: float
    torque_constant_nm_per_v: float
    ring_damping_nms: float

    @property
    def mechanical_pole_rad_s(self) -> float:
        """B / J, the corner of the speed-vs-V_q response."""
        return self.damping_nms / self.inertia_kgm2


def _motor_args(m: Motor, extra_inertia: float = 0.0) -> dict[str, float]:
    return {
        "k": m.gear_ratio,
        "rho": m.orbit_radius_m,
        "m_t": m.total_mass_kg,
        "j_r": m.shaft_inertia_kgm2 + extra_inertia,
        "k_x": m.stiffness_x_n_per_m,
        "k_y": m.stiffness_y_n_per_m,
        "n": m.force_factor_n_per_v,
        "d": m.damping_mean_ns_per_m,
    }


def rigid_coefficients(params: PadParams) -> RigidCoefficients:
    """J, B and G of the engaged model (eq. (13b) derived) for ``params``."""
    m = params.motor
    j_eq, b_ring, g = eq.rigid_coefficients(
        m.gear_ratio,
        m.orbit_radius_m,
        m.total_mass_kg,
        m.shaft_inertia_kgm2,
        m.force_factor_n_per_v,
        m.damping_mean_ns_per_m,
    )
    return RigidCoefficients(
        inertia_kgm2=float(j_eq) + params.load.total_inertia_kgm2,
        damping_nms=float(b_ring) + m.viscous_nms,
        torque_constant_nm_per_v=float(g),
        ring_damping_nms=float(b_ring),
    )


def load_torque(load: Load, theta: np.ndarray | float, omega: np.ndarray | float = 0.0):
    """Torque the load applies to the shaft (N·m): constant torque plus the lever's gravity
    (``pad_design.symbolic.derivation.load_model``, printed).

    The lever torque is ``−m g L cos(θ − θ0)``: it opposes forward rotation
    while the lever rises from horizontal.
    """
    _ = omega  # the load models here do not depend on speed (viscous loss is the motor's)
    return eq.load_torque(
        theta,
        load.torque_nm,
        load.lever_mass_kg,
        load.lever_length_m,
        load.lever_zero_angle_rad,
        STANDARD_GRAVITY_M_S2,
    )


def gear_angle(theta, k, error_rad, phase_rad):
    """The ring's orbit angle α = A(θ) imposed by the mesh, and its derivatives
    (``pad_design.symbolic.derivation.mesh_angle``, printed).

    A(θ) = kθ + ε sin(kθ + φ_ε): perfect gearing plus a transmission error with
    the period of one tooth (one electric period), the paper's "gearing profile"
    (sec. IV-B, Fig. 4: a speed ripple at the electric period). The engaged
    equations take α, κ = A'(θ) and κ' = A''(θ)
    (:func:`pad_design.symbolic.derivation.transmission_error_equations`).

    Parameters
    ----------
    theta
        Shaft angle θ (rad).
    k
        Gear ratio.
    error_rad, phase_rad
        Amplitude ε and phase φ_ε of the transmission error (electric rad).

    Returns
    -------
    tuple
        (α in rad, κ dimensionless, κ' per rad).
    """
    return eq.gear_angle(theta, k, error_rad, phase_rad)


def normal_force_dq(params: PadParams, omega, theta, v_d, v_q):
    """F_N (N) of the engaged model in the rotating frame (eq. (13a) derived)."""
    a = _motor_args(params.motor)
    return eq.normal_force_dq(
        omega, theta, v_d, v_q, a["k"], a["rho"], a["m_t"], a["k_x"], a["k_y"], a["n"]
    )


def shaft_acceleration_dq(params: PadParams, omega, theta, v_d, v_q, torque_ext):
    """dΩ/dt of the engaged model (eq. (13b) derived), load inertia included.

    ``torque_ext`` is every torque on the shaft other than the motor's
    (load, viscous and Coulomb losses).
    """
    a = _motor_args(params.motor, params.load.total_inertia_kgm2)
    return eq.shaft_acceleration_dq(
        omega,
        theta,
        v_d,
        v_q,
        torque_ext,
        **{k: a[k] for k in ("k", "rho", "m_t", "j_r", "k_x", "k_y", "n", "d")},
    )
