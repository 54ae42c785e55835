"""The nonlinear PAD model: a free ring on the bender springs, a unilateral contact
and a skipping gear mesh with the shaft, the shaft with its load.

State rows (arrays laid out ``(state, batch)``)::

    0 u_x, 1 u_y        ring (crown) displacement, m
    2 u̇_x, 3 u̇_y        ring velocity, m/s
    4 θ, 5 Ω            shaft angle (rad) and speed (rad/s)
    6 W_el, 7 W_load, 8 W_diss   (only with ``track_energy``) work integrals, J

Physics that is *derived* comes from :mod:`pad_design._equations` only: the ring
accelerations are ``ring_acceleration`` (Lagrangian (3) in Cartesian form, under
external contact forces). The only new physics here is the contact and the mesh:

* **contact** (radial, unilateral penalty): with the penetration ``δ = r − ρ``
  (``r = |u|``), ``F_N = max(k_c δ + c_c δ̇, 0)`` while ``δ > 0``, else 0. It acts
  on the ring along ``−u/r`` and passes through the shaft axis (no torque).
* **mesh** (tangential penalty on the wrapped electric angle error
  ``e = wrap(atan2(u_y, u_x) − kθ)`` in (−π, π]): a torque about the ring's orbit
  centre ``τ = −ρ²(k_m e + c_m ė)``, limited to ``|τ| ≤ μ ρ F_N``. The limit is
  the two-flank wedge: with flank (pressure) angle β, flank forces that can only
  push give ``|F_t| ≤ F_N cot β``, ``μ = cot β``. The ring feels ``τ/r`` along
  the tangent; the shaft feels ``−k τ`` (virtual work of ``U(φ − kθ)``: the
  mesh does no net work apart from its damper). When contact is lost
  (``F_N = 0``) the mesh carries nothing and teeth skip; ``e`` wraps by 2π per
  tooth (1/178 rev) and the mesh re-engages on the next tooth.

These equations are evaluated by the compiled kernel
(:mod:`pad_design.simulation.kernel`), the one implementation; the classes here
hold the parameters, build the kernel's arrays and offer a numpy API
(``rhs`` for reference integrators, ``contact_forces``, ``stored_energy``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from pad_design.errors import InputError
from pad_design.model import load_torque, normal_force_dq
from pad_design.params import Load, PadParams

__all__ = ["ContactModel", "LoadTorqueFn", "PadModel", "RigidModel", "wrap_angle"]

#: a user load: ``torque_nm = fn(t_s, theta_rad, omega_rad_s)`` (arrays of shape (batch,))
LoadTorqueFn = Callable[[float, np.ndarray, np.ndarray], np.ndarray]

N_STATE = 6
N_STATE_ENERGY = 9


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wrap angles to (−π, π]."""
    return math.pi - np.mod(math.pi - x, 2.0 * math.pi)


@dataclass(frozen=True)
class ContactModel:
    """Parameters of the contact and mesh penalties (not in the paper; documented choices).

    The stiffnesses are given as natural frequencies so that the stiffness that
    RK4 must resolve is explicit: ``ω h`` must stay well below 2.8 (RK4's
    stability limit on the imaginary axis); at the default 25 µs substep
    ``2π·10 kHz·h = 1.57``.

    Parameters
    ----------
    contact_frequency_hz
        Radial natural frequency of the ring on the contact penalty plus the
        bender springs: ``k_c = M_T (2π f)² − K_s``.
    contact_damping_ratio
        Damping ratio of that radial mode (contact damper ``c_c``).
    mesh_frequency_hz
        Natural frequency of the ring's tangential motion against the shaft
        through the mesh penalty (ring and shaft inertias in series).
    mesh_damping_ratio
        Damping ratio of that mode (mesh damper ``c_m``).
    flank_angle_deg
        Flank angle β of the two-flank wedge: the mesh carries at most
        ``F_N cot β`` tangentially. The default 1.5° (cot β = 38) is chosen so
        that the wedge limit binds only close to contact loss: a 20° involute
        flank would cap V_d = 10 V at ~2 mN·m, contradicting the paper's
        closed-loop run at V_d = 10 V under the 14.7 mN·m lever (Fig. 8).
    coulomb_smoothing_rad_s
        Ω_s of the smoothed Coulomb friction ``T_c tanh(Ω/Ω_s)``; large enough
        that ``T_c/(Ω_s J) · h`` stays small for the integrator.
    enabled
        False removes the rotor (no contact, no mesh): the free ring of test (e).
    """

    contact_frequency_hz: float = 10000.0
    contact_damping_ratio: float = 0.5
    mesh_frequency_hz: float = 10000.0
    mesh_damping_ratio: float = 0.5
    flank_angle_deg: float = 1.5
    coulomb_smoothing_rad_s: float = 0.05
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("contact_frequency_hz", "mesh_frequency_hz", "coulomb_smoothing_rad_s"):
            if not getattr(self, name) > 0:
                raise InputError(f"ContactModel.{name} = {getattr(self, name)!r}; it must be > 0")
        if not 0.0 < self.flank_angle_deg < 90.0:
            raise InputError(
                f"ContactModel.flank_angle_deg = {self.flank_angle_deg!r}; allowed: 0 < β < 90"
            )

    @property
    def friction_ratio(self) -> float:
        """μ = cot β: the largest tangential-to-normal force ratio of the mesh."""
        return 1.0 / math.tan(math.radians(self.flank_angle_deg))


def _per_member(loads: Load | Sequence[Load], batch: int) -> list[Load]:
    if isinstance(loads, Load):
        return [loads] * batch
    loads = list(loads)
    if len(loads) != batch:
        raise InputError(f"{len(loads)} loads given for a batch of {batch}; give one or {batch}")
    return loads


def _kernel():
    """The compiled kernel (imported on first use: numba loads only for simulation)."""
    from pad_design.simulation import kernel

    return kernel


class PadModel:
    """The flexible-contact PAD model bound to parameters, contact model and loads.

    Parameters
    ----------
    params
        Motor parameters (``params.motor``) and the default load.
    batch
        Number of operating points integrated together.
    loads
        One :class:`~pad_design.params.Load` for all members or one per member;
        default ``params.load``.
    contact
        Contact and mesh penalties; default :class:`ContactModel`.
    torque_fn
        Optional user load torque ``fn(t, θ, Ω)`` added to the load models.
    track_energy
        Integrate the work of the drive, of the load and of all dissipation
        (state rows 6–8) for the energy balance.
    """

    kind = 0  # kernel.KIND_FLEX

    def __init__(
        self,
        params: PadParams,
        batch: int = 1,
        loads: Load | Sequence[Load] | None = None,
        contact: ContactModel | None = None,
        torque_fn: LoadTorqueFn | None = None,
        track_energy: bool = False,
    ) -> None:
        m = params.motor
        self.params = params
        self.batch = int(batch)
        self.contact = contact or ContactModel()
        self.torque_fn = torque_fn
        self.track_energy = track_energy
        self.n_state = N_STATE_ENERGY if track_energy else N_STATE
        self.k = float(m.gear_ratio)
        self.rho = m.orbit_radius_m
        self.m_t = m.total_mass_kg
        self.k_x, self.k_y = m.stiffness_x_n_per_m, m.stiffness_y_n_per_m
        self.d_x, self.d_y = m.damping_x_ns_per_m, m.damping_y_ns_per_m
        self.n = m.force_factor_n_per_v
        self.b_visc = m.viscous_nms
        self.t_coulomb = m.coulomb_nm
        members = _per_member(params.load if loads is None else loads, self.batch)
        self.loads = members
        # the members' loads as one Load-like record of (batch,) arrays, so that the one
        # load model pad_design.model.load_torque evaluates the whole batch at once
        self._load_arrays = SimpleNamespace(
            **{
                name: np.array([getattr(ld, name) for ld in members], float)
                for name in (
                    "torque_nm",
                    "lever_mass_kg",
                    "lever_length_m",
                    "lever_zero_angle_rad",
                )
            }
        )
        #: shaft inertia J_r + load (the ring's inertia is in the ring's own DOF)
        self.j_shaft = m.shaft_inertia_kgm2 + np.array([ld.total_inertia_kgm2 for ld in members])
        c = self.contact
        w_c = 2 * math.pi * c.contact_frequency_hz
        self.k_c = self.m_t * w_c**2 - m.stiffness_mean_n_per_m
        if self.k_c <= 0:
            raise InputError(
                f"ContactModel.contact_frequency_hz = {c.contact_frequency_hz:g} Hz "
                "must exceed the bender resonances"
            )
        self.c_c = 2 * c.contact_damping_ratio * self.m_t * w_c
        # tangential mode: ring (M_T ρ² about the centre) against the shaft (J/k²), in series
        j_ring = self.m_t * self.rho**2
        j_red = 1.0 / (1.0 / j_ring + self.k**2 / np.min(self.j_shaft))
        w_m = 2 * math.pi * c.mesh_frequency_hz
        self.k_m = float(j_red * w_m**2 / self.rho**2)  # N/m at the pitch point
        self.c_m = float(2 * c.mesh_damping_ratio * j_red * w_m / self.rho**2)
        self.mu = c.friction_ratio
        self._r_min = 1e-3 * self.rho
        #: the kernel's constants and per-member arrays
        self.p = self._constants()
        self.pm = self._member_array()

    # ---------------------------------------------------------------- state
    def initial_state(
        self,
        theta0_rad: np.ndarray | float = 0.0,
        omega0_rad_s: np.ndarray | float = 0.0,
        v_d0_v: np.ndarray | float = 0.0,
    ) -> np.ndarray:
        """Ring in mesh at α = kθ₀ and in radial equilibrium under ``v_d0_v``; shaft at θ₀, Ω₀.

        The penetration is the static one, ``δ₀ = max(F_N(V_d0), 0) / k_c`` with F_N of (13a)
        (the drive held V_d before t = 0); the rotor-removed ring starts at rest at 0.
        """
        x = np.zeros((self.n_state, self.batch))
        th = np.broadcast_to(np.asarray(theta0_rad, float), (self.batch,))
        # static contact force under V_d0 at standstill, from the derived (13a)
        f_n0 = np.maximum(normal_force_dq(self.params, 0.0, th, v_d0_v, 0.0), 0.0)
        r0 = self.rho + f_n0 / self.k_c if self.contact.enabled else 0.0
        x[0] = r0 * np.cos(self.k * th)
        x[1] = r0 * np.sin(self.k * th)
        x[4] = th
        x[5] = omega0_rad_s
        if self.contact.enabled:
            w = self.k * x[5]
            x[2] = -w * x[1]
            x[3] = w * x[0]
        return x

    # ---------------------------------------------------------------- kernel data
    def _constants(self) -> np.ndarray:
        """The constants array ``p`` of :mod:`pad_design.simulation.kernel`."""
        kn = _kernel()
        p = np.zeros(kn.P_COUNT)
        m = self.params.motor
        p[kn.P_K], p[kn.P_RHO], p[kn.P_M_T], p[kn.P_N] = self.k, self.rho, self.m_t, self.n
        p[kn.P_K_X], p[kn.P_K_Y], p[kn.P_D_X], p[kn.P_D_Y] = self.k_x, self.k_y, self.d_x, self.d_y
        p[kn.P_B_VISC], p[kn.P_T_COUL] = self.b_visc, self.t_coulomb
        p[kn.P_OMEGA_S] = self.contact.coulomb_smoothing_rad_s
        p[kn.P_K_C], p[kn.P_C_C], p[kn.P_K_M], p[kn.P_C_M] = self.k_c, self.c_c, self.k_m, self.c_m
        p[kn.P_MU], p[kn.P_R_MIN] = self.mu, self._r_min
        p[kn.P_ENABLED] = 1.0 if self.contact.enabled else 0.0
        p[kn.P_D_MEAN] = m.damping_mean_ns_per_m
        return p

    def _member_array(self) -> np.ndarray:
        """The per-member array ``pm`` of :mod:`pad_design.simulation.kernel`."""
        kn = _kernel()
        pm = np.zeros((kn.M_COUNT, self.batch))
        la = self._load_arrays
        pm[kn.M_J_SHAFT] = self.j_shaft
        pm[kn.M_TORQUE] = la.torque_nm
        pm[kn.M_LEVER_MASS] = la.lever_mass_kg
        pm[kn.M_LEVER_LENGTH] = la.lever_length_m
        pm[kn.M_LEVER_ZERO] = la.lever_zero_angle_rad
        return pm

    def sample_user_torque(self, t_s: float, x: np.ndarray) -> None:
        """Evaluate the user load ``torque_fn(t, θ, Ω)`` now; it is held until the next call.

        :func:`~pad_design.simulation.integrate.simulate` calls this once per
        control period (the user load is sampled at the control rate, like the
        drive; the built-in loads are evaluated at every RK4 stage).
        """
        if self.torque_fn is None:
            return
        value = np.asarray(self.torque_fn(t_s, x[4].copy(), x[5].copy()), float)
        self.pm[_kernel().M_USER] = np.broadcast_to(value, (self.batch,))

    # ---------------------------------------------------------------- forces
    def load_torque(self, t_s: float, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Load torque on the shaft (N·m): constant + lever gravity (+ the user function)."""
        torque = load_torque(self._load_arrays, theta, omega)  # type: ignore[arg-type]
        if self.torque_fn is not None:
            torque = torque + np.asarray(self.torque_fn(t_s, theta, omega), float)
        return torque

    def contact_forces(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Contact and mesh quantities at state ``x`` (the kernel's, per member).

        Returns a dict with ``r`` (m), ``f_n`` (N, ≥ 0), ``e`` (mesh error, electric
        rad), ``e_dot``, ``tau`` (mesh torque on the ring about the centre, N·m),
        ``saturated`` (mesh at its wedge limit), ``f_x``, ``f_y`` (total contact +
        mesh force on the ring, N), ``t_mesh`` (torque on the shaft, N·m),
        ``delta`` (penetration, m), ``delta_dot``.
        """
        c = _kernel().contact_batch(self.p, np.ascontiguousarray(x, float))
        names = ("r", "f_n", "e", "e_dot", "tau", "saturated", "f_x", "f_y", "delta", "delta_dot")
        out = dict(zip(names, c, strict=True))
        out["saturated"] = out["saturated"] > 0
        out["t_mesh"] = -self.k * out["tau"]
        return out

    # ---------------------------------------------------------------- dynamics
    def rhs(
        self, t_s: float, x: np.ndarray, v_x: np.ndarray, v_y: np.ndarray, out: np.ndarray
    ) -> None:
        """Write dx/dt into ``out`` (same shape as ``x``): the kernel's derivative.

        For reference integrators (``solve_ivp``); ``t_s`` is not used (a user
        load is the value last sampled by :meth:`sample_user_torque`).
        """
        del t_s
        vx = np.ascontiguousarray(np.broadcast_to(np.asarray(v_x, float), (self.batch,)))
        vy = np.ascontiguousarray(np.broadcast_to(np.asarray(v_y, float), (self.batch,)))
        _kernel().derivatives(self.kind, self.p, self.pm, np.ascontiguousarray(x), vx, vy, out)

    def stored_energy(self, x: np.ndarray) -> np.ndarray:
        """Kinetic + spring + penalty energy (J) at state ``x`` (engaged, mesh not saturated)."""
        e_ring = 0.5 * self.m_t * (x[2] ** 2 + x[3] ** 2) + 0.5 * (
            self.k_x * x[0] ** 2 + self.k_y * x[1] ** 2
        )
        e_shaft = 0.5 * self.j_shaft * x[5] ** 2
        if not self.contact.enabled:
            return e_ring + e_shaft
        cf = self.contact_forces(x)
        e_pen = (
            0.5 * self.k_c * np.maximum(cf["delta"], 0.0) ** 2
            + 0.5 * self.k_m * (self.rho * cf["e"]) ** 2
        )
        return e_ring + e_shaft + e_pen


class RigidModel(PadModel):
    """The engaged rigid model (13), derived, with the same loads: the reference.

    Same state layout as :class:`PadModel` (rows 0–3, the ring, stay at zero);
    the applied (V_x, V_y) are transformed to the rotor's true dq frame
    (transform (12), derived) and drive ``shaft_acceleration_dq`` (13b) with
    the load inertia in J_r; F_N is ``normal_force_dq`` (13a).
    """

    kind = 1  # kernel.KIND_RIGID

    def __init__(
        self,
        params: PadParams,
        batch: int = 1,
        loads: Load | Sequence[Load] | None = None,
        contact: ContactModel | None = None,
        torque_fn: LoadTorqueFn | None = None,
    ) -> None:
        super().__init__(params, batch, loads, contact, torque_fn)

    def initial_state(
        self,
        theta0_rad: np.ndarray | float = 0.0,
        omega0_rad_s: np.ndarray | float = 0.0,
        v_d0_v: np.ndarray | float = 0.0,
    ) -> np.ndarray:
        """Shaft at θ₀, Ω₀ (``v_d0_v`` is not used: the rigid model has no contact state)."""
        x = np.zeros((N_STATE, self.batch))
        x[4] = theta0_rad
        x[5] = omega0_rad_s
        return x
