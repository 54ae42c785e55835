"""The simulator's C core against its targets (issue 24): printed figures, one run.

Prints, all measured in this one run (ratios against comparators measured here):
  1. the first ``pad-design simulate`` in a fresh process with an empty cache (the
     install's build of the core is loaded; nothing compiles): wall time, target ≤ 3 s;
  2. what building the core adds to ``pip install`` (the compile of csrc/ alone), target
     ≤ 30 s; and the installed size of pad-design with its runtime dependencies
     (benchmarks/install_size.py), target ≤ 400 MiB;
  3. one 0.5 s vector-control trajectory (median of 9): the fixed-step RK4 (10 substeps)
     and the error-controlled step at the loosest tolerance whose final θ and Ω are within
     twice its error against an 80-substep reference; target ≤ 3 ms;
  4. a 1 000-point × 0.5 s batch (vector control, 2–25 rad/s, in contact) against the C
     comparator of the same model (benchmarks/c_comparator.py, gcc -O2, one core, RK4 at
     20 substeps): the error-controlled step at a tolerance whose median final-state error
     against 80 substeps is within the comparator's, on one thread and on two; targets
     ≥ 3× the comparator on one core, two cores ≥ 1.8× one;
  5. ``simulate --firmware DIR`` (the shipped reference in the loop) against the built-in
     run, one trajectory; target ≤ 1.2×;
  6. the peak memory (max RSS) of a pull-out map streamed to Parquet, in a subprocess
     (default 10⁵ points × 0.1 s: the memory of a map is its chunks', not its length);
     target ≤ 1 GiB (``--map-points 0`` skips it).

Run: ``python benchmarks/bench_core.py [--batch N] [--map-points N] [--map-duration S]``.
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


def _median_time(fn, repeat: int = 9) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--map-points", type=int, default=100_000)
    ap.add_argument("--map-duration", type=float, default=0.1)
    args = ap.parse_args()

    import c_comparator
    import install_size

    from pad_design.firmware.header import HeaderInputs, render_header
    from pad_design.firmware.reference import write_reference_sources
    from pad_design.params import preset
    from pad_design.simulation import build, kernel
    from pad_design.simulation.drive import Ramp, VectorDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.tuning import tune

    print(f"machine: {os.cpu_count()} CPUs; core threads {kernel.get_num_threads()}")

    # 1. the first simulate, a fresh process and an empty cache
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PAD_DESIGN_CACHE_DIR": cache}
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-m", "pad_design.cli.main", "simulate"],
            env=env,
            capture_output=True,
            text=True,
        )
        t_first = time.perf_counter() - t0
        built = any(Path(cache).iterdir())
    print(
        f"first pad-design simulate (fresh process, empty cache)  {t_first:7.2f} s    "
        f"target ≤ 3 s: {_verdict(t_first <= 3.0 and res.returncode in (0, 1))}"
        + ("  (it compiled the core: the install's build is stale)" if built else "")
    )

    # 2. what the core adds to pip install, and the install's size
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        build.compile_library(
            [build.SOURCE_DIR / s for s in build.CORE_SOURCES],
            [build.SOURCE_DIR],
            Path(out) / "core.so",
            [build.hash_define(build.source_hash())],
        )
        t_compile = time.perf_counter() - t0
    print(
        f"compiling the core (what pip install adds)              {t_compile:7.2f} s    "
        f"target ≤ 30 s: {_verdict(t_compile <= 30)}"
    )
    names = install_size.runtime_closure("pad-design")
    import importlib.metadata as md

    total = sum(install_size.installed_bytes(md.distribution(n)) for n in names) / 2**20
    print(
        f"installed size with its runtime dependencies            {total:7.1f} MiB  "
        f"target ≤ 400 MiB: {_verdict(total <= 400)}"
    )

    p = preset()
    tuning = tune(p, bandwidth_hz=13.0)
    ctl = tuning.controller

    # 3. one trajectory
    def one(**kw):
        return simulate(PadModel(p), VectorDrive(ctl, Ramp(17.0, 0.0, 0.1)), 0.5, **kw)

    ref = one(substeps=80).final_state[4:6, 0]
    err10 = np.abs(one(substeps=10).final_state[4:6, 0] - ref)
    t10 = _median_time(lambda: one(substeps=10))
    print(
        f"one 0.5 s trajectory, RK4 10 substeps                   {t10 * 1e3:7.2f} ms   "
        f"(|Δθ|, |ΔΩ| against 80 substeps: {err10[0]:.1e} rad, {err10[1]:.1e} rad/s)"
    )
    tol_one = next(
        tol
        for tol in (3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6)
        if np.all(np.abs(one(tolerance=tol).final_state[4:6, 0] - ref) <= 2 * err10)
    )
    err = np.abs(one(tolerance=tol_one).final_state[4:6, 0] - ref)
    t_one = _median_time(lambda: one(tolerance=tol_one))
    print(
        f"one 0.5 s trajectory, error-controlled (tol {tol_one:.0e})"
        f"          {t_one * 1e3:7.2f} ms"
        f"   ({err[0]:.1e} rad, {err[1]:.1e} rad/s)  target ≤ 3 ms: {_verdict(t_one <= 3e-3)}"
    )

    # 4. a batch against the C comparator at equal accuracy
    refs = np.linspace(2.0, 25.0, args.batch)

    def batch(**kw):
        model = PadModel(p, refs.size)
        return simulate(model, VectorDrive(ctl, Ramp(refs, 0.0, 0.1)), 0.5, record_every=0, **kw)

    ts = p.drive.sample_time_s
    exe = c_comparator.build(tuning)
    c20, t_c = c_comparator.run_c(exe, refs, 0.5, ts, substeps=20)
    reference = batch(substeps=80).final_state[4]
    c_times = [t_c]
    c_err = float(np.median(np.abs(c20[:, 0] - reference)))
    print(f"C comparator: median |Δθ| against 80 substeps {c_err:.1e} rad")
    saved = kernel.get_num_threads()
    rates = {}
    try:
        kernel.set_num_threads(1)
        tol_map = next(
            tol
            for tol in np.geomspace(1e-4, 1e-7, 13)
            if np.median(np.abs(batch(tolerance=tol).final_state[4] - reference)) <= c_err
        )
        # three rounds, the comparator and each thread count in turn (the machine's speed
        # drifts: the ratios are of medians taken side by side)
        times = {}
        for _ in range(3):
            for threads in sorted({1, min(2, os.cpu_count() or 1)}):
                kernel.set_num_threads(threads)
                t0 = time.perf_counter()
                run = batch(tolerance=tol_map)
                times.setdefault(threads, []).append(time.perf_counter() - t0)
                if threads == 1:
                    first = run
                else:
                    same = np.array_equal(first.final_state, run.final_state)
            c_times.append(c_comparator.run_c(exe, refs, 0.5, ts, substeps=20)[1])
        rates = {k: refs.size / statistics.median(v) for k, v in times.items()}
        if len(rates) > 1:
            print(f"  1 thread and 2 threads give the same states: {same}")
    finally:
        kernel.set_num_threads(saved)
    c_rate = refs.size / statistics.median(c_times)
    print(
        f"C comparator, RK4 20 substeps, 1 core                   {c_rate:7.1f} /s    "
        "(median of 4 runs)"
    )
    m_err = float(np.median(np.abs(first.final_state[4] - reference)))
    print(
        f"  the batch, error-controlled (tol {tol_map:.0e}): median |Δθ| {m_err:.1e} rad; "
        f"contact lost in {int((first.contact_losses > 0).sum())} of {refs.size}"
    )
    for threads, rate in rates.items():
        print(
            f"pad-design, {threads} thread(s)                                {rate:7.1f} /s    "
            f"= {rate / c_rate:5.2f}× C   target ≥ 3×: {_verdict(rate / c_rate >= 3.0)}"
        )
    if len(rates) == 2:
        print(
            "two cores against one                                    "
            f"{rates[2] / rates[1]:7.2f}×"
            f"     target ≥ 1.8×: {_verdict(rates[2] / rates[1] >= 1.8)}"
        )

    # 5. the firmware in the loop
    with tempfile.TemporaryDirectory() as fw:
        inputs = HeaderInputs.from_tuning(tuning, "benchmarks/bench_core.py")
        (Path(fw) / "pad_gains.h").write_text(render_header(inputs))
        write_reference_sources(fw)
        sil_drive = VectorDrive(ctl, Ramp(17.0, 0.0, 0.1), firmware_dir=fw)  # compiles once

        def sil():
            d = VectorDrive(ctl, Ramp(17.0, 0.0, 0.1), firmware_dir=fw)
            return simulate(PadModel(p), d, 0.5)

        # measured side by side (the machine's speed drifts over the benchmark's minutes)
        t_sil, t_built_in = [], []
        for _ in range(9):
            t_sil.append(_median_time(sil, 1))
            t_built_in.append(_median_time(lambda: one(substeps=10), 1))
        ratio = statistics.median(t_sil) / statistics.median(t_built_in)
        same = np.array_equal(sil().final_state, one(substeps=10).final_state)
        del sil_drive
    print(
        f"simulate --firmware DIR against the built-in run         {ratio:7.2f}×"
        f"     target ≤ 1.2×: {_verdict(ratio <= 1.2)}  (same states: {same})"
    )

    # 6. the peak memory of a large map, streamed
    if args.map_points > 0:
        with tempfile.TemporaryDirectory() as out:
            path = os.path.join(out, "map.parquet")
            cmd = [sys.executable, "-c", _MAP_SCRIPT, str(args.map_points),
                   str(args.map_duration), path]  # fmt: skip
            res = subprocess.run(cmd, capture_output=True, text=True, check=True)
            n, t_map, rss_kib = res.stdout.split()
            size = os.path.getsize(path)
        rss = int(rss_kib) * 1024
        print(
            f"{int(n)}-point × {args.map_duration:g} s map to Parquet, peak RSS      "
            f"{rss / 2**30:7.3f} GiB ({float(t_map):.0f} s, file {size / 2**20:.1f} MiB)   "
            f"target ≤ 1 GiB: {_verdict(rss <= 2**30)}"
        )


if __name__ == "__main__":
    main()
