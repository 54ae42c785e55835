"""Print the derived equations as plain numpy code: ``pad_design/_equations.py``.

The numeric model never retypes an equation: every function in
``_equations.py`` is printed here from an expression of
:mod:`pad_design.symbolic.derivation`. The module is committed so that the
numeric commands do not import sympy; ``tests/test_generated.py`` fails when
it is stale. Regenerate with ``python -m pad_design.regenerate``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from pad_design.symbolic.derivation import (
    S,
    derive,
    dq_equations,
    dq_rotation,
    free_ring_equations,
    hold_normal_force,
    load_model,
    mesh_angle,
    symmetric,
    transmission_error_equations,
)

__all__ = ["GeneratedFunction", "generate_c_header", "generate_module", "generated_functions"]

#: sympy symbol name -> python argument name (SI units)
ARG_NAMES = {
    "Omega": "omega",
    "Omegadot": "omega_dot",
    "theta": "theta",
    "alpha": "alpha",
    "psi": "psi",
    "kappa": "kappa",
    "kappa_p": "kappa_p",
    "T": "torque",
    "V_x": "v_x",
    "V_y": "v_y",
    "V_d": "v_d",
    "V_q": "v_q",
    "k": "k",
    "rho": "rho",
    "M_T": "m_t",
    "M": "m",
    "M_s": "m_s",
    "J_r": "j_r",
    "K_x": "k_x",
    "K_y": "k_y",
    "K_s": "k_s",
    "N": "n",
    "C": "c",
    "d": "d",
    "d_x": "d_x",
    "d_y": "d_y",
    "u_x": "u_x",
    "u_y": "u_y",
    "udot_x": "udot_x",
    "udot_y": "udot_y",
    "F_cx": "f_cx",
    "F_cy": "f_cy",
    "epsilon": "error_rad",
    "phi_epsilon": "phase_rad",
    "T_0": "torque_nm",
    "m_lever": "lever_mass_kg",
    "L_lever": "lever_length_m",
    "theta_0": "lever_zero_angle_rad",
    "g": "gravity_m_s2",
}


@dataclass(frozen=True)
class GeneratedFunction:
    """A numeric function to print: its name, arguments, expression(s) and docstring."""

    name: str
    args: tuple[str, ...]  # sympy symbol names, in call order
    exprs: tuple[sp.Expr, ...]
    doc: str


def _sym(name: str) -> sp.Symbol:
    for sym in S.__dict__.values():
        if isinstance(sym, sp.Symbol) and sym.name == name:
            return sym
    return sp.Symbol(name, real=True)


def _double_angles(expr: sp.Expr) -> sp.Expr:
    """sin 2α written 2 sin α cos α: the simulator evaluates the engaged model four
    times per RK4 step, and sin α, cos α are needed anyway (same value, one call fewer)."""
    return expr.replace(
        lambda e: (
            isinstance(e, sp.sin)
            and e.args[0].could_extract_minus_sign() is False
            and (e.args[0] / 2).is_Symbol
        ),
        lambda e: 2 * sp.sin(e.args[0] / 2) * sp.cos(e.args[0] / 2),
    )


def generated_functions() -> tuple[GeneratedFunction, ...]:
    """The functions of ``_equations.py`` with the expressions they come from."""
    d = derive("alpha=k*theta")
    dq = dq_equations()
    ring = free_ring_equations()
    te = transmission_error_equations()
    geared = ("alpha", "kappa", "kappa_p", "V_x", "V_y")
    rot = dq_rotation(S.al)
    inv = rot.T
    xy = rot * sp.Matrix([S.Vd, S.Vq])
    dqv = inv * sp.Matrix([S.Vx, S.Vy])
    motor = ("k", "rho", "M_T", "J_r", "K_x", "K_y", "N", "d")
    mesh = mesh_angle()
    return (
        GeneratedFunction(
            "gear_angle",
            ("theta", "k", "epsilon", "phi_epsilon"),
            (mesh["alpha"], mesh["kappa"], mesh["kappa_p"]),
            "The ring's orbit angle α = A(θ) = kθ + ε sin(kθ + φ_ε) imposed by the mesh "
            "(rad), κ = A'(θ) and κ' = A''(θ) (per rad): ε, φ_ε the transmission error's "
            "amplitude and phase (electric rad).",
        ),
        GeneratedFunction(
            "load_torque",
            ("theta", "T_0", "m_lever", "L_lever", "theta_0", "g"),
            (load_model(),),
            "Torque of the load on the shaft (N·m): a constant plus a lever's weight, "
            "−m g L cos(θ − θ_0) (horizontal at θ_0).",
        ),
        GeneratedFunction(
            "normal_force",
            ("Omega", "theta", "V_x", "V_y", "k", "rho", "M_T", "K_x", "K_y", "N"),
            (d.normal_force,),
            "Contact force F_N (N) of eq. (6a), derived; positive while the ring presses on "
            "the gear.",
        ),
        GeneratedFunction(
            "shaft_acceleration",
            ("Omega", "theta", "V_x", "V_y", "T", *motor),
            (d.omega_dot,),
            "dΩ/dt (rad/s²) of the engaged rigid model, eq. (6b) derived (α = kθ); T is the "
            "external shaft torque (N·m) and J_r must include any load inertia.",
        ),
        GeneratedFunction(
            "normal_force_dq",
            ("Omega", "theta", "V_d", "V_q", "k", "rho", "M_T", "K_x", "K_y", "N"),
            (dq["normal_force"],),
            "F_N (N) in the rotating frame, eq. (13a) derived; the K_x ≠ K_y term varies at 2α.",
        ),
        GeneratedFunction(
            "normal_force_hold",
            ("Omega", "theta", "V_d", "V_q", "psi", "k", "rho", "M_T", "K_x", "K_y", "N"),
            (hold_normal_force()["normal_force"],),
            "F_N (N) while the held voltage vector (V_d, V_q) sits ψ ahead of the rotor's "
            "d axis: the sampled form of (13a); its minimum over a hold is at an end of the "
            "ψ interval.",
        ),
        GeneratedFunction(
            "shaft_acceleration_dq",
            ("Omega", "theta", "V_d", "V_q", "T", *motor),
            (dq["omega_dot"],),
            "dΩ/dt (rad/s²) in the rotating frame, eq. (13b) derived.",
        ),
        GeneratedFunction(
            "tooth_torque",
            (
                "Omega",
                "theta",
                "V_x",
                "V_y",
                "Omegadot",
                "k",
                "rho",
                "M_T",
                "K_x",
                "K_y",
                "N",
                "d",
            ),
            (d.tooth_torque,),
            "Gear multiplier λ_g (N·m): the torque the mesh transmits about the ring's orbit; "
            "the tangential tooth force is λ_g / ρ and the shaft receives −k λ_g.",
        ),
        GeneratedFunction(
            "engaged_normal_force",
            ("Omega", *geared, "rho", "M_T", "K_x", "K_y", "N"),
            (_double_angles(te["normal_force"]),),
            "F_N (N) of the engaged ring for a mesh α = A(θ) with κ = A'(θ), κ' = A''(θ): "
            "eq. (6a) with a transmission error (α = kθ, κ = k gives :func:`normal_force`).",
        ),
        GeneratedFunction(
            "engaged_shaft_acceleration",
            ("Omega", *geared, "T", "rho", "M_T", "J_r", "K_x", "K_y", "N", "d"),
            (_double_angles(te["omega_dot"]),),
            "dΩ/dt (rad/s²) of the engaged model for a mesh α = A(θ): eq. (6b) with a "
            "transmission error; T is the external shaft torque (N·m).",
        ),
        GeneratedFunction(
            "engaged_tooth_torque",
            ("Omega", *geared, "Omegadot", "rho", "M_T", "K_x", "K_y", "N", "d"),
            (_double_angles(te["tooth_torque"]),),
            "Gear multiplier λ_g (N·m) for a mesh α = A(θ); the shaft receives −κ λ_g.",
        ),
        GeneratedFunction(
            "charges",
            ("theta", "V_x", "V_y", "k", "rho", "N", "C"),
            d.charges,
            "Charges (Q_x, Q_y) in C supplied per channel, eqs. (7a), (7b).",
        ),
        GeneratedFunction(
            "rigid_coefficients",
            ("k", "rho", "M_T", "J_r", "N", "d"),
            (d.shaft_inertia, d.shaft_damping, d.drive_gain),
            "Coefficients (J_eq, B_ring, G) of the shaft equation J_eq Ω̇ + B_ring Ω = G V_q + T: "
            "inertia (kg·m²), damping reflected from the benders (N·m·s), "
            "torque per volt (N·m/V).",
        ),
        GeneratedFunction(
            "normal_force_sensitivities",
            ("Omega", "k", "rho", "M_T", "N"),
            (
                sp.diff(symmetric(dq["normal_force"]), S.Vd),
                sp.diff(symmetric(dq["normal_force"]), S.Omega),
            ),
            "(∂F_N/∂V_d in N/V, ∂F_N/∂Ω in N·s/rad) of eq. (13a), for the linear d-axis plant.",
        ),
        GeneratedFunction(
            "dq_to_xy",
            ("V_d", "V_q", "alpha"),
            (xy[0], xy[1]),
            "Corrected transform (12): rotating-frame (d, q) to stationary (x, y) at angle α.",
        ),
        GeneratedFunction(
            "xy_to_dq",
            ("V_x", "V_y", "alpha"),
            (dqv[0], dqv[1]),
            "Inverse of :func:`dq_to_xy`: stationary (x, y) to rotating (d, q) at angle α.",
        ),
        GeneratedFunction(
            "ring_acceleration",
            (
                "u_x",
                "u_y",
                "udot_x",
                "udot_y",
                "V_x",
                "V_y",
                "F_cx",
                "F_cy",
                "M_T",
                "K_x",
                "K_y",
                "N",
                "d_x",
                "d_y",
            ),
            (ring["u_x_ddot"], ring["u_y_ddot"]),
            "Accelerations (m/s²) of the free ring (Lagrangian (3) in Cartesian coordinates, "
            "no constraint) under external contact forces F_c (N).",
        ),
    )


def _fn_source(fn: GeneratedFunction, printer: NumPyPrinter) -> str:
    args = ", ".join(ARG_NAMES.get(a, a.lower()) for a in fn.args)
    subs = {_sym(a): sp.Symbol(ARG_NAMES.get(a, a.lower()), real=True) for a in fn.args}
    used = set().union(*(e.free_symbols for e in fn.exprs))
    missing = {s.name for s in used} - set(fn.args)
    if missing:
        raise ValueError(f"{fn.name}: expression uses {sorted(missing)} not in its arguments")
    body = [printer.doprint(e.xreplace(subs)) for e in fn.exprs]
    ret = body[0] if len(body) == 1 else "(\n        " + ",\n        ".join(body) + ",\n    )"
    return f'def {fn.name}({args}):\n    """{fn.doc}"""\n    return {ret}\n'


HEADER = '''"""Numeric equations of the PAD, printed from the symbolic derivation.

GENERATED by ``python -m pad_design.regenerate`` from
pad_design/symbolic/derivation.py -- do not edit. tests/test_generated.py
fails when this file is stale. Arguments are SI; the electric angle is
alpha = k * theta (k = 178).
"""

import numpy

__all__ = [
{names}]

'''


def generate_module() -> str:
    """Return the source text of ``pad_design/_equations.py``."""
    fns = generated_functions()
    printer = NumPyPrinter({"fully_qualified_modules": True, "standard": "python3"})
    names = "".join(f'    "{f.name}",\n' for f in sorted(fns, key=lambda f: f.name))
    return HEADER.format(names=names) + "\n\n".join(_fn_source(f, printer) for f in fns)


C_HEADER = """/*
 * pad_equations.h - the PAD's equations in C99, printed from the symbolic derivation.
 *
 * GENERATED by `python -m pad_design.regenerate` from pad_design/symbolic/derivation.py
 * (pad_design.symbolic.codegen.generate_c_header) -- do not edit; tests/test_generated.py
 * fails when it is stale. The same expressions as pad_design/_equations.py, one
 * `pad_eq_` function each; arguments are SI, several results are written to `out`.
 */
#ifndef PAD_EQUATIONS_H
#define PAD_EQUATIONS_H

#include <math.h>

{functions}
#endif /* PAD_EQUATIONS_H */
"""


def _c_source(fn: GeneratedFunction, printer) -> str:
    names = [ARG_NAMES.get(a, a.lower()) for a in fn.args]
    subs = {_sym(a): sp.Symbol(n, real=True) for a, n in zip(fn.args, names, strict=True)}
    body = [printer.doprint(e.xreplace(subs)) for e in fn.exprs]
    args = ", ".join(f"double {n}" for n in names)
    used = {str(x) for e in fn.exprs for x in e.xreplace(subs).free_symbols}
    unused = "".join(f"    (void){n};\n" for n in names if n not in used)
    doc = fn.doc.replace("*/", "* /").replace(":func:", "").replace("`", "")
    if len(body) == 1:
        return (
            f"/* {doc} */\nstatic inline double pad_eq_{fn.name}({args})\n{{\n"
            f"{unused}    return {body[0]};\n}}\n"
        )
    lines = "".join(f"    out[{i}] = {b};\n" for i, b in enumerate(body))
    return (
        f"/* {doc} (out[0 .. {len(body) - 1}]) */\n"
        f"static inline void pad_eq_{fn.name}({args}, double *out)\n{{\n{unused}{lines}}}\n"
    )


def _trig_argument(fn: GeneratedFunction):
    """The one argument of every sin and cos in ``fn`` (None if there are several or none)."""
    args = {t.args[0] for e in fn.exprs for t in e.atoms(sp.sin, sp.cos)}
    return args.pop() if len(args) == 1 else None


def _c_source_sc(fn: GeneratedFunction, printer) -> str:
    """``fn`` with the sine and cosine of its one trigonometric argument given
    (``pad_eq_<name>_sc``): the core evaluates them once for every function that needs
    them. Empty when ``fn`` has no single such argument."""
    arg = _trig_argument(fn)
    if arg is None:
        return ""
    s_sym, c_sym = sp.Symbol("sin_a", real=True), sp.Symbol("cos_a", real=True)
    exprs = tuple(e.xreplace({sp.sin(arg): s_sym, sp.cos(arg): c_sym}) for e in fn.exprs)
    if any(e.atoms(sp.sin, sp.cos) for e in exprs):
        return ""
    names = [ARG_NAMES.get(a, a.lower()) for a in fn.args]
    subs = {_sym(a): sp.Symbol(n, real=True) for a, n in zip(fn.args, names, strict=True)}
    shown = printer.doprint(arg.xreplace(subs))
    used = {str(x) for e in exprs for x in e.xreplace(subs).free_symbols}
    kept = [n for n in names if n in used]
    args = ", ".join(f"double {n}" for n in [*kept, "sin_a", "cos_a"])
    unused = "".join(f"    (void){n};\n" for n in ("sin_a", "cos_a") if n not in used)
    body = [printer.doprint(e.xreplace(subs)) for e in exprs]
    head = f"/* pad_eq_{fn.name} with sin_a = sin({shown}), cos_a = cos({shown}) given */\n"
    name = f"pad_eq_{fn.name}_sc"
    if len(body) == 1:
        return (
            f"{head}static inline double {name}({args})\n{{\n{unused}    return {body[0]};\n}}\n"
        )
    lines = "".join(f"    out[{i}] = {b};\n" for i, b in enumerate(body))
    return f"{head}static inline void {name}({args}, double *out)\n{{\n{unused}{lines}}}\n"


def generate_c_header() -> str:
    """Return the text of ``pad_design/simulation/core/pad_equations.h``: every function of
    :func:`generated_functions` printed by sympy's C99 printer, for the simulator's core."""
    from sympy.printing.c import C99CodePrinter

    printer = C99CodePrinter()
    parts = []
    for f in generated_functions():
        parts.append(_c_source(f, printer))
        sc = _c_source_sc(f, printer)
        if sc:
            parts.append(sc)
    return C_HEADER.replace("{functions}", "\n".join(parts))
