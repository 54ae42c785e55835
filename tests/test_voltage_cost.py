"""What the voltage costs (pad_design.simulation.cost), against closed forms and the paper."""

import math

import numpy as np
import pytest

from pad_design.errors import InputError
from pad_design.params import preset
from pad_design.simulation.cost import voltage_cost
from pad_design.simulation.drive import (
    OpenLoopDrive,
    VectorDrive,
    frequency_ramp,
    tuned_controller,
)
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel

P = preset()
K, TS = P.motor.gear_ratio, P.drive.sample_time_s
LEVER = P.replace(
    load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": math.pi / 2}
)


@pytest.mark.parametrize(("amp_v", "f_hz"), [(50.0, 20.0), (40.0, 100.0)])
def test_an_open_loop_run_costs_what_the_capacitor_and_the_coupling_say(amp_v, f_hz):
    """Synchronous open loop: V = A(cos ψ, sin ψ), kθ = ψ − Δα, so each channel's charge
    is the phasor Q = C A + N ρ e^(−jΔα) turning at ω; the per-sample current has the
    amplitude |Q|·2 sin(ωT_s/2)/T_s and the RMS voltage is A/√2."""
    res = simulate(PadModel(P), OpenLoopDrive(amp_v, f_hz, TS, K, 50.0), 0.3)
    start = 0.1
    cost = voltage_cost(res, P, start_s=start)
    late = res.t_s >= start
    assert res.teeth_slipped_abs[0] == 0  # it ran synchronous, as the closed form assumes
    da = np.mean(res["delta_alpha"][late, 0])
    m = P.motor
    q = abs(m.capacitance_f * amp_v + m.force_factor_n_per_v * m.orbit_radius_m * np.exp(-1j * da))
    w = 2 * math.pi * f_hz
    i_amp = q * 2 * math.sin(w * TS / 2) / TS
    for axis in (0, 1):
        assert cost.v_rms_v[axis] == pytest.approx(amp_v / math.sqrt(2), rel=2e-3)
        assert cost.v_peak_v[axis] == pytest.approx(amp_v, rel=1e-3)
        assert cost.i_rms_a[axis] == pytest.approx(i_amp / math.sqrt(2), rel=0.01)
    # no load: the mechanical power is 0; the apparent power is V·I summed
    assert cost.mechanical_power_w == pytest.approx(0.0, abs=1e-9)
    assert cost.apparent_power_va == pytest.approx(amp_v * i_amp, rel=0.02)
    # the active power, per channel: the capacitive steps C·A²(1 − cos ωT_s)/(2T_s) and
    # the coupling A·Nρ[cos(ωT_s − Δα) − cos Δα]/(2T_s) (≈ A·Nρ·ω·sin Δα/2, the power
    # the ring converts)
    step = m.capacitance_f * amp_v**2 * (1 - math.cos(w * TS)) / (2 * TS)
    nrho = m.force_factor_n_per_v * m.orbit_radius_m
    coupling = amp_v * nrho * (math.cos(w * TS - da) - math.cos(da)) / (2 * TS)
    assert coupling > 0  # the drive leads the rotor (Δα > 0): it delivers power
    assert cost.active_power_w == pytest.approx(2 * (step + coupling), rel=0.02)
    assert cost.reactive_power_var < cost.apparent_power_va


def test_vector_control_needs_less_voltage_and_current_than_open_loop_for_the_lever():
    """The paper's claim (sec. V, Fig. 9): for the same load (the 30 g lever) and speed
    (100 Hz electric), vector control at V_d = 10 V applies less voltage, current and
    reactive power than the open loop at the smallest amplitude that carries the lever
    (90 Vpp, Fig. 8). All runs carry the lever through its peak torque.

    By how much (docs/validation.md): about a quarter less RMS voltage and nearly a third
    less reactive power with a 7 Hz PI, at a mean speed 8–12 % lower (it dips at the
    lever's peak torque); with a 13 Hz PI the encoder's count chatter (one count steps
    V_q by Kp·0.63 rad/s ≈ 11 V) raises the RMS current above the open loop's, though
    the voltage is as low.
    """
    ref = 2 * math.pi * 100.0 / K
    duration = 3.0
    open_res = simulate(
        PadModel(LEVER),
        OpenLoopDrive(45.0, frequency_ramp(100.0, 0.0, 0.5), TS, K, 50.0),
        duration,
    )
    runs = {}
    for bw in (7.0, 13.0):
        ctrl = tuned_controller(LEVER, bw, vd_v=10.0, controller="pi")[0]
        drive = VectorDrive(ctrl, lambda t: ref * min(t / 0.2, 1))
        runs[bw] = simulate(PadModel(LEVER), drive, duration)
    late = open_res.t_s >= 0.6
    w_open = np.mean(open_res["omega"][late, 0])
    for res in (open_res, *runs.values()):
        assert res.teeth_slipped_abs[0] == 0
        assert res["theta"][-1, 0] > 1.7 * math.pi  # past the lever's worst angle
        # about the same speed: vector control dips at the lever's peak torque, and its
        # mean over the window is 8–12 % below the open loop's synchronous speed
        ratio = np.mean(res["omega"][late, 0]) / w_open
        assert ratio == pytest.approx(1.0, abs=1e-3) if res is open_res else 0.86 < ratio < 0.93
    c_open = voltage_cost(open_res, LEVER, start_s=0.6)
    c7, c13 = (voltage_cost(runs[bw], LEVER, start_s=0.6) for bw in (7.0, 13.0))
    # the figures docs/validation.md states
    assert c_open.v_rms_v[0] == pytest.approx(31.8, rel=0.01)
    assert c_open.i_rms_a[0] == pytest.approx(20.6e-3, rel=0.02)
    assert c_open.reactive_power_var == pytest.approx(1.31, rel=0.02)
    assert c7.v_rms_v[0] == pytest.approx(24.4, rel=0.03)
    assert c7.i_rms_a[0] == pytest.approx(18.7e-3, rel=0.05)
    assert c7.reactive_power_var == pytest.approx(0.91, rel=0.05)
    assert c13.v_rms_v[0] == pytest.approx(23.4, rel=0.03)
    assert c13.i_rms_a[0] == pytest.approx(24.9e-3, rel=0.05)
    assert c13.reactive_power_var == pytest.approx(1.16, rel=0.05)
    # the ordering the paper reports, with the 7 Hz PI
    assert max(c7.v_rms_v) < 0.85 * min(c_open.v_rms_v)
    assert max(c7.i_rms_a) < min(c_open.i_rms_a)
    assert c7.reactive_power_var < 0.85 * c_open.reactive_power_var
    # and what the 13 Hz PI's chatter costs: the voltage as low, the current higher
    assert max(c13.v_rms_v) < 0.85 * min(c_open.v_rms_v)
    assert min(c13.i_rms_a) > max(c_open.i_rms_a)


def test_a_decimated_record_is_refused():
    res = simulate(PadModel(P), OpenLoopDrive(40.0, 20.0, TS, K, 50.0), 0.05, record_every=8)
    with pytest.raises(InputError, match="record_every=1"):
        voltage_cost(res, P)


def test_simulate_reports_the_cost_in_text_and_json(capsys):
    import json

    from pad_design.cli.main import main

    assert main(["simulate", "--duration", "0.3s", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)
    cost = data["voltage_cost"]
    # the same as the API on the same run (the CLI's window starts after the 0.1 s ramp)
    ctrl = tuned_controller(P, 13.0)[0]
    ref = 2 * math.pi * 0.56
    res = simulate(PadModel(P), VectorDrive(ctrl, lambda t: ref * min(t / 0.1, 1.0)), 0.3)
    api = voltage_cost(res, P, start_s=0.1)
    assert cost["v_rms_v"] == pytest.approx(list(api.v_rms_v), rel=1e-9)
    assert cost["reactive_power_var"] == pytest.approx(api.reactive_power_var, rel=1e-9)
    assert main(["simulate", "--duration", "0.3s"]) == 0
    out = capsys.readouterr().out
    assert "voltage rms / peak" in out and "reactive" in out


def test_a_pullout_map_carries_each_points_cost_as_a_single_run_measures_it(tmp_path, capsys):
    from pad_design.cli.main import main
    from pad_design.simulation.sweep import pullout_map

    loads = [("none", P.load)]
    plain = pullout_map(P, [30.0, 45.0], [50.0], loads, duration_s=0.3)
    costed = pullout_map(P, [30.0, 45.0], [50.0], loads, duration_s=0.3, cost=True)
    for a, b in zip(plain, costed, strict=True):
        assert a.cost is None and b.cost is not None
        assert np.array_equal(a.theta_rad, b.theta_rad)  # the kept traces as before
        # the same verdicts (with cost the report reads the full-rate record: the final
        # speed agrees to the decimated record's resolution)
        assert a.report.passed == b.report.passed
        assert a.report.teeth_slipped == b.report.teeth_slipped
        assert a.report.final_speed_rad_s == pytest.approx(b.report.final_speed_rad_s, rel=1e-3)
    single = simulate(
        PadModel(P), OpenLoopDrive(45.0, frequency_ramp(50.0, 0.0, 0.1), TS, K, 50.0), 0.3
    )
    ref = voltage_cost(single, P, start_s=0.1)
    assert costed[1].cost.v_rms_v == pytest.approx(ref.v_rms_v, rel=1e-12)
    assert costed[1].cost.reactive_power_var == pytest.approx(ref.reactive_power_var, rel=1e-12)
    assert costed[0].cost.v_rms_v[0] < costed[1].cost.v_rms_v[0]  # 30 V against 45 V
    csv_path = tmp_path / "m.csv"
    argv = ["pullout-map", "--voltages", "90Vpp", "--frequencies", "50Hz", "--loads", "0mNm"]
    assert main([*argv, "--duration", "0.3s", "--cost", "--csv", str(csv_path), "--quiet"]) == 0
    import csv

    with csv_path.open(newline="") as fh:
        row = next(csv.DictReader(fh))
    assert float(row["v_rms_x_v"]) == pytest.approx(45.0 / math.sqrt(2), rel=0.01)
    assert float(row["reactive_power_var"]) > 0
