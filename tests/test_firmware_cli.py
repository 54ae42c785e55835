"""The header options that ``pad-design tune`` takes (pad_design.cli.firmware_options)."""

from __future__ import annotations

import argparse
import json
import shlex

import pytest

from pad_design.cli.firmware_options import add_header_options, write_header_outputs
from pad_design.cli.main import main
from pad_design.errors import InputError
from pad_design.firmware.header import HeaderInputs, render_header
from pad_design.params import preset


@pytest.fixture(autouse=True)
def _no_epoch(monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)


@pytest.fixture(scope="module")
def tuned():
    from pad_design.tuning import tune

    return tune(preset(), 13.0)


def _parse(argv):
    p = argparse.ArgumentParser()
    add_header_options(p)
    return p.parse_args(argv)


def test_writes_header_json_and_reference_sources(tmp_path, tuned):
    argv = [
        "--header",
        str(tmp_path / "g.h"),
        "--header-json",
        str(tmp_path / "g.json"),
        "--reference-c",
        str(tmp_path),
    ]
    cmd = shlex.join(["pad-design", "tune", "--bandwidth", "13Hz", *argv])
    written = write_header_outputs(_parse(argv), tuned, cmd)
    assert sorted(p.rsplit("/", 1)[1] for p in written) == [
        "g.h",
        "g.json",
        "pad_controller.c",
        "pad_controller.h",
    ]
    text = (tmp_path / "g.h").read_text()
    assert text == render_header(HeaderInputs.from_tuning(tuned, cmd))
    assert f" * command:        pad-design tune --bandwidth 13Hz --header {tmp_path}/g.h" in text
    assert json.loads((tmp_path / "g.json").read_text())["command"] == cmd


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--header", "{d}/g.h", "--format", "q99"], "use float, q24 or qN"),
        (["--format", "q24"], "need --header"),
        (["--header-json", "{d}/g.json"], "need --header"),
        (["--header", "{d}/g.h", "--reference-c", "/dev/null"], "is not a directory"),
        (["--header", "{d}/g.h", "--format", "q4"], "rounds to zero in Q4"),
        (["--header", "{d}/no/such/g.h"], "does not exist"),
    ],
)
def test_bad_options_write_nothing(tmp_path, tuned, argv, message):
    args = _parse([a.format(d=tmp_path) for a in argv])
    with pytest.raises(InputError, match=message):
        write_header_outputs(args, tuned, "cmd")
    assert list(tmp_path.iterdir()) == []


def test_no_header_requested_writes_nothing(tmp_path, tuned):
    assert write_header_outputs(_parse([]), tuned, "cmd") == []
    assert list(tmp_path.iterdir()) == []


def test_pad_design_tune_writes_the_golden_default_header(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    from pad_design.cli.main import main

    argv = ["tune", "--bandwidth", "13Hz", "--header", "pad_gains.h"]
    monkeypatch.chdir(tmp_path)
    # the header records the command main() was given, not the process's sys.argv
    monkeypatch.setattr("sys.argv", ["python", "-m", "ipykernel_launcher", "-f", "k.json"])
    assert main(argv) == 0
    capsys.readouterr()
    golden = Path(__file__).parent / "golden" / "pad_gains_default.h"
    assert (tmp_path / "pad_gains.h").read_text() == golden.read_text()
    assert "ipykernel" not in golden.read_text()

    # a refused Q format: exit 2, one line, the existing header untouched
    before = (tmp_path / "pad_gains.h").read_bytes()
    assert main([*argv, "--format", "q4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rounds to zero in Q4" in err
    assert (tmp_path / "pad_gains.h").read_bytes() == before


def test_reference_c_directory_is_created(tmp_path, tuned):
    args = _parse(["--header", f"{tmp_path}/g.h", "--reference-c", f"{tmp_path}/src/fw"])
    written = write_header_outputs(args, tuned, "cmd")
    assert (tmp_path / "src" / "fw" / "pad_controller.c").is_file()
    assert str(tmp_path / "g.h") in written


def test_reference_c_is_refused_for_a_faster_output_stage(tmp_path, capsys):
    """The reference C writes once per period: a drive with 4 updates gets the header only."""
    params = tmp_path / "fast.toml"
    params.write_text('[drive]\noutput_updates = { value = 4, unit = "" }\n')
    header = tmp_path / "g.h"
    tune = ["tune", "--bandwidth", "13Hz", "--params", str(params), "--quiet"]
    code = main([*tune, "--header", str(header), "--reference-c", str(tmp_path / "src")])
    err = capsys.readouterr().err
    assert code == 2 and "output_updates = 4" in err and len(err.strip().splitlines()) == 1
    assert not header.exists() and not (tmp_path / "src").exists()  # nothing written
    code = main([*tune, "--header", str(header)])
    assert code in (0, 1) and "#define PAD_OUTPUT_UPDATES 4L" in header.read_text()
