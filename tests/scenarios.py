"""The paper's closed-loop runs under the lever, shared by the tests that judge them.

Fig. 8: V_d = 10 V, 100 Hz electric, 3 s; Fig. 7: V_d = 50 V, 500 Hz, ``channel``
limiting, 4 s; a PI at 13 Hz, the speed ramped in (0.2 s, 0.5 s), the paper's 30 g lever
of 5 cm, horizontal at θ = π/2.
"""

from __future__ import annotations

import math

from pad_design.params import Load, preset
from pad_design.simulation.drive import VectorDrive, tuned_controller
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel

P = preset()
LEVER = Load(0.0, 0.0, 0.03, 0.05, math.pi / 2)
#: name -> (electric Hz, drive settings, duration s, ramp s)
PAPER_CLOSED_LOOPS = {
    "fig8": (100.0, {}, 3.0, 0.2),
    "fig7": (500.0, {"limit_strategy": "channel", "vd_setpoint_v": 50.0}, 4.0, 0.5),
}


def paper_closed_loop(name: str, **simulate_kw):
    """Simulate one of :data:`PAPER_CLOSED_LOOPS` (``simulate_kw``: the integrator)."""
    f_hz, drive_set, duration, ramp = PAPER_CLOSED_LOOPS[name]
    params = P.replace(load={"lever_mass_kg": 0.03}, drive=drive_set)
    ctrl, _ = tuned_controller(params, 13.0, controller="pi")
    ref = 2 * math.pi * f_hz / P.motor.gear_ratio
    drive = VectorDrive(ctrl, lambda t: ref * min(t / ramp, 1.0))
    return simulate(PadModel(P, loads=LEVER), drive, duration, record_every=4, **simulate_kw), ref
