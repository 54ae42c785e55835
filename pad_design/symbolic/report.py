"""Human-readable derivation: the equations and the misprint table as text, LaTeX or Markdown.

``derivations/equations.md`` is :func:`render` with ``fmt="markdown"``;
``pad-design derive`` prints any of the three formats.
"""

from __future__ import annotations

import sympy as sp

from pad_design.symbolic.derivation import (
    S,
    derive,
    dq_equations,
    dq_rotation,
    lagrangian_terms,
    rayleigh,
    symmetric,
    torque_from_phase,
    transmission_error_equations,
)
from pad_design.symbolic.misprints import other_remarks, printed_forms, term_checks

__all__ = ["FORMATS", "render"]

FORMATS = ("text", "latex", "markdown")


def _dot(name: str, order: int, fmt: str) -> sp.Symbol:
    """A printable symbol for a time derivative: LaTeX \\dot{r} or unicode ṙ."""
    if fmt == "text":
        name = {"alpha": "α", "theta": "θ", "Omega": "Ω"}.get(name, name)
        return sp.Symbol(name + ("\u0307" if order == 1 else "\u0308"))
    tex = {"alpha": "\\alpha", "theta": "\\theta", "Omega": "\\Omega"}.get(name, name)
    return sp.Symbol(("\\dot{%s}" if order == 1 else "\\ddot{%s}") % tex)


def _plain_time(expr: sp.Expr, fmt: str) -> sp.Expr:
    """Show r(t), α(t), ... as r, α with dots for derivatives (for printing only)."""
    s = S
    pairs = ((s.r, "r"), (s.alpha, "alpha"), (s.theta, "theta"), (s.V_x, "V_x"), (s.V_y, "V_y"))
    reps = {}
    for f, name in pairs:
        reps[sp.diff(f, s.t, 2)] = _dot(name, 2, fmt)
        reps[sp.diff(f, s.t)] = _dot(name, 1, fmt)
    for f, name in pairs:
        reps[f] = sp.Symbol(name)
    return expr.subs(reps)


def _equations(fmt: str) -> list[tuple[str, str, sp.Expr, sp.Expr | None]]:
    """(label, description, derived expression or equation, printed form or None)."""
    s = S
    dA = derive("alpha=k*theta")
    dq = dq_equations()
    te = transmission_error_equations()
    pf = printed_forms()
    lag = lagrangian_terms()
    Jeq_p = pf["(6b) J_eq"]
    rot = dq_rotation(sp.Symbol("alpha"))
    omega_dot = _dot("Omega", 1, fmt)
    shaft_sym = sp.Eq(
        symmetric(dA.shaft_inertia) * omega_dot + dA.shaft_damping * s.Omega,
        dA.drive_gain * (-s.Vx * sp.sin(s.k * s.th) + s.Vy * sp.cos(s.k * s.th)) + s.T,
    )
    shaft_p = sp.Eq(
        sp.Symbol("J_{eq}") * omega_dot + s.k * s.d * s.rho**2 * s.Omega,
        s.N * s.rho / s.k * (-s.Vx * sp.sin(s.k * s.th) + s.Vy * sp.cos(s.k * s.th)) + s.T,
    )
    sh13 = sp.Eq(
        symmetric(dA.shaft_inertia) * omega_dot + dA.shaft_damping * s.Omega,
        dA.drive_gain * s.Vq + s.T,
    )
    sh13_p = sp.Eq(
        sp.Symbol("J_{eq}") * omega_dot + s.k * s.d * s.rho**2 * s.Omega,
        s.N * s.rho * s.Vq + s.k * s.T,
    )
    return [
        (
            "(3)",
            "Lagrangian L = L_x + L_y + L_s + L_r (K_x, K_y per axis)",
            _plain_time(sp.trigsimp(sp.expand(sum(lag.values()))), fmt),
            None,
        ),
        ("(5)", "Rayleigh dissipation", _plain_time(sp.simplify(rayleigh()), fmt), None),
        (
            "(4)",
            "Constraints (toolkit: alpha - k theta = 0)",
            sp.Matrix([sp.Symbol("r") - s.rho, sp.Symbol("alpha") - s.k * s.th]),
            None,
        ),
        ("(6a)", "Normal force F_N (K_x = K_y = K_s)", symmetric(dA.normal_force), pf["(6a) F_N"]),
        ("(6a')", "Normal force with K_x != K_y", dA.normal_force, None),
        ("(6b)", "Shaft equation (K_x = K_y)", shaft_sym, shaft_p),
        ("(6b) J_eq", "Equivalent inertia", dA.shaft_inertia, Jeq_p),
        ("(6b')", "Shaft acceleration with the 2 alpha ripple (K_x != K_y)", dA.omega_dot, None),
        ("(7a)", "Charge Q_x", dA.charges[0], pf["(7a) Q_x"]),
        ("(7b)", "Charge Q_y", dA.charges[1], pf["(7b) Q_y"]),
        (
            "(8)",
            "Electromechanical torque T_m",
            dA.drive_gain
            * (-s.Vx * sp.sin(sp.Symbol("alpha")) + s.Vy * sp.cos(sp.Symbol("alpha"))),
            s.N
            * s.rho
            / s.k
            * (-s.Vx * sp.sin(sp.Symbol("alpha")) + s.Vy * sp.cos(sp.Symbol("alpha"))),
        ),
        ("(11)", "Torque under the supply law (10)", torque_from_phase(), pf["(11) T_m"]),
        (
            "(12)",
            "Rotating-frame map z_xy = R(alpha) z_dq (corrected)",
            rot,
            sp.Matrix(
                [
                    [sp.cos(sp.Symbol("alpha")), sp.sin(sp.Symbol("alpha"))],
                    [-sp.sin(sp.Symbol("alpha")), sp.cos(sp.Symbol("alpha"))],
                ]
            ),
        ),
        ("(13a)", "Normal force in the d, q frame", dq["normal_force_symmetric"], pf["(13a) F_N"]),
        ("(13b)", "Shaft equation in the d, q frame", sh13, sh13_p),
        (
            "(4')",
            "Gear mesh with a transmission error: alpha = A(theta), kappa = A', kappa_p = A''",
            sp.Symbol("alpha") - s.k * s.th - sp.Symbol("epsilon") * sp.sin(s.k * s.th + s.phi),
            None,
        ),
        ("(6a'')", "Normal force on the mesh A(theta)", te["normal_force"], None),
        ("(6b'')", "Shaft acceleration on the mesh A(theta)", te["omega_dot"], None),
    ]


def _fmt_expr(expr: sp.Expr, fmt: str) -> str:
    if fmt == "text":
        return sp.pretty(expr, use_unicode=True, wrap_line=False)
    return sp.latex(expr)


def render(fmt: str = "text") -> str:
    """Render the derived equations and the misprint table.

    Parameters
    ----------
    fmt
        ``"text"`` (unicode pretty-print), ``"latex"`` or ``"markdown"``
        (Markdown with ``$$`` LaTeX blocks, the content of
        ``derivations/equations.md``).
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; allowed: {', '.join(FORMATS)}")
    out: list[str] = []
    md, tex = fmt == "markdown", fmt == "latex"
    if md:
        out += [
            "# Derived equations of the PAD model",
            "",
            "Generated by `python -m pad_design.regenerate` (also "
            "`pad-design derive --format markdown`) from `pad_design/symbolic/derivation.py`. "
            "Do not edit; `tests/test_generated.py` fails when this file is stale.",
            "",
            "Convention: electric angle α = kθ with k = 178 (one electric revolution moves the "
            "shaft one tooth). Constraints (4) are imposed with Lagrange multipliers, the "
            "Rayleigh function (5) enters as −∂R/∂q̇, and the contact force is F_N = −λ_r.",
            "",
        ]
    elif tex:
        out += [
            "% Derived equations of the PAD model (pad-design), convention alpha = k theta",
            "",
        ]
    else:
        out += ["Derived equations of the PAD model (convention: alpha = k*theta, k = 178)", ""]
    for label, desc, derived, printed in _equations(fmt):
        if md:
            out += [
                f"## {label} {desc}",
                "",
                "Derived:",
                "",
                "$$",
                _fmt_expr(derived, "latex"),
                "$$",
                "",
            ]
            if printed is not None:
                out += ["Printed in the paper:", "", "$$", _fmt_expr(printed, "latex"), "$$", ""]
        elif tex:
            out += [
                f"% {label} {desc}",
                r"\begin{equation}",
                _fmt_expr(derived, "latex"),
                r"\end{equation}",
            ]
            if printed is not None:
                out += [f"% printed: {_fmt_expr(printed, 'latex')}"]
            out += [""]
        else:
            out += [f"{label} {desc}", _fmt_expr(derived, "text"), ""]
            if printed is not None:
                out += ["  printed:", _fmt_expr(printed, "text"), ""]
    out += _misprint_table(fmt)
    return "\n".join(out).rstrip() + "\n"


def _misprint_table(fmt: str) -> list[str]:
    rows = []
    for c in term_checks():
        verdict = (
            "misprint (no convention: transposed)"
            if not c.convention_dependent
            else "matches"
            if c.matches_alpha_k_theta
            else "misprint (follows θ = kα)"
            if c.matches_theta_k_alpha
            else "misprint (neither convention)"
        )
        rows.append((c.equation, verdict, c.explanation))
    rows += [(name, "misprint", why) for name, why in other_remarks()]
    if fmt == "markdown":
        lines = [
            "## Printed terms checked against the derivation",
            "",
            "Each verdict is computed by `sympy.simplify(printed - derived) == 0` in both gear "
            "conventions (`pad_design.symbolic.misprints`).",
            "",
            "| equation | verdict | explanation |",
            "|---|---|---|",
        ]
        lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
        return [*lines, ""]
    if fmt == "latex":
        lines = ["% Misprint table", r"\begin{tabular}{lll}"]
        lines += [f"{a} & {b} & {c} \\\\" for a, b, c in rows]
        return [*lines, r"\end{tabular}", ""]
    lines = ["Printed terms checked against the derivation:"]
    lines += [f"  {a:<18} {b:<30} {c}" for a, b, c in rows]
    return [*lines, ""]
