"""Speed of the nonlinear simulator (issue 4, section 7): printed figures, not a timed test.

Prints
  1. the JIT compile time (fresh cache, in a subprocess) and the cached load time,
  2. one 0.5 s vector-control trajectory: median wall time of several, after warm-up,
  3. a 1 000-point × 0.5 s open-loop pull-out map (one batch, ``pullout_map``),
  4. the per-trajectory speed-up over scipy ``solve_ivp`` (RK45, one call per
     control interval, rtol 1e-6) on the same model's derivative, in batch.

Run: ``python benchmarks/bench_simulation.py``
"""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def compile_time_s() -> float:
    """Compile every kernel with an empty numba cache, in a fresh interpreter."""
    with tempfile.TemporaryDirectory() as cache:
        code = "from pad_design.simulation import integrate; print(integrate.warm_up())"
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    from pad_design.params import Load, preset
    from pad_design.simulation import integrate
    from pad_design.simulation.drive import VectorDrive, tuned_controller
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.simulation.sweep import pullout_map

    print(f"JIT compile (empty cache)           {compile_time_s():8.2f} s")
    print(f"kernel load from cache              {integrate.warm_up():8.3f} s")

    p = preset()
    k = p.motor.gear_ratio
    ctrl, _ = tuned_controller(p, 13.0)
    ref = 2 * math.pi * 100 / k

    def one():
        return simulate(PadModel(p), VectorDrive(ctrl, lambda t: ref * min(t / 0.05, 1.0)), 0.5)

    one()
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        one()
        times.append(time.perf_counter() - t0)
    t_one = statistics.median(times)
    print(f"one 0.5 s vector trajectory         {t_one:8.3f} s (median of 7; target ≤ 0.2 s)")

    volts = np.linspace(30.0, 50.0, 10)
    freqs = np.linspace(20.0, 200.0, 10)
    loads = [
        (
            f"lever {m * 1e3:.0f} g",
            Load(
                torque_nm=0.0,
                inertia_kgm2=0.0,
                lever_mass_kg=m,
                lever_length_m=0.05,
                lever_zero_angle_rad=math.pi / 2,
            ),
        )
        for m in np.linspace(0.005, 0.035, 10)
    ]
    t0 = time.perf_counter()
    rows = pullout_map(p, volts, freqs, loads, ("open",), duration_s=0.5)
    t_map = time.perf_counter() - t0
    n_pass = sum(r.passed for _, r, *_ in rows)
    print(
        f"pull-out map {len(rows)} points × 0.5 s     {t_map:8.2f} s "
        f"({n_pass} synchronous; target ≤ 10 s on 2 cores)"
    )

    # solve_ivp on the same model: replay a recorded voltage sequence, one call per period
    from scipy.integrate import solve_ivp

    model = PadModel(p)
    res = simulate(model, VectorDrive(ctrl, ref), 0.05)
    v_x, v_y = res["v_x"][:, 0], res["v_y"][:, 0]
    x = model.initial_state(0.0, 0.0, p.drive.vd_setpoint_v)[:, 0]
    buf = np.empty((model.n_state, 1))
    ts = p.drive.sample_time_s
    t0 = time.perf_counter()
    for i in range(v_x.size):

        def f(t, y, i=i):
            model.rhs(t, y[:, None], v_x[i : i + 1], v_y[i : i + 1], buf)
            return buf[:, 0].copy()

        x = solve_ivp(f, (i * ts, (i + 1) * ts), x, method="RK45", rtol=1e-6).y[:, -1]
    t_ivp = (time.perf_counter() - t0) * (0.5 / res.duration_s)
    per_traj = t_map / len(rows)
    print(f"solve_ivp, one 0.5 s trajectory     {t_ivp:8.2f} s (extrapolated from 50 ms)")
    print(
        f"speed-up per trajectory in batch    {t_ivp / per_traj:8.0f} × "
        f"({per_traj * 1e3:.1f} ms per trajectory in the map; target ≥ 50×)"
    )


if __name__ == "__main__":
    main()
