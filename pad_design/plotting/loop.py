"""Loop figures of a :class:`~pad_design.tuning.TuningResult`: Bode, Nyquist, step responses.

matplotlib is imported inside :func:`write_plots` with the Agg backend, so
importing this module stays cheap.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pad_design.io import atomic_open
from pad_design.loop import DiscreteLoop
from pad_design.plant import sampled_plant_matrices
from pad_design.verification import STEP_ELECTRIC_HZ, horizon_s, loop_grid, simulate_steps

if TYPE_CHECKING:
    from pad_design.tuning import TuningResult

__all__ = ["write_plots"]


def write_plots(result: TuningResult, directory: Path) -> list[Path]:
    """Write ``bode.png``, ``nyquist.png`` and ``steps.png`` into ``directory``.

    Every grid speed is drawn; the step responses are the linear speed-reference
    steps of the verification (stable points only).
    """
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
    params, ctrl = result.params, result.controller
    loops = [
        DiscreteLoop(sampled_plant_matrices(params, 2 * np.pi * p.f_e_hz), ctrl)
        for p in result.points
    ]
    written = []

    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    fig_n, ax_n = plt.subplots(figsize=(6, 6))
    for point, loop in zip(result.points, loops, strict=True):
        w = loop_grid(params, point.f_e_hz)
        lw = loop.response(w)
        label = f"{point.f_e_hz:g} Hz el."
        ax_m.semilogx(w / (2 * np.pi), 20 * np.log10(np.abs(lw)), label=label)
        ax_p.semilogx(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(lw))), label=label)
        ax_n.plot(lw.real, lw.imag, label=label)
    ax_m.axhline(0, color="k", lw=0.5)
    ax_p.axhline(-180, color="k", lw=0.5)
    ax_m.set_ylabel("|L| (dB)")
    ax_p.set_ylabel("phase L (deg)")
    ax_p.set_xlabel("frequency (Hz)")
    ax_m.legend(fontsize="small")
    ax_m.set_title(f"discrete open loop, crossover {result.crossover_hz:.3g} Hz")
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    ax_n.plot(circle.real, circle.imag, "k:", lw=0.5)
    ax_n.plot(-1, 0, "r+", ms=12)
    ax_n.set_xlim(-2.5, 1.5)
    ax_n.set_ylim(-2.5, 1.5)
    ax_n.set_xlabel("Re L")
    ax_n.set_ylabel("Im L")
    ax_n.set_title("Nyquist (0 to f_s/2)")
    ax_n.legend(fontsize="small")
    for f, name in ((fig, "bode.png"), (fig_n, "nyquist.png")):
        path = directory / name
        with atomic_open(path, "wb") as fh:
            f.savefig(fh, format="png", dpi=110)
        plt.close(f)
        written.append(path)

    stable = [(p, lp) for p, lp in zip(result.points, loops, strict=True) if p.stable]
    fig_s, (ax_w, ax_v) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    if stable:
        step = 2 * np.pi * STEP_ELECTRIC_HZ / params.motor.gear_ratio
        sim = simulate_steps(
            [lp for _, lp in stable],
            ctrl,
            horizon_s(2 * np.pi * result.crossover_hz),
            omega_step_rad_s=step,
        )
        for j, (p, _) in enumerate(stable):
            ax_w.plot(sim["t_s"] * 1e3, sim["speed_rad_s"][j], label=f"{p.f_e_hz:g} Hz el.")
            ax_v.plot(sim["t_s"] * 1e3, sim["v_q_v"][j])
        ax_w.legend(fontsize="small")
    ax_w.set_ylabel("Ω deviation (rad/s)")
    ax_v.set_ylabel("V_q (V)")
    ax_v.set_xlabel("time (ms)")
    ax_w.set_title("speed-reference step (linear, around each operating speed)")
    path = directory / "steps.png"
    with atomic_open(path, "wb") as fh:
        fig_s.savefig(fh, format="png", dpi=110)
    plt.close(fig_s)
    written.append(path)
    return written
