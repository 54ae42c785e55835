"""The fault campaign: named faults injected into the simulated rig, in closed loop, on the
controller step as Python runs it and as the firmware's C runs it (float or Q\\ *N*).

Every scenario starts from the paper's Fig. 8 rig (the 30 g lever of 5 cm hanging at
θ = 0, a PI tuned for 13 Hz, V_d = 10 V, the speed ramped to 100 Hz electric in 0.2 s),
injects one fault, and lets a supervisor do what firmware does: 0.1 s after a fault
latches it clears it (``pad_ctrl_clear_fault``); when the clear asks for an alignment
(an encoder fault) it runs one (``pad_ctrl_align_step``) and closes the loop again. After
:data:`MAX_CLEARS` clears the fault stays latched: the safe state.

The pass criteria (:class:`Criteria`), printed with the table:

* **no runaway**: |Ω| never above 1.5 |Ω_ref| plus one count per sample;
* **at most one tooth slipped**, except in a scenario no drive can hold, which must end
  with the fault latched;
* **a fault latched when, and only when, the scenario warrants it**;
* **recovered**: a holdable scenario ends in closed loop, its mean speed over the last
  0.25 s within 20 % of the reference; the time from the injection to the loop closed
  for good is reported.

Written here rather than with a test framework's parametrisation because users run it:
``pad-design faults`` (table, JSON, plots, exit 1 when a scenario fails) and
:func:`fault_campaign`.
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from pad_design.controller.alignment import (
    ALIGN_RUNNING,
    AlignmentState,
    align_logic,
    align_output_f32,
)
from pad_design.controller.fixed_step import round_shift, sincos_q30
from pad_design.controller.float_step import (
    FAULT_NEEDS_ALIGNMENT,
    fault_names,
    step_f32,
)
from pad_design.errors import InputError
from pad_design.params import Load, PadParams, preset

__all__ = [
    "CLEAR_DELAY_S",
    "MAX_CLEARS",
    "SCENARIOS",
    "Criteria",
    "FaultCampaign",
    "Scenario",
    "ScenarioResult",
    "fault_campaign",
]

#: the supervisor clears a latched fault this long after it latched
CLEAR_DELAY_S = 0.1
#: and gives up (the fault stays latched: the safe state) after this many clears
MAX_CLEARS = 3
#: the rig: Fig. 8's lever (30 g at 5 cm, hanging at θ = 0), 100 Hz electric
LEVER = Load(0.0, 0.0, 0.03, 0.05, math.pi / 2)
REFERENCE_HZ = 100.0
RAMP_S = 0.2
DURATION_S = 3.0
T_INJECT_S = 1.5


@dataclass(frozen=True)
class Scenario:
    """One injected fault.

    Parameters
    ----------
    name, models
        Its name and what it models (one line each).
    expect
        ``"fault"``: a fault must latch; ``"none"``: none may; ``"either"``.
    holdable
        False: no controller can hold it; the run must then end with the fault latched.
    drive
        Drive settings of this scenario's rig (``PadParams.replace(drive=...)``).
    encoder_zero_counts
        What the counter reads at θ = 0 (near a wrap: the wrap scenarios).
    theta0_rad
        The shaft angle at the start (the lever's angle from hanging).
    align
        The run starts with the alignment instead of an aligned controller.
    window_s
        The injection's length, from :data:`T_INJECT_S` (0: one sample).
    ref_value
        The speed reference during the window (NaN, ±inf).
    glitch_counts
        Added to the counter's reading for one sample.
    stuck
        The reading frozen during the window.
    reversed_encoder
        The counter counts down as the shaft turns forward (the whole run).
    supply_factor
        The amplifiers' limit times this during the window.
    channel_rail
        Channel x driven to its +limit during the window.
    torque_nm
        An extra load torque from the injection on (N·m).
    """

    name: str
    models: str
    expect: str = "none"
    holdable: bool = True
    drive: tuple[tuple[str, object], ...] = ()
    encoder_zero_counts: int = 0
    theta0_rad: float = 0.0
    align: bool = False
    window_s: float = 0.0
    ref_value: float | None = None
    glitch_counts: int = 0
    stuck: bool = False
    reversed_encoder: bool = False
    supply_factor: float = 1.0
    channel_rail: bool = False
    torque_nm: float = 0.0


SCENARIOS: tuple[Scenario, ...] = (
    Scenario("nominal", "no fault: the rig as it is (the reference run)"),
    Scenario("ref_nan", "a NaN speed reference for 10 ms (a broken set-point path)",
             "fault", window_s=0.01, ref_value=math.nan),
    Scenario("ref_+inf", "+inf speed reference for 10 ms", "fault", window_s=0.01,
             ref_value=math.inf),
    Scenario("ref_-inf", "-inf speed reference for 10 ms", "fault", window_s=0.01,
             ref_value=-math.inf),
    Scenario("glitch_1", "one reading 1 count off (noise: not detectable, harmless)",
             glitch_counts=1),
    Scenario("glitch_40", "one reading 40 counts off (beyond the verified top rate)",
             "fault", glitch_counts=40),
    Scenario("glitch_225", "one reading an electric turn off", "fault", glitch_counts=225),
    Scenario("glitch_10000", "one reading a quarter revolution off", "fault",
             glitch_counts=10_000),
    Scenario("stuck_10ms", "the reading frozen for 10 ms (shorter than the stuck check)",
             "either", window_s=0.01, stuck=True),
    Scenario("stuck_100ms", "the reading frozen for 100 ms", "fault", window_s=0.1,
             stuck=True),
    Scenario("reversed", "the encoder wired backwards, found by the alignment", "fault",
             holdable=False, align=True, reversed_encoder=True),
    Scenario("wrap_16bit", "a 16-bit counter, crossing its wrap under load",
             drive=(("counter_bits", 16),), encoder_zero_counts=2**15 - 3000),
    Scenario("wrap_32bit", "a 32-bit counter starting 3000 counts below 2^31",
             encoder_zero_counts=2**31 - 3000),
    Scenario("modulus_cpr", "a counter that counts 0 .. CPR-1 (eQEP QPOSMAX = CPR-1)",
             drive=(("counter_modulus", 40_000),), encoder_zero_counts=39_000),
    Scenario("align_0deg", "the alignment with the lever hanging (θ0 = 0)", align=True),
    Scenario("align_45deg", "the alignment with the lever released at 45°", align=True,
             theta0_rad=math.pi / 4),
    Scenario("align_90deg", "the alignment with the lever released horizontal", align=True,
             theta0_rad=math.pi / 2),
    Scenario("channel_rail", "channel x at its +limit for 5 ms (a stuck amplifier)",
             "either", window_s=0.005, channel_rail=True),
    Scenario("supply_half", "the amplifiers' limit halved for 50 ms", "either",
             window_s=0.05, supply_factor=0.5),
    Scenario("over_torque", "a 30 mN·m load step: twice what the motor can give", "fault",
             holdable=False, torque_nm=-0.03),
)  # fmt: skip
