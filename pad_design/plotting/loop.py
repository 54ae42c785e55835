"""Loop figures of a :class:`~pad_design.tuning.TuningResult`: Bode, Nyquist, step responses.

Each function draws on the axes it is given (new ones when ``None``) and returns
them, as python-control's plot functions do; :class:`~pad_design.tuning.TuningResult`
calls them from its ``plot_*`` methods and ``pad-design tune --plot DIR`` writes
them with :func:`write_plots`. matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pad_design.io import save_figure
from pad_design.loop import DiscreteLoop
from pad_design.sampled_plant import sampled_plant_matrices
from pad_design.verification import (
    LOAD_STEP_NM,
    SETTLING_BAND,
    STEP_ELECTRIC_HZ,
    horizon_s,
    loop_grid,
    simulate_steps,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: a :class:`pad_design.tuning.TuningResult` (not imported: the tuning layer imports
#: this module, never the reverse)
TuningResult = Any

__all__ = ["plot_bode", "plot_nyquist", "plot_steps", "write_plots"]

#: the Bode plot starts here (Hz)
BODE_F_MIN_HZ = 0.1


def _pyplot():
    import matplotlib.pyplot as plt  # the caller's backend (inline in a notebook)

    return plt


def _loops(result: TuningResult) -> list[DiscreteLoop]:
    p, c = result.params, result.controller
    return [
        DiscreteLoop(sampled_plant_matrices(p, 2 * np.pi * pt.f_e_hz, vd_v=c.vd_v), c)
        for pt in result.points
    ]


def plot_bode(result: TuningResult, axes: Any = None) -> tuple[Axes, Axes]:
    """|L| (dB) and phase (deg) from 0.1 Hz to f_s/2 at every grid speed.

    The crossover of the design speed, its phase margin and the gain margin
    (at the phase crossover) are marked.
    """
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    ax_m, ax_p = axes
    for point, loop in zip(result.points, _loops(result), strict=True):
        w = loop_grid(result.params, point.f_e_hz)
        w = w[w >= 2 * np.pi * BODE_F_MIN_HZ]
        lw = loop.response(w)
        label = f"{point.f_e_hz:g} Hz el."
        ax_m.semilogx(w / (2 * np.pi), 20 * np.log10(np.abs(lw)), label=label)
        ax_p.semilogx(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(lw))), label=label)
    m = result.design_margins
    fc = m.crossover_w_rad_s / (2 * np.pi)
    ax_m.axhline(0, color="k", lw=0.6)
    ax_p.axhline(-180, color="k", lw=0.6)
    if np.isfinite(fc):
        ax_m.axvline(fc, color="k", ls=":", lw=0.8)
        ax_p.annotate(
            f"PM {m.pm_deg:.1f}° at {fc:.3g} Hz",
            (fc, -180 + m.pm_deg),
            xytext=(5, 5),
            textcoords="offset points",
            fontsize="small",
        )
        ax_p.plot([fc, fc], [-180, -180 + m.pm_deg], "k-", lw=1.5)
    if np.isfinite(m.gm_db):
        fg = m.gm_w_rad_s / (2 * np.pi)
        ax_m.plot([fg, fg], [0, -m.gm_db], "k-", lw=1.5)
        ax_m.annotate(
            f"GM {m.gm_db:.1f} dB at {fg:.3g} Hz",
            (fg, -m.gm_db),
            xytext=(5, -12),
            textcoords="offset points",
            fontsize="small",
        )
    for ax in axes:
        ax.grid(True, which="both", lw=0.3)
    ax_m.set_ylabel("|L| (dB)")
    ax_p.set_ylabel("phase of L (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_m.legend(fontsize="small")
    ax_m.set_title(
        f"discrete open loop L(e^jωTs), crossover {result.crossover_hz:.3g} Hz "
        f"at {result.design_speed_hz:g} Hz el."
    )
    return ax_m, ax_p


def plot_nyquist(result: TuningResult, ax: Axes | None = None) -> Axes:
    """L from 0 to f_s/2 at every grid speed, −1, the unit circle and the 1/Ms circle.

    A loop that stays outside the circle of radius 1/Ms about −1 has a sensitivity
    peak below Ms (the criterion).
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    for point, loop in zip(result.points, _loops(result), strict=True):
        lw = loop.response(loop_grid(result.params, point.f_e_hz))
        ax.plot(lw.real, lw.imag, label=f"{point.f_e_hz:g} Hz el.")
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    ax.plot(circle.real, circle.imag, "k:", lw=0.5, label="|L| = 1")
    r = 1.0 / result.criteria.ms_max
    ax.plot(-1 + r * circle.real, r * circle.imag, "r--", lw=0.8, label=f"Ms = {1 / r:g}")
    ax.plot(-1, 0, "r+", ms=12)
    ax.set_xlim(-2.5, 1.5)
    ax.set_ylim(-2.5, 1.5)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.set_title("Nyquist (0 to f_s/2)")
    ax.legend(fontsize="small")
    return ax


def plot_steps(result: TuningResult, axes: Any = None) -> tuple[Axes, Axes, Axes]:
    """The verification's steps at every stable grid speed (linear, about each speed).

    Top: the speed-reference step (100 Hz electric) with the reference and the
    ±2 % settling band; middle: V_q; bottom: the speed dip of a 1 mN·m load step.
    """
    plt = _pyplot()
    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    ax_w, ax_v, ax_l = axes
    stable = [(p, lp) for p, lp in zip(result.points, _loops(result), strict=True) if p.stable]
    step = 2 * np.pi * STEP_ELECTRIC_HZ / result.params.motor.gear_ratio
    if stable:
        n = len(stable)
        sim = simulate_steps(
            [lp for _, lp in stable] * 2,
            result.controller,
            horizon_s(2 * np.pi * result.crossover_hz),
            omega_step_rad_s=[step] * n + [0.0] * n,
            load_step_nm=[0.0] * n + [-LOAD_STEP_NM] * n,
        )
        t_ms = sim["t_s"] * 1e3
        for j, (p, _) in enumerate(stable):
            label = f"{p.f_e_hz:g} Hz el."
            ax_w.plot(t_ms, sim["speed_rad_s"][j], label=label)
            ax_v.plot(t_ms, sim["v_q_v"][j])
            ax_l.plot(t_ms, sim["speed_rad_s"][n + j])
        ax_w.axhline(step, color="k", ls="--", lw=0.8, label="reference")
        ax_w.axhspan(step * (1 - SETTLING_BAND), step * (1 + SETTLING_BAND), color="0.85")
        ax_w.legend(fontsize="small")
    for ax in axes:
        ax.grid(True, lw=0.3)
    ax_w.set_ylabel("Ω − Ω0 (rad/s)")
    ax_v.set_ylabel("V_q − V_q0 (V)")
    ax_l.set_ylabel(f"dip, {LOAD_STEP_NM * 1e3:g} mN·m (rad/s)")
    ax_l.set_xlabel("time (ms)")
    ax_w.set_title("speed-reference step (±2 % band shaded) and load step, linear")
    return ax_w, ax_v, ax_l


def write_plots(result: TuningResult, directory: str | Path) -> list[Path]:
    """Write ``bode.png``, ``nyquist.png`` and ``steps.png`` into ``directory`` (atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pad_design.errors import InputError

    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"--plot: cannot create directory {str(directory)!r}: {exc.strerror}"
        ) from None
    written = []
    for name, draw in (("bode.png", plot_bode), ("nyquist.png", plot_nyquist)):
        drawn = draw(result)
        fig = (drawn[0] if isinstance(drawn, tuple) else drawn).figure
        written.append(save_figure(fig, directory / name))
    fig = plot_steps(result)[0].figure
    written.append(save_figure(fig, directory / "steps.png"))
    plt.close("all")
    return written
