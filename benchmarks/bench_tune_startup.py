"""Startup benchmark: `pad-design tune --bandwidth 13Hz` vs `python -c "import control"`.

Prints the median wall times of several runs and the two ratios the issue
sets: tune / import-control (target ≤ 1.3) and `pad-design --help` (target < 0.5 s).
Run: ``python benchmarks/bench_tune_startup.py [runs]``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time


def _wall_s(argv: list[str], runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(argv, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(runs: int = 7) -> None:
    """Measure and print the medians and the ratios."""
    py = sys.executable
    cli = [py, "-m", "pad_design.cli.main"]
    _wall_s([py, "-c", "import control"], 1)  # warm the file cache
    t_control = _wall_s([py, "-c", "import control"], runs)
    t_tune = _wall_s([*cli, "tune", "--bandwidth", "13Hz"], runs)
    t_help = _wall_s([*cli, "--help"], runs)
    print(f"runs per command            : {runs}")
    print(f"python -c 'import control'  : {t_control:.3f} s (median)")
    print(f"pad-design tune --bandwidth 13Hz: {t_tune:.3f} s (median)")
    print(f"pad-design --help           : {t_help:.3f} s (median, target < 0.5 s)")
    print(f"ratio tune / import control : {t_tune / t_control:.2f} (target ≤ 1.3)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
