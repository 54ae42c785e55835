"""Compiled (numba) physics and RK4 kernel of the simulator: the one implementation.

One module (about 570 lines) on purpose: numba resolves calls between jitted functions
through one namespace, and the on-disk cache is keyed on this file's source.

Nothing here is retyped: the engaged rigid model (13) with its normal force
(13a) and tooth force, the free ring and the transform (12) are the generated
functions of :mod:`pad_design._equations` compiled with ``numba.njit``; the load
is :func:`pad_design.model.load_torque` compiled the same way. What is written
here is the switching between the two modes (documented in
:mod:`pad_design.simulation.model`: separation when F_N would turn negative, located
within the RK4 step; re-engagement at r = ρ on the nearest tooth, with the
momentum along the constraint conserved), the shaft losses, the classical
RK4 over one control period, and the whole-trajectory loop (``run_periods_*``): per
member, every period's drive sample — the controller's step is
:func:`pad_design.controller.float_step.step_f32` compiled for scalars
(``step_member``) — then its RK4 substeps and its recorded channels.

Parameters reach the kernel as two float64 arrays: ``p`` (motor and contact
constants, shape ``(batch, P_COUNT)``: a row per member, so that a batch may hold
different motors; indexed by the ``P_*`` names) and ``pm`` (per-member values,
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
from pad_design import model as rigid
from pad_design.controller import float_step as ctrl_module
from pad_design.simulation import layout
from pad_design.simulation.layout import (
    C_ALL_TEETH,
    C_COUNT,
    C_LOSSES,
    C_NET_TEETH,
    CS_DIRECTION,
    CS_LAST,
    CS_OFFSET,
    CS_POSITION,
    CS_ZERO,
    D_CPR_OVER_2PI,
    D_K,
    D_TWO_PI_TS,
    D_USE_VD,
    D_USE_VQ,
    D_V_LIMIT,
    D_VQ_LIMIT,
    DRIVE_OPEN,
    DRIVE_VECTOR,
    E_DA_MAX,
    E_DA_MIN,
    E_PSI,
    KIND_FLEX,
    KIND_RIGID,
    M_B_VISC,
    M_COUNT,
    M_J_SHAFT,
    M_LEVER_LENGTH,
    M_LEVER_MASS,
    M_LEVER_ZERO,
    M_T_COUL,
    M_TORQUE,
    M_USER,
    P_COUNT,
    P_D_MEAN,
    P_D_X,
    P_D_Y,
    P_ENABLED,
    P_K,
    P_K_X,
    P_K_Y,
    P_M_T,
    P_N,
    P_OMEGA_S,
    P_RHO,
    P_TE_AMP,
    P_TE_PHASE,
    Q_ANGLE,
    Q_LIMIT,
    Q_V_Q,
    Q_V_X,
    Q_V_Y,
    R_COUNT,
    R_FN_MEAN,
    R_FN_MIN,
    R_RADIUS,
    R_REL_ANGLE,
    S_COUNT,
    S_FREE_TIME,
    S_LAST_E,
    S_MIN_FN,
    S_REL_ANGLE,
    S_THETA_SLIP,
    W_ROWS,
    wrap_angle,
)

__all__ = [
    "advance_period",
    "contact_batch",
    "controller_step",
    "derivatives",
    "is_compiled",
    "warm_up",
]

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
        layout.__file__,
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


def _inline(fn):
    """:func:`_jit` inlined into its callers (numba IR inlining): the hot per-stage calls
    would otherwise pay for their array arguments' reference counts at every call."""
    return _jit(fn, inline="always")


# the generated equations and the load model, compiled as they are (no copy)
_ring_acceleration = _jit(eq.ring_acceleration)
_engaged_shaft_acceleration = _jit(eq.engaged_shaft_acceleration)
_engaged_normal_force = _jit(eq.engaged_normal_force)
_engaged_tooth_torque = _jit(eq.engaged_tooth_torque)
_load_torque = _jit(rigid.load_torque)
_gear_angle_of = _jit(rigid.gear_angle)

#: a Load-like record that :func:`pad_design.model.load_torque` reads inside the kernel
_LoadRecord = namedtuple(
    "_LoadRecord", "torque_nm lever_mass_kg lever_length_m lever_zero_angle_rad"
)


_wrap = _jit(wrap_angle)


@_jit
def _shaft_torques(p, pm, b, theta, omega):
    """(load torque, loss torque) on the shaft of member b, N·m."""
    if pm[M_LEVER_MASS, b] == 0.0:  # no lever: load_torque is the constant torque (+ ±0)
        t_load = pm[M_TORQUE, b] + pm[M_USER, b]
    else:
        rec = _LoadRecord(
            pm[M_TORQUE, b], pm[M_LEVER_MASS, b], pm[M_LEVER_LENGTH, b], pm[M_LEVER_ZERO, b]
        )
        t_load = _load_torque(rec, theta, omega) + pm[M_USER, b]
    t_loss = -pm[M_B_VISC, b] * omega - pm[M_T_COUL, b] * math.tanh(omega / p[P_OMEGA_S])
    return t_load, t_loss


@_jit
def _gear_angle(p, theta):
    """(α, κ, κ') of the mesh at shaft angle θ: :func:`pad_design.model.gear_angle`."""
    return _gear_angle_of(theta, p[P_K], p[P_TE_AMP], p[P_TE_PHASE])


@_inline
def _engaged(p, pm, b, x, v_x, v_y, out):
    """dx/dt of an engaged member (rigid model (13), mesh α = A(θ)); returns (F_N, F_t).

    The ring rows of ``out`` are its locked motion u = ρ(cos α, sin α) differentiated;
    the caller re-projects them after each step.
    """
    rho, m_t = p[P_RHO], p[P_M_T]
    theta, omega = x[4], x[5]
    t_load, t_loss = _shaft_torques(p, pm, b, theta, omega)
    alpha, kappa, kappa_p = _gear_angle(p, theta)
    k_x, k_y, n, d = p[P_K_X], p[P_K_Y], p[P_N], p[P_D_MEAN]
    j_shaft = pm[M_J_SHAFT, b]
    omega_dot = _engaged_shaft_acceleration(
        omega, alpha, kappa, kappa_p, v_x, v_y, t_load + t_loss, rho, m_t, j_shaft, k_x, k_y, n, d
    )
    f_n = _engaged_normal_force(omega, alpha, kappa, kappa_p, v_x, v_y, rho, m_t, k_x, k_y, n)
    lam = _engaged_tooth_torque(
        omega, alpha, kappa, kappa_p, v_x, v_y, omega_dot, rho, m_t, k_x, k_y, n, d
    )
    c, s = math.cos(alpha), math.sin(alpha)
    w, wd = kappa * omega, kappa * omega_dot + kappa_p * omega * omega
    out[0] = -rho * w * s
    out[1] = rho * w * c
    out[2] = rho * (-w * w * c - wd * s)
    out[3] = rho * (-w * w * s + wd * c)
    out[4] = omega
    out[5] = omega_dot
    if x.shape[0] > 6:  # work integrals for the energy balance
        out[6] = n * (v_x * out[0] + v_y * out[1])  # electromechanical power N V·u̇
        out[7] = t_load * omega
        out[8] = d * (rho * w) ** 2 - t_loss * omega
    return f_n, lam / rho


@_jit
def _free(p, pm, b, x, v_x, v_y, out):
    """dx/dt of a member out of contact: the free ring (3) and the shaft with its load."""
    omega = x[5]
    t_load, t_loss = _shaft_torques(p, pm, b, x[4], omega)
    a_x, a_y = _ring_acceleration(
        x[0],
        x[1],
        x[2],
        x[3],
        v_x,
        v_y,
        0.0,
        0.0,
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
    out[5] = (t_load + t_loss) / pm[M_J_SHAFT, b]
    if x.shape[0] > 6:
        out[6] = p[P_N] * (v_x * x[2] + v_y * x[3])
        out[7] = t_load * omega
        out[8] = p[P_D_X] * x[2] ** 2 + p[P_D_Y] * x[3] ** 2 - t_loss * omega


@_inline
def _deriv(engaged, p, pm, b, x, v_x, v_y, out):
    """dx/dt of member b in its mode; returns (F_N, F_t) (zero out of contact)."""
    if engaged:
        return _engaged(p, pm, b, x, v_x, v_y, out)
    _free(p, pm, b, x, v_x, v_y, out)
    return 0.0, 0.0


@_inline
def _project(p, x):
    """Put the ring of an engaged state on its orbit: u = ρ(cos α, sin α), u̇ = ρκΩ(−sin, cos)."""
    rho = p[P_RHO]
    alpha, kappa, _ = _gear_angle(p, x[4])
    c, s = math.cos(alpha), math.sin(alpha)
    w = kappa * x[5]
    x[0], x[1] = rho * c, rho * s
    x[2], x[3] = -rho * w * s, rho * w * c


@_inline
def _rk4(engaged, p, pm, b, x, v_x, v_y, h, w, xn, reuse=False, f_n=0.0, f_t=0.0):
    """One RK4 step of size h from ``x`` into ``xn`` in one mode; returns (F_N, F_t) at x.

    ``reuse``: the first stage at ``x`` is already in ``w[7]`` with its (F_N, F_t)
    (the previous step's end state under the same held voltage).
    """
    n = x.shape[0]
    k1, k2, k3, tmp = w[1], w[2], w[3], w[4]
    if reuse:
        for i in range(n):
            k1[i] = w[7][i]
    else:
        f_n, f_t = _deriv(engaged, p, pm, b, x, v_x, v_y, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _deriv(engaged, p, pm, b, tmp, v_x, v_y, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    _deriv(engaged, p, pm, b, tmp, v_x, v_y, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
        k2[i] = k1[i] + 2.0 * (k2[i] + k3[i])  # k2 is free once k3 is known
    _deriv(engaged, p, pm, b, tmp, v_x, v_y, k3)  # k3 now holds the last stage
    for i in range(n):
        xn[i] = x[i] + (h / 6.0) * (k2[i] + k3[i])
    if engaged:
        _project(p, xn)
    return f_n, f_t


@_jit
def _margin(p, f_n, f_t):
    """Engagement margin (N): the unilateral radial constraint holds while F_N ≥ 0.

    (A flank wedge, F_N ≥ |F_t| tan β, would need a flank-sliding contact: out of
    contact the free ring has no flank force, so a separation at 0 < F_N < |F_t| tan β
    would send the ring outwards into the gear. The tooth force stays reported.)
    """
    return f_n


@_jit
def _track(p, x, summary, b):
    """Accumulate the unwrapped angle of the free ring relative to the mesh A(θ) (electric rad)."""
    e = _wrap(math.atan2(x[1], x[0]) - _gear_angle(p, x[4])[0])
    summary[S_REL_ANGLE, b] += _wrap(e - summary[S_LAST_E, b])
    summary[S_LAST_E, b] = e


@_jit
def _engage(p, pm, b, x, summary, counts):
    """Re-engage member b at r = ρ on the nearest tooth (plastic impact).

    The teeth slipped are the nearest whole number of 2π in the relative angle
    gathered in flight. The momentum along the constraint (the θ coordinate
    with α = A(θ), κ = A'(θ)) is conserved:
    ``(J + M_T κ²ρ²) Ω⁺ = J Ω⁻ + κ M_T (u_x u̇_y − u_y u̇_x)``.
    Returns the kinetic energy the impact dissipates (J).
    """
    rho, m_t = p[P_RHO], p[P_M_T]
    k = _gear_angle(p, x[4])[1]  # κ
    j = pm[M_J_SHAFT, b]
    teeth = round(summary[S_REL_ANGLE, b] / (2.0 * math.pi))
    if teeth != 0:
        counts[C_NET_TEETH, b] += teeth
        counts[C_ALL_TEETH, b] += abs(teeth)
        if math.isnan(summary[S_THETA_SLIP, b]):
            summary[S_THETA_SLIP, b] = x[4]
    # the drop into the gap moves the ring on its orbit (θ kept: J_r ≫ M_T k²ρ² here), which
    # changes the benders' energy when K_x ≠ K_y: booked with the impact's loss
    e0 = (
        0.5 * m_t * (x[2] ** 2 + x[3] ** 2)
        + 0.5 * j * x[5] ** 2
        + 0.5 * (p[P_K_X] * x[0] ** 2 + p[P_K_Y] * x[1] ** 2)
    )
    l_ring = m_t * (x[0] * x[3] - x[1] * x[2])
    x[5] = (j * x[5] + k * l_ring) / (j + m_t * (k * rho) ** 2)
    _project(p, x)
    e1 = (
        0.5 * m_t * (x[2] ** 2 + x[3] ** 2)
        + 0.5 * j * x[5] ** 2
        + 0.5 * (p[P_K_X] * x[0] ** 2 + p[P_K_Y] * x[1] ** 2)
    )
    return e0 - e1


@_jit
def _separate(summary, counts, b):
    """Member b leaves contact now (on its orbit): the relative angle is tracked from zero."""
    counts[C_LOSSES, b] += 1
    summary[S_REL_ANGLE, b] = 0.0
    summary[S_LAST_E, b] = 0.0


@_jit
def _substep(switching, p, pm, b, engaged, xb, vx, vy, h, w, summary, counts, reuse, f_r, t_r):
    """Advance member b by h into ``w[5]``, switching modes at located events.

    ``reuse``, ``f_r``, ``t_r``: the engaged derivative at ``xb`` is in ``w[7]`` with its
    (F_N, F_t). Returns (engaged after the step, F_N at the step's start, whether
    ``w[7]`` holds the engaged derivative at the end state, and its F_N and F_t).
    """
    xn, xs = w[5], w[6]
    rho = p[P_RHO]
    if engaged:
        f_n0, f_t0 = _rk4(True, p, pm, b, xb, vx, vy, h, w, xn, reuse, f_r, t_r)
        m0 = _margin(p, f_n0, f_t0)
        if not switching or m0 >= 0.0:
            f_n1, f_t1 = _deriv(True, p, pm, b, xn, vx, vy, w[7])  # the next step's stage 1
            if not switching or _margin(p, f_n1, f_t1) >= 0.0:
                return True, f_n0, True, f_n1, f_t1
            m1 = _margin(p, f_n1, f_t1)
            frac = m0 / (m0 - m1)  # separation inside the step, located linearly
            _rk4(True, p, pm, b, xb, vx, vy, frac * h, w, xs)
            _separate(summary, counts, b)
            _rk4(False, p, pm, b, xs, vx, vy, (1.0 - frac) * h, w, xn)
            _track(p, xn, summary, b)
            summary[S_FREE_TIME, b] += (1.0 - frac) * h
            return False, f_n0, False, 0.0, 0.0
        _separate(summary, counts, b)  # out of contact from the start of the step
    _rk4(False, p, pm, b, xb, vx, vy, h, w, xn)
    if switching:
        r0, r1 = math.hypot(xb[0], xb[1]), math.hypot(xn[0], xn[1])
        if r1 >= rho:  # back in contact inside the step: locate r = ρ, engage, go on engaged
            frac = min(max((rho - r0) / (r1 - r0), 0.0), 1.0) if r1 > r0 else 0.0
            summary[S_FREE_TIME, b] += frac * h
            _rk4(False, p, pm, b, xb, vx, vy, frac * h, w, xs)
            _track(p, xs, summary, b)
            loss = _engage(p, pm, b, xs, summary, counts)
            if xs.shape[0] > 6:
                xs[8] += loss  # the impact's loss joins the dissipated work
            _rk4(True, p, pm, b, xs, vx, vy, (1.0 - frac) * h, w, xn)
            return True, 0.0, False, 0.0, 0.0
        summary[S_FREE_TIME, b] += h
        _track(p, xn, summary, b)
    return False, 0.0, False, 0.0, 0.0


@_jit
def _advance_member(switching, pb, pm, b, w, substeps, h, vx, vy, engaged, summary, counts, rec):
    """RK4 over one control period for member b, its state in ``w[0]`` (updated in place).

    Returns whether it is engaged at the end; ``rec`` (rows ``R_*``) receives the period's
    F_N minimum and trapezoidal mean (0 while free), and the relative angle and ring
    radius at its start.
    """
    xb, xn = w[0], w[5]
    n_state = xb.shape[0]
    rec[R_REL_ANGLE, b] = 0.0 if engaged else summary[S_REL_ANGLE, b]
    rec[R_RADIUS, b] = math.hypot(xb[0], xb[1])
    fn_min = math.inf
    fn_sum = 0.0
    reuse, f_r, t_r = False, 0.0, 0.0
    for s in range(substeps):
        engaged, f_n0, reuse, f_r, t_r = _substep(
            switching, pb, pm, b, engaged, xb, vx, vy, h, w, summary, counts, reuse, f_r, t_r
        )
        fn_sum += 0.5 * f_n0 if s == 0 else f_n0
        fn_min = min(fn_min, f_n0)
        for i in range(n_state):
            xb[i] = xn[i]
    if engaged and not reuse:
        f_r = _deriv(True, pb, pm, b, xb, vx, vy, w[7])[0]
    # switching, a negative multiplier means the ring leaves at once: no contact force
    f_end = (max(f_r, 0.0) if switching else f_r) if engaged else 0.0
    fn_min = min(fn_min, f_end)
    rec[R_FN_MIN, b] = fn_min
    rec[R_FN_MEAN, b] = (fn_sum + 0.5 * f_end) / substeps
    summary[S_MIN_FN, b] = min(summary[S_MIN_FN, b], fn_min)
    return engaged


def _advance_period(kind, x, v_x, v_y, h, substeps, p, pm, mode, work, summary, counts, rec):
    """RK4 over one control period for every member (``substeps`` steps of ``h``).

    ``mode`` (int64, per member) is 1 while engaged, 0 while free; it, the
    running ``summary`` (rows ``S_*``) and ``counts`` (rows ``C_*``) are updated
    in place. ``rec`` (rows ``R_*``) receives the period's F_N minimum and
    trapezoidal mean (0 while free), and the relative angle and ring radius at
    its start. ``work`` (batch, 8, n_state) is scratch.
    """
    n_state, batch = x.shape
    switching = kind == KIND_FLEX and p[0, P_ENABLED] != 0.0
    for b in numba.prange(batch):
        w = work[b]
        xb = w[0]
        for i in range(n_state):
            xb[i] = x[i, b]
        engaged = _advance_member(
            switching, p[b], pm, b, w, substeps, h, v_x[b], v_y[b], mode[b] == 1,
            summary, counts, rec,
        )  # fmt: skip
        mode[b] = 1 if engaged else 0
        for i in range(n_state):
            x[i, b] = xb[i]


# ---- the whole trajectory: drive, controller step, RK4 and recording in one call ----------


@_inline
def _schedule(table, scale, n, b):
    """A tabulated schedule at sample n for member b: ``scale[b] · table[n or last, b or 0]``."""
    row = min(n, table.shape[0] - 1)
    col = np.int64(b) if table.shape[1] > 1 else np.int64(0)  # (a prange index is unsigned)
    return scale[b] * table[row, col]


@_jit
def _clip(v, lim):
    """``np.clip(v, −lim, lim)``."""
    return min(max(v, -lim), lim)


@_inline
def _step_one(b, integ, cstate, fault, counts, omega_ref, vd, c):
    """``step_member`` for member b on the trajectory's state arrays; returns
    (V_x, V_y, V_q) and updates the integrator, position and fault in place."""
    v_x, v_y, v_q, integ[b], cstate[CS_POSITION, b], fault[b] = step_member(
        integ[b], cstate[CS_LAST, b], cstate[CS_POSITION, b], cstate[CS_OFFSET, b], fault[b],
        counts, omega_ref, c[0], c[1], c[2], c[3], vd, c[5], c[6], c[7], c[8], c[9], c[10],
        c[11], c[12], c[13], c[14], c[15], c[16], c[17], c[18],
    )  # fmt: skip
    return v_x, v_y, v_q


@_jit
def _member_trajectory(
    b, n0, n1, switching, pb, pm, w, substeps, h, mode, summary, counts, rec,
    drive_kind, dc, sc, sc_vd, cstate, integ, fault, t0, s0, t1, s1, t2, s2, queue, channels,
    envelope, limit_steps, record_every,
):  # fmt: skip
    """Periods n0 … n1 − 1 of member b: its drive's sample, the held voltage over the
    period by RK4, the recorded channels (rows in the order of ``integrate.CHANNELS``)."""
    k_gear, ts_cpr, v_lim, two_pi_ts = dc[D_K], dc[D_CPR_OVER_2PI], dc[D_V_LIMIT], dc[D_TWO_PI_TS]
    delay = queue.shape[1]
    sched = (t0, s0, t1, s1, t2, s2)
    engaged = mode[b] == 1
    for n in range(n0, n1):
        theta, omega = w[0][4], w[0][5]
        if drive_kind == DRIVE_VECTOR:
            ref = np.float32(_schedule(sched[0], sched[1], n, b))
            if dc[D_USE_VQ] != 0.0:  # VqDrive: the integrator holds the commanded V_q
                integ[b] = np.float32(_schedule(sched[4], sched[5], n, b))
            c_now = (
                np.int64(math.floor(theta * ts_cpr)) * cstate[CS_DIRECTION, b] + cstate[CS_ZERO, b]
            )
            if dc[D_USE_VD] != 0.0:  # V_d per member and sample, not the set-point/schedule
                vd = np.float32(_schedule(sched[2], sched[3], n, b))
                out = _step_one(b, integ, cstate, fault, c_now, ref, vd, sc_vd)
            else:
                out = _step_one(b, integ, cstate, fault, c_now, ref, sc[4], sc)
            v_x32, v_y32, v_q32 = out
            cstate[CS_LAST, b] = c_now
            limited = abs(v_q32) >= dc[D_VQ_LIMIT] or abs(v_x32) >= v_lim or abs(v_y32) >= v_lim
            v_x, v_y, v_q = np.float64(v_x32), np.float64(v_y32), np.float64(v_q32)
            angle = math.atan2(v_y, v_x)
        elif drive_kind == DRIVE_OPEN:
            psi = envelope[E_PSI, b]
            amp = _schedule(sched[2], sched[3], n, b)
            v_x, v_y = amp * math.cos(psi), amp * math.sin(psi)
            limited = abs(v_x) > v_lim or abs(v_y) > v_lim
            v_x, v_y = _clip(v_x, v_lim), _clip(v_y, v_lim)
            envelope[E_PSI, b] = psi + two_pi_ts * _schedule(sched[0], sched[1], n, b)
            angle, v_q = psi, math.nan
        else:  # DRIVE_VOLTAGE
            v_x = _clip(_schedule(sched[0], sched[1], n, b), v_lim)
            v_y = _clip(_schedule(sched[2], sched[3], n, b), v_lim)
            limited = abs(v_x) >= v_lim or abs(v_y) >= v_lim
            angle, v_q = math.atan2(v_y, v_x), math.nan
        if delay > 0:  # the output computed now is applied `delay` periods later
            slot = n % delay
            out_x, out_y = queue[Q_V_X, slot, b], queue[Q_V_Y, slot, b]
            out_a, out_l, out_q = (
                queue[Q_ANGLE, slot, b],
                queue[Q_LIMIT, slot, b] != 0.0,
                queue[Q_V_Q, slot, b],
            )
            queue[Q_V_X, slot, b], queue[Q_V_Y, slot, b], queue[Q_ANGLE, slot, b] = v_x, v_y, angle
            queue[Q_LIMIT, slot, b], queue[Q_V_Q, slot, b] = 1.0 if limited else 0.0, v_q
        else:
            out_x, out_y, out_a, out_l, out_q = v_x, v_y, angle, limited, v_q
        da = out_a - k_gear * theta
        if drive_kind == DRIVE_VECTOR:
            da = math.pi - np.mod(math.pi - da, 2 * math.pi)
        envelope[E_DA_MIN, b] = min(envelope[E_DA_MIN, b], da)
        envelope[E_DA_MAX, b] = max(envelope[E_DA_MAX, b], da)
        if out_l:
            limit_steps[b] += 1
        keep = record_every > 0 and n % record_every == 0
        j = n // record_every if record_every > 0 else 0
        if keep:
            channels[0, j, b], channels[1, j, b], channels[4, j, b] = theta, omega, da
            channels[5, j, b], channels[6, j, b], channels[7, j, b] = out_x, out_y, out_q
        engaged = _advance_member(
            switching, pb, pm, b, w, substeps, h, out_x, out_y, engaged, summary, counts, rec
        )
        if keep:
            channels[2, j, b], channels[3, j, b] = rec[R_FN_MIN, b], rec[R_FN_MEAN, b]
            channels[8, j, b], channels[9, j, b] = rec[R_REL_ANGLE, b], rec[R_RADIUS, b]
    mode[b] = 1 if engaged else 0


def _run_periods(
    kind, n0, n1, x, substeps, h, p, pm, mode, work, summary, counts, rec, drive_kind, dc,
    sc, sc_vd, cstate, integ, fault, sched, queue, channels, envelope, limit_steps,
    record_every,
):  # fmt: skip
    t0, s0, t1, s1, t2, s2 = sched  # (numba's parfors take no tuple of arrays inside)
    """Periods n0 … n1 − 1 of every member, each member's whole stretch in one go (prange)."""
    n_state, batch = x.shape
    switching = kind == KIND_FLEX and p[0, P_ENABLED] != 0.0
    for b in numba.prange(batch):
        w = work[b]
        for i in range(n_state):
            w[0][i] = x[i, b]
        _member_trajectory(
            b, n0, n1, switching, p[b], pm, w, substeps, h, mode, summary, counts, rec,
            drive_kind, dc, sc, sc_vd, cstate, integ, fault, t0, s0, t1, s1, t2, s2, queue,
            channels, envelope, limit_steps, record_every,
        )  # fmt: skip
        for i in range(n_state):
            x[i, b] = w[0][i]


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


#: serial and parallel builds of the whole-trajectory loop
run_periods_serial = _jit(_renamed(_run_periods, "_run_periods_serial"))
run_periods_parallel = _jit(_renamed(_run_periods, "_run_periods_parallel"), parallel=True)


def advance_period(kind, x, v_x, v_y, h, substeps, p, pm, mode, work, summary, counts, rec):
    """Advance ``x`` in place by one control period (the compiled ``_advance_period``, in
    parallel over the batch from ``PARALLEL_MIN_BATCH`` members)."""
    fn = advance_parallel if x.shape[1] >= PARALLEL_MIN_BATCH else advance_serial
    fn(kind, x, v_x, v_y, h, substeps, p, pm, mode, work, summary, counts, rec)


@_jit
def derivatives(p, pm, x, v_x, v_y, mode, out):
    """dx/dt of every member in its mode (``x``, ``out``: (n_state, batch)); for reference
    integrators within one mode."""
    n_state, batch = x.shape
    xb = np.empty(n_state)
    ob = np.empty(n_state)
    for b in range(batch):
        for i in range(n_state):
            xb[i] = x[i, b]
        _deriv(mode[b] == 1, p[b], pm, b, xb, v_x[b], v_y[b], ob)
        for i in range(n_state):
            out[i, b] = ob[i]


@_jit
def contact_batch(p, pm, x, v_x, v_y, mode):
    """Contact quantities of every member: array (4, batch) of r (m), F_N (N), F_t (N),
    and the engagement margin (N, = F_N); F_N = F_t = 0 out of contact."""
    n_state, batch = x.shape
    out = np.empty((4, batch))
    xb = np.empty(n_state)
    ob = np.empty(n_state)
    for b in range(batch):
        for i in range(n_state):
            xb[i] = x[i, b]
        f_n, f_t = _deriv(mode[b] == 1, p[b], pm, b, xb, v_x[b], v_y[b], ob)
        out[0, b] = math.hypot(xb[0], xb[1])
        out[1, b], out[2, b], out[3, b] = f_n, f_t, _margin(p[b], f_n, f_t)
    return out


def _compile_family(module, names: tuple[str, ...], replace: dict | None = None, **options):
    """Compile functions of ``module`` that call one another, from their own source.

    Each function is re-created over a copy of the module's globals in which
    the functions named here are their compiled versions, so that numba
    resolves the calls between them; the source stays the one in ``module``.
    ``replace`` substitutes other globals (compiled helpers) by name.
    Returns the compiled functions by name (callees first in ``names``).
    """
    import types

    namespace = dict(vars(module))
    namespace.update(replace or {})
    for name in names:
        fn = getattr(module, name)
        namespace[name] = _jit(types.FunctionType(fn.__code__, namespace, name), **options)
    return {name: namespace[name] for name in names}


@_inline
def _select_scalar(condition, if_true, if_false):
    """:func:`pad_design.controller.float_step.select` for one member (scalars)."""
    return if_true if condition else if_false


#: SpeedController's float32 step (pad_design.controller.float_step.step_f32) compiled for
#: one member at a time (scalars): the same source, with ``select`` a scalar choice.
step_member = _compile_family(
    ctrl_module,
    (
        "count_delta",
        "measure_f32",
        "fault_f32",
        "speed_law_f32",
        "electric_angle_f32",
        "sincos_core_f32",
        "vd_schedule_f32",
        "step_f32",
    ),
    {"select": _select_scalar},
    inline="always",
)["step_f32"]


@_jit
def _step_batch(integ, last, position, offset, fault, counts, omega_ref, vd, constants):
    """``step_member`` over a batch (arrays of shape (batch,); ``vd`` per member)."""
    batch = counts.shape[0]
    v_x = np.empty(batch, np.float32)
    v_y = np.empty(batch, np.float32)
    v_q = np.empty(batch, np.float32)
    integ_new = np.empty(batch, np.float32)
    position_new = np.empty(batch, np.int64)
    fault_new = np.empty(batch, np.bool_)
    c = constants
    for b in range(batch):
        v_x[b], v_y[b], v_q[b], integ_new[b], position_new[b], fault_new[b] = step_member(
            integ[b], last[b], position[b], offset[b], fault[b], counts[b], omega_ref[b],
            c[0], c[1], c[2], c[3], vd[b], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12],
            c[13], c[14], c[15], c[16], c[17], c[18],
        )  # fmt: skip
    return v_x, v_y, v_q, integ_new, position_new, fault_new


def controller_step(integ, last, position, offset, fault, counts, omega_ref, *constants):
    """SpeedController's float32 step, compiled (the arguments of
    :func:`~pad_design.controller.float_step.step_f32`); pass it as ``impl`` to
    :meth:`~pad_design.controller.SpeedController.step`. Bit-identical to the numpy
    step (tests/test_simulation_numerics.py), hence to the firmware's C."""
    batch = np.shape(counts)[0]
    vd = np.ascontiguousarray(np.broadcast_to(np.asarray(constants[4], np.float32), (batch,)))
    return _step_batch(
        np.asarray(integ, np.float32), np.asarray(last, np.int64), np.asarray(position, np.int64),
        np.asarray(offset, np.int64), np.asarray(fault, np.bool_), np.asarray(counts, np.int64),
        np.asarray(omega_ref, np.float32), vd, tuple(constants),
    )  # fmt: skip


def is_compiled() -> bool:
    """True when this source's kernels are in the on-disk cache (a run starts at once)."""
    import os

    return any(name.endswith(".nbi") for _, _, names in os.walk(_CACHE_DIR) for name in names)


def warm_up() -> float:
    """Compile (or load from the cache) every kernel; return the seconds it took."""
    import time

    t0 = time.perf_counter()
    p = np.ones((2, P_COUNT))
    pm = np.ones((M_COUNT, 2))
    mode = np.ones(2, np.int64)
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
                    mode.copy(),
                    np.zeros((2, W_ROWS, n_state)),
                    np.zeros((S_COUNT, 2)),
                    np.zeros((C_COUNT, 2), np.int64),
                    np.zeros((R_COUNT, 2)),
                )
        derivatives(p, pm, x, v, v, mode, np.empty_like(x))
        contact_batch(p, pm, x, v, v, mode)
    f32 = np.ones(2, np.float32)
    one = np.float32(1.0)
    i64 = np.zeros(2, np.int64)
    controller_step(
        f32, i64, i64, i64, np.zeros(2, bool), np.ones(2, np.int64), f32,
        one, one, one, one, one, one, one, one, one,
        40_000, 178, 32, 0, 1, 225, np.zeros(4, np.float32), 2, -1, one,
    )  # fmt: skip
    return time.perf_counter() - t0
