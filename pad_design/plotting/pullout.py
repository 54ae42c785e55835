"""Pull-out figures: one run, Δα against the shaft angle (Fig. 8 style), the stall map.

Each function draws on the axes it is given (new ones when ``None``) and returns
them; :meth:`pad_design.simulation.integrate.SimulationResult.plot` and
:class:`pad_design.simulation.sweep.PulloutMap` call them. Δα is in **electric
rad** in every figure (the simulator's channel; divide by k for the shaft).
matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: a :class:`pad_design.simulation.integrate.SimulationResult` (not imported: the
#: simulation layer imports this module, never the reverse)
SimulationResult = Any

__all__ = ["plot_delta_alpha_vs_angle", "plot_run", "plot_stall_map"]


def _pyplot():
    import matplotlib.pyplot as plt  # the caller's backend (inline in a notebook)

    return plt


def plot_run(
    result: SimulationResult, index: int = 0, axes: Any = None, title: str = ""
) -> tuple[Axes, Axes, Axes]:
    """Speed (with its reference), Δα and the period-minimum F_N against time, of one run."""
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
    a1, a2, a3 = axes
    a1.plot(result.t_s, result["omega"][:, index], lw=0.8, label="Ω")
    if result.omega_ref_rad_s is not None:
        a1.axhline(result.omega_ref_rad_s[index], color="k", ls="--", lw=0.8, label="reference")
    a1.legend(fontsize="small")
    a1.set_ylabel("Ω (rad/s)")
    a2.plot(result.t_s, result["delta_alpha"][:, index], lw=0.8)
    a2.set_ylabel("Δα (electric rad)")
    a3.plot(result.t_s, result["f_n"][:, index] * 1e3, lw=0.8)
    a3.axhline(0, color="r", lw=0.8)
    a3.set_ylabel("F_N, period min (mN)")
    a3.set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, lw=0.3)
    a1.set_title(title or f"{result.mode} drive, run {index}")
    return a1, a2, a3


def plot_delta_alpha_vs_angle(
    curves: Sequence[tuple[str, np.ndarray, np.ndarray]], ax: Axes | None = None
) -> Axes:
    """Fig. 8 style: Δα (electric rad) against the shaft angle, one curve per condition."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    for label, theta, delta_alpha in curves:
        ax.plot(theta, delta_alpha, lw=0.8, label=label)
    ax.set_xlabel("shaft angle θ (rad)")
    ax.set_ylabel("Δα (electric rad)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7)
    return ax


def plot_stall_map(
    voltages_v: np.ndarray,
    frequencies_hz: np.ndarray,
    passed: np.ndarray,
    ax: Axes | None = None,
    title: str = "",
) -> Axes:
    """Synchronous / pull-out over voltage × electric frequency, with the boundary drawn.

    On a full grid the boundary is the 0.5 contour of the pass indicator; the
    voltage is the open-loop amplitude or V_d (V peak).
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    ok = np.asarray(passed, bool)
    v, f = np.asarray(voltages_v, float), np.asarray(frequencies_hz, float)
    ax.scatter(f[ok], v[ok], marker="o", color="tab:green", label="synchronous")
    ax.scatter(f[~ok], v[~ok], marker="x", color="tab:red", label="pull-out / no tracking")
    fu, vu = np.unique(f), np.unique(v)
    if fu.size > 1 and vu.size > 1 and fu.size * vu.size == f.size:
        grid = np.full((vu.size, fu.size), np.nan)
        grid[np.searchsorted(vu, v), np.searchsorted(fu, f)] = ok
        if 0 < np.nansum(grid) < grid.size:
            ax.contour(fu, vu, grid, levels=[0.5], colors="k", linewidths=1.0)
    ax.set_xlabel("electric frequency (Hz)")
    ax.set_ylabel("voltage (V peak)")
    ax.grid(True, lw=0.3)
    ax.set_title(title or "pull-out map")
    ax.legend(fontsize="small")
    return ax
