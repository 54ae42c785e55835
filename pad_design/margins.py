"""Loop margins that do not miss a crossing: dense scan plus root refinement.

Why not python-control's: 0.10.2's discrete-time ``bandwidth()`` evaluates at
z = jω (wrong for a discrete system), and its ``stability_margins`` takes its
crossings from a frequency grid; on the engaged loops here it agreed with this
routine within 0.05 (measured in review), but a grid decides whether a narrow
crossing is seen. This module evaluates the loop on a dense logarithmic grid up
to the Nyquist frequency (denser around given frequencies), brackets every gain
crossing (|L| = 1) and every phase crossing (Im L = 0 with Re L < 0), and
refines each with :func:`scipy.optimize.brentq`.

The loop is passed as a callable ``L(w_rad_s) -> complex array`` so the same
routine serves discrete loops (evaluated at z = exp(jωT_s)) and continuous ones.
Closed-loop stability is *not* decided here (use the closed-loop poles).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["Crossing", "LoopMargins", "frequency_grid", "loop_margins"]

LoopFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Crossing:
    """One crossing of the open loop: where it happens and the margin it gives.

    ``margin`` is the phase margin in degrees for a gain crossing and the
    gain margin 1/|L| (a factor) for a phase crossing.
    """

    w_rad_s: float
    margin: float

    @property
    def f_hz(self) -> float:
        """Frequency of the crossing in Hz."""
        return self.w_rad_s / (2 * math.pi)


@dataclass(frozen=True)
class LoopMargins:
    """Every crossing and the summary margins of one open loop.

    Attributes
    ----------
    gain_crossings, phase_crossings
        All crossings found, in increasing frequency.
    pm_deg, pm_w_rad_s
        The smallest phase margin and its crossover (NaN if |L| never crosses 1).
    gm, gm_w_rad_s
        The smallest gain-increase margin 1/|L| > 1 at a phase crossing (inf if none).
    gm_down
        The largest 1/|L| < 1 at a phase crossing: how far the gain may drop (0 if none).
    delay_margin_s
        Smallest extra delay PM_i/ω_i over the gain crossings (inf if none).
    ms, ms_w_rad_s
        Peak of |1/(1 + L)| and its frequency.
    bandwidth_w_rad_s
        Closed-loop −3 dB bandwidth: first ω at which |L/(1+L)| falls below
        |T(ω_min)|/√2 (NaN if it never does on the grid).
    crossover_w_rad_s
        The lowest gain crossover (NaN if none).
    """

    gain_crossings: tuple[Crossing, ...]
    phase_crossings: tuple[Crossing, ...]
    pm_deg: float
    pm_w_rad_s: float
    gm: float
    gm_w_rad_s: float
    gm_down: float
    delay_margin_s: float
    ms: float
    ms_w_rad_s: float
    bandwidth_w_rad_s: float
    crossover_w_rad_s: float
    grid_points: int = field(default=0, compare=False)

    @property
    def gm_db(self) -> float:
        """Gain margin in dB."""
        return 20 * math.log10(self.gm) if self.gm > 0 else -math.inf


def frequency_grid(
    w_min_rad_s: float,
    w_max_rad_s: float,
    n: int = 4000,
    dense_hz: Sequence[float] = (),
    dense_width_hz: Sequence[float] | float = 0.0,
    n_dense: int = 400,
) -> np.ndarray:
    """A log grid from ``w_min`` to ``w_max`` plus linear grids around ``dense_hz``.

    Each dense window is ``f ± width`` (Hz), clipped to the range.
    """
    grids = [np.geomspace(w_min_rad_s, w_max_rad_s, n)]
    widths = np.broadcast_to(np.asarray(dense_width_hz, float), (len(dense_hz),))
    for f_hz, width_hz in zip(dense_hz, widths, strict=True):
        lo = max(2 * np.pi * (f_hz - width_hz), w_min_rad_s)
        hi = min(2 * np.pi * (f_hz + width_hz), w_max_rad_s)
        if hi > lo:
            grids.append(np.linspace(lo, hi, n_dense))
    return np.unique(np.concatenate(grids))


def _refine(fun: Callable[[float], float], w: np.ndarray, v: np.ndarray) -> list[float]:
    """Roots of ``fun`` bracketed by the sign changes of the sampled values ``v``."""
    roots = []
    for i in np.flatnonzero(np.signbit(v[:-1]) != np.signbit(v[1:])):
        if v[i] == 0.0:
            roots.append(float(w[i]))
            continue
        roots.append(brentq(fun, w[i], w[i + 1], xtol=1e-12 * w[i], rtol=1e-13))
    return roots


def loop_margins(loop: LoopFn, w_grid_rad_s: np.ndarray, *, nyquist: bool = False) -> LoopMargins:
    """Margins of the open loop ``loop`` from a dense scan refined with brentq.

    Parameters
    ----------
    loop
        ``L(w) -> complex ndarray``, the open-loop frequency response (negative
        feedback assumed). For a discrete loop evaluate at z = exp(jωT_s).
    w_grid_rad_s
        Increasing grid of frequencies (rad/s), e.g. from :func:`frequency_grid`.
        For a discrete loop it should end at the Nyquist frequency π/T_s.
    nyquist
        The grid ends at the Nyquist frequency of a discrete loop, where L is
        real: a negative L there is a phase crossing.

    Returns
    -------
    LoopMargins
    """
    w = np.asarray(w_grid_rad_s, float)
    lw = loop(w)
    mag = np.abs(lw)

    def log_mag(x: float) -> float:
        return float(np.log(np.abs(loop(np.array([x]))[0])))

    def imag(x: float) -> float:
        return float(loop(np.array([x]))[0].imag)

    gain = []
    for wc in _refine(log_mag, w, np.log(mag)):
        phase_deg = math.degrees(np.angle(loop(np.array([wc]))[0]))
        pm = (phase_deg + 180.0 + 180.0) % 360.0 - 180.0  # wrapped to [−180, 180)
        gain.append(Crossing(wc, pm))
    phase = []
    for wp in _refine(imag, w, lw.imag):
        value = loop(np.array([wp]))[0]
        if value.real < 0:
            phase.append(Crossing(wp, 1.0 / abs(value)))
    if nyquist and lw[-1].real < 0 and abs(lw[-1].imag) <= 1e-9 * mag[-1]:
        if not phase or not math.isclose(phase[-1].w_rad_s, w[-1], rel_tol=1e-9):
            phase.append(Crossing(float(w[-1]), 1.0 / mag[-1]))

    if gain:
        worst = min(gain, key=lambda c: c.margin)
        pm_deg, pm_w = worst.margin, worst.w_rad_s
        dms = [math.radians(c.margin) / c.w_rad_s for c in gain]
        delay_margin = min(dms)
        crossover = gain[0].w_rad_s
    else:
        pm_deg = pm_w = delay_margin = crossover = math.nan
        delay_margin = math.inf
    up = [c for c in phase if c.margin > 1.0]
    down = [c for c in phase if c.margin <= 1.0]
    gm_c = min(up, key=lambda c: c.margin) if up else None
    gm, gm_w = (gm_c.margin, gm_c.w_rad_s) if gm_c else (math.inf, math.nan)
    gm_down = max((c.margin for c in down), default=0.0)

    sens = 1.0 / np.abs(1.0 + lw)
    i = int(np.argmax(sens))
    ms, ms_w = float(sens[i]), float(w[i])
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if hi > lo:
        res = minimize_scalar(
            lambda x: -1.0 / abs(1.0 + loop(np.array([x]))[0]),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-10 * hi},
        )
        if -res.fun > ms:
            ms, ms_w = float(-res.fun), float(res.x)

    comp = np.abs(lw / (1.0 + lw))
    level = comp[0] / math.sqrt(2.0)
    below = np.flatnonzero(comp < level)
    if below.size and below[0] > 0:
        k = below[0]

        def t_minus(x: float) -> float:
            v = loop(np.array([x]))[0]
            return float(abs(v / (1.0 + v)) - level)

        bw = brentq(t_minus, w[k - 1], w[k], xtol=1e-12 * w[k])
    else:
        bw = math.nan
    return LoopMargins(
        tuple(gain),
        tuple(phase),
        pm_deg,
        pm_w,
        gm,
        gm_w,
        gm_down,
        delay_margin,
        ms,
        ms_w,
        float(bw),
        crossover,
        grid_points=int(w.size),
    )
