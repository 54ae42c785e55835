"""The error-controlled step (Dormand–Prince 5(4), the contact's events located; issue 24 §5).

Checked against an independent integrator (solve_ivp DOP853 at rtol 1e-11, one call per
control interval), for convergence with its tolerance, for the energy balance through
hundreds of separations and impacts, and for the verdicts of the paper's scenarios
against the fixed-step RK4 (the open-loop stall under the lever, Fig. 8's and Fig. 7's
closed loops) and where a separation happens. The per-period loop and the whole-trajectory
loop give the same bits, on
one thread or two. It is not the default until every paper claim and map agrees
(docs/simulation.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pad_design.controller import SpeedController
from pad_design.errors import InputError
from pad_design.params import Load, preset
from pad_design.simulation import kernel
from pad_design.simulation.drive import (
    OpenLoopDrive,
    Ramp,
    VectorDrive,
    frequency_ramp,
    frequency_step,
)
from pad_design.simulation.integrate import CHANNELS, PeriodStepper, simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import pullout_report

P = preset()
K = P.motor.gear_ratio
TS = P.drive.sample_time_s
CTRL = SpeedController.from_params(P, ki_v_per_rad=36.0)


def _lever(mass_kg: float) -> Load:
    return Load(0.0, 0.0, mass_kg, 0.05, math.pi / 2)


def _dop853(model, x0, v_x, v_y):
    """The reference: solve_ivp DOP853 at rtol 1e-11 over each control interval."""
    buf = np.empty((model.n_state, 1))
    x, out = x0.copy(), [x0.copy()]
    for i in range(v_x.shape[0]):

        def f(t, y, i=i):
            model.rhs(t, y[:, None], v_x[i], v_y[i], buf)
            return buf[:, 0].copy()

        sol = solve_ivp(
            f, (i * TS, (i + 1) * TS), x, method="DOP853", rtol=1e-11,
            atol=np.array([1e-15, 1e-15, 1e-11, 1e-11, 1e-12, 1e-10]),
        )  # fmt: skip
        x = sol.y[:, -1]
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("f_e_hz", [100.0, 400.0])
def test_the_error_controlled_step_converges_on_dop853(f_e_hz):
    """A closed-loop voltage sequence replayed (the start of a speed step): the error falls
    with the tolerance and is within it (in its units: an electric radian, 1 rad/s) over
    40 ms."""
    ref_speed = 2 * math.pi * f_e_hz / K
    model = PadModel(P)
    res = simulate(model, VectorDrive(CTRL, ref_speed), 0.04)
    # the scenario ran: in contact, near its speed, many electric turns
    assert res.contact_losses[0] == 0 and res["omega"][-1, 0] > 0.8 * ref_speed
    assert res["theta"][-1, 0] * K > 4 * math.pi
    v_x, v_y = res["v_x"][:, :1], res["v_y"][:, :1]
    x0 = model.initial_state(0.0, 0.0, P.drive.vd_setpoint_v)
    ref = _dop853(model, x0[:, 0], v_x, v_y)
    errors = []
    for tol in (1e-5, 1e-7, 1e-9):
        x = x0.copy()
        stepper = PeriodStepper(model, 10, tol)
        states = [x[:, 0].copy()]
        for n in range(v_x.shape[0]):
            stepper.step(x, v_x[n], v_y[n], TS)
            states.append(x[:, 0].copy())
        states = np.array(states)
        e_theta = np.max(np.abs(states[:, 4] - ref[:, 4])) * K  # electric rad
        e_omega = np.max(np.abs(states[:, 5] - ref[:, 5]))
        # the ring on its orbit at every period's end
        r = np.hypot(states[:, 0], states[:, 1])
        np.testing.assert_allclose(r, P.motor.orbit_radius_m, rtol=1e-12)
        errors.append(max(e_theta, e_omega))
        assert e_theta < 20 * tol and e_omega < 20 * tol, tol
    assert errors[2] < errors[1] < errors[0]
    assert errors[0] > 10 * errors[2]


def test_the_free_ring_converges_on_dop853():
    """The rotor removed (no contact): the free ring (3) driven at 100 Hz and near its
    720/740 Hz resonances through 20 ms, every state against DOP853 at rtol 1e-11, the ring
    in units of ρ and ρω_x: within 20× the tolerance and falling with it."""
    from pad_design.simulation.model import ContactModel

    f_hz = np.array([100.0, 715.0, 745.0])
    model = PadModel(P, f_hz.size, contact=ContactModel(enabled=False))
    n = 80
    t = np.arange(n) * TS
    v_x = 10.0 * np.cos(2 * math.pi * f_hz[None, :] * t[:, None])
    v_y = 10.0 * np.sin(2 * math.pi * f_hz[None, :] * t[:, None])
    x0 = model.initial_state()
    rho, w_x = P.motor.orbit_radius_m, 2 * math.pi * P.motor.f_x_hz
    scale = np.array([rho, rho, rho * w_x, rho * w_x])
    errors = []
    for tol in (1e-6, 1e-8):
        worst = 0.0
        for b in range(f_hz.size):
            one = PadModel(P, 1, contact=ContactModel(enabled=False))
            ref = _dop853(one, x0[:, b], v_x[:, b : b + 1], v_y[:, b : b + 1])
            x = x0[:, b : b + 1].copy()
            stepper = PeriodStepper(one, 10, tol)
            for k in range(n):
                stepper.step(x, v_x[k, b : b + 1], v_y[k, b : b + 1], TS)
            assert np.max(np.abs(ref[-1, :4])) > 0.1 * rho  # the ring moved (resonance)
            worst = max(worst, float(np.max(np.abs(x[:4, 0] - ref[-1, :4]) / scale)))
        assert worst < 20 * tol, tol
        errors.append(worst)
    assert errors[1] < errors[0]


def _energy_imbalance(f_hz, amplitude_v, tolerance):
    model = PadModel(P, 1, loads=_lever(0.01), track_energy=True)
    drive = OpenLoopDrive(amplitude_v, frequency_ramp(f_hz, 0.0, 0.05), TS, K, 50.0)
    res = simulate(model, drive, 0.15, tolerance=tolerance)
    x0 = model.initial_state(0.0, 0.0, amplitude_v)
    x1 = res.final_state
    w_el, w_load, w_diss = x1[6, 0], x1[7, 0], x1[8, 0]
    d_stored = model.stored_energy(x1)[0] - model.stored_energy(x0)[0]
    assert w_load < 0 and w_diss > 0.1 * w_el
    return (w_el + w_load - w_diss - d_stored) / w_el, res


def test_the_energy_balance_closes_through_located_separations_and_impacts():
    """500 Hz open loop at 40 V: thousands of separations and re-engagements, teeth slip;
    the balance (whose impact losses are booked at each located impact) closes and
    tightens with the tolerance, F_N never goes below zero, and the time out of contact
    agrees within 2 % from 10⁻⁶ to 10⁻¹⁰. While engaged (100 Hz) it closes to the
    tolerance."""
    errors, free = [], []
    for tol in (1e-6, 1e-8, 1e-10):
        rel, res = _energy_imbalance(500.0, 40.0, tol)
        assert res.contact_losses[0] > 100 and res.teeth_slipped_abs[0] > 0
        # the ring never held by a pulling contact: every F_N < 0 left at once
        assert res.min_normal_force_n[0] >= 0.0
        errors.append(abs(rel))
        free.append(res.time_free_s[0])
    assert errors[0] < 1e-6 and errors[2] < errors[1] < errors[0]
    # what the events decide, the time out of contact, converges with the tolerance
    assert np.ptp(free) < 0.02 * np.mean(free) and np.mean(free) > 0.3 * 0.15
    rel, res = _energy_imbalance(100.0, 40.0, 1e-8)
    assert res.contact_losses[0] == 0 and abs(rel) < 1e-7


def test_the_open_loop_stall_under_the_lever_keeps_the_papers_verdicts():
    """Fig. 8's open loop at 20 Hz with the error-controlled step at two tolerances and the
    10-substep RK4: 60, 70, 80 Vpp stall (teeth slip) at stall angles within 0.06 rad of
    each other; from 89 Vpp every amplitude carries the lever (the paper: stalls below
    90 V). Between them lies a band of mixed verdicts where the contact chatters (thousands
    of separations and impacts); where in it the threshold falls depends on the integrator
    and its tolerance (docs/simulation.md), so it is bounded here, not compared."""
    lever = _lever(0.03)
    v_pp = np.concatenate([[60.0, 70.0, 80.0], np.arange(84.0, 90.01, 1.0)])
    duration = 1.7 * math.pi / (2 * math.pi * 20.0 / K)
    sync = 2 * math.pi * 20.0 / K
    angles = []
    for kw in ({"substeps": 10}, {"tolerance": 1e-7}, {"tolerance": 1e-9}):
        drive = OpenLoopDrive(v_pp / 2, frequency_step(20.0, 0.005), TS, K, 50.0)
        res = simulate(PadModel(P, v_pp.size, loads=lever), drive, duration, record_every=8, **kw)
        stalls = res.teeth_slipped_abs > 0
        assert stalls[:3].all() and not stalls[v_pp >= 89.0].any(), kw
        assert res.contact_losses[3:].max() > 1000  # the band chatters
        angles.append([pullout_report(res, i, sync, load=lever).stall_angle_rad for i in range(3)])
    angles = np.array(angles)
    assert np.all(np.isfinite(angles)) and np.all(np.ptp(angles, axis=0) < 0.06)


def test_the_papers_closed_loops_under_the_lever_keep_their_verdicts():
    """Fig. 8 (V_d = 10 V, 100 Hz, 3 s) and Fig. 7 (V_d = 50 V, 500 Hz, channel, 4 s) with
    the error-controlled step: no slip, no contact loss, as with the fixed step; the smallest
    F_N within 2 % of K_s ρ of the 20-substep RK4's; the lever passed its peaks."""
    from scenarios import PAPER_CLOSED_LOOPS, paper_closed_loop

    k_s_rho = P.motor.stiffness_mean_n_per_m * P.motor.orbit_radius_m
    for name in PAPER_CLOSED_LOOPS:
        fn = {}
        for kw in ({"substeps": 20}, {"tolerance": 1e-7}):
            res, _ = paper_closed_loop(name, **kw)
            assert res.teeth_slipped_abs[0] == 0 and res.contact_losses[0] == 0, (name, kw)
            assert res["theta"][-1, 0] > 2 * math.pi  # a whole turn: every lever angle seen
            fn[next(iter(kw))] = float(res.min_normal_force_n[0])
        assert abs(fn["substeps"] - fn["tolerance"]) < 0.02 * k_s_rho, name


def _same(a, b):
    assert np.array_equal(a.final_state, b.final_state)
    for name in CHANNELS:
        if name == "delta_alpha":
            np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-11)
        else:
            assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert np.array_equal(a.contact_losses, b.contact_losses)
    assert np.array_equal(a.teeth_slipped, b.teeth_slipped)


def test_the_per_period_loop_and_the_threads_give_the_same_bits():
    """With contact losses and slips (open loop, lever) and in closed loop: the whole run in
    one call equals the per-period loop, and 1 thread equals 2."""
    volts = np.linspace(15.0, 45.0, 20)
    lever = _lever(0.03)

    def open_loop():
        return OpenLoopDrive(volts, frequency_ramp(60.0, 0.0, 0.05), TS, K, 50.0)

    def python_loop(make):
        d = make()
        d.plan = lambda n_total: None
        return d

    model = lambda: PadModel(P, volts.size, loads=lever)  # noqa: E731
    one = simulate(model(), open_loop(), 0.3, tolerance=1e-7)
    assert one.contact_losses.sum() > 100 and np.any(one.teeth_slipped_abs > 0)  # events ran
    _same(one, simulate(model(), python_loop(open_loop), 0.3, tolerance=1e-7))
    saved = kernel.get_num_threads()
    try:
        kernel.set_num_threads(1)
        serial = simulate(model(), open_loop(), 0.3, tolerance=1e-7)
        kernel.set_num_threads(2)
        _same(serial, simulate(model(), open_loop(), 0.3, tolerance=1e-7))
    finally:
        kernel.set_num_threads(saved)
    refs = np.array([3.0, 11.0, 19.0])

    def vector():
        return VectorDrive(CTRL, Ramp(refs, 0.0, 0.1))

    a = simulate(PadModel(P, 3), vector(), 0.3, tolerance=1e-6)
    _same(a, simulate(PadModel(P, 3), python_loop(vector), 0.3, tolerance=1e-6))


@pytest.mark.parametrize("bad", [0.0, -1e-6, 1e-2, math.nan, math.inf, "1e-6"])
def test_a_tolerance_outside_its_range_is_refused(bad):
    with pytest.raises(InputError, match="tolerance"):
        simulate(PadModel(P), VectorDrive(CTRL, 5.0), 0.01, tolerance=bad)


def test_a_separation_is_located_within_the_step():
    """One period from a spinning, engaged ring whose F_N starts at +10 mN and falls (a
    brake slows the shaft, and the centrifugal term M κ²Ω²ρ with it): the ring leaves once,
    a fifth to a tenth of the way into the period. The time out of contact is the 4 000-
    substep RK4's within 1 ns (one step of the error-controlled integrator is tens of µs:
    a separation taken at a step's end instead of located would be off by that)."""
    from pad_design.model import gear_angle
    from pad_design.simulation import layout

    m = P.motor
    model = PadModel(P, 3, loads=Load(-1e-3, 0.0, 0.0, 0.05, 0.0))

    def one_period(substeps, tolerance=None):
        x = model.initial_state(0.0, np.array([20.0, 25.0, 22.0]))
        alpha0 = gear_angle(x[4], K, m.transmission_error_rad, m.transmission_error_phase_rad)[0]
        mode = model.initial_mode()
        f_n_at_zero_v = model.contact_forces(x, 0.0 * alpha0, 0.0 * alpha0, mode)["f_n"]
        v_d = (0.01 - f_n_at_zero_v) / m.force_factor_n_per_v  # F_N(0) = +10 mN
        v_x, v_y = v_d * np.cos(alpha0), v_d * np.sin(alpha0)
        np.testing.assert_allclose(model.contact_forces(x, v_x, v_y, mode)["f_n"], 0.01)
        stepper = PeriodStepper(model, substeps, tolerance)
        stepper.step(x, v_x, v_y, TS)
        return stepper.summary[layout.S_FREE_TIME], stepper.counts[layout.C_LOSSES]

    free_ref, losses = one_period(4000)
    assert np.all(losses == 1)
    assert np.all((free_ref > 0.8 * TS) & (free_ref < 0.95 * TS))  # it left mid-period
    for tol in (1e-8, 1e-10):
        free, losses = one_period(10, tol)
        assert np.all(losses == 1)
        assert np.max(np.abs(free - free_ref)) < 1e-9, tol


def test_a_non_finite_voltage_is_an_error_not_a_hang():
    """A NaN in the held voltage makes every error estimate NaN: the run stops with the
    one-line InfeasibleError of any non-finite state, at once (no step shrinking forever)."""
    import time

    from pad_design.errors import InfeasibleError
    from pad_design.simulation.drive import VoltageDrive

    def v_x(t):
        return np.full(2, math.nan if t > 0.01 else 10.0)

    t0 = time.perf_counter()
    with pytest.raises(InfeasibleError, match="non-finite"):
        simulate(PadModel(P, 2), VoltageDrive(v_x, 0.0, TS, 50.0), 0.05, tolerance=1e-8)
    assert time.perf_counter() - t0 < 10.0
