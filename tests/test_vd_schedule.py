"""The V_d schedule: designed from the sampled contact margin, read bit for bit by the step,
checked on a dense grid, and what it saves in the simulator (issue: the smallest voltage)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from pad_design.contact import hold_margins, smallest_vd
from pad_design.controller.float_step import F32
from pad_design.controller.vd_schedule import VdSchedule
from pad_design.errors import InputError
from pad_design.params import preset
from pad_design.simulation.cost import voltage_cost
from pad_design.simulation.drive import VectorDrive, tuned_controller
from pad_design.simulation.integrate import simulate
from pad_design.simulation.kernel import controller_step
from pad_design.simulation.model import PadModel
from pad_design.vd_schedule import design_vd_schedule, verify_vd_schedule, with_vd_schedule

P = preset()
K = P.motor.gear_ratio
LEVER = P.replace(
    load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": math.pi / 2}
)


@pytest.fixture(scope="module")
def designs():
    """The 13 Hz integral design to 500 Hz, and the lever's 7 Hz PI to 200 Hz, scheduled."""
    out = {}
    for name, p, bw, kind, top in (("i", P, 13.0, "i", 500.0), ("lever", LEVER, 7.0, "pi", 200.0)):
        ctrl = tuned_controller(p, bw, vd_v=10.0, controller=kind)[0]
        out[name] = (p, with_vd_schedule(ctrl, design_vd_schedule(p, ctrl, top)), top)
    return out


def test_the_table_is_the_smallest_vd_at_its_nodes_and_never_above_the_constant(designs):
    """Each node is at least the smallest V_d of the sampled (13a) at its design point (one
    count above the node's speed), no node exceeds the set-point, and at light load the
    table asks far less than the constant."""
    for p, ctrl, _ in designs.values():
        sch = ctrl.vd_schedule
        scale = float(ctrl.constants["speed_scale"])
        table = np.asarray(sch.table_v)
        assert table.max() <= ctrl.vd_v + 1e-12
        for i in range(sch.shape[0]):
            w_e = K * (i * sch.speed_step_counts + 1) * scale
            for j in range(sch.shape[1]):
                need = smallest_vd(p, w_e, j * sch.vq_step_v)
                assert table[i, j] >= min(need, ctrl.vd_v) - 1e-9
        assert table[:, 0].max() < 0.6 * ctrl.vd_v  # unloaded: well under the constant


def test_the_dense_check_holds_and_an_independent_sample_agrees(designs):
    """verify_vd_schedule passes; and 2000 random operating points (any true speed inside a
    count interval, any |V_q|) keep the margin with the float32 step's own V_d wherever the
    constant V_d keeps it — the step's V_d read from step_f32's output, not the table."""
    rng = np.random.default_rng(5)
    for p, ctrl, top in designs.values():
        assert verify_vd_schedule(p, ctrl, top).passed
        scale = float(ctrl.constants["speed_scale"])
        n = 2000
        omega = rng.uniform(0, 2 * math.pi * top / K, n)
        vq = rng.uniform(0, ctrl.vq_limit_v, n).astype(F32)
        counts = np.floor(omega / scale).astype(np.int64)
        # the step's V_d: set the integrator so that V_q is vq, Kp·e = 0 (Ω_ref = Ω_meas)
        st = ctrl.init_state(n, counts=np.zeros(n, np.int64), integrator_v=vq)
        omega_meas = (counts.astype(F32) * F32(scale)).astype(F32)
        v_x, v_y, v_q = ctrl.step(st, counts, omega_meas)
        assert np.array_equal(v_q, vq)
        vd_step = np.hypot(v_x.astype(float), v_y.astype(float)) ** 2 - v_q.astype(float) ** 2
        vd_step = np.sqrt(np.maximum(vd_step, 0))
        np.testing.assert_allclose(vd_step, ctrl.vd_schedule.vd_v(counts, vq), rtol=2e-5)
        for w, q, vd in zip(omega, vq, vd_step, strict=True):
            w_e = K * w
            if hold_margins(p, w_e, ctrl.vd_v, float(q))[1] >= 0.02:
                assert hold_margins(p, w_e, float(vd), float(q))[1] >= 0.02 - 2e-4


def test_the_numpy_and_the_compiled_step_read_the_schedule_alike(designs):
    _, ctrl, _ = designs["i"]
    rng = np.random.default_rng(11)
    n = 400
    counts0 = rng.integers(-1000, 1000, n)
    a, b = ctrl.init_state(n, counts0), ctrl.init_state(n, counts0)
    a.integrator_v = b.integrator_v = rng.uniform(-49, 49, n).astype(F32)
    for _ in range(20):
        counts = counts0 + rng.integers(-40, 40, n)
        ref = rng.normal(0, 20, n).astype(F32)
        out_a = ctrl.step(a, counts, ref)
        out_b = ctrl.step(b, counts, ref, impl=controller_step)
        assert all(np.array_equal(x, y) for x, y in zip(out_a, out_b, strict=True))
        counts0 = counts


@pytest.mark.parametrize(
    ("steps", "message"),
    [((3, 8.0), "power of two"), ((4, 6.0), "power of two"), ((4, 8.0), "2 × 2")],
)
def test_a_malformed_schedule_is_refused(steps, message):
    table = ((5.0, 6.0), (5.5, 7.0)) if message != "2 × 2" else ((5.0, 6.0),)
    with pytest.raises(InputError, match=message):
        VdSchedule(steps[0], steps[1], table)
    with pytest.raises(InputError, match="finite"):
        VdSchedule(4, 8.0, ((5.0, math.nan), (5.0, 6.0)))


def test_in_the_simulator_the_schedule_keeps_contact_and_costs_less(designs):
    """Light load at 300 Hz (the 13 Hz design): with the schedule the ring keeps the gear
    (F_N ≥ the 20 mN margin, less 2 mN for what the dense check leaves between nodes) and
    the drive applies a third less voltage and under half the reactive power than at the
    constant V_d = 10 V; under the lever at 100 Hz (the 7 Hz PI) the schedule applies no
    more voltage or reactive power than the constant and slips no tooth."""
    p, sched, _ = designs["i"]
    const = replace(sched, vd_schedule=None)
    ref = 2 * math.pi * 300.0 / K
    costs = {}
    for name, ctrl in (("const", const), ("sched", sched)):
        res = simulate(PadModel(p), VectorDrive(ctrl, lambda t: ref * min(t / 0.1, 1.0)), 0.5)
        assert res.teeth_slipped_abs[0] == 0 and res.contact_losses[0] == 0
        assert res.min_normal_force_n[0] > 0.018
        th, t = res["theta"][res.t_s > 0.3, 0], res.t_s[res.t_s > 0.3]
        assert (th[-1] - th[0]) / (t[-1] - t[0]) == pytest.approx(ref, rel=0.005)  # tracks
        costs[name] = voltage_cost(res, p, start_s=0.2)
    c, s = costs["const"], costs["sched"]
    assert max(s.v_rms_v) < 0.7 * min(c.v_rms_v)
    assert s.reactive_power_var < 0.5 * c.reactive_power_var
    # under the lever, 100 Hz, 3 s (through its peak torque)
    p, sched, _ = designs["lever"]
    const = replace(sched, vd_schedule=None)
    ref = 2 * math.pi * 100.0 / K
    for name, ctrl in (("const", const), ("sched", sched)):
        res = simulate(PadModel(p), VectorDrive(ctrl, lambda t: ref * min(t / 0.2, 1.0)), 3.0)
        assert res.teeth_slipped_abs[0] == 0 and res["theta"][-1, 0] > 1.7 * math.pi
        costs[name] = voltage_cost(res, p, start_s=0.6)
    c, s = costs["const"], costs["sched"]
    assert max(s.v_rms_v) <= min(c.v_rms_v) and s.reactive_power_var <= c.reactive_power_var


def test_tune_vd_schedule_reports_writes_json_and_a_header_that_compiles(tmp_path, capsys):
    from pad_design.cli.main import main

    out = tmp_path / "r.json"
    header = tmp_path / "pad_gains.h"
    rc = main(
        [
            "tune",
            "--bandwidth",
            "13Hz",
            "--vd-schedule",
            "--json",
            str(out),
            "--header",
            str(header),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "V_d schedule (V)" in text and "PASS" in text
    data = json.loads(out.read_text())
    sch = data["vd_schedule"]
    assert sch["check"]["passed"] and len(sch["vd_table_v"]) == len(sch["speed_nodes_rad_s"])
    h = header.read_text()
    assert "#define PAD_VD_SCHEDULE 1" in h and "PAD_VD_SCHEDULE_TABLE_V" in h
    # and a Q header carries the table in Q22 too
    q = tmp_path / "q.h"
    argv = ["tune", "--bandwidth", "13Hz", "--vd-schedule", "--format", "q22", "--header", str(q)]
    assert main(argv) == 0
    assert "PAD_VD_SCHEDULE_TABLE_V_Q" in q.read_text()


def test_a_map_over_speed_load_and_vd_strategy_keeps_contact_where_the_margin_says():
    """Speed (100, 250, 400 Hz electric) × load (none, a 10 mN·m brake ramped in) × V_d
    strategy (the 20 mN schedule, the constant 10 V, the zero-margin schedule 0.4 V up and
    0.8 V down): wherever the sampled margin with the V_d the step applies (at the run's
    steady V_q) is ≥ 20 mN the ring never leaves the gear, and wherever it is below
    −50 mN (0.4 V of V_d under the boundary: more than one run misses of the encoder's
    and the mesh's worst together, test_engaged_plant_vs_simulator.py) it does; both
    kinds occur. No tooth slips anywhere: losing the gear inside a hold is not yet a slip.
    (Contact is judged in the steady half of each run, where V_q is the one the margin is
    computed at; a controller started at speed reads zero speed in its first sample and
    applies the schedule's standstill V_d for one hold.)"""
    ctrl = tuned_controller(P, 13.0, vd_v=10.0)[0]
    s20 = design_vd_schedule(P, ctrl, 500.0, 0.02)
    s0 = design_vd_schedule(P, ctrl, 500.0, 0.0)

    def shifted(sch, dv):
        table = tuple(tuple(max(v + dv, 0.0) for v in row) for row in sch.table_v)
        return VdSchedule(sch.speed_step_counts, sch.vq_step_v, table)

    f_hz = np.repeat([100.0, 250.0, 400.0], 2)
    brake = np.tile([0.0, -10e-3], 3)
    w = 2 * math.pi * f_hz / K
    kept, lost = 0, 0
    for sch in (s20, None, shifted(s0, 0.4), shifted(s0, -0.8)):
        c = ctrl if sch is None else with_vd_schedule(ctrl, sch)
        model = PadModel(P, f_hz.size, torque_fn=lambda t, th, om: brake * min(t / 0.1, 1.0))
        res = simulate(model, VectorDrive(c, w), 0.3, omega0_rad_s=w)
        assert np.all(res.teeth_slipped_abs == 0)
        t = res.t_s
        th = res["theta"][t > 0.15]
        speed = (th[-1] - th[0]) / (t[t > 0.15][-1] - t[t > 0.15][0])
        np.testing.assert_allclose(speed, w, rtol=0.02)  # at the speed of the map point
        steady = t > 0.15  # the load ramped in (0.1 s), V_q at its steady value
        left = np.any(res["f_n"][steady] <= 0, axis=0)  # the ring left the gear
        vq = np.mean(res["v_q"][t > 0.2], axis=0)
        for i in range(f_hz.size):
            vd = c.vd_at(w[i], float(vq[i]))
            margin = hold_margins(P, K * w[i], vd, float(vq[i]))[1]
            if margin >= 0.02:
                assert not left[i], (f_hz[i], brake[i], vd, margin)
                kept += 1
            elif margin < -0.05:
                assert left[i], (f_hz[i], brake[i], vd, margin)
                lost += 1
    assert kept >= 10 and lost >= 4


def test_at_20hz_under_the_lever_vector_control_needs_less_voltage_and_the_schedule_no_more():
    """The comparison at 20 Hz electric (the lever through its peak torque, 8 s): the open
    loop at 90 Vpp (the smallest that carries it, Fig. 8) against vector control at
    V_d = 10 V (PI at 7 Hz) and with the schedule: vector control applies a third less RMS
    voltage, the schedule no more than the constant. Not the reactive power: at 20 Hz the
    capacitive current is small and the PI's count chatter (Kp·one count ≈ volts of V_q
    per sample) dominates it, so vector control draws more (docs/validation.md)."""
    ref = 2 * math.pi * 20.0 / K
    duration = 0.3 + 1.7 * math.pi / ref
    pi7 = tuned_controller(LEVER, 7.0, vd_v=10.0, controller="pi")[0]
    sched = with_vd_schedule(pi7, design_vd_schedule(LEVER, pi7, 200.0))
    ts = P.drive.sample_time_s
    from pad_design.simulation.drive import OpenLoopDrive, frequency_step

    runs = {
        "open": simulate(
            PadModel(LEVER),
            OpenLoopDrive(45.0, frequency_step(20.0, 0.005), ts, K, 50.0),
            duration,
        )
    }
    for name, ctrl in (("const", pi7), ("sched", sched)):
        runs[name] = simulate(
            PadModel(LEVER), VectorDrive(ctrl, lambda t: ref * min(t / 0.2, 1.0)), duration
        )
    cost = {}
    for name, res in runs.items():
        assert res.teeth_slipped_abs[0] == 0 and res["theta"][-1, 0] > 1.7 * math.pi
        cost[name] = voltage_cost(res, LEVER, start_s=0.3)
    o, c, s = cost["open"], cost["const"], cost["sched"]
    assert max(c.v_rms_v) < 0.75 * min(o.v_rms_v) and max(s.v_rms_v) <= min(c.v_rms_v)
    assert c.reactive_power_var > o.reactive_power_var  # the chatter's price at 20 Hz


def test_simulate_with_the_schedule_reports_it_and_applies_less_voltage(capsys):
    """`pad-design simulate --vd-schedule` (vector control, unloaded, 300 Hz): it passes, says
    what the schedule spans, and its JSON cost is a third lower in RMS voltage than the same
    run at the constant V_d; with --mode open the option is refused (exit 2, one line)."""
    from pad_design.cli.main import main

    runs = {}
    for extra in ([], ["--vd-schedule"]):
        argv = ["simulate", "--frequency", "300Hz", "--duration", "0.4s", "--json", "-", *extra]
        assert main(argv) == 0
        runs[bool(extra)] = json.loads(capsys.readouterr().out)
    assert runs[False]["vd_schedule_v"] is None and runs[True]["vd_schedule_v"]
    v_const = runs[False]["voltage_cost"]["v_rms_v"]
    v_sched = runs[True]["voltage_cost"]["v_rms_v"]
    assert max(v_sched) < 0.7 * min(v_const)
    assert runs[True]["passed"] and runs[True]["teeth_slipped"] == 0
    assert main(["simulate", "--frequency", "300Hz", "--vd-schedule", "--duration", "0.3s"]) == 0
    assert "V_d schedule" in capsys.readouterr().out
    assert main(["simulate", "--mode", "open", "--vd-schedule"]) == 2
    err = capsys.readouterr().err
    assert "--vd-schedule" in err and len(err.strip().splitlines()) == 1
