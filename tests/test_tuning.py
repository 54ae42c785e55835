"""Tuning and verification: crossover, independent margin check, settling, lever, time domain."""

import json
import math

import control
import numpy as np
import pytest
from scipy.optimize import brentq

from pad_design.loop import DiscreteLoop
from pad_design.model import rigid_coefficients
from pad_design.params import preset
from pad_design.sampled_plant import sampled_plant, sampled_plant_matrices
from pad_design.tuning import bandwidth_for_settling, settling_time_s, tune
from pad_design.verification import simulate_steps

P = preset()
TS = P.drive.sample_time_s
LEVER = P.replace(load={"lever_mass_kg": 0.03})


@pytest.fixture(scope="module")
def result():
    return tune(P, 13.0)


def _independent_loop(params, ki, kp, f_e_hz, w):
    """L on a grid from python-control's evaluation of the sampled plant and tf algebra
    (not pad_design.plant's modal numpy); the plant itself is checked against
    solve_ivp in tests/test_plant.py and against the simulator in
    tests/test_engaged_plant_vs_simulator.py."""
    ts = params.drive.sample_time_s
    p_theta = sampled_plant(params, 2 * np.pi * f_e_hz)[2, 1]
    z = np.exp(1j * w * ts)
    c = kp + ki * ts * z / (z - 1)
    return c * (1 - 1 / z) / ts * p_theta.frequency_response(w).complex.ravel()


def test_13hz_request_gives_13hz_crossover_on_the_discrete_loop(result):
    assert result.crossover_hz == pytest.approx(13.0, rel=0.01)
    assert result.points[0].margins.crossover_w_rad_s / (2 * np.pi) == pytest.approx(13, rel=0.01)
    assert result.passed


def test_reported_margins_agree_with_a_fine_grid_numpy_check(result):
    c = result.controller
    for point in (result.points[0], result.points[-1]):
        w = 2 * np.pi * np.geomspace(0.5, 1999.9, 100_000)
        lw = _independent_loop(P, c.ki_v_per_rad, c.kp_v_s_per_rad, point.f_e_hz, w)
        mag = np.abs(lw)
        i = np.flatnonzero(np.diff(np.sign(mag - 1)))[0]
        assert w[i] == pytest.approx(point.margins.crossover_w_rad_s, rel=2e-4)
        pm = 180 + np.degrees(np.angle(lw[i]))
        assert pm == pytest.approx(point.margins.pm_deg, abs=0.05)
        ph = np.flatnonzero((np.diff(np.sign(lw.imag)) != 0) & (lw.real[:-1] < 0))
        gm_db = -20 * np.log10(mag[ph]).max()
        assert gm_db == pytest.approx(point.margins.gm_db, abs=0.05)
        assert np.max(1 / np.abs(1 + lw)) == pytest.approx(point.margins.ms, rel=1e-3)


def test_bandwidth_reproducing_fig6_settling_matches_closed_form():
    """Fig. 6 settles in ≈ 75 ms. Closed form: J s² + B s + K G = 0 (rigid loop), 2 % settling.

    With V_d = 0 the sampled plant is the rigid one (no synchronous stiffness in the
    hold), so the closed form applies up to sampling and delay; with the preset's
    V_d = 10 V the hold adds dynamics and the bandwidth for 75 ms moves (reported).
    """
    settling_s = 0.075
    no_vd = P.replace(drive={"vd_setpoint_v": 0.0})
    rc = rigid_coefficients(P)
    j, b = rc.inertia_kgm2, rc.damping_nms

    def settling_of(f_hz):
        wc = 2 * np.pi * f_hz
        kg = wc * abs(1j * wc * j + b)  # |L(jω_c)| = 1 for L = K G/(s (J s + B))
        p1, p2 = np.sort(-np.roots([j, b, kg]).real)

        def y(t):
            return 1 - (p2 * np.exp(-p1 * t) - p1 * np.exp(-p2 * t)) / (p2 - p1)

        return brentq(lambda t: y(t) - 0.98, 1e-6, 10.0)

    f_closed = brentq(lambda f: settling_of(f) - settling_s, 2.0, 18.0)
    f_bw = bandwidth_for_settling(no_vd, settling_s)
    assert f_bw == pytest.approx(f_closed, rel=0.05)  # sampling and delay make the rest
    # and roughly the first-order estimate ω_c ≈ ln(50)/t_s of the paper's "first order"
    assert f_bw == pytest.approx(math.log(50) / settling_s / (2 * math.pi), rel=0.15)
    # the 13 Hz default settles faster than ln(50)/ω_c: the 90 Hz mechanical pole
    assert settling_time_s(no_vd, 13.0) == pytest.approx(settling_of(13.0), rel=0.05)
    assert settling_time_s(no_vd, 13.0) < math.log(50) / (2 * math.pi * 13.0)
    # the preset's V_d = 10 V: still a first-order-like loop within 15 % of the estimate
    f_preset = bandwidth_for_settling(P, settling_s)
    assert f_preset == pytest.approx(math.log(50) / settling_s / (2 * math.pi), rel=0.15)


def test_lever_load_integral_design_solves_and_shows_the_lost_margin():
    r = tune(LEVER, 13.0, speeds_hz=(0.0, 500.0))
    assert r.crossover_hz == pytest.approx(13.0, rel=0.01)
    rc = rigid_coefficients(LEVER)
    wc = 2 * np.pi * 13
    # L ≈ Ki G/(s(Js + B)) · z^-d ZOH: PM = atan(B/(J ω_c)) − ω_c T_s (d + ½)
    pm_closed = math.degrees(
        math.atan(rc.damping_nms / (rc.inertia_kgm2 * wc))
        - wc * TS * (LEVER.drive.delay_samples + 0.5)
    )
    assert r.points[0].margins.pm_deg == pytest.approx(pm_closed, abs=0.3)
    assert not r.passed and any("PM" in f for f in r.failures)
    assert r.points[0].step is None  # no time domain on an unstable loop
    pi = tune(LEVER, 13.0, controller="pi", speeds_hz=(0.0, 500.0))
    assert pi.crossover_hz == pytest.approx(13.0, rel=0.01)
    assert pi.points[0].margins.pm_deg > 80.0 and pi.points[0].stable
    assert pi.controller.kp_v_s_per_rad / pi.controller.ki_v_per_rad == pytest.approx(
        rc.inertia_kgm2 / rc.damping_nms
    )
    # the engaged plant has no frame-shifted bender resonance: at 500 Hz electric the PI's
    # gain margin is set by the sampling (its phase crossover lies near Nyquist), and passes
    m500 = pi.points[1].margins
    assert m500.gm_db > 20.0 and m500.gm_w_rad_s / (2 * np.pi) > 400.0
    assert not any("GM" in f for f in pi.failures)


def test_time_domain_matches_python_control_closed_loop():
    """speed_law stepped with the plant matrices vs control.forced_response of the linear loop."""
    r = tune(P, 13.0, speeds_hz=(300.0,))
    c = r.controller
    omega_e = 2 * np.pi * 300
    loop = DiscreteLoop(sampled_plant_matrices(P, omega_e), c)
    step = 0.5  # rad/s: far from the V_q limit
    sim = simulate_steps([loop], c, 0.1, omega_step_rad_s=step)
    plant = sampled_plant(P, omega_e)  # hold and delay inside
    p_vq = plant[[1, 2], 1]  # v_q → (Ω, θ)
    c_num, c_den = c.error_to_vq()
    ctrl = control.ss(control.tf(c_num, c_den, TS))
    meas = control.ss(control.tf([1, -1], [TS, 0], TS))
    # u = C (Ω_ref − meas·θ), θ = P_θ·u, Ω = P_Ω·u
    u_over_ref = control.feedback(ctrl, meas * p_vq[1, 0])
    omega_over_ref = u_over_ref * p_vq[0, 0]
    speed_over_ref = u_over_ref * meas * p_vq[1, 0]
    n = sim["t_s"].size
    for sys, key in ((omega_over_ref, "omega_rad_s"), (speed_over_ref, "speed_rad_s")):
        resp = control.forced_response(sys, T=sim["t_s"], U=np.full(n, step))
        np.testing.assert_allclose(sim[key][0], resp.outputs, atol=2e-5 * step)
    assert r.points[0].step.settling_s > 0


def test_json_is_si_with_units_in_keys(result):
    data = json.loads(json.dumps(result.to_json()))
    assert data["crossover_hz"] == pytest.approx(13.0, rel=0.01)
    assert data["controller"]["ki_ts_v_s_per_rad"] == pytest.approx(
        result.controller.ki_v_per_rad * TS
    )
    assert len(data["points"]) == 6
    assert data["points"][0]["phase_margin_deg"] == pytest.approx(result.points[0].margins.pm_deg)
    assert data["worst_speed_electric_hz"] == result.worst.f_e_hz
    m = P.motor
    k, rho = m.gear_ratio, m.orbit_radius_m
    stiffness = k**2 * rho**2 * abs(m.stiffness_x_n_per_m - m.stiffness_y_n_per_m)
    assert data["plant"]["asymmetry_stiffness_nm_per_rad"] == pytest.approx(stiffness, rel=1e-6)


def test_a_design_speed_away_from_standstill_puts_the_crossover_there():
    """Designed at 300 Hz electric, the loop crosses at 13 Hz *at 300 Hz* (not at standstill)."""
    r = tune(P, 13.0, speeds_hz=(0.0, 300.0), design_speed_hz=300.0)
    at = {p.f_e_hz: p.margins.crossover_w_rad_s / (2 * np.pi) for p in r.points}
    assert at[300.0] == pytest.approx(13.0, rel=1e-3)
    assert r.crossover_hz == pytest.approx(13.0, rel=1e-3)
    assert at[0.0] > 13.0 * 1.02  # the gain falls with speed: more crossover at standstill
    r0 = tune(P, 13.0, speeds_hz=(0.0, 300.0))
    assert r.controller.ki_v_per_rad > 1.02 * r0.controller.ki_v_per_rad


def test_one_encoder_count_steps_vq_by_the_gains_times_the_count_speed():
    one_count = 2 * np.pi / (P.drive.counts_per_rev * TS)  # rad/s per count per sample
    r = tune(P, 13.0, speeds_hz=(0.0,))
    c = r.controller
    assert r.count_ripple_v == pytest.approx(c.ki_v_per_rad * TS * one_count, rel=1e-12)
    pi = tune(LEVER, 13.0, controller="pi", speeds_hz=(0.0,))
    expected = (pi.controller.kp_v_s_per_rad + pi.controller.ki_v_per_rad * TS) * one_count
    assert pi.count_ripple_v == pytest.approx(expected, rel=1e-12)
    assert pi.count_ripple_v > 10.0  # the lever's PI: one count is volts of V_q chatter


def test_the_report_says_when_the_encoder_is_coarser_than_the_settling_band():
    """The band is 2 % of the 100 Hz electric step; one count per sample is 2π/(CPR T_s)."""
    r = tune(P, 13.0, speeds_hz=(0.0, 300.0))
    band = 0.02 * 2 * np.pi * 100.0 / P.motor.gear_ratio
    assert r.settling_band_rad_s == pytest.approx(band, rel=1e-12)
    assert not r.encoder_resolves_settling  # 0.628 rad/s against 0.0706
    assert "coarser than the 2 % settling band" in r.table()
    assert r.to_json()["encoder_resolves_settling_band"] is False
    # 9 × the lines puts one count per sample (0.0698 rad/s) just inside the band
    fine = tune(P.replace(drive={"encoder_ppr": 9 * P.drive.encoder_ppr}), 13.0, speeds_hz=(0.0,))
    assert fine.encoder_resolves_settling and "coarser" not in fine.table()


def test_periodic_index_is_the_detent_stiffness_over_the_loops_stiffness():
    """γ = max|P_θT/(1 + L)|·(k²ρ²|K_x − K_y| + k_mesh): at low frequency
    |P_θT/(1 + L)| = 1/(G Ki) (the integral loop is a position spring), so γ ≥ the ratio of
    the stiffnesses, and not much more (the loop hardly peaks); the mesh stiffness is its
    closed form kGε|V| at standstill; 0 for equal axes and perfect gearing."""
    from pad_design.plant import asymmetry_stiffness_nm_per_rad

    r = tune(P, 13.0, speeds_hz=(0.0, 300.0))
    g = rigid_coefficients(P).torque_constant_nm_per_v
    eps = P.motor.transmission_error_rad
    for p in r.points:
        ratio = (asymmetry_stiffness_nm_per_rad(P) + p.mesh_stiffness_nm_per_rad) / (
            g * r.controller.ki_v_per_rad
        )
        assert ratio * (1 - 1e-6) <= p.periodic_index <= 1.2 * ratio
        if p.f_e_hz == 0.0:
            v = math.hypot(r.controller.vd_v, p.steady_vq_v)
            k = P.motor.gear_ratio
            assert p.mesh_stiffness_nm_per_rad == pytest.approx(k * g * eps * v, rel=0.02)
    sym = P.replace(motor={"f_y_hz": P.motor.f_x_hz, "transmission_error_rad": 0.0})
    assert all(p.periodic_index == pytest.approx(0.0, abs=1e-9) for p in tune(sym, 13.0).points)


def test_the_verified_step_is_the_papers_fig6_step():
    """Fig. 6: a step of 0.56 rev/s (100 Hz electric); its peak V_q at least holds the
    viscous loss at the new speed."""
    r = tune(P, 13.0, speeds_hz=(0.0,))
    step = r.points[0].step
    assert step.step_rad_s == pytest.approx(0.56 * 2 * np.pi, rel=0.01)  # 0.56 rev/s
    assert step.step_rad_s == pytest.approx(2 * np.pi * 100.0 / P.motor.gear_ratio, rel=1e-12)
    rc = rigid_coefficients(P)
    # the steady V_q after the step holds the viscous loss at the new speed
    assert step.peak_vq_v >= rc.damping_nms * step.step_rad_s / rc.torque_constant_nm_per_v


def test_a_load_beyond_the_voltage_limit_fails_naming_the_speed():
    """A constant brake of 25 mN·m needs V_q ≈ 70 V, beyond the 49 V limit: no operating point."""
    heavy = P.replace(load={"torque_nm": -25e-3})
    r = tune(heavy, 13.0, speeds_hz=(0.0, 300.0))
    for p in r.points:
        assert not p.steady_ok and p.steady_vq_v > r.controller.vq_limit_v
    assert not r.passed
    assert any("exceeds the V_q limit" in f and "at 300 Hz electric" in f for f in r.failures)
    light = P.replace(load={"torque_nm": -5e-3})
    assert all(p.steady_ok for p in tune(light, 13.0, speeds_hz=(0.0, 300.0)).points)


def test_the_tutorials_rig_fails_as_it_says_and_passes_as_it_says(tmp_path):
    """docs/tutorial.md's two my_rig.toml files, read from the page and tuned as it says."""
    import pathlib
    import re

    from pad_design.params import load_params

    page = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "tutorial.md").read_text()
    first, second = re.findall(r"```toml\n(.*?)```", page, flags=re.S)
    (tmp_path / "a.toml").write_text(first)
    (tmp_path / "b.toml").write_text(second)
    failing = tune(load_params(tmp_path / "a.toml"), 13.0)
    assert not failing.passed
    assert not any(p.stable for p in failing.points)  # I-only with the lever: unstable
    assert all(-1.0 < p.margins.pm_deg < 0.0 for p in failing.points)  # PM ≈ −0.3°
    at = {c.f_e_hz: c for c in failing.contact}
    assert at[500.0].vq_load_v == pytest.approx(49.0, abs=0.6)  # the page's "about 49 V"
    assert not at[500.0].carries_load  # above the V_q limit
    assert at[200.0].carries_load and at[200.0].vd_min_v == pytest.approx(13.6, abs=0.05)
    assert not at[200.0].passed  # 10 V < 13.6 V
    # the same rig with PI at 13 Hz and V_d 14 V up to 200 Hz: V_q saturates in the step
    rig = load_params(tmp_path / "b.toml")
    fast = tune(rig, 13.0, controller="pi", speeds_hz=(0.0, 100.0, 200.0))
    assert not fast.passed and all(p.step.saturated for p in fast.points)
    passing = tune(rig, 7.0, controller="pi", speeds_hz=(0.0, 100.0, 200.0))
    assert passing.passed and passing.controller.vd_v == 14.0
    assert max(c.vd_min_v for c in passing.contact) < 14.0
    assert not any(p.step.saturated for p in passing.points)
