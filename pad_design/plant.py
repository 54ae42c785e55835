"""The linear dq-frame plant of the PAD and the sampled speed loop, in python-control.

Continuous plant at an electric speed ω_e (states, inputs and outputs named):

* rigid shaft (eq. (13b), derived): ``J Ω̇ + B Ω = G·u_q + T_load``, ``θ̇ = Ω``, with
  J, B, G from :func:`pad_design.model.rigid_coefficients` (load inertia included,
  B = reflected bender damping k²dρ² + viscous loss; Coulomb friction is a
  nonlinearity and is left out);
* bender sections: each axis filters the applied voltage with
  ``g_i(s) = ω_i² / (s² + 2ζ_i ω_i s + ω_i²)`` before the force N·V reaches the
  ring. The mean section ``ḡ = (g_x + g_y)/2`` is exact in the rotating frame:
  the complex-vector shift s → s + jω_e gives the real system
  ``ẋ_d = A x_d + ω_e x_q + B u_d``, ``ẋ_q = A x_q − ω_e x_d + B u_q``, whose
  resonances sit at f_res ± f_e. The asymmetric part ``Δg = (g_x − g_y)/2`` drives
  the conjugate vector (a 2ω_e time-varying term) and is only bounded
  (:func:`asymmetry_response`);
* d axis (eq. (13a), derived): ``F_N = N·u_d + (∂F_N/∂Ω)·Ω`` linearised at Ω0 = ω_e/k
  (the centrifugal sensitivity 2k²M_Tρ Ω0), sensitivities from
  :func:`pad_design._equations.normal_force_sensitivities`.

Inputs ``v_d, v_q`` (V), ``t_load`` (N·m); outputs ``f_n`` (N), ``omega`` (rad/s),
``theta`` (rad). The sampled plant is ``c2d(·, T_s, 'zoh')`` followed by the
computation delay z^(−d) on v_d and v_q.

The speed loop seen by the controller (:class:`DiscreteLoop`) is
``L(z) = C(z) · (1 − z⁻¹)/T_s · z^(−d) · P_θ(z)``: the controller C(z) of
:meth:`pad_design.controller.SpeedController.error_to_vq` acting on the
backward-difference speed of θ. For the integral controller
``C(z)(1 − z⁻¹)/T_s = Ki`` exactly: a proportional position loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from pad_design import _equations as eq
from pad_design.controller import SpeedController
from pad_design.model import rigid_coefficients
from pad_design.params import PadParams

if TYPE_CHECKING:  # python-control imports matplotlib: only when a system is asked for
    import control

__all__ = [
    "DiscreteLoop",
    "SampledPlant",
    "asymmetry_response",
    "bender_sections",
    "dq_plant",
    "dq_plant_matrices",
    "loop_factor",
    "rigid_theta_response",
    "sampled_plant",
    "sampled_plant_matrices",
    "ss_frequency_response",
    "zoh",
]

INPUTS = ("v_d", "v_q", "t_load")
OUTPUTS = ("f_n", "omega", "theta")


@dataclass(frozen=True)
class BenderSections:
    """State-space form of the mean and asymmetric bender sections (one axis).

    ``A`` (4×4), ``B`` (4×1) stack the x and y sections ``g_x, g_y``;
    ``C_mean`` gives ḡ = (g_x + g_y)/2 and ``C_delta`` gives Δg = (g_x − g_y)/2.
    """

    a: np.ndarray
    b: np.ndarray
    c_mean: np.ndarray
    c_delta: np.ndarray
    f_res_hz: tuple[float, float]


def _name(prefix: str, omega_e_rad_s: float) -> str:
    f_e_hz = omega_e_rad_s / (2 * np.pi)
    return f"{prefix}_fe{f_e_hz:.6g}Hz".replace(".", "p")


def bender_sections(params: PadParams) -> BenderSections:
    """The x and y bender sections g_i = ω_i²/(s² + 2ζ_i ω_i s + ω_i²), stacked."""
    m = params.motor
    blocks = []
    for f_hz, zeta in ((m.f_x_hz, m.zeta_x), (m.f_y_hz, m.zeta_y)):
        w = 2 * np.pi * f_hz
        blocks.append((np.array([[0.0, 1.0], [-(w**2), -2 * zeta * w]]), np.array([0.0, w**2])))
    a = np.zeros((4, 4))
    a[:2, :2], a[2:, 2:] = blocks[0][0], blocks[1][0]
    b = np.concatenate([blocks[0][1], blocks[1][1]])[:, None]
    return BenderSections(
        a=a,
        b=b,
        c_mean=np.array([[0.5, 0.0, 0.5, 0.0]]),
        c_delta=np.array([[0.5, 0.0, -0.5, 0.0]]),
        f_res_hz=(m.f_x_hz, m.f_y_hz),
    )


def dq_plant_matrices(
    params: PadParams, omega_e_rad_s: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of :func:`dq_plant` as numpy arrays (D = 0)."""
    sec = bender_sections(params)
    rc = rigid_coefficients(params)
    m = params.motor
    omega0_rad_s = omega_e_rad_s / m.gear_ratio
    dfn_dvd, dfn_domega = eq.normal_force_sensitivities(
        omega0_rad_s, m.gear_ratio, m.orbit_radius_m, m.total_mass_kg, m.force_factor_n_per_v
    )
    n = 10
    a = np.zeros((n, n))
    a[0:4, 0:4] = sec.a
    a[4:8, 4:8] = sec.a
    a[0:4, 4:8] = omega_e_rad_s * np.eye(4)  # frame rotation: s → s + jω_e
    a[4:8, 0:4] = -omega_e_rad_s * np.eye(4)
    j, bdamp, g = rc.inertia_kgm2, rc.damping_nms, rc.torque_constant_nm_per_v
    a[8, 4:8] = g * sec.c_mean[0] / j  # torque from the filtered q voltage (13b)
    a[8, 8] = -bdamp / j
    a[9, 8] = 1.0
    b = np.zeros((n, 3))
    b[0:4, 0:1] = sec.b
    b[4:8, 1:2] = sec.b
    b[8, 2] = 1.0 / j
    c = np.zeros((3, n))
    c[0, 0:4] = float(dfn_dvd) * sec.c_mean[0]  # (13a) linearised
    c[0, 8] = float(dfn_domega)
    c[1, 8] = 1.0
    c[2, 9] = 1.0
    return a, b, c


STATES = (
    *(f"{ax}_{s}" for ax in ("d", "q") for s in ("x", "xdot", "y", "ydot")),
    "omega",
    "theta",
)


def dq_plant(params: PadParams, omega_e_rad_s: float = 0.0) -> control.StateSpace:
    """The continuous linear plant in the dq frame at electric speed ``omega_e_rad_s``.

    Parameters
    ----------
    params
        Parameter set.
    omega_e_rad_s
        Electric angular speed ω_e = k Ω0 of the operating point (rad/s).

    Returns
    -------
    control.StateSpace
        10 states (x and y sections for d and q, Ω, θ); inputs ``v_d, v_q, t_load``;
        outputs ``f_n, omega, theta`` (small-signal deviations from the operating point).
    """
    import control

    a, b, c = dq_plant_matrices(params, omega_e_rad_s)
    return control.ss(
        a,
        b,
        c,
        np.zeros((3, 3)),
        inputs=list(INPUTS),
        outputs=list(OUTPUTS),
        states=list(STATES),
        name=_name("pad_dq", omega_e_rad_s),
    )


@dataclass(frozen=True)
class SampledPlant:
    """The sampled plant as numpy arrays: ``x⁺ = A x + B u``, ``y = C x``.

    Inputs ``v_d, v_q, t_load``; outputs ``f_n, omega, theta``; the last 2d
    states are the delay registers of v_d and v_q.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    ts_s: float
    delay_samples: int
    omega_e_rad_s: float

    def to_control(self) -> control.StateSpace:
        """The same system as a python-control StateSpace with named signals."""
        import control

        d = self.delay_samples
        delay_states = [f"{v}_delay{i + 1}" for v in ("v_d", "v_q") for i in range(d)]
        return control.ss(
            self.a,
            self.b,
            self.c,
            np.zeros((3, 3)),
            self.ts_s,
            inputs=list(INPUTS),
            outputs=list(OUTPUTS),
            states=[*STATES, *delay_states],
            name=_name("pad_dq_sampled", self.omega_e_rad_s),
        )


def zoh(a: np.ndarray, b: np.ndarray, ts_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: expm([[A, B], [0, 0]] T_s) (as ``c2d 'zoh'``)."""
    n, m = b.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = a, b
    e = scipy.linalg.expm(blk * ts_s)
    return e[:n, :n], e[:n, n:]


def sampled_plant_matrices(
    params: PadParams,
    omega_e_rad_s: float = 0.0,
    ts_s: float | None = None,
    delay_samples: int | None = None,
) -> SampledPlant:
    """ZOH-discretised dq plant with the computation delay z^(−d) on v_d and v_q (numpy)."""
    ts_s = params.drive.sample_time_s if ts_s is None else float(ts_s)
    d = params.drive.delay_samples if delay_samples is None else int(delay_samples)
    ac, bc, cd = dq_plant_matrices(params, omega_e_rad_s)
    ad, bd = zoh(ac, bc, ts_s)
    n = ad.shape[0]
    a = np.zeros((n + 2 * d, n + 2 * d))
    b = np.zeros((n + 2 * d, 3))
    a[:n, :n] = ad
    b[:n, 2] = bd[:, 2]  # the load torque is not delayed
    for k, col in enumerate((0, 1)):  # a shift register of d samples per voltage
        if d == 0:
            b[:n, col] = bd[:, col]
            continue
        idx = [n + k * d + i for i in range(d)]
        b[idx[0], col] = 1.0
        for i in range(1, d):
            a[idx[i], idx[i - 1]] = 1.0
        a[:n, idx[-1]] = bd[:, col]
    c = np.zeros((3, n + 2 * d))
    c[:, :n] = cd
    return SampledPlant(a, b, c, ts_s, d, float(omega_e_rad_s))


def sampled_plant(
    params: PadParams,
    omega_e_rad_s: float = 0.0,
    ts_s: float | None = None,
    delay_samples: int | None = None,
) -> control.StateSpace:
    """ZOH-discretised dq plant with the computation delay z^(−d) on v_d and v_q.

    Parameters
    ----------
    params
        Parameter set (``drive.sample_time_s`` and ``drive.delay_samples`` by default).
    omega_e_rad_s
        Electric speed of the operating point (rad/s).
    ts_s, delay_samples
        Override the sample time and the delay.

    Returns
    -------
    control.StateSpace
        Discrete (dt = T_s) with the same named inputs and outputs as :func:`dq_plant`;
        the last 2d states hold the delayed voltages. Equal to
        ``c2d(dq_plant(...), T_s, 'zoh')`` with the delay appended.
    """
    return sampled_plant_matrices(params, omega_e_rad_s, ts_s, delay_samples).to_control()


def ss_frequency_response(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    d: float,
    w_rad_s: np.ndarray,
    ts_s: float | None = None,
) -> np.ndarray:
    """SISO frequency response ``c (xI − a)⁻¹ b + d`` with numpy, vectorised over ``w``.

    ``x = exp(jωT_s)`` for a discrete system (``ts_s`` given), ``x = jω`` otherwise.
    """
    w = np.asarray(w_rad_s, dtype=float)
    x = np.exp(1j * w * ts_s) if ts_s is not None else 1j * w
    n = a.shape[0]
    b, c = np.asarray(b, float).reshape(n), np.asarray(c, float).reshape(n)
    lam, vec = np.linalg.eig(a)
    if np.linalg.cond(vec) < 1e8:  # modal form: Σ r_i / (x − λ_i)
        residues = (c @ vec) * np.linalg.solve(vec, b)
        return (residues[None, :] / (x[:, None] - lam[None, :])).sum(axis=1) + d
    m = x[:, None, None] * np.eye(n) - a[None, :, :]
    rhs = np.broadcast_to(b.reshape(n, 1), (w.size, n, 1))
    return np.linalg.solve(m, rhs)[:, :, 0] @ c + d


def loop_factor(controller: SpeedController) -> tuple[np.ndarray, np.ndarray]:
    """``K(z) = C(z) · (1 − z⁻¹)/T_s`` as (num, den) in z, the common root z = 1 cancelled.

    C(z) has its integrator pole at z = 1 and the backward difference its zero
    there; common roots at z = 0 are cancelled too, so for the integral
    controller K(z) = Ki exactly.
    """
    c_num, c_den = controller.error_to_vq()
    num = np.polymul(c_num, [1.0, -1.0])
    den = np.polymul(c_den, [controller.ts_s, 0.0])
    qn, rn = np.polydiv(num, [1.0, -1.0])
    qd, rd = np.polydiv(den, [1.0, -1.0])
    if np.allclose(rn, 0.0, atol=1e-12 * np.abs(num).max()) and np.allclose(
        rd, 0.0, atol=1e-12 * np.abs(den).max()
    ):
        num, den = qn, qd
    num, den = np.trim_zeros(np.atleast_1d(num), "f"), np.trim_zeros(np.atleast_1d(den), "f")
    while num.size > 1 and den.size > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]  # a common root at z = 0
    return num / den[0], den / den[0]


def _tf2ss(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Controllable canonical form of a proper SISO (num, den), den monic."""
    n = den.size - 1
    num = np.concatenate([np.zeros(den.size - num.size), num])
    d = num[0]
    r = num[1:] - d * den[1:]
    a = np.zeros((n, n))
    if n:
        a[0, :] = -den[1:]
        a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    if n:
        b[0, 0] = 1.0
    return a, b, r.reshape(1, n), float(d)


@dataclass(frozen=True)
class DiscreteLoop:
    """The sampled speed loop at one operating speed.

    ``L(z) = K(z) · P_θ(z)`` with ``K = C(z)(1 − z⁻¹)/T_s`` (:func:`loop_factor`) and
    ``P_θ`` the sampled plant from v_q to θ, delay included. Negative feedback:
    ``V_q = C(z)·(Ω_ref − Ω_meas)``.

    Attributes
    ----------
    plant
        The sampled plant (:func:`sampled_plant_matrices`).
    controller
        The speed controller whose gains close the loop.
    """

    plant: SampledPlant
    controller: SpeedController

    @property
    def ts_s(self) -> float:
        """Sample time T_s."""
        return self.plant.ts_s

    @property
    def delay_samples(self) -> int:
        """The computation delay d."""
        return self.plant.delay_samples

    @property
    def omega_e_rad_s(self) -> float:
        """Electric speed of the operating point."""
        return self.plant.omega_e_rad_s

    def _theta_path(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.plant
        return p.a, p.b[:, 1], p.c[2, :]

    @cached_property
    def _modal(self) -> tuple[np.ndarray, np.ndarray]:
        """Poles λ_i and residues r_i of the undelayed v_q → θ path: Σ r_i / (z − λ_i)."""
        a, b, c = self._theta_path()
        d = self.delay_samples
        n = a.shape[0] - 2 * d
        a0, c0 = a[:n, :n], c[:n]
        b0 = a[:n, n + 2 * d - 1] if d else b[:n]  # the last delay state feeds the plant
        lam, vec = np.linalg.eig(a0)
        if np.linalg.cond(vec) > 1e8:  # (nearly) defective: no modal form
            return np.empty(0), np.empty(0)
        residues = (c0 @ vec) * np.linalg.solve(vec, b0)
        return lam, residues

    @cached_property
    def _factor(self) -> tuple[np.ndarray, np.ndarray]:
        return loop_factor(self.controller)

    def plant_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """P_θ(e^{jωT_s}): v_q → θ (rad/V), delay included."""
        w = np.asarray(w_rad_s, dtype=float)
        lam, res = self._modal
        if lam.size == 0:
            a, b, c = self._theta_path()
            return ss_frequency_response(a, b, c, 0.0, w, self.ts_s)
        z = np.exp(1j * w * self.ts_s)
        return (res[None, :] / (z[:, None] - lam[None, :])).sum(axis=1) * z ** (
            -self.delay_samples
        )

    def factor_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """K(e^{jωT_s}) of :func:`loop_factor`."""
        num, den = self._factor
        z = np.exp(1j * np.asarray(w_rad_s) * self.ts_s)
        return np.polyval(num, z) / np.polyval(den, z)

    def response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """Open loop L(e^{jωT_s})."""
        return self.factor_response(w_rad_s) * self.plant_response(w_rad_s)

    def closed_loop_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """State-space (A, B, C, D) of the closed loop Ω_ref → [Ω, V_q].

        The state is the plant's (delay included) followed by K(z)'s. With
        e = Ω_ref − Ω_meas and ``Ω_meas = (1 − z⁻¹)θ/T_s``, the loop on θ is
        closed through K(z) and the reference enters through C(z)·Ω_ref
        = K(z)·θ_ref; equivalently V_q = K(z)(θ_ref − θ) with
        θ_ref = T_s/(1 − z⁻¹) Ω_ref (the reference integrated as counts).
        """
        ap, bp, cp = self._theta_path()
        num, den = self._factor
        ak, bk, ck, dk = _tf2ss(num, den)
        ts = self.ts_s
        # reference integrator θ_ref[n] = θ_ref[n-1] + T_s Ω_ref[n] (backward Euler):
        # a state r[n] = θ_ref[n-1], θ_ref[n] = r[n] + T_s Ω_ref[n]
        n_p, n_k = ap.shape[0], ak.shape[0]
        n = n_p + n_k + 1
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        c = np.zeros((2, n))
        dd = np.zeros((2, 1))
        ip, ik, ir = slice(0, n_p), slice(n_p, n_p + n_k), n_p + n_k
        # K input e_θ = θ_ref − θ = r + T_s Ω_ref − cp x
        # u = ck xk + dk e_θ
        a[ip, ip] = ap - dk * np.outer(bp, cp)
        a[ip, ik] = np.outer(bp, ck)
        a[ip, ir] = dk * bp
        b[ip, 0] = dk * bp * ts
        a[ik, ip] = -np.outer(bk[:, 0], cp)
        a[ik, ik] = ak
        a[ik, ir] = bk[:, 0]
        b[ik, 0] = bk[:, 0] * ts
        a[ir, ir] = 1.0
        b[ir, 0] = ts
        c[0, ip] = self.plant.c[1, :]
        c[1, ip] = -dk * cp
        c[1, ik] = ck[0]
        c[1, ir] = dk
        dd[1, 0] = dk * ts
        return a, b, c, dd

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the closed speed loop (the reference integrator's z = 1 excluded)."""
        ap, bp, cp = self._theta_path()
        num, den = self._factor
        ak, bk, ck, dk = _tf2ss(num, den)
        n_p, n_k = ap.shape[0], ak.shape[0]
        a = np.zeros((n_p + n_k, n_p + n_k))
        a[:n_p, :n_p] = ap - dk * np.outer(bp, cp)
        a[:n_p, n_p:] = np.outer(bp, ck)
        a[n_p:, :n_p] = -np.outer(bk[:, 0], cp)
        a[n_p:, n_p:] = ak
        return np.linalg.eigvals(a)


def asymmetry_response(params: PadParams, w_rad_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stationary-frame responses (ḡ(jω), Δg(jω)) of the mean and asymmetric sections."""
    sec = bender_sections(params)  # the one definition of the sections
    return (
        ss_frequency_response(sec.a, sec.b, sec.c_mean, 0.0, w_rad_s),
        ss_frequency_response(sec.a, sec.b, sec.c_delta, 0.0, w_rad_s),
    )


def rigid_theta_response(
    params: PadParams, w_rad_s: np.ndarray, ts_s: float | None = None
) -> np.ndarray:
    """Sampled rigid path v_q → θ without the bender sections, delay included.

    ``c2d(G / (s (J s + B)), T_s, 'zoh') · z^(−d)``; used to bound the effect
    of the bender asymmetry on the loop (the sections' input is where Δg acts).
    """
    rc = rigid_coefficients(params)
    ts_s = params.drive.sample_time_s if ts_s is None else float(ts_s)
    a = np.array([[-rc.damping_nms / rc.inertia_kgm2, 0.0], [1.0, 0.0]])
    b = np.array([[rc.torque_constant_nm_per_v / rc.inertia_kgm2], [0.0]])
    ad, bd = zoh(a, b, ts_s)
    z_delay = np.exp(-1j * np.asarray(w_rad_s) * ts_s * params.drive.delay_samples)
    return ss_frequency_response(ad, bd, np.array([0.0, 1.0]), 0.0, w_rad_s, ts_s) * z_delay
