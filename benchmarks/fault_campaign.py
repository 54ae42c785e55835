"""The fault campaign's figures that docs/firmware.md states, printed from one run.

1. the whole campaign on the numpy step and the firmware's C (float32): its table, and how
   many scenarios pass on each; the Q24 C step's count and its failing scenarios;
2. the nominal rig's speed swing with the 13 Hz PI against the campaign's 20 Hz one (the
   lever's torque against the integral loop's position stiffness);
3. the teeth a lever released at 45° slips while the alignment searches for its angle;
4. how long the paper's lever released horizontal drives the shaft back at the start of
   the loop, while the integrator builds (the stall fault's time must exceed it);
5. a NaN reference, a 40-count glitch and a 10 ms stuck encoder injected at ten phases
   over a turn of the lever (0.5 to 2.3 s): how many pass, and how many slip a tooth (the
   reference fault's stop is closed loop; the encoder faults' open loop).

Run: ``python benchmarks/fault_campaign.py`` (about 8 minutes on 2 cores).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pad_design.firmware import campaign as fc
from pad_design.params import preset
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.tuning import tune


def main() -> None:
    p = preset()
    camp = fc.fault_campaign()
    print(camp.table())
    for step in fc.STEPS:
        mine = [r for r in camp.results if r.step == step]
        print(f"{step}: {sum(r.passed for r in mine)} of {len(mine)} scenarios pass")
    q24 = [r for r in fc.fault_campaign(steps=("c",), q_bits=24).results]
    print(f"q24 c: {sum(r.passed for r in q24)} of {len(q24)} pass; failing: "
          f"{', '.join(r.scenario.name for r in q24 if not r.passed) or 'none'}")  # fmt: skip

    def at_13hz(params, drive=()):
        rig = params.replace(load={"lever_mass_kg": 0.03, "lever_length_m": 0.05})
        return tune(rig, 13.0, controller="pi", speeds_hz=(0.0, fc.REFERENCE_HZ)).controller

    nominal = [s for s in fc.SCENARIOS if s.name == "nominal"]
    r13 = fc.run_scenarios(nominal, "c", controller_fn=at_13hz)[0]
    r20 = fc.run_scenarios(nominal, "c")[0]
    print(f"nominal |Omega|/ref peak: 13 Hz PI {r13.max_speed_ratio:.2f}, "
          f"{fc.BANDWIDTH_HZ:g} Hz PI {r20.max_speed_ratio:.2f}")  # fmt: skip
    align = [r for r in camp.results if r.step == "c" and r.scenario.name == "align_45deg"]
    print(f"align_45deg: {align[0].teeth_while_searching} teeth slipped while searching")

    # the backdrive at the start: the stall count's longest run, the fault itself off
    ctl = replace(fc.rig_controller(p), stall_time_s=1e3)
    drive = fc.SupervisedDrive(ctl, nominal, "c")
    simulate(PadModel(p, 1, loads=fc.LEVER), drive, 1.0, theta0_rad=np.array([math.pi / 2]),
             record_every=0)  # fmt: skip
    longest = int(np.max(drive.log_stall))
    print(f"lever released horizontal: no forward count for {longest * ctl.ts_s:.3f} s "
          f"(the stall fault at {fc.rig_controller(p).stall_time_s:g} s)")  # fmt: skip

    times = np.round(np.linspace(0.5, 2.3, 10), 2)
    for name in ("ref_nan", "glitch_40", "stuck_10ms"):
        base = next(s for s in fc.SCENARIOS if s.name == name)
        runs = fc.run_scenarios([replace(base, name=f"{name}@{t}", t_inject_s=float(t))
                                 for t in times], "c")  # fmt: skip
        slipped = [f"{t:g}" for t, r in zip(times, runs, strict=True) if r.teeth_slipped > 1]
        print(f"{name} at ten phases (0.5-2.3 s): {sum(r.passed for r in runs)} of 10 pass; "
              f"a slip at {', '.join(slipped) or 'none'}")  # fmt: skip


if __name__ == "__main__":
    main()
