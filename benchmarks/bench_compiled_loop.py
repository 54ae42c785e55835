"""The whole-trajectory compiled loop against its targets (issue 15 §1): printed figures.

Prints, all measured in this one run:
  1. one 0.5 s vector-control trajectory (median of 7, after warm-up); target ≤ 10 ms;
  2. a 1 000-point × 0.5 s batch (vector control, speeds 2–25 rad/s, all in contact) on
     one thread and on every core, against the C comparator of the same model
     (benchmarks/c_comparator.py: sympy's C printer, gcc -O2, one core), as throughput
     ratios; targets ≥ 1.0× on one core, ≥ 1.7× on two; and that the two agree;
  3. the first ``pad-design simulate`` with an empty compile cache, in a subprocess:
     its wall time and whether it printed a progress line while compiling; target ≤ 5 s
     or a progress line;
  4. the peak memory (max RSS) of a 10⁵-point pull-out map streamed to Parquet, in a
     subprocess; target ≤ 1 GiB.

Run: ``python benchmarks/bench_compiled_loop.py [--map-points N] [--map-duration S]``
(defaults 100000 points × 0.1 s: the memory of a map is its chunks', not its length).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

_MAP_SCRIPT = """
import resource, sys, time
import numpy as np
from pad_design.params import preset
from pad_design.simulation.sweep import pullout_map
n, duration, path = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
p = preset()
volts = np.linspace(20.0, 50.0, 100)
freqs = np.linspace(20.0, 200.0, max(n // 100, 1))
t0 = time.perf_counter()
points = pullout_map(p, volts, freqs, [("free", p.load)], ("open",), duration_s=duration,
                     ramp_s=min(0.1, duration / 2), keep_traces=False, parquet=path)
print(len(points), time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map-points", type=int, default=100_000)
    ap.add_argument("--map-duration", type=float, default=0.1)
    ap.add_argument("--batch", type=int, default=1000)
    args = ap.parse_args()

    import c_comparator
    import numba

    from pad_design.params import preset
    from pad_design.simulation.drive import Ramp, VectorDrive
    from pad_design.simulation.integrate import simulate, warm_up
    from pad_design.simulation.model import PadModel
    from pad_design.tuning import tune

    cores = numba.config.NUMBA_NUM_THREADS
    print(f"machine: {os.cpu_count()} CPUs, numba threads {cores}")
    warm_up()
    p = preset()
    tuning = tune(p, bandwidth_hz=13.0)
    ctl = tuning.controller

    # 1. one trajectory
    def one():
        t0 = time.perf_counter()
        simulate(PadModel(p), VectorDrive(ctl, Ramp(17.0, 0.0, 0.1)), 0.5)
        return time.perf_counter() - t0

    one()
    t_one = statistics.median(one() for _ in range(7))
    print(
        f"one 0.5 s trajectory                 {t_one * 1e3:8.2f} ms   target ≤ 10 ms: "
        f"{_verdict(t_one <= 0.010)}"
    )

    # 2. a batch against the C comparator of the same model
    refs = np.linspace(2.0, 25.0, args.batch)
    exe = c_comparator.build(tuning)
    c_out, t_c = c_comparator.run_c(exe, refs, 0.5, p.drive.sample_time_s)
    c_rate = refs.size / t_c
    rates = {}
    for threads in sorted({1, cores}):
        numba.set_num_threads(threads)
        model = PadModel(p, refs.size)
        t0 = time.perf_counter()
        run = simulate(model, VectorDrive(ctl, Ramp(refs, 0.0, 0.1)), 0.5, record_every=8)
        rates[threads] = refs.size / (time.perf_counter() - t0)
        if threads == 1:
            first = run
        else:
            same = np.array_equal(first.final_state, run.final_state)
            print(f"1 thread and {threads} threads give the same states: {same}")
    numba.set_num_threads(cores)
    dtheta = np.max(np.abs(c_out[:, 0] - first.final_state[4]))
    print(
        f"C comparator (gcc -O2, 1 core)       {c_rate:8.1f} trajectories/s "
        f"(max |θ_C − θ| {dtheta:.1e} rad; contact lost in {int((first.contact_losses > 0).sum())}"
        f" of {refs.size})"
    )
    for threads, rate in rates.items():
        target = 1.0 if threads == 1 else 1.7
        print(
            f"pad-design, {threads} thread(s)              {rate:8.1f} trajectories/s = "
            f"{rate / c_rate:5.2f}× C   target ≥ {target:.1f}×: "
            f"{_verdict(rate / c_rate >= target)}"
        )
    if cores < 2:
        print("(one core only: the two-core target was not measured)")

    # 3. first simulate with an empty cache
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-m", "pad_design.cli.main", "simulate", "--duration", "0.1s"],
            env=env,
            capture_output=True,
            text=True,
        )
        t_first = time.perf_counter() - t0
    line = next((ln for ln in res.stderr.splitlines() if "compiling" in ln), None)
    print(
        f"first simulate, empty cache          {t_first:8.2f} s    target ≤ 5 s or a progress "
        f"line: {_verdict(t_first <= 5 or line is not None)}"
        + (f" (it printed: {line.strip()!r})" if line else "")
    )

    # 4. peak memory of a large map, streamed
    with tempfile.TemporaryDirectory() as out:
        path = os.path.join(out, "map.parquet")
        res = subprocess.run(
            [
                sys.executable,
                "-c",
                _MAP_SCRIPT,
                str(args.map_points),
                str(args.map_duration),
                path,
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        n, t_map, rss_kib = res.stdout.split()
        size = os.path.getsize(path)
    rss = int(rss_kib) * 1024
    print(
        f"{int(n)}-point × {args.map_duration:g} s map to Parquet  {rss / 2**30:8.3f} GiB "
        "peak RSS "
        f"({float(t_map):.0f} s, file {size / 2**20:.1f} MiB)   target ≤ 1 GiB: "
        f"{_verdict(rss <= 2**30)}"
    )


if __name__ == "__main__":
    main()
