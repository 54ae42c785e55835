"""The simulator against the paper's experiments (sec. IV-V) and the rigid model (13)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from pad_design.model import rigid_coefficients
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


def _ripple_lines(res, f_hz, index, t_from_s=0.05):
    """(mean speed, spectrum amplitude at f, at 2f, strongest line's frequency) after t_from,
    of the speed from θ differences (what the encoder sees: the *sampled* Ω carries the
    held vector's step at each sample, 6 % on the ripple here)."""
    t, late = res.t_s, res.t_s > t_from_s
    th = res["theta"][late, index]
    mean_speed = (th[-1] - th[0]) / (t[late][-1] - t[late][0])
    w = np.diff(th) / TS
    x = w - np.mean(w)
    n = x.size
    spec = np.abs(np.fft.rfft(x * np.hanning(n))) * 4 / n  # Hann: amplitude of a line
    freqs = np.fft.rfftfreq(n, TS)
    at = [spec[np.argmin(np.abs(freqs - h * f_hz))] for h in (1, 2)]
    return mean_speed, at[0], at[1], freqs[np.argmax(spec)]


def test_open_loop_frequency_steps_run_synchronous_with_a_gearing_ripple_at_the_electric_period():
    """Fig. 4 (no load, 100 V): steps to 20 and 100 Hz stay synchronous, and the speed ripples
    at the electric period: the gearing's transmission error A(θ) − kθ = ε sin(kθ + φ_ε)
    modulates the synchronous torque G V sin(ψ − A(θ)): the rotor, held by the synchronous
    stiffness K_sync = k G V, is driven by G V ε at ω_e, a speed ripple of amplitude
    ω_e G V ε / |K_sync − J ω_e² + jB ω_e| (≈ ε Ω: the paper's "gearing profile"). With
    perfect gearing (ε = 0) the only ripple is the x/y asymmetry's torque ½kρ²(K_x − K_y)
    sin 2α at 2f, with amplitude 2ω_e ΔT / |K_sync − J(2ω_e)² + jB·2ω_e| — the two closed
    forms, each checked with the other term absent."""
    from pad_design.model import rigid_coefficients

    f_hz = np.array([20.0, 100.0])
    perfect = P.replace(motor={"transmission_error_rad": 0.0})
    symmetric = P.replace(motor={"f_y_hz": P.motor.f_x_hz})
    runs = {}
    for name, p in (("preset", P), ("perfect", perfect), ("symmetric", symmetric)):
        drive = OpenLoopDrive(50.0, frequency_step(f_hz, 0.005), TS, K, p.drive.voltage_limit_v)
        runs[name] = simulate(PadModel(p, 2), drive, 0.25)
    m, rc = P.motor, rigid_coefficients(P)
    assert m.transmission_error_rad > 0  # the preset has the gearing error
    g, j, b = rc.torque_constant_nm_per_v, rc.inertia_kgm2, rc.damping_nms
    k_sync = K * g * 50.0
    d_torque = 0.5 * K * m.orbit_radius_m**2 * abs(m.stiffness_x_n_per_m - m.stiffness_y_n_per_m)
    for i, f in enumerate(f_hz):
        sync = 2 * math.pi * f / K
        w1, w2 = 2 * math.pi * f, 2 * 2 * math.pi * f
        gear = w1 * g * 50.0 * m.transmission_error_rad / abs(k_sync - j * w1**2 + 1j * b * w1)
        asym = w2 * d_torque / abs(k_sync - j * w2**2 + 1j * b * w2)
        for name, res in runs.items():
            assert res.teeth_slipped_abs[i] == 0 and res.contact_losses[i] == 0, name
            mean_speed, line_f, line_2f, strongest = _ripple_lines(res, f, i)
            assert mean_speed == pytest.approx(sync, rel=0.02)
            if name == "preset":  # the paper's observation: the ripple is at the electric period
                assert strongest == pytest.approx(f, rel=0.05)
                assert line_f > 1.5 * line_2f
            if name == "symmetric":  # the transmission error alone: its closed form
                assert line_f == pytest.approx(gear, rel=0.03)
                assert line_2f < 0.05 * line_f
                # and its phase on the tooth: Ω ≈ Ω_sync (1 − ε H cos(kθ + φ_ε)), H the
                # synchronous spring's gain, so the cos term is negative and the sin term
                # small (a sign error between α and κ in the mesh would flip it)
                th = res["theta"][res.t_s > 0.05, i]
                w = np.diff(th) / TS
                x = K * 0.5 * (th[1:] + th[:-1]) + m.transmission_error_phase_rad
                basis = np.column_stack([np.cos(x), np.sin(x), np.ones_like(x)])
                (a, b_sin, _), *_ = np.linalg.lstsq(basis, w, rcond=None)
                h = k_sync / (k_sync - j * w1**2)
                assert a == pytest.approx(-m.transmission_error_rad * sync * h, rel=0.03)
                assert abs(b_sin) < 0.1 * abs(a)
            if name == "perfect":  # the asymmetry alone: its closed form
                assert line_2f == pytest.approx(asym, rel=0.15)
                assert line_f < 0.05 * line_2f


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
    # eight starts spread over a tooth and over a count: with the preset's encoder one run's
    # settling depends on where its counts lock (1.0–3.4× here), their mean speed does not
    n = 8
    cpr = P.drive.counts_per_rev
    theta0 = (np.floor(np.arange(n) / n * cpr / K) + (np.arange(n) + 0.5) / n) * 2 * math.pi / cpr
    res = simulate(PadModel(P, n), VectorDrive(ctrl, ref), 0.25, theta0_rad=theta0)
    for i in range(n):
        rep = pullout_report(res, index=i)
        assert rep.passed and rep.teeth_slipped == 0
    runs = [window_mean_speed(res.t_s, res["theta"][:, i] - theta0[i]) for i in range(n)]
    t, w = runs[0][0], np.mean([w for _, w in runs], axis=0)
    settling_s = settling_time(t, w, ref)
    # the count locks make the preset settle later than the linear loop (docs/tuning.md),
    # never earlier: within 30 % (with a finer encoder within 10 %,
    # test_engaged_plant_vs_simulator.py::test_tune_settling_is_the_simulators)
    assert settling_tuned_s * 0.95 <= settling_s <= settling_tuned_s * 1.3
    assert np.mean(w[t > 0.15]) == pytest.approx(ref, rel=0.005)
    # like with like: the tuning's linear step response through the same window
    loop = DiscreteLoop(sampled_plant_matrices(P, 0.0), ctrl)
    lin = simulate_steps([loop], ctrl, 0.25, ref)
    theta_lin = np.concatenate([[0.0], np.cumsum(lin["omega_rad_s"][0]) * TS])
    t_l, w_l = window_mean_speed(np.arange(theta_lin.size) * TS, theta_lin)
    assert settling_time(t_l, w_l, ref) * 0.95 <= settling_s <= settling_time(t_l, w_l, ref) * 1.3


#: the Fig. 7 load: full (rated) load braking until T_EASE, then a third of it
FULL_LOAD_NM, EASED_LOAD_NM, T_EASE_S = 15e-3, 5e-3, 0.25


def braking_load(t_s, theta, omega):
    """User load torque: −15 mN·m (braking), ramped in over 50 ms, until T_EASE_S, then −5 mN·m."""
    full = FULL_LOAD_NM * min(t_s / 0.05, 1.0)
    return np.full(theta.shape, -(full if t_s < T_EASE_S else EASED_LOAD_NM))


def test_500hz_full_load_saturates_vq_without_a_slip_and_recovers():
    params = P.replace(drive={"limit_strategy": "channel", "vd_setpoint_v": 50.0})
    ctrl, _ = tuned_controller(params, 13.0)
    # the claim is the paper's physics, not the firmware's protection: the shaft stands for
    # 0.24 s under the load (the stuck check would latch), and when the load lets go it is
    # thrown to 2.5x the reference (past twice the verified range: an encoder jump)
    ctrl = replace(ctrl.with_speed_range(2000.0), stuck_time_s=10.0)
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
    assert not rep.pulled_out and rep.final_speed_rad_s == pytest.approx(ref, rel=0.05)
    # judged tooth by tooth over the whole run, the speed was not held (the paper's claim
    # is synchronism, not speed): it first came within 10 % only after the load eased,
    # and was thrown past 2x the reference then
    assert not rep.tracking and rep.settled_s > T_EASE_S and rep.speed_ratio_max > 2.0
    assert any("does not hold the speed" in r for r in rep.reasons)


def test_500hz_under_the_lever_saturates_while_it_brakes_and_reaches_168_rpm_as_it_eases():
    """Fig. 7 and the abstract with the paper's own load, the lever (full load: 14.7 mN·m at
    its peak): reference 500 Hz electric (168 rpm, 2.5 × the rated speed), V_d = 50 V, V_q
    limited per channel (``channel``), a PI at 13 Hz. Over 4 s, six lever turns: no tooth
    slips, the ring never leaves the gear, Δα bounded, the shaft never reverses, V_q at its
    limit while the lever brakes (the speed falls below 80 % of the reference in every turn:
    with 50 V of V_d the saturated torque is below the lever's peak), and in every turn the
    speed comes back to within 1.5 % of 168 rpm as the lever eases — the paper's "saturated
    when the load is braking, but as soon as the load torque diminishes the controller
    recovers"."""
    params = P.replace(load=LEVER, drive={"limit_strategy": "channel", "vd_setpoint_v": 50.0})
    ctrl, _ = tuned_controller(params, 13.0, controller="pi")
    ref = 2 * math.pi * 500 / K
    res = simulate(PadModel(params), VectorDrive(ctrl, lambda t: ref * min(t / 0.5, 1.0)), 4.0)
    rep = pullout_report(res, load=LEVER)
    assert rep.teeth_slipped == 0 and res.contact_losses[0] == 0
    assert rep.lever_peak_reached
    t, w = window_mean_speed(res.t_s, res["theta"][:, 0], n=round(1 / (500 * TS)))
    th = res["theta"][:, 0]
    after = t > 1.0
    assert np.all(w[after] > 0.5 * ref)  # never reverses, never near a stop
    assert np.all(np.abs(res["delta_alpha"][res.t_s > 1.0, 0]) < math.pi / 2)
    assert 0.3 < res.time_in_limit_s[0] / res.duration_s < 0.8
    # turn by turn after the ramp: down while the lever brakes, back to 168 rpm as it eases
    turns = np.floor((th[: w.size] - th[np.searchsorted(t, 1.0)]) / (2 * math.pi))
    whole = [n for n in np.unique(turns[after]) if 0 <= n < turns[-1]]
    assert len(whole) >= 4
    for n in whole:
        sel = after & (turns == n)
        assert w[sel].min() < 0.8 * ref and w[sel].max() > 0.985 * ref, n


def test_open_loop_at_full_load_does_not_start_above_67_rpm_from_a_frequency_step():
    """The conclusion: at full load (the lever) the open loop "would not start above 67 rpm"
    (200 Hz electric), where vector control runs 168 rpm (the test above). From a frequency
    step at 100 Vpp (Fig. 4's start: contact first, then the frequency) it does not start at
    250, 300 and 400 Hz, while 20 Hz starts; with the 5 cm lever's inertia the step's pull-in
    limit lies between 20 and 50 Hz, and it falls roughly as 1/√J (docs/validation.md, the
    lever scan of benchmarks/calibrate_preset.py). Started by a
    0.5 s frequency ramp instead, the same open loop runs at 300 Hz: the paper's figure is
    a statement about its start."""
    f_hz = np.array([20.0, 250.0, 300.0, 400.0])
    step = OpenLoopDrive(np.full(f_hz.size, 50.0), frequency_step(f_hz, 0.005), TS, K, 50.0)
    res = simulate(PadModel(P, f_hz.size, loads=LEVER), step, 3.0, record_every=8)
    reports = [
        pullout_report(res, i, target_speed_rad_s=2 * math.pi * f / K, load=LEVER)
        for i, f in enumerate(f_hz)
    ]
    assert reports[0].passed and reports[0].lever_peak_reached  # 20 Hz carries the lever
    for rep in reports[1:]:
        # not started: the shaft stays put, the ring leaving and re-entering its tooth gap
        # (thousands of contact losses, with or without a net tooth slipped)
        assert rep.stalled and not rep.passed and rep.contact_losses > 1000
    ramp = OpenLoopDrive(50.0, frequency_ramp(300.0, 0.0, 0.5), TS, K, 50.0)
    res = simulate(PadModel(P, loads=LEVER), ramp, 2.0, record_every=8)
    rep = pullout_report(res, target_speed_rad_s=2 * math.pi * 300.0 / K, load=LEVER)
    assert rep.passed and res.final_state[4, 0] > _lever_peak() + math.pi


def test_the_lever_that_starts_the_open_loop_at_67_rpm_cannot_hold_168_rpm_in_fig7():
    """Two claims that pick the lever's inertia (the paper gives only m g L): an open loop
    that starts from a step up to 67 rpm (200 Hz electric) needs J ≈ 7.5e-6 kg·m² (300 g at
    5 mm), where Fig. 7's lever, no longer a flywheel, throws the shaft to twice 168 rpm in
    its assisting half; the 5 cm lever holds Fig. 7 (every turn back to 168 rpm, held) but
    its open loop starts from a step only at 20 Hz. The functions are the calibration
    script's own (benchmarks/calibrate_preset.py prints the whole scan)."""
    import importlib.util
    import pathlib
    from dataclasses import replace

    path = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "calibrate_preset.py"
    spec = importlib.util.spec_from_file_location("calibrate_preset", path)
    cal = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cal)
    f_hz = np.array([20.0, 100.0, 200.0])
    mgl = LEVER.lever_mass_kg * LEVER.lever_length_m
    short = replace(LEVER, lever_mass_kg=mgl / 0.005, lever_length_m=0.005)
    paper = cal.open_loop_starts(P, LEVER, f_hz, frequency_step(f_hz, 0.005))
    small = cal.open_loop_starts(P, short, f_hz, frequency_step(f_hz, 0.005))
    assert paper == {20: True, 100: False, 200: False}
    assert small[200]
    fig7_paper, fig7_small = cal.fig7_under_lever(P, LEVER), cal.fig7_under_lever(P, short)
    assert fig7_paper["slips"] == 0 and fig7_paper["min"] > 0.5
    assert 0.985 < fig7_paper["turn_peak_min"] and fig7_paper["turn_peak_max"] < 1.1
    assert fig7_small["turn_peak_min"] > 1.5  # thrown far past 168 rpm every turn


def _lever_peak(theta0: float = 0.0) -> float:
    from pad_design.simulation.report import lever_peak_angle_rad

    return lever_peak_angle_rad(LEVER, theta0)


@pytest.mark.parametrize("f_hz", (20.0, 100.0), ids=("20Hz", "100Hz"))
def test_open_loop_under_the_lever_stalls_below_90vpp_at_an_angle_growing_with_voltage(f_hz):
    """Fig. 8 open loop: 60, 70, 80 Vpp stall; 90 and 100 Vpp carry the lever past its peak.

    The stall angle (where the shaft stops, ``PulloutReport.stall_angle_rad``) grows with
    the voltage, roughly linearly (the two slopes within a factor 2.5), as the paper says,
    and the motor stalls at or before the quasi-static pull-out angle
    (:func:`quasi_static_stall_angle_rad`, the same growth), within 0.1 rad of it at 60
    and 70 Vpp at 100 Hz. The first slip's angle is chaotic (see the test of the verdicts
    against the step size).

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
    # and before the quasi-static pull-out angle (the closed form that grows with V), give or
    # take how far the shaft's kinetic energy ½JΩ² carries it against the lever's torque
    # slope m g L cos θ_s (0.06 rad at 20 Hz, 0.3 rad at 100 Hz)
    theta_s = quasi_static_stall_angle_rad(v_pp[:3] / 2)
    mgl = LEVER.lever_mass_kg * 9.80665 * LEVER.lever_length_m
    j = rigid_coefficients(P).inertia_kgm2 + LEVER.total_inertia_kgm2
    carry = (2 * math.pi * f_hz / K) * np.sqrt(j / (mgl * np.maximum(np.cos(theta_s), 1e-3)))
    assert np.all(stall[:3] < theta_s + carry + 0.02)
    # the stall angle, where the shaft stopped: grows with V, roughly linearly
    sync = 2 * math.pi * f_hz / K
    stopped = np.array(
        [pullout_report(res, i, sync, load=LEVER).stall_angle_rad for i in range(3)]
    )
    assert np.all(np.isfinite(stopped)) and np.all(np.diff(stopped) > 0)
    slopes = np.diff(stopped)
    assert slopes.max() < 2.5 * slopes.min()
    assert np.all(stopped < theta_s + carry + 0.02) and np.all(stopped >= stall[:3] - 1e-9)
    if f_hz == 100.0:  # a smooth start: the quasi-static angle itself
        assert np.all(np.abs(stopped[:2] - theta_s[:2]) < 0.1)


def quasi_static_stall_angle_rad(v_amp_v: np.ndarray) -> np.ndarray:
    """The lever angle at which the open loop's largest steady torque meets the lever's:
    G V sin δ_c = m g L sin θ (lever zero at π/2), with δ_c the load angle at which the ring
    leaves the gear, N V cos δ_c = K_s ρ (F_N of (13a) at standstill), or π/2 when the torque
    peak comes first; π/2 when the motor out-pulls the lever. Roughly linear in V over
    60–80 Vpp: the paper's "stall angle following roughly a linear relationship"."""
    m = P.motor
    g = rigid_coefficients(P).torque_constant_nm_per_v
    v = np.asarray(v_amp_v, float)
    preload_v = m.stiffness_mean_n_per_m * m.orbit_radius_m / m.force_factor_n_per_v
    sin_dc = np.sqrt(1.0 - np.minimum(preload_v / v, 1.0) ** 2)
    mgl = LEVER.lever_mass_kg * 9.80665 * LEVER.lever_length_m
    return np.arcsin(np.minimum(g * v * sin_dc / mgl, 1.0))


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
