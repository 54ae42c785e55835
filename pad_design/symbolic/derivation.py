"""Symbolic derivation of the PAD model from its Lagrangian, eqs. (3)–(13).

One derivation, one module (about 390 lines): each step feeds the next.

This module is the single source of truth for the motor's equations. It
derives them with sympy by a direct Euler–Lagrange procedure with Lagrange
multipliers for the constraints (4) and a Rayleigh dissipation function (5),
and turns the results into the expressions that the numeric code is generated
from (:mod:`pad_design.symbolic.codegen`).

The derivation is written for stiffness per axis (K_x, K_y) so that the
720/740 Hz split shows its 2α torque ripple; substituting K_x = K_y = K_s
gives the paper's forms. Two conventions for the gear constraint are derived:

* ``"alpha=k*theta"`` (the toolkit's, as in sec. V and eqs. (10)–(11)):
  α − kθ = 0 with k = 178;
* ``"theta=k*alpha"`` (the constraint as printed in (4)): θ − kα = 0, which
  needs k = 1/178.

Comparing each printed term of the paper with both is how
:mod:`pad_design.symbolic.misprints` classifies the misprints.

Only this subpackage imports sympy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

__all__ = [
    "Derivation",
    "S",
    "derive",
    "dq_equations",
    "dq_rotation",
    "free_ring_equations",
    "hold_normal_force",
    "load_model",
    "mesh_angle",
    "symmetric",
    "to_dq",
    "torque_from_phase",
    "transmission_error_equations",
]


class _Symbols:
    """All symbols of the model, named as in the paper."""

    def __init__(self) -> None:
        pos = {"positive": True}
        self.t = sp.Symbol("t", real=True)
        self.M, self.M_s = sp.symbols("M M_s", **pos)
        self.M_T = sp.Symbol("M_T", **pos)
        self.J_r = sp.Symbol("J_r", **pos)
        self.K_x, self.K_y, self.K_s = sp.symbols("K_x K_y K_s", **pos)
        self.N, self.C, self.d = sp.symbols("N C d", **pos)
        self.rho, self.k = sp.symbols("rho k", **pos)
        self.T = sp.Symbol("T", real=True)  # external shaft torque
        # time functions: generalised coordinates q = {r, alpha, theta, V_x, V_y}
        self.r = sp.Function("r", real=True)(self.t)
        self.alpha = sp.Function("alpha", real=True)(self.t)
        self.theta = sp.Function("theta", real=True)(self.t)
        self.V_x = sp.Function("V_x", real=True)(self.t)
        self.V_y = sp.Function("V_y", real=True)(self.t)
        self.lam_r, self.lam_g = sp.symbols("lambda_r lambda_g", real=True)
        # plain symbols for the results
        self.Omega, self.Omega_dot = sp.symbols("Omega Omegadot", real=True)
        self.th, self.al = sp.symbols("theta alpha", real=True)
        self.Vx, self.Vy, self.Vd, self.Vq = sp.symbols("V_x V_y V_d V_q", real=True)
        self.V, self.phi = sp.symbols("V phi", real=True)
        self.psi = sp.Symbol("psi", real=True)  # applied angle minus rotor angle in a hold
        # a gearing with a transmission error, α = A(θ): κ = A'(θ), κ' = A''(θ)
        self.kappa, self.kappa_p = sp.symbols("kappa kappa_p", real=True)
        # its amplitude ε and phase φ_ε (electric rad): A(θ) = kθ + ε sin(kθ + φ_ε)
        self.eps_te, self.phi_te = sp.symbols("epsilon phi_epsilon", real=True)
        # Cartesian ring coordinates for the free (unconstrained) ring
        self.u_x = sp.Function("u_x", real=True)(self.t)
        self.u_y = sp.Function("u_y", real=True)(self.t)
        self.F_cx, self.F_cy = sp.symbols("F_cx F_cy", real=True)


S = _Symbols()


def dq_rotation(angle: sp.Expr) -> sp.Matrix:
    """Corrected eq. (12): ``z_xy = R(α) z_dq`` with ``R = [[cos, −sin], [sin, cos]]``.

    The paper prints the transpose; with the printed matrix the projection of
    the voltage on the ring direction is not V_d (see the misprint table).
    """
    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])


def dq_rotation_printed(angle: sp.Expr) -> sp.Matrix:
    """Eq. (12) exactly as printed."""
    return sp.Matrix([[sp.cos(angle), sp.sin(angle)], [-sp.sin(angle), sp.cos(angle)]])


def lagrangian_terms() -> dict[str, sp.Expr]:
    """The Lagrangians (3) of the x and y actuators, the ring and the shaft.

    The actuators carry their own stiffness K_x, K_y (K_s in the paper).
    """
    s = S
    ux, uy = s.r * sp.cos(s.alpha), s.r * sp.sin(s.alpha)
    vx, vy = sp.diff(ux, s.t), sp.diff(uy, s.t)
    L_x = sp.Rational(1, 2) * s.M * vx**2 - (
        sp.Rational(1, 2) * s.K_x * ux**2
        - s.N * s.V_x * s.r * sp.cos(s.alpha)
        - sp.Rational(1, 2) * s.C * s.V_x**2
    )
    L_y = sp.Rational(1, 2) * s.M * vy**2 - (
        sp.Rational(1, 2) * s.K_y * uy**2
        - s.N * s.V_y * s.r * sp.sin(s.alpha)
        - sp.Rational(1, 2) * s.C * s.V_y**2
    )
    L_r = sp.Rational(1, 2) * s.J_r * sp.diff(s.theta, s.t) ** 2
    L_s = sp.Rational(1, 2) * s.M_s * (vx**2 + vy**2)
    return {"L_x": L_x, "L_y": L_y, "L_r": L_r, "L_s": L_s}


def rayleigh() -> sp.Expr:
    """Rayleigh dissipation (5): ½ d |u̇|²."""
    s = S
    vx = sp.diff(s.r * sp.cos(s.alpha), s.t)
    vy = sp.diff(s.r * sp.sin(s.alpha), s.t)
    return sp.Rational(1, 2) * s.d * (vx**2 + vy**2)


def constraints(convention: str) -> tuple[sp.Expr, sp.Expr]:
    """The holonomic constraints (4): contact r − ρ = 0 and the gear mesh."""
    s = S
    if convention == "alpha=k*theta":
        return s.r - s.rho, s.alpha - s.k * s.theta
    if convention == "theta=k*alpha":
        return s.r - s.rho, s.theta - s.k * s.alpha
    raise ValueError(f"unknown convention {convention!r}")


@dataclass(frozen=True)
class Derivation:
    """Results of the constrained Euler–Lagrange derivation in one convention.

    All expressions use plain symbols: ``theta`` (shaft angle), ``Omega``
    (shaft speed), ``V_x``, ``V_y`` (stationary-frame voltages) and the
    parameters; ``M_T`` stands for M + M_s.

    Attributes
    ----------
    convention
        ``"alpha=k*theta"`` or ``"theta=k*alpha"``.
    euler_lagrange
        The raw Euler–Lagrange residuals per coordinate, with multipliers.
    normal_force
        F_N, the contact force (−λ_r): positive while the ring presses on the gear.
    shaft_inertia, shaft_damping, drive_gain
        Coefficients of the shaft equation ``J Ω̇ + B Ω = G·V_⊥ + T + ripple``
        where V_⊥ = −V_x sin α + V_y cos α (V_q).
    shaft_equation
        The full shaft equation as ``lhs - rhs`` (zero on solutions).
    omega_dot
        Ω̇ solved from it.
    tooth_torque
        The gear multiplier λ_g: the torque the mesh transmits (about the ring's orbit).
    charges
        (Q_x, Q_y), eq. (7).
    electric_angle
        α as a function of θ in this convention.
    """

    convention: str
    euler_lagrange: dict[str, sp.Expr]
    normal_force: sp.Expr
    shaft_inertia: sp.Expr
    shaft_damping: sp.Expr
    drive_gain: sp.Expr
    shaft_equation: sp.Expr
    omega_dot: sp.Expr
    tooth_torque: sp.Expr
    charges: tuple[sp.Expr, sp.Expr]
    electric_angle: sp.Expr

    @property
    def centrifugal_force(self) -> sp.Expr:
        """The Ω² part of F_N."""
        return sp.expand(self.normal_force).coeff(S.Omega, 2) * S.Omega**2


def _euler_lagrange(
    L: sp.Expr, R: sp.Expr, q: sp.Expr, generalised_force: sp.Expr, multiplier_terms: sp.Expr
) -> sp.Expr:
    """d/dt ∂L/∂q̇ − ∂L/∂q + ∂R/∂q̇ − Q − Σ λ ∂g/∂q (zero on solutions)."""
    qd = sp.diff(q, S.t)
    return (
        sp.diff(sp.diff(L, qd), S.t)
        - sp.diff(L, q)
        + sp.diff(R, qd)
        - generalised_force
        - multiplier_terms
    )


@cache
def derive(convention: str = "alpha=k*theta") -> Derivation:
    """Derive eqs. (6a), (6b), (7a), (7b) from (3)–(5) in a gear convention.

    Parameters
    ----------
    convention
        ``"alpha=k*theta"`` (default, the toolkit's) or ``"theta=k*alpha"``
        (the constraint (4) as printed).

    Returns
    -------
    Derivation
    """
    s = S
    L = sum(lagrangian_terms().values())
    R = rayleigh()
    g_contact, g_gear = constraints(convention)
    # External work W_ext = T θ − Q_x V_x − Q_y V_y: T is the generalised force on θ;
    # the charges are what the electrical Euler–Lagrange equations define.
    el = {}
    for name, q, Q in (("r", s.r, 0), ("alpha", s.alpha, 0), ("theta", s.theta, s.T)):
        mult = s.lam_r * sp.diff(g_contact, q) + s.lam_g * sp.diff(g_gear, q)
        el[name] = _euler_lagrange(L, R, q, Q, mult)
    # Electrical coordinates: ∂L/∂V̇ = 0, so −∂L/∂V = ∂W_ext/∂V = −Q.
    Q_x = sp.diff(L, s.V_x)
    Q_y = sp.diff(L, s.V_y)

    # Impose the constraints: r = ρ, and the gear relation between α and θ.
    if convention == "alpha=k*theta":
        alpha_of_theta = s.k * s.theta
    else:
        alpha_of_theta = s.theta / s.k
    on_constraint = {}
    for order in (2, 1, 0):  # highest derivatives first
        on_constraint[sp.diff(s.r, s.t, order) if order else s.r] = s.rho if order == 0 else 0
    theta_subs = {
        sp.diff(s.theta, s.t, 2): s.Omega_dot,
        sp.diff(s.theta, s.t): s.Omega,
        s.theta: s.th,
    }
    voltage_subs = {s.V_x: s.Vx, s.V_y: s.Vy}

    def constrained(expr: sp.Expr) -> sp.Expr:
        expr = expr.subs(on_constraint)
        expr = expr.subs(s.alpha, alpha_of_theta).doit()
        expr = expr.subs(theta_subs).subs(voltage_subs)
        return sp.expand(expr.subs(s.M, s.M_T - s.M_s))

    eq_r, eq_a, eq_t = (constrained(el[n]) for n in ("r", "alpha", "theta"))
    lam_r = sp.solve(eq_r, s.lam_r)[0]
    lam_g = sp.solve(eq_a, s.lam_g)[0]
    shaft = sp.expand(eq_t.subs(s.lam_g, lam_g))  # = 0: J Ω̇ + ... − T − ...
    omega_dot = sp.solve(shaft, s.Omega_dot)[0]

    al = alpha_of_theta.subs(s.theta, s.th)
    torque_coeff = -shaft.coeff(s.T)  # normalise so the equation reads J Ω̇ + … = … + T
    shaft_n = sp.expand(shaft / torque_coeff)
    damping = sp.simplify(shaft_n.coeff(s.Omega))
    drive_terms = sp.expand(-shaft_n.subs({s.Omega_dot: 0, s.Omega: 0, s.T: 0}))
    # drive gain: coefficient of V_perp in the drive terms (the rest is the K_x≠K_y ripple)
    drive_gain = sp.simplify(sp.expand(drive_terms).coeff(s.Vy).subs(s.th, 0))
    q_ext = {s.r: s.rho, s.alpha: al, s.V_x: s.Vx, s.V_y: s.Vy}
    charges = (sp.expand(Q_x.subs(q_ext)), sp.expand(Q_y.subs(q_ext)))
    return Derivation(
        convention=convention,
        euler_lagrange=el,
        normal_force=sp.expand(-lam_r),
        shaft_inertia=sp.simplify(shaft_n.coeff(s.Omega_dot)),
        shaft_damping=damping,
        drive_gain=drive_gain,
        shaft_equation=shaft_n,
        omega_dot=sp.expand(omega_dot),
        tooth_torque=sp.expand(lam_g),
        charges=charges,
        electric_angle=al,
    )


@cache
def transmission_error_equations() -> dict[str, sp.Expr]:
    """The engaged equations for a gear mesh with a transmission error, α = A(θ).

    The constraint (4) generalised: the ring's orbit angle is a function A(θ) of the
    shaft angle, A = kθ for perfect gearing. A tooth-profile or eccentricity error
    makes A(θ) − kθ periodic in the shaft angle: the paper's speed ripple at the
    electric period (Fig. 4, Fig. 6). On the constraint α̇ = κΩ and α̈ = κΩ̇ + κ'Ω²,
    with κ = A'(θ), κ' = A''(θ), and ∂g/∂θ = −κ for g = α − A(θ).

    Returns
    -------
    dict
        ``normal_force`` (F_N, N), ``omega_dot`` (Ω̇, rad/s²) and ``tooth_torque``
        (λ_g, N·m, given Ω̇), in the plain symbols ``alpha`` (the ring's angle A(θ)),
        ``kappa``, ``kappa_p``, ``Omega``, ``Omegadot``, ``V_x``, ``V_y``, ``T``. With
        κ = k, κ' = 0 and α = kθ they are the functions of :func:`derive`.
    """
    s = S
    L = sum(lagrangian_terms().values())
    R = rayleigh()
    mult = {s.r: s.lam_r, s.alpha: s.lam_g, s.theta: -s.kappa * s.lam_g}
    el = {
        name: _euler_lagrange(L, R, q, s.T if q == s.theta else 0, mult[q])
        for name, q in (("r", s.r), ("alpha", s.alpha), ("theta", s.theta))
    }
    subs_order = (
        {
            sp.diff(s.r, s.t, 2): 0,
            sp.diff(s.alpha, s.t, 2): s.kappa * s.Omega_dot + s.kappa_p * s.Omega**2,
            sp.diff(s.theta, s.t, 2): s.Omega_dot,
        },
        {
            sp.diff(s.r, s.t): 0,
            sp.diff(s.alpha, s.t): s.kappa * s.Omega,
            sp.diff(s.theta, s.t): s.Omega,
        },
        {s.r: s.rho, s.alpha: s.al, s.theta: s.th, s.V_x: s.Vx, s.V_y: s.Vy},
    )

    def constrained(expr: sp.Expr) -> sp.Expr:
        expr = expr.doit()
        for step in subs_order:  # highest derivatives first
            expr = expr.subs(step)
        return sp.expand(expr.subs(s.M, s.M_T - s.M_s))

    eq_r, eq_a, eq_t = (constrained(el[n]) for n in ("r", "alpha", "theta"))
    lam_r = sp.solve(eq_r, s.lam_r)[0]
    lam_g = sp.solve(eq_a, s.lam_g)[0]
    omega_dot = sp.solve(sp.expand(eq_t.subs(s.lam_g, lam_g)), s.Omega_dot)[0]
    return {
        "normal_force": sp.expand(-lam_r),
        "omega_dot": sp.simplify(omega_dot),
        "tooth_torque": sp.expand(lam_g),
    }


def mesh_angle() -> dict[str, sp.Expr]:
    """The gear mesh α = A(θ) = kθ + ε sin(kθ + φ_ε) and its derivatives in θ.

    Perfect gearing plus a transmission error with the period of one tooth (one
    electric period): the paper's "gearing profile" (sec. IV-B, Fig. 4, a speed
    ripple at the electric period). :func:`transmission_error_equations` takes
    α = A(θ), κ = A'(θ) and κ' = A''(θ).

    Returns
    -------
    dict
        ``alpha``, ``kappa``, ``kappa_p`` in the plain symbol ``theta``.
    """
    s = S
    a = s.k * s.th + s.eps_te * sp.sin(s.k * s.th + s.phi_te)
    return {"alpha": a, "kappa": sp.diff(a, s.th), "kappa_p": sp.diff(a, s.th, 2)}


def load_model() -> sp.Expr:
    """The load's torque on the shaft: a constant torque T_0 plus a lever's weight.

    A mass m on a lever of length L, horizontal at θ = θ_0, gives −m g L cos(θ − θ_0): it
    opposes forward rotation while the lever rises from horizontal (the paper's Fig. 8
    load). Not from the Lagrangian (the lever's inertia adds to J_r); printed with the
    model so that the simulator and the linear plant evaluate the one expression.

    Returns
    -------
    sympy.Expr
        In the plain symbols ``theta``, ``T_0``, ``m_lever``, ``L_lever``, ``theta_0``, ``g``.
    """
    t0, m, length, th0, g = sp.symbols("T_0 m_lever L_lever theta_0 g", real=True)
    return t0 - m * g * length * sp.cos(S.th - th0)


def symmetric(expr: sp.Expr) -> sp.Expr:
    """Substitute K_x = K_y = K_s: the paper's symmetric actuator."""
    return sp.simplify(expr.subs({S.K_x: S.K_s, S.K_y: S.K_s}))


def to_dq(expr: sp.Expr, convention: str = "alpha=k*theta") -> sp.Expr:
    """Express ``expr`` in V_d, V_q via the corrected transform (12) at the electric angle."""
    al = derive(convention).electric_angle
    vxy = dq_rotation(al) * sp.Matrix([S.Vd, S.Vq])
    return sp.simplify(sp.expand(expr.subs({S.Vx: vxy[0], S.Vy: vxy[1]}, simultaneous=True)))


@cache
def dq_equations() -> dict[str, sp.Expr]:
    """The decoupled rotating-frame model (13a), (13b), derived (α = kθ).

    Returns the expressions of F_N and Ω̇ in V_d, V_q (with the K_x ≠ K_y
    ripple kept), and the symmetric forms.
    """
    d = derive("alpha=k*theta")
    fn = to_dq(d.normal_force)
    wd = to_dq(d.omega_dot)
    return {
        "normal_force": fn,
        "omega_dot": wd,
        "normal_force_symmetric": symmetric(fn),
        "omega_dot_symmetric": symmetric(wd),
        "torque_em": sp.simplify(
            to_dq(
                d.drive_gain * (-S.Vx * sp.sin(d.electric_angle) + S.Vy * sp.cos(d.electric_angle))
            )
        ),
    }


@cache
def hold_normal_force() -> dict[str, sp.Expr]:
    """F_N under the sample hold: the sampled form of (13a).

    The amplifiers hold ``V_xy = R(α̂)(V_d, V_q)`` over a period while the rotor
    turns, so the rotor-frame voltage is ``R(ψ)(V_d, V_q)`` with ψ = α̂ − kθ(t)
    sweeping an interval over the hold (its width ω_e T_s, its centre the
    angle error of the prediction). Returns ``normal_force`` F_N(ψ) and
    ``stationary_psi``, the ψ of its only extremum in (−π/2, π/2) when
    V_d > 0: ``−atan(V_q/V_d)``, a maximum. So over any ψ interval shorter
    than π the minimum of F_N lies at one of its ends.
    """
    fn = dq_equations()["normal_force"]
    rotated = dq_rotation(S.psi) * sp.Matrix([S.Vd, S.Vq])
    f_hold = sp.simplify(fn.subs({S.Vd: rotated[0], S.Vq: rotated[1]}, simultaneous=True))
    dpsi = sp.simplify(sp.diff(f_hold, S.psi))
    stationary = -sp.atan(S.Vq / S.Vd)
    if sp.simplify(dpsi.subs(S.psi, stationary)) != 0:  # pragma: no cover - a derivation check
        raise ArithmeticError("the hold's F_N extremum is not at −atan(V_q/V_d)")
    return {"normal_force": f_hold, "dF_dpsi": dpsi, "stationary_psi": stationary}


@cache
def torque_from_phase() -> sp.Expr:
    """Eq. (11): the electromechanical torque under the supply law (10)."""
    d = derive("alpha=k*theta")
    al = d.electric_angle
    vx = S.V * sp.cos(al + S.phi)
    vy = S.V * sp.sin(al + S.phi)
    tm = d.drive_gain * (-S.Vx * sp.sin(al) + S.Vy * sp.cos(al))
    return sp.simplify(sp.trigsimp(tm.subs({S.Vx: vx, S.Vy: vy})))


@cache
def free_ring_equations() -> dict[str, sp.Expr]:
    """Equations of the ring with the rotor removed or out of contact.

    The same Lagrangian (3) written in Cartesian ring coordinates u = (u_x, u_y)
    with no constraints, plus external contact forces (F_cx, F_cy) on the ring.
    Returns the accelerations ``u_x_ddot``, ``u_y_ddot`` with the damping of (5)
    split per axis (d_x, d_y) and the symbols ``u_x, u_y, udot_x, udot_y``.
    """
    s = S
    # The Cartesian form below is checked against (3) in the tests.
    ux, uy = s.u_x, s.u_y
    vx, vy = sp.diff(ux, s.t), sp.diff(uy, s.t)
    d_x, d_y = sp.symbols("d_x d_y", positive=True)
    L = (
        sp.Rational(1, 2) * s.M_T * (vx**2 + vy**2)
        - sp.Rational(1, 2) * s.K_x * ux**2
        - sp.Rational(1, 2) * s.K_y * uy**2
        + s.N * (s.V_x * ux + s.V_y * uy)
        + sp.Rational(1, 2) * s.C * (s.V_x**2 + s.V_y**2)
    )
    R = sp.Rational(1, 2) * (d_x * vx**2 + d_y * vy**2)
    ex = _euler_lagrange(L, R, ux, s.F_cx, 0)
    ey = _euler_lagrange(L, R, uy, s.F_cy, 0)
    ax = sp.solve(ex, sp.diff(ux, s.t, 2))[0]
    ay = sp.solve(ey, sp.diff(uy, s.t, 2))[0]
    plain = {
        sp.diff(ux, s.t): sp.Symbol("udot_x", real=True),
        sp.diff(uy, s.t): sp.Symbol("udot_y", real=True),
        ux: sp.Symbol("u_x", real=True),
        uy: sp.Symbol("u_y", real=True),
        s.V_x: s.Vx,
        s.V_y: s.Vy,
    }
    return {
        "lagrangian": L,
        "u_x_ddot": sp.expand(ax.subs(plain)),
        "u_y_ddot": sp.expand(ay.subs(plain)),
        "Q_x": sp.diff(L, s.V_x).subs(plain),
        "Q_y": sp.diff(L, s.V_y).subs(plain),
    }
