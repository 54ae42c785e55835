"""The sampled speed loop at one operating speed: ``L(z) = K(z) · P_θ(z)``.

:class:`DiscreteLoop` closes the controller of :mod:`pad_design.controller` around
the sampled plant of :mod:`pad_design.plant`: the loop's frequency response, the
closed loop's state space and its poles.

The speed loop seen by the controller (this loop) is
``L(z) = C(z) · (1 − z⁻¹)/T_s · P_θ(z)``: the controller C(z) of
:meth:`pad_design.controller.SpeedController.error_to_vq` acting on the
backward-difference speed of θ. For the integral controller
``C(z)(1 − z⁻¹)/T_s = Ki`` exactly: a proportional position loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pad_design.controller import SpeedController
from pad_design.lti import tf2ss
from pad_design.sampled_plant import SampledPlant

__all__ = ["DiscreteLoop", "loop_factor"]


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


@dataclass(frozen=True)
class DiscreteLoop:
    """The sampled speed loop at one operating speed.

    ``L(z) = K(z) · P_θ(z)`` with ``K = C(z)(1 − z⁻¹)/T_s`` (:func:`loop_factor`) and
    ``P_θ`` the sampled plant from the v_q command to θ (hold and delay included).
    Negative feedback:
    ``V_q = C(z)·(Ω_ref − Ω_meas)``.

    Attributes
    ----------
    plant
        The sampled plant (:func:`~pad_design.sampled_plant.sampled_plant_matrices`).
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
    def _factor(self) -> tuple[np.ndarray, np.ndarray]:
        return loop_factor(self.controller)

    def plant_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """P_θ(e^{jωT_s}): v_q command → θ (rad/V), hold and delay included."""
        return self.plant.response("theta", "v_q", w_rad_s)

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
        ak, bk, ck, dk = tf2ss(num, den)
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
        """Poles of the closed speed loop (the reference integrator's z = 1 excluded).

        Nothing feeds back into the reference integrator (the last state of
        :meth:`closed_loop_matrices`), so the loop's poles are the eigenvalues of
        the rest.
        """
        a = self.closed_loop_matrices()[0]
        return np.linalg.eigvals(a[:-1, :-1])
