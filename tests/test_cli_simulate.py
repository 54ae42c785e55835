"""``pad-design simulate`` and ``pad-design pullout-map``: runs, exit codes, outputs."""

import json
import shlex

import pytest

import pad_design.io
from pad_design.cli.main import main

SHORT = ["--duration", "0.3s"]  # the 0.1 s speed ramp and the loop's settling: it tracks
#: open loop at 40 V pk-pk under the paper's lever: stalls (Fig. 8), exit code 1
PULLS_OUT = [
    "simulate",
    "--mode",
    "open",
    "--voltage",
    "40Vpp",
    "--frequency",
    "100Hz",
    "--load",
    "lever:mass=30g,length=5cm",
    "--duration",
    "0.3s",
]


def test_simulate_runs_with_no_input_and_passes(capsys):
    assert main(["simulate", *SHORT]) == 0
    out = capsys.readouterr().out
    assert "verdict              PASS" in out and "teeth slipped        0" in out


def test_simulate_exit_code_1_when_it_pulls_out(capsys):
    assert main(PULLS_OUT) == 1
    out = capsys.readouterr().out
    assert "pull-out             yes" in out and "FAIL: pull-out" in out


def test_pull_out_and_tracking_are_separate_verdicts(capsys):
    """A run too short to reach the reference does not track, yet keeps synchronism."""
    assert main(["simulate", "--duration", "0.08s"]) == 1  # the 0.1 s ramp is not over
    out = capsys.readouterr().out
    assert "pull-out             no" in out and "tracking             no" in out


def test_a_short_lever_run_warns_and_the_default_passes_the_worst_angle(capsys):
    lever = ["simulate", "--load", "lever:mass=30g,length=5cm"]
    main([*lever, "--duration", "0.3s"])
    assert "never reached its worst angle" in capsys.readouterr().out
    main(lever)  # the default duration is long enough to pass it
    out = capsys.readouterr().out
    assert "never reached its worst angle" not in out
    assert float(out.splitlines()[0].rsplit(",", 1)[1].strip().rstrip("s")) > 0.5


def test_load_ramp_spares_a_shaft_still_at_rest(capsys, tmp_path):
    """A 5 mN·m brake at once throws the soft integral loop's shaft back; ramped, it does not."""
    base = ["simulate", "--load", "5mNm", "--duration", "0.4s", "--csv"]
    import csv

    speeds = {}
    for ramp in ("0s", "0.3s"):
        path = tmp_path / f"ramp_{ramp}.csv"
        main([*base, str(path), "--load-ramp", ramp])
        capsys.readouterr()
        with open(path) as fh:
            speeds[ramp] = [float(r["omega"]) for r in csv.DictReader(fh)]
    # at once the brake throws the shaft back at > 10 rad/s; over 0.3 s it hardly moves back
    assert min(speeds["0s"]) < -10.0 and min(speeds["0.3s"]) > -0.5


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["simulate", "--load", "15xyz"], "--load"),
        (["simulate", "--duration=-1s"], "--duration"),
        (["simulate", "--mode", "sideways"], "--mode"),
        (["simulate", "--vd", "80V"], "--vd"),
        (["simulate", "--load", "lever:length=5cm"], "mass"),
        (["simulate", "--plot", "/dev/null"], "is not a directory"),
        (["pullout-map", "--plot", "/no/such/dir/maps"], "does not exist"),
        (["simulate", "--csv", "/no/such/dir/out.csv", *SHORT], "does not exist"),
        (["pullout-map", "--modes", "sideways"], "--modes"),
        (["pullout-map", "--voltages", ""], "--voltages"),
        (["simulate", "--duration", "1e9s"], "GiB"),
        (["pullout-map", "--duration", "1e9s"], "GiB"),
        (["simulate", "--mode", "open", "--voltage", "1e9V"], "exceeds the amplifier limit"),
        (["simulate", "--speed", "-100rpm"], "negative"),
        (["pullout-map", "--json", "/no/such/dir/map.json"], "does not exist"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, needle):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors (choices) exit directly
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_simulate_csv_is_written(tmp_path, capsys):
    path = tmp_path / "run.csv"
    assert main(["simulate", *SHORT, "--csv", str(path)]) == 0
    lines = path.read_text().splitlines()
    assert lines[0].split(",")[:3] == ["t_s", "theta", "omega"]
    assert len(lines) == 1 + 1200  # one row per control sample of 0.3 s at 4 kHz
    assert float(lines[-1].split(",")[0]) == pytest.approx(0.3 - 0.00025)


def test_failing_write_leaves_the_existing_file_untouched(tmp_path, capsys, monkeypatch):
    path = tmp_path / "run.csv"
    path.write_text("previous content\n")

    def disk_full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pad_design.io.os, "replace", disk_full)
    assert main(["simulate", *SHORT, "--csv", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left" in err
    assert path.read_text() == "previous content\n"
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]  # no temporary left


def test_pullout_map_writes_csv_and_json(tmp_path, capsys):
    csv_path, json_path = tmp_path / "map.csv", tmp_path / "map.json"
    argv = [
        "pullout-map",
        "--voltages",
        "40Vpp,100Vpp",
        "--frequencies",
        "100Hz",
        "--duration",
        "0.3s",
        "--csv",
        str(csv_path),
        "--json",
        str(json_path),
    ]
    assert main(argv) == 1  # a point pulled out: exit 1, as simulate
    data = json.loads(json_path.read_text())
    assert data["command_line"] == shlex.join(["pad-design", *argv])
    records = data["points"]
    assert [r["voltage_peak_v"] for r in records] == [20.0, 50.0]  # 40 and 100 Vpp given
    # the lever stalls the open loop at 40 V pk-pk, not at 100 V pk-pk (Fig. 8)
    assert [r["passed"] for r in records] == [False, True]
    assert records[0]["teeth_slipped"] > 0  # it did pull out
    assert records[1]["first_slip_angle_rad"] is None
    import csv

    with csv_path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["passed"] for r in rows] == ["false", "true"]  # no Python literals
    assert rows[1]["first_slip_angle_rad"] == ""  # NaN (no slip) is an empty cell
    assert float(rows[0]["voltage_peak_v"]) == 20.0
    text = csv_path.read_text()
    assert "nan" not in text and "False" not in text


def test_pullout_map_json_to_stdout_is_clean_json(capsys):
    argv = ["pullout-map", "--voltages", "100Vpp", "--frequencies", "100Hz"]
    assert main([*argv, "--duration", "0.3s", "--json", "-"]) == 0
    data = json.loads(capsys.readouterr().out)  # nothing but the JSON on stdout
    assert data["points"][0]["passed"] is True


def test_plots_are_written_into_the_plot_directory(tmp_path, capsys):
    assert main(["simulate", *SHORT, "--plot", str(tmp_path / "sim")]) == 0
    argv = ["pullout-map", "--voltages", "100Vpp", "--frequencies", "100Hz"]
    assert main([*argv, "--duration", "0.3s", "--plot", str(tmp_path / "map")]) == 0
    for path in (
        tmp_path / "sim" / "run.png",
        tmp_path / "map" / "delta_alpha.png",
        tmp_path / "map" / "stall_map.png",
    ):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_quiet_prints_nothing_and_keeps_the_exit_code(capsys):
    assert main(["simulate", *SHORT, "--quiet"]) == 0
    argv = ["pullout-map", "--voltages", "40Vpp", "--frequencies", "100Hz", "--quiet"]
    assert main([*argv, "--duration", "0.3s"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err == ""


def test_fast_path_does_not_load_the_simulator():
    import subprocess
    import sys

    code = (
        "import sys; import pad_design; from pad_design.cli.main import build_parser; "
        "build_parser(); print(sorted(m for m in "
        "('pad_design.simulation.kernel', 'sympy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_pullout_map_reports_pull_out_tracking_and_the_lever_peak_separately(capsys):
    """One stall and one carry at 20 Hz; the default duration passes the lever's worst angle,
    in 1 s neither stalls yet and both are flagged."""
    argv = ["pullout-map", "--modes", "open", "--voltages", "40V,45V", "--frequencies", "20Hz"]
    assert main(argv) == 1  # one point pulled out
    rows = [ln.split() for ln in capsys.readouterr().out.splitlines() if ln.startswith("open")]
    assert [r[-4:] for r in rows] == [["yes", "no", "NO", "FAIL"], ["no", "yes", "yes", "PASS"]]
    assert main([*argv, "--duration", "1s"]) == 0
    captured = capsys.readouterr()
    assert "2 point(s) never brought the lever to its worst angle" in captured.err  # both, in 1 s
