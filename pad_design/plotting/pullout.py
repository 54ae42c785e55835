"""Pull-out figures: one run, the Fig. 8-style Δα vs shaft angle, the stall-boundary map."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["plot_delta_alpha_vs_angle", "plot_run", "plot_stall_map"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path) -> None:
    import io

    from pad_design.io import atomic_write_bytes

    buf = io.BytesIO()
    fmt = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else "png"
    fig.savefig(buf, format=fmt, dpi=120, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())


def plot_run(result, path, title: str = "", index: int = 0) -> None:
    """Speed and Δα (electric) vs time of one simulated run."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    a1.plot(result.t_s, result["omega"][:, index], lw=0.8)
    if result.omega_ref_rad_s is not None:
        a1.axhline(result.omega_ref_rad_s[index], color="k", ls="--", lw=0.8, label="reference")
        a1.legend()
    a1.set_ylabel("Ω (rad/s)")
    a2.plot(result.t_s, result["delta_alpha"][:, index], lw=0.8)
    a2.set_ylabel("Δα (electric rad)")
    a2.set_xlabel("t (s)")
    a1.set_title(title)
    _save(fig, path)
    plt.close(fig)


def plot_delta_alpha_vs_angle(
    curves: Sequence[tuple[str, np.ndarray, np.ndarray]], path, gear_ratio: int = 178
) -> None:
    """Fig. 8 style: Δα (mechanical rad) against the shaft angle, one curve per condition."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, theta, delta_alpha in curves:
        ax.plot(theta, np.asarray(delta_alpha) / gear_ratio, lw=0.8, label=label)
    ax.set_xlabel("shaft angle θ (rad)")
    ax.set_ylabel("Δα (mechanical rad)")
    ax.legend(fontsize=7)
    _save(fig, path)
    plt.close(fig)


def plot_stall_map(
    voltages_v: np.ndarray, frequencies_hz: np.ndarray, passed: np.ndarray, path, title: str = ""
) -> None:
    """Pass/pull-out over voltage × electric frequency (one load, one mode)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ok = np.asarray(passed, bool)
    v, f = np.asarray(voltages_v), np.asarray(frequencies_hz)
    ax.scatter(f[ok], v[ok], marker="o", color="tab:green", label="synchronous")
    ax.scatter(f[~ok], v[~ok], marker="x", color="tab:red", label="pull-out")
    ax.set_xlabel("electric frequency (Hz)")
    ax.set_ylabel("voltage (V peak)")
    ax.set_title(title)
    ax.legend()
    _save(fig, path)
    plt.close(fig)
