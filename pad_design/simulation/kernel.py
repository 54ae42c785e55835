"""Compiled (numba) physics and RK4 kernel of the simulator: the one implementation.

Nothing here is retyped: the ring accelerations, the rigid model (13) and the
transform (12) are the generated functions of :mod:`pad_design._equations`
compiled with ``numba.njit``; the load is :func:`pad_design.model.load_torque`
compiled the same way. What is written here is the contact and mesh penalty
(documented in :mod:`pad_design.simulation.model`), the shaft losses, and
the classical RK4 over one control period.

Parameters reach the kernel as two float64 arrays: ``p`` (motor and contact
constants, indexed by the ``P_*`` names) and ``pm`` (per-member values,
shape ``(M_COUNT, batch)``, indexed by the ``M_*`` names). States are laid out
``(state, batch)`` as in :mod:`pad_design.simulation.model`.

This module imports numba; only :mod:`pad_design.simulation` imports it, never
the ``import pad_design`` / ``pad-design --help`` / ``tune`` path. Compiled code
is cached on disk (``cache=True``); the first call of a fresh install compiles
it (see :func:`warm_up`). numba checks a cached kernel only against the
timestamp of the file that defines it, not against the functions it calls, so
a regenerated ``_equations.py`` would silently reuse stale machine code: the
cache therefore lives in a directory named after a hash of every source the
kernel compiles (``$NUMBA_CACHE_DIR`` or ``~/.cache``, ``pad-design-numba/``).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np

from pad_design import _equations as eq
from pad_design import controller as ctrl_module
from pad_design import model as rigid
from pad_design.simulation import model as sim_model

__all__ = ["advance_period", "contact_batch", "controller_step", "derivatives", "warm_up"]

# ---- indices into p (constants) ----
P_K, P_RHO, P_M_T, P_K_X, P_K_Y, P_D_X, P_D_Y, P_N = 0, 1, 2, 3, 4, 5, 6, 7
P_B_VISC, P_T_COUL, P_OMEGA_S = 8, 9, 10
P_K_C, P_C_C, P_K_M, P_C_M, P_MU, P_R_MIN, P_ENABLED, P_D_MEAN = 11, 12, 13, 14, 15, 16, 17, 18
P_COUNT = 19
# ---- indices into pm (per member) ----
M_J_SHAFT, M_TORQUE, M_LEVER_MASS, M_LEVER_LENGTH, M_LEVER_ZERO, M_USER = 0, 1, 2, 3, 4, 5
M_COUNT = 6
#: model kinds
KIND_FLEX, KIND_RIGID = 0, 1

_JIT_OPTIONS = {"cache": True, "error_model": "numpy"}


def _cache_dir() -> str:
    """Cache directory keyed by numba's version and a hash of the compiled sources."""
    import hashlib
    import os
    from pathlib import Path

    digest = hashlib.sha256(numba.__version__.encode())
    for module_file in (
        eq.__file__,
        rigid.__file__,
        sim_model.__file__,
        ctrl_module.__file__,
        __file__,
    ):
        digest.update(Path(module_file).read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "pad-design-numba",
    )
    return os.path.join(base, digest.hexdigest()[:16])


def _jit(fn, **options):
    """``numba.njit`` with the module's options, cached under :func:`_cache_dir`."""
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = _CACHE_DIR  # read once, when the cache locator is made
    try:
        return numba.njit(**_JIT_OPTIONS, **options)(fn)
    finally:
        numba.config.CACHE_DIR = saved


_CACHE_DIR = _cache_dir()

# the generated equations and the load model, compiled as they are (no copy)
_ring_acceleration = _jit(eq.ring_acceleration)
_shaft_acceleration_dq = _jit(eq.shaft_acceleration_dq)
_normal_force_dq = _jit(eq.normal_force_dq)
_xy_to_dq = _jit(eq.xy_to_dq)
_load_torque = _jit(rigid.load_torque)

#: a Load-like record that :func:`pad_design.model.load_torque` reads inside the kernel
_LoadRecord = namedtuple(
    "_LoadRecord", "torque_nm lever_mass_kg lever_length_m lever_zero_angle_rad"
)


_wrap = _jit(sim_model.wrap_angle)


@_jit
def _shaft_torques(p, pm, b, theta, omega):
    """(load torque, loss torque) on the shaft of member b, N·m."""
    rec = _LoadRecord(
        pm[M_TORQUE, b], pm[M_LEVER_MASS, b], pm[M_LEVER_LENGTH, b], pm[M_LEVER_ZERO, b]
    )
    t_load = _load_torque(rec, theta, omega) + pm[M_USER, b]
    t_loss = -p[P_B_VISC] * omega - p[P_T_COUL] * math.tanh(omega / p[P_OMEGA_S])
    return t_load, t_loss


@_jit
def _contact(p, x):
    """Contact and mesh of one member's state ``x`` (1-D).

    Returns (r, f_n, e, e_dot, tau, saturated, f_x, f_y, delta, delta_dot).
    """
    u_x, u_y, ud_x, ud_y, theta, omega = x[0], x[1], x[2], x[3], x[4], x[5]
    r = max(math.hypot(u_x, u_y), p[P_R_MIN])
    delta = r - p[P_RHO]
    if p[P_ENABLED] == 0.0:
        return r, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0, delta, 0.0
    k = p[P_K]
    rho = p[P_RHO]
    r2 = r * r
    delta_dot = (u_x * ud_x + u_y * ud_y) / r
    f_n = max(p[P_K_C] * delta + p[P_C_C] * delta_dot, 0.0) if delta > 0.0 else 0.0
    e = _wrap(math.atan2(u_y, u_x) - k * theta)
    e_dot = (u_x * ud_y - u_y * ud_x) / r2 - k * omega
    tau_raw = -(rho * rho) * (p[P_K_M] * e + p[P_C_M] * e_dot)
    cap = p[P_MU] * rho * f_n  # the two-flank wedge |F_t| ≤ F_N cot β
    tau = min(max(tau_raw, -cap), cap)
    f_over_r = f_n / r
    f_x = -f_over_r * u_x - tau * u_y / r2
    f_y = -f_over_r * u_y + tau * u_x / r2
    return r, f_n, e, e_dot, tau, abs(tau_raw) > cap, f_x, f_y, delta, delta_dot


@_jit
def _deriv(kind, p, pm, b, x, v_x, v_y, out):
    """dx/dt of member b into ``out``; returns (f_n, e, r, saturated) of the state."""
    omega = x[5]
    t_load, t_loss = _shaft_torques(p, pm, b, x[4], omega)
    if kind == KIND_RIGID:
        k = p[P_K]
        v_d, v_q = _xy_to_dq(v_x, v_y, k * x[4])
        out[0] = 0.0
        out[1] = 0.0
        out[2] = 0.0
        out[3] = 0.0
        out[4] = omega
        out[5] = _shaft_acceleration_dq(
            omega,
            x[4],
            v_d,
            v_q,
            t_load + t_loss,
            k,
            p[P_RHO],
            p[P_M_T],
            pm[M_J_SHAFT, b],
            p[P_K_X],
            p[P_K_Y],
            p[P_N],
            p[P_D_MEAN],
        )
        f_n = _normal_force_dq(
            omega, x[4], v_d, v_q, k, p[P_RHO], p[P_M_T], p[P_K_X], p[P_K_Y], p[P_N]
        )
        return f_n, 0.0, p[P_RHO], False
    r, f_n, e, e_dot, tau, sat, f_x, f_y, _delta, delta_dot = _contact(p, x)
    a_x, a_y = _ring_acceleration(
        x[0],
        x[1],
        x[2],
        x[3],
        v_x,
        v_y,
        f_x,
        f_y,
        p[P_M_T],
        p[P_K_X],
        p[P_K_Y],
        p[P_N],
        p[P_D_X],
        p[P_D_Y],
    )
    out[0] = x[2]
    out[1] = x[3]
    out[2] = a_x
    out[3] = a_y
    out[4] = omega
    out[5] = (-p[P_K] * tau + t_load + t_loss) / pm[M_J_SHAFT, b]  # shaft feels −k τ
    if x.shape[0] > 6:  # work integrals for the energy balance
        out[6] = p[P_N] * (v_x * x[2] + v_y * x[3])  # electromechanical power N V·u̇
        out[7] = t_load * omega
        p_diss = p[P_D_X] * x[2] ** 2 + p[P_D_Y] * x[3] ** 2 - t_loss * omega
        if p[P_ENABLED] != 0.0:
            if f_n > 0.0:
                p_diss += p[P_C_C] * delta_dot**2
            p_diss += p[P_C_M] * p[P_RHO] ** 2 * e_dot**2
        out[8] = p_diss
    return f_n, e, r, sat


def _advance_period(kind, x, v_x, v_y, h, substeps, p, pm, work, summary, counts, rec):
    """RK4 over one control period for every member (``substeps`` steps of ``h``).

    ``work`` (batch, 5, n_state) is scratch. Running summaries are updated in
    place: ``summary`` rows 0 min F_N, 1 previous mesh error (NaN: none yet),
    2 shaft angle at the first tooth skip (NaN: none); ``counts`` rows 0 net
    teeth slipped, 1 all skips, 2 substeps with the mesh at its wedge limit.
    ``rec`` receives (F_N, mesh error, r) at the period's first instant.
    """
    n_state, batch = x.shape
    rho = p[P_RHO]
    for b in numba.prange(batch):
        w = work[b]
        xb, k1, k2, k3, k4 = w[0], w[1], w[2], w[3], w[4]
        for i in range(n_state):
            xb[i] = x[i, b]
        vx, vy = v_x[b], v_y[b]
        for s in range(substeps):
            f_n, e, r, sat = _deriv(kind, p, pm, b, xb, vx, vy, k1)
            if s == 0:
                rec[0, b] = f_n
                rec[1, b] = e
                rec[2, b] = r
            if f_n < summary[0, b]:
                summary[0, b] = f_n
            if sat:
                counts[2, b] += 1
            e_prev = summary[1, b]
            if not math.isnan(e_prev):
                jump = e - e_prev
                if abs(jump) > math.pi and r > 0.5 * rho:
                    # e fell from +π to −π: the ring moved one tooth ahead of the shaft
                    step = -1 if jump > 0 else 1
                    counts[0, b] += step
                    counts[1, b] += 1
                    if math.isnan(summary[2, b]):
                        summary[2, b] = xb[4]
            summary[1, b] = e
            for i in range(n_state):
                k4[i] = xb[i] + 0.5 * h * k1[i]
            _deriv(kind, p, pm, b, k4, vx, vy, k2)
            for i in range(n_state):
                k4[i] = xb[i] + 0.5 * h * k2[i]
            _deriv(kind, p, pm, b, k4, vx, vy, k3)
            for i in range(n_state):
                k4[i] = xb[i] + h * k3[i]
                k2[i] = k1[i] + 2.0 * (k2[i] + k3[i])  # k2 is free once k3 is known
            _deriv(kind, p, pm, b, k4, vx, vy, k3)  # k3 now holds the last stage
            for i in range(n_state):
                xb[i] += (h / 6.0) * (k2[i] + k3[i])
        for i in range(n_state):
            x[i, b] = xb[i]


def _renamed(fn, name: str):
    """A copy of ``fn`` under another name: numba names its cache files after the
    function, not after the compile options, so two builds of one function need two names."""
    import types

    copy = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__)
    copy.__qualname__ = name
    copy.__doc__ = fn.__doc__
    return copy


#: serial and parallel (prange over the batch) builds of the same function
advance_serial = _jit(_renamed(_advance_period, "_advance_period_serial"))
advance_parallel = _jit(_renamed(_advance_period, "_advance_period_parallel"), parallel=True)
#: batches at least this large use the parallel build (threads cost ~µs per period)
PARALLEL_MIN_BATCH = 16


def advance_period(kind, x, v_x, v_y, h, substeps, p, pm, work, summary, counts, rec):
    """Advance ``x`` in place by one control period; see :func:`_advance_period`."""
    fn = advance_parallel if x.shape[1] >= PARALLEL_MIN_BATCH else advance_serial
    fn(kind, x, v_x, v_y, h, substeps, p, pm, work, summary, counts, rec)


@_jit
def derivatives(kind, p, pm, x, v_x, v_y, out):
    """dx/dt of every member (``x``, ``out``: (n_state, batch)); for reference integrators."""
    n_state, batch = x.shape
    xb = np.empty(n_state)
    ob = np.empty(n_state)
    for b in range(batch):
        for i in range(n_state):
            xb[i] = x[i, b]
        _deriv(kind, p, pm, b, xb, v_x[b], v_y[b], ob)
        for i in range(n_state):
            out[i, b] = ob[i]


@_jit
def contact_batch(p, x):
    """Contact quantities of every member: array (10, batch), rows as :func:`_contact`."""
    n_state, batch = x.shape
    out = np.empty((10, batch))
    xb = np.empty(n_state)
    for b in range(batch):
        for i in range(n_state):
            xb[i] = x[i, b]
        r, f_n, e, e_dot, tau, sat, f_x, f_y, delta, delta_dot = _contact(p, xb)
        out[0, b], out[1, b], out[2, b], out[3, b], out[4, b] = r, f_n, e, e_dot, tau
        out[5, b] = 1.0 if sat else 0.0
        out[6, b], out[7, b], out[8, b], out[9, b] = f_x, f_y, delta, delta_dot
    return out


def _compile_family(module, names: tuple[str, ...]):
    """Compile functions of ``module`` that call one another, from their own source.

    Each function is re-created over a copy of the module's globals in which
    the functions named here are their compiled versions, so that numba
    resolves the calls between them; the source stays the one in ``module``.
    Returns the compiled functions by name (callees first in ``names``).
    """
    import types

    namespace = dict(vars(module))
    for name in names:
        fn = getattr(module, name)
        namespace[name] = _jit(types.FunctionType(fn.__code__, namespace, name))
    return {name: namespace[name] for name in names}


#: SpeedController's float32 step (pad_design.controller.step_f32), compiled; pass it
#: as ``impl`` to :meth:`~pad_design.controller.SpeedController.step`. Bit-identical to
#: the numpy step (tests/test_simulation_numerics.py), hence to the firmware's C.
controller_step = _compile_family(
    ctrl_module,
    ("measure_f32", "speed_law_f32", "electric_angle_f32", "sincos_core_f32", "step_f32"),
)["step_f32"]


def warm_up() -> float:
    """Compile (or load from the cache) every kernel; return the seconds it took."""
    import time

    t0 = time.perf_counter()
    p = np.ones(P_COUNT)
    pm = np.ones((M_COUNT, 2))
    for n_state in (6, 9):
        x = np.full((n_state, 2), 1e-5)
        v = np.zeros(2)
        for kind in (KIND_FLEX, KIND_RIGID):
            for fn in (advance_serial, advance_parallel):
                fn(
                    kind,
                    x.copy(),
                    v,
                    v,
                    1e-6,
                    1,
                    p,
                    pm,
                    np.zeros((2, 5, n_state)),
                    np.zeros((3, 2)),
                    np.zeros((3, 2), np.int64),
                    np.zeros((3, 2)),
                )
            derivatives(kind, p, pm, x, v, v, np.empty_like(x))
        contact_batch(p, x)
    f32 = np.ones(2, np.float32)
    one = np.float32(1.0)
    controller_step(
        f32,
        np.zeros(2, np.int64),
        np.ones(2, np.int64),
        f32,
        one,
        one,
        one,
        one,
        one,
        one,
        one,
        one,
        40_000,
        178,
    )
    return time.perf_counter() - t0
