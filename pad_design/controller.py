"""The discrete vector-control step: the one implementation of the controller.

Used by the time-domain verification, the nonlinear simulator, and as the
reference that the generated C controller is proven against bit for bit. It
computes in float32 exactly as the firmware does (a C2000's FPU is single
precision), with its own sine/cosine so that Python and C agree to the bit.

One step, at sample n (period T_s):

1. speed from encoder counts: ``Ω_meas = Δcounts · 2π / (CPR · T_s)``
   (a backward difference, wrap-safe on 32-bit counters);
2. speed law (paper sec. IV-B): ``I += Ki·T_s·(Ω_ref − Ω_meas)``,
   ``V_q = Kp·e + I`` (Kp = 0 for the paper's integral controller), with the
   integrator clamped so that V_q stays within its limit (anti-windup);
3. electric angle ``α = k θ mod 2π`` from counts, in integer arithmetic
   (CPR/k is not an integer: 224.7 counts per electric revolution), advanced
   by ``Ω_meas · k · (delay + ½) · T_s`` when angle compensation is on, so that
   the dq voltage is applied at the rotor angle it was computed for;
4. the inverse transform (12) (corrected) to (V_x, V_y), and the limit.

The integral of the speed error computed this way is exactly ``Ki (θ_ref − θ)``
(backward-Euler integral of a backward-difference speed): the loop is a
proportional position loop on encoder counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pad_design.params import PadParams

__all__ = ["ControllerState", "SpeedController", "sincos_f32"]

F32 = np.float32
_TWO_OVER_PI = F32(2.0 / math.pi)
_PIO2_HI = F32(1.5707963705062866)  # float32 nearest π/2
_PIO2_LO = F32(-4.371139000186243e-08)  # π/2 − _PIO2_HI
# Cephes single-precision minimax coefficients on [−π/4, π/4]
_S1, _S2, _S3 = F32(-1.6666654611e-1), F32(8.3321608736e-3), F32(-1.9515295891e-4)
_C1, _C2, _C3 = F32(4.166664568298827e-2), F32(-1.388731625493765e-3), F32(2.443315711809948e-5)
_HALF, _ONE = F32(0.5), F32(1.0)


def sincos_f32(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sine and cosine in float32, reproducible bit for bit by the generated C.

    Quadrant reduction with a two-term π/2 and Cephes polynomials; accurate
    to about 2 ulp for |angle| < 100 rad.
    """
    x = np.asarray(angle, dtype=F32)
    n = np.floor(x * _TWO_OVER_PI + _HALF).astype(F32)
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    z = r * r
    s = ((_S3 * z + _S2) * z + _S1) * z * r + r
    c = ((_C3 * z + _C2) * z + _C1) * z * z - _HALF * z + _ONE
    q = n.astype(np.int64) & 3
    sin = np.where(q == 0, s, np.where(q == 1, c, np.where(q == 2, -s, -c))).astype(F32)
    cos = np.where(q == 0, c, np.where(q == 1, -s, np.where(q == 2, -c, s))).astype(F32)
    return sin, cos


@dataclass
class ControllerState:
    """Mutable state of a batch of controllers (arrays of shape ``(batch,)``)."""

    integrator_v: np.ndarray
    last_counts: np.ndarray
    v_q_unlimited_v: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class SpeedController:
    """Gains, limits and scalings of the vector speed controller.

    Parameters
    ----------
    ki_v_per_rad
        Integral gain Ki: V_q = Ki ∫ (Ω_ref − Ω) dt, in V per rad.
    kp_v_s_per_rad
        Proportional gain Kp in V per rad/s (0 for the integral controller).
    ts_s
        Sample time T_s.
    vd_v
        d-axis voltage set-point.
    v_limit_v
        Amplifier limit per channel (peak).
    limit_strategy
        ``"circle"``: |V_q| ≤ sqrt(limit² − V_d²), so |V| never exceeds the limit;
        ``"channel"``: |V_q| ≤ limit, then each channel clipped at ±limit.
    counts_per_rev, gear_ratio
        Encoder counts per shaft revolution (after decoding) and k.
    delay_samples
        Computation delay, used by the angle compensation.
    angle_compensation
        Advance the output angle by Ω_meas · k · (delay + ½) · T_s.
    """

    ki_v_per_rad: float
    kp_v_s_per_rad: float
    ts_s: float
    vd_v: float
    v_limit_v: float
    limit_strategy: str
    counts_per_rev: int
    gear_ratio: int
    delay_samples: int
    angle_compensation: bool

    @classmethod
    def from_params(
        cls,
        params: PadParams,
        ki_v_per_rad: float,
        kp_v_s_per_rad: float = 0.0,
        vd_v: float | None = None,
    ) -> SpeedController:
        """Build the controller for a parameter set and gains."""
        d = params.drive
        return cls(
            ki_v_per_rad=float(ki_v_per_rad),
            kp_v_s_per_rad=float(kp_v_s_per_rad),
            ts_s=d.sample_time_s,
            vd_v=d.vd_setpoint_v if vd_v is None else float(vd_v),
            v_limit_v=d.voltage_limit_v,
            limit_strategy=d.limit_strategy,
            counts_per_rev=d.counts_per_rev,
            gear_ratio=int(params.motor.gear_ratio),
            delay_samples=d.delay_samples,
            angle_compensation=d.angle_compensation,
        )

    # ---- the float32 constants the step uses (also printed into the C header) ----
    @property
    def constants(self) -> dict[str, np.float32]:
        """Every float32 constant of the step, by name (the C header prints these)."""
        vq_lim = (
            math.sqrt(max(self.v_limit_v**2 - self.vd_v**2, 0.0))
            if self.limit_strategy == "circle"
            else self.v_limit_v
        )
        adv = (
            self.gear_ratio * (self.delay_samples + 0.5) * self.ts_s
            if self.angle_compensation
            else 0.0
        )
        return {
            "ki_ts": F32(self.ki_v_per_rad * self.ts_s),
            "kp": F32(self.kp_v_s_per_rad),
            "vd": F32(self.vd_v),
            "vq_limit": F32(vq_lim),
            "v_limit": F32(self.v_limit_v),
            "speed_scale": F32(2.0 * math.pi / (self.counts_per_rev * self.ts_s)),
            "angle_scale": F32(2.0 * math.pi / self.counts_per_rev),
            "advance_s": F32(adv),
        }

    @property
    def vq_limit_v(self) -> float:
        """The V_q limit of the limiting strategy at this V_d."""
        return float(self.constants["vq_limit"])

    def init_state(
        self, batch: int = 1, counts: np.ndarray | int = 0, integrator_v: np.ndarray | float = 0.0
    ) -> ControllerState:
        """A fresh state for ``batch`` controllers, with the encoder at ``counts``."""
        return ControllerState(
            integrator_v=np.broadcast_to(np.asarray(integrator_v, F32), (batch,)).copy(),
            last_counts=np.broadcast_to(np.asarray(counts, np.int64), (batch,)).copy(),
            v_q_unlimited_v=np.zeros(batch, F32),
        )

    def speed_law(
        self, state: ControllerState, omega_meas: np.ndarray, omega_ref: np.ndarray
    ) -> np.ndarray:
        """Step 2: update the integrator and return V_q (float32), limited.

        The integrator is clamped so that ``Kp·e + I`` stays within ±V_q,limit
        (clamping anti-windup: the integrator never runs past what the output
        can realise).
        """
        c = self.constants
        err = np.asarray(omega_ref, F32) - np.asarray(omega_meas, F32)
        p = c["kp"] * err
        lim = c["vq_limit"]
        integ = state.integrator_v + c["ki_ts"] * err
        integ = np.minimum(np.maximum(integ, -lim - p), lim - p)
        state.integrator_v = integ.astype(F32)
        v_q = p + state.integrator_v
        state.v_q_unlimited_v = v_q
        return np.minimum(np.maximum(v_q, -lim), lim).astype(F32)

    def measure(self, state: ControllerState, counts: np.ndarray) -> np.ndarray:
        """Step 1: Ω_meas (rad/s, float32) from the counts since the last step."""
        counts = np.asarray(counts, np.int64)
        delta = counts - state.last_counts
        delta = ((delta + 2**31) % 2**32) - 2**31  # 32-bit counter wrap
        state.last_counts = counts.copy()
        return delta.astype(F32) * self.constants["speed_scale"]

    def electric_angle(self, counts: np.ndarray, omega_meas: np.ndarray) -> np.ndarray:
        """Step 3: the output angle α (float32, rad) from counts, advanced for the delay."""
        c = self.constants
        m = np.mod(np.asarray(counts, np.int64), self.counts_per_rev)
        e_counts = (m * self.gear_ratio) % self.counts_per_rev
        angle = e_counts.astype(F32) * c["angle_scale"]
        adv = np.asarray(omega_meas, F32) * c["advance_s"]
        adv = np.minimum(np.maximum(adv, F32(-math.pi)), F32(math.pi))
        return (angle + adv).astype(F32)

    def step(
        self, state: ControllerState, counts: np.ndarray, omega_ref: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control period: counts and Ω_ref in; (V_x, V_y, V_q) out (float32 arrays).

        Parameters
        ----------
        state
            Controller state, updated in place.
        counts
            Encoder position (counts since power-up, any integer) per batch member.
        omega_ref
            Shaft speed reference, rad/s.
        """
        c = self.constants
        omega_meas = self.measure(state, counts)
        v_q = self.speed_law(state, omega_meas, omega_ref)
        angle = self.electric_angle(counts, omega_meas)
        s, co = sincos_f32(angle)
        v_d = c["vd"]
        v_x = co * v_d - s * v_q
        v_y = s * v_d + co * v_q
        lim = c["v_limit"]
        v_x = np.minimum(np.maximum(v_x, -lim), lim).astype(F32)
        v_y = np.minimum(np.maximum(v_y, -lim), lim).astype(F32)
        return v_x, v_y, v_q

    def error_to_vq(self) -> tuple[np.ndarray, np.ndarray]:
        """Linear speed law C(z) = Kp + Ki·T_s·z/(z − 1), as (num, den) in z (descending).

        The measurement (1 − z⁻¹)/T_s on θ and the delay z^(−d) are parts of
        the loop, not of C(z); see :mod:`pad_design.plant`.
        """
        ki_ts = self.ki_v_per_rad * self.ts_s
        kp = self.kp_v_s_per_rad
        return np.array([kp + ki_ts, -kp]), np.array([1.0, -1.0])
