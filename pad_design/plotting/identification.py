"""Identification figures: FRF overlays, speed overlays, the stall tests against ρ*.

Each function draws on the axes it is given (new ones when ``None``) and returns them;
:class:`pad_design.identification.result.IdentificationResult` and the fits call them.
matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_frf", "plot_result", "plot_shaft", "plot_stall"]


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def plot_frf(fit: Any, axes: Any = None) -> Any:
    """Magnitude and phase of a rotor-removed response: data, fit and the fitted mode."""
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1, a2 = axes
    f, h = fit.data.f_hz, fit.data.h
    band = (f > fit.f_hz / 4) & (f < fit.f_hz * 3)
    model = fit.model(f[band])
    a1.loglog(f[band], np.abs(h[band]), ".", ms=2, label="data")
    a1.loglog(f[band], np.abs(model), "-", lw=1, label="modal fit")
    a1.axvline(fit.f_hz, color="k", ls=":", lw=0.8)
    a1.set_ylabel(f"|H| ({'C/V' if fit.response == 'charge' else 'SI/V'})")
    a1.legend(fontsize="small")
    a1.set_title(
        f"{Path(fit.source).name}: f = {fit.f_hz:.4g} Hz, ζ = {fit.zeta:.3g}, "
        f"error {fit.relative_rms:.1%}"
    )
    a2.semilogx(f[band], np.rad2deg(np.unwrap(np.angle(h[band]))), ".", ms=2)
    a2.semilogx(f[band], np.rad2deg(np.unwrap(np.angle(model))), "-", lw=1)
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("f (Hz)")
    for ax in axes:
        ax.grid(True, which="both", lw=0.3)
    return a1, a2


def plot_shaft(fit: Any, axes: Any = None) -> Any:
    """Measured and simulated (identified model) speed of every drive log."""
    plt = _pyplot()
    n = len(fit.traces)
    if axes is None:
        _, axes = plt.subplots(n, 1, figsize=(7, 2.4 * n), squeeze=False)
        axes = axes[:, 0]
    for ax, (name, t, measured, simulated) in zip(axes, fit.traces, strict=True):
        ax.plot(t, measured, ".", ms=2, label="measured (from counts)")
        ax.plot(t, simulated, "-", lw=1, label="identified model")
        ax.set_ylabel("Ω (rad/s)")
        ax.set_title(Path(name).name, fontsize="small")
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize="small")
    axes[-1].set_xlabel("t (s)")
    return axes


def plot_stall(fit: Any, ax: Any = None) -> Any:
    """Mismatched stall tests against the orbit radius simulated, and the bracket."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.5))
    rho, count = np.array(fit.scan, float).T
    ax.semilogx(rho * 1e6, count, "o-", ms=3, lw=0.8, label="simulated tests that disagree")
    lo, hi = fit.rho_bracket_m
    if np.isfinite(lo) and np.isfinite(hi):
        ax.axvspan(lo * 1e6, hi * 1e6, color="C2", alpha=0.3, label="ρ the tests allow")
    ax.set_xlabel("orbit radius ρ (µm)")
    ax.set_ylabel(f"mismatched tests (of {len(fit.points)})")
    ax.legend(fontsize="small")
    ax.grid(True, which="both", lw=0.3)
    return ax


def plot_result(result: Any, directory: str | Path | None = None) -> list:
    """Every figure of an identification; saved as PNG into ``directory`` when given."""
    plt = _pyplot()
    figures = []
    names = []
    for fit, axis in ((result.frf_x, "x"), (result.frf_y, "y")):
        if fit is not None:
            figures.append(plot_frf(fit)[0].figure)
            names.append(f"frf_{axis}.png")
    if result.shaft is not None:
        figures.append(plot_shaft(result.shaft)[0].figure)
        names.append("logs.png")
    if result.threshold is not None:
        figures.append(plot_stall(result.threshold).figure)
        names.append("stall.png")
    for fig in figures:
        fig.tight_layout()
    if directory is not None:
        from pad_design.io import save_figure

        for fig, name in zip(figures, names, strict=True):
            save_figure(fig, Path(directory) / name)
            plt.close(fig)
    return figures
