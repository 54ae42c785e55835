"""The embedded PAD 7344 preset reproduces the facts the paper states.

Each check goes through the derived equations (pad_design.model, printed
from the symbolic derivation), not through retyped formulas.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pad_design.model import normal_force_dq, rigid_coefficients, shaft_acceleration_dq
from pad_design.params import preset

RATED_TORQUE_NM = 15e-3  # paper sec. IV-A
MAX_SPEED_RPM = 67.0
CONTINUOUS_SPEED_RPM = 16.8

P = preset()


def rpm_to_rad_s(rpm):
    return rpm * 2 * math.pi / 60


def electric_hz(omega_rad_s):
    return P.motor.gear_ratio * omega_rad_s / (2 * math.pi)


def test_gear_ratio_and_speeds_in_electric_hz():
    assert P.motor.gear_ratio == 178
    assert electric_hz(rpm_to_rad_s(MAX_SPEED_RPM)) == pytest.approx(200, rel=0.02)
    assert electric_hz(rpm_to_rad_s(CONTINUOUS_SPEED_RPM)) == pytest.approx(50, rel=0.02)
    assert electric_hz(rpm_to_rad_s(168)) == pytest.approx(500, rel=0.01)  # sec. VI


def steady_torque_needed(omega):
    """Rated load plus the shaft losses at speed omega (N·m)."""
    m = P.motor
    return RATED_TORQUE_NM + m.viscous_nms * omega + m.coulomb_nm


def engaged_vq_for(torque_nm, omega):
    """V_q that holds omega against torque_nm: solve dΩ/dt = 0 of the derived (13b)."""

    def accel(vq):
        # mean over the 2α ripple: average the derived equation over one electric period
        theta = np.linspace(0, 2 * math.pi / P.motor.gear_ratio, 64, endpoint=False)
        return float(
            np.mean(shaft_acceleration_dq(P, omega, theta, P.drive.vd_setpoint_v, vq, -torque_nm))
        )

    return brentq(accel, 0.0, 500.0, xtol=1e-9)


@pytest.mark.parametrize("rpm", [0.0, CONTINUOUS_SPEED_RPM, MAX_SPEED_RPM])
def test_rated_torque_within_100vpp_under_vector_control(rpm):
    omega = rpm_to_rad_s(rpm)
    vq = engaged_vq_for(steady_torque_needed(omega), omega)
    amplitude = math.hypot(P.drive.vd_setpoint_v, vq)
    assert amplitude <= P.drive.voltage_limit_v  # 100 Vpp = 50 V peak
    # and contact holds at that operating point
    theta = np.linspace(0, 2 * math.pi / P.motor.gear_ratio, 361)
    assert np.min(normal_force_dq(P, omega, theta, P.drive.vd_setpoint_v, vq)) > 0


def open_loop_min_amplitude(torque_nm, omega):
    """Smallest amplitude V whose best load angle φ carries torque_nm with F_N ≥ 0.

    Under (10), V_d = V cos φ and V_q = V sin φ. Contact needs F_N(V_d) ≥ 0; the torque
    needs V_q ≥ V_q*(torque). The largest φ allowed by contact gives the most torque.
    """
    vq_needed = engaged_vq_for(torque_nm, omega)

    def deficit(amplitude):
        # V_d that just keeps contact (F_N = 0), from the derived (13a)
        vd_min = brentq(lambda vd: normal_force_dq(P, omega, 0.0, vd, 0.0), -1e3, 1e3)
        if amplitude <= vd_min:
            return -vq_needed
        return math.sqrt(amplitude**2 - vd_min**2) - vq_needed

    return brentq(deficit, 1e-3, 500.0, xtol=1e-9)


def test_open_loop_needs_about_90vpp_under_rated_load():
    """Sec. V / VI: open loop 'requires at least 90 V' (pk-pk) for the rated load."""
    omega = rpm_to_rad_s(20 * 60 / P.motor.gear_ratio)  # 20 Hz electric, as in Fig. 8
    vpp = 2 * open_loop_min_amplitude(steady_torque_needed(omega), omega)
    assert 80.0 <= vpp <= 90.0  # the simulated threshold is 85 Vpp (benchmarks/calibrate_preset)
    # Vector control modulates the voltage: with the load removed it needs a fraction of
    # the constant amplitude that the open loop must keep for the worst load (sec. VI).
    vq_no_load = engaged_vq_for(P.motor.coulomb_nm + P.motor.viscous_nms * omega, omega)
    assert 2 * math.hypot(P.drive.vd_setpoint_v, vq_no_load) < 0.3 * vpp


def test_contact_holds_at_vd_10v():
    """Fig. 8 runs vector control at V_d = 10 V without losing contact, under the lever."""
    from pad_design.contact import DEFAULT_CONTACT_MARGIN_N, hold_margins
    from pad_design.sampled_plant import operating_point

    theta = np.linspace(0, 2 * math.pi / P.motor.gear_ratio, 361)  # one electric period
    assert np.min(normal_force_dq(P, 0.0, theta, 10.0, 0.0)) > 0  # worst axis is the stiffer y
    # the V_d at which contact opens at standstill (worst angle) is well below 10 V
    vd_open = max(
        brentq(lambda vd, th=th: normal_force_dq(P, 0.0, th, vd, 0.0), -1e3, 1e3) for th in theta
    )
    # the preload is well below 10 V (notes §6: ≲ 5–6 V, the sample hold takes the rest) ...
    assert 1.0 < vd_open < 6.0
    # ... and over a 4 kHz sample hold, under the lever's peak torque at 100 Hz, it keeps
    lever = P.replace(load={"lever_mass_kg": 0.03})
    w_e = 2 * math.pi * 100.0
    load = -lever.load.lever_torque_amplitude_nm
    vq = operating_point(lever, w_e, 10.0, load).vq_v
    assert hold_margins(lever, w_e, 10.0, vq, load)[0] >= DEFAULT_CONTACT_MARGIN_N - 1e-3


def test_speed_dynamics_fast_compared_with_13hz_loop():
    """Sec. IV-B: speed vs V_q is 'a simple gain' below the loop bandwidth (no lever)."""
    c = rigid_coefficients(P)
    pole_hz = c.mechanical_pole_rad_s / (2 * math.pi)
    assert pole_hz > 5 * 13.0
    # no-load V_q at the maximum speed is a modest fraction of the limit
    omega = rpm_to_rad_s(MAX_SPEED_RPM)
    vq = engaged_vq_for(P.motor.coulomb_nm + P.motor.viscous_nms * omega, omega)
    assert vq < 0.15 * P.drive.voltage_limit_v


def test_lever_of_the_paper_is_about_rated_load():
    lever = P.replace(load={"lever_mass_kg": 0.03}).load
    assert lever.lever_torque_amplitude_nm == pytest.approx(RATED_TORQUE_NM, rel=0.05)
    assert lever.lever_inertia_kgm2 > 100 * rigid_coefficients(P).inertia_kgm2
