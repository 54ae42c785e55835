"""What the voltage costs: RMS and peak voltages, charges, currents and powers of a run.

The benders are capacitive: each channel takes the charge of eqs. (7a)/(7b),
``Q_x = C V_x + N ρ cos kθ`` and ``Q_y = C V_y + N ρ sin kθ`` (the generated
:func:`pad_design._equations.charges`, while the ring is engaged). The amplifier holds
each voltage for a sample, so the current it supplies is taken per sample as the
charge it delivers over the sample divided by T_s (the step of C·V at the sample
instant included): ``I_n = (Q_{n+1} − Q_n) / T_s``. From those:

- per channel: RMS and peak voltage, RMS and peak current;
- apparent power ``S = Σ V_rms·I_rms`` over the channels, active power ``P`` (the
  capacitive step C·ΔV delivered at the new voltage, the coupling charge at the held
  one), reactive power ``sqrt(S² − P²)``;
- the mechanical power delivered to the load, ``mean(−T_load · Ω)``.

This is the paper's reason for vector control (sec. III): keep the applied voltage,
and with it the reactive current of the capacitive benders, as low as possible.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from pad_design import _equations as eq
from pad_design.errors import InputError
from pad_design.model import gear_angle, load_torque
from pad_design.params import PadParams

__all__ = ["VoltageCost", "voltage_cost"]


@dataclass(frozen=True)
class VoltageCost:
    """The electrical cost of one run over a window (SI: V, A, W, var).

    Attributes
    ----------
    v_rms_v, v_peak_v
        RMS and peak voltage of the x and y channels, ``(x, y)``.
    i_rms_a, i_peak_a
        RMS and peak of the per-sample current of each channel, ``(x, y)``.
    apparent_power_va, active_power_w, reactive_power_var
        Σ V_rms I_rms, mean Σ V·I, and sqrt(S² − P²) over both channels.
    mechanical_power_w
        Mean power delivered to the load, −T_load·Ω.
    window_s
        The time the figures are taken over.
    """

    v_rms_v: tuple[float, float]
    v_peak_v: tuple[float, float]
    i_rms_a: tuple[float, float]
    i_peak_a: tuple[float, float]
    apparent_power_va: float
    active_power_w: float
    reactive_power_var: float
    mechanical_power_w: float
    window_s: float

    def to_dict(self) -> dict:
        """Plain values (for JSON)."""
        return asdict(self)

    def format(self) -> str:
        """Human-readable lines."""
        (vx, vy), (px, py) = self.v_rms_v, self.v_peak_v
        (ix, iy), (jx, jy) = self.i_rms_a, self.i_peak_a
        return "\n".join(
            [
                f"voltage rms / peak  x {vx:.3g} / {px:.3g} V, y {vy:.3g} / {py:.3g} V",
                f"current rms / peak  x {ix * 1e3:.3g} / {jx * 1e3:.3g} mA, "
                f"y {iy * 1e3:.3g} / {jy * 1e3:.3g} mA",
                f"power               apparent {self.apparent_power_va:.3g} VA, reactive "
                f"{self.reactive_power_var:.3g} var, active {self.active_power_w:.3g} W, "
                f"mechanical {self.mechanical_power_w * 1e3:.3g} mW",
            ]
        )


def voltage_cost(result, params: PadParams, index: int = 0, start_s: float = 0.0) -> VoltageCost:
    """The voltage cost of run ``index`` of ``result`` from ``start_s`` to its end.

    Parameters
    ----------
    result
        A :class:`~pad_design.simulation.integrate.SimulationResult` recorded at every
        sample (``record_every=1``: the current is a difference between samples).
    params
        The parameter set it ran with (C, N, ρ, k and the load).
    index
        Which member of the batch.
    start_s
        Start of the window (e.g. after a start-up ramp).

    Raises
    ------
    InputError
        A result not recorded at every sample, or a window shorter than two samples.
    """
    t = result.t_s
    if t.size < 3 or not np.allclose(np.diff(t), result.ts_s, rtol=1e-9):
        raise InputError(
            "voltage_cost needs the channels at every sample (simulate with record_every=1)"
        )
    sel = t >= start_s
    if sel.sum() < 3:
        raise InputError(f"voltage_cost: the window from {start_s:g} s has fewer than 3 samples")
    m = params.motor
    theta = result["theta"][sel, index]
    v_x, v_y = result["v_x"][sel, index], result["v_y"][sel, index]
    # the engaged ring sits at the mesh angle α = A(θ); (7a)/(7b) take θ with α = kθ
    alpha = gear_angle(
        theta, m.gear_ratio, m.transmission_error_rad, m.transmission_error_phase_rad
    )[0]
    q_x, q_y = eq.charges(
        alpha / m.gear_ratio,
        v_x,
        v_y,
        m.gear_ratio,
        m.orbit_radius_m,
        m.force_factor_n_per_v,
        m.capacitance_f,
    )
    ts = result.ts_s
    i_x, i_y = np.diff(q_x) / ts, np.diff(q_y) / ts
    # power: the capacitive step C·ΔV is delivered at the new voltage, the coupling
    # charge N ρ Δcos(kθ) while the old one is held
    c = m.capacitance_f
    p_x = (v_x[1:] * c * np.diff(v_x) + v_x[:-1] * (np.diff(q_x) - c * np.diff(v_x))) / ts
    p_y = (v_y[1:] * c * np.diff(v_y) + v_y[:-1] * (np.diff(q_y) - c * np.diff(v_y))) / ts
    v_x, v_y = v_x[:-1], v_y[:-1]  # the voltage held while that charge was delivered

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(x))))

    s = rms(v_x) * rms(i_x) + rms(v_y) * rms(i_y)
    p = float(np.mean(p_x + p_y))
    omega = result["omega"][sel, index]
    torque = load_torque(params.load, theta, omega)
    return VoltageCost(
        v_rms_v=(rms(v_x), rms(v_y)),
        v_peak_v=(float(np.max(np.abs(v_x))), float(np.max(np.abs(v_y)))),
        i_rms_a=(rms(i_x), rms(i_y)),
        i_peak_a=(float(np.max(np.abs(i_x))), float(np.max(np.abs(i_y)))),
        apparent_power_va=s,
        active_power_w=p,
        reactive_power_var=math.sqrt(max(s * s - p * p, 0.0)),
        mechanical_power_w=float(np.mean(-torque * omega)),
        window_s=float(t[sel][-1] - t[sel][0]),
    )
