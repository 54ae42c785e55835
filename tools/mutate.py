"""Mutation testing of pad-design: plant plausible bugs one at a time, see which tests catch them.

Run: ``python tools/mutate.py`` (about 15–25 minutes on 2 cores; not part of CI), or
``python tools/mutate.py --only plant`` for one module's mutants, ``--list`` to print them.

Why a small runner of its own rather than mutmut or cosmic-ray: the bugs worth planting
here are domain bugs (Hz read as rad/s, d against d + ½ samples, floor against round,
peak against peak-to-peak, a CRC span, a Q rounding, a sign in an equation) that generic
operators do not produce, and a kill must be told apart by *what* caught it. Each mutant
is one exact text replacement (it must match exactly once); it is applied to a scratch
copy of the repository, and that module's behavioural tests run there with the golden
and pinned-string tests deselected (``GOLDEN``): a mutant killed only by a stored file
or a pinned string counts as a survivor (they stay as extra guards). The scratch copy is
imported first (``PYTHONPATH``); the runner checks that it is.

Prints the score per module and every survivor with its reason line.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: tests that compare with a stored file or a pinned figure: extra guards, not a kill
GOLDEN = (
    "test_golden_default_header",
    "test_pad_design_tune_writes_the_golden_default_header",
)
#: modules that only compare committed files with their regeneration (staleness)
GOLDEN_MODULES = ("tests/test_generated.py",)


@dataclass(frozen=True)
class Mutant:
    """One planted bug: replace ``old`` by ``new`` in ``path``; ``tests`` catch it."""

    module: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str


T_PLANT = (
    "tests/test_plant.py",
    "tests/test_engaged_plant_vs_simulator.py",
    "tests/test_tuning.py",
)
T_IDENT = ("tests/test_identification.py",)
T_CORE = (
    "tests/test_core.py",
    "tests/test_adaptive_step.py",
    "tests/test_compiled_loop.py",
    "tests/test_simulation_numerics.py",
)
T_ROBUST = ("tests/test_robustness.py",)
T_CONTACT = (
    "tests/test_contact.py",
    "tests/test_engaged_plant_vs_simulator.py",
    "tests/test_preset_consistency.py",
    "tests/test_cli_tune.py",
)
T_TUNE = (
    "tests/test_tuning.py",
    "tests/test_cli_tune.py",
    "tests/test_margins.py",
    "tests/test_engaged_plant_vs_simulator.py",
)
T_CTRL = (
    "tests/test_controller.py",
    "tests/test_firmware_header.py",
    "tests/test_firmware_c.py",
    "tests/test_firmware_fixed.py",
    "tests/test_simulation_numerics.py",
    "tests/test_simulation_validation.py",
    "tests/test_engaged_plant_vs_simulator.py",
)
T_SIM = (
    "tests/test_core.py",
    "tests/test_simulation_report.py",
    "tests/test_simulation_numerics.py",
    "tests/test_adaptive_step.py",
    "tests/test_simulation_validation.py",
    "tests/test_engaged_plant_vs_simulator.py",
    "tests/test_cli_simulate.py",
)
T_FW = (
    "tests/test_firmware_header.py",
    "tests/test_firmware_c.py",
    "tests/test_firmware_cli.py",
    "tests/test_firmware_fixed.py",
)
T_UNITS = (
    "tests/test_units.py",
    "tests/test_params.py",
    "tests/test_cli_tune.py",
    "tests/test_cli_simulate.py",
    "tests/test_hostile_input.py",
)
T_FAULTS = ("tests/test_firmware_faults.py", "tests/test_firmware_integrity.py")
T_PARAMS = (
    "tests/test_params.py",
    "tests/test_preset_consistency.py",
    "tests/test_plant.py",
    "tests/test_simulation_validation.py",
)
T_DERIV = ("tests/test_derivation.py", "tests/test_plant.py")
T_SAFETY = ("tests/test_fault_campaign.py", "tests/test_firmware_faults.py")

P = "pad_design/"
MUTANTS: tuple[Mutant, ...] = (
    # ---- safety: the fault rules of issue 25, judged by the campaign's verdicts
    Mutant(
        "safety",
        P + "controller/speed_controller.py",
        '"hold_v": float(self.v_limit_v if self.fault_hold_v is None else self.fault_hold_v),',
        '"hold_v": 0.0,',
        T_SAFETY,
        "the fault reaction writes every output 0",
    ),
    Mutant(
        "safety",
        P + "controller/speed_controller.py",
        "return self.max_delta_change_counts or 2**31 - 1",
        "return 2**31 - 1",
        T_SAFETY,
        "no check of the count rate's change (a 40-count glitch passes)",
    ),
    Mutant(
        "safety",
        P + "controller/float_step.py",
        "return (np.asarray(fault) != 0) & (np.asarray(hold_rate) != 0)",
        "return np.asarray(fault) != np.asarray(fault)",
        T_SAFETY,
        "a clear accepted while the reaction's stop still turns",
    ),
    Mutant(
        "safety",
        P + "controller/speed_controller.py",
        "return max(int(self.fault_stop_decel_q16 or DEFAULT_STOP_DECEL_Q16), 1)",
        "return 2**30",
        T_SAFETY,
        "the reaction freezes the vector at speed (no stop)",
    ),
    Mutant(
        "safety",
        P + "controller/speed_controller.py",
        "stall_time_s: float = 0.3",
        "stall_time_s: float = 300.0",
        T_SAFETY,
        "no stall fault (an over-torque never latches)",
    ),
    Mutant(
        "safety",
        P + "controller/alignment.py",
        "forward = 2 * moved >= c.align_direction_counts",
        "forward = moved == moved",
        T_SAFETY,
        "no direction check in the alignment",
    ),
    Mutant(
        "safety",
        P + "controller/alignment.py",
        "den = controller.align_inv_ratio_f32 - co  # > 0: 1/r > 1",
        "den = controller.align_inv_ratio_f32 + co  # > 0: 1/r > 1",
        T_SAFETY,
        "the load angle's 1/r - cos d with the wrong sign",
    ),
    Mutant(
        "safety",
        P + "controller/speed_controller.py",
        '"ref_max": min(float(self.omega_ref_max_rad_s), FLOAT32_MAX),',
        '"ref_max": FLOAT32_MAX,',
        T_SAFETY,
        "the reference not clamped to the verified range",
    ),
    Mutant(
        "safety",
        P + "controller/float_step.py",
        "ramp = np.asarray(fault_new) == FAULT_REFERENCE",
        "ramp = np.asarray(fault_new) == 255",
        T_SAFETY,
        "a reference fault takes the open-loop stop (the loop not kept closed)",
    ),
    Mutant(
        "safety",
        P + "controller/float_step.py",
        "rate0 = np.where(fault_new == FAULT_REFERENCE, hold_rate, rate0)",
        "rate0 = rate0",
        T_SAFETY,
        "a reference fault's stop starts at the measured rate, not the last reference",
    ),
    # ---- plant: the sampled engaged plant
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "self.advance = (self.delay + 0.5) if d.angle_compensation",
        "self.advance = (self.delay + 1.0) if d.angle_compensation",
        T_PLANT,
        "angle advance d + 1 instead of d + ½ samples",
    ),
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "self.j_r = m.shaft_inertia_kgm2 + params.load.total_inertia_kgm2",
        "self.j_r = m.shaft_inertia_kgm2",
        T_PLANT,
        "load inertia left out of the period map",
    ),
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "alpha_j = alpha_app + step_app * ((j + 0.5) / m - 0.5)",
        "alpha_j = alpha_app + step_app * (j / m - 0.5)",
        T_PLANT,
        "output update j at the start of its share instead of its middle",
    ),
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "step = self.k * (theta - theta_prev) if self.compensation",
        "step = (theta - theta_prev) if self.compensation",
        T_PLANT,
        "update turn in shaft instead of electric rad (k missing)",
    ),
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "return params.motor.coulomb_nm * float(np.sign(omega_e_rad_s))",
        "return -params.motor.coulomb_nm * float(np.sign(omega_e_rad_s))",
        T_PLANT,
        "Coulomb torque sign in the operating point",
    ),
    Mutant(
        "plant",
        P + "plant.py",
        "c_mat = np.array([[float(dfn_domega), 0.0], [1.0, 0.0], [0.0, 1.0]])",
        "c_mat = np.array([[2 * float(dfn_domega), 0.0], [1.0, 0.0], [0.0, 1.0]])",
        T_PLANT,
        "centrifugal sensitivity doubled",
    ),
    Mutant(
        "plant",
        P + "plant.py",
        "    return abs(torque(h) - torque(-h)) / (2 * h)",
        "    return abs(torque(h) - torque(-h)) / h",
        (*T_PLANT, "tests/test_tuning.py"),
        "asymmetry stiffness: central difference over h, not 2h",
    ),
    Mutant(
        "plant",
        P + "sampled_plant.py",
        "f_n_sum = f_n_sum + (0.5 * f_n if i == n_sub - 1 else f_n)",
        "f_n_sum = f_n_sum + f_n",
        T_PLANT,
        "F_N mean: trapezoid end weight 1 instead of ½",
    ),
    Mutant(
        "plant",
        P + "plant.py",
        "    b[2:4, :] = acc[:, 4:]",
        "    b[2:4, :] = acc[::-1, 4:]",
        T_PLANT,
        "free ring: x and y inputs swapped",
    ),
    # ---- contact margin
    Mutant(
        "contact",
        P + "contact.py",
        "        lo -= (adv + 0.5) * count",
        "        lo -= adv * count",
        T_CONTACT,
        "encoder band without the half count",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "        half = 0.5 * omega_e_rad_s * ts / m",
        "        half = omega_e_rad_s * ts / m",
        T_CONTACT,
        "hold half-width doubled (ω_e T_s)",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "        adv = delay + (m - 0.5) / m",
        "        adv = delay + 0.5",
        T_CONTACT,
        "largest advance of m updates taken as d + ½",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "theta = np.array([0.0, 0.0, 0.5 * math.pi, 0.5 * math.pi]) / k",
        "theta = np.array([0.0, 0.0, 0.0, 0.0]) / k",
        T_CONTACT,
        "worst stiffness axis not checked",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "return params.load.torque_nm - params.load.lever_torque_amplitude_nm",
        "return params.load.torque_nm + params.load.lever_torque_amplitude_nm",
        T_CONTACT,
        "the lever's worst torque taken as driving",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "return self.carries_load and bool(self.margin_load_n >= self.margin_n)",
        "return self.carries_load and bool(self.margin_load_n >= 0.0)",
        T_CONTACT,
        "contact criterion ignores the margin",
    ),
    # ---- tuning and verification
    Mutant(
        "tuning",
        P + "tuning.py",
        "    omega_e = 2 * math.pi * design_speed_hz\n    loop = DiscreteLoop(",
        "    omega_e = design_speed_hz\n    loop = DiscreteLoop(",
        T_TUNE,
        "design speed read as rad/s (Hz taken for rad/s)",
    ),
    Mutant(
        "tuning",
        P + "tuning.py",
        "ratio_s = rc.inertia_kgm2 / rc.damping_nms if controller",
        "ratio_s = rc.damping_nms / rc.inertia_kgm2 if controller",
        T_TUNE,
        "PI ratio B/J, not J/B",
    ),
    Mutant(
        "tuning",
        P + "tuning.py",
        "return (c.kp_v_s_per_rad + c.ki_v_per_rad * c.ts_s) * one_count_rad_s",
        "return c.kp_v_s_per_rad * one_count_rad_s",
        T_TUNE,
        "count ripple without the Ki·T_s term",
    ),
    Mutant(
        "tuning",
        P + "tuning.py",
        "BANDWIDTH_CAP_FRACTION = 0.1",
        "BANDWIDTH_CAP_FRACTION = 0.2",
        T_TUNE,
        "bandwidth cap f_s/5",
    ),
    Mutant(
        "verification",
        P + "verification.py",
        "SETTLING_BAND = 0.02",
        "SETTLING_BAND = 0.05",
        T_TUNE,
        "settling band 5 %",
    ),
    Mutant(
        "verification",
        P + "verification.py",
        "        speed[:, k] = omega_meas",
        "        speed[:, k] = omega[:, k]",
        T_TUNE,
        "step metrics on the sample-instant speed, not the mean",
    ),
    Mutant(
        "verification",
        P + "verification.py",
        "        gamma = float(np.max(np.abs(m_resp)) * (asym + mesh))",
        "        gamma = float(np.max(np.abs(m_resp)) * asym)",
        T_TUNE,
        "small-gain index without the mesh's stiffness",
    ),
    Mutant(
        "verification",
        P + "verification.py",
        "STEP_ELECTRIC_HZ = 100.0",
        "STEP_ELECTRIC_HZ = 50.0",
        T_TUNE,
        "Fig. 6 step at 50 Hz electric",
    ),
    Mutant(
        "verification",
        P + "verification.py",
        "        return bool(abs(self.steady_vq_v) <= self.vq_limit_v)",
        "        return True",
        T_TUNE,
        "steady V_q never checked against the limit",
    ),
    Mutant(
        "margins",
        P + "margins.py",
        "    sens = 1.0 / np.abs(1.0 + lw)",
        "    sens = 1.0 / np.abs(1.0 - lw)",
        T_TUNE,
        "sensitivity of positive feedback",
    ),
    # ---- controller (float and fixed point)
    Mutant(
        "controller",
        P + "controller/speed_controller.py",
        '"speed_scale": 2.0 * math.pi / (self.counts_per_rev * self.ts_s),',
        '"speed_scale": 2.0 * math.pi / self.counts_per_rev,',
        T_CTRL,
        "speed scale without T_s",
    ),
    Mutant(
        "controller",
        P + "controller/speed_controller.py",
        '"angle_offset": math.pi * self.gear_ratio / self.counts_per_rev,',
        '"angle_offset": 2 * math.pi * self.gear_ratio / self.counts_per_rev,',
        T_CTRL,
        "a whole count of offset instead of half",
    ),
    Mutant(
        "controller",
        P + "controller/speed_controller.py",
        "            self.gear_ratio * (self.delay_samples + 0.5) * self.ts_s",
        "            self.gear_ratio * (self.delay_samples + 1.0) * self.ts_s",
        T_CTRL,
        "float advance d + 1 samples",
    ),
    Mutant(
        "controller",
        P + "controller/float_step.py",
        "integ_new = np.minimum(np.maximum(integ + ki_ts * err, -vq_lim - p), vq_lim - p)",
        "integ_new = np.minimum(np.maximum(integ + ki_ts * err, -vq_lim + p), vq_lim - p)",
        T_CTRL,
        "anti-windup lower clamp sign",
    ),
    Mutant(
        "controller",
        P + "controller/speed_controller.py",
        "math.sqrt(max(self.v_limit_v**2 - vd_top**2, 0.0))",
        "math.sqrt(max(self.v_limit_v**2 + vd_top**2, 0.0))",
        T_CTRL,
        "circle limit with +V_d²",
    ),
    Mutant(
        "controller",
        P + "controller/float_step.py",
        "        d = ((raw + half) % (half + half)) - half",
        "        d = raw",
        T_CTRL,
        "no 32-bit wrap of the count difference",
    ),
    Mutant(
        "controller",
        P + "controller/fixed_step.py",
        "half_counts = 2 * ((m * k) % cpr) + k  #",
        "half_counts = 2 * ((m * k) % cpr)  #",
        T_CTRL,
        "fixed point without the half count",
    ),
    Mutant(
        "controller",
        P + "controller/fixed_step.py",
        "    return (x + (np.int64(1) << np.int64(shift - 1))) >> np.int64(shift)",
        "    return x >> np.int64(shift)",
        T_CTRL,
        "Q rounding by truncation",
    ),
    Mutant(
        "controller",
        P + "controller/float_step.py",
        "_PIO2_LO = F32(-4.371139000186243e-08)",
        "_PIO2_LO = F32(4.371139000186243e-08)",
        T_CTRL,
        "sin/cos range reduction constant sign",
    ),
    # ---- the load model
    Mutant(
        "model",
        P + "simulation/csrc/pad_equations.h",
        "    return -gravity_m_s2*lever_length_m*lever_mass_kg*cos(lever_zero_angle_rad - theta)",
        "    return gravity_m_s2*lever_length_m*lever_mass_kg*cos(lever_zero_angle_rad - theta)",
        (*T_SIM, "tests/test_preset_consistency.py"),
        "lever torque sign",
    ),
    Mutant(
        "model",
        P + "simulation/csrc/pad_equations.h",
        "*cos(lever_zero_angle_rad - theta) + torque_nm;",
        "*sin(lever_zero_angle_rad - theta) + torque_nm;",
        T_SIM,
        "lever torque phase",
    ),
    # the mesh A(θ) as the simulator's core evaluates it (printed into pad_equations.h; the
    # derivative takes the _sc variant, the impact and the tracked relative angle the other)
    Mutant(
        "model",
        P + "simulation/csrc/pad_equations.h",
        "    out[1] = error_rad*k*cos(k*theta + phase_rad) + k;",
        "    out[1] = -error_rad*k*cos(k*theta + phase_rad) + k;",
        (*T_SIM, "tests/test_contact.py", "tests/test_tuning.py"),
        "mesh: the ratio κ = A'(θ) with the wrong sign of its ripple",
    ),
    Mutant(
        "model",
        P + "simulation/csrc/pad_equations.h",
        "    out[0] = error_rad*sin_a + k*theta;",
        "    out[0] = -error_rad*sin_a + k*theta;",
        (*T_SIM, "tests/test_contact.py", "tests/test_engaged_plant_vs_simulator.py"),
        "mesh: the angle error's sign against its ratio κ (A ≠ ∫κ)",
    ),
    Mutant(
        "model",
        P + "simulation/csrc/pad_equations.h",
        "    out[2] = -error_rad*pow(k, 2)*sin_a;",
        "    out[2] = 0.0*sin_a;",
        (*T_SIM, "tests/test_contact.py"),
        "mesh: the κ' = A''(θ) term dropped",
    ),
    # and as the linear plant and the contact margin evaluate it (_equations.py)
    Mutant(
        "model",
        P + "_equations.py",
        "        error_rad*k*numpy.cos(k*theta + phase_rad) + k,",
        "        -error_rad*k*numpy.cos(k*theta + phase_rad) + k,",
        (*T_PLANT, *T_CONTACT),
        "plant: the mesh ratio κ with the wrong sign of its ripple",
    ),
    Mutant(
        "contact",
        P + "contact.py",
        "        lo -= params.motor.transmission_error_rad\n",
        "        lo -= 0.0 * params.motor.transmission_error_rad\n",
        T_CONTACT,
        "contact margin without the mesh's angle error on one side",
    ),
    # ---- simulator core (csrc/pad_core.c)
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "    double kappa = mesh[1], j = PM(m, PAD_M_J_SHAFT);",
        "    double kappa = p[PAD_P_K], j = PM(m, PAD_M_J_SHAFT);",
        T_SIM,
        "impact: momentum along the mesh with k instead of κ",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "    x[5] = (j * x[5] + kappa * l_ring) / (j + m_t * (kappa * rho) * (kappa * rho));",
        "    x[5] = (j * x[5] + l_ring) / (j + m_t * (kappa * rho) * (kappa * rho));",
        T_SIM,
        "impact: ring momentum without the gear ratio",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "    double teeth = nearbyint(SUM(m, PAD_S_REL_ANGLE) / (2.0 * PAD_PI));",
        "    double teeth = trunc(SUM(m, PAD_S_REL_ANGLE) / (2.0 * PAD_PI));",
        T_SIM,
        "teeth slipped truncated instead of the nearest tooth",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "static double margin(double f_n) { return f_n; }",
        "static double margin(double f_n) { return f_n - 0.05; }",
        T_SIM,
        "separation 50 mN early",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "    *t_loss = -PM(m, PAD_M_B_VISC) * omega -\n",
        "    *t_loss = -PM(m, PAD_M_B_VISC) * omega +\n",
        T_SIM,
        "Coulomb friction drives the shaft",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "        if (r1 >= rho) { /* back in contact",
        "        if (r1 >= 1.02 * rho) { /* back in contact",
        T_SIM,
        "re-engagement 2 % late",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "        out[8] = d * (rho * w) * (rho * w) - t_loss * omega;",
        "        out[8] = 2 * d * (rho * w) * (rho * w) - t_loss * omega;",
        T_SIM,
        "ring damping counted twice in the energy",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "        CNT(m, PAD_C_NET_TEETH) += (int64_t)teeth;",
        "        CNT(m, PAD_C_NET_TEETH) -= (int64_t)teeth;",
        T_SIM,
        "net slip sign reversed",
    ),
    Mutant(
        "kernel",
        P + "simulation/csrc/pad_core.c",
        "p[PAD_P_N], p[PAD_P_D_X],\n                             p[PAD_P_D_Y], acc);",
        "p[PAD_P_N], p[PAD_P_D_Y],\n                             p[PAD_P_D_X], acc);",
        (*T_SIM, "tests/test_simulation_validation.py"),
        "free ring: axis dampings swapped",
    ),
    # ---- the core's own numerics and its step (csrc/)
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "        double sd = dl * (1.0 - d2 * (1.0 / 6) *",
        "        double sd = dl * (1.0 - d2 * (1.0 / 3) *",
        T_CORE,
        "sin α by the angle sum: the cubic term of sin(ε sin u) doubled",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "-17253.0 / 339200, 22.0 / 525, -1.0 / 40};",
        "-17253.0 / 339200, 22.0 / 525, 0.0};",
        T_CORE,
        "error-controlled step: the error estimate without its last stage",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "        if (!(err <= 1.0) && step > 1e-9 * ts) {",
        "        if (!(err <= 30.0) && step > 1e-9 * ts) {",
        T_CORE,
        "error-controlled step: steps 30× over the tolerance accepted",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "        double part = tau * step, fn_part;",
        "        double part = step, fn_part;",
        T_CORE,
        "error-controlled step: an event taken at the step's end, not located",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "    if (g->counter_modulus > 0) {",
        "    if (g->counter_modulus < 0) {",
        T_CORE,
        "the step fed a modular counter's raw count",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.c",
        "                gains_vd.vd = (float)schedule(run, 1, n, b);",
        "                gains_vd.vd = run->gains->vd;",
        T_CORE,
        "V_d per member and sample ignored by the core's step",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_sil.c",
        "    pad_ctrl_step(&s, counts, omega_ref, &o);\n    PAD_CORE_CTRL_OUT(s, ctrl);",
        "    pad_ctrl_step(&s, counts, omega_ref, &o);\n    PAD_CORE_CTRL_OUT(s, ctrl);\n"
        "    ctrl->fault = 0U;",
        T_CORE,
        "software in the loop: the firmware's latched fault dropped between steps",
    ),
    Mutant(
        "core",
        P + "simulation/csrc/pad_core.h",
        "    double y = round(ldexp((double)omega_ref, q_bits));",
        "    double y = trunc(ldexp((double)omega_ref, q_bits));",
        T_CORE,
        "fixed-point step: the speed reference truncated to QN, not rounded",
    ),
    # ---- report and drive
    Mutant(
        "report",
        P + "simulation/report.py",
        "STALL_SPEED_FRACTION = 0.5",
        "STALL_SPEED_FRACTION = 0.3",
        T_SIM,
        "stall threshold 30 % of the target",
    ),
    Mutant(
        "report",
        P + "simulation/report.py",
        "TRACKING_TOLERANCE = 0.05",
        "TRACKING_TOLERANCE = 0.2",
        T_SIM,
        "tracking within 20 %",
    ),
    Mutant(
        "report",
        P + "simulation/report.py",
        "return th0 + 2 * math.pi * math.ceil((theta_start_rad - th0) / (2 * math.pi))",
        "return th0 + 2 * math.pi * math.floor((theta_start_rad - th0) / (2 * math.pi))",
        T_SIM,
        "lever's worst angle behind the start",
    ),
    # the drive as the core's whole-trajectory loop runs it (csrc/pad_core.c member_trajectory)
    Mutant(
        "drive",
        P + "simulation/csrc/pad_core.c",
        "(int64_t)floor(theta * ts_cpr)",
        "(int64_t)nearbyint(theta * ts_cpr)",
        T_SIM,
        "encoder rounds instead of floor",
    ),
    Mutant(
        "drive",
        P + "simulation/drive.py",
        "turn = step[None, :] * ((np.arange(m)[:, None] + 0.5) / m - 0.5)",
        "turn = step[None, :] * (np.arange(m)[:, None] / m - 0.5)",
        T_SIM,
        "output updates at the start of their share",
    ),
    Mutant(
        "drive",
        P + "simulation/csrc/pad_core.c",
        "ENV(PAD_E_PSI) = psi + two_pi_ts * schedule(",
        "ENV(PAD_E_PSI) = psi + 0.5 * two_pi_ts * schedule(",
        T_SIM,
        "open-loop phase advances at half the frequency",
    ),
    Mutant(
        "drive",
        P + "simulation/csrc/pad_core.c",
        "            v_x = clip(v_x, v_lim);\n            v_y = clip(v_y, v_lim);\n            ENV",
        "            v_x = clip(v_x, 2 * v_lim);\n            v_y = clip(v_y, 2 * v_lim);\n            ENV",
        T_SIM,
        "open loop: amplifier limit read as peak-to-peak",
    ),
    Mutant(
        "drive",
        P + "simulation/csrc/pad_core.c",
        "        if (delay > 0) { /* the output computed now",
        "        if (delay > 1) { /* the output computed now",
        T_SIM,
        "compiled loop: one sample of delay dropped",
    ),
    Mutant(
        "drive",
        P + "simulation/csrc/pad_core.c",
        "        if (out_l) {\n            run->limit_steps[b] += 1;",
        "        if (limited) {\n            run->limit_steps[b] += 1;",
        T_SIM,
        "compiled loop: time in the limit counted before the delay",
    ),
    Mutant(
        "drive",
        P + "simulation/drive.py",
        "    rows = [np.asarray(schedule(n * ts_s), float) for n in range(n_total)]",
        "    rows = [np.asarray(schedule((n + 1) * ts_s), float) for n in range(n_total)]",
        T_SIM,
        "a user schedule tabulated one sample late",
    ),
    # ---- firmware
    Mutant(
        "firmware",
        P + "qformat.py",
        "return np.copysign(np.floor(np.abs(x) + 0.5), x)",
        "return np.floor(x + 0.5)",
        T_FW,
        "Q rounding half up, not away from zero",
    ),
    Mutant(
        "firmware",
        P + "firmware/header.py",
        '    body = "".join(line for line in text.splitlines(keepends=True) if not line.startswith(define))',
        '    body = "".join(line for line in text.splitlines(keepends=True) if not line.startswith("#define"))',
        T_FW,
        "CRC skips every #define",
    ),
    Mutant(
        "firmware",
        P + "firmware/templates/pad_controller.c",
        "    angle = angle + PAD_ANGLE_OFFSET_RAD; /* the middle of the count */",
        "    /* offset dropped */",
        T_FW,
        "C float step without the half-count offset",
    ),
    Mutant(
        "firmware",
        P + "firmware/templates/pad_controller_q.c",
        "    a = 2 * (int64_t)e_counts + PAD_GEAR_RATIO;",
        "    a = 2 * (int64_t)e_counts;",
        T_FW,
        "C fixed step without the half count",
    ),
    # ---- units and parameters
    Mutant(
        "units",
        P + "units.py",
        '"force": {"N": 1.0, "mN": 1e-3},',
        '"force": {"N": 1.0, "mN": 1e-6},',
        T_UNITS,
        "mN read as µN",
    ),
    Mutant(
        "units",
        P + "units.py",
        '"rpm": _TWO_PI / 60.0,',
        '"rpm": 1.0 / 60.0,',
        T_UNITS,
        "rpm without 2π",
    ),
    Mutant("units", P + "units.py", '"Vpp": 0.5,', '"Vpp": 1.0,', T_UNITS, "Vpp read as peak"),
    Mutant(
        "params",
        P + "params.py",
        "return self.total_mass_kg * (2 * math.pi * self.f_x_hz) ** 2",
        "return self.total_mass_kg * (math.pi * self.f_x_hz) ** 2",
        T_PARAMS,
        "K_x without the 2 of 2π",
    ),
    Mutant(
        "params",
        P + "params.py",
        "return 2 * self.zeta_x * self.total_mass_kg * 2 * math.pi * self.f_x_hz",
        "return self.zeta_x * self.total_mass_kg * 2 * math.pi * self.f_x_hz",
        T_PARAMS,
        "damping d_x = ζ M ω (factor 2 lost)",
    ),
    Mutant(
        "params",
        P + "params.py",
        "return self.lever_mass_kg * self.lever_length_m**2",
        "return self.lever_mass_kg * self.lever_length_m",
        T_PARAMS,
        "lever inertia m L",
    ),
    Mutant(
        "preset",
        P + "data/pad7344.toml",
        "viscous_nms = { value = 1.5e-4,",
        "viscous_nms = { value = 1.8e-4,",
        (*T_PARAMS, "tests/test_simulation_validation.py", "tests/test_tuning.py"),
        "viscous loss 20 % higher (an assumed value: which claim pins it?)",
    ),
    Mutant(
        "preset",
        P + "data/pad7344.toml",
        "force_factor_n_per_v = { value = 0.1203,",
        "force_factor_n_per_v = { value = 0.1092,",
        (
            *T_PARAMS,
            "tests/test_simulation_validation.py",
            "tests/test_engaged_plant_vs_simulator.py",
        ),
        "force factor 9 % low (the calibrated value)",
    ),
    # ---- the derivation and its generated code
    Mutant(
        "equations",
        P + "_equations.py",
        "return k**2*m_t*omega**2*rho + k_x*rho*numpy.sin(k*theta)**2 - k_x*rho - k_y*rho*numpy.sin(k*theta)**2 + n*v_d\n",
        "return k*m_t*omega**2*rho + k_x*rho*numpy.sin(k*theta)**2 - k_x*rho - k_y*rho*numpy.sin(k*theta)**2 + n*v_d\n",
        T_PLANT + T_CONTACT + ("tests/test_preset_consistency.py",),
        "(13a) centrifugal term with k, not k²",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "+ k*n*rho*v_q + torque)/(j_r + k**2*m_t*rho**2)",
        "+ n*rho*v_q + torque)/(j_r + k**2*m_t*rho**2)",
        T_PLANT + T_SIM,
        "(13b) drive gain Nρ, not kNρ",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        v_d*numpy.cos(alpha) - v_q*numpy.sin(alpha),\n        v_d*numpy.sin(alpha) + v_q*numpy.cos(alpha),",
        "        v_d*numpy.cos(alpha) + v_q*numpy.sin(alpha),\n        -v_d*numpy.sin(alpha) + v_q*numpy.cos(alpha),",
        T_PLANT + T_SIM,
        "the printed (transposed) transform (12)",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "return k**2*m_t*omega**2*rho + k_x*rho*numpy.sin(k*theta)**2 - k_x*rho - k_y*rho*numpy.sin(k*theta)**2 + n*(v_d*numpy.cos(psi) - v_q*numpy.sin(psi))",
        "return k**2*m_t*omega**2*rho + k_x*rho*numpy.sin(k*theta)**2 - k_x*rho - k_y*rho*numpy.sin(k*theta)**2 + n*(v_d*numpy.cos(psi) + v_q*numpy.sin(psi))",
        T_CONTACT,
        "hold F_N with the V_q term's sign reversed",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        d*k**2*rho**2,\n",
        "        d*k*rho**2,\n",
        T_PLANT + T_TUNE,
        "rigid damping k·dρ² (the paper's printed (6b))",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        2*k**2*m_t*omega*rho,\n",
        "        k**2*m_t*omega*rho,\n",
        T_PLANT,
        "centrifugal sensitivity without the 2",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        -v_x*numpy.sin(alpha) + v_y*numpy.cos(alpha),\n",
        "        v_x*numpy.sin(alpha) + v_y*numpy.cos(alpha),\n",
        T_PLANT + T_SIM,
        "inverse transform's q row sign",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        -d_x*udot_x/m_t + f_cx/m_t - k_x*u_x/m_t + n*v_x/m_t,\n",
        "        f_cx/m_t - k_x*u_x/m_t + n*v_x/m_t,\n",
        T_PLANT + T_SIM,
        "free ring x without damping",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "        c*v_x + n*rho*numpy.cos(k*theta),\n",
        "        -c*v_x + n*rho*numpy.cos(k*theta),\n",
        (*T_DERIV, "tests/test_derivation.py"),
        "charge (7a) with the capacitive term's sign reversed",
    ),
    Mutant(
        "equations",
        P + "_equations.py",
        "return d*k*omega*rho**2 + k*m_t*omega_dot*rho**2",
        "return d*k*omega*rho**2",
        ("tests/test_contact.py", *T_SIM),
        "tooth torque without the ring's inertia term",
    ),
    Mutant(
        "derivation",
        P + "symbolic/derivation.py",
        "    return sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])",
        "    return sp.Matrix([[sp.cos(angle), sp.sin(angle)], [-sp.sin(angle), sp.cos(angle)]])",
        T_DERIV,
        "the derivation uses the printed (12)",
    ),
    # ---- faults, counters, alignment, Q accuracy, verified-only headers (issue 13)
    Mutant(
        "faults",
        P + "controller/float_step.py",
        "jump = (np.abs(delta) > max_delta) | ((last_delta != DELTA_UNKNOWN) & (change > max_change))",
        "jump = np.abs(delta) < 0",
        T_FAULTS,
        "no plausibility check on the count jump",
    ),
    Mutant(
        "faults",
        P + "controller/float_step.py",
        "    integ_new = np.minimum(np.maximum(integ_new, -vq_lim), vq_lim)\n",
        "",
        T_FAULTS,
        "the PI integrator unbounded",
    ),
    Mutant(
        "faults",
        P + "controller/float_step.py",
        "        d = np.where(d >= (counter_modulus + 1) // 2, d - counter_modulus, d)",
        "        d = np.where(d >= counter_modulus, d - counter_modulus, d)",
        T_FAULTS,
        "a modular counter's backward step read as a long forward one",
    ),
    Mutant(
        "faults",
        P + "controller/speed_controller.py",
        "return np.mod(-np.asarray(position, np.int64), self.counts_per_rev)",
        "return np.mod(np.asarray(position, np.int64), self.counts_per_rev)",
        T_FAULTS,
        "the alignment offset with the wrong sign",
    ),
    Mutant(
        "faults",
        P + "qformat.py",
        "        if abs(qv.rel_error) > max_rel_error:",
        "        if abs(qv.rel_error) > 10 * max_rel_error:",
        T_FAULTS,
        "Q formats accepted ten times less accurate than the bound",
    ),
    Mutant(
        "faults",
        P + "firmware/header.py",
        "    if not inputs.verified and not allow_unverified:",
        "    if False:",
        T_FAULTS,
        "headers written for unverified gains",
    ),
    # ---- identification
    Mutant(
        "identification",
        P + "identification/frf.py",
        "    hold = np.sinc(np.asarray(f_hz, float) * hold_s)  # the DAC's zero-order hold",
        "    hold = 1.0",
        T_IDENT,
        "the DAC's zero-order hold left out of the modal model",
    ),
    Mutant(
        "identification",
        P + "identification/frf.py",
        "        total = total * 1j * w",
        "        total = total * w",
        T_IDENT,
        "a velocity response without its 90° lead",
    ),
    Mutant(
        "identification",
        P + "identification/shaft.py",
        "            vq_true = gain * (v_q * c - v_d * s)",
        "            vq_true = gain * (v_q * c + v_d * s)",
        T_IDENT,
        "the encoder offset turning the command the wrong way",
    ),
    Mutant(
        "identification",
        P + "identification/shaft.py",
        "        cov[i, i] += (res95 / Z95) ** 2",
        "        cov[i, i] += 0.0",
        T_IDENT,
        "the replay's resolution left out of the shaft's intervals",
    ),
    Mutant(
        "identification",
        P + "identification/result.py",
        "        n_nom = g_nom / eq.rigid_coefficients(k, rho_nom, 0.0, 0.0, 1.0, 0.0)[2]",
        "        n_nom = g_nom / rho_nom",
        T_IDENT,
        "N from G = k N ρ without the gear ratio",
    ),
    Mutant(
        "identification",
        P + "identification/stall.py",
        "    allowed = best + series",
        "    allowed = best",
        T_IDENT,
        "the stall bracket without the test grid's resolution",
    ),
    Mutant(
        "identification",
        P + "identification/bench_data.py",
        "    bad = np.flatnonzero(d <= 0)",
        "    bad = np.flatnonzero(d < 0)",
        T_IDENT,
        "repeated time stamps accepted",
    ),
    # ---- tolerance studies
    Mutant(
        "robustness",
        P + "simulation/csrc/pad_core.c",
        "    m.p = run->p + b * PAD_P_COUNT;",
        "    m.p = run->p;",
        T_ROBUST,
        "every member of a batch integrated with the first member's motor",
    ),
    Mutant(
        "robustness",
        P + "robustness.py",
        '        w = DEFAULT_WIDTH.get(sources.get(name, "assumed"), DEFAULT_WIDTH["assumed"])',
        '        w = DEFAULT_WIDTH["assumed"]',
        T_ROBUST,
        "every default tolerance as wide as an assumed value's",
    ),
    Mutant(
        "robustness",
        P + "robustness.py",
        '    passed["all"] = np.logical_and.reduce([v for k, v in passed.items()])',
        '    passed["all"] = np.logical_or.reduce([v for k, v in passed.items()])',
        T_ROBUST,
        "a motor counted good when any one criterion passes",
    ),
)


def _copy_repo(dst: Path) -> None:
    ignore = shutil.ignore_patterns(
        ".git", "__pycache__", "*.pyc", "_build", ".venv", "*.egg-info"
    )
    shutil.copytree(REPO, dst, ignore=ignore)


def _run(work: Path, tests: tuple[str, ...], timeout_s: float) -> tuple[bool, str]:
    """True when the tests fail (the mutant is killed); the last line of pytest's output."""
    deselect = " and ".join(f"not {g}" for g in GOLDEN)
    env = dict(os.environ, PYTHONPATH=str(work), PYTHONDONTWRITEBYTECODE="1")
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "-k",
        deselect,
        *(f"--ignore={m}" for m in GOLDEN_MODULES),
        *tests,
    ]
    try:
        proc = subprocess.run(
            cmd, cwd=work, env=env, capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired:
        return True, "timeout (counted as killed: the mutant hangs a test)"
    lines = [ln for ln in proc.stdout.strip().splitlines() if ln.strip()]
    failed = [ln.split(" - ")[0] for ln in lines if ln.startswith(("FAILED", "ERROR"))]
    last = failed[0] if failed else (lines[-1] if lines else proc.stderr.strip()[-200:])
    return proc.returncode != 0, last


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="run the mutants of this module only (e.g. plant)")
    ap.add_argument("--list", action="store_true", help="print the mutants and stop")
    ap.add_argument(
        "--match",
        help="run only the mutants whose description contains one of these |-separated texts",
    )
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per mutant")
    args = ap.parse_args()
    mutants = [m for m in MUTANTS if args.only in (None, m.module)
               and (args.match is None or any(t in m.what for t in args.match.split("|")))]  # fmt: skip
    for m in mutants:  # each mutant must match exactly once in the pristine tree
        n = (REPO / m.path).read_text().count(m.old)
        if n != 1:
            print(f"mutant '{m.what}' matches {n} times in {m.path}", file=sys.stderr)
            return 2
    if args.list:
        for i, m in enumerate(mutants, 1):
            print(f"{i:3d} {m.module:12} {m.what}")
        return 0
    work = Path(tempfile.mkdtemp(prefix="pad-mutate-")) / "repo"
    _copy_repo(work)
    probe = subprocess.run(
        [sys.executable, "-c", "import pad_design; print(pad_design.__file__)"],
        cwd=work,
        env=dict(os.environ, PYTHONPATH=str(work)),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    if not probe.startswith(str(work)):
        print(f"the scratch copy is not imported first ({probe})", file=sys.stderr)
        return 2
    # baseline: every test selection passes on the pristine copy, or a kill means nothing
    for tests in dict.fromkeys(m.tests for m in mutants):
        failed, last = _run(work, tests, args.timeout)
        if failed:
            print(f"baseline fails, no mutant can be judged: {' '.join(tests)}: {last}")
            return 2
    print("baseline: every selection passes unmutated", flush=True)
    results: list[tuple[Mutant, bool, str]] = []
    t0 = time.perf_counter()
    for i, m in enumerate(mutants, 1):
        target = work / m.path
        pristine = target.read_text()
        target.write_text(pristine.replace(m.old, m.new))
        try:
            killed, last = _run(work, m.tests, args.timeout)
        finally:
            target.write_text(pristine)
        results.append((m, killed, last))
        print(
            f"[{i:3d}/{len(mutants)}] {'killed  ' if killed else 'SURVIVED'} {m.module:12} "
            f"{m.what}  ({time.perf_counter() - t0:.0f} s)  {last if killed else ''}",
            flush=True,
        )
    print("\nscore per module (killed by a behavioural test / mutants):")
    for module in dict.fromkeys(m.module for m in mutants):
        rs = [k for m, k, _ in results if m.module == module]
        print(f"  {module:12} {sum(rs):3d} / {len(rs):3d}")
    killed = sum(k for _, k, _ in results)
    print(f"  {'all':12} {killed:3d} / {len(results):3d}  ({100 * killed / len(results):.0f} %)")
    survivors = [(m, last) for m, k, last in results if not k]
    if survivors:
        print("\nsurvivors:")
        for m, last in survivors:
            print(f"  - {m.module}: {m.what} [{m.path}]  ({last})")
    shutil.rmtree(work.parent, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
