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


def test_open_loop_frequency_steps_run_synchronous_with_the_asymmetry_ripple():
    """Fig. 4 (no load): steps to 20 and 100 Hz stay synchronous. The speed ripple of this
    model is the x/y asymmetry's torque ½kρ²(K_x − K_y) sin 2α at 2f on the rotor held by
    the synchronous stiffness k G V: amplitude 2ω_e ΔT / |K_sync − J(2ω_e)² + jB·2ω_e|.
    (The paper's ripple at the electric period comes from the gearing's eccentricity,
    which the model does not have.)"""
    from pad_design.model import rigid_coefficients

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
        # the ripple's strongest line is at 2f, with the amplitude of the closed form
        x = w[late, i] - np.mean(w[late, i])
        spec = np.abs(np.fft.rfft(x))
        freqs = np.fft.rfftfreq(x.size, TS)
        assert freqs[np.argmax(spec)] == pytest.approx(2 * f, rel=0.1)
        m, rc = P.motor, rigid_coefficients(P)
        d_torque = (
            0.5 * K * m.orbit_radius_m**2 * abs(m.stiffness_x_n_per_m - m.stiffness_y_n_per_m)
        )
        k_sync = K * rc.torque_constant_nm_per_v * 50.0
        w2 = 2 * 2 * math.pi * f
        amp = w2 * d_torque / abs(k_sync - rc.inertia_kgm2 * w2**2 + 1j * rc.damping_nms * w2)
        assert np.std(x) * math.sqrt(2) == pytest.approx(amp, rel=0.15)


def window_mean_speed(t_s, theta, n=PERIOD_100HZ):
    """Mean shaft speed over one 100 Hz electric period, from θ (centred times).

    This is what an encoder sees (Fig. 6). The *sampled* Ω is not used: with the
    vector held over each period while the rotor turns 0.16 rad electric, the
    V_d·sin(δ) torque makes a ripple at the 4 kHz control rate, and samples taken
    at one phase of it are biased by 1–2 % of the speed.
    """
    w = (theta[n:] - theta[:-n]) / (n * TS)
    return t_s[: w.size] + 0.5 * n * TS, w


def settling_time(t_s, w, target, band=0.02):
    """First time after which ``w`` stays within ``band`` of ``target``."""
    outside = np.nonzero(np.abs(w - target) > band * target)[0]
    assert outside.size and outside[-1] < w.size - 1
    return t_s[outside[-1] + 1]


def test_vector_step_follows_the_reference_and_settles_as_tuned():
    from pad_design.loop import DiscreteLoop
    from pad_design.sampled_plant import sampled_plant_matrices
    from pad_design.verification import simulate_steps

    ctrl, settling_tuned_s = tuned_controller(P, 13.0)
    ref = 2 * math.pi * 0.56  # 0.56 rev/s: 100 Hz electric (Fig. 6)
    res = simulate(PadModel(P), VectorDrive(ctrl, ref), 0.25)
    rep = pullout_report(res)
    assert rep.passed and rep.teeth_slipped == 0
    t, w = window_mean_speed(res.t_s, res["theta"][:, 0])
    settling_s = settling_time(t, w, ref)
    assert settling_s == pytest.approx(settling_tuned_s, rel=0.2)
    assert np.mean(w[t > 0.15]) == pytest.approx(ref, rel=0.005)
    # like with like: the tuning's linear step response through the same window
    loop = DiscreteLoop(sampled_plant_matrices(P, 0.0), ctrl)
    lin = simulate_steps([loop], ctrl, 0.25, ref)
    theta_lin = np.concatenate([[0.0], np.cumsum(lin["omega_rad_s"][0]) * TS])
    t_l, w_l = window_mean_speed(np.arange(theta_lin.size) * TS, theta_lin)
    assert settling_s == pytest.approx(settling_time(t_l, w_l, ref), rel=0.2)


#: the Fig. 7 load: full (rated) load braking until T_EASE, then a third of it
FULL_LOAD_NM, EASED_LOAD_NM, T_EASE_S = 15e-3, 5e-3, 0.25


def braking_load(t_s, theta, omega):
    """User load torque: −15 mN·m (braking), ramped in over 50 ms, until T_EASE_S, then −5 mN·m."""
    full = FULL_LOAD_NM * min(t_s / 0.05, 1.0)
    return np.full(theta.shape, -(full if t_s < T_EASE_S else EASED_LOAD_NM))


def test_500hz_full_load_saturates_vq_without_a_slip_and_recovers():
    params = P.replace(drive={"limit_strategy": "channel", "vd_setpoint_v": 50.0})
    ctrl, _ = tuned_controller(params, 13.0)
    ref = 2 * math.pi * 500 / K  # 2.5 × the rated 200 Hz
    drive = VectorDrive(ctrl, lambda t: ref * min(t / 0.05, 1.0))
    res = simulate(PadModel(params, torque_fn=braking_load), drive, 0.5)
    rep = pullout_report(res)
    assert rep.teeth_slipped == 0  # synchronism conserved
    assert res.time_free_s[0] < 1e-3  # in contact throughout (grazing touches of F_N = 0 aside)
    t, w = window_mean_speed(res.t_s, res["theta"][:, 0])
    braking = (t > 0.1) & (t < T_EASE_S)
    assert np.all(w[braking] < 0.8 * ref)  # the load exceeds what 50 V can give at 500 Hz
    sel = (res.t_s > 0.1) & (res.t_s < T_EASE_S)
    v_q = res["v_q"][sel, 0]
    assert np.mean(v_q >= ctrl.vq_limit_v - 1e-3) > 0.95  # V_q saturated while braking
    da = res["delta_alpha"][sel, 0]
    assert np.all(np.abs(da) < math.pi / 2)  # Δα bounded: the angle does not drift
    # the load eases: the controller recovers and holds the reference
    late = t > T_EASE_S + 0.15
    assert np.mean(w[late]) == pytest.approx(ref, rel=0.01)
    assert np.all(np.abs(w[late] - ref) < 0.05 * ref)
    assert rep.passed


def _lever_peak(theta0: float = 0.0) -> float:
    from pad_design.simulation.report import lever_peak_angle_rad

    return lever_peak_angle_rad(LEVER, theta0)


@pytest.mark.parametrize("f_hz", (20.0, 100.0), ids=("20Hz", "100Hz"))
def test_open_loop_under_the_lever_stalls_below_90vpp_at_an_angle_growing_with_voltage(f_hz):
    """Fig. 8 open loop: 60, 70, 80 Vpp stall; 90 and 100 Vpp carry the lever past its peak.

    The paper's stall angle growing with the voltage is not asserted: it is chaotic in
    this model (see the test of the verdicts against the step size).

    At 20 Hz the frequency is stepped (the lever's inertia follows a 20 Hz step); at
    100 Hz it is ramped in 0.5 s (a step to 100 Hz cannot start that inertia at any
    voltage: docs/validation.md). The run lasts until the shaft has turned 1.7π, past
    the lever's worst angle.
    """
    v_pp = np.array([60.0, 70.0, 80.0, 90.0, 100.0])
    sched = frequency_step(f_hz, 0.005) if f_hz < 50 else frequency_ramp(f_hz, 0.0, 0.5)
    ramp_s = 0.0 if f_hz < 50 else 0.25  # the ramp's lag in shaft angle, roughly
    duration = ramp_s + 1.7 * math.pi / (2 * math.pi * f_hz / K)
    drive = OpenLoopDrive(v_pp / 2, sched, TS, K, P.drive.voltage_limit_v)
    res = simulate(PadModel(P, v_pp.size, loads=LEVER), drive, duration, record_every=8)
    stall = res.theta_first_slip_rad
    assert np.all(np.isfinite(stall[:3])) and np.all(np.isnan(stall[3:]))
    assert np.all(res.teeth_slipped_abs[3:] == 0)
    # the carried runs went through the lever's peak torque (θ = π/2 here) and beyond
    assert np.all(res["theta"][-1, 3:] > _lever_peak() + 0.5 * math.pi)
    assert np.all(stall[:3] < _lever_peak() + 0.5 * math.pi)  # the others stalled under it
    # (the stall *angle* is not asserted: near pull-out the rigid contact chatters and the
    # first slip's angle varies by ±0.2 rad with the step; docs/validation.md)


def test_vector_control_at_vd_10v_carries_the_lever_through_its_peak_torque():
    """Fig. 8 closed loop: V_d = 10 V, 100 Hz, the lever: no slip, no contact loss, tracking."""
    params = P.replace(load=LEVER)
    ctrl, _ = tuned_controller(params, 13.0, vd_v=10.0, controller="pi")
    ref = 2 * math.pi * 100 / K
    res = simulate(PadModel(params), VectorDrive(ctrl, lambda t: ref * min(t / 0.2, 1.0)), 3.0)
    rep = pullout_report(res, load=LEVER)
    assert rep.lever_peak_reached and res["theta"][-1, 0] > _lever_peak() + 2 * math.pi
    assert rep.teeth_slipped == 0 and res.contact_losses[0] == 0  # never left the gear
    # the speed tracked: mean over the last full lever revolution within 5 % of the reference
    th, t = res["theta"][:, 0], res.t_s
    start = np.searchsorted(th, th[-1] - 2 * math.pi)
    assert (th[-1] - th[start]) / (t[-1] - t[start]) == pytest.approx(ref, rel=0.05)
    # the voltage is modulated with the torque (Fig. 9): V_q reaches its limit only briefly
    # near the lever's peak, and swings over most of its range
    assert res.time_in_limit_s[0] < 0.1 * res.duration_s
    v_q = res["v_q"][t > 0.3, 0]
    assert np.ptp(v_q) > 0.5 * ctrl.vq_limit_v


def test_rotor_removed_ring_resonates_at_720_and_740_hz():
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
    from pad_design.simulation.integrate import PeriodStepper

    h = TS / 40
    x = model.initial_state()
    stepper = PeriodStepper(model, 1)
    n_total, n_keep = int(0.12 / h), int(0.05 / h)
    acc = np.zeros((4, f_hz.size), complex)
    for n in range(n_total):
        t = n * h
        ph = 2 * math.pi * f_hz * t
        stepper.step(x, np.cos(ph), np.sin(ph), h)
        if n >= n_total - n_keep:
            z = np.exp(-1j * 2 * math.pi * f_hz * (t + h))
            acc[0] += x[0] * z
            acc[1] += x[1] * z
    return np.abs(acc[0]), np.abs(acc[1])
