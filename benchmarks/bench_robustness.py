"""Speed of a tolerance study (issue 15 §2): printed figures, not a timed test.

Prints
  1. the Fig. 8 lever scenario (3 s) for N different motors in one batch
     (``PadModel(motors=...)``) against the same N motors run one at a time, and the ratio;
  2. the linear verification (PM, GM, Ms, contact margin over the grid) per motor;
  3. a whole ``robustness_study`` of N motors (both scenarios), wall time and per motor.

Run: ``python benchmarks/bench_robustness.py [N]`` (default 64).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np


def main() -> None:
    from pad_design.params import preset
    from pad_design.robustness import (
        LEVER,
        SCENARIOS,
        default_tolerances,
        robustness_study,
        sample_motors,
    )
    from pad_design.simulation.drive import VectorDrive, tuned_controller
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.tuning import tune
    from pad_design.verification import DEFAULT_SPEEDS_HZ

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 64
    p = preset()
    _, sets = sample_motors(p, default_tolerances(p), n, seed=0)
    sc = SCENARIOS[0]
    nominal = p.replace(load=LEVER, drive={"vd_setpoint_v": sc.vd_v})
    ctrl, _ = tuned_controller(nominal, 13.0, controller="pi")
    ref = 2 * math.pi * sc.frequency_hz / p.motor.gear_ratio

    def drive():
        return VectorDrive(ctrl, lambda t: ref * min(t / sc.ramp_s, 1.0))

    simulate(PadModel(nominal), drive(), 0.05)  # compile / load the kernels first
    t0 = time.perf_counter()
    batch = simulate(PadModel(nominal, n, motors=[s.motor for s in sets]), drive(), sc.duration_s)
    t_batch = time.perf_counter() - t0
    k = min(n, 8)  # single runs of the first k motors, scaled to n
    t0 = time.perf_counter()
    for s in sets[:k]:
        one = simulate(PadModel(nominal.replace(motor=s.motor)), drive(), sc.duration_s)
    t_single = (time.perf_counter() - t0) / k * n
    same = np.array_equal(one["theta"][:, 0], batch["theta"][:, k - 1])
    print(f"lever scenario, {n} motors × {sc.duration_s:g} s:")
    print(f"  one batch           {t_batch:8.2f} s  ({t_batch / n * 1e3:.1f} ms per motor)")
    print(f"  one at a time       {t_single:8.2f} s  (from {k} runs)")
    print(f"  batch speed-up      {t_single / t_batch:8.1f} ×   (bit-identical: {same})")
    from pad_design.robustness import linear_checks

    controller = tune(p, bandwidth_hz=13.0).controller
    t0 = time.perf_counter()
    for s in sets[:k]:
        linear_checks(s, controller, DEFAULT_SPEEDS_HZ)
    print(f"linear checks        {(time.perf_counter() - t0) / k * 1e3:8.1f} ms per motor")
    t0 = time.perf_counter()
    res = robustness_study(p, samples=n, seed=0)
    wall = time.perf_counter() - t0
    print(f"robustness_study     {wall:8.2f} s for {n} motors ({wall / n * 1e3:.0f} ms per motor)")
    lo, hi = res.yield_interval()
    print(f"  yield {res.yield_fraction:.1%}, 95 % interval {lo:.1%} – {hi:.1%}")


if __name__ == "__main__":
    main()
