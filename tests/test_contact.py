"""The contact margin's ingredients against independent evaluations (the controller's own
angle code over random shaft angles; the derived (13a) on a dense angle grid)."""

import math

import numpy as np
import pytest

from pad_design import _equations as eq
from pad_design.contact import hold_margins, psi_interval, smallest_vd
from pad_design.controller import SpeedController
from pad_design.params import preset

P = preset()
K = P.motor.gear_ratio
CPR = P.drive.counts_per_rev
TS = P.drive.sample_time_s


def _psi_by_monte_carlo(p, omega_e, n=2_000, seed=1):
    """ψ = α̂ − kθ(t) over the holds at one exact speed, from the controller's own angle
    (SpeedController.electric_angle) on random shaft angles, counts = floor."""
    rng = np.random.default_rng(seed)
    ctl = SpeedController.from_params(p, 1.0)
    m, d = p.drive.output_updates, p.drive.delay_samples
    omega = omega_e / K
    theta_n = rng.uniform(0, 2 * np.pi / K, n) + rng.integers(0, K, n) * 2 * np.pi / K
    counts = np.floor(theta_n * CPR / (2 * np.pi)).astype(np.int64)
    last = np.floor((theta_n - omega * TS) * CPR / (2 * np.pi)).astype(np.int64)
    omega_meas = ((counts - last) * (2 * np.pi / (CPR * TS))).astype(np.float32)
    alpha = ctl.electric_angle(counts, omega_meas).astype(float)  # the step's own angle
    step = (counts - last) * 2 * np.pi * K / CPR
    lo, hi = np.inf, -np.inf
    for j in range(m):  # each update over its share of the hold, d periods later
        a_j = alpha + step * ((j + 0.5) / m - 0.5)
        for tau in np.linspace(0, TS / m, 9):
            t = d * TS + j * TS / m + tau
            psi = np.angle(np.exp(1j * (a_j - K * (theta_n + omega * t))))
            lo, hi = min(lo, psi.min()), max(hi, psi.max())
    return lo, hi


@pytest.mark.parametrize(("f_e", "updates"), ((0.0, 1), (300.0, 1), (500.0, 4)))
def test_psi_interval_bounds_the_controllers_angle_and_is_reached_near_the_speed(f_e, updates):
    """At every exact speed within ±1 count per sample of ω_e the controller's ψ stays in
    the bound; at some of them it comes within 0.1 count of each end (the two count
    fractions are correlated at one speed, so no single speed reaches both ends)."""
    p = P.replace(drive={"output_updates": updates})
    count = 2 * np.pi * K / CPR
    per_sample = 2 * np.pi / (CPR * TS) * K  # one count per sample, electric rad/s
    slack_lo, slack_hi = [], []
    for w in 2 * np.pi * f_e + np.linspace(-1, 1, 64) * per_sample:
        lo, hi = psi_interval(p, w)
        mc_lo, mc_hi = _psi_by_monte_carlo(p, w)
        slack_lo.append(mc_lo - lo)
        slack_hi.append(hi - mc_hi)
    assert min(slack_lo) >= -1e-9 and min(slack_hi) >= -1e-9  # the bound holds ...
    assert min(slack_lo) < 0.1 * count and min(slack_hi) < 0.1 * count  # ... and is reached


def test_hold_minimum_is_the_minimum_over_every_angle():
    """The worst angle of (13a) with K_x ≠ K_y, against a dense θ grid of the derived F_N."""
    m = P.motor
    w_e = 2 * np.pi * 200.0
    lo, hi = psi_interval(P, w_e)
    theta = np.linspace(0, 2 * np.pi / K, 721)
    for vq in (-30.0, 0.0, 30.0):
        dense = min(
            np.min(
                eq.normal_force_hold(
                    w_e / K,
                    theta,
                    10.0,
                    vq,
                    psi,
                    K,
                    m.orbit_radius_m,
                    m.total_mass_kg,
                    m.stiffness_x_n_per_m,
                    m.stiffness_y_n_per_m,
                    m.force_factor_n_per_v,
                )
            )
            for psi in np.linspace(lo, hi, 41)
        )
        assert hold_margins(P, w_e, 10.0, vq)[0] == pytest.approx(dense, abs=1e-9)


def test_smallest_vd_is_the_root_of_the_margin():
    w_e = 2 * np.pi * 300.0
    vq = 30.0
    vd = smallest_vd(P, w_e, vq, 0.02)
    assert hold_margins(P, w_e, vd, vq)[0] == pytest.approx(0.02, abs=1e-6)
    assert hold_margins(P, w_e, vd - 0.1, vq)[0] < 0.02 < hold_margins(P, w_e, vd + 0.1, vq)[0]
    # and it grows with the speed (the hold) and with |V_q| (the torque)
    assert smallest_vd(P, w_e, 40.0, 0.02) > vd > smallest_vd(P, 2 * np.pi * 100.0, vq, 0.02)
    assert math.isinf(smallest_vd(P, w_e, 1e4, 0.02))


def test_design_load_is_the_levers_worst_braking_torque_plus_the_constant_one():
    from pad_design.contact import design_load_torque_nm

    lever = P.replace(load={"lever_mass_kg": 0.03, "torque_nm": -2e-3})
    mgl = 0.03 * 9.80665 * lever.load.lever_length_m
    assert design_load_torque_nm(lever) == pytest.approx(-2e-3 - mgl, rel=1e-12)
    assert design_load_torque_nm(P) == 0.0


def test_a_margin_between_zero_and_the_required_one_fails_naming_speed_and_load():
    from pad_design.contact import ContactPoint

    point = ContactPoint(300.0, -5e-3, 20.0, 0.03, 0.01, 45.0, -0.5, 10.0, 11.0, 0.02)
    assert not point.passed  # in contact (0.01 N > 0), but short of the 0.02 N asked for
    text = point.failure()
    assert "300 Hz electric" in text and "-5 mN·m" in text and "V_d ≥ 11 V" in text
    ok = ContactPoint(300.0, -5e-3, 20.0, 0.05, 0.05, 45.0, -0.5, 10.0, 8.0, 0.02)
    assert ok.passed and ok.failure() is None


def test_the_hold_normal_force_is_13a_on_the_held_vector_seen_from_the_rotor():
    """normal_force_hold(ψ) against (13a) applied to the stationary vector R(α̂)(V_d, V_q)
    transformed back at the rotor angle α̂ − ψ (the generated transforms, another path)."""
    m = P.motor
    rng = np.random.default_rng(7)
    theta = rng.uniform(0, 2 * np.pi / K, 50)
    psi = rng.uniform(-0.5, 0.5, 50)
    v_d, v_q, omega = 12.0, 35.0, 8.0
    alpha_hat = K * theta + psi  # the held vector's angle, ψ ahead of the rotor
    v_x, v_y = eq.dq_to_xy(v_d, v_q, alpha_hat)
    rot_d, rot_q = eq.xy_to_dq(v_x, v_y, K * theta)
    args = (
        K,
        m.orbit_radius_m,
        m.total_mass_kg,
        m.stiffness_x_n_per_m,
        m.stiffness_y_n_per_m,
        m.force_factor_n_per_v,
    )
    direct = eq.normal_force_dq(omega, theta, rot_d, rot_q, *args)
    held = eq.normal_force_hold(omega, theta, v_d, v_q, psi, *args)
    np.testing.assert_allclose(held, direct, rtol=1e-12, atol=1e-12)


def test_the_reported_tooth_force_balances_the_shaft_on_its_own():
    """The mesh torque λ = F_t ρ on the shaft alone: J_r Ω̇ = −k λ + T_load + T_loss, with Ω̇
    the engaged model's own acceleration (tooth_torque and (13b), two derived results)."""
    from pad_design.params import Load
    from pad_design.simulation.model import PadModel

    load = Load(-4e-3, 0.0, 0.0, 0.05, 0.0)
    model = PadModel(P, 3, loads=load)
    x = model.initial_state(np.array([0.0, 0.3, 1.1]), 5.0)
    v_x, v_y = np.array([20.0, -5.0, 10.0]), np.array([30.0, 40.0, -10.0])
    mode = model.initial_mode()
    out = np.empty_like(x)
    model.rhs(0.0, x, v_x, v_y, out, mode)
    cf = model.contact_forces(x, v_x, v_y, mode)
    omega = x[5]
    t_loss = -P.motor.viscous_nms * omega - P.motor.coulomb_nm * np.tanh(omega / 0.05)
    lam = (load.torque_nm + t_loss - P.motor.shaft_inertia_kgm2 * out[5]) / K
    np.testing.assert_allclose(cf["f_t"], lam / P.motor.orbit_radius_m, rtol=1e-9)
