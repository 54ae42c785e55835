"""The simulator against the paper's experiments (sec. IV-V) and the rigid model (13)."""

import math

import numpy as np
import pytest

from pad_design.params import Load, preset
from pad_design.simulation.drive import (
    OpenLoopDrive,
    VectorDrive,
    frequency_ramp,
    frequency_step,
    tuned_controller,
)
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import ContactModel, PadModel, RigidModel
from pad_design.simulation.report import pullout_report

P = preset()
K = P.motor.gear_ratio
TS = P.drive.sample_time_s
#: the paper's lever, 30 g at 5 cm (m g L = 14.7 mN·m), hanging at θ = 0, horizontal at π/2
LEVER = Load(
    torque_nm=0.0,
    inertia_kgm2=0.0,
    lever_mass_kg=0.03,
    lever_length_m=0.05,
    lever_zero_angle_rad=math.pi / 2,
)


PERIOD_100HZ = round(1 / (100 * TS))


def period_mean(w, n=PERIOD_100HZ):
    """Moving mean over one electric period at 100 Hz (removes the gearing ripple)."""
    return np.convolve(w, np.ones(n) / n, "valid")


def test_rigid_model_reproduced_on_closed_loop_step():
    ctrl, _ = tuned_controller(P, 13.0)
    ref = 2 * math.pi * 100 / K
    flex = simulate(PadModel(P), VectorDrive(ctrl, ref), 0.1)
    rigid = simulate(RigidModel(P), VectorDrive(ctrl, ref), 0.1)
    assert flex.teeth_slipped_abs[0] == 0
    w_f, w_r = period_mean(flex["omega"][:, 0]), period_mean(rigid["omega"][:, 0])
    rms = np.sqrt(np.mean((w_f - w_r) ** 2)) / ref
    assert rms < 0.01


def test_a_open_loop_frequency_steps_are_synchronous_with_electric_ripple():
    f_hz = np.array([20.0, 100.0])
    drive = OpenLoopDrive(50.0, frequency_step(f_hz, 0.005), TS, K, P.drive.voltage_limit_v)
    res = simulate(PadModel(P, 2), drive, 0.1)
    t, w = res.t_s, res["omega"]
    for i, f in enumerate(f_hz):
        assert res.teeth_slipped_abs[i] == 0
        sync = 2 * math.pi * f / K
        late = t > 0.05  # 1 electric period at 20 Hz, 5 at 100 Hz
        th = res["theta"][late, i]
        mean_speed = (th[-1] - th[0]) / (t[late][-1] - t[late][0])
        assert mean_speed == pytest.approx(sync, rel=0.02)
        # the ripple's strongest line is at the electric frequency or its harmonic 2f
        x = w[late, i] - np.mean(w[late, i])
        spec = np.abs(np.fft.rfft(x))
        freqs = np.fft.rfftfreq(x.size, TS)
        peak = freqs[np.argmax(spec)]
        assert min(abs(peak - f), abs(peak - 2 * f)) < 0.1 * f
        assert np.std(x) > 0.005 * sync  # there is a visible ripple


def test_b_vector_step_follows_reference_and_settles_as_tuned():
    ctrl, settling_tuned_s = tuned_controller(P, 13.0)
    ref = 2 * math.pi * 0.56  # 0.56 rev/s: 100 Hz electric (Fig. 6)
    res = simulate(PadModel(P), VectorDrive(ctrl, ref), 0.15)
    rep = pullout_report(res)
    assert rep.passed and rep.teeth_slipped == 0
    w = period_mean(res["omega"][:, 0])
    t = res.t_s[: w.size] + 0.5 * TS * (res.t_s.size - w.size)
    outside = np.nonzero(np.abs(w - ref) > 0.02 * ref)[0]
    settling_s = t[outside[-1] + 1]
    assert settling_s == pytest.approx(settling_tuned_s, rel=0.2)
    assert np.mean(w[-40:]) == pytest.approx(ref, rel=0.01)


def test_c_500hz_full_load_saturates_without_skipping_and_recovers():
    params = P.replace(load=LEVER, drive={"limit_strategy": "channel", "vd_setpoint_v": 50.0})
    ctrl, _ = tuned_controller(params, 3.0, controller="pi")
    ref = 2 * math.pi * 500 / K  # 2.5 × the rated 200 Hz
    res = simulate(
        PadModel(params), VectorDrive(ctrl, lambda t: ref * min(t / 0.1, 1.0)), 0.6, record_every=4
    )
    rep = pullout_report(res)
    assert rep.teeth_slipped == 0
    assert rep.min_normal_force_n > 0
    assert rep.time_in_limit_s > 0.02  # V_q saturates while the lever brakes
    assert -math.pi / 2 < rep.delta_alpha_min_e_rad and rep.delta_alpha_max_e_rad < math.pi
    # once the lever goes over the top and assists, the speed is back on the reference
    theta, w = res["theta"][:, 0], res["omega"][:, 0]
    assisting = np.sin(theta - LEVER.lever_zero_angle_rad + math.pi / 2) < -0.5
    late = assisting & (res.t_s > 0.2)
    assert late.sum() > 10
    assert np.median(w[late]) == pytest.approx(ref, rel=0.05)


def test_d_open_loop_stalls_below_90vpp_vector_control_never_skips():
    v_pp = np.array([60.0, 70.0, 80.0, 100.0])
    drive = OpenLoopDrive(
        v_pp / 2, frequency_ramp(100.0, 0.0, 0.1), TS, K, P.drive.voltage_limit_v
    )
    res = simulate(PadModel(P, v_pp.size, loads=LEVER), drive, 0.6, record_every=8)
    stall = res.theta_first_slip_rad
    assert np.all(np.isfinite(stall[:3])) and np.isnan(stall[3])
    assert res.teeth_slipped_abs[3] == 0
    assert np.all(np.diff(stall[:3]) > 0)  # the stall angle grows with the voltage ...
    fit = np.polyfit(v_pp[:3], stall[:3], 1)
    resid = stall[:3] - np.polyval(fit, v_pp[:3])
    assert np.max(np.abs(resid)) < 0.1 * np.ptp(stall[:3])  # ... roughly linearly
    # vector control, V_d = 10 V, same lever, 100 Hz: never skips
    params = P.replace(load=LEVER)
    ctrl, _ = tuned_controller(params, 3.0, vd_v=10.0, controller="pi")
    ref = 2 * math.pi * 100 / K
    vec = simulate(
        PadModel(params),
        VectorDrive(ctrl, lambda t: ref * min(t / 0.05, 1.0)),
        0.5,
        record_every=8,
    )
    rep = pullout_report(vec)
    assert rep.teeth_slipped == 0 and rep.min_normal_force_n > 0  # synchronism conserved


def test_e_rotor_removed_ring_resonances():
    f_hz = np.arange(700.0, 762.0, 2.0)
    free = PadModel(P, f_hz.size, contact=ContactModel(enabled=False))
    # swept sine V = (cos, sin)·1 V on both channels; lock-in on u_x, u_y in steady state
    amp_x, amp_y = _lock_in(free, f_hz)
    fx = f_hz[np.argmax(amp_x)]
    fy = f_hz[np.argmax(amp_y)]
    assert fx == pytest.approx(P.motor.f_x_hz, rel=0.01)
    assert fy == pytest.approx(P.motor.f_y_hz, rel=0.01)


def _lock_in(model, f_hz):
    """Steady amplitude of u_x, u_y under V = (cos, sin)·1 V, 40 kHz ZOH, RK4."""
    from pad_design.simulation.integrate import rk4_step

    h = TS / 40
    x = model.initial_state()
    kb = np.empty((4, *x.shape))
    xt = np.empty_like(x)
    n_total, n_keep = int(0.12 / h), int(0.05 / h)
    acc = np.zeros((4, f_hz.size), complex)
    for n in range(n_total):
        t = n * h
        ph = 2 * math.pi * f_hz * t
        rk4_step(model, t, x, h, np.cos(ph), np.sin(ph), kb, xt)
        if n >= n_total - n_keep:
            z = np.exp(-1j * 2 * math.pi * f_hz * (t + h))
            acc[0] += x[0] * z
            acc[1] += x[1] * z
    return np.abs(acc[0]), np.abs(acc[1])
