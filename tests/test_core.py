"""The simulator's C core and the firmware's step inside it (issue 24).

1. The step the core runs (the shipped ``pad_controller.c`` with gains read at run time)
   gives the numpy float32 step's outputs and state bit for bit, for every counter kind,
   with and without the V_d schedule, V_d per member, faults and counter wraps.
2. Software in the loop: a firmware directory written by the tool (header + reference C)
   in the loop gives the built-in run bit for bit; a user's edit of it (other gains in
   pad_gains.h) gives the run of the controller with those gains; a directory that does
   not build, lacks a file or a symbol, or was made for another loop rate is refused with
   one line (InputError; the CLI's exit 2).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from dataclasses import replace

import numpy as np
import pytest
from firmware_support import CLEAR_EVERY, controllers, header_inputs, sequences

from pad_design.controller import SpeedController
from pad_design.controller.float_step import (
    F32,
    FAULT_ENCODER_JUMP,
    FAULT_ENCODER_STUCK,
    FAULT_REFERENCE,
    FAULT_STALL,
)
from pad_design.errors import InputError
from pad_design.firmware.header import render_header
from pad_design.firmware.reference import write_reference_sources
from pad_design.params import preset
from pad_design.simulation import kernel
from pad_design.simulation.drive import Ramp, VectorDrive
from pad_design.simulation.integrate import CHANNELS, simulate
from pad_design.simulation.model import PadModel

P = preset()
LEVER = P.replace(
    load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": math.pi / 2}
).load

#: the state the C and Python steps must agree on, beside the integrator
STATE_FIELDS = (
    "position",
    "fault",
    "hold",
    "hold_frac",
    "hold_rate",
    "stuck",
    "stall",
    "last_delta",
    "last_counts",
)
#: the faults the step itself raises (the alignment raises the others)
ALL_STEP_FAULTS = FAULT_REFERENCE | FAULT_ENCODER_JUMP | FAULT_ENCODER_STUCK | FAULT_STALL

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="needs a C compiler")  # fmt: skip


def _variants():
    base = controllers(P)
    out = dict(base)
    out["counter16"] = SpeedController.from_params(
        P.replace(drive={"counter_bits": 16}), ki_v_per_rad=35.0, kp_v_s_per_rad=0.2
    )
    out["modular"] = replace(
        SpeedController.from_params(P.replace(drive={"counter_modulus": 40_000}), 35.0),
        vd_schedule=base["schedule"].vd_schedule,
    )
    out["reversed"] = SpeedController.from_params(
        P.replace(drive={"encoder_direction": -1}), ki_v_per_rad=50.0, kp_v_s_per_rad=0.3
    )
    return out


@pytest.mark.parametrize("name", sorted(_variants()))
def test_the_cores_step_is_the_numpy_step_bit_for_bit(name):
    ctl = replace(_variants()[name], stall_time_s=0.02)  # a stall within the sequences
    rng = np.random.default_rng(7)
    # the counts as the simulated encoder gives them (any int64; a modular counter's
    # reading is the core's to take)
    starts, integ0, counts, omega_ref = sequences(rng, 64, 1500)
    vd = None
    if name == "fig7":  # V_d per member and sample, as the stall tests give it
        vd = rng.uniform(5.0, 45.0, (counts.shape[1], counts.shape[0])).astype(F32)
    states = [ctl.init_state(counts.shape[0], counts=starts) for _ in range(2)]
    for s in states:
        s.integrator_v = integ0.copy()
    seen, saturated = 0, False
    for n in range(counts.shape[1]):
        vd_n = None if vd is None else vd[n]
        ref = ctl.step(states[0], counts[:, n], omega_ref[:, n], vd_v=vd_n)
        got = ctl.step(
            states[1], counts[:, n], omega_ref[:, n], impl=kernel.controller_step, vd_v=vd_n
        )
        for r, g in zip(ref, got, strict=True):
            assert np.array_equal(r.view(np.uint32), g.view(np.uint32)), (name, n)
        for field in (*STATE_FIELDS, "integrator_v"):
            assert np.array_equal(getattr(states[0], field), getattr(states[1], field)), field
        seen |= np.bitwise_or.reduce(states[0].fault)
        saturated |= bool(np.any(np.abs(ref[2]) >= ctl.constants["vq_limit"]))
        if n % CLEAR_EVERY == CLEAR_EVERY - 1:  # the supervisor clears: fault paths recover
            for st in states:
                st.clear_fault()
    # the sequences reached what they test: saturation, and every kind of fault
    assert saturated and seen & ALL_STEP_FAULTS == ALL_STEP_FAULTS, seen


@pytest.mark.parametrize("name", sorted(_variants()))
def test_the_cores_fixed_point_step_is_the_integer_step_exactly(name):
    """The core's pad_controller_q.c (Q24, gains at run time) against
    FixedPointController.step, integer for integer, with and without the angle compensation
    (fig7 has none), for every counter kind and the V_d schedule."""
    ctl = replace(_variants()[name], stall_time_s=0.02)  # a stall within the sequences
    q = ctl.fixed_point(24)
    rng = np.random.default_rng(11)
    starts, integ0, counts, omega_ref = sequences(rng, 64, 1500)
    states = [q.init_state(counts.shape[0], counts=starts) for _ in range(2)]
    for st in states:
        st.integrator_q = q.to_q(integ0).astype(np.int64)
    seen, saturated = 0, False
    for n in range(counts.shape[1]):
        ref = q.step(states[0], counts[:, n], q.to_q(omega_ref[:, n]))
        got = kernel.q_controller_step(q, states[1], counts[:, n], omega_ref[:, n])
        for r, g in zip(ref, got, strict=True):
            assert np.array_equal(np.float32(r * q.lsb), g), (name, n)
        for field in (*STATE_FIELDS, "integrator_q"):
            assert np.array_equal(getattr(states[0], field), getattr(states[1], field)), field
        seen |= np.bitwise_or.reduce(states[0].fault)
        saturated |= bool(np.any(np.abs(ref[2]) >= q.ints["vq_limit"]))
        if n % CLEAR_EVERY == CLEAR_EVERY - 1:
            for st in states:
                st.clear_fault()
    assert saturated and seen & ALL_STEP_FAULTS == ALL_STEP_FAULTS, seen


def test_the_fixed_point_twin_in_the_loop_is_its_python_step(tmp_path):
    """The whole run with the core's Q24 step equals the per-period loop with the Python
    integer step, bit for bit, under the lever (contact lost on the faster members); a
    --format q24 firmware directory in the loop gives the same run; and the Q24 run is the
    float run within the quantisation (its final angles within 1e-3 rad here)."""
    ctl = SpeedController.from_params(P, ki_v_per_rad=35.0, kp_v_s_per_rad=0.1)
    refs = np.array([3.0, 9.0, 17.0])

    def run(python=False, q_bits=24, firmware_dir=None):
        d = VectorDrive(ctl, Ramp(refs, 0.0, 0.1), q_bits=q_bits, firmware_dir=firmware_dir)
        if python:
            d.plan = lambda n_total: None
        return simulate(PadModel(P, 3, loads=[LEVER] * 3), d, 0.6)

    core = run()
    assert np.sum(core["theta"].max(axis=0) > math.pi / 2) >= 2  # past the lever's peak
    assert np.all(np.ptp(core["v_q"], axis=0) > 10.0)
    _assert_same(core, run(python=True))
    d = tmp_path / "fwq"
    d.mkdir()
    (d / "pad_gains.h").write_text(render_header(header_inputs(ctl, P), 24), "utf-8")
    write_reference_sources(d, 24)
    _assert_same(core, run(firmware_dir=d))
    _assert_same(core, run(python=True, firmware_dir=d))  # the per-period SIL path too
    float_run = run(q_bits=None)
    assert np.max(np.abs(float_run.final_state[4] - core.final_state[4])) < 1e-3
    assert not np.array_equal(float_run["v_q"], core["v_q"])  # the Q step is the one run


# ---- software in the loop -------------------------------------------------------------


def _firmware_dir(tmp_path, controller, name="fw"):
    d = tmp_path / name
    d.mkdir()
    (d / "pad_gains.h").write_text(render_header(header_inputs(controller, P)), "utf-8")
    write_reference_sources(d)
    return d


def _runs(controller, firmware_dir=None, ref=None, duration=0.6):
    refs = np.array([4.0, 9.0, 17.0]) if ref is None else ref
    model = PadModel(P, refs.size, loads=[LEVER] * refs.size)
    drive = VectorDrive(controller, Ramp(refs, 0.0, 0.1), firmware_dir=firmware_dir)
    return simulate(model, drive, duration)


def _assert_same(a, b):
    assert np.array_equal(a.final_state, b.final_state)
    for name in CHANNELS:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert np.array_equal(a.contact_losses, b.contact_losses)
    assert np.array_equal(a.time_in_limit_s, b.time_in_limit_s)


@pytest.mark.parametrize("name", ["default", "fig7", "schedule"])
def test_the_shipped_firmware_in_the_loop_is_the_built_in_run(tmp_path, name):
    ctl = controllers(P)[name]
    built_in = _runs(ctl)
    sil = _runs(ctl, _firmware_dir(tmp_path, ctl))
    # the scenario reached its condition: the step worked (V_q swept tens of volts) and
    # the lever (zero at π/2) passed its peak torque at θ = π/2 on the faster members,
    # or (Fig. 7's PI, V_d 50 V) it held the drive at its channel limit
    assert np.all(np.ptp(built_in["v_q"], axis=0) > 10.0)
    if name == "fig7":
        assert np.all(built_in.time_in_limit_s > 0.1)
    else:
        assert np.sum(built_in["theta"].max(axis=0) > math.pi / 2) >= 2
    _assert_same(built_in, sil)


def test_the_users_gains_are_the_ones_in_the_loop(tmp_path):
    """Edit pad_gains.h (Ki·Ts and Kp of another design): the loop runs those gains."""
    ctl = controllers(P)["default"]
    other = replace(ctl, ki_v_per_rad=2.5 * ctl.ki_v_per_rad, kp_v_s_per_rad=0.3)
    d = _firmware_dir(tmp_path, ctl)
    mine = (d / "pad_gains.h").read_text("utf-8")
    theirs = render_header(header_inputs(other, P))
    lines = {}
    for text in (mine, theirs):
        for ln in text.splitlines():
            if ln.startswith(("#define PAD_KI_TS_V_S_PER_RAD ", "#define PAD_KP_V_S_PER_RAD ")):
                lines.setdefault(ln.split()[1], []).append(ln)
    for old, new in lines.values():
        assert old != new
        mine = mine.replace(old, new)
    (d / "pad_gains.h").write_text(mine, "utf-8")
    edited = _runs(ctl, d)
    _assert_same(edited, _runs(other))
    assert not np.array_equal(edited["omega"], _runs(ctl)["omega"])  # the edit matters


def test_a_fault_latched_in_the_loop_is_the_firmwares(tmp_path):
    """A NaN reference mid-run latches the step's fault in both loops alike: the loop
    stays closed on the stop's ramp and holds the shaft at rest (the counter is trusted)."""
    ctl = controllers(P)["default"]

    def ref(t):
        return np.full(2, math.nan) if 0.2 <= t < 0.21 else np.array([6.0, 12.0])

    model = PadModel(P, 2)
    runs = [
        simulate(model, VectorDrive(ctl, ref, firmware_dir=fw), 0.4)
        for fw in (None, _firmware_dir(tmp_path, ctl))
    ]
    _assert_same(*runs)
    omega = runs[0]["omega"]
    t = np.arange(omega.shape[0]) * ctl.ts_s
    one_count = float(ctl.constants["speed_scale"])
    assert np.all(np.abs(omega[(t > 0.15) & (t < 0.19)] - [6.0, 12.0]) < 0.1 * 12.0)
    assert np.all(np.abs(omega[t > 0.25]) < one_count)  # at rest, 10 ms after the NaN ends


def test_a_firmware_that_does_not_build_is_refused_with_the_compilers_line(tmp_path):
    ctl = controllers(P)["default"]
    d = _firmware_dir(tmp_path, ctl)
    src = (d / "pad_controller.c").read_text("utf-8")
    (d / "pad_controller.c").write_text(src.replace("v_q = p + integ;", "v_q = p + integ"))
    with pytest.raises(InputError, match=r"does not build: .*pad_controller\.c:\d+.*error"):
        VectorDrive(ctl, 5.0, firmware_dir=d)
    # a step that is not the header's API: the missing symbol is named
    (d / "pad_controller.c").write_text(
        src.replace("void pad_ctrl_step(", "void pad_ctrl_step_renamed(")
    )
    with pytest.raises(InputError, match="pad_ctrl_step"):
        VectorDrive(ctl, 5.0, firmware_dir=d)


def test_a_firmware_made_for_another_drive_or_incomplete_is_refused(tmp_path):
    ctl = controllers(P)["default"]
    d = _firmware_dir(tmp_path, ctl)
    fast = SpeedController.from_params(P.replace(drive={"sample_rate_hz": 8000.0}), 35.0)
    with pytest.raises(InputError, match="PAD_FIRMWARE_LOOP_HZ disagrees"):
        VectorDrive(fast, 5.0, firmware_dir=d)
    (d / "pad_controller.h").unlink()
    with pytest.raises(InputError, match=r"has no pad_controller\.h"):
        VectorDrive(ctl, 5.0, firmware_dir=d)
    with pytest.raises(InputError, match="not a directory"):
        VectorDrive(ctl, 5.0, firmware_dir=tmp_path / "nowhere")
    with pytest.raises(InputError, match="vd_v"):
        VectorDrive(ctl, 5.0, vd_v=10.0, firmware_dir=_firmware_dir(tmp_path, ctl, "fw2"))


# ---- the core's physics against the Python printing of the same equations --------------


@pytest.mark.parametrize(
    ("error_rad", "phase_rad"),
    # the angle sum's series (|ε sin u − φ| ≤ 1/16): up to its edge, and beyond it
    [(0.01, 0.0), (0.06, 0.0), (0.03, 0.03), (0.05, 0.7), (0.2, -1.3), (0.0, 0.0)],
)
def test_the_cores_derivative_is_the_printed_python_equations(error_rad, phase_rad):
    """dx/dt, F_N and F_t of the core (C, from pad_equations.h, sin α by the angle sum)
    against the same derivation printed as numpy (pad_design._equations), at random
    engaged and free states, with a lever, Coulomb friction and a mesh error of several
    sizes and phases: to 1e-12 relative (an independent evaluation of the one model)."""
    from pad_design import _equations as eq
    from pad_design.model import gear_angle, load_torque

    params = P.replace(
        motor={"transmission_error_rad": error_rad, "transmission_error_phase_rad": phase_rad}
    )
    rng = np.random.default_rng(3)
    n = 200
    model = PadModel(params, n, loads=LEVER, track_energy=True)
    m = params.motor
    x = np.zeros((model.n_state, n))
    x[4] = rng.uniform(-20.0, 20.0, n)  # θ, k θ to ±3 560 rad
    x[5] = rng.uniform(-30.0, 30.0, n)
    x[0:2] = rng.uniform(-1.2, 1.2, (2, n)) * m.orbit_radius_m  # the free ring anywhere
    x[2:4] = rng.uniform(-1.0, 1.0, (2, n)) * 0.1
    v_x, v_y = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)
    theta, omega = x[4], x[5]
    t_load = load_torque(LEVER, theta, omega)
    t_loss = -m.viscous_nms * omega - m.coulomb_nm * np.tanh(
        omega / model.contact.coulomb_smoothing_rad_s
    )
    alpha, kappa, kappa_p = gear_angle(theta, m.gear_ratio, error_rad, phase_rad)
    rho, m_t, k_x, k_y, nf = (
        m.orbit_radius_m, m.total_mass_kg, m.stiffness_x_n_per_m, m.stiffness_y_n_per_m,
        m.force_factor_n_per_v,
    )  # fmt: skip
    j = m.shaft_inertia_kgm2 + LEVER.total_inertia_kgm2
    d = m.damping_mean_ns_per_m
    # engaged
    out = np.empty_like(x)
    model.rhs(0.0, x, v_x, v_y, out, np.ones(n, np.int64))
    contact = model.contact_forces(x, v_x, v_y, np.ones(n, np.int64))
    w_dot = eq.engaged_shaft_acceleration(
        omega, alpha, kappa, kappa_p, v_x, v_y, t_load + t_loss, rho, m_t, j, k_x, k_y, nf, d
    )
    f_n = eq.engaged_normal_force(omega, alpha, kappa, kappa_p, v_x, v_y, rho, m_t, k_x, k_y, nf)
    lam = eq.engaged_tooth_torque(
        omega, alpha, kappa, kappa_p, v_x, v_y, w_dot, rho, m_t, k_x, k_y, nf, d
    )
    w = kappa * omega
    scale_w = np.abs(w_dot) + 1e-3
    np.testing.assert_allclose(out[5], w_dot, rtol=1e-12, atol=1e-12 * scale_w.max())
    np.testing.assert_allclose(contact["f_n"], f_n, rtol=1e-11, atol=1e-12 * np.abs(f_n).max())
    np.testing.assert_allclose(contact["f_t"], lam / rho, rtol=1e-11,
                               atol=1e-12 * np.abs(lam / rho).max())  # fmt: skip
    np.testing.assert_allclose(out[0], -rho * w * np.sin(alpha), rtol=1e-11, atol=1e-20)
    np.testing.assert_allclose(out[1], rho * w * np.cos(alpha), rtol=1e-11, atol=1e-20)
    np.testing.assert_allclose(out[7], t_load * omega, rtol=1e-12)
    np.testing.assert_allclose(out[8], d * (rho * w) ** 2 - t_loss * omega, rtol=1e-12)
    # free
    model.rhs(0.0, x, v_x, v_y, out, np.zeros(n, np.int64))
    a_x, a_y = eq.ring_acceleration(
        x[0], x[1], x[2], x[3], v_x, v_y, 0.0, 0.0, m_t, k_x, k_y, nf,
        m.damping_x_ns_per_m, m.damping_y_ns_per_m,
    )  # fmt: skip
    np.testing.assert_allclose(out[2], a_x, rtol=1e-12)
    np.testing.assert_allclose(out[3], a_y, rtol=1e-12)
    np.testing.assert_allclose(out[5], (t_load + t_loss) / j, rtol=1e-12)
    np.testing.assert_allclose(out[6], nf * (v_x * x[2] + v_y * x[3]), rtol=1e-12)


def test_simulate_firmware_on_the_command_line(tmp_path, capsys):
    """`pad-design simulate --firmware DIR`: the shipped directory runs (the same report as
    the built-in step, float and Q24); a broken one, a missing one, a mismatched format or
    --mode open exit 2 with one line naming the option."""
    from pad_design.cli.main import main

    fw, fwq = tmp_path / "fw", tmp_path / "fwq"
    fw.mkdir()
    fwq.mkdir()
    args = ["tune", "--bandwidth", "13Hz", "--quiet"]
    assert main([*args, "--header", str(fw / "pad_gains.h"), "--reference-c", str(fw)]) == 0
    assert main([*args, "--header", str(fwq / "pad_gains.h"), "--format", "q24",
                 "--reference-c", str(fwq)]) == 0  # fmt: skip
    capsys.readouterr()
    run = ["simulate", "--duration", "0.3s", "--json", "-"]
    reports = {}
    for name, extra in (
        ("built-in", []),
        ("firmware", ["--firmware", str(fw)]),
        ("q24", ["--format", "q24"]),
        ("q24 firmware", ["--format", "q24", "--firmware", str(fwq)]),
    ):
        assert main([*run, *extra]) == 0, name
        reports[name] = json.loads(capsys.readouterr().out)
        del reports[name]["command_line"]
    assert reports["built-in"] == reports["firmware"]
    assert reports["q24"] == reports["q24 firmware"] != reports["built-in"]
    src = (fw / "pad_controller.c").read_text("utf-8")
    (fw / "pad_controller.c").write_text(src.replace("v_q = p + integ;", "v_q = p + integ"))
    for bad, what in (
        (["--firmware", str(fw)], "--firmware .* does not build: .*error"),
        (["--firmware", str(tmp_path / "nowhere")], "--firmware .* is not a directory"),
        (["--firmware", str(fwq)], r"--firmware .* has no pad_controller\.c"),
        (["--mode", "open", "--firmware", str(fwq)], "--firmware runs a vector-control step"),
    ):
        assert main([*run, *bad]) == 2, bad
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and re.search(what, err), err
