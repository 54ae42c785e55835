"""Tolerance-study figures: margin histograms with their limits, sensitivity bars.

Each function draws on the axes it is given (new ones when ``None``) and returns them;
:meth:`pad_design.robustness.RobustnessResult.plot` calls them. matplotlib is imported
only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_margins", "plot_result", "plot_sensitivities"]

#: margin -> (label, pass limit, the side that passes)
LIMITS = {
    "pm_deg": ("phase margin (deg), worst over the grid", 45.0, "above"),
    "gm_db": ("gain margin (dB)", 6.0, "above"),
    "ms": ("Ms", 2.0, "below"),
    "contact_margin_n": ("contact margin over a hold (N)", 0.02, "above"),
}


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def plot_margins(result: Any, axes: Any = None) -> Any:
    """A histogram of every margin over the motors, with its pass limit."""
    plt = _pyplot()
    keys = list(result.margins)
    if axes is None:
        _, axes = plt.subplots(len(keys), 1, figsize=(7, 2.2 * len(keys)), squeeze=False)
        axes = axes[:, 0]
    for ax, key in zip(axes, keys, strict=True):
        label, limit, _ = LIMITS.get(key, (f"{key} (N)", 0.0, "above"))
        ax.hist(np.asarray(result.margins[key], float), bins=40)
        ax.axvline(limit, color="r", lw=1)
        ax.set_xlabel(label)
        ax.set_ylabel("motors")
        ax.grid(True, lw=0.3)
    axes[0].set_title(f"{result.n} motors, yield {result.yield_fraction:.1%}")
    return axes


def plot_sensitivities(result: Any, axes: Any = None) -> Any:
    """RBD-FAST first-order indices of each margin to each parameter, as bars."""
    plt = _pyplot()
    sens = result.sensitivities()
    keys = list(sens)
    if axes is None:
        _, axes = plt.subplots(len(keys), 1, figsize=(7, 2.4 * len(keys)), squeeze=False)
        axes = axes[:, 0]
    for ax, key in zip(axes, keys, strict=True):
        names = list(sens[key])
        ax.bar(range(len(names)), [max(sens[key][n], 0.0) for n in names])
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize="small")
        ax.set_ylabel("S1")
        ax.set_title(key, fontsize="small")
        ax.grid(True, axis="y", lw=0.3)
    return axes


def plot_result(result: Any, directory: str | Path | None = None) -> list:
    """Margins and sensitivities; saved as PNG into ``directory`` when given."""
    plt = _pyplot()
    figures = [plot_margins(result)[0].figure, plot_sensitivities(result)[0].figure]
    for fig in figures:
        fig.tight_layout()
    if directory is not None:
        from pad_design.io import save_figure

        for fig, name in zip(figures, ("margins.png", "sensitivities.png"), strict=True):
            save_figure(fig, Path(directory) / name)
            plt.close(fig)
    return figures
