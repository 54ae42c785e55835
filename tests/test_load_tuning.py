"""Load-aware tuning under Fig. 8's lever (30 g at 5 cm, V_d 10 V), against the simulator.

The closed form (★) of :mod:`pad_design.load_tuning` — the speed ripple a lever leaves,
m g L / |G Ki − J Ω² + jΩ(B + G Kp)| — is checked against the nonlinear simulator's
tooth-averaged speed through full turns: term by term under a light lever at 300 and
500 Hz electric (where the loop is linear and every term counts), and on Fig. 8's lever
at 20 and 100 Hz electric and two lever zero angles, for the default PI (which cannot
hold the speed) and for the PI ``tune --speed-band 10%`` designs.
"""

import math

import numpy as np
import pytest

from pad_design.cli.main import main
from pad_design.controller import SpeedController
from pad_design.errors import InputError
from pad_design.load_tuning import (
    LOAD_MARGIN,
    design_for_band,
    ki_floor,
    lever_ripple,
    verify_load_stiffness,
    with_stiffness,
)
from pad_design.loop import DiscreteLoop
from pad_design.model import rigid_coefficients
from pad_design.params import preset
from pad_design.params_toml import params_file
from pad_design.sampled_plant import sampled_plant_matrices
from pad_design.simulation.drive import VectorDrive
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import tooth_speed_ratio
from pad_design.tuning import design_margins, tune
from pad_design.verification import Criteria

GRID = (0.0, 20.0, 100.0)
K_GEAR = preset().motor.gear_ratio
#: the first second is the start (the shaft from rest with the lever at its worst)
SETTLED_S = 1.0


def _rig(zero_rad: float = 0.0):
    return preset().replace(
        load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": zero_rad}
    )


def _tooth_ratios(params, controller, f_e_hz: float, turns: float = 1.1):
    """Tooth-averaged speed over the reference (report.tooth_speed_ratio), through
    ``turns`` after SETTLED_S; the run."""
    k = params.motor.gear_ratio
    target = 2 * math.pi * f_e_hz / k
    run = simulate(PadModel(params), VectorDrive(controller, target),
                   SETTLED_S + turns * 2 * math.pi / target)  # fmt: skip
    t, th, ratio = tooth_speed_ratio(run.t_s, run["theta"][:, 0], target, k)
    after = t >= SETTLED_S
    return ratio[after], th[after], run


@pytest.mark.parametrize("zero_rad", [0.0, math.pi / 2])
@pytest.mark.parametrize("f_e_hz", [20.0, 100.0])
def test_the_band_design_holds_the_speed_through_every_turn(zero_rad, f_e_hz):
    """±10 % through a whole turn after the start, no slip, no contact loss; the ripple is
    the closed form's (★) within 40 %; independent of where the lever's zero is."""
    params = _rig(zero_rad)
    ctrl = tune(params, 13.0, controller="pi", speeds_hz=GRID, speed_band=0.10).controller
    ratio, theta, run = _tooth_ratios(params, ctrl, f_e_hz)
    assert (theta[-1] - theta[0]) / (2 * math.pi) >= 1.0  # a whole turn: the lever's peak
    assert 0.90 <= ratio.min() and ratio.max() <= 1.10, (ratio.min(), ratio.max())
    assert run.teeth_slipped_abs[0] == 0 and run.contact_losses[0] == 0
    ripple = 0.5 * (ratio.max() - ratio.min())
    predicted = lever_ripple(params, ctrl, [f_e_hz])[0]
    assert predicted == pytest.approx(0.10 / LOAD_MARGIN, rel=0.02)  # what the floor asked
    assert ripple == pytest.approx(predicted, rel=0.4)


@pytest.mark.parametrize("f_e_hz", [20.0, 100.0])
def test_the_default_pi_cannot_hold_the_speed_and_the_closed_form_says_so(f_e_hz):
    """The PI at 13 Hz without a band: G·Ki below m g L. (★) predicts a ripple past 50 %
    and the simulator shows one (or the shaft turning back); the stiffness check finds the
    loop unstable where the lever pulls the shaft on, stable where it brakes."""
    params = _rig(math.pi / 2)
    ctrl = tune(params, 13.0, controller="pi", speeds_hz=GRID).controller
    g = rigid_coefficients(params).torque_constant_nm_per_v
    assert g * ctrl.ki_v_per_rad < params.load.lever_torque_amplitude_nm
    predicted = lever_ripple(params, ctrl, [f_e_hz])[0]
    assert predicted > 0.5
    ratio, _, _ = _tooth_ratios(params, ctrl, f_e_hz)
    assert 0.5 * (ratio.max() - ratio.min()) > 0.4  # (or the shaft turned back)
    points = verify_load_stiffness(params, ctrl, [f_e_hz], Criteria(), 0.10)
    by_k = {round(p.stiffness_nm_per_rad * 1e3, 3): p for p in points}
    mgl = round(params.load.lever_torque_amplitude_nm * 1e3, 3)
    assert not by_k[mgl].stable and by_k[-mgl].stable and by_k[0.0].stable
    assert not any(p.passed for p in points)  # the ripple fails the band at every k


def test_the_stiffness_closes_around_theta_with_the_quasi_static_boundary():
    """A load torque k_s·θ on the integral controller's loop: stable below k_s = G·Ki and
    unstable above (the quasi-static boundary of J s² + (B + G Kp) s + G Ki − k_s), at two
    speeds."""
    params = preset()
    ctrl = tune(params, 13.0).controller
    g_ki = rigid_coefficients(params).torque_constant_nm_per_v * ctrl.ki_v_per_rad
    for f_e in (0.0, 100.0):
        plant = sampled_plant_matrices(params, 2 * math.pi * f_e, vd_v=ctrl.vd_v)
        for factor, stable in ((0.9, True), (1.1, False)):
            poles = DiscreteLoop(with_stiffness(plant, factor * g_ki), ctrl).closed_loop_poles()
            assert bool(np.all(np.abs(poles) < 1)) is stable, (f_e, factor)


def test_design_for_band_sets_the_floor_and_keeps_the_crossover():
    params = _rig()
    base = tune(params, 13.0, controller="pi", speeds_hz=GRID).controller
    banded = design_for_band(params, base, 13.0, 0.10, max(GRID))
    floor = ki_floor(params, 0.10, max(GRID))
    assert banded.ki_v_per_rad == pytest.approx(floor) and floor > 10 * base.ki_v_per_rad
    crossover_hz = design_margins(params, banded).crossover_w_rad_s / (2 * math.pi)
    assert crossover_hz == pytest.approx(13.0, rel=1e-3)
    # no lever: nothing to hold, the design is untouched
    plain = SpeedController.from_params(preset(), 30.0, 0.01)
    assert design_for_band(preset(), plain, 13.0, 0.10, 100.0) is plain
    assert verify_load_stiffness(preset(), plain, [0.0], Criteria(), 0.10) == []


def test_tune_speed_band_from_the_command_line(tmp_path, capsys):
    path = tmp_path / "rig.toml"
    path.write_text(params_file(_rig(), "test"))
    args = ["tune", "--bandwidth", "13Hz", "--controller", "pi", "--params", str(path),
            "--speeds", "0,20,100Hz", "--json", str(tmp_path / "t.json")]  # fmt: skip
    assert main([*args, "--speed-band", "10%"]) in (0, 1)  # the Fig. 8 step saturates V_q
    out = capsys.readouterr().out
    assert "lever: position stiffness G·Ki" in out and "(band 10%)" in out
    assert "stable, Ms" in out


@pytest.mark.parametrize("band", ["150%", "0%", "abc", "-5%", "nan"])
def test_a_bad_speed_band_is_one_line_and_exit_2(band, capsys):
    assert main(["tune", "--bandwidth", "13Hz", "--speed-band", band]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--speed-band" in err


@pytest.mark.parametrize("band", [math.nan, 0.0, 1.0, -0.1, "10%", True])
def test_a_bad_speed_band_from_the_api(band):
    with pytest.raises(InputError, match="speed band"):
        tune(_rig(), 13.0, controller="pi", speeds_hz=(0.0,), speed_band=band)


@pytest.mark.parametrize("mass_kg", [0.003, 0.005])
@pytest.mark.parametrize("f_e_hz", [300.0, 500.0])
def test_the_ripple_closed_form_term_by_term_against_the_simulator(mass_kg, f_e_hz):
    """A light lever (3 and 5 g at 5 cm), where the loop is linear, at speeds where every
    term of (★) counts: the first harmonic (per shaft turn) of the simulated tooth-averaged
    speed is (★) within 4 %, while (★) with B for B + G·Kp, or +JΩ² for −JΩ², misses by
    more than 8 %."""
    params = preset().replace(load={"lever_mass_kg": mass_kg, "lever_length_m": 0.05})
    ctrl = tune(params, 13.0, controller="pi", speeds_hz=(0.0, f_e_hz)).controller
    w = 2 * math.pi * f_e_hz / K_GEAR
    ratio, th, run = _tooth_ratios(params, ctrl, f_e_hz, turns=2.2)
    turns = int((th[-1] - th[0]) // (2 * math.pi))
    assert turns >= 2 and run.teeth_slipped_abs[0] == 0 and run.contact_losses[0] == 0
    whole = th <= th[0] + turns * 2 * math.pi
    measured = 2 * abs(np.mean((ratio[whole] - 1) * np.exp(-1j * th[whole])))
    star = lever_ripple(params, ctrl, [f_e_hz])[0]
    assert measured == pytest.approx(star, rel=0.04)
    rc, mgl = rigid_coefficients(params), params.load.lever_torque_amplitude_nm
    g_ki = rc.torque_constant_nm_per_v * ctrl.ki_v_per_rad
    g_kp = rc.torque_constant_nm_per_v * ctrl.kp_v_s_per_rad
    b_only = mgl / abs(g_ki - rc.inertia_kgm2 * w**2 + 1j * w * rc.damping_nms)
    plus_j = mgl / abs(g_ki + rc.inertia_kgm2 * w**2 + 1j * w * (rc.damping_nms + g_kp))
    for wrong in (b_only, plus_j):
        assert abs(wrong / measured - 1) > 0.08
