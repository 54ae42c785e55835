"""The whole trajectory in one compiled call (issue 15 §1), checked three ways.

1. Against the per-period loop it replaces (the drive in Python, one compiled call per
   period): the same states, summaries and channels to the bit, for every drive kind
   and at operating points that pull out as well as ones that hold.
2. Against a C program of the same model (benchmarks/c_comparator.py: the right-hand
   side printed by sympy's C printer, the firmware's reference controller): the same
   final state.
3. Against itself on one and on two threads, and chunked or not: the same to the bit.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from pad_design.params import preset
from pad_design.simulation import drive as drives
from pad_design.simulation import kernel
from pad_design.simulation.drive import OpenLoopDrive, Ramp, VectorDrive, VoltageDrive, VqDrive
from pad_design.simulation.integrate import CHANNELS, simulate
from pad_design.simulation.model import PadModel
from pad_design.tuning import tune

P = preset()
K = P.motor.gear_ratio
TS = P.drive.sample_time_s
LEVER = P.replace(
    load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": math.pi / 2}
).load


@pytest.fixture(scope="module")
def tuned():
    return tune(P, bandwidth_hz=13.0)


def _python_loop(make_drive):
    """The same drive, forced through the per-period loop."""
    d = make_drive()
    d.plan = lambda n_total: None
    return d


def _assert_same(a, b, *, delta_alpha_tol=0.0):
    assert np.array_equal(a.final_state, b.final_state)
    for name in CHANNELS:
        if name == "delta_alpha":  # np.arctan2 / np.mod against libm: the last bits of Δα
            np.testing.assert_allclose(a[name], b[name], rtol=0, atol=delta_alpha_tol)
        else:
            assert np.array_equal(a[name], b[name], equal_nan=True), name
    for field in (
        "min_normal_force_n",
        "teeth_slipped",
        "teeth_slipped_abs",
        "time_free_s",
        "contact_losses",
        "time_in_limit_s",
    ):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    np.testing.assert_allclose(a.delta_alpha_max_rad, b.delta_alpha_max_rad, atol=delta_alpha_tol)


def test_open_loop_compiled_equals_the_per_period_loop_through_pull_out():
    # 20 V under the lever slips teeth, 50 V holds, 80 V at 300 Hz hits the channel limit
    amp, f = np.array([20.0, 50.0, 80.0]), np.array([100.0, 100.0, 300.0])

    def make():
        return OpenLoopDrive(amp, drives.frequency_ramp(f, 0.0, 0.1), TS, K, 55.0)

    runs = [
        simulate(PadModel(P, 3, loads=[LEVER] * 3), d, 0.3) for d in (make(), _python_loop(make))
    ]
    _assert_same(*runs)
    assert runs[0].teeth_slipped_abs[0] > 0 and runs[0].contact_losses[0] > 0  # it pulled out
    assert runs[0].teeth_slipped_abs[1] == 0
    assert runs[0].time_in_limit_s[2] > 0 and runs[0].time_in_limit_s[1] == 0


def test_vector_drives_compiled_equal_the_per_period_loop(tuned):
    ctl = tuned.controller.with_speed_range(1200.0)  # the reference clamp past 30 rad/s
    cases = {
        # V_d per member, the first too low to hold the ring in the gear
        "vector, V_d per member": lambda: VectorDrive(
            ctl, Ramp(np.array([10.0, 17.0, 30.0]), 0.0, 0.1), vd_v=np.array([2.0, 10.0, 30.0])
        ),
        "V_q imposed, encoder zero": lambda: VqDrive(
            ctl,
            lambda t: np.array([1.0, 2.0, -1.5]) * (t > 0.05),
            vd_v=np.array([10.0, 20.0, 15.0]),
            encoder_zero_counts=np.array([3, -7, 123456]),
        ),
        "a user speed reference": lambda: VectorDrive(ctl, lambda t: 20 * math.sin(8 * t)),
    }
    for name, make in cases.items():
        runs = [simulate(PadModel(P, 3), d, 0.6) for d in (make(), _python_loop(make))]
        _assert_same(*runs, delta_alpha_tol=1e-11)
        assert np.all(np.isfinite(runs[0]["v_q"])), name
        if name == "vector, V_d per member":  # both conditions reached: lost, and held
            assert runs[0].contact_losses[0] > 0 and runs[0].time_free_s[0] > 0.1
            assert np.all(runs[0].contact_losses[1:] == 0)
            assert np.all(np.abs(runs[0].final_state[5, 1:] / [17.0, 30.0] - 1) < 0.05)


def test_voltage_drive_and_steps_compiled_equal_the_per_period_loop():
    cases = [
        (
            lambda: VoltageDrive(
                lambda t: 10 * math.sin(2 * math.pi * 700 * t), 0.0, TS / 4, 30.0
            ),
            2,
        ),
        (lambda: OpenLoopDrive(60.0, drives.frequency_step(200.0, 0.05), TS, K, 55.0), 1),
        (lambda: OpenLoopDrive(60.0, drives.frequency_step(200.0, 0.05, 40.0), TS, K), 1),
    ]
    for make, batch in cases:
        runs = [simulate(PadModel(P, batch), d, 0.2) for d in (make(), _python_loop(make))]
        _assert_same(*runs)


def test_schedules_are_tabulated_exactly(monkeypatch):
    n = 50
    for schedule in (
        Ramp(np.array([1.0, -2.5, 7.0]), 0.001, 0.007),
        drives.Step(np.array([1.0, -2.5, 7.0]), 0.003),
        drives.Step(np.array([1.0, -2.5, 7.0]), 0.003, before=0.3),
        lambda t: np.array([t, 2 * t, math.sin(t)]),
        lambda t: 3.0 * t,
        np.array([4.0, 5.0, 6.0]),
        2.5,
    ):
        table, scale = drives.tabulate(schedule, TS, n, 3)
        want = np.array([np.broadcast_to(np.asarray(
            schedule(i * TS) if callable(schedule) else schedule, float), (3,))
            for i in range(n)])  # fmt: skip
        rows = np.minimum(np.arange(n), table.shape[0] - 1)
        cols = np.arange(3) if table.shape[1] > 1 else np.zeros(3, int)
        got = scale[None, :] * table[rows[:, None], cols[None, :]]
        assert np.array_equal(got, want)
    # a table too large falls back to the per-period loop, with the same result
    monkeypatch.setattr(drives, "MAX_TABLE_BYTES", 8)
    assert drives.tabulate(lambda t: np.array([t, t, t]), TS, n, 3) is None


def test_results_do_not_depend_on_the_number_of_threads(tuned):
    refs = np.linspace(2.0, 30.0, 24)
    runs = []
    saved = kernel.get_num_threads()
    try:
        for threads in (1, 2, 3):
            kernel.set_num_threads(threads)
            model = PadModel(P, refs.size, loads=[LEVER] * refs.size)
            runs.append(simulate(model, VectorDrive(tuned.controller, Ramp(refs, 0.0, 0.1)), 0.4))
    finally:
        kernel.set_num_threads(saved)
    # the runs reached their condition: the lever (zero at π/2) passed its peak torque at
    # θ = π/2 on most members; the batch is large enough to be split over the threads
    assert np.sum(runs[0]["theta"].max(axis=0) > math.pi / 2) >= refs.size // 2
    assert refs.size >= 3 * kernel.PARALLEL_MIN_BATCH // 2
    for other in runs[1:]:
        _assert_same(runs[0], other)


def test_a_member_is_the_same_alone_and_in_a_batch(tuned):
    refs = np.array([5.0, 12.0, 25.0, 33.0])
    batch = simulate(PadModel(P, 4), VectorDrive(tuned.controller, Ramp(refs, 0.0, 0.1)), 0.3)
    for i, ref in enumerate(refs):
        one = simulate(PadModel(P, 1), VectorDrive(tuned.controller, Ramp(ref, 0.0, 0.1)), 0.3)
        assert np.array_equal(one.final_state[:, 0], batch.final_state[:, i])
        assert np.array_equal(one["omega"][:, 0], batch["omega"][:, i])


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_c_comparator_of_the_same_model_agrees(tuned, tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import c_comparator
    finally:
        sys.path.pop(0)
    exe = c_comparator.build(tuned, tmp_path)
    refs = np.array([3.0, 11.0, 19.0, 21.0])  # within the verified 600 Hz (21.2 rad/s)
    c_out, _ = c_comparator.run_c(exe, refs, 0.4, TS)
    run = simulate(
        PadModel(P, refs.size), VectorDrive(tuned.controller, Ramp(refs, 0.0, 0.1)), 0.4
    )
    # the scenario reached its condition: every member tracks its speed, in contact throughout
    assert np.all(np.abs(run["omega"][-400:].mean(axis=0) / refs - 1) < 0.02)  # last 0.1 s
    assert np.all(run.contact_losses == 0) and np.all(run.min_normal_force_n > 0)
    # an independent program (C from sympy's printer, the firmware's controller): same state
    np.testing.assert_allclose(c_out[:, 0], run.final_state[4], rtol=1e-12, atol=0)
    np.testing.assert_allclose(c_out[:, 1], run.final_state[5], rtol=1e-12, atol=0)
    np.testing.assert_allclose(c_out[:, 2], run.min_normal_force_n, rtol=1e-9, atol=0)


def test_warm_up_loads_the_core(capsys):
    from pad_design.cli.main import main

    assert main(["warm-up"]) == 0
    out = capsys.readouterr().out
    assert "core" in out
    assert kernel.is_compiled()
