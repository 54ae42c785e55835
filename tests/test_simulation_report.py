"""The pull-out report's logic on synthetic runs, and the sign of the net slip on a real one."""

import dataclasses
import math

import numpy as np
import pytest

from pad_design.params import Load, preset
from pad_design.simulation.integrate import CHANNELS, SimulationResult
from pad_design.simulation.report import (
    STALL_SPEED_FRACTION,
    TRACKING_TOLERANCE,
    lever_peak_angle_rad,
    pullout_report,
)

P = preset()
K = P.motor.gear_ratio


def synthetic(final_speed: float, target: float = 10.0, slips: int = 0) -> SimulationResult:
    """A 1 s run whose shaft turns at ``final_speed`` throughout."""
    t = np.arange(0, 1.0, 1e-3)
    channels = {name: np.zeros((t.size, 1)) for name in CHANNELS}
    channels["theta"][:, 0] = final_speed * t
    one = np.ones(1)
    return SimulationResult(
        mode="vector",
        gear_ratio=K,
        ts_s=1e-3,
        substeps=10,
        duration_s=1.0,
        t_s=t,
        channels=channels,
        min_normal_force_n=one,
        teeth_slipped=np.array([slips]),
        teeth_slipped_abs=np.array([abs(slips)]),
        time_free_s=0 * one,
        contact_losses=np.zeros(1, int),
        time_in_limit_s=0 * one,
        theta_first_slip_rad=np.array([0.3 if slips else math.nan]),
        delta_alpha_min_rad=0 * one,
        delta_alpha_max_rad=0 * one,
        final_state=np.zeros((6, 1)),
        omega_ref_rad_s=np.array([target]),
    )


def test_stall_and_tracking_thresholds():
    assert STALL_SPEED_FRACTION == 0.5 and TRACKING_TOLERANCE == 0.05
    cases = {  # final speed (of a 10 rad/s target) -> (stalled, tracking, passed)
        4.0: (True, False, False),
        6.0: (False, False, False),
        9.0: (False, False, False),
        9.7: (False, True, True),
        10.4: (False, True, True),
        11.0: (False, False, False),
    }
    for speed, (stalled, tracking, passed) in cases.items():
        rep = pullout_report(synthetic(speed))
        assert (rep.stalled, rep.tracking, rep.passed) == (stalled, tracking, passed), speed
        assert not rep.pulled_out


def test_a_slip_is_a_pull_out_even_when_the_speed_tracks():
    rep = pullout_report(synthetic(10.0, slips=3))
    assert rep.tracking and rep.pulled_out and not rep.passed
    assert "pull-out: 3 teeth slipped" in rep.reasons[0]


def test_lever_peak_angle():
    lever = Load(0.0, 0.0, 0.03, 0.05, math.pi / 2)
    assert lever_peak_angle_rad(lever, 0.0) == pytest.approx(math.pi / 2)
    assert lever_peak_angle_rad(lever, 2.0) == pytest.approx(math.pi / 2 + 2 * math.pi)
    assert math.isnan(lever_peak_angle_rad(Load(0.0, 0.0, 0.0, 0.05, 0.0), 0.0))


def test_a_stalled_open_loop_slips_forward_the_ring_runs_ahead_of_the_shaft():
    """Net teeth are positive when the ring runs ahead of the shaft (the vector turns on)."""
    from pad_design.simulation.drive import OpenLoopDrive, frequency_step
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    lever = Load(0.0, 0.0, 0.03, 0.05, math.pi / 2)
    for f_hz in (20.0, -20.0):  # forward, and the same run backwards
        drive = OpenLoopDrive(30.0, frequency_step(f_hz, 0.005), P.drive.sample_time_s, K, 50.0)
        res = simulate(PadModel(P, 1, loads=lever), drive, 3.0, record_every=0)
        assert res.teeth_slipped_abs[0] > 10
        # the swinging lever slips both ways; on balance the ring runs ahead of the shaft
        assert np.sign(res.teeth_slipped[0]) == np.sign(f_hz)


def test_the_open_loop_generator_clips_each_channel_at_the_peak_limit():
    """100 Vpp amplifiers: ±50 V per channel, whatever the amplitude asked for."""
    from pad_design.simulation.drive import OpenLoopDrive

    drive = OpenLoopDrive(70.0, 37.0, P.drive.sample_time_s, K, P.drive.voltage_limit_v)
    drive.start(np.zeros(1))
    peaks = []
    for n in range(400):
        s = drive.sample(n, n * P.drive.sample_time_s, np.zeros(1))
        peaks.append(max(abs(s.v_x[0]), abs(s.v_y[0])))
    assert max(peaks) == pytest.approx(50.0) and min(peaks) > 35.0  # clipped, not scaled


def test_a_simulated_open_loop_run_is_clipped_at_the_peak_limit_too():
    """The same limit in the compiled loop: the applied voltages of a whole run (recorded
    every sample) reach ±50 V on each channel and never pass it."""
    from pad_design.simulation.drive import OpenLoopDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    lim = P.drive.voltage_limit_v
    for amp, f_hz in ((70.0, 37.0), (90.0, 120.0)):
        drive = OpenLoopDrive(amp, f_hz, P.drive.sample_time_s, K, lim)
        res = simulate(PadModel(P, 1), drive, 0.1)
        for ch in ("v_x", "v_y"):
            assert np.max(np.abs(res[ch])) == pytest.approx(lim)
        assert res.time_in_limit_s[0] > 0.05  # it was at the limit much of the time


def test_time_in_the_limit_is_the_applied_outputs_after_the_delay():
    """A V_q command over the limit from sample n₀ on: the applied voltage is limited from
    n₀ + d (the computation delay) to the end of the run, exactly that many periods."""
    from pad_design.controller import SpeedController
    from pad_design.simulation.drive import Step, VqDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    ts = P.drive.sample_time_s
    ctl = SpeedController.from_params(P, ki_v_per_rad=0.0)
    for delay, n_step, n_total in ((1, 40, 400), (2, 123, 600), (0, 7, 300)):
        c = dataclasses.replace(ctl, delay_samples=delay)
        over = 1.5 * c.vq_limit_v
        drive = VqDrive(c, Step(over, (n_step - 0.5) * ts))
        res = simulate(PadModel(P), drive, n_total * ts, record_every=1)
        assert res.time_in_limit_s[0] == pytest.approx((n_total - n_step - delay) * ts)
        applied = np.abs(res["v_q"][:, 0])  # the applied command: limited from n₀ + d on
        assert np.all(applied[n_step + delay :] == np.float32(c.vq_limit_v))
        assert np.all(applied[: n_step + delay] == 0.0)
