"""The dq-frame plant: discretisation, frame shift, gains and the loop identity."""

import control
import numpy as np
import pytest

from pad_design.controller import SpeedController
from pad_design.model import rigid_coefficients
from pad_design.params import preset
from pad_design.plant import (
    DiscreteLoop,
    asymmetry_response,
    dq_plant,
    dq_plant_matrices,
    loop_factor,
    sampled_plant,
    sampled_plant_matrices,
)

P = preset()
TS = P.drive.sample_time_s


def test_sampled_plant_equals_python_control_c2d_with_delay():
    omega_e = 2 * np.pi * 300
    ours = sampled_plant(P, omega_e)
    ref = control.c2d(dq_plant(P, omega_e), TS, "zoh")
    n = ref.nstates
    assert ours.input_labels == ["v_d", "v_q", "t_load"]
    assert ours.output_labels == ["f_n", "omega", "theta"]
    np.testing.assert_allclose(ours.A[:n, :n], ref.A, rtol=1e-10, atol=1e-14)
    # one-sample delay: v_q enters a register that feeds the plant the next sample
    np.testing.assert_allclose(ours.A[:n, n + 1], ref.B[:, 1], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(ours.B[:n, 2], ref.B[:, 2], rtol=1e-10, atol=1e-14)
    assert ours.B[:n, 1].any() == False  # noqa: E712  (nothing reaches the plant at once)
    # frequency responses agree with a z^-1 factor
    w = np.array([2 * np.pi * 5, 2 * np.pi * 230, 2 * np.pi * 1100])
    z = np.exp(1j * w * TS)
    h_ours = ours[2, 1].frequency_response(w).complex.ravel()
    h_ref = ref[2, 1].frequency_response(w).complex.ravel()
    np.testing.assert_allclose(h_ours, h_ref / z, rtol=1e-8)


def test_mean_section_is_exact_frame_shift():
    """G_dd + j G_qd = ḡ(s + jω_e): the complex-vector shift of the mean section."""
    omega_e = 2 * np.pi * 500
    a, b, _ = dq_plant_matrices(P, omega_e)
    a8, b_d = a[:8, :8], b[:8, 0]
    c_mean = np.array([0.5, 0, 0.5, 0])
    c_d, c_q = np.r_[c_mean, np.zeros(4)], np.r_[np.zeros(4), c_mean]
    w = 2 * np.pi * np.array([3.0, 150.0, 231.0, 700.0, 1230.0])
    for wk in w:
        x = np.linalg.solve(1j * wk * np.eye(8) - a8, b_d)
        g_mean, _ = asymmetry_response(P, np.array([wk + omega_e]))
        np.testing.assert_allclose(c_d @ x + 1j * (c_q @ x), g_mean[0], rtol=1e-9)


def test_resonances_appear_at_f_res_plus_minus_f_e():
    f_e = 500.0
    a, _, _ = dq_plant_matrices(P, 2 * np.pi * f_e)
    f_poles = np.sort(np.abs(np.linalg.eigvals(a[:8, :8]).imag) / (2 * np.pi))
    m = P.motor
    expected = []
    for f, z in ((m.f_x_hz, m.zeta_x), (m.f_y_hz, m.zeta_y)):
        fd = f * np.sqrt(1 - z**2)
        expected += [fd - f_e, fd - f_e, fd + f_e, fd + f_e]
    np.testing.assert_allclose(f_poles, np.sort(expected), rtol=1e-9)
    assert 215 < f_poles[0] < 245 and 1200 < f_poles[-1] < 1250


def test_dc_gains_match_rigid_coefficients():
    rc = rigid_coefficients(P)
    sys = dq_plant(P, 0.0)
    w = np.array([1e-6])
    h_vq = sys[1, 1].frequency_response(w).complex.ravel()[0]
    h_t = sys[1, 2].frequency_response(w).complex.ravel()[0]
    assert h_vq.real == pytest.approx(rc.torque_constant_nm_per_v / rc.damping_nms, rel=1e-6)
    assert h_t.real == pytest.approx(1 / rc.damping_nms, rel=1e-6)
    # d axis: N per volt at standstill, no torque from v_d
    h_fn = sys[0, 0].frequency_response(w).complex.ravel()[0]
    assert h_fn.real == pytest.approx(P.motor.force_factor_n_per_v, rel=1e-6)
    assert abs(sys[1, 0].frequency_response(w).complex.ravel()[0]) < 1e-9


def test_centrifugal_sensitivity_enters_normal_force_output():
    omega_e = 2 * np.pi * 200
    _, _, c = dq_plant_matrices(P, omega_e)
    m = P.motor
    omega0 = omega_e / m.gear_ratio
    # ∂/∂Ω of M_T ρ k² Ω² (eq. (13a)) by finite difference of the model function
    from pad_design.model import normal_force_dq

    h = 1e-4
    fd = (
        normal_force_dq(P, omega0 + h, 0.0, 10.0, 0.0)
        - normal_force_dq(P, omega0 - h, 0.0, 10.0, 0.0)
    ) / (2 * h)
    assert c[0, 8] == pytest.approx(fd, rel=1e-6)


def test_integral_loop_is_a_proportional_position_loop():
    ki = 36.0
    ctrl = SpeedController.from_params(P, ki)
    num, den = loop_factor(ctrl)
    np.testing.assert_allclose(num, [ki], rtol=1e-12)
    np.testing.assert_allclose(den, [1.0])
    # L(z) = Ki z^-d P_θ(z), against C(z)·(1 − z⁻¹)/T_s·z^-d·P_θ built with python-control
    omega_e = 2 * np.pi * 100
    loop = DiscreteLoop(sampled_plant_matrices(P, omega_e), ctrl)
    w = 2 * np.pi * np.geomspace(0.1, 1999, 50)
    z = np.exp(1j * w * TS)
    c_num, c_den = ctrl.error_to_vq()
    c_meas = np.polyval(c_num, z) / np.polyval(c_den, z) * (1 - 1 / z) / TS
    np.testing.assert_allclose(c_meas, ki, rtol=1e-9)
    p_theta = control.c2d(dq_plant(P, omega_e), TS, "zoh")[2, 1]
    ref = c_meas / z * p_theta.frequency_response(w).complex.ravel()
    np.testing.assert_allclose(loop.response(w), ref, rtol=1e-8)


def test_pi_loop_factor():
    ctrl = SpeedController.from_params(P, 30.0, 0.01)
    num, den = loop_factor(ctrl)
    z = np.exp(1j * 0.3)
    expected = (0.01 * (z - 1) + 30.0 * TS * z) / (TS * z)
    assert np.polyval(num, z) / np.polyval(den, z) == pytest.approx(expected, rel=1e-12)


def test_asymmetry_is_zero_for_equal_axes_and_large_at_the_split():
    sym = P.replace(motor={"f_y_hz": P.motor.f_x_hz, "zeta_y": P.motor.zeta_x})
    w = 2 * np.pi * np.linspace(1, 2000, 500)
    assert np.abs(asymmetry_response(sym, w)[1]).max() == 0.0
    # at 720 Hz: g_x = 1/(2jζ), g_y = ω_y²/(ω_y² − ω_x² + 2jζ ω_y ω_x)
    wx, wy, z = 2 * np.pi * 720, 2 * np.pi * 740, 0.02
    gx, gy = 1 / (2j * z), wy**2 / (wy**2 - wx**2 + 2j * z * wy * wx)
    _, d720 = asymmetry_response(P, np.array([wx]))
    assert d720[0] == pytest.approx((gx - gy) / 2, rel=1e-12)
