"""``pad-design identify`` on bench data it did not make up itself.

The bench data come from the simulator (:mod:`pad_design.identification.synthetic`)
run on motors that differ from the preset: A is the preset, B moderately off, C far
off (stiffer x than y, damping 4× apart, a 4× heavier shaft, twice the transmission
error, the encoder counting backwards, 3× the viscous loss). The noise is a bench's:
encoder quantisation, 0.3 V of amplifier noise, five dropped log rows, 2 % sensor noise
on the FRF. Every identified value must contain the generating one in its 95 %
interval, and the interval must be narrower than :data:`MAX_WIDTH` (not vacuous).
"""

import math
import re
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from pad_design.cli.main import main
from pad_design.controller import SpeedController
from pad_design.identification import synthetic
from pad_design.identification.bench_data import (
    BenchDataError,
    read_frf,
    read_log,
    read_stall,
)
from pad_design.identification.frf import FrequencyResponse, fit_mode, modal_response
from pad_design.identification.result import BASE_J_EQ, BASE_RHO, identify
from pad_design.model import rigid_coefficients
from pad_design.params import load_params, preset
from pad_design.tuning import tune
from pad_design.verification import verify

P = preset()
MOTORS = {
    "A": (P, 3),
    "B": (
        P.replace(
            motor={
                "f_x_hz": 690,
                "f_y_hz": 760,
                "zeta_x": 0.03,
                "zeta_y": 0.015,
                "orbit_radius_m": 20e-6,
                "force_factor_n_per_v": 0.1,
                "shaft_inertia_kgm2": 4e-7,
                "viscous_nms": 1e-4,
                "coulomb_nm": 5e-4,
            }
        ),
        -5,
    ),
    "C": (
        P.replace(
            motor={
                "f_x_hz": 760,
                "f_y_hz": 700,
                "zeta_x": 0.01,
                "zeta_y": 0.04,
                "orbit_radius_m": 12e-6,
                "force_factor_n_per_v": 0.15,
                "shaft_inertia_kgm2": 1e-6,
                "viscous_nms": 3e-4,
                "coulomb_nm": 1e-4,
                "transmission_error_rad": 0.02,
                "actuator_mass_kg": 0.6e-3,
                "ring_mass_kg": 0.6e-3,
            },
            drive={"encoder_direction": -1},
        ),
        7,
    ),
}
#: the widest 95 % interval accepted, relative to the value (an interval is informative)
MAX_WIDTH = {
    "motor.f_x_hz": 0.002,
    "motor.f_y_hz": 0.002,
    "motor.zeta_x": 0.10,
    "motor.zeta_y": 0.10,
    "motor.coulomb_nm": 0.50,
    "motor.orbit_radius_m": 0.30,
    "motor.force_factor_n_per_v": 0.30,
    "motor.shaft_inertia_kgm2": 0.10,
    "motor.viscous_nms": 0.07,
    "n_per_k_x_m_per_v": 0.01,
    "n_per_k_y_m_per_v": 0.01,
    "total_mass_kg": 0.30,
    "inertia_eq_kgm2": 0.05,
    "damping_total_nms": 0.06,  # the replay's resolution of B is ±2.5 % (shaft.py)
    "torque_constant_nm_per_v": 0.03,
    "contact_threshold_v": 0.30,
}


class _Bench(dict):
    """Each motor's bench session written to files, and what identify makes of it, made on
    first use (a test of one motor builds only that one)."""

    def __init__(self, factory) -> None:
        super().__init__()
        self.factory = factory

    def __missing__(self, name):
        true, offset = MOTORS[name]
        bench = synthetic.write_bench(
            true, self.factory.mktemp(f"bench_{name}"), offset_counts=offset
        )
        result = identify(
            frf_x=bench.frf_x,
            frf_y=bench.frf_y,
            logs=list(bench.logs.values()),
            stall=bench.stall,
            base=P,
        )
        self[name] = (true, offset, bench, result)
        return self[name]


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    return _Bench(tmp_path_factory)


def _truth(true, key: str) -> float:
    m = true.motor
    rc = rigid_coefficients(true)
    return {
        "total_mass_kg": m.total_mass_kg,
        "inertia_eq_kgm2": rc.inertia_kgm2,
        "damping_total_nms": rc.damping_nms,
        "torque_constant_nm_per_v": rc.torque_constant_nm_per_v,
        "contact_threshold_v": m.stiffness_mean_n_per_m
        * m.orbit_radius_m
        / m.force_factor_n_per_v,
        "n_per_k_x_m_per_v": m.force_factor_n_per_v / m.stiffness_x_n_per_m,
        "n_per_k_y_m_per_v": m.force_factor_n_per_v / m.stiffness_y_n_per_m,
    }.get(key) or getattr(getattr(true, key.split(".")[0]), key.split(".")[1])


@pytest.mark.parametrize("name", MOTORS)
def test_identified_values_lie_in_their_intervals_which_are_informative(identified, name):
    true, _, _, result = identified[name]
    assert result.passed, result.problems
    checked = []
    for key, width in MAX_WIDTH.items():
        if key in result.values:
            value = result.values[key]
            assert value.status == "identified", key
            lo, hi = value.interval
        else:
            lo, hi = result.derived_intervals[key]
        t = _truth(true, key)
        assert lo <= t <= hi, f"{name} {key}: {t:.6g} outside [{lo:.6g}, {hi:.6g}]"
        assert (hi - lo) / abs(t) < width, f"{name} {key}: interval {(hi - lo) / t:.1%} wide"
        checked.append(key)
    assert len(checked) == len(MAX_WIDTH)
    # the split of M_T between benders and ring is the base's, and says so
    assert result.values["motor.ring_mass_kg"].status == "conditional"
    assert "split as in the base" in result.values["motor.ring_mass_kg"].note


@pytest.mark.parametrize("name", MOTORS)
def test_encoder_direction_and_offset(identified, name):
    """The direction as the truth's; the offset within one count of the frame error the
    firmware had: its zero reading and offset, less floor()'s half-count lag."""
    true, offset, _, result = identified[name]
    d = true.drive
    assert result.values["drive.encoder_direction"].value == d.encoder_direction
    zero = 12_345  # synthetic.drive_logs' encoder_zero_counts
    frame = 2 * math.pi * true.motor.gear_ratio * (zero * d.encoder_direction + offset)
    frame /= d.counts_per_rev
    expected = -(math.pi - (math.pi - frame) % (2 * math.pi))  # the ring leads by −frame
    count = 2 * math.pi * true.motor.gear_ratio / d.counts_per_rev
    got = result.derived["offset_rad"]
    assert abs(got - (expected - 0.5 * count)) < count, (got, expected)


def test_identify_tune_header_is_verified_on_the_generating_motor(identified, tmp_path):
    """Motor C identified → TOML → ``tune --params`` → header: the gains verify on C itself
    and cross over at the 13 Hz asked for; the preset's gains on C cross at less than half of it
    (so the identification is what makes the design right). With the preset's V_d = 10 V
    the identified C fails the contact margin at 500 Hz, as the true C does."""
    true, _, _, result = identified["C"]
    toml = tmp_path / "motor_c.toml"
    # C needs more than the preset's 10 V of V_d at 500 Hz (tune says so): the user's edit
    text = result.to_toml() + '\n[drive.vd_setpoint_v]\nvalue = 12.0\nunit = "V"\n'
    assert "drive.vd_setpoint_v" not in result.to_toml()
    toml.write_text(text)
    header = tmp_path / "pad_gains.h"
    args = ["tune", "--bandwidth", "13Hz", "--params", str(toml), "--header", str(header)]
    ten = tmp_path / "motor_c_10v.toml"
    ten.write_text(result.to_toml())
    assert main(["tune", "--bandwidth", "13Hz", "--params", str(ten), "--quiet"]) == 1
    assert not tune(true, bandwidth_hz=13.0).passed  # the true C at 10 V: the same verdict
    assert main([*args, "--quiet"]) == 0
    mine = tune(load_params(toml), bandwidth_hz=13.0).controller
    line = next(ln for ln in header.read_text().splitlines() if "PAD_KI_V_PER_RAD" in ln)
    ki = float(re.search(r"PAD_KI_V_PER_RAD\s+\(?([-+]?[0-9.]+(?:[eE][-+]?\d+)?)", line)[1])
    assert ki == pytest.approx(mine.ki_v_per_rad, rel=1e-6)
    on_true = verify(true, mine)
    assert all(pt.passed for pt in on_true)
    crossover_hz = on_true[0].margins.crossover_w_rad_s / (2 * math.pi)
    assert crossover_hz == pytest.approx(13.0, rel=0.02)
    preset_gains = tune(P, bandwidth_hz=13.0).controller
    on_c = verify(true, SpeedController.from_params(true, preset_gains.ki_v_per_rad))
    assert on_c[0].margins.crossover_w_rad_s / (2 * math.pi) < 0.5 * 13.0


def test_the_toml_reproduces_the_identified_parameters(identified, tmp_path):
    """The written file loads back to the identified values, under a hostile name (quotes,
    a backslash, a newline that would inject a key, non-ASCII) that round-trips exactly."""
    _true, _, _, result = identified["B"]
    hostile = 'bench "B" \\ µ\nvd_setpoint_v = 40'
    result = replace(result, params=result.params.replace(name=hostile))
    path = tmp_path / "b.toml"
    path.write_text(result.to_toml(), encoding="utf-8")
    loaded = load_params(path)
    assert loaded.name == hostile and loaded.drive.vd_setpoint_v == P.drive.vd_setpoint_v
    for key, v in result.values.items():
        section, name = key.split(".")
        assert getattr(getattr(loaded, section), name) == pytest.approx(v.value, rel=1e-5)
    rc = rigid_coefficients(loaded)
    assert rc.torque_constant_nm_per_v == pytest.approx(
        result.derived["torque_constant_nm_per_v"], rel=2e-5
    )
    # each value with its interval and status, as the table has them
    written = tomllib.loads(path.read_text())
    for key, v in result.values.items():
        section, name = key.split(".")
        if v.status == "not determined":
            assert name not in written.get(section, {}), key
            continue
        entry = written[section][name]
        assert entry["source"] == "identified" and entry["status"] == v.status_text
        if v.interval is None:
            assert "interval" not in entry
        else:
            assert entry["interval"] == pytest.approx(list(v.interval), rel=1e-5)
            assert entry["interval"][0] <= entry["value"] <= entry["interval"][1], key
    # the measured groups are written as what they are, and they are what loads
    assert set(written["rigid"]) == {"torque_constant_nm_per_v", "inertia_kgm2", "damping_nms"}


def test_without_a_known_load_and_stall_tests_the_scale_and_radius_are_conditional(
    identified,
):
    true, _, bench, _ = identified["B"]
    unloaded = [(p, ld) for name, (p, ld) in bench.logs.items() if name != "loaded"]
    result = identify(frf_x=bench.frf_x, frf_y=bench.frf_y, logs=unloaded, base=P)
    assert result.values["motor.orbit_radius_m"].status == "not determined"
    assert result.values["motor.orbit_radius_m"].value == P.motor.orbit_radius_m
    n = result.values["motor.force_factor_n_per_v"]
    assert n.status == "conditional" and set(n.conditions) == {BASE_J_EQ, BASE_RHO}
    assert n.status_text == f"conditional on {BASE_RHO} and {BASE_J_EQ}"
    assert any("known load" in note for note in result.notes)
    # so the run does not say PASS: its last line names what is not determined and how
    assert not result.passed and not result.problems
    last = result.table().splitlines()[-1]
    assert last.startswith("NOT DETERMINED") and "known load" in last
    assert "the base's, not measured" in result.table()  # J_eq's interval is not [x, x]
    # what steady speeds fix without a torque of known size: the speed per volt G/B and the
    # friction's T_c/B (J_eq/B, a 2 ms time constant, is weakly determined: docs)
    rc = rigid_coefficients(true)
    d = result.derived
    g_over_b = d["torque_constant_nm_per_v"] / d["damping_total_nms"]
    assert g_over_b == pytest.approx(rc.torque_constant_nm_per_v / rc.damping_nms, rel=0.02)
    tc_over_b = result.values["motor.coulomb_nm"].value / d["damping_total_nms"]
    assert tc_over_b == pytest.approx(true.motor.coulomb_nm / rc.damping_nms, rel=0.05)
    # and what is not determined is not written
    written = tomllib.loads(result.to_toml())
    assert "orbit_radius_m" not in written["motor"] and "inertia_kgm2" not in written["rigid"]
    assert written["rigid"]["damping_nms"]["status"] == f"conditional on {BASE_J_EQ}"


# ------------------------------------------------------------------ FRF, closed forms
def _frf(modes, response="displacement", noise=0.01, seed=0, capacitance=0.0):
    """A closed-form response written out here (not the fit's own model): displacement
    Σ g ωn²/(ωn² − ω² + 2jζωnω), velocity jω times it, charge C + it; 20 µs of delay."""
    rng = np.random.default_rng(seed)
    f = np.linspace(100.0, 3000.0, 2900)
    w = 2 * np.pi * f
    h = sum(
        g * (2 * np.pi * fn) ** 2 / ((2 * np.pi * fn) ** 2 - w**2 + 2j * z * 2 * np.pi * fn * w)
        for fn, z, g in modes
    )
    h = h * np.exp(-1j * w * 2e-5)
    if response == "velocity":
        h = h * 1j * w
    if response == "charge":
        h = h + capacitance
    h = h * (1 + noise * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)))
    return FrequencyResponse(f, h, response, None, "closed form")


@pytest.mark.parametrize("response", ["displacement", "velocity", "charge"])
def test_modal_fit_recovers_a_closed_form_mode(response):
    true = (733.0, 0.025, 4.9e-6 if response != "charge" else 6.0e-7)
    fit = fit_mode(_frf([true], response, capacitance=1e-6))
    assert fit.passed, fit.problems
    for got, key, t in ((fit.f_hz, "f_hz", true[0]), (fit.zeta, "zeta", true[1])):
        lo, hi = fit.intervals[key]
        assert lo <= t <= hi, (key, got, lo, hi)
    lo, hi = fit.intervals["gain"]
    assert lo <= true[2] <= hi
    if response == "charge":
        lo, hi = fit.intervals["capacitance_f"]
        assert lo <= 1e-6 <= hi


def test_a_second_mode_is_fitted_and_the_bender_mode_is_stable():
    fit = fit_mode(_frf([(720.0, 0.02, 5e-6), (1650.0, 0.01, 1e-7)]))
    assert len(fit.modes) == 2 and fit.stable and fit.passed
    assert fit.f_hz == pytest.approx(720.0, rel=1e-3)
    assert fit.modes[1][0] == pytest.approx(1650.0, rel=1e-3)


def test_a_coarse_frequency_grid_is_a_poor_fit():
    f = np.arange(100.0, 3000.0, 12.0)  # 12 Hz bins against a 29 Hz half-power band
    data = FrequencyResponse(f, modal_response(f, [(720.0, 0.02, 5e-6)]), "displacement")
    fit = fit_mode(data)
    assert any("resolution" in p for p in fit.problems)


# ------------------------------------------------------------------ files and the CLI
def _write(path, text):
    path.write_text(text)
    return str(path)


def _series(n=400):
    t = np.arange(n) / 4000
    rows = [f"{ti:.6f},{int(i * 3)},10,20" for i, ti in enumerate(t)]
    return "t_s,counts,v_d,v_q\n" + "\n".join(rows) + "\n"


BAD_LOGS = [
    ("t_s,counts,v_d\n0,0,1\n", "v_q"),  # missing column
    ("t_ms,counts,v_d,v_q\n0,0,1,2\n", "'t_ms'"),  # wrong unit
    (None, "does not follow"),  # non-monotonic time
    (None, "not a finite number"),  # NaN
    ("t_s,counts,v_d,v_q\n0,0,1,2\n0.00025,1,1,2\n", "at least"),  # too short
    (None, "not a whole number"),  # counts with a fraction
    (None, "does not follow"),  # a repeated time stamp
]


@pytest.mark.parametrize("case", range(len(BAD_LOGS)))
def test_bad_logs_are_one_line_naming_file_row_and_column(tmp_path, capsys, case):
    text, needle = BAD_LOGS[case]
    lines = _series().splitlines()
    if case == 2:
        lines[50] = lines[48]
    elif case == 3:
        lines[60] = lines[60].rsplit(",", 1)[0] + ",nan"
    elif case == 6:
        lines[50] = lines[49]
    elif case == 5:
        cells = lines[70].split(",")
        lines[70] = ",".join([cells[0], cells[1] + ".5", *cells[2:]])
    path = tmp_path / "bad.csv"
    _write(path, text if text is not None else "\n".join(lines) + "\n")
    with pytest.raises(BenchDataError, match=needle):
        read_log(path, counts_per_rev=40_000)
    out = tmp_path / "out.toml"
    out.write_text("keep me")
    assert main(["identify", "--log", f"{path}@4mNm", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv" in err and needle.strip("'") in err
    if case in (2, 3, 5, 6):
        assert "row" in err and "column" in err
    assert out.read_text() == "keep me"


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (
            "frequency_hz,magnitude,phase_deg\n" + "\n".join(f"{f},-20,0" for f in range(1, 20)),
            "dB",
        ),
        ("frequency_hz,re\n" + "\n".join(f"{f},1" for f in range(1, 20)), "re and im"),
        ("frequency_khz,re,im\n1,1,1\n", "frequency_hz"),
    ],
)
def test_bad_frf_files(tmp_path, text, needle):
    with pytest.raises(BenchDataError, match=needle):
        read_frf(_write(tmp_path / "frf.csv", text + "\n"))


def test_bad_stall_file(tmp_path):
    text = "load_nm,frequency_hz,voltage_v,drive,stalled\n0.005,100,3,vector,maybe\n"
    with pytest.raises(BenchDataError, match="row 2, column 'stalled'"):
        read_stall(_write(tmp_path / "stall.csv", text))


def test_nothing_to_identify_and_a_poor_frf_exit_cleanly(tmp_path, capsys):
    assert main(["identify"]) == 2
    assert "nothing to identify" in capsys.readouterr().err
    # a time-series test drowned in sensor noise: the coherence is the poor part (exit 1)
    cols = synthetic.rotor_removed_test(P, "x", duration_s=2.0, sensor_noise=3.0)
    path = synthetic.write_columns(tmp_path / "noisy.csv", cols)
    out = tmp_path / "m.toml"
    assert main(["identify", "--frf-x", str(path), "-o", str(out)]) == 1
    text = capsys.readouterr().out
    assert "coherence" in text and "at least 0.90" in text
    assert out.read_text().startswith("# POOR FIT")


def test_simulate_csv_is_a_log_identify_reads(tmp_path):
    """The simulator's CSV carries counts and V_d; an open-loop one leaves V_d, V_q empty and
    is read as V_x, V_y (replayed as applied)."""
    for mode, extra in (("vector", []), ("open", ["--voltage", "40V"])):
        path = tmp_path / f"{mode}.csv"
        args = ["simulate", "--mode", mode, "--duration", "0.1s", "--csv", str(path), *extra]
        assert main([*args, "--quiet"]) in (0, 1)
        log = read_log(path, counts_per_rev=P.drive.counts_per_rev)
        assert log.has_dq == (mode == "vector")
        assert np.all(np.diff(log.t_s) > 0) and log.v_x_v is not None
        if mode == "vector":
            assert np.all(log.v_d_v == P.drive.vd_setpoint_v)


def test_an_open_loop_log_is_replayed_as_applied_and_says_how_little_it_knows():
    """A frequency-step run of the open-loop generator under a known brake, logged as V_x, V_y
    (no V_d, V_q): the replay through the simulator reproduces it, and the intervals contain
    the truth while staying wide: locked to the frequency, the speed shows G, B and T_c only
    in its transients (docs/identification.md)."""
    from pad_design.identification.bench_data import DriveLog
    from pad_design.identification.shaft import fit_shaft
    from pad_design.params import Load
    from pad_design.simulation.drive import OpenLoopDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    load = Load(-3e-3, 0.0, 0.0, 0.05, 0.0)

    def f_hz(t):
        return np.array([0.0 if t < 0.05 else (60.0 if t < 0.3 else 150.0)])

    drive = OpenLoopDrive(40.0, f_hz, P.drive.sample_time_s, P.motor.gear_ratio, 50.0)
    run = simulate(PadModel(P, loads=load), drive, 0.6)
    cpr = P.drive.counts_per_rev
    counts = np.floor(run["theta"][:, 0] * cpr / (2 * math.pi))
    nan = np.full(counts.size, np.nan)
    log = DriveLog(
        run.t_s, counts * 2 * math.pi / cpr, nan, nan, run["v_x"][:, 0], run["v_y"][:, 0], load
    )
    assert not log.has_dq
    fit = fit_shaft([log], P)
    assert fit.passed and fit.relative_rms < 0.02
    rc = rigid_coefficients(P)
    for key, t in (
        ("inertia_kgm2", rc.inertia_kgm2),
        ("damping_nms", rc.damping_nms),
        ("torque_constant_nm_per_v", rc.torque_constant_nm_per_v),
        ("coulomb_nm", P.motor.coulomb_nm),
    ):
        lo, hi = fit.intervals[key]
        assert lo <= t <= hi, key
    lo, hi = fit.intervals["torque_constant_nm_per_v"]
    assert (hi - lo) / rc.torque_constant_nm_per_v > 0.2  # wide: what one such log can tell


def test_the_shaft_fit_does_not_depend_on_the_replay_substeps(identified):
    """The output-error fit's values with 16 RK4 substeps per sample against the default 8
    stay inside each other's intervals, within half their width: the replay's step moves
    the estimates by less than their stated uncertainty (not by nothing, which is one reason
    the intervals carry a method resolution; see docs/identification.md)."""
    from pad_design.identification.bench_data import read_log
    from pad_design.identification.shaft import fit_shaft

    _, _, bench, result = identified["B"]
    logs = [
        read_log(path, counts_per_rev=P.drive.counts_per_rev, load=load)
        for path, load in bench.logs.values()
    ]
    fine = fit_shaft(logs, P, substeps=16)
    for key, value in result.shaft.values.items():
        lo, hi = result.shaft.intervals[key]
        assert abs(fine.values[key] - value) < 0.5 * (hi - lo), key


def test_a_log_without_time_takes_the_sample_rate_and_counts_take_the_resolution(tmp_path):
    rows = "\n".join(f"{3 * i},10,20" for i in range(300))
    path = _write(tmp_path / "no_time.csv", "counts,v_d,v_q\n" + rows + "\n")
    with pytest.raises(BenchDataError, match="--sample-rate"):
        read_log(path, counts_per_rev=40_000)
    log = read_log(path, counts_per_rev=10_000, sample_rate_hz=2000.0)
    assert log.t_s[1] == pytest.approx(1 / 2000) and log.t_s[-1] == pytest.approx(299 / 2000)
    assert log.theta_rad[1] == pytest.approx(3 * 2 * math.pi / 10_000)
    assert main(["identify", "--log", path, "--cpr", "40001"]) == 2
