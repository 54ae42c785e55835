"""The nonlinear PAD model: the engaged rigid model (13) while the ring presses on the
gear (F_N ≥ 0), the free ring on its benders while it does not, and the events between.

State rows (arrays laid out ``(state, batch)``)::

    0 u_x, 1 u_y        ring (crown) displacement, m
    2 u̇_x, 3 u̇_y        ring velocity, m/s
    4 θ, 5 Ω            shaft angle (rad) and speed (rad/s)
    6 W_el, 7 W_load, 8 W_diss   (only with ``track_energy``) work integrals, J

plus a mode per member (1 engaged, 0 free), held by the stepper.

Every equation is *derived* (:mod:`pad_design._equations`); what is written
here is which one applies:

* **engaged** (the constraints (4) with the mesh's transmission error, r = ρ and
  α = A(θ) = kθ + ε sin(kθ + φ_ε), :func:`pad_design.model.gear_angle`): the shaft
  follows ``engaged_shaft_acceleration`` ((6b) derived for A(θ)) with the load inertia
  in J_r, the ring rides on its orbit (rows 0–3 are its locked motion), the normal
  force is the multiplier ``engaged_normal_force`` and the tangential tooth force is
  ``engaged_tooth_torque``/ρ. With ε = 0 these are (13a), (13b); the model that
  :mod:`pad_design.plant` linearises is this one with the mesh averaged over a tooth.
* **separation**: the radial constraint is unilateral: the ring leaves the gear
  when the multiplier F_N of (13a) would turn negative; the crossing is located
  inside the RK4 step (linear in F_N) and the step continues free. (A flank
  wedge, F_N ≥ |F_t| tan β, is not modelled: it needs a flank-sliding contact;
  without one a "separation" at 0 < F_N would send the ring into the gear.)
* **free**: the ring follows ``ring_acceleration`` (Lagrangian (3) without
  constraint) and the shaft only its load and losses; the ring's angle
  relative to the mesh angle A(θ) is tracked, unwrapped.
* **re-engagement**: when the ring reaches r = ρ again (located in the step),
  it drops into the nearest tooth gap — the teeth slipped are the nearest
  whole number of 2π of the relative angle — in a plastic impact that keeps
  the momentum along the constraint (the θ coordinate with α = A(θ)).

No penalty stiffness, no numerical contact parameter. The pull-out verdicts and
the stall threshold converge with the step (tested over 10–40 substeps); near
pull-out the rigid contact chatters (F_N grazes zero every hold), so the moment
of the first slip — the stall angle — and the number of contact losses are
chaotic and not converged (docs/validation.md).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from pad_design import model as rigid
from pad_design.errors import InputError
from pad_design.model import load_torque
from pad_design.params import Load, Motor, PadParams
from pad_design.simulation import layout as kn

__all__ = ["ContactModel", "LoadTorqueFn", "PadModel", "RigidModel"]

#: a user load: ``torque_nm = fn(t_s, theta_rad, omega_rad_s)`` (arrays of shape (batch,))
LoadTorqueFn = Callable[[float, np.ndarray, np.ndarray], np.ndarray]

N_STATE = 6
N_STATE_ENERGY = 9


@dataclass(frozen=True)
class ContactModel:
    """Numerical and test settings of the contact (the physics is in the parameters).

    Parameters
    ----------
    coulomb_smoothing_rad_s
        Ω_s of the smoothed Coulomb friction ``T_c tanh(Ω/Ω_s)``; large enough
        that ``T_c/(Ω_s J) · h`` stays small for the integrator.
    enabled
        False removes the rotor (the ring is always free, no contact): the
        rotor-removed test of sec. IV-B.
    """

    coulomb_smoothing_rad_s: float = 0.05
    enabled: bool = True

    def __post_init__(self) -> None:
        if not self.coulomb_smoothing_rad_s > 0:
            raise InputError(
                f"ContactModel.coulomb_smoothing_rad_s = {self.coulomb_smoothing_rad_s!r}; "
                "it must be > 0"
            )


def _per_member(loads: Load | Sequence[Load], batch: int) -> list[Load]:
    if isinstance(loads, Load):
        return [loads] * batch
    loads = list(loads)
    if len(loads) != batch:
        raise InputError(f"{len(loads)} loads given for a batch of {batch}; give one or {batch}")
    return loads


def _kernel():
    """The C core's binding (imported on first use: the core loads only for simulation)."""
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
    motors
        One :class:`~pad_design.params.Motor` per member (default ``params.motor`` for
        all): a batch of different motors under one drive (tolerance studies). Every
        member needs the gear ratio of ``params``.
    """

    kind = kn.KIND_FLEX

    def __init__(
        self,
        params: PadParams,
        batch: int = 1,
        loads: Load | Sequence[Load] | None = None,
        contact: ContactModel | None = None,
        torque_fn: LoadTorqueFn | None = None,
        track_energy: bool = False,
        motors: Sequence[Motor] | None = None,
    ) -> None:
        m = params.motor
        self.params = params
        self.batch = int(batch)
        self.contact = contact or ContactModel()
        self.torque_fn = torque_fn
        self.track_energy = track_energy
        self.n_state = N_STATE_ENERGY if track_energy else N_STATE
        self.k = float(m.gear_ratio)
        if motors is None:
            motors = [m] * self.batch
        motors = list(motors)
        if len(motors) != self.batch or not all(isinstance(x, Motor) for x in motors):
            raise InputError(f"motors: expected {self.batch} Motor(s), one per member")
        if any(x.gear_ratio != m.gear_ratio for x in motors):
            raise InputError("motors: every member needs the gear ratio of params (the drive's)")
        #: one Motor per member (a tolerance study integrates different motors together)
        self.motors = motors

        def per(name: str) -> np.ndarray:
            return np.array([getattr(x, name) for x in motors], float)

        self.rho = per("orbit_radius_m")
        self.m_t = per("total_mass_kg")
        self.k_x, self.k_y = per("stiffness_x_n_per_m"), per("stiffness_y_n_per_m")
        self.d_x, self.d_y = per("damping_x_ns_per_m"), per("damping_y_ns_per_m")
        self.n = per("force_factor_n_per_v")
        self.b_visc = per("viscous_nms")
        self.t_coulomb = per("coulomb_nm")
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
        self.j_shaft = per("shaft_inertia_kgm2") + np.array(
            [ld.total_inertia_kgm2 for ld in members]
        )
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
        """Ring on its orbit at α = A(θ₀) (engaged), shaft at θ₀, Ω₀; free ring at rest.

        ``v_d0_v`` is not used (kept for the drives' interface: the voltage held
        before t = 0 sets the contact force, not a position, in the rigid contact).
        """
        del v_d0_v
        x = np.zeros((self.n_state, self.batch))
        th = np.broadcast_to(np.asarray(theta0_rad, float), (self.batch,))
        x[4] = th
        x[5] = omega0_rad_s
        if self.contact.enabled:
            alpha, kappa, _ = rigid.gear_angle(
                th,
                self.k,
                np.array([x.transmission_error_rad for x in self.motors]),
                np.array([x.transmission_error_phase_rad for x in self.motors]),
            )
            w = kappa * x[5]
            x[0] = self.rho * np.cos(alpha)
            x[1] = self.rho * np.sin(alpha)
            x[2] = -w * x[1]
            x[3] = w * x[0]
        return x

    def initial_mode(self) -> np.ndarray:
        """Mode per member at t = 0: 1 engaged (the drive held the contact before), 0 free."""
        return np.full(self.batch, 1 if self.contact.enabled else 0, np.int64)

    # ---------------------------------------------------------------- kernel data
    def _constants(self) -> np.ndarray:
        """The constants array ``p`` of :mod:`pad_design.simulation.kernel`: (batch, P_COUNT)."""
        p = np.zeros((self.batch, kn.P_COUNT))
        p[:, kn.P_K], p[:, kn.P_RHO], p[:, kn.P_M_T], p[:, kn.P_N] = (
            self.k,
            self.rho,
            self.m_t,
            self.n,
        )
        p[:, kn.P_K_X], p[:, kn.P_K_Y] = self.k_x, self.k_y
        p[:, kn.P_D_X], p[:, kn.P_D_Y] = self.d_x, self.d_y
        p[:, kn.P_OMEGA_S] = self.contact.coulomb_smoothing_rad_s
        p[:, kn.P_ENABLED] = 1.0 if self.contact.enabled else 0.0
        for i, x in enumerate(self.motors):
            p[i, kn.P_D_MEAN] = x.damping_mean_ns_per_m
            p[i, kn.P_TE_AMP] = x.transmission_error_rad
            p[i, kn.P_TE_PHASE] = x.transmission_error_phase_rad
        return p

    def _member_array(self) -> np.ndarray:
        """The per-member array ``pm`` of :mod:`pad_design.simulation.kernel`."""
        pm = np.zeros((kn.M_COUNT, self.batch))
        la = self._load_arrays
        pm[kn.M_J_SHAFT] = self.j_shaft
        pm[kn.M_TORQUE] = la.torque_nm
        pm[kn.M_LEVER_MASS] = la.lever_mass_kg
        pm[kn.M_LEVER_LENGTH] = la.lever_length_m
        pm[kn.M_LEVER_ZERO] = la.lever_zero_angle_rad
        pm[kn.M_B_VISC] = self.b_visc
        pm[kn.M_T_COUL] = self.t_coulomb
        return pm

    def set_member_mechanics(
        self,
        *,
        shaft_inertia_kgm2: np.ndarray | float | None = None,
        viscous_nms: np.ndarray | float | None = None,
        coulomb_nm: np.ndarray | float | None = None,
    ) -> None:
        """Give each member its own shaft inertia J_r, viscous loss B and Coulomb torque.

        Used to integrate several candidate motors in one batch (the output-error
        fit of :mod:`pad_design.identification`). ``shaft_inertia_kgm2`` replaces
        J_r and adds the member's load inertia, like the constructor. Values are
        in SI, scalars or ``(batch,)`` arrays.
        """
        rows = (
            (kn.M_B_VISC, viscous_nms, "viscous_nms"),
            (kn.M_T_COUL, coulomb_nm, "coulomb_nm"),
            (kn.M_J_SHAFT, shaft_inertia_kgm2, "shaft_inertia_kgm2"),
        )
        for row, value, name in rows:
            if value is None:
                continue
            arr = np.broadcast_to(np.asarray(value, float), (self.batch,))
            if not (np.all(np.isfinite(arr)) and np.all(arr >= 0)):
                raise InputError(f"{name} = {value!r} must be finite and ≥ 0")
            if row == kn.M_J_SHAFT:
                if not np.all(arr > 0):
                    raise InputError(f"{name} = {value!r} must be > 0")
                arr = arr + np.array([ld.total_inertia_kgm2 for ld in self.loads])
                self.j_shaft = arr.copy()
            self.pm[row] = arr

    def sample_user_torque(self, t_s: float, x: np.ndarray) -> None:
        """Evaluate the user load ``torque_fn(t, θ, Ω)`` now; it is held until the next call.

        :func:`~pad_design.simulation.integrate.simulate` calls this once per
        control period (the user load is sampled at the control rate, like the
        drive; the built-in loads are evaluated at every RK4 stage).
        """
        if self.torque_fn is None:
            return
        value = np.asarray(self.torque_fn(t_s, x[4].copy(), x[5].copy()), float)
        self.pm[kn.M_USER] = np.broadcast_to(value, (self.batch,))

    # ---------------------------------------------------------------- forces
    def load_torque(self, t_s: float, theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Load torque on the shaft (N·m): constant + lever gravity (+ the user function)."""
        torque = load_torque(self._load_arrays, theta, omega)  # type: ignore[arg-type]
        if self.torque_fn is not None:
            torque = torque + np.asarray(self.torque_fn(t_s, theta, omega), float)
        return torque

    def contact_forces(
        self, x: np.ndarray, v_x: np.ndarray, v_y: np.ndarray, mode: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Contact quantities at state ``x`` under the voltage (V_x, V_y), per member.

        Returns a dict with ``r`` (m), ``f_n`` (N), ``f_t`` (tangential tooth force,
        N) and ``margin`` (the engagement margin, = F_N, N); F_N and F_t are 0 out of
        contact.
        """
        c = _kernel().contact_batch(
            self.p, self.pm, np.ascontiguousarray(x, float), *self._voltages(v_x, v_y), mode
        )
        return dict(zip(("r", "f_n", "f_t", "margin"), c, strict=True))

    def _voltages(self, v_x, v_y) -> tuple[np.ndarray, np.ndarray]:
        vx = np.ascontiguousarray(np.broadcast_to(np.asarray(v_x, float), (self.batch,)))
        vy = np.ascontiguousarray(np.broadcast_to(np.asarray(v_y, float), (self.batch,)))
        return vx, vy

    # ---------------------------------------------------------------- dynamics
    def rhs(
        self,
        t_s: float,
        x: np.ndarray,
        v_x: np.ndarray,
        v_y: np.ndarray,
        out: np.ndarray,
        mode: np.ndarray | None = None,
    ) -> None:
        """Write dx/dt into ``out`` (same shape as ``x``) in one mode (default the initial one).

        For reference integrators (``solve_ivp``) within one mode; ``t_s`` is not
        used (a user load is the value last sampled by :meth:`sample_user_torque`).
        """
        del t_s
        mode = self.initial_mode() if mode is None else np.asarray(mode, np.int64)
        _kernel().derivatives(
            self.p, self.pm, np.ascontiguousarray(x), *self._voltages(v_x, v_y), mode, out
        )

    def stored_energy(self, x: np.ndarray) -> np.ndarray:
        """Kinetic energy of ring and shaft plus the benders' spring energy (J)."""
        e_ring = 0.5 * self.m_t * (x[2] ** 2 + x[3] ** 2) + 0.5 * (
            self.k_x * x[0] ** 2 + self.k_y * x[1] ** 2
        )
        return e_ring + 0.5 * self.j_shaft * x[5] ** 2


class RigidModel(PadModel):
    """The engaged rigid model (13) that never separates: the reference.

    The engaged mode of :class:`PadModel` without the events: F_N (13a) is
    computed and reported (it may go negative) but the ring never leaves the
    gear. A run of :class:`PadModel` that never loses contact is this run.
    """

    kind = kn.KIND_RIGID

    def initial_mode(self) -> np.ndarray:
        """Always engaged."""
        return np.ones(self.batch, np.int64)
