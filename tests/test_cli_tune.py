"""`pad-design tune`: the default run, outputs, exit codes and one-line errors."""

import json
import subprocess
import sys

import pytest

from pad_design.cli.main import main


def run(capsys, *argv):
    code = main(["tune", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_default_run_prints_the_table_and_passes(capsys):
    code, out, err = run(capsys, "--bandwidth", "13Hz")
    assert code == 0 and err == ""
    for text in (
        "Ki",
        "V/rad",
        "Ki·Ts",
        "crossover 13 Hz",
        "PM(deg)",
        "GM(dB)",
        "Ms",
        "BW(Hz)",
        "settle(ms)",
        "worst point",
        "contact over one sample hold",
        "Vd_min(V)",
        "one count per sample",
        "result: PASS",
    ):
        assert text in out
    assert (
        len(
            [
                ln
                for ln in out.splitlines()
                if ln.strip().split(" ")[0] in {"0", "100", "200", "300", "400", "500"}
            ]
        )
        == 12  # the loop table and the contact table
    )


def test_margins_not_met_exit_1_names_which_and_where(capsys):
    from pad_design.params import preset
    from pad_design.tuning import tune

    pm_deg = tune(preset(), 13.0).points[0].margins.pm_deg  # the API's figure
    assert 60 < pm_deg < 89  # the request below must fail, and only on PM
    code, out, _ = run(capsys, "--bandwidth", "13Hz", "--phase-margin", "89deg")
    assert code == 1
    assert "result: FAIL" in out
    assert f"PM {pm_deg:.1f}° < 89° at 0 Hz electric (gain crossover 13 Hz)" in out


def test_slower_sampling_fails_on_contact_naming_speed_and_vd(capsys):
    """At 2 kHz the hold is twice as long: the same V_d no longer keeps contact above 100 Hz."""
    code, out, _ = run(capsys, "--bandwidth", "13Hz", "--fs", "2kHz")
    assert code == 1
    lines = [ln for ln in out.splitlines() if ln.strip().startswith("- contact:")]
    assert lines and all("needs V_d ≥" in ln for ln in lines)
    assert any("at 500 Hz electric" in ln for ln in lines)
    assert not any("at 0 Hz electric" in ln or "at 100 Hz electric" in ln for ln in lines)


def test_json_and_quiet_and_options(capsys, tmp_path):
    path = tmp_path / "tune.json"
    code, out, _ = run(
        capsys,
        "--bandwidth",
        "8Hz",
        "--controller",
        "pi",
        "--fs",
        "4kHz",
        "--speeds",
        "0,250,500Hz",
        "--json",
        str(path),
        "--quiet",
    )
    assert code == 0 and out == ""
    data = json.loads(path.read_text())
    assert data["controller"]["kind"] == "pi"
    assert [p["speed_electric_hz"] for p in data["points"]] == [0.0, 250.0, 500.0]
    assert data["crossover_hz"] == pytest.approx(8.0, rel=0.01)
    assert data["command_line"].startswith("pad-design tune ")  # the argv main() was given
    assert data["command_line"].endswith(f"--json {path} --quiet")


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["--bandwidth", "0Hz"], "largest feasible bandwidth is 400 Hz"),
        (["--bandwidth=-5Hz"], "largest feasible bandwidth is 400 Hz"),
        (["--bandwidth", "401Hz"], "largest feasible bandwidth is 400 Hz"),
        (["--bandwidth", "13Hz", "--fs", "8kHz"], None),  # 13 Hz ≤ 800 Hz: fine
        (["--bandwidth", "150Hz", "--fs", "1kHz"], "largest feasible bandwidth is 100 Hz"),
        (["--bandwidth", "13furlong"], "not a frequency unit"),
        (["--bandwidth", "13"], "has no unit"),
        (["--bandwidth", "13Hz", "--speeds", "0,x"], "--speeds"),
        (["--bandwidth", "13Hz", "--gain-margin", "abc"], "--gain-margin"),
        (["--bandwidth", "13Hz", "--contact-margin", "1V"], "--contact-margin"),
        (["--bandwidth", "13Hz", "--contact-margin", "-1mN"], "--contact-margin"),
        (["--bandwidth", "13Hz", "--params", "/nonexistent/p.toml"], "does not exist"),
    ],
)
def test_bad_input_exit_2_one_line(capsys, argv, fragment):
    code, _, err = run(capsys, *argv)
    if fragment is None:
        assert code == 0
        return
    assert code == 2
    assert fragment in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_params_file_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[motor]\nf_x_hz = { value = -5, unit = "Hz" }\n')
    code, _, err = run(capsys, "--bandwidth", "13Hz", "--params", str(bad))
    assert code == 2 and "motor.f_x_hz" in err and len(err.strip().splitlines()) == 1
    bad.write_text("this is = not [toml")
    code, _, err = run(capsys, "--bandwidth", "13Hz", "--params", str(bad))
    assert code == 2 and "not valid TOML" in err


def test_entry_point_without_traceback_and_without_matplotlib():
    probe = (
        "import sys; from pad_design.cli.main import main; "
        "rc = main(['tune', '--bandwidth', '13Hz', '--quiet']); "
        "print(rc, 'matplotlib' in sys.modules, 'sympy' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["0", "False", "False"]
    bad = subprocess.run(
        [sys.executable, "-m", "pad_design.cli.main", "tune", "--bandwidth", "1e9Hz"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--bandwidth", "-13Hz"], "must be > 0"),  # read as a value, not as an option
        (["--bandwidth", "13Hz", "--phase-margin", "200deg"], "must be in (0°, 180°)"),
        (["--bandwidth", "13Hz", "--speeds", "1e9Hz"], "at most f_s/2"),
        (["--bandwidth", "13Hz", "--fs", "1e12Hz"], "drive.sample_rate_hz"),
        (["--bandwidth", "13Hz", "--max-sensitivity", "0.5"], "must be finite and > 1"),
    ],
)
def test_out_of_range_requests_exit_2(capsys, argv, fragment):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_bad_output_path_is_refused_before_any_output_is_written(capsys, tmp_path):
    json_path = tmp_path / "result.json"
    code, _, err = run(
        capsys,
        "--bandwidth",
        "13Hz",
        "--json",
        str(json_path),
        "--header",
        str(tmp_path / "missing" / "pad_gains.h"),
    )
    assert code == 2 and "does not exist" in err
    assert not json_path.exists()
