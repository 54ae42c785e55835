"""Accuracy of the batched RK4: against solve_ivp, step halving, energy balance."""

import math

import numpy as np
import pytest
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


def _energy_imbalance(f_hz: float, amplitude_v: float, substeps: int):
    lever = Load(
        torque_nm=0.0,
        inertia_kgm2=0.0,
        lever_mass_kg=0.01,
        lever_length_m=0.05,
        lever_zero_angle_rad=math.pi / 2,
    )
    model = PadModel(P, 1, loads=lever, track_energy=True)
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


def test_energy_balance_through_separations_and_impacts_converges_within_0p1_percent():
    """500 Hz open loop at 40 V: the ring leaves the gear hundreds of times and slips teeth."""
    errors = []
    for substeps in (10, 20, 40):
        rel, res = _energy_imbalance(500.0, 40.0, substeps)
        assert res.contact_losses[0] > 100 and res.teeth_slipped_abs[0] > 0
        errors.append(abs(rel))
    assert errors[0] < 2e-3 and errors[-1] < 1e-3
    assert errors[-1] < errors[0]  # the event location converges with the step


@pytest.mark.parametrize("case", ["default", "fig7_pi_channel"])
def test_compiled_controller_step_is_bit_identical_to_the_numpy_step(case):
    """The simulator runs SpeedController's step_f32 compiled by numba; it must give
    the same float32 bits as the numpy step (which the C reference is proven against)."""
    from pad_design.simulation.kernel import controller_step

    p = preset()
    ctl = (
        SpeedController.from_params(p, 36.7)
        if case == "default"
        else SpeedController.from_params(
            p.replace(drive={"limit_strategy": "channel"}), 60.0, 0.4, vd_v=50.0
        )
    )
    rng = np.random.default_rng(3)
    batch = 64
    start = rng.integers(-(2**31), 2**31, batch)
    numpy_state, compiled_state = ctl.init_state(batch, start), ctl.init_state(batch, start)
    counts = start.copy()
    saturated = 0
    for _ in range(2000):
        glitch = (rng.random(batch) < 0.002) * rng.integers(-(2**31), 2**31, batch)
        counts = counts + rng.integers(-40, 60, batch) + glitch  # wraps past ±2^31 too
        ref = rng.normal(0.0, 30.0, batch).astype(np.float32)
        a = ctl.step(numpy_state, counts, ref)
        b = ctl.step(compiled_state, counts, ref, impl=controller_step)
        for x, y in zip(a, b, strict=True):
            assert x.dtype == y.dtype == np.float32
            assert np.array_equal(x.view(np.uint32), y.view(np.uint32))
        saturated += int(np.sum(np.abs(a[2]) == ctl.constants["vq_limit"]))
    assert saturated > 1000  # the sequence exercises the limit and the anti-windup
    assert np.array_equal(
        numpy_state.integrator_v.view(np.uint32), compiled_state.integrator_v.view(np.uint32)
    )
