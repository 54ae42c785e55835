"""The engaged plant sampled as the drive samples it: the period map, linearised.

One concept in one module (about 400 lines, half of them docstrings): the period map,
its periodic orbit and its Jacobian share the same private state layout.

The amplifiers hold the
stationary-frame voltage ``R(α̂_n)(V_d, V_q)`` for a whole period while the
rotor turns ω_e T_s: in the rotor frame the applied vector rotates backwards by
``ψ(t) = α̂_n − kθ(t)`` over the hold, which (i) scales the mean torque by about
sinc(ω_e T_s/2), (ii) adds a speed-dependent damping ``∝ G V_q k``, and (iii)
couples V_d into the torque through any error of the predicted angle (a
synchronous stiffness ``G V_d k``). None of this is a time-invariant
continuous system, but the period map is time-invariant in the rotating
frame. It is computed *numerically from the generated equations*
(:func:`pad_design._equations.dq_to_xy`, ``xy_to_dq``, ``shaft_acceleration_dq``,
``normal_force_dq``, the functions the simulator's rigid model compiles): one
period of the nonlinear sampled-data system — encoder angle θ_n, the
controller's predicted angle ``α̂_n = kθ_n + k(d + ½)(θ_n − θ_{n−1})``, the
delay of d periods, the hold (or ``drive.output_updates`` shorter holds, each
turned on by the measured angle increment), RK4 over the period — linearised by complex-step
differentiation (exact to rounding: every generated function is analytic)
about its periodic orbit at ω_e, the load and the set V_d.

Coulomb friction enters the operating point (the steady V_q) but not the slope:
its smoothed tanh has no physical small-signal value.

Inputs ``v_d, v_q`` (V, the controller's commands), ``t_load`` (N·m); outputs
``f_n`` (N, the mean over the period that follows the sample, as the simulator
records it), ``omega`` (rad/s) and ``theta`` (rad) at the samples. The continuous
plant it reduces to at standstill without V_d is :func:`pad_design.plant.dq_plant`;
the loop closed around it is :class:`pad_design.loop.DiscreteLoop`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pad_design import _equations as eq
from pad_design.errors import InfeasibleError
from pad_design.lti import ss_frequency_response
from pad_design.model import rigid_coefficients
from pad_design.params import PadParams
from pad_design.plant import INPUTS, OUTPUTS, system_name

if TYPE_CHECKING:  # python-control imports matplotlib: only when a system is asked for
    import control

__all__ = [
    "HOLD_SUBSTEPS",
    "OperatingPoint",
    "SampledPlant",
    "operating_point",
    "sampled_plant",
    "sampled_plant_matrices",
]

#: RK4 steps per period in the period map (the fastest engaged dynamics, the
#: synchronous stiffness √(G V_d k / J) ≈ 1.5e3 rad/s, is resolved with h·λ < 0.05)
HOLD_SUBSTEPS = 16


@dataclass(frozen=True)
class OperatingPoint:
    """The periodic orbit the sampled plant is linearised about.

    Attributes
    ----------
    omega_e_rad_s
        Mean electric speed ω_e (rad/s).
    vd_v
        Commanded V_d (V).
    vq_v
        Commanded V_q that holds the mean speed against the load and the
        losses (V), the hold's sinc and damping included.
    load_torque_nm
        Constant load torque on the shaft (N·m, positive drives it forward).
    omega_sample_rad_s
        Shaft speed at the sample instants (differs from the mean by the
        ripple within a period).
    """

    omega_e_rad_s: float
    vd_v: float
    vq_v: float
    load_torque_nm: float
    omega_sample_rad_s: float


class _PeriodMap:
    """One control period of the engaged sampled-data system, vectorised over columns.

    The state at sample n is ``(θ_n, Ω_n, θ_{n−1}, (V_d, V_q, α̂) of the d queued
    commands)``; the inputs are the new command ``(V_d, V_q)`` and the load torque.
    """

    def __init__(self, params: PadParams, ts_s: float, delay_samples: int) -> None:
        m, d = params.motor, params.drive
        self.k = float(m.gear_ratio)
        self.rho = m.orbit_radius_m
        self.m_t = m.total_mass_kg
        self.j_r = m.shaft_inertia_kgm2 + params.load.total_inertia_kgm2
        self.k_s = m.stiffness_mean_n_per_m  # the asymmetry is bounded separately
        self.n = m.force_factor_n_per_v
        self.d_ring = m.damping_mean_ns_per_m
        self.b_visc = m.viscous_nms
        self.coulomb = m.coulomb_nm
        self.ts = float(ts_s)
        self.delay = int(delay_samples)
        self.advance = (self.delay + 0.5) if d.angle_compensation else 0.0
        self.compensation = bool(d.angle_compensation)
        #: output updates per period; with more than one, each register also keeps the
        #: measured angle increment k(θ_n − θ_{n−1}) that turns the vector between updates
        self.updates = int(d.output_updates)
        self.width = 3 if self.updates == 1 else 4

    def n_state(self) -> int:
        return 3 + self.width * self.delay

    def accel(self, theta, omega, v_x, v_y, t_ext):
        v_d, v_q = eq.xy_to_dq(v_x, v_y, self.k * theta)
        return eq.shaft_acceleration_dq(
            omega,
            theta,
            v_d,
            v_q,
            t_ext - self.b_visc * omega,
            self.k,
            self.rho,
            self.m_t,
            self.j_r,
            self.k_s,
            self.k_s,
            self.n,
            self.d_ring,
        )

    def normal_force(self, theta, omega, v_x, v_y):
        v_d, v_q = eq.xy_to_dq(v_x, v_y, self.k * theta)
        return eq.normal_force_dq(
            omega, theta, v_d, v_q, self.k, self.rho, self.m_t, self.k_s, self.k_s, self.n
        )

    def __call__(self, z: np.ndarray, u: np.ndarray, coulomb_nm: float):
        """Absolute state ``z`` (n_state, cols) and inputs ``u`` (3, cols) → (z⁺, y)."""
        theta, omega, theta_prev = z[0], z[1], z[2]
        step = self.k * (theta - theta_prev) if self.compensation else 0.0 * theta
        alpha_cmd = self.k * theta + self.advance * self.k * (theta - theta_prev)
        w = self.width
        queue = [(u[0], u[1], alpha_cmd, step)]
        queue += [
            (z[3 + w * i], z[4 + w * i], z[5 + w * i], z[6 + w * i] if w == 4 else step)
            for i in range(self.delay)
        ]
        vd_app, vq_app, alpha_app, step_app = queue[self.delay]
        t_ext = u[2] - coulomb_nm
        m = self.updates
        n_sub = max(2, HOLD_SUBSTEPS // m)
        h = self.ts / (m * n_sub)
        th, om = theta.copy(), omega.copy()
        f_n_sum = 0.0
        for j in range(m):
            # update j sits at the middle of its share of the hold
            alpha_j = alpha_app + step_app * ((j + 0.5) / m - 0.5)
            v_x, v_y = eq.dq_to_xy(vd_app, vq_app, alpha_j)
            th, om, f_n_j = self._hold(th, om, v_x, v_y, t_ext, h, n_sub)
            f_n_sum = f_n_sum + f_n_j
        y = np.stack([f_n_sum / (m * n_sub), omega, theta])
        rows = [th, om, theta]
        for vd_q, vq_q, al_q, st_q in queue[: self.delay]:
            rows += [vd_q, vq_q, al_q] + ([st_q] if w == 4 else [])
        return np.stack(rows), y

    def _hold(self, th, om, v_x, v_y, t_ext, h, n_sub):
        """RK4 over one held voltage; returns (θ, Ω, trapezoid sum of F_N over the steps)."""
        f_n_sum = 0.5 * self.normal_force(th, om, v_x, v_y)
        for i in range(n_sub):
            a1 = self.accel(th, om, v_x, v_y, t_ext)
            a2 = self.accel(th + 0.5 * h * om, om + 0.5 * h * a1, v_x, v_y, t_ext)
            o2 = om + 0.5 * h * a1
            a3 = self.accel(th + 0.5 * h * o2, om + 0.5 * h * a2, v_x, v_y, t_ext)
            o3 = om + 0.5 * h * a2
            a4 = self.accel(th + h * o3, om + h * a3, v_x, v_y, t_ext)
            o4 = om + h * a3
            th = th + (h / 6.0) * (om + 2 * o2 + 2 * o3 + o4)
            om = om + (h / 6.0) * (a1 + 2 * a2 + 2 * a3 + a4)
            f_n = self.normal_force(th, om, v_x, v_y)
            f_n_sum = f_n_sum + (0.5 * f_n if i == n_sub - 1 else f_n)
        return th, om, f_n_sum

    def nominal(self, op: OperatingPoint, n: int) -> np.ndarray:
        """The absolute state of the periodic orbit at sample n (θ_0 = 0)."""
        omega0 = op.omega_e_rad_s / self.k
        step = omega0 * self.ts
        rows = [n * step, op.omega_sample_rad_s, (n - 1) * step]
        for i in range(self.delay):
            m = n - 1 - i  # the sample the queued command was computed at
            rows += [op.vd_v, op.vq_v, self.k * (m * step + self.advance * step)]
            if self.width == 4:
                rows.append(self.k * step if self.compensation else 0.0)
        return np.array(rows)


def _coulomb_torque(params: PadParams, omega_e_rad_s: float) -> float:
    return params.motor.coulomb_nm * float(np.sign(omega_e_rad_s))


def operating_point(
    params: PadParams,
    omega_e_rad_s: float,
    vd_v: float | None = None,
    load_torque_nm: float | None = None,
    ts_s: float | None = None,
    delay_samples: int | None = None,
) -> OperatingPoint:
    """The periodic orbit of the engaged sampled drive at mean electric speed ω_e.

    Solves for the commanded V_q and the sample-instant speed such that one
    period advances θ by exactly Ω0 T_s and returns the same speed (Newton on
    the period map of :mod:`pad_design.plant`).

    Parameters
    ----------
    params
        Parameter set.
    omega_e_rad_s
        Mean electric speed (rad/s).
    vd_v
        Commanded V_d (default ``params.drive.vd_setpoint_v``).
    load_torque_nm
        Constant load torque (default ``params.load.torque_nm``).
    ts_s, delay_samples
        Override the sample time and the delay.
    """
    ts = params.drive.sample_time_s if ts_s is None else float(ts_s)
    delay = params.drive.delay_samples if delay_samples is None else int(delay_samples)
    vd = params.drive.vd_setpoint_v if vd_v is None else float(vd_v)
    t_load = params.load.torque_nm if load_torque_nm is None else float(load_torque_nm)
    pm = _PeriodMap(params, ts, delay)
    rc = rigid_coefficients(params)
    coulomb = _coulomb_torque(params, omega_e_rad_s)
    omega0 = omega_e_rad_s / pm.k
    guess_vq = (rc.damping_nms * omega0 + coulomb - t_load) / rc.torque_constant_nm_per_v
    x = np.array([guess_vq, omega0])  # unknowns (V_q, Ω_sample)

    def residual(cols: np.ndarray) -> np.ndarray:
        ops = [OperatingPoint(omega_e_rad_s, vd, c[0], t_load, c[1]) for c in cols.T]
        z = np.stack([pm.nominal(op, 0) for op in ops], axis=1)
        u = np.array([[vd] * len(ops), cols[0], [t_load] * len(ops)])
        z1, _ = pm(z, u, coulomb)
        target = np.stack([pm.nominal(op, 1) for op in ops], axis=1)
        return np.stack([z1[0] - target[0], z1[1] - target[1]])

    scale = np.array([1e-3, 1e-4])
    for _ in range(6):
        cols = np.column_stack([x, x + np.array([scale[0], 0]), x + np.array([0, scale[1]])])
        r = residual(cols)
        jac = (r[:, 1:] - r[:, :1]) / scale
        try:
            dx = np.linalg.solve(jac, -r[:, 0])
        except np.linalg.LinAlgError:  # V_q has no effect on the orbit (e.g. N ≈ 0)
            dx = np.full(2, np.nan)
        x = x + dx
        if not np.all(np.isfinite(x)):
            break
        if abs(dx[0]) < 1e-10 * max(1.0, abs(x[0])) and abs(dx[1]) < 1e-12 * max(1.0, abs(x[1])):
            break
    if not np.all(np.isfinite(x)):
        raise InfeasibleError(
            f"no steady orbit at {omega_e_rad_s / (2 * math.pi):g} Hz electric "
            f"with V_d = {vd:g} V and load {t_load:g} N·m"
        )
    return OperatingPoint(float(omega_e_rad_s), vd, float(x[0]), t_load, float(x[1]))


@dataclass(frozen=True)
class SampledPlant:
    """The sampled engaged plant as numpy arrays: ``x⁺ = A x + B u``, ``y = C x + D u``.

    Inputs ``v_d, v_q, t_load``; outputs ``f_n, omega, theta``; states
    ``theta, omega, theta_prev`` and, per queued command, ``v_d, v_q, alpha``
    (deviations from the periodic orbit ``operating``).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    ts_s: float
    delay_samples: int
    operating: OperatingPoint

    @property
    def omega_e_rad_s(self) -> float:
        """Mean electric speed of the operating point."""
        return self.operating.omega_e_rad_s

    @property
    def state_names(self) -> list[str]:
        """Names of the states, in order."""
        names = ["theta", "omega", "theta_prev"]
        width = (self.a.shape[0] - 3) // self.delay_samples if self.delay_samples else 3
        kinds = ("v_d", "v_q", "alpha", "alpha_step")[:width]
        for i in range(self.delay_samples):
            names += [f"{v}_delay{i + 1}" for v in kinds]
        return names

    def to_control(self) -> control.StateSpace:
        """The same system as a python-control StateSpace with named signals."""
        import control

        return control.ss(
            self.a,
            self.b,
            self.c,
            self.d,
            self.ts_s,
            inputs=list(INPUTS),
            outputs=list(OUTPUTS),
            states=self.state_names,
            name=system_name("pad_dq_sampled", self.omega_e_rad_s),
        )

    def response(self, output: str, input: str, w_rad_s: np.ndarray) -> np.ndarray:
        """Frequency response of one channel at z = exp(jωT_s)."""
        i, o = INPUTS.index(input), OUTPUTS.index(output)
        return ss_frequency_response(
            self.a, self.b[:, i], self.c[o], self.d[o, i], w_rad_s, self.ts_s
        )


#: complex-step size: derivatives exact to rounding (no subtraction), any small h works
_COMPLEX_STEP = 1e-30


def sampled_plant_matrices(
    params: PadParams,
    omega_e_rad_s: float = 0.0,
    ts_s: float | None = None,
    delay_samples: int | None = None,
    *,
    vd_v: float | None = None,
    load_torque_nm: float | None = None,
) -> SampledPlant:
    """The engaged plant sampled as the drive samples it, linearised at ω_e (numpy).

    Parameters
    ----------
    params
        Parameter set (``drive.sample_time_s``, ``delay_samples``,
        ``angle_compensation``, ``vd_setpoint_v`` and ``load.torque_nm`` by default).
    omega_e_rad_s
        Mean electric speed of the operating point (rad/s).
    ts_s, delay_samples
        Override the sample time and the delay.
    vd_v, load_torque_nm
        Override the V_d set-point and the constant load of the operating point.

    Returns
    -------
    SampledPlant
        The period map's Jacobian (see the module docstring).
    """
    ts = params.drive.sample_time_s if ts_s is None else float(ts_s)
    delay = params.drive.delay_samples if delay_samples is None else int(delay_samples)
    op = operating_point(params, omega_e_rad_s, vd_v, load_torque_nm, ts, delay)
    pm = _PeriodMap(params, ts, delay)
    coulomb = _coulomb_torque(params, omega_e_rad_s)
    z0 = pm.nominal(op, 0)
    u0 = np.array([op.vd_v, op.vq_v, op.load_torque_nm])
    nz = z0.size
    # complex-step Jacobian of the period map: one column per state and input
    pert = 1j * _COMPLEX_STEP * np.eye(nz + 3)
    zp, y = pm(z0[:, None] + pert[:nz], u0[:, None] + pert[nz:], coulomb)
    jz, jy = zp.imag / _COMPLEX_STEP, y.imag / _COMPLEX_STEP
    return SampledPlant(
        a=jz[:, :nz],
        b=jz[:, nz:],
        c=jy[:, :nz],
        d=jy[:, nz:],
        ts_s=ts,
        delay_samples=delay,
        operating=op,
    )


def sampled_plant(
    params: PadParams,
    omega_e_rad_s: float = 0.0,
    ts_s: float | None = None,
    delay_samples: int | None = None,
) -> control.StateSpace:
    """The sampled engaged plant as a python-control system (dt = T_s).

    Parameters
    ----------
    params
        Parameter set.
    omega_e_rad_s
        Mean electric speed of the operating point (rad/s).
    ts_s, delay_samples
        Override the sample time and the delay.

    Returns
    -------
    control.StateSpace
        Discrete, with the named inputs and outputs of :func:`~pad_design.plant.dq_plant` and the
        states of :attr:`SampledPlant.state_names`. At standstill with V_d = 0
        its v_q → θ path is ``c2d(dq_plant, T_s, 'zoh')`` times z^(−d).
    """
    return sampled_plant_matrices(params, omega_e_rad_s, ts_s, delay_samples).to_control()
