"""The preset's tolerance study here and on a two-worker Dask LocalCluster: printed figures.

Runs ``robustness_study`` on the preset (default 1 000 motors, both lever scenarios)
on this machine, then the same study with ``scheduler=`` a ``LocalCluster`` of two
single-threaded worker processes, and prints each one's wall time, the yield, and
whether every sampled value, margin and verdict is equal to the bit.

Run: ``python benchmarks/study_on_cluster.py [--samples N]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1000)
    args = ap.parse_args()

    from distributed import LocalCluster

    from pad_design.params import preset
    from pad_design.robustness import robustness_study

    p = preset()
    t0 = time.perf_counter()
    here = robustness_study(p, samples=args.samples)
    t_here = time.perf_counter() - t0
    print(f"here:    {args.samples} motors in {t_here:7.1f} s, yield {here.yield_fraction:.1%}")
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        t0 = time.perf_counter()
        there = robustness_study(p, samples=args.samples, scheduler=cluster.scheduler_address)
        t_there = time.perf_counter() - t0
    print(f"cluster: {args.samples} motors in {t_there:7.1f} s, yield {there.yield_fraction:.1%}")
    same = np.array_equal(here.sample, there.sample)
    same &= all(np.array_equal(here.margins[k], there.margins[k]) for k in here.margins)
    same &= all(np.array_equal(here.passed[k], there.passed[k]) for k in here.passed)
    print(f"every sample, margin and verdict equal to the bit: {same}")


if __name__ == "__main__":
    main()
