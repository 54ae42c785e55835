"""The fault campaign (issue 25): the firmware's step survives the rig.

Each scenario is injected in closed loop with the simulator (Fig. 8's lever, V_d 10 V, a
PI) on the numpy step, the firmware's C in the core, and their Q24 twins: the same
verdicts, and each verdict the one the physics warrants (the scenario reached its
condition: the fault bit it must raise, the tooth it must not slip, the latch it must end
in). The alignment state machine is the same bit for bit in Python and C, float and Q.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import replace

import numpy as np
import pytest
from firmware_support import C_FLAGS, FIRMWARE, GCC, HARNESS_C, c_outputs, header_inputs, run

from pad_design.controller import SpeedController
from pad_design.controller.alignment import (
    PHASE_DONE,
    PHASE_FAILED_AT_TEST,
    PHASE_FAILED_AT_ZERO,
    PHASE_SETTLE_LOW,
    AlignmentState,
    load_angle_counts_f32,
)
from pad_design.controller.fixed_step import load_angle_counts_q
from pad_design.controller.float_step import FAULT_ALIGNMENT, FAULT_DIRECTION, FAULT_REFERENCE
from pad_design.errors import InputError
from pad_design.firmware import campaign as fc
from pad_design.firmware.header import render_header
from pad_design.firmware.reference import reference_sources
from pad_design.params import preset
from pad_design.simulation import kernel

P = preset()
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
#: a subset that covers every kind of verdict: a reference fault cleared at once, a glitch
#: too small to see, one that needs a re-alignment, a wiring the alignment refuses, a load
#: no drive can hold
SUBSET = ("ref_nan", "glitch_1", "glitch_40", "reversed", "over_torque")


@pytest.fixture(scope="module")
def campaigns():
    return {
        "float": fc.fault_campaign(SUBSET, ("python", "c")),
        # the Q24 twins are compared with each other: three scenarios, three verdict kinds
        "q24": fc.fault_campaign(("ref_nan", "glitch_1", "reversed"), ("python", "c"), q_bits=24),
    }


def test_the_float_steps_pass_and_every_step_agrees_with_its_twin(campaigns):
    """The float32 step passes the subset, the numpy step and the C alike; the Q24 twin's
    Python and C agree with each other. (The Q24 run does not pass them all: the
    reaction's open-loop stop at the lever's assisting peak is marginal, 14.5 of the
    18.5 mN·m the limit gives, and the Q24 rounding tips ref_nan and glitch_40 over:
    docs/firmware.md, issue 25's note.)"""
    camp = campaigns["float"]
    assert camp.passed, camp.table()
    assert camp.same_verdicts() and campaigns["q24"].same_verdicts()
    assert {r.step for r in campaigns["q24"].results} == {"python", "c"}


def test_each_scenario_reached_its_condition(campaigns):
    res = {r.scenario.name: r for r in campaigns["float"].results if r.step == "c"}
    # the NaN latched the reference fault, and the clear closed the loop at once (after
    # the reaction's stop): recovered, no tooth slipped, the lever at its peak there
    assert res["ref_nan"].faults_seen == ("reference",)
    assert fc.CLEAR_DELAY_S <= res["ref_nan"].recover_s < 0.5
    assert res["ref_nan"].teeth_slipped == 0 and res["ref_nan"].closed_loop_at_end
    theta = np.cumsum(res["ref_nan"].speed_rad_s) * P.drive.sample_time_s
    n = round(fc.T_INJECT_S / P.drive.sample_time_s)
    assert abs(math.sin(theta[n])) > 0.9  # the lever's torque near its peak at the fault
    # a 1-count glitch is noise: no fault; a 40-count one latches the jump and asks for
    # the re-alignment, which ends with the loop closed
    assert res["glitch_1"].faults_seen == ()
    assert "encoder_jump" in res["glitch_40"].faults_seen
    assert "needs_alignment" in res["glitch_40"].faults_seen
    assert res["glitch_40"].closed_loop_at_end and res["glitch_40"].teeth_slipped == 0
    # the reversed encoder: the direction fault, latched, the shaft never run
    assert res["reversed"].fault_at_end == ("direction",)
    assert res["reversed"].max_speed_ratio < 0.1
    # the over-torque: the stall latched at the end (the supervisor gave up)
    assert "stall" in res["over_torque"].faults_seen and res["over_torque"].fault_at_end


def test_the_hold_keeps_the_lever_where_all_zero_drops_it(campaigns):
    """The same 40-count glitch (an encoder fault: the reaction's open-loop stop and hold)
    with the reaction that writes every output 0: the ring leaves the gear and the lever
    falls through the teeth; the hold keeps it (0 teeth)."""

    def zero(params, drive=()):
        return replace(fc.rig_controller(params, drive), fault_hold_v=0.0)

    held = next(r for r in campaigns["float"].results
                if r.step == "c" and r.scenario.name == "glitch_40")  # fmt: skip
    dropped = fc.run_scenarios([s for s in fc.SCENARIOS if s.name == "glitch_40"], "c",
                               controller_fn=zero)[0]  # fmt: skip
    assert held.passed and held.teeth_slipped == 0
    assert not dropped.passed and dropped.teeth_slipped > 1


def test_a_reference_fault_stops_the_lever_in_closed_loop_at_every_phase():
    """A NaN reference leaves the counter trusted: the loop stays closed on the stop's ramp
    from the last good reference. Injected at ten phases over a turn of the lever (its
    torque assisting, at its peak, resisting): no tooth slipped, no runaway, the loop
    closed at the end, in every run (the open-loop stop this replaced slipped at 1.45 s).
    All but the runs stopped with the lever resisting near its peak pass outright; from
    there the 20 Hz PI lifts the lever at a crawl (0.1 x the reference, its V_q dragged by
    the count-quantised P term: issue 27), so the last turn's mean is below the band."""
    base = next(s for s in fc.SCENARIOS if s.name == "ref_nan")
    times = np.round(np.linspace(0.5, 2.3, 10), 2)
    runs = fc.run_scenarios([replace(base, name=f"ref_nan@{t}", t_inject_s=float(t))
                             for t in times], "python")  # fmt: skip
    for r in runs:
        assert r.teeth_slipped == 0 and r.closed_loop_at_end, r.reasons
        assert all(x.startswith("the speed at the end") for x in r.reasons), r.reasons
        assert r.mean_speed_ratio_end > 0.05  # forward, over the lever: not stalled
    assert sum(r.passed for r in runs) >= 8, [r.reasons for r in runs]
    # the scenario reached its condition: the fault latched and the stop ran, at phases
    # where the lever's torque pushes the shaft at > 90 % of its peak and where it resists
    ts = P.drive.sample_time_s
    sines = []
    for t, r in zip(times, runs, strict=True):
        n = round(t / ts)
        assert r.faults_seen == ("reference",) and r.fault_word[n] == FAULT_REFERENCE
        sines.append(math.sin(np.sum(r.speed_rad_s[: n + 1]) * ts))
    assert min(sines) < -0.9 and max(sines) > 0.5


def test_unknown_scenarios_and_steps_are_refused():
    with pytest.raises(InputError, match="not one of"):
        fc.fault_campaign(["nope"])
    with pytest.raises(InputError, match="allowed python, c"):
        fc.fault_campaign(["ref_nan"], ("rust",))


# ----------------------------------------------------------------------- the alignment
def _align_sequences(rng, batch, steps):
    d = rng.integers(-3, 4, (batch, steps))
    for b in range(batch):  # stretches at rest, and glitches
        for _ in range(6):
            a = int(rng.integers(0, steps))
            d[b, a : a + int(rng.integers(5, 120))] = 0
    d += np.where(rng.random((batch, steps)) < 0.002, rng.integers(-50, 50, (batch, steps)), 0)
    c0 = rng.integers(-(2**31), 2**31, batch)
    return c0, c0[:, None] + np.cumsum(d, axis=1)


@pytest.mark.parametrize("drive", [{}, {"counter_bits": 16}, {"encoder_direction": -1}],
                         ids=["32-bit", "16-bit", "reversed"])  # fmt: skip
@pytest.mark.parametrize("q_bits", [None, 24], ids=["float", "q24"])
def test_the_alignment_is_the_same_in_python_and_c(drive, q_bits):
    ctl = SpeedController.from_params(P.replace(drive=drive), 35.0, 0.1)
    ctl = replace(ctl, align_rest_s=0.005, align_timeout_s=0.2)  # every phase in 3 000 steps
    fixed = None if q_bits is None else ctl.fixed_point(q_bits)
    rng = np.random.default_rng(3)
    c0, counts = _align_sequences(rng, 64, 3000)
    make = ctl.init_state if fixed is None else fixed.init_state
    s1, s2 = make(64, counts=c0), make(64, counts=c0)
    a1, a2 = AlignmentState.start(64), AlignmentState.start(64)
    a1.base[:] = a2.base[:] = rng.integers(0, ctl.counts_per_rev, 64)
    phases = set()
    for n in range(counts.shape[1]):
        if fixed is None:
            x1, y1, st1 = ctl.align_step(s1, a1, counts[:, n])
        else:
            qx, qy, st1 = fixed.align_step(s1, a1, counts[:, n])
            x1, y1 = np.float32(qx * fixed.lsb), np.float32(qy * fixed.lsb)
        x2, y2, st2 = kernel.align_step(ctl, s2, a2, counts[:, n], fixed=fixed)
        assert np.array_equal(np.float32(x1).view(np.uint32), x2.view(np.uint32)), n
        assert np.array_equal(np.float32(y1).view(np.uint32), y2.view(np.uint32)), n
        assert np.array_equal(st1, st2), n
        for f in ("position", "offset", "fault", "last_counts", "last_delta"):
            assert np.array_equal(np.asarray(getattr(s1, f), np.int64),
                                  np.asarray(getattr(s2, f), np.int64)), (f, n)  # fmt: skip
        for f in ("phase", "n", "rest", "mark", "base"):
            assert np.array_equal(getattr(a1, f), getattr(a2, f)), (f, n)
        phases |= set(a1.phase.tolist())
    # every phase and every ending reached: done, the direction fault, the timeout
    assert {PHASE_DONE, PHASE_SETTLE_LOW, PHASE_FAILED_AT_TEST, PHASE_FAILED_AT_ZERO} <= phases
    words = np.bitwise_or.reduce(s1.fault)
    assert words & FAULT_DIRECTION and words & FAULT_ALIGNMENT and np.any(s1.fault == 0)


@pytest.mark.parametrize("e1_deg", [-50.0, -20.0, 0.0, 20.0, 34.2, 52.6])
def test_the_load_angle_is_the_detents_closed_form(e1_deg):
    """The rotor rests e1 = asin(tau/(G V)) behind the vector at V and asin(sin e1 / r) at
    r V: from the (integer) fall-back between the two, both steps give e1 back within the
    count the fall-back is quantised to (times the sensitivity of tan e1 = sin d/(1/r -
    cos d), about 4 here)."""
    ctl = SpeedController.from_params(P, 35.0)
    per_rad = ctl.counts_per_rev / (2 * math.pi * ctl.gear_ratio)
    e1 = math.radians(e1_deg)
    fall = (math.asin(math.sin(e1) / 0.85) - e1) * per_rad
    d = np.array([round(fall)])
    for f in (load_angle_counts_f32, load_angle_counts_q):
        assert abs(int(f(ctl, d)[0]) - e1 * per_rad) <= 1 + 4 * abs(round(fall) - fall) + 0.5


# ------------------------------------------------------------------------ -ffast-math
def test_fast_math_is_refused_and_the_finiteness_check_survives_it(tmp_path):
    """-ffast-math lets gcc drop `x - x == 0`-style NaN tests: the reference C refuses it
    (#error), and built anyway (PAD_ALLOW_FAST_MATH) a NaN reference still latches the
    fault (the test reads the float's bits)."""
    ctl = SpeedController.from_params(P, 35.0)  # no lever: 5 counts/sample from rest is fine
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, P)))
    for name, text in reference_sources().items():
        (tmp_path / name).write_text(text)
    cmd = [GCC, *C_FLAGS, "-O2", "-ffast-math", *FIRMWARE, "-I.", "-o", "h"]
    res = run([*cmd, "pad_controller.c", str(HARNESS_C), "-lm"], tmp_path)
    assert res.returncode != 0 and "-ffast-math" in res.stderr
    res = run([*cmd, "-DPAD_ALLOW_FAST_MATH", "pad_controller.c", str(HARNESS_C), "-lm"],
              tmp_path)  # fmt: skip
    assert res.returncode == 0, res.stderr
    counts = np.arange(200)[None, :] * 5
    ref = np.full((1, 200), 3.0, np.float32)
    ref[0, 100] = np.nan
    out = c_outputs(tmp_path / "h", tmp_path, counts[:, 0], np.zeros(1, np.float32), counts,
                    ref, "<f4")  # fmt: skip
    # the fault latched: the outputs are those of the step without fast-math (the loop
    # closed on the stop's ramp), within fast-math's rounding; a NaN that passed would
    # put V_q at a limit or NaN
    state = ctl.init_state(1, counts[:, 0])
    want = np.array([ctl.step(state, counts[:, n], ref[:, n]) for n in range(200)])
    assert np.all(np.isfinite(out))
    assert state.fault[0] == FAULT_REFERENCE
    assert np.allclose(out[0], want[:, :, 0], atol=1e-3)


def test_the_reference_is_clamped_to_the_verified_range():
    """tune verifies up to the grid's top plus its 100 Hz step; a reference beyond it gives
    exactly the step of the range's top (numpy and C), and inside it is untouched."""
    from pad_design.tuning import tune

    ctl = tune(P, 13.0, speeds_hz=(0.0, 200.0)).controller
    top = 2 * math.pi * 300.0 / ctl.gear_ratio
    assert ctl.omega_ref_max_rad_s == pytest.approx(top)
    for impl in (None, kernel.controller_step):
        outs = []
        for ref in (top, 10 * top, 0.5 * top, -10 * top, -top):
            st = ctl.init_state(1, counts=0)
            kw = {} if impl is None else {"impl": impl}
            outs.append(ctl.step(st, np.array([3]), np.array([ref], np.float32), **kw))
        assert all(np.array_equal(a, b) for a, b in zip(outs[0], outs[1], strict=True))
        assert all(np.array_equal(a, b) for a, b in zip(outs[3], outs[4], strict=True))
        assert not np.array_equal(outs[2][2], outs[0][2])


def test_the_alignment_reads_the_offset_at_the_rotor_under_the_lever():
    """The alignment under the paper's lever, hanging, released at 45° and horizontal: at the
    loop's first closing the controller's electric angle is the simulator's kθ within three
    counts (4.8° electric: the count, the Coulomb dead band). Where a load is still on the
    rotor at rest (released horizontal: the lever is still up when the sweep catches it),
    the first rest alone, without the load angle, is off by more than 10°."""
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    group = [s for s in fc.SCENARIOS if s.name.startswith("align_")]
    ctl = fc.rig_controller(P)
    drive = fc.SupervisedDrive(ctl, group, "c")
    cpr, k = ctl.counts_per_rev, ctl.gear_ratio
    seen = {}
    sample = drive.sample

    def watch(n, t_s, theta):
        before = drive.mode_now.copy()
        out = sample(n, t_s, theta)
        for i in np.flatnonzero((before != 0) & (drive.mode_now == 0)):
            if i not in seen:
                st = drive.state
                mine = np.mod((st.position[i] + st.offset[i]) % cpr * k, cpr)
                seen[i] = (mine, theta[i], drive.align.mark[i], st.position[i])
        return out

    drive.sample = watch
    theta0 = np.array([s.theta0_rad for s in group])
    simulate(PadModel(P, len(group), loads=fc.LEVER), drive, 2.6, theta0_rad=theta0,
             record_every=0)  # fmt: skip
    assert sorted(seen) == [0, 1, 2]  # every alignment ended
    errors, uncorrected = [], []
    for _, (mine, theta, mark, pos) in sorted(seen.items()):
        true = (k * theta) % (2 * math.pi)
        for got, out in ((mine, errors), (np.mod(np.mod(pos - mark, cpr) * k, cpr), uncorrected)):
            est = (got + 0.5 * k) * 2 * math.pi / cpr  # the step reads the count's middle
            out.append(math.degrees(math.remainder(est - true, 2 * math.pi)))
    count = 360.0 * k / cpr  # a count of electric angle, 1.6°
    assert max(map(abs, errors)) <= 3 * count, errors
    assert abs(uncorrected[2]) > 10.0 and abs(errors[2]) < abs(uncorrected[2]) / 4


def test_what_the_header_ships_gives_the_same_verdicts(campaigns, tmp_path):
    """The rig: the header and the reference C a user gets (`tune --header DIR/pad_gains.h
    --reference-c DIR` for the campaign's controller) in closed loop, faults, clears and
    re-alignment included, give the verdicts of the core's built-in step, scenario by
    scenario, with the same faults seen and the same teeth."""
    from pad_design.firmware.reference import write_reference_sources

    names = ("ref_nan", "glitch_40", "reversed")
    ctl = fc.rig_controller(P)
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, P)))
    write_reference_sources(tmp_path)
    shipped = fc.fault_campaign(names, firmware_dir=tmp_path)
    assert {r.step for r in shipped.results} == {f"firmware:{tmp_path}"}
    builtin = {r.scenario.name: r for r in campaigns["float"].results if r.step == "c"}
    for r in shipped.results:
        b = builtin[r.scenario.name]
        assert (r.passed, r.faults_seen, r.fault_at_end, r.teeth_slipped) == (
            b.passed,
            b.faults_seen,
            b.fault_at_end,
            b.teeth_slipped,
        ), r.scenario.name
        assert np.array_equal(r.fault_word, b.fault_word)
