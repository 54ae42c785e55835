"""Hostile input: nothing a user types destroys a file, crashes, or comes back as a PASS.

Each case asserts the promised behaviour exactly: exit code 2 and one line on stderr
naming the problem (no traceback) from the CLI, a :class:`~pad_design.errors.PadDesignError`
from the API, and every file already on disk untouched. Written from the classes of
the hostile-input review (issue 12): special files, same-file options, non-finite
runs, case-folded prefixes, tracebacks, unbounded work, partial outputs, meaningless
designs, bypassed checks, and the API.
"""

import math
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pad_design as pd
from pad_design.cli.main import EXIT_INTERNAL, main
from pad_design.errors import PadDesignError
from pad_design.params import Load
from pad_design.verification import Criteria

P = pd.preset()
TUNE = ["tune", "--bandwidth", "13Hz", "--speeds", "0,100Hz"]
SIM = ["simulate", "--duration", "0.05s"]
MAP = ["pullout-map", "--voltages", "100Vpp", "--frequencies", "100Hz", "--duration", "0.05s"]


def run_cli(argv, capsys):
    """(exit code, stdout, stderr) of ``pad-design argv`` in this process."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_refused(argv, capsys, needle):
    code, _, err = run_cli(argv, capsys)
    assert code == 2, (argv, err)
    assert err.count("\n") == 1, err  # one line
    assert "Traceback" not in err and needle in err, (needle, err)
    return err


# ---------------------------------------------------------------- 4. units and numbers
BAD_QUANTITIES = [
    # (option of tune, value, what the line must say)
    ("--bandwidth", "13", "no unit"),
    ("--bandwidth", "13 Hz Hz", "not a frequency unit"),
    ("--bandwidth", "13 MHZ", "not a frequency unit"),  # neither MHz nor mHz: ambiguous
    ("--bandwidth", "13mhz", "not a frequency unit"),
    ("--bandwidth", "0x10Hz", "not a frequency unit"),
    ("--bandwidth", "1,3Hz", "not a frequency unit"),
    ("--bandwidth", "nanHz", "not a finite"),
    ("--bandwidth", "infHz", "not a finite"),
    ("--bandwidth", "-infHz", "not a finite"),
    ("--bandwidth", "١٣Hz", "cannot read"),  # Arabic-Indic digits
    ("--bandwidth", "１３Hz", "cannot read"),  # full-width digits
    ("--bandwidth", "13 rpm", "not a frequency unit"),
    ("--bandwidth", "13V", "not a frequency unit"),
    ("--bandwidth", "", "cannot read"),
    ("--bandwidth", "-13Hz", "must be > 0"),
    ("--bandwidth", "0Hz", "must be > 0"),
    ("--bandwidth", "401Hz", "above f_s/10"),
    ("--bandwidth", "400.0001Hz", "400.0001 Hz is above"),
    ("--bandwidth", "1e400Hz", "not a finite"),
    ("--fs", "4mHz", "outside the allowed range"),  # milli-hertz, not mega-hertz
    ("--fs", "4MHz", "above f_s/10"),  # 4 MHz is legal; then 13 Hz is fine... see below
    ("--fs", "4 kV", "not a frequency unit"),
    ("--fs", "0Hz", "zero"),
    ("--phase-margin", "45", "no unit"),
    ("--phase-margin", "0deg", "zero"),
    ("--phase-margin", "200deg", "must be in (0°, 180°)"),
    ("--phase-margin", "45 Hz", "not a angle unit"),
    ("--gain-margin", "-6dB", "negative"),
    ("--gain-margin", "infdB", "not a finite"),
    ("--max-sensitivity", "1", "must be finite and > 1"),
    ("--max-sensitivity", "0", "zero"),
    ("--max-sensitivity", "2V", "not a dimensionless unit"),
    ("--contact-margin", "20mn", "not a force unit"),  # mN is case-sensitive
    ("--contact-margin", "-1N", "negative"),
    ("--contact-margin", "20", "no unit"),
    ("--speeds", "0,100,abcHz", "not a frequency unit"),
    ("--speeds", "0,,100Hz", "--speeds"),
    ("--speeds", "0,2000.0001Hz", "2000.0001 Hz in the grid"),
    ("--speeds", "-100Hz", "negative"),
    ("--speeds", ",".join(str(i) for i in range(300)) + "Hz", "at most 200"),
    ("--controller", "pid", "invalid choice"),
    ("--format", "q31", "--format"),
    ("--format", "q0", "--format"),
    ("--format", "double", "--format"),
]


@pytest.mark.parametrize(("option", "value", "needle"), BAD_QUANTITIES)
def test_tune_refuses_a_bad_value_in_one_line(option, value, needle, capsys, tmp_path):
    given = {"--bandwidth": "13Hz", "--speeds": "0,100Hz"}
    if option == "--fs" and value == "4MHz":
        # 4 MHz is a legal sample rate (read as mega, not milli): the check that fires
        # is then the bandwidth cap at f_s/10 = 400 kHz
        given["--bandwidth"] = "500kHz"
    given[option] = value
    argv = ["tune"] + [x for kv in given.items() for x in kv]
    never = tmp_path / "never.h"
    if option == "--format":
        argv += ["--header", never]
    assert_refused(argv, capsys, needle)
    assert not never.exists()


SIM_BAD = [
    (["--load", "15xyz"], "--load"),
    (["--load", "15nm"], "not a torque unit"),  # nanometre is not N·m
    (["--load", "15NM"], "not a torque unit"),
    (["--load", "1e308Nm"], "outside the allowed range"),
    (["--load", "lever:mass=1000kg,length=5cm"], "outside the allowed range"),
    (["--load", "lever:mass=30g,length=50m"], "outside the allowed range"),
    (["--load", "lever:mass=30g,length=5cm,zero=1e308rad"], "outside the allowed range"),
    (["--load", "lever:length=5cm"], "mass"),
    (["--load", "lever:mass=30g,colour=red"], "expected lever:"),
    (["--load", "lever:mass"], "expected lever:"),
    (["--duration=-1s"], "--duration"),
    (["--duration", "0s"], "zero"),
    (["--duration", "1e9s"], "GiB"),
    (["--duration", "nans"], "not a finite"),
    (["--mode", "sideways"], "--mode"),
    (["--vd", "80V"], "--vd"),
    (["--vd", "1MV"], "not a voltage unit"),  # not read as 1 mV
    (["--vd", "-5V"], "negative"),
    (["--speed", "-100rpm"], "negative"),
    (["--speed", "100Hz"], "not a angular speed unit"),
    (["--frequency", "-100Hz"], "negative"),
    (["--frequency", "100"], "no unit"),
    (["--ramp", "-1s"], "negative"),
    (["--ramp", "1"], "no unit"),
    (["--load-ramp", "xs"], "cannot read"),
    (["--bandwidth", "0Hz"], "zero"),
    (["--mode", "vector", "--voltage", "80Vpp"], "--voltage is the open-loop amplitude"),
    (["--mode", "open", "--vd", "10V"], "--vd is vector control"),
    (["--mode", "open", "--voltage", "1e9V"], "exceeds the amplifier limit"),
    (["--mode", "open", "--voltage", "101Vpp"], "exceeds the amplifier limit"),
    (["--mode", "open", "--voltage", "0V"], "zero"),
    (["--csv", "/no/such/dir/out.csv"], "does not exist"),
    (["--csv", "/dev/null"], "is a device"),
    (["--json", "/dev/null"], "is a device"),
    (["--plot", "/dev/null"], "is not a directory"),
    (["--plot", "/no/such/dir/figs"], "does not exist"),
    (["--params", "/no/such/params.toml"], "does not exist"),
    (["--params", "/dev/zero"], "not a regular file"),
    (["--params", "/"], "not a regular file"),
    (["--csv", "x.csv", "--json", "x.csv"], "name the same file"),
]


@pytest.mark.parametrize(("extra", "needle"), SIM_BAD, ids=lambda v: str(v)[:40])
def test_simulate_refuses_in_one_line(extra, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_refused([*SIM, *extra], capsys, needle)
    assert list(tmp_path.iterdir()) == []  # nothing written


MAP_BAD = [
    (["--modes", "sideways"], "--modes"),
    (["--modes", ""], "--modes"),
    (["--voltages", ""], "--voltages"),
    (["--voltages", "101Vpp"], "exceeds the amplifier limit"),  # open mode too
    (["--voltages", "-10V"], "negative"),
    (["--voltages", "10"], "no unit"),
    (["--frequencies", "0Hz"], "zero"),
    (["--frequencies", "abc"], "cannot read"),
    (["--frequencies", "3000Hz"], "frequencies_hz entry"),
    (["--loads", ";"], "no load given"),
    (["--loads", "15xyz"], "--load"),
    (["--loads", "lever:mass=1000kg"], "outside the allowed range"),
    (["--duration", "1e9s"], "GiB"),
    (["--csv", "m", "--json", "m"], "name the same file"),
    (["--plot", "m", "--csv", "m/stall_map.png"], "name the same file"),
    (["--json", "/dev/null"], "is a device"),
    (
        [
            "--voltages",
            ",".join(f"{v}V" for v in range(1, 50)),
            "--frequencies",
            ",".join(f"{f}Hz" for f in range(1, 1000)),
            "--loads",
            "1mNm;2mNm;3mNm",
        ],
        "at most 100000",
    ),
]


@pytest.mark.parametrize(("extra", "needle"), MAP_BAD, ids=lambda v: str(v)[:40])
def test_pullout_map_refuses_in_one_line(extra, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    assert_refused([*MAP, *extra], capsys, needle)
    assert time.perf_counter() - t0 < 5  # refused before any work
    assert list(tmp_path.iterdir()) == []


OTHER_BAD = [
    (["derive", "--format", "pdf"], "invalid choice"),
    (["derive", "--output", "/dev/null"], "is a device"),
    (["derive", "--output", "/no/such/dir/x.md"], "does not exist"),
    (["warm-up", "--fast"], "unrecognized arguments"),
    (["tune", "--bandwidth"], "expected one argument"),
    (["bogus"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "needle"), OTHER_BAD, ids=lambda v: str(v)[:40])
def test_other_subcommands_refuse_in_one_line(argv, needle, capsys):
    assert_refused(argv, capsys, needle)


# ------------------------------------------------------------------ parameter files
PARAM_FILES = [
    ("[motor]\nzeta_x = 'abc'\n", "motor.zeta_x"),
    ("[motor]\nzeta_x = true\n", "motor.zeta_x"),
    ("[motor]\ngear_ratio = 1.5\n", "whole number"),
    ("[motor]\nforce_factor_n_per_v = 0.1\n", "has no unit"),
    ("[motor]\nforce_factor_n_per_v = '-0.1 N/V'\n", "outside the allowed range"),
    ("[motor]\nbogus = 1\n", "unknown key"),
    ("[bogus]\n", "unknown section"),
    ("[drive]\nlimit_strategy = 'bogus'\n", "is not one of"),
    ("[drive]\nsample_rate_hz = '4 mHz'\n", "outside the allowed range"),
    ("[drive]\nvd_setpoint_v = '60 V'\n", "exceeds drive.voltage_limit_v"),
    ("[load]\ntorque_nm = '1e6 Nm'\n", "outside the allowed range"),
    ("[load]\nlever_mass_kg = '30 g'\nlever_length_m = '0 m'\n", "lever_length_m"),
    ("motor = 3\n", "must be a table"),
    ("base = 'nope'\n", "base"),
    ("[motor\n", "not valid TOML"),
    ("x = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    ("\udcff".encode("utf-8", "surrogateescape").decode("latin-1"), "not valid TOML"),
]


@pytest.mark.parametrize(("text", "needle"), PARAM_FILES, ids=lambda v: str(v)[:30])
def test_a_bad_parameter_file_is_one_line_and_untouched(text, needle, capsys, tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    before = path.read_bytes()
    assert_refused([*TUNE, "--params", path], capsys, needle)
    assert path.read_bytes() == before
    with pytest.raises(PadDesignError):
        pd.load_params(path)


def test_a_huge_parameter_file_is_refused_without_reading_it(capsys, tmp_path):
    path = tmp_path / "big.toml"
    with path.open("wb") as fh:
        fh.truncate(2**30)  # a sparse 1 GiB file
    assert_refused([*TUNE, "--params", path], capsys, "at most 256 KiB")


# ------------------------------------------------------------ 1, 2, 7: files on disk
def test_a_symlink_output_is_written_through_and_stays_a_link(capsys, tmp_path):
    target = tmp_path / "target.json"
    target.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(target)
    code, _, _ = run_cli([*TUNE, "--quiet", "--json", link], capsys)
    assert code == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text().startswith("{")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "target.json"]


def test_a_replaced_file_keeps_its_mode(capsys, tmp_path):
    path = tmp_path / "r.json"
    path.write_text("old")
    path.chmod(0o640)
    assert run_cli([*TUNE, "--quiet", "--json", path], capsys)[0] == 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o640


@pytest.mark.parametrize("kind", ["fifo", "socket"])
def test_a_fifo_or_socket_output_is_refused(kind, capsys, tmp_path):
    path = tmp_path / "special"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        import socket

        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
    assert_refused(
        [*TUNE, "--json", path], capsys, f"is a {kind.upper() if kind == 'fifo' else kind}"
    )
    assert stat.S_ISFIFO(path.stat().st_mode) or stat.S_ISSOCK(path.stat().st_mode)


@pytest.mark.parametrize(
    "extra",
    [
        ["--json", "same", "--header", "same"],
        ["--header", "same", "--header-json", "same"],
        ["--header", "same", "--reference-c", ".", "--json", "pad_controller.c"],
        ["--params", "same", "--json", "same"],
        ["--plot", ".", "--json", "bode.png"],
        ["--json", "a/../same", "--header", "same"],
    ],
)
def test_two_options_naming_one_file_are_refused_before_any_write(
    extra, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    Path("same").write_text("[drive]\n")
    Path("a").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert_refused([*TUNE, *extra], capsys, "same file")
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert Path("same").read_text() == "[drive]\n"


def test_a_refused_header_format_writes_no_output_at_all(capsys, tmp_path):
    json_path = tmp_path / "r.json"
    json_path.write_text("previous")
    argv = [*TUNE, "--json", json_path, "--header", tmp_path / "g.h", "--format", "q4"]
    assert_refused(argv, capsys, "rounds to zero in Q4")
    assert json_path.read_text() == "previous"
    assert not (tmp_path / "g.h").exists()


def test_sigterm_during_a_run_leaves_no_temporary_file(tmp_path):
    out = tmp_path / "map.json"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pad_design.cli.main",
            "pullout-map",
            "--voltages",
            "60Vpp,70Vpp,80Vpp,90Vpp,100Vpp",
            "--frequencies",
            "20Hz,40Hz,60Hz,80Hz",
            "--duration",
            "300s",
            "--json",
            str(out),
        ],
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    time.sleep(6)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # neither the output nor a *.tmp


# ----------------------------------------------------------------- 5: exit codes, streams
def test_an_internal_error_is_one_line_and_exit_3(capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("something inside broke")

    monkeypatch.setattr("pad_design.tuning.tune", broken)
    code, _, err = run_cli(TUNE, capsys)
    assert code == EXIT_INTERNAL == 3
    assert err.count("\n") == 1 and "internal error: ValueError" in err and "report" in err


def test_a_closed_stdout_ends_quietly():
    cmd = f"{sys.executable} -m pad_design.cli.main tune --bandwidth 13Hz | head -1"
    out = subprocess.run(cmd, shell=True, capture_output=True, text=True, check=False)
    assert out.stdout.startswith("pad-design tune:") and out.stdout.count("\n") == 1
    assert "Traceback" not in out.stderr and "BrokenPipe" not in out.stderr


def test_a_full_stdout_is_one_line_and_exit_2():
    with open("/dev/full", "w") as full:
        out = subprocess.run(
            [sys.executable, "-m", "pad_design.cli.main", *TUNE],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            check=False,
        )
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "No space left" in out.stderr


@pytest.mark.parametrize("value", ["abc", "-1", "1.5", "1e9x", ""])
def test_a_bad_source_date_epoch_is_refused_before_numpy(value):
    env = {**os.environ, "SOURCE_DATE_EPOCH": value}
    out = subprocess.run(
        [sys.executable, "-m", "pad_design.cli.main", *TUNE],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "SOURCE_DATE_EPOCH" in out.stderr and "Traceback" not in out.stderr


def test_a_zero_db_gain_margin_is_a_criterion_not_a_crash(capsys):
    code, out, err = run_cli([*TUNE, "--gain-margin", "0dB"], capsys)
    assert code == 0 and err == "" and "GM ≥ 0 dB" in out


def test_ramp_zero_is_a_step_as_the_help_says(capsys):
    code, out, err = run_cli([*SIM, "--ramp", "0"], capsys)
    assert code in (0, 1) and err == "" and "verdict" in out


def test_no_runtime_warning_reaches_stderr(capsys):
    # an open-loop stall divides by a zero speed in the report's ratios
    argv = [
        "simulate",
        "--mode",
        "open",
        "--voltage",
        "20Vpp",
        "--frequency",
        "100Hz",
        "--load",
        "lever:mass=30g,length=5cm",
        "--duration",
        "0.1s",
    ]
    code, _, err = run_cli(argv, capsys)
    assert code == 1 and "Warning" not in err


# ------------------------------------------------------- 3 and 8: no PASS built on nothing
def test_a_non_finite_state_is_an_error_not_a_verdict():
    ctrl = pd.tune(P, 13.0, speeds_hz=(0.0,)).controller
    with pytest.raises(PadDesignError, match="non-finite"):
        pd.simulate(pd.PadModel(P), pd.OpenLoopDrive(math.nan, 100.0, 2.5e-4, 178, 50.0), 0.05)
    with pytest.raises(PadDesignError, match="finite"):
        pd.simulate(pd.PadModel(P), pd.VectorDrive(ctrl, 17.0), 0.05, theta0_rad=math.nan)
    with pytest.raises(PadDesignError, match="must be finite"):
        pd.VectorDrive(ctrl, math.nan)
    # a reference that turns NaN during the run latches the controller's fault, as on
    # the target: the loop, closed on the stop's ramp, brings the shaft to rest and holds
    # it there (tests/test_firmware_faults.py); every output finite
    drive = pd.VectorDrive(ctrl, lambda t: 3.0 if t < 0.2 else math.nan)
    run = pd.simulate(pd.PadModel(P), drive, 0.35)
    assert drive.state.fault.all() and np.isfinite(run.final_state).all()
    assert np.isfinite(run["v_q"]).all() and np.isfinite(run["v_x"]).all()
    assert abs(float(run["omega"][run.t_s < 0.2][-1, 0]) - 3.0) < 0.3  # it ran, then:
    assert np.all(np.abs(run["omega"][run.t_s > 0.3]) < ctrl.constants["speed_scale"])


def test_a_drive_that_cannot_carry_its_load_fails_naming_the_limit(capsys, tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text('[load]\ntorque_nm = "1 Nm"\n')  # 67 × the rated torque
    code, out, _ = run_cli([*TUNE, "--params", path], capsys)
    assert code == 1 and "exceeds the V_q limit" in out and "result: FAIL" in out


def test_a_motor_without_torque_is_refused(capsys, tmp_path):
    path = tmp_path / "dead.toml"
    path.write_text('[motor]\nforce_factor_n_per_v = "1e-30 N/V"\n')
    assert_refused([*TUNE, "--params", path], capsys, "no steady orbit")


# -------------------------------------------------------------------- 10: the Python API
def _lever_load():
    return P.replace(load={"lever_mass_kg": 0.03, "lever_length_m": 0.05}).load


_L = [("x", P.load)]


def _map(*args, **kwargs):
    return pd.pullout_map(P, *args, **kwargs)


def _sim(*args, **kwargs):
    return pd.simulate(pd.PadModel(P), _vector(), *args, **kwargs)


API_BAD = [
    ("tune bandwidth str", lambda: pd.tune(P, "13Hz"), "must be a number"),
    ("tune bandwidth nan", lambda: pd.tune(P, math.nan), "not a finite"),
    ("tune bandwidth neg", lambda: pd.tune(P, -1.0), "must be > 0"),
    ("tune bandwidth bool", lambda: pd.tune(P, True), "must be a number"),
    ("tune bandwidth None", lambda: pd.tune(P, None), "must be a number"),
    ("tune controller", lambda: pd.tune(P, 13.0, controller="pid"), "not one of"),
    ("tune controller int", lambda: pd.tune(P, 13.0, controller=3), "not one of"),
    ("tune design nan", lambda: pd.tune(P, 13.0, design_speed_hz=math.nan), "not a finite"),
    ("tune design neg", lambda: pd.tune(P, 13.0, design_speed_hz=-100.0), "outside"),
    ("tune design high", lambda: pd.tune(P, 13.0, design_speed_hz=1e9), "outside"),
    ("tune speeds str", lambda: pd.tune(P, 13.0, speeds_hz="100"), "sequence"),
    ("tune speeds empty", lambda: pd.tune(P, 13.0, speeds_hz=()), "empty"),
    ("tune speeds nan", lambda: pd.tune(P, 13.0, speeds_hz=(math.nan,)), "not a finite"),
    ("tune speeds many", lambda: pd.tune(P, 13.0, speeds_hz=range(300)), "at most 200"),
    ("tune speeds high", lambda: pd.tune(P, 13.0, speeds_hz=(3000.0,)), "at most f_s/2"),
    ("tune margin neg", lambda: pd.tune(P, 13.0, contact_margin_n=-1.0), "outside"),
    ("tune margin str", lambda: pd.tune(P, 13.0, contact_margin_n="20mN"), "must be a number"),
    ("tune params", lambda: pd.tune("pad7344", 13.0), "PadParams"),
    ("tune criteria", lambda: pd.tune(P, 13.0, criteria="strict"), "Criteria"),
    (
        "tune criteria nan",
        lambda: pd.tune(P, 13.0, criteria=Criteria(pm_min_deg=math.nan)),
        "not a finite",
    ),
    ("replace str", lambda: P.replace(motor={"zeta_x": "abc"}), "motor.zeta_x"),
    ("replace bool", lambda: P.replace(motor={"zeta_x": True}), "motor.zeta_x"),
    ("replace section", lambda: P.replace(foo={}), "unknown section"),
    ("replace field", lambda: P.replace(motor={"foo": 1}), "unknown field"),
    ("replace choice", lambda: P.replace(drive={"limit_strategy": "bogus"}), "not one of"),
    ("replace range", lambda: P.replace(load={"torque_nm": 1e6}), "outside"),
    ("replace nan", lambda: P.replace(motor={"zeta_x": math.nan}), "outside"),
    ("replace type", lambda: P.replace(motor=3), "must be a dict"),
    ("replace unit str", lambda: P.replace(drive={"sample_rate_hz": "4 mHz"}), "outside"),
    ("replace vd", lambda: P.replace(drive={"vd_setpoint_v": 60.0}), "exceeds"),
    ("Load direct", lambda: Load(1e6, 0.0, 0.0, 0.0, 0.0), "outside"),
    ("load_params int", lambda: pd.load_params(123), "must be a path"),
    ("load_params dir", lambda: pd.load_params("/"), "not a regular file"),
    ("load_params missing", lambda: pd.load_params("/no/such.toml"), "does not exist"),
    ("preset", lambda: pd.preset("pad9999"), "unknown preset"),
    (
        "map modes",
        lambda: _map([50.0], [100.0], _L, ("bogus",)),
        "'open' or 'vector'",
    ),
    (
        "map modes str",
        lambda: _map([50.0], [100.0], _L, "open"),
        "'open'",
    ),
    ("map voltages empty", lambda: _map([], [100.0], _L), "non-empty"),
    ("map voltage nan", lambda: _map([math.nan], [100.0], _L), "finite"),
    ("map voltage str", lambda: _map(["50V"], [100.0], _L), "number"),
    ("map voltage high", lambda: _map([1e3], [100.0], _L), "outside"),
    ("map freq nan", lambda: _map([50.0], [math.nan], _L), "finite"),
    ("map freq high", lambda: _map([50.0], [1e4], _L), "outside"),
    ("map loads empty", lambda: _map([50.0], [100.0], []), "non-empty"),
    ("map loads bad", lambda: _map([50.0], [100.0], [("x", 3)]), "(label, Load)"),
    (
        "map too big",
        lambda: _map(list(range(1, 50)), list(range(1, 1000)), _L * 3),
        "at most",
    ),
    (
        "map traces",
        lambda: _map([50.0] * 100, [100.0] * 100, _L, duration_s=100.0),
        "GiB",
    ),
    (
        "map duration",
        lambda: _map([50.0], [100.0], _L, duration_s=math.nan),
        "finite",
    ),
    ("simulate duration str", lambda: _sim("1s"), "number"),
    ("simulate duration nan", lambda: _sim(math.nan), "finite"),
    ("simulate duration 0", lambda: _sim(0.0), "> 0"),
    (
        "simulate substeps 0",
        lambda: _sim(0.01, substeps=0),
        "≥ 1",
    ),
    (
        "simulate substeps float",
        lambda: _sim(0.01, substeps=1.5),
        "whole number",
    ),
    (
        "simulate substeps bool",
        lambda: _sim(0.01, substeps=True),
        "whole number",
    ),
    (
        "simulate record",
        lambda: _sim(0.01, record_every=-1),
        "≥ 0",
    ),
    (
        "simulate theta0",
        lambda: _sim(0.01, theta0_rad="0"),
        "finite numbers",
    ),
    (
        "simulate omega0 inf",
        lambda: _sim(0.01, omega0_rad_s=math.inf),
        "finite numbers",
    ),
    ("simulate memory", lambda: _sim(1e9), "GiB"),
    ("parse unit", lambda: pd.parse_quantity("13mhz", "frequency"), "case-sensitive"),
    ("parse MV", lambda: pd.parse_quantity("1MV", "voltage"), "not a voltage unit"),
    ("parse digits", lambda: pd.parse_quantity("١٣Hz", "frequency"), "cannot read"),
    ("parse bool", lambda: pd.parse_quantity(True, "frequency"), "expected"),
]


def _vector():
    ctrl = pd.SpeedController.from_params(P, 35.0)
    return pd.VectorDrive(ctrl, 17.0)


@pytest.mark.parametrize(("case", "call", "needle"), API_BAD, ids=[c[0] for c in API_BAD])
def test_the_api_refuses_with_one_exception_family(case, call, needle):
    with pytest.raises(PadDesignError) as info:
        call()
    msg = str(info.value)
    assert needle in msg and "\n" not in msg, msg


@pytest.mark.parametrize(
    ("text", "dimension", "si"),
    [
        ("13mHz", "frequency", 0.013),
        ("13MHz", "frequency", 13e6),
        ("13hz", "frequency", 13.0),
        ("13 KHZ", "frequency", 13e3),
        ("100 vpp", "voltage", 50.0),
        ("1kV", "voltage", 1e3),
        ("15 mN·m", "torque", 15e-3),
        ("15 nm", "length", 15e-9),
        ("30 RPM", "angular_speed", math.pi),
        ("0", "time", 0.0),
    ],
)
def test_unambiguous_spellings_are_read_exactly(text, dimension, si):
    assert pd.parse_quantity(text, dimension, allow_negative=True) == pytest.approx(si)


def test_a_tracked_pass_is_never_built_on_nan():
    """Whatever the run, a PASS report has finite speeds and forces."""
    ctrl = pd.tune(P, 13.0, speeds_hz=(0.0, 500.0)).controller  # 17 rad/s: 481 Hz
    run = pd.simulate(pd.PadModel(P), pd.VectorDrive(ctrl, 17.0), 0.3)
    report = pd.pullout_report(run)
    assert report.passed
    assert np.isfinite([report.final_speed_rad_s, report.min_normal_force_n]).all()


def test_an_rk4_step_too_long_for_the_bender_mode_is_refused_with_the_cure():
    """ω·h > 2 is refused before the run (RK4's stability edge is 2.78), naming the substeps."""
    stiff = P.replace(motor={"f_x_hz": 9000.0, "f_y_hz": 9200.0})
    ctrl = pd.SpeedController.from_params(stiff, 35.0)
    with pytest.raises(PadDesignError, match=r"use substeps ≥ 8") as info:
        pd.simulate(pd.PadModel(stiff), pd.VectorDrive(ctrl, 17.0), 0.01, substeps=1)
    assert "9200 Hz bender mode" in str(info.value)
    # the preset at one substep (ω·h = 1.16) runs, and with its defaults of course
    run = pd.simulate(pd.PadModel(P), pd.VectorDrive(ctrl, 17.0), 0.01, substeps=1)
    assert np.isfinite(run.final_state).all()
