"""The symbolic derivation against the closed forms the issue names.

Every comparison is ``sympy.simplify(a - b) == 0``, never a string comparison.
"""

import pytest
import sympy as sp

from pad_design.symbolic.derivation import (
    S,
    derive,
    dq_equations,
    free_ring_equations,
    lagrangian_terms,
    symmetric,
    torque_from_phase,
)
from pad_design.symbolic.misprints import term_checks

s = S


def same(a, b):
    return sp.simplify(sp.expand(a - b)) == 0


@pytest.fixture(scope="module")
def d():
    return derive("alpha=k*theta")


def test_normal_force_closed_form(d):
    expected = (
        s.N * (s.Vx * sp.cos(s.k * s.th) + s.Vy * sp.sin(s.k * s.th))
        - s.K_s * s.rho
        + s.M_T * s.rho * s.k**2 * s.Omega**2
    )
    assert same(symmetric(d.normal_force), expected)


def test_shaft_equation_closed_form(d):
    j_eq = s.J_r + s.M_T * s.k**2 * s.rho**2
    assert same(d.shaft_inertia, j_eq)
    assert same(d.shaft_damping, s.k**2 * s.d * s.rho**2)
    assert same(d.drive_gain, s.k * s.N * s.rho)
    vq = -s.Vx * sp.sin(s.k * s.th) + s.Vy * sp.cos(s.k * s.th)
    expected = (s.k * s.N * s.rho * vq + s.T - s.k**2 * s.d * s.rho**2 * s.Omega) / j_eq
    assert same(symmetric(d.omega_dot), expected)


def test_asymmetric_stiffness_gives_2alpha_ripple(d):
    """K_x != K_y: the torque gets k ρ² (K_x − K_y)/2 · sin 2α (notes: 2α ripple)."""
    j_eq = s.J_r + s.M_T * s.k**2 * s.rho**2
    ripple = sp.expand(d.omega_dot * j_eq - symmetric(d.omega_dot).subs(s.K_s, 0) * j_eq)
    expected = s.k * s.rho**2 * (s.K_x - s.K_y) / 2 * sp.sin(2 * s.k * s.th)
    assert same(ripple, expected)


def test_torque_under_supply_law():
    """Eq. (11) derived: T_m = k N ρ V sin φ."""
    assert same(torque_from_phase(), s.k * s.N * s.rho * s.V * sp.sin(s.phi))


def test_dq_decoupling():
    """(13): V_d only in F_N, V_q only in the torque."""
    dq = dq_equations()
    assert sp.diff(dq["omega_dot"], s.Vd) == 0
    assert sp.diff(dq["normal_force"], s.Vq) == 0
    assert same(sp.diff(dq["normal_force"], s.Vd), s.N)
    assert same(
        sp.diff(dq["omega_dot_symmetric"], s.Vq) * (s.J_r + s.M_T * s.k**2 * s.rho**2),
        s.k * s.N * s.rho,
    )


def test_charges(d):
    assert same(d.charges[0], s.N * s.rho * sp.cos(s.k * s.th) + s.C * s.Vx)
    assert same(d.charges[1], s.N * s.rho * sp.sin(s.k * s.th) + s.C * s.Vy)


def test_tooth_torque_balances_the_shaft(d):
    """J_r Ω̇ = T − k λ_g: the multiplier is the torque the mesh carries."""
    shaft_residual = s.J_r * s.Omega_dot - s.T + s.k * d.tooth_torque
    omega_dot = d.omega_dot
    assert same(shaft_residual.subs(s.Omega_dot, omega_dot), 0)


def test_printed_convention_gives_printed_inertia():
    """With θ = kα (k = 1/178) the printed J_eq = M_T ρ²/k² + J_r is what comes out."""
    d_b = derive("theta=k*alpha")
    assert same(d_b.shaft_inertia, s.M_T * s.rho**2 / s.k**2 + s.J_r)
    assert same(d_b.drive_gain, s.N * s.rho / s.k)


def test_cartesian_ring_lagrangian_is_the_papers():
    """The free-ring Lagrangian in (u_x, u_y) equals (3) under u = r(cos α, sin α)."""
    polar = sum(lagrangian_terms().values()) - lagrangian_terms()["L_r"]
    cart = free_ring_equations()["lagrangian"]
    sub = {s.u_x: s.r * sp.cos(s.alpha), s.u_y: s.r * sp.sin(s.alpha)}
    cart_polar = cart.subs(sub).doit().subs(s.M_T, s.M + s.M_s)
    assert same(sp.trigsimp(cart_polar - polar), 0)


def test_free_ring_resonance():
    """Rotor removed: ü_x = −(K_x/M_T) u_x − ... → ω_x² = K_x/M_T."""
    ax = free_ring_equations()["u_x_ddot"]
    assert same(sp.diff(ax, sp.Symbol("u_x", real=True)), -s.K_x / s.M_T)


MISPRINT_VERDICTS = {
    # equation: (matches α = kθ, matches θ = kα)
    "(6a) F_N": (True, False),
    "(6b) J_eq": (False, True),
    "(6b) damping": (False, False),
    "(6b) drive gain": (False, True),
    "(6b) as a whole": (False, False),
    "(7a) Q_x": (True, False),
    "(7b) Q_y": (True, False),
    "(11) T_m": (False, False),
    "(13a) F_N": (True, False),
    "(13b) as a whole": (False, False),
    "(12) transform": (False, False),
}


def test_misprint_table_verdicts():
    """The notes' findings: J_eq, drive gain follow θ = kα; damping and (13b) match neither."""
    found = {c.equation: (c.matches_alpha_k_theta, c.matches_theta_k_alpha) for c in term_checks()}
    assert found == MISPRINT_VERDICTS


def test_numeric_charges_are_7a_7b():
    """The printed numeric charges against (7a)/(7b): Q = Nρ(cos kθ, sin kθ) + C V."""
    import numpy as np

    from pad_design import _equations as eq

    rng = np.random.default_rng(3)
    theta, v_x, v_y = rng.uniform(-1, 1, (3, 20))
    k, rho, n, c = 178.0, 17.6e-6, 0.1146, 1e-6
    q_x, q_y = eq.charges(theta, v_x, v_y, k, rho, n, c)
    np.testing.assert_allclose(q_x, n * rho * np.cos(k * theta) + c * v_x, rtol=1e-13)
    np.testing.assert_allclose(q_y, n * rho * np.sin(k * theta) + c * v_y, rtol=1e-13)


def test_the_mesh_with_a_transmission_error_reduces_to_the_perfect_gear():
    """transmission_error_equations (α = A(θ), κ = A', κ' = A'') at A = kθ: F_N, Ω̇ and the
    tooth torque are derive()'s, symbolically; and the reduced Lagrangian L(θ, θ̇) with
    α = A(θ), r = ρ gives the same Ω̇ (inertia J_r + M_T κ²ρ², the κκ'Ω² term)."""
    import sympy as sp

    from pad_design.symbolic.derivation import (
        S,
        derive,
        lagrangian_terms,
        rayleigh,
        transmission_error_equations,
    )

    te, d = transmission_error_equations(), derive()
    at_k = {S.kappa: S.k, S.kappa_p: 0, S.al: S.k * S.th}
    for name, ref in (
        ("normal_force", d.normal_force),
        ("omega_dot", d.omega_dot),
        ("tooth_torque", d.tooth_torque),
    ):
        assert sp.simplify(te[name].subs(at_k) - ref) == 0, name
    # an independent route: Lagrange on θ alone, with α = A(θ) = kθ + ε sin(kθ)
    eps = sp.Symbol("epsilon", real=True)
    a_of = S.k * S.theta + eps * sp.sin(S.k * S.theta)
    on = {S.r: S.rho, S.alpha: a_of}
    lag = sum(lagrangian_terms().values()).subs(on).doit()
    ray = rayleigh().subs(on).doit()
    thd = sp.diff(S.theta, S.t)
    el = sp.diff(sp.diff(lag, thd), S.t) - sp.diff(lag, S.theta) + sp.diff(ray, thd) - S.T
    el = el.subs({sp.diff(S.theta, S.t, 2): S.Omega_dot}).subs({thd: S.Omega})
    el = el.subs({S.theta: S.th, S.V_x: S.Vx, S.V_y: S.Vy}).subs(S.M, S.M_T - S.M_s)
    omega_dot = sp.solve(sp.expand(el), S.Omega_dot)[0]
    kappa = sp.diff(a_of, S.theta).subs(S.theta, S.th)
    kappa_p = sp.diff(a_of, S.theta, 2).subs(S.theta, S.th)
    generic = te["omega_dot"].subs(
        {S.kappa: kappa, S.kappa_p: kappa_p, S.al: a_of.subs(S.theta, S.th)}
    )
    point = {
        S.th: 0.37,
        eps: 0.05,
        S.k: 178,
        S.rho: 1.7e-5,
        S.M_T: 1.2e-3,
        S.M_s: 8e-4,
        S.J_r: 2.5e-7,
        S.K_x: 2.4e4,
        S.K_y: 2.6e4,
        S.N: 0.12,
        S.d: 0.2,
        S.Omega: 3.0,
        S.Vx: 7.0,
        S.Vy: -4.0,
        S.T: 1e-3,
    }
    assert float(omega_dot.subs(point)) == pytest.approx(float(generic.subs(point)), rel=1e-12)
