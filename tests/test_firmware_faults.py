"""The electric angle on a real rig, faults, and counters other than free-running 32-bit.

Every case runs through the Python step (float and fixed point) and the generated C
(the harness, compiled with gcc), and the two agree bit for bit; the physics of the
alignment is checked in the simulator.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from firmware_support import (
    C_FLAGS,
    CLEAR_EVERY,
    FIRMWARE,
    GCC,
    HARNESS_C,
    c_outputs,
    controllers,
    header_inputs,
    python_outputs,
    run,
)

from pad_design.controller import SpeedController
from pad_design.controller.float_step import FAULT_REFERENCE
from pad_design.firmware.header import render_header
from pad_design.firmware.reference import reference_sources
from pad_design.params import preset
from pad_design.simulation.drive import AlignmentDrive, VectorDrive, tuned_controller
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel

P = preset()
BASE = controllers(P)["default"]
PI = controllers(P)["fig7"]
CPR, K = BASE.counts_per_rev, BASE.gear_ratio


def _harness(directory: Path, ctl, q_bits: int | None = None) -> Path:
    """Header, reference C and the harness for ``ctl``; the firmware defines its settings."""
    inputs = replace(header_inputs(ctl, P), max_quantisation_error=1.0)
    (directory / "pad_gains.h").write_text(render_header(inputs, q_bits))
    for name, text in reference_sources(q_bits).items():
        (directory / name).write_text(text)
    firmware = [f for f in FIRMWARE if "COUNTER_BITS" not in f]
    firmware.append(f"-DPAD_FIRMWARE_COUNTER_BITS={ctl.counter_bits}")
    src = "pad_controller.c" if q_bits is None else "pad_controller_q.c"
    extra = [] if q_bits is None else [f"-DPAD_FIRMWARE_Q_BITS={q_bits}", "-DPAD_HARNESS_Q"]
    exe = directory / "harness"
    cmd = [GCC, *C_FLAGS, "-O2", "-ffp-contract=off", *firmware, *extra, "-I.", "-o", str(exe)]
    res = run([*cmd, src, str(HARNESS_C), "-lm"], directory)
    assert res.returncode == 0, res.stderr
    return exe


def _both(tmp_path, ctl, starts, counts, omega_ref, integ0=None):
    """(Python, C) float outputs for the sequences."""
    integ0 = np.zeros(len(starts), np.float32) if integ0 is None else integ0
    py = python_outputs(
        ctl, ctl.init_state(len(starts), starts, integ0), counts, omega_ref, np.float32
    )
    exe = _harness(tmp_path, ctl)
    c = c_outputs(exe, tmp_path, starts, integ0, counts, omega_ref, "<f4")
    return py, c


def _ramp(n_seq=6, n_steps=600, speed=20, seed=1):
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, CPR, n_seq).astype(np.int64)
    steps = rng.integers(speed - 5, speed + 5, (n_seq, n_steps))  # counts per sample
    counts = starts[:, None] + np.cumsum(steps, axis=1)
    ref = np.full((n_seq, n_steps), 2 * math.pi * speed / (CPR * BASE.ts_s), np.float32)
    return starts, counts, ref


def _bitwise_equal(a, b):
    return np.array_equal(np.asarray(a).view(np.uint32), np.asarray(b).view(np.uint32))


# ------------------------------------------------------------------------- faults
def _assert_holds(out, ctl, trusted_counts, lsb=1.0):
    """From the fault on: V_q = 0 and |(V_x, V_y)| = V_hold; the vector starts within one
    sample's turn of the last trusted position's angle and turns on the way the shaft
    went, each step no larger than the last (the reaction's stop), coming to rest."""
    v_x, v_y = out[..., 0] * lsb, out[..., 1] * lsb
    assert np.all(out[..., 2] == 0)
    assert np.allclose(np.hypot(v_x, v_y), ctl.constants["hold_v"], rtol=1e-6, atol=1e-4)
    want = (np.mod(np.mod(trusted_counts, CPR) * K, CPR) + 0.5 * K) * 2 * math.pi / CPR
    angle = np.unwrap(np.arctan2(v_y, v_x), axis=-1)
    steps = np.diff(angle, axis=-1)
    first = np.angle(np.exp(1j * (angle[:, 0] - want)))
    count = 2 * math.pi * K / CPR  # a count of electric angle
    assert np.all(np.abs(first) <= np.abs(steps[:, 0]) + 6 * count)  # (the ramp: ±5 counts)
    assert np.all(np.diff(np.abs(steps), axis=-1) <= count + 1e-5)  # slowing down
    assert np.all(np.abs(steps[:, -10:]) < 1e-6)  # at rest


@pytest.mark.parametrize("ctl", [BASE, PI], ids=["I", "PI"])
def test_a_glitch_latches_the_fault_and_the_output_holds_the_last_trusted_angle(tmp_path, ctl):
    """One corrupted reading: the fault latches, and the output is the detent (V_d held at
    the amplifier limit along the angle of the sample before, V_q = 0), not zero: zero
    lets a hanging load fall (tests/test_fault_campaign.py shows it)."""
    starts, counts, ref = _ramp()
    counts[:, 300] += 10_000  # one corrupted reading, gone at the next sample
    py, c = _both(tmp_path, ctl, starts, counts, ref)
    assert _bitwise_equal(py, c)
    _assert_holds(py[:, 300:], ctl, counts[:, 299])  # latched: after the glitch too
    assert np.all(np.abs(py[:, 100:300, 2]) > 0)  # and it was running before
    zero = replace(ctl, fault_hold_v=0.0)  # the explicit all-zero reaction
    py0, c0 = _both(tmp_path, zero, starts, counts, ref)
    assert _bitwise_equal(py0, c0) and np.all(py0[:, 300:] == 0)


def _largest_rate_change(p) -> int:
    """The documented bound, written out from the preset's numbers: 1.5 × (k N ρ V_limit +
    T_rated) / J · T_s² · CPR / 2π, + 2 counts; J the shaft, the ring reflected
    (M_T k² ρ²) and the load."""
    m, d = p.motor, p.drive
    torque = m.gear_ratio * m.force_factor_n_per_v * m.orbit_radius_m * d.voltage_limit_v
    torque += m.rated_torque_nm
    j = (
        m.shaft_inertia_kgm2
        + (m.actuator_mass_kg + m.ring_mass_kg) * (m.gear_ratio * m.orbit_radius_m) ** 2
        + p.load.lever_mass_kg * p.load.lever_length_m**2
        + p.load.inertia_kgm2
    )
    per_sample = torque / j * d.sample_time_s**2 * d.counts_per_rev / (2 * math.pi)
    return math.ceil(1.5 * per_sample) + 2


def test_the_rate_change_bound_is_what_the_torque_can_do():
    """79 counts per sample² on the bare motor, 3 with the paper's lever (docs/firmware.md)."""
    lever = P.replace(load={"lever_mass_kg": 0.03, "lever_length_m": 0.05})
    assert _largest_rate_change(P) == 79 and _largest_rate_change(lever) == 3
    assert SpeedController.from_params(P, 35.0).max_delta_change == 79
    assert SpeedController.from_params(lever, 35.0).max_delta_change == 3


@pytest.mark.parametrize(
    ("extra_rate", "extra_change", "faulted"),
    [(0, 0, False), (1, 0, True), (0, 1, True), (0, -1, True)],
    ids=["at both bounds", "rate + 1", "speeding up by bound + 1", "slowing by bound + 1"],
)
def test_a_jump_or_a_rate_change_within_the_bounds_is_not_a_fault(
    extra_rate, extra_change, faulted
):
    """The two thresholds, at the edge, the bounds taken from the physics not from the
    controller: an increment of exactly one electric turn reached by changes of exactly the
    largest rate change passes; one count more on either (either way) latches."""
    ctl = BASE
    lim, change = math.ceil(CPR / K), _largest_rate_change(P)
    assert lim == 225  # untuned: one electric turn
    steps = np.minimum(np.arange(1, 400) * change, lim)  # up at the largest change, then top
    steps[-50:] += extra_rate  # one count above the top rate
    if extra_change > 0:
        steps[1] += 1  # speeding up by one count more than the bound (and back)
    elif extra_change < 0:
        steps[200] -= change + 1  # slowing by one count more than the bound
        steps[201] -= 1  # and back up by exactly the bound
    counts = np.cumsum(steps)[None, :]
    state = ctl.init_state(1, 0)
    ref = np.full((1, counts.shape[1]), 1.0, np.float32)
    python_outputs(ctl, state, counts, ref, np.float32)
    assert bool(state.fault[0]) == faulted


def test_a_non_finite_reference_is_a_fault_in_python_and_in_c(tmp_path):
    """One bad sample latches the reference fault; the counter is trusted, so the loop
    stays closed and its reference ramps from the last good one to rest by exactly the
    stop's deceleration a sample (a closed form of the rule, read from the state); the
    harness's clear (after step CLEAR_EVERY - 1) is taken."""
    starts, counts, ref = _ramp(n_seq=4)
    # the fourth runs backwards: the ramp up to 0 from below (the other side of the stop)
    counts[3] = 2 * starts[3] - counts[3]
    ref[3] = -ref[3]
    ref[0, 100] = np.nan
    ref[1, 150] = np.inf
    ref[2, 200] = -np.inf
    ref[3, 120] = np.nan
    py, c = _both(tmp_path, BASE, starts, counts, ref)
    assert _bitwise_equal(py, c)
    state = BASE.init_state(4, starts)
    rates, words = [], []
    for n in range(CLEAR_EVERY):
        BASE.step(state, counts[:, n], ref[:, n])
        rates.append(state.hold_rate.copy())
        words.append(state.fault.copy())
    rates, words = np.array(rates), np.array(words)
    decel = BASE.stop_decel_q16
    scale = float(BASE.constants["speed_scale"])
    for i, n in enumerate((100, 150, 200, 120)):
        assert np.all(np.isfinite(py[i]))
        assert np.all(words[:n, i] == 0) and np.all(words[n:, i] == FAULT_REFERENCE)
        # while the loop ran, the state kept the last reference's count rate (x 2^16)
        r0 = rates[n - 1, i]
        assert r0 == pytest.approx(ref[i, n - 1] / scale * 65536, abs=1.0)
        j = np.arange(1, CLEAR_EVERY - n + 1)
        assert np.sign(r0) == np.sign(ref[i, n - 1]) != 0
        assert np.array_equal(rates[n:, i], np.sign(r0) * np.maximum(abs(r0) - j * decel, 0))
        assert rates[-1, i] == 0  # at rest before the clear, so the clear is taken
        # the loop stayed closed: its V_q (an integral law here) brakes as the ramp does
        # (falls going forward, rises going backward), where the hold's is 0
        braking = -np.sign(r0) * np.diff(py[i, n : n + 20, 2])
        assert np.all(braking > 0) and np.all(py[i, n:, 2] != 0)
        assert np.max(np.abs(np.hypot(py[i, n:, 0], py[i, n:, 1]) - BASE.constants["hold_v"])) > 1
    state.clear_fault()
    assert np.all(state.fault == 0)  # taken: every stop is at rest


def test_the_pi_integrator_is_bounded_by_its_limit(tmp_path):
    """A PI with a huge error: the integrator stays within ±V_q,lim (it passed ±355 V)."""
    starts, counts, ref = _ramp(n_seq=4)
    ref[:, 100:400] = 300.0  # far off: p alone exceeds the limit
    ref[:, 400:] = -300.0
    state = PI.init_state(4, starts)
    lim = PI.constants["vq_limit"]
    for n in range(counts.shape[1]):
        PI.step(state, counts[:, n], ref[:, n])
        assert np.all(np.abs(state.integrator_v) <= lim)
    py, c = _both(tmp_path, PI, starts, counts, ref)
    assert _bitwise_equal(py, c)


def test_the_fixed_point_step_faults_on_the_same_glitch(tmp_path):
    starts, counts, ref = _ramp(n_seq=4)
    counts[:, 300] -= 20_000
    fpc = BASE.fixed_point(24)
    ref_q = fpc.to_q(ref)
    integ0 = np.zeros(4, np.int64)
    py = python_outputs(fpc, fpc.init_state(4, starts, integ0), counts, ref_q, np.int64)
    exe = _harness(tmp_path, BASE, 24)
    c = c_outputs(exe, tmp_path, starts, integ0, counts, ref_q, "<i4")
    assert np.array_equal(py.astype(np.int32), c)
    assert np.all(np.abs(py[:, 100:300, 2]) > 0)
    _assert_holds(py[:, 300:].astype(float), BASE, counts[:, 299], fpc.lsb)


# -------------------------------------------------------------- counters and re-init
@pytest.mark.parametrize("speed", [60, -60], ids=["forward", "backward"])
@pytest.mark.parametrize(
    ("bits", "modulus"), [(16, 0), (32, CPR), (16, CPR)], ids=["16-bit", "modulo CPR", "both"]
)
def test_a_narrow_or_modular_counter_gives_the_free_running_outputs(
    tmp_path, bits, modulus, speed
):
    """The counter as the hardware gives it (16-bit, or 0..CPR-1 as eQEP with QPOSMAX =
    CPR - 1) drives the step exactly as the true position does, either way round."""
    starts, counts, ref = _ramp(n_seq=6, n_steps=900, speed=speed)
    starts, counts = starts - 3 * CPR, counts - 3 * CPR  # through zero: negative positions
    ctl = replace(BASE, counter_bits=bits, counter_modulus=modulus)
    wrap = modulus or 2**bits
    reg, reg0 = np.mod(counts, wrap), np.mod(starts, wrap)
    # the firmware initialises with the register and the position it tracks
    state = ctl.init_state(6, reg0, position=starts)
    py = python_outputs(ctl, state, reg, ref, np.float32)
    ref_py = python_outputs(BASE, BASE.init_state(6, starts), counts, ref, np.float32)
    assert _bitwise_equal(py, ref_py)
    assert (np.diff(reg, axis=1) < 0).any()  # the register did wrap
    # and the C, which the harness initialises with the register as the position: the
    # same as the Python step initialised so
    exe = _harness(tmp_path, ctl)
    c = c_outputs(exe, tmp_path, reg0, np.zeros(6, np.float32), reg, ref, "<f4")
    py_c = python_outputs(ctl, ctl.init_state(6, reg0), reg, ref, np.float32)
    assert _bitwise_equal(py_c, c)


def test_a_16_bit_counter_read_as_32_bit_drives_v_q_into_its_limit():
    """Why the width matters (the failure the option prevents)."""
    starts, counts, ref = _ramp(n_seq=2, n_steps=3000, speed=60)
    wrong = BASE  # 32-bit arithmetic on a 16-bit register
    state = wrong.init_state(2, starts)
    py = python_outputs(wrong, state, np.mod(counts, 2**16), ref, np.float32)
    assert np.all(state.fault != 0)  # the first 16-bit wrap looks like a 65 536-count jump
    assert np.all(py[:, -1, 2] == 0)


def test_re_initialising_after_the_counter_passed_2_31_keeps_the_angle(tmp_path):
    """Init with the tracked position, not the raw counter: no angle error after a wrap."""
    starts, counts, ref = _ramp(n_seq=4, n_steps=800, speed=40)
    shift = 2**31 - counts[:, 250]  # the counter register passes +2^31 at step 250
    reg, reg0 = np.mod(counts + shift[:, None], 2**32), np.mod(starts + shift, 2**32)
    assert np.all((reg[:, 0] < 2**31) & (reg[:, 499] >= 2**31))
    first = python_outputs(BASE, BASE.init_state(4, starts), counts, ref, np.float32)
    # the firmware: init from (register, tracked position), re-init at step 500 likewise
    state = BASE.init_state(4, reg0, position=starts)
    part1 = python_outputs(BASE, state, reg[:, :500], ref[:, :500], np.float32)
    tracked = state.position.copy()
    state2 = BASE.init_state(4, reg[:, 499], integrator_v=state.integrator_v, position=tracked)
    part2 = python_outputs(BASE, state2, reg[:, 500:], ref[:, 500:], np.float32)
    assert _bitwise_equal(np.concatenate([part1, part2], axis=1), first)
    # the raw register taken as the position (the old init) is off by degrees
    wrong = BASE.init_state(4, reg[:, 499], integrator_v=state.integrator_v)
    err = np.mod((wrong.position - tracked) * K, CPR) * 360.0 / CPR
    assert np.all(np.minimum(err, 360 - err) > 10)


def test_a_reversed_encoder_with_direction_minus_one_is_the_forward_one(tmp_path):
    starts, counts, ref = _ramp(n_seq=4)
    rev = replace(BASE, encoder_direction=-1)
    py_rev = python_outputs(
        rev, rev.init_state(4, -starts, position=starts), -counts, ref, np.float32
    )
    py_fwd = python_outputs(BASE, BASE.init_state(4, starts), counts, ref, np.float32)
    assert _bitwise_equal(py_rev, py_fwd)
    exe = _harness(tmp_path, rev)
    # the harness takes the register as the position: give it starts that read the same
    c = c_outputs(
        exe,
        tmp_path,
        np.mod(-starts, CPR),
        np.zeros(4, np.float32),
        -counts + (np.mod(-starts, CPR) + starts)[:, None],
        ref,
        "<f4",
    )
    py_c = python_outputs(
        rev,
        rev.init_state(4, np.mod(-starts, CPR), position=np.mod(-starts, CPR)),
        -counts + (np.mod(-starts, CPR) + starts)[:, None],
        ref,
        np.float32,
    )
    assert _bitwise_equal(py_c, c)


# ----------------------------------------------------------------- the alignment
#: counter zeros and directions: none; 179° of electric error (Z·k mod CPR ≈ CPR/2);
#: 90° (where an offset of the wrong sign, 2kZ, is 180° off); 7°; and a reversed encoder
ZEROS = ((0, 1), (112, 1), (56, 1), (-31_007, 1), (56, -1), (112, -1))


@pytest.mark.parametrize(("zero", "direction"), ZEROS, ids=[f"{z}_{d:+d}" for z, d in ZEROS])
def test_the_alignment_finds_the_electric_zero_and_vector_control_then_tracks(zero, direction):
    """An encoder that powers up anywhere (and may count down): the alignment sweep, then
    the counter read and the offset stored; vector control then tracks, and its angle is
    the rotor's. Without the offset it does not, where the error is over 90°."""
    ctl = replace(tuned_controller(P, 13.0)[0], encoder_direction=direction)
    theta0 = np.array([0.3, 1.1, 2.9, 4.4])  # the shaft, anywhere (electric angles all round)
    n = theta0.size
    hold = simulate(
        PadModel(P, n),
        AlignmentDrive(ctl),
        ctl.alignment_samples * ctl.ts_s,
        theta0_rad=theta0,
    )
    theta = hold.final_state[4]
    assert np.all(np.abs(hold.final_state[5]) < 1e-2)  # the shaft is still
    alpha = np.mod(K * theta + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(alpha) < 0.1)  # the rotor's d axis is at electric zero
    assert np.ptp(np.mod(K * theta0, 2 * math.pi)) > 3  # from starts all round
    counter = np.floor(theta * CPR / (2 * math.pi)).astype(np.int64) * direction + zero
    # the firmware's position since power-up: the counter times the direction
    offset = ctl.alignment_offset(counter * direction)
    ref = 2 * math.pi * 100.0 / K
    mean = {}
    for name, off in (("aligned", offset), ("unaligned", 0)):
        drive = VectorDrive(
            ctl, lambda t: ref * min(t / 0.05, 1.0), encoder_zero_counts=zero, offset_counts=off
        )
        res = simulate(PadModel(P, n), drive, 0.3, theta0_rad=theta)
        late = res.t_s > 0.15
        mean[name] = np.mean(res["omega"][late], axis=0)
        if name == "aligned":
            assert np.all(res.teeth_slipped_abs == 0)
            # the controller's angle is the rotor's, within a count, after the run too
            theta_end = res.final_state[4]
            count_end = (
                np.floor(theta_end * CPR / (2 * math.pi)).astype(np.int64) * direction + zero
            )
            e_counts = np.mod(np.mod(count_end * direction + offset, CPR) * K, CPR)
            err = np.mod(e_counts * 2 * math.pi / CPR - K * theta_end + math.pi, 2 * math.pi)
            assert np.all(np.abs(err - math.pi) < 1.5 * 2 * math.pi * K / CPR)
    assert np.allclose(mean["aligned"], ref, rtol=0.03)  # tracks
    error_deg = (zero * direction * K % CPR) * 360 / CPR
    if 135 < error_deg < 225:  # the torque reversed: without the offset it cannot track
        assert np.all(np.abs(mean["unaligned"] - ref) > 0.3 * ref)


ALIGN_C = r"""
#include <stdio.h>
#include "pad_controller@Q@.h"
#include "pad_gains.h"
int main(void)
{
    pad_ctrl@Q@_output_t o;
    uint32_t n;
    for (n = 0; n < (uint32_t)PAD_ALIGN_SAMPLES; n += 7) {
        pad_ctrl@Q@_align_output(n, &o);
        fwrite(&o.v_x_@U@, sizeof o.v_x_@U@, 1, stdout);
        fwrite(&o.v_y_@U@, sizeof o.v_y_@U@, 1, stdout);
    }
    return 0;
}
"""


def _c_alignment(tmp_path, q_bits):
    """Every 7th alignment output of the generated C, float32 or Q24 int32."""
    import subprocess

    _harness(tmp_path, BASE, q_bits)  # writes the header and the sources
    q, unit = ("", "v") if q_bits is None else ("_q", "q")
    (tmp_path / "align.c").write_text(ALIGN_C.replace("@Q@", q).replace("@U@", unit))
    extra = [] if q_bits is None else [f"-DPAD_FIRMWARE_Q_BITS={q_bits}"]
    cmd = [GCC, *C_FLAGS, "-ffp-contract=off", *FIRMWARE, *extra, "-I.", "-o", "align"]
    res = run([*cmd, "align.c", f"pad_controller{q}.c", "-lm"], tmp_path)
    assert res.returncode == 0, res.stderr
    out = subprocess.run([str(tmp_path / "align")], capture_output=True, check=True).stdout
    return np.frombuffer(out, "<f4" if q_bits is None else "<i4").reshape(-1, 2)


def test_the_alignment_output_is_the_same_in_python_and_c(tmp_path):
    c = _c_alignment(tmp_path, None)
    n = np.arange(0, BASE.alignment_samples, 7)
    v_x, v_y = BASE.alignment_output(n)
    assert _bitwise_equal(np.stack([v_x, v_y], axis=1), c)
    # the sweep turns twice and ends at electric angle 0, at the amplifier limit
    assert np.allclose(np.hypot(v_x, v_y), BASE.v_limit_v, rtol=1e-6)
    assert v_x[-1] == np.float32(BASE.v_limit_v) and v_y[-1] == 0


def test_the_fixed_point_alignment_output_is_the_same_in_python_and_c(tmp_path):
    c = _c_alignment(tmp_path, 24)
    fpc = BASE.fixed_point(24)
    n = np.arange(0, BASE.alignment_samples, 7)
    v_x, v_y = fpc.alignment_output(n)
    assert np.array_equal(np.stack([v_x, v_y], axis=1).astype(np.int32), c)
    float_x, float_y = BASE.alignment_output(n)
    assert np.max(np.abs(v_x * fpc.lsb - float_x)) < 1e-5 * BASE.v_limit_v
    assert np.max(np.abs(v_y * fpc.lsb - float_y)) < 1e-5 * BASE.v_limit_v
