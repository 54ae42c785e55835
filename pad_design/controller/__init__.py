"""The discrete vector-control step: the one implementation of the controller.

Used by the time-domain verification, the nonlinear simulator, and as the
reference that the generated C controller is proven against bit for bit. The
arithmetic lives in the pure array functions ``measure_f32``,
``speed_law_f32``, ``electric_angle_f32``, ``sincos_core_f32`` and
``step_f32``; :class:`SpeedController` calls them with numpy, and the
simulator runs the firmware's C step that mirrors them bit for bit. It
computes in float32 exactly as the firmware does (a C2000's FPU is single
precision), with its own sine/cosine so that Python and C agree to the bit.

One step, at sample n (period T_s):

1. speed from encoder counts: ``Ω_meas = Δcounts · 2π / (CPR · T_s)``
   (a backward difference, wrap-safe on 32-bit counters);
2. speed law (paper sec. IV-B): ``I += Ki·T_s·(Ω_ref − Ω_meas)``,
   ``V_q = Kp·e + I`` (Kp = 0 for the paper's integral controller), with the
   integrator clamped so that V_q stays within its limit (anti-windup);
   with a V_d schedule (:class:`~pad_design.controller.vd_schedule.VdSchedule`), V_d is then
   read from its table at (|Δcounts|, |V_q|) (``vd_schedule_f32``);
3. electric angle ``α = k θ mod 2π`` from counts, in integer arithmetic
   (CPR/k is not an integer: 224.7 counts per electric revolution), plus half
   a count (floor() quantisation reads θ half a count low on average, which
   with V_d would cost ``G V_d sin(kπ/CPR)`` of torque), advanced by
   ``Ω_meas · k · (delay + ½) · T_s`` when angle compensation is on, so that
   the dq voltage is applied at the rotor angle it was computed for;
4. the inverse transform (12) (corrected) to (V_x, V_y), and the limit.

The integral of the speed error computed this way is exactly ``Ki (θ_ref − θ)``
(backward-Euler integral of a backward-difference speed): the loop is a
proportional position loop on encoder counts.

:meth:`SpeedController.fixed_point` gives the same step in exact integer
arithmetic (:class:`FixedPointController`: Q-format voltages and gains, an
exact electric angle, Q30 sine/cosine), which the generated fixed-point C
controller mirrors operation for operation.

The package holds one concept per module: :mod:`pad_design.controller.float_step` (the float32
arithmetic as pure array functions, the reference of the C step the simulator runs),
:mod:`pad_design.controller.speed_controller` (:class:`SpeedController`, its settings
and state) and :mod:`pad_design.controller.fixed_step` (the same step in exact integer
arithmetic).
"""

from pad_design.controller.fixed_step import (
    FixedPointController,
    FixedPointState,
    round_shift,
    sincos_q30,
    sincos_q30_constants,
)
from pad_design.controller.float_step import sincos_f32
from pad_design.controller.speed_controller import ControllerState, SpeedController

__all__ = [
    "ControllerState",
    "FixedPointController",
    "FixedPointState",
    "SpeedController",
    "round_shift",
    "sincos_f32",
    "sincos_q30",
    "sincos_q30_constants",
]
