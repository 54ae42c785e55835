"""The paper's printed equations, compared term by term with the derivation.

The printed forms below are transcribed from the paper (they are its text,
not the toolkit's equations). Each :class:`TermCheck` compares one printed
term with what :func:`pad_design.symbolic.derivation.derive` gives in both
gear conventions; the verdicts are computed with ``sympy.simplify(a - b) == 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from itertools import combinations

import sympy as sp

from pad_design.symbolic.derivation import (
    S,
    derive,
    dq_equations,
    dq_rotation_printed,
    symmetric,
    torque_from_phase,
)

__all__ = ["TermCheck", "printed_forms", "term_checks"]

A, B = "alpha=k*theta", "theta=k*alpha"


def printed_forms() -> dict[str, sp.Expr]:
    """Printed right-hand sides of the paper, with J_eq as printed in (6b)."""
    s = S
    kt = s.k * s.th
    J_eq = s.M_T * s.rho**2 / s.k**2 + s.J_r
    return {
        "(6a) F_N": s.M_T * s.rho * s.k**2 * s.Omega**2
        - s.K_s * s.rho
        + s.N * (s.Vx * sp.cos(kt) + s.Vy * sp.sin(kt)),
        "(6b) J_eq": J_eq,
        "(6b) damping": s.k * s.d * s.rho**2,
        "(6b) drive gain": s.N * s.rho / s.k,
        "(7a) Q_x": s.N * s.rho * sp.cos(kt) + s.C * s.Vx,
        "(7b) Q_y": s.N * s.rho * sp.sin(kt) + s.C * s.Vy,
        "(11) T_m": s.N * s.V * s.rho * sp.sin(s.phi),
        "(13a) F_N": (s.M + s.M_s) * s.rho * s.k**2 * s.Omega**2 - s.K_s * s.rho + s.N * s.Vd,
        # (13b): J_eq Ω̇ + k d ρ² Ω = N ρ V_q + k T, as coefficients of (Ω̇, Ω, V_q, T)
        "(13b) coefficients": sp.Matrix([J_eq, s.k * s.d * s.rho**2, s.N * s.rho, s.k]),
        "(6b) coefficients": sp.Matrix([J_eq, s.k * s.d * s.rho**2, s.N * s.rho / s.k, 1]),
    }


@dataclass(frozen=True)
class TermCheck:
    """One printed term against the derivation in both conventions."""

    equation: str
    printed: sp.Expr
    derived: sp.Expr  # in the toolkit's convention α = kθ
    matches_alpha_k_theta: bool
    matches_theta_k_alpha: bool
    explanation: str
    #: False for misprints that no gear convention explains (e.g. a transposed matrix)
    convention_dependent: bool = True

    @property
    def is_misprint(self) -> bool:
        """True when the printed term disagrees with the toolkit's convention α = kθ."""
        return not self.matches_alpha_k_theta


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.expand(a - b)) == 0


def _proportional(p: sp.Matrix, q: sp.Matrix) -> bool:
    """True when the coefficient vectors p and q differ by one common factor."""
    return all(_same(p[i] * q[j], p[j] * q[i]) for i, j in combinations(range(len(p)), 2))


def _fn_printed_symmetric(conv: str) -> sp.Expr:
    return symmetric(derive(conv).normal_force.subs(S.M, S.M_T - S.M_s))


@cache
def term_checks() -> tuple[TermCheck, ...]:
    """Compare every printed term of (6)–(13) with the derivation.

    Returns
    -------
    tuple of TermCheck
        One per term, misprints and matches alike.
    """
    s = S
    pf = printed_forms()
    dA, dB = derive(A), derive(B)
    coeffs = {
        c: sp.Matrix([d.shaft_inertia, d.shaft_damping, d.drive_gain, 1])
        for c, d in ((A, dA), (B, dB))
    }
    checks: list[TermCheck] = []

    def add(
        eq: str,
        printed: sp.Expr,
        derived_a: sp.Expr,
        derived_b: sp.Expr,
        why: str,
        compare=_same,
        convention_dependent: bool = True,
    ) -> None:
        checks.append(
            TermCheck(
                eq,
                printed,
                derived_a,
                compare(printed, derived_a),
                compare(printed, derived_b),
                why,
                convention_dependent,
            )
        )

    add(
        "(6a) F_N",
        pf["(6a) F_N"],
        _fn_printed_symmetric(A),
        _fn_printed_symmetric(B),
        "Matches α = kθ. Under the printed constraint θ = kα the centrifugal term would be "
        "M_T ρ Ω²/k² and the angle θ/k: (6a) already uses α = kθ, contradicting (4).",
    )
    add(
        "(6b) J_eq",
        pf["(6b) J_eq"],
        dA.shaft_inertia,
        dB.shaft_inertia,
        "Printed M_T ρ²/k² + J_r follows θ = kα (k = 1/178). With α = kθ, k = 178 the ring "
        "reflects as M_T k² ρ²; the printed ring term (~2e-17 kg·m² with the preset) "
        "would make its "
        "inertia vanish.",
    )
    add(
        "(6b) damping",
        pf["(6b) damping"],
        dA.shaft_damping,
        dB.shaft_damping,
        "Printed k d ρ² matches neither convention: k² d ρ² (α = kθ) or d ρ²/k² (θ = kα).",
    )
    add(
        "(6b) drive gain",
        pf["(6b) drive gain"],
        dA.drive_gain,
        dB.drive_gain,
        "Printed N ρ / k follows θ = kα; with α = kθ the torque per volt of V_q is k N ρ.",
    )
    add(
        "(6b) as a whole",
        pf["(6b) coefficients"],
        coeffs[A],
        coeffs[B],
        "No common factor makes the printed (J_eq, damping, gain, 1) proportional to a "
        "derived shaft equation.",
        compare=_proportional,
    )
    add(
        "(7a) Q_x",
        pf["(7a) Q_x"],
        dA.charges[0],
        dB.charges[0],
        "Matches α = kθ (the printed angle kθ).",
    )
    add(
        "(7b) Q_y",
        pf["(7b) Q_y"],
        dA.charges[1],
        dB.charges[1],
        "Matches α = kθ (the printed angle kθ).",
    )
    tm_b = sp.simplify(torque_from_phase() * dB.drive_gain / dA.drive_gain)
    add(
        "(11) T_m",
        pf["(11) T_m"],
        torque_from_phase(),
        tm_b,
        "The printed N ρ V sin φ drops the gear ratio: k N ρ V sin φ (α = kθ) or "
        "N ρ V sin φ / k (θ = kα). Eq. (8) and (9) carry 1/k, the θ = kα form.",
    )
    dq = dq_equations()
    fn13 = dq["normal_force_symmetric"].subs(S.M_T, S.M + S.M_s)
    add(
        "(13a) F_N",
        pf["(13a) F_N"],
        fn13,
        fn13.subs(s.k, 1 / s.k),
        "Matches α = kθ with the corrected transform (12).",
    )
    add(
        "(13b) as a whole",
        pf["(13b) coefficients"],
        coeffs[A],
        coeffs[B],
        "Printed J_eq Ω̇ + k d ρ² Ω = N ρ V_q + k T: (6b) times k on the right only. "
        "Derived (α = kθ): (J_r + M_T k² ρ²) Ω̇ + k² d ρ² Ω = k N ρ V_q + T. No single "
        "convention makes all its ratios consistent.",
        compare=_proportional,
    )
    # (12): with the printed matrix, the projection of V on the ring direction is not V_d.
    al = dA.electric_angle
    vxy = dq_rotation_printed(al) * sp.Matrix([s.Vd, s.Vq])
    proj_printed = sp.simplify(sp.trigsimp(vxy[0] * sp.cos(al) + vxy[1] * sp.sin(al)))
    add(
        "(12) transform",
        proj_printed,
        s.Vd,
        s.Vd,
        "Not a gear-convention matter: the printed [[cos, sin], [−sin, cos]] is the inverse "
        "map (xy → dq) written as dq → xy; used as printed, the d component is not the "
        "projection n·V of (6a). The consistent map is "
        "z_xy = [[cos α, −sin α], [sin α, cos α]] z_dq, which with (10) gives "
        "V_d = V cos φ and V_q = V sin φ.",
        convention_dependent=False,
    )
    return tuple(checks)


def other_remarks() -> tuple[tuple[str, str], ...]:
    """Misprints that are not a single term of (6)–(13), with the reason."""
    return (
        (
            "(1) factor 2",
            "F_a = 2(N V − K_s u) disagrees with the Lagrangian (3), which gives "
            "N V − K_s u per axis; the derivation follows (3) (a factor 2 can be absorbed into "
            "N and K_s).",
        ),
        (
            "Lagrange procedure",
            "The dissipation enters as −∂W_diss/∂q̇ (Rayleigh), not "
            "−∂W_diss/∂q as printed: taken literally, ∂/∂r of (5) adds a spurious d r α̇² "
            "force and ∂/∂α = 0 removes all damping from (6b).",
        ),
        (
            "W_c sign",
            "With W_c = +(r − ρ) F_N and +∂W_c/∂q as printed, the procedure gives −F_N of "
            "(6a); the printed (6a) holds with F_N = −λ_r, the force with which the ring "
            "presses on the gear (positive in contact), which the toolkit uses.",
        ),
        (
            "n·F (sec. III-A)",
            "(V_x cos α + V_y sin α) = n·F misses the factor N: n·F = N (V_x cos α + V_y sin α).",
        ),
        (
            "(4) constraint",
            "θ − kα = 0 as printed needs k = 1/178, but (6a), (7), (10) and "
            "sec. V use α = kθ with k = 178; the toolkit uses α − kθ = 0.",
        ),
        (
            "(8)/(9) T_m",
            "The printed 1/k factor follows θ = kα; with α = kθ, T_m = k N ρ V_q = k u ∧ F.",
        ),
    )
