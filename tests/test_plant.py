"""The engaged dq plant: closed forms, an independent linearisation, the free ring, the loop."""

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pad_design import _equations as eq
from pad_design.controller import SpeedController
from pad_design.loop import DiscreteLoop, loop_factor
from pad_design.model import normal_force_dq, rigid_coefficients
from pad_design.params import preset
from pad_design.plant import asymmetry_stiffness_nm_per_rad, dq_plant, free_ring_plant
from pad_design.sampled_plant import operating_point, sampled_plant, sampled_plant_matrices

P = preset()
TS = P.drive.sample_time_s
K = P.motor.gear_ratio


def test_standstill_without_vd_is_the_rigid_plant_sampled_with_zoh_and_delay():
    """With V_d = 0 and ω_e = 0 nothing rotates in the hold: c2d(dq_plant)·z^−d exactly."""
    p = P.replace(drive={"vd_setpoint_v": 0.0})
    ours = sampled_plant(p, 0.0)
    ref = control.c2d(dq_plant(p, 0.0), TS, "zoh")
    w = 2 * np.pi * np.geomspace(0.1, 1999, 60)
    z = np.exp(1j * w * TS)
    for out in ("omega", "theta"):
        a = ours[out, "v_q"].frequency_response(w).complex.ravel()
        b = ref[out, "v_q"].frequency_response(w).complex.ravel() / z**P.drive.delay_samples
        np.testing.assert_allclose(a, b, rtol=1e-7)  # RK4 in the period map: 3e-8 at Nyquist


def test_continuous_plant_is_the_derived_rigid_model():
    rc = rigid_coefficients(P)
    sys = dq_plant(P, 0.0)
    assert sys.input_labels == ["v_d", "v_q", "t_load"]
    assert sys.output_labels == ["f_n", "omega", "theta"]
    # v_q → Ω is G/(J s + B); v_d → F_N is N; t_load → Ω is 1/(J s + B) (θ integrates)
    g = sys(1e-9j)
    assert g[1, 1].real == pytest.approx(rc.torque_constant_nm_per_v / rc.damping_nms, rel=1e-9)
    assert g[0, 0].real == pytest.approx(P.motor.force_factor_n_per_v, rel=1e-9)
    assert g[1, 2].real == pytest.approx(1 / rc.damping_nms, rel=1e-9)
    assert np.sort(sys.poles().real)[0] == pytest.approx(-rc.mechanical_pole_rad_s, rel=1e-12)


def test_centrifugal_sensitivity_enters_normal_force_output():
    omega_e = 2 * np.pi * 300
    c = dq_plant(P, omega_e).C
    m = P.motor
    omega0 = omega_e / K
    assert c[0, 0] == pytest.approx(2 * K**2 * m.total_mass_kg * m.orbit_radius_m * omega0)
    h = 1e-3
    fd = (
        normal_force_dq(P, omega0 + h, 0.0, 10.0, 0.0)
        - normal_force_dq(P, omega0 - h, 0.0, 10.0, 0.0)
    ) / (2 * h)
    assert c[0, 0] == pytest.approx(fd, rel=1e-6)


def test_operating_point_holds_the_speed_against_load_and_losses():
    rc = rigid_coefficients(P)
    for f_e, load in ((100.0, 0.0), (300.0, -5e-3), (500.0, -10e-3)):
        op = operating_point(P, 2 * np.pi * f_e, 10.0, load)
        omega0 = 2 * np.pi * f_e / K
        # to first order the mean torque G·V_q·sinc(ω_e T_s/2) balances B Ω + Coulomb − load
        a = np.pi * f_e * TS
        need = rc.damping_nms * omega0 + P.motor.coulomb_nm - load
        assert rc.torque_constant_nm_per_v * op.vq_v * np.sin(a) / a == pytest.approx(
            need, rel=0.05
        )
        assert op.vq_v > need / rc.torque_constant_nm_per_v  # the hold costs torque


def test_free_ring_peaks_at_720_and_740_hz_with_the_modal_width():
    sys = free_ring_plant(P)
    m = P.motor
    for out, inp, f_res, zeta in (
        ("u_x", "v_x", m.f_x_hz, m.zeta_x),
        ("u_y", "v_y", m.f_y_hz, m.zeta_y),
    ):
        f = np.linspace(f_res - 60, f_res + 60, 24001)
        mag = np.abs(sys[out, inp].frequency_response(2 * np.pi * f).complex.ravel())
        peak = f[np.argmax(mag)]
        assert peak == pytest.approx(f_res * math.sqrt(1 - 2 * zeta**2), abs=0.01)
        half = f[mag >= mag.max() / math.sqrt(2)]
        assert half[-1] - half[0] == pytest.approx(2 * zeta * f_res, rel=0.01)  # −3 dB width
        static = m.force_factor_n_per_v / (m.total_mass_kg * (2 * np.pi * f_res) ** 2)
        assert abs(control.dcgain(sys[out, inp])) == pytest.approx(static, rel=1e-9)
    # no cross-coupling: the axes are independent with the rotor removed
    assert abs(control.dcgain(sys["u_x", "v_y"])) == 0.0


def test_asymmetry_stiffness_closed_form_and_zero_for_equal_axes():
    m = P.motor
    closed = K**2 * m.orbit_radius_m**2 * abs(m.stiffness_x_n_per_m - m.stiffness_y_n_per_m)
    assert asymmetry_stiffness_nm_per_rad(P) == pytest.approx(closed, rel=1e-6)
    sym = P.replace(motor={"f_y_hz": m.f_x_hz})
    assert asymmetry_stiffness_nm_per_rad(sym) == pytest.approx(0.0, abs=1e-12)


def test_integral_loop_is_a_proportional_position_loop():
    ki = 36.0
    ctrl = SpeedController.from_params(P, ki)
    num, den = loop_factor(ctrl)
    np.testing.assert_allclose(num, [ki], rtol=1e-12)
    np.testing.assert_allclose(den, [1.0])
    # L(z) = Ki P_θ(z), against C(z)·(1 − z⁻¹)/T_s·P_θ with python-control's evaluation
    omega_e = 2 * np.pi * 100
    loop = DiscreteLoop(sampled_plant_matrices(P, omega_e), ctrl)
    w = 2 * np.pi * np.geomspace(0.1, 1999, 50)
    z = np.exp(1j * w * TS)
    c_num, c_den = ctrl.error_to_vq()
    c_meas = np.polyval(c_num, z) / np.polyval(c_den, z) * (1 - 1 / z) / TS
    np.testing.assert_allclose(c_meas, ki, rtol=1e-9)
    p_theta = sampled_plant(P, omega_e)["theta", "v_q"]
    ref = c_meas * p_theta.frequency_response(w).complex.ravel()
    np.testing.assert_allclose(loop.response(w), ref, rtol=1e-8)


@pytest.mark.parametrize("kind", ["i", "pi"])
def test_closed_loop_poles_are_python_controls_feedback_poles(kind):
    """The loop's own closed-loop assembly against python-control's feedback of K·P_θ."""
    ctrl = SpeedController.from_params(P, 36.0, 0.004 if kind == "pi" else 0.0)
    omega_e = 2 * np.pi * 300
    loop = DiscreteLoop(sampled_plant_matrices(P, omega_e), ctrl)
    num, den = loop_factor(ctrl)
    k = control.tf(num, den, TS)
    ref = control.feedback(k * sampled_plant(P, omega_e)["theta", "v_q"], 1).poles()
    ours = loop.closed_loop_poles()
    assert ours.size == ref.size
    # every pole of one is a pole of the other (eigenvalues to 1e-9; z = 0 poles of the
    # delay registers are defective, so compare the sets by nearest distance)
    for p in ref:
        assert np.min(np.abs(ours - p)) < 1e-6
    assert np.abs(ours).max() < 1.0


def test_pi_loop_factor():
    ctrl = SpeedController.from_params(P, 30.0, 0.01)
    num, den = loop_factor(ctrl)
    z = np.exp(1j * 0.3)
    expected = (0.01 * (z - 1) + 30.0 * TS * z) / (TS * z)
    assert np.polyval(num, z) / np.polyval(den, z) == pytest.approx(expected, rel=1e-12)


def test_vd_to_mean_normal_force_is_n_times_the_sinc_of_the_hold():
    """d F̄_N / d V_d = N · mean of cos ψ over the hold = N·sinc(ω_e T_s/2) (symmetric hold).

    Within 0.5 %: V_d's torque G V_d sin ψ is odd over the hold, so it leaves a parabolic
    speed ripple with a non-zero mean, which the centrifugal term turns into ≈ 2.8e-4 N/V
    at 300 Hz (0.25 %). A trapezoid that weighed the hold's end fully would be 3 % off.
    """
    for f_e in (0.0, 150.0, 300.0):  # the coupling grows as ω_e²: 1.4 % at 700 Hz
        sp = sampled_plant_matrices(P, 2 * np.pi * f_e)
        a = np.pi * f_e * TS
        sinc = np.sin(a) / a if a else 1.0
        # the command reaches the hold after the delay: F_N responds d samples later
        x = sp.b[:, 0].copy()
        for _ in range(P.drive.delay_samples - 1):
            x = sp.a @ x
        gain = sp.c[0] @ x + (sp.d[0, 0] if P.drive.delay_samples == 0 else 0.0)
        assert gain == pytest.approx(P.motor.force_factor_n_per_v * sinc, rel=5e-3), f_e


@pytest.mark.parametrize("updates", (1, 2, 3))
def test_period_map_with_several_output_updates_is_the_solve_ivp_map(updates):
    """The period map's Jacobian against central differences of a DOP853 period map written
    again here (same specification, independent numerics), with m output updates."""
    p = P.replace(drive={"output_updates": updates})
    omega_e = 2 * np.pi * 400
    sp = sampled_plant_matrices(p, omega_e)
    op = sp.operating
    m, k, ts = p.motor, K, TS
    step = omega_e / K * ts
    ks = m.stiffness_mean_n_per_m
    j_r = m.shaft_inertia_kgm2

    def period(z, u):
        t_ext = u[2] - m.coulomb_nm
        theta, omega, theta_prev = z[:3]
        reg = z[3:]
        turn = k * (theta - theta_prev)
        queue = [
            (u[0], u[1], k * theta + 1.5 * turn, turn),
            tuple(reg) if updates > 1 else (*reg, turn),
        ]
        vd, vq, alpha, inc = queue[1]
        x = np.array([theta, omega])
        for j in range(updates):
            v_x, v_y = eq.dq_to_xy(vd, vq, alpha + inc * ((j + 0.5) / updates - 0.5))

            def rhs(_t, s, v_x=v_x, v_y=v_y):
                v_d, v_q = eq.xy_to_dq(v_x, v_y, k * s[0])
                acc = eq.shaft_acceleration_dq(
                    s[1],
                    s[0],
                    v_d,
                    v_q,
                    t_ext - m.viscous_nms * s[1],
                    k,
                    m.orbit_radius_m,
                    m.total_mass_kg,
                    j_r,
                    ks,
                    ks,
                    m.force_factor_n_per_v,
                    m.damping_mean_ns_per_m,
                )
                return [s[1], acc]

            x = solve_ivp(rhs, (0, ts / updates), x, method="DOP853", rtol=1e-13, atol=1e-15).y[
                :, -1
            ]
        new = queue[0] if updates > 1 else queue[0][:3]
        return np.array([x[0], x[1], theta, *new])

    reg0 = [op.vd_v, op.vq_v, k * 0.5 * step] + ([k * step] if updates > 1 else [])
    z0 = np.array([0.0, op.omega_sample_rad_s, -step, *reg0])
    u0 = np.array([op.vd_v, op.vq_v, op.load_torque_nm])
    # the orbit is periodic: one period shifts θ by Ω0 T_s and the registers' angle by ω_e T_s
    shift = np.array([step, 0, step, 0, 0, k * step] + ([0.0] if updates > 1 else []))
    np.testing.assert_allclose(period(z0, u0) - z0, shift, atol=1e-7)
    n = z0.size
    h = np.array(
        [1e-6, 1e-3, 1e-6, 1e-3, 1e-3, 1e-5] + ([1e-5] if updates > 1 else []) + [1e-3, 1e-3, 1e-7]
    )
    jac = np.empty((n, n + 3))
    for i in range(n + 3):
        e = np.zeros(n + 3)
        e[i] = h[i]
        jac[:, i] = (period(z0 + e[:n], u0 + e[n:]) - period(z0 - e[:n], u0 - e[n:])) / (2 * h[i])
    np.testing.assert_allclose(sp.a, jac[:, :n], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(sp.b, jac[:, n:], rtol=1e-5, atol=1e-7)
