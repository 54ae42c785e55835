"""Accuracy of the batched RK4: against solve_ivp, step halving, energy balance."""

import math

import numpy as np
from scipy.integrate import solve_ivp

from pad_design.controller import SpeedController
from pad_design.params import Load, preset
from pad_design.simulation.drive import OpenLoopDrive, VectorDrive, frequency_ramp
from pad_design.simulation.integrate import PeriodStepper, simulate
from pad_design.simulation.model import PadModel

P = preset()
K = P.motor.gear_ratio
TS = P.drive.sample_time_s
CTRL = SpeedController.from_params(P, ki_v_per_rad=36.0)
REF = 2 * math.pi * 100 / K


def _replay(model, v_x, v_y, n_periods, substeps):
    """RK4 of the model under a recorded voltage sequence; states at every sample."""
    x = model.initial_state(0.0, 0.0, P.drive.vd_setpoint_v)
    stepper = PeriodStepper(model, substeps)
    out = [x.copy()]
    for n in range(n_periods):
        stepper.step(x, v_x[n], v_y[n], TS)
        out.append(x.copy())
    return np.array(out)[..., 0]


def test_rk4_matches_dop853_one_call_per_control_interval():
    model = PadModel(P)
    res = simulate(model, VectorDrive(CTRL, REF), 0.03)
    v_x, v_y = res["v_x"][:, :1], res["v_y"][:, :1]
    n = v_x.shape[0]
    rk = _replay(model, v_x, v_y, n, 10)
    x = model.initial_state(0.0, 0.0, P.drive.vd_setpoint_v)[:, 0]
    buf = np.empty((model.n_state, 1))
    ref = [x.copy()]
    for i in range(n):

        def f(t, y, i=i):
            model.rhs(t, y[:, None], v_x[i], v_y[i], buf)
            return buf[:, 0].copy()

        sol = solve_ivp(
            f,
            (i * TS, (i + 1) * TS),
            x,
            method="DOP853",
            rtol=1e-11,
            atol=np.array([1e-15, 1e-15, 1e-11, 1e-11, 1e-12, 1e-10]),
        )
        x = sol.y[:, -1]
        ref.append(x.copy())
    ref = np.array(ref)
    # shaft angle to 1e-4 electric rad, speed to 1e-3 of the reference, ring to 0.1 % of ρ
    assert np.max(np.abs(rk[:, 4] - ref[:, 4])) * K < 1e-4
    assert np.max(np.abs(rk[:, 5] - ref[:, 5])) < 1e-3 * REF
    assert np.max(np.abs(rk[:, :2] - ref[:, :2])) < 1e-3 * P.motor.orbit_radius_m


def test_step_halving_converges_at_fourth_order():
    model = PadModel(P)
    res = simulate(model, VectorDrive(CTRL, REF), 0.02)
    v_x, v_y = res["v_x"][:, :1], res["v_y"][:, :1]
    n = v_x.shape[0]
    x10, x20, x40 = (_replay(model, v_x, v_y, n, s) for s in (10, 20, 40))
    e1 = np.max(np.abs(x10[:, 5] - x40[:, 5]))
    e2 = np.max(np.abs(x20[:, 5] - x40[:, 5]))
    assert e2 < e1 / 8  # ≥ 8× smaller for half the step (16× ideal)
    assert e1 < 1e-3 * REF


def _lever(mass_kg: float) -> Load:
    """A weight on a 5 cm lever, horizontal at θ = π/2 (the paper's is 30 g)."""
    return Load(
        torque_nm=0.0,
        inertia_kgm2=0.0,
        lever_mass_kg=mass_kg,
        lever_length_m=0.05,
        lever_zero_angle_rad=math.pi / 2,
    )


def _energy_imbalance(f_hz: float, amplitude_v: float, substeps: int):
    model = PadModel(P, 1, loads=_lever(0.01), track_energy=True)
    drive = OpenLoopDrive(amplitude_v, frequency_ramp(f_hz, 0.0, 0.05), TS, K, 50.0)
    res = simulate(model, drive, 0.15, substeps=substeps)
    x0 = model.initial_state(0.0, 0.0, amplitude_v)
    x1 = res.final_state
    w_el, w_load, w_diss = x1[6, 0], x1[7, 0], x1[8, 0]
    d_stored = model.stored_energy(x1)[0] - model.stored_energy(x0)[0]
    assert w_load < 0 and w_diss > 0.1 * w_el  # both terms matter, the test has teeth
    # electrical input (N V·u̇) + work of the load = dissipation (impacts included) + Δ stored
    return (w_el + w_load - w_diss - d_stored) / w_el, res


def test_energy_balance_is_exact_while_engaged():
    for f_hz in (20.0, 100.0):
        rel, res = _energy_imbalance(f_hz, 40.0, 10)
        assert res.contact_losses[0] == 0 and res.teeth_slipped_abs[0] == 0
        assert abs(rel) < 1e-9


def test_energy_balance_through_separations_and_impacts_converges():
    """500 Hz open loop at 40 V: the ring leaves the gear hundreds of times and slips teeth;
    the impacts' losses (kinetic, and the benders' as the ring drops into a gap) are booked."""
    errors = []
    for substeps in (10, 20, 40):
        rel, res = _energy_imbalance(500.0, 40.0, substeps)
        assert res.contact_losses[0] > 100 and res.teeth_slipped_abs[0] > 0
        errors.append(abs(rel))
    assert errors[0] < 1e-5  # 0.001 % at the default step, far inside 0.1 %
    assert errors[2] < errors[1] < errors[0]  # and it converges with the step


def test_pull_out_verdicts_do_not_depend_on_the_step():
    """The open-loop stall under the lever at 20 Hz at 10, 20 and 40 substeps.

    The stall threshold (on a 0.5 Vpp grid from 82 to 88 Vpp: the amplitude above which every
    run carries the lever, with a band of mixed verdicts under 2 Vpp below it) moves by at
    most 1 Vpp and
    60, 70, 80 Vpp stall at every step, before the shaft has passed the lever's worst
    angle by a quarter turn. The stall angle — where the shaft stops — converges (within
    0.06 rad). The *first slip's* angle does not: near pull-out F_N grazes zero in every
    hold and the rigid contact chatters (thousands of separations per run), so when the
    first tooth goes is chaotic (docs/validation.md).
    """
    from pad_design.simulation.drive import frequency_step
    from pad_design.simulation.report import pullout_report

    lever = _lever(0.03)
    v_pp = np.concatenate([[60.0, 70.0, 80.0], np.arange(82.0, 88.01, 0.5)])
    duration = 1.7 * math.pi / (2 * math.pi * 20.0 / K)
    thresholds, stall_angles = [], []
    for substeps in (10, 20, 40):
        drive = OpenLoopDrive(v_pp / 2, frequency_step(20.0, 0.005), TS, K, 50.0)
        res = simulate(
            PadModel(P, v_pp.size, loads=lever), drive, duration, substeps=substeps, record_every=8
        )
        sync = 2 * math.pi * 20.0 / K
        stall_angles.append(
            [pullout_report(res, i, sync, load=lever).stall_angle_rad for i in range(3)]
        )
        stalls = res.teeth_slipped_abs > 0
        assert stalls[:3].all() and stalls[3] and not stalls[-1]  # the threshold is inside
        carried, stalled = np.flatnonzero(~stalls), np.flatnonzero(stalls)
        # one threshold, above which every amplitude carries the lever; below it a band of
        # mixed verdicts narrower than 2 Vpp (the grazing contact's chaos near pull-out)
        assert v_pp[stalled[-1]] - v_pp[carried[0]] < 2.0
        thresholds.append(v_pp[stalled[-1] + 1])
        assert np.all(res.theta_first_slip_rad[:3] < 0.5 * math.pi + 0.5 * math.pi)
    assert max(thresholds) - min(thresholds) <= 1.0
    # the stall angle, where the shaft stops (Fig. 8), converges: within 0.06 rad
    angles = np.array(stall_angles)
    assert np.all(np.isfinite(angles)) and np.all(np.ptp(angles, axis=0) < 0.06)


def test_the_closed_loop_verdicts_under_the_lever_do_not_depend_on_the_step():
    """The paper's two vector-control runs at 10 and 20 substeps: Fig. 8's (V_d = 10 V,
    100 Hz, 3 s) and Fig. 7's (V_d = 50 V, 500 Hz, ``channel``, 4 s). The verdicts are the
    same (no slip, no contact loss), and what the tests and docs state from them moves
    little: the smallest F_N by < 2 % of K_s ρ, Fig. 7's slowest speed and each turn's
    return towards 168 rpm by < 0.5 % of the reference."""
    from scenarios import PAPER_CLOSED_LOOPS, paper_closed_loop

    k_s_rho = P.motor.stiffness_mean_n_per_m * P.motor.orbit_radius_m
    runs = {}
    for name in PAPER_CLOSED_LOOPS:
        for substeps in (10, 20):
            res, ref = paper_closed_loop(name, substeps=substeps)
            assert res.teeth_slipped_abs[0] == 0 and res.contact_losses[0] == 0, (name, substeps)
            t, om = res.t_s, res["omega"][:, 0] / ref
            after = t > 1.0
            runs[name, substeps] = (
                float(res.min_normal_force_n[0]),
                om[after].min(),
                om[after].max(),
            )
    for name in ("fig8", "fig7"):
        (fn10, lo10, hi10), (fn20, lo20, hi20) = runs[name, 10], runs[name, 20]
        assert abs(fn10 - fn20) < 0.02 * k_s_rho, name
        if name == "fig7":
            assert abs(lo10 - lo20) < 0.005 and abs(hi10 - hi20) < 0.005
