"""``pad-design faults``: the fault campaign, in closed loop with the simulator."""

from __future__ import annotations

import argparse

from pad_design.cli._common import (
    add_output_options,
    announce_compile,
    check_outputs,
    make_dir,
    say,
    write_json,
)
from pad_design.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``faults`` subcommand."""
    p = sub.add_parser(
        "faults",
        help="inject faults into the simulated rig in closed loop (Python and C steps)",
        description="Run the named fault scenarios (NaN reference, encoder glitches, a stuck "
        "or reversed encoder, counter wraps, alignment under the lever, a saturated channel, "
        "the supply halved, an over-torque) on Fig. 8's rig with the supervisor's clear and "
        "re-alignment, on the Python step and the firmware's C; print the criteria and a "
        "table. Exit 1 when any scenario fails.",
    )
    p.add_argument("--params", metavar="FILE", help="parameter TOML (default: embedded preset)")
    p.add_argument("--scenarios", default=None, help="comma list of scenario names (default: all)")
    p.add_argument(
        "--steps", default="python,c", help="comma list of python, c (default python,c)"
    )
    p.add_argument("--format", default="float", help="float (default) or qN: the fixed-point twin")
    p.add_argument(
        "--firmware",
        metavar="DIR",
        help="run DIR's pad_controller.c (tune --header DIR/pad_gains.h --reference-c DIR)",
    )
    p.add_argument("--list", action="store_true", help="list the scenarios and what they model")
    add_output_options(p, "write faults.png (speed and fault word of every scenario) into DIR")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the campaign; 0 when every scenario passes, 1 otherwise."""
    from pad_design.firmware.campaign import SCENARIOS, STEPS, fault_campaign
    from pad_design.params import load_params

    if args.list:
        for s in SCENARIOS:
            print(f"{s.name:14} expect {s.expect:6} {'' if s.holdable else '(cannot be held) '}"
                  f"{s.models}")  # fmt: skip
        return 0
    check_outputs(args, inputs=(("--params", args.params),), plot_names=("faults.png",))
    names = None
    if args.scenarios is not None:
        names = [n.strip() for n in args.scenarios.split(",") if n.strip()]
        known = {s.name for s in SCENARIOS}
        bad = [n for n in names if n not in known]
        if bad or not names:
            raise InputError(
                f"--scenarios {args.scenarios!r}: unknown {', '.join(bad) or '(empty)'}; "
                f"allowed {', '.join(sorted(known))}"
            )
    steps = [s.strip() for s in args.steps.split(",") if s.strip()]
    if not steps or any(s not in STEPS for s in steps):
        raise InputError(f"--steps {args.steps!r}: allowed {', '.join(STEPS)}")
    fmt = args.format.strip().lower()
    q_bits = None
    if fmt != "float":
        if not (fmt.startswith("q") and fmt[1:].isdigit() and 8 <= int(fmt[1:]) <= 30):
            raise InputError(f"--format {args.format!r}: allowed float or q8 ... q30")
        q_bits = int(fmt[1:])
    params = load_params(args.params)
    announce_compile(args)
    campaign = fault_campaign(names, steps, q_bits, args.firmware, params)
    say(args, campaign.table())
    if args.json:
        write_json(args, campaign.to_dict())
    if args.plot:
        from pad_design.io import save_figure

        say(args, f"wrote {save_figure(campaign.plot(), make_dir(args.plot) / 'faults.png')}")
    return 0 if campaign.passed else 1
