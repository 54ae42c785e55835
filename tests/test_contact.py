"""The contact margin's ingredients against independent evaluations (the controller's own
angle code over random shaft angles; the derived (13a) on a dense angle grid)."""

import math

import numpy as np
import pytest

from pad_design import _equations as eq
from pad_design.contact import hold_margins, psi_interval, smallest_vd
from pad_design.controller import SpeedController
from pad_design.model import gear_angle
from pad_design.params import preset

P = preset()
K = P.motor.gear_ratio
CPR = P.drive.counts_per_rev
TS = P.drive.sample_time_s


def _psi_by_monte_carlo(p, omega_e, n=2_000, seed=1):
    """ψ = α̂ − A(θ(t)) over the holds at one exact speed, from the controller's own angle
    (SpeedController.electric_angle) on random shaft angles, counts = floor, and the ring's
    angle through the mesh (pad_design.model.gear_angle)."""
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
    mesh = (p.motor.transmission_error_rad, p.motor.transmission_error_phase_rad)
    for j in range(m):  # each update over its share of the hold, d periods later
        a_j = alpha + step * ((j + 0.5) / m - 0.5)
        for tau in np.linspace(0, TS / m, 9):
            t = d * TS + j * TS / m + tau
            ring = gear_angle(theta_n + omega * t, K, *mesh)[0]  # the ring's angle A(θ)
            psi = np.angle(np.exp(1j * (a_j - ring)))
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


@pytest.mark.parametrize("mesh_rad", (0.0, 0.01, 0.05))
def test_hold_minimum_is_the_minimum_over_every_angle(mesh_rad):
    """The worst angle of (13a) with K_x ≠ K_y and the mesh's transmission error, against a
    dense grid over the tooth phase θ and the controller's ψ of the engaged F_N derived with
    α = A(θ) (another generated function): a bound, and within 0.1 % of K_s ρ of the dense
    minimum once its one conservatism is allowed for: it takes the centrifugal term at
    κ = k(1 − ε), which the mesh does not reach together with its largest angle error
    (at most 2ε M_T ρ ω_e² lower)."""
    p = P.replace(motor={"transmission_error_rad": mesh_rad})
    m = p.motor
    w_e = 2 * np.pi * 200.0
    lo, hi = psi_interval(p, w_e, mesh_error=False)  # the controller's ψ from kθ
    theta = np.linspace(0, 2 * np.pi / K, 721)
    alpha, kappa, kappa_p = gear_angle(theta, K, mesh_rad, m.transmission_error_phase_rad)
    args = (m.orbit_radius_m, m.total_mass_kg, m.stiffness_x_n_per_m, m.stiffness_y_n_per_m)
    for vq in (-30.0, 0.0, 30.0):
        dense = min(
            np.min(
                eq.engaged_normal_force(
                    w_e / K,
                    alpha,
                    kappa,
                    kappa_p,
                    *eq.dq_to_xy(10.0, vq, K * theta + psi),
                    *args,
                    m.force_factor_n_per_v,
                )
            )
            for psi in np.linspace(lo, hi, 41)
        )
        bound = hold_margins(p, w_e, 10.0, vq)[0]
        assert bound <= dense + 1e-9
        conservatism = 2 * mesh_rad * m.total_mass_kg * m.orbit_radius_m * w_e**2
        assert dense - bound < conservatism + 1e-3 * m.stiffness_mean_n_per_m * m.orbit_radius_m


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
    """The mesh torque λ = F_t ρ on the shaft alone: J_r Ω̇ = −κ λ + T_load + T_loss (κ = A'(θ),
    k(1 + ε cos(kθ + φ_ε)) with the transmission error), with Ω̇
    the engaged model's own acceleration (tooth_torque and (13b), two derived results)."""
    from pad_design.model import gear_angle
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
    m = P.motor
    kappa = gear_angle(x[4], K, m.transmission_error_rad, m.transmission_error_phase_rad)[1]
    lam = (load.torque_nm + t_loss - P.motor.shaft_inertia_kgm2 * out[5]) / kappa
    np.testing.assert_allclose(cf["f_t"], lam / P.motor.orbit_radius_m, rtol=1e-9)


@pytest.mark.parametrize("compensated", [True, False])
def test_the_v_q_limit_margin_is_the_worse_of_driving_and_braking_at_the_limit(compensated):
    """margin@Vq_lim covers both signs of V_q at its limit: at each speed it is the smaller
    of the two holds. With the angle advance the held vector's lag interval is centred
    (ψ ∈ [−a, a]), and the two signs give the same margin; without it the vector lags by
    ω_e T_s(d + ½) on average, and braking at the limit (−V_q,lim) is the worse side at
    every speed above standstill — a margin that looked at one side would miss it."""
    from pad_design.contact import contact_margins

    params = P.replace(drive={"angle_compensation": compensated})
    ctrl = SpeedController.from_params(params, 35.0)
    speeds = [0.0, 100.0, 300.0, 500.0]
    points = contact_margins(params, ctrl, speeds)
    lim = ctrl.vq_limit_v
    for f_e, cp in zip(speeds, points, strict=True):
        w = 2 * math.pi * f_e
        lo, hi = psi_interval(params, w)
        drive = hold_margins(params, w, ctrl.vd_v, lim, cp.load_torque_nm)[1]
        brake = hold_margins(params, w, ctrl.vd_v, -lim, cp.load_torque_nm)[1]
        assert cp.margin_limit_n == pytest.approx(min(drive, brake), abs=1e-12)
        if compensated or f_e == 0:
            assert lo == pytest.approx(-hi, abs=1e-12)
            assert brake == pytest.approx(drive, abs=1e-9)
        else:
            assert hi < 0  # the vector lags the ring throughout the hold
            assert brake < drive - 0.5  # braking at the limit is the binding side
