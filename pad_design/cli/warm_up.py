"""``pad-design warm-up``: load the simulator's C core now (building it if its sources
changed since the install) and run each drive kind once."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``warm-up`` subcommand."""
    p = sub.add_parser(
        "warm-up",
        help="load the simulator's C core now (built at install)",
        description="Load the nonlinear simulator's C core (built by pip install; rebuilt "
        "into the cache when its sources changed since) and run each drive kind once.",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Load (or build) and say how long it took."""
    from pad_design.simulation.integrate import warm_up
    from pad_design.simulation.kernel import is_compiled

    cached = is_compiled()
    seconds = warm_up()
    if not args.quiet:
        how = "loaded" if cached else "built from its sources and loaded"
        print(f"simulator core {how} in {seconds:.1f} s")
    return 0
