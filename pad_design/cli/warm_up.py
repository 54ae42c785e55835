"""``pad-design warm-up``: compile the simulator's kernels now (once per install)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``warm-up`` subcommand."""
    p = sub.add_parser(
        "warm-up",
        help="compile the simulator's numba kernels now (once per install)",
        description="Compile (or load from the on-disk cache) every kernel of the nonlinear "
        "simulator, so that the first 'simulate' or 'pullout-map' starts at once.",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Compile and say how long it took."""
    from pad_design.simulation.integrate import warm_up
    from pad_design.simulation.kernel import is_compiled

    cached = is_compiled()
    seconds = warm_up()
    if not args.quiet:
        how = "loaded from the cache" if cached else "compiled"
        print(f"simulator kernels {how} in {seconds:.1f} s")
    return 0
