"""The firmware gain header: content, determinism, provenance, fixed point, refusals."""

from __future__ import annotations

import json
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pad_design import __version__
from pad_design.controller import SpeedController
from pad_design.errors import InputError
from pad_design.firmware.header import (
    HeaderInputs,
    crc32_of_header,
    format_f32,
    header_json,
    render_header,
    write_header,
)
from pad_design.params import preset
from pad_design.qformat import parse_format, quantise

GOLDEN = Path(__file__).parent / "golden" / "pad_gains_default.h"
COMMAND = "pad-design tune --bandwidth 13Hz --header pad_gains.h"
DEFINE = re.compile(r"^#define (\w+) (.+)$", re.MULTILINE)


@pytest.fixture(autouse=True)
def _no_epoch(monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)


def _inputs(params=None, ki=35.0, **kw) -> HeaderInputs:
    params = params or preset()
    ctl = SpeedController.from_params(params, ki_v_per_rad=ki)
    values = dict(
        bandwidth_hz=13.0,
        crossover_hz=12.7,
        pm_deg=84.3,
        gm_db=15.9,
        gm_f_hz=287.0,
        ms=1.17,
        settling_s=0.031,
        command=COMMAND,
        verified=True,
    )
    values.update(kw)
    return HeaderInputs(controller=ctl, params=params, **values)


def _defines(text: str) -> dict[str, str]:
    return dict(DEFINE.findall(text))


def _c_float(literal: str) -> np.float32:
    body = literal.strip("()")
    assert body.endswith("f"), literal
    return np.float32(body[:-1])


@pytest.fixture(scope="module")
def tuned():
    from pad_design.tuning import tune

    return tune(preset(), 13.0, command_line=COMMAND)


def test_golden_default_header(tuned):
    """The header `pad-design tune --bandwidth 13Hz --header pad_gains.h` writes."""
    text = render_header(HeaderInputs.from_tuning(tuned, COMMAND))
    if os.environ.get("PAD_UPDATE_GOLDEN"):
        GOLDEN.write_text(text)
    assert text == GOLDEN.read_text(), "header changed; PAD_UPDATE_GOLDEN=1 to accept"


def test_same_inputs_give_identical_bytes(tmp_path):
    a, b = tmp_path / "a.h", tmp_path / "b.h"
    write_header(a, _inputs())
    write_header(b, _inputs())
    assert a.read_bytes() == b.read_bytes()
    assert "generated:" not in a.read_text()


def test_source_date_epoch_adds_a_time_and_changes_the_crc(monkeypatch):
    plain = render_header(_inputs())
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    stamped = render_header(_inputs())
    assert "generated:      2023-11-14T22:13:20Z (SOURCE_DATE_EPOCH)" in stamped
    assert _defines(plain)["PAD_GAINS_CRC32"] != _defines(stamped)["PAD_GAINS_CRC32"]
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    with pytest.raises(InputError, match="SOURCE_DATE_EPOCH"):
        render_header(_inputs())


def test_a_changed_parameter_changes_the_hash():
    p = preset()
    base = _defines(render_header(_inputs(p)))
    changed = _defines(render_header(_inputs(p.replace(load={"inertia_kgm2": 1e-7}))))
    assert base["PAD_GAINS_PARAMS_SHA256"] != changed["PAD_GAINS_PARAMS_SHA256"]
    assert base["PAD_GAINS_PARAMS_SHA256"] == f'"{p.sha256()}"'
    assert base["PAD_GAINS_CRC32"] != changed["PAD_GAINS_CRC32"]


def test_crc_is_the_crc_of_the_rest_of_the_file():
    text = render_header(_inputs())
    crc = int(_defines(text)["PAD_GAINS_CRC32"].rstrip("UL"), 16)
    assert crc == crc32_of_header(text)
    tampered = text.replace("#define PAD_VD_V 10.0f", "#define PAD_VD_V 11.0f")
    assert tampered != text and crc32_of_header(tampered) != crc


def test_every_define_has_a_doc_comment_and_the_file_is_ascii():
    for q_bits in (None, 24):
        text = render_header(_inputs(), q_bits)
        text.encode("ascii")
        lines = text.splitlines()
        assert lines[0] == "#ifndef PAD_GAINS_H" and lines[1] == "#define PAD_GAINS_H"
        assert lines[-1] == "#endif /* PAD_GAINS_H */"
        assert "GENERATED FILE - DO NOT EDIT" in text
        for i, line in enumerate(lines[2:], start=2):
            if line.startswith("#define "):
                assert lines[i - 1].startswith("/** ") and lines[i - 1].endswith(" */"), line


def test_header_carries_the_loop_constants_of_the_step():
    inputs = _inputs()
    d = _defines(render_header(inputs))
    consts = inputs.controller.constants
    names = {
        "ki_ts": "PAD_KI_TS_V_S_PER_RAD",
        "kp": "PAD_KP_V_S_PER_RAD",
        "vd": "PAD_VD_V",
        "vq_limit": "PAD_VQ_LIMIT_V",
        "v_limit": "PAD_V_LIMIT_V",
        "speed_scale": "PAD_SPEED_SCALE_RAD_S_PER_COUNT",
        "angle_scale": "PAD_ANGLE_SCALE_RAD_PER_COUNT",
        "advance_s": "PAD_ANGLE_ADVANCE_S",
        "angle_offset": "PAD_ANGLE_OFFSET_RAD",
        "hold_v": "PAD_FAULT_HOLD_V",
        "ref_max": "PAD_OMEGA_REF_MAX_RAD_S",
        "stuck_vq": "PAD_STUCK_VQ_V",
        "stuck_ref_min": "PAD_STUCK_REF_MIN_RAD_S",
    }
    assert set(names) == set(consts)  # every constant of the step is in the header
    for key, name in names.items():
        assert _c_float(d[name]).view(np.uint32) == consts[key].view(np.uint32), name
    # independent closed forms of the preset: 4 kHz, k = 178, 40 000 counts/rev, circle limit
    assert _c_float(d["PAD_FS_HZ"]) == 4000.0
    assert _c_float(d["PAD_KP_V_S_PER_RAD"]) == 0.0  # integral-only, stated explicitly
    assert np.isclose(_c_float(d["PAD_KI_TS_V_S_PER_RAD"]), 35.0 / 4000.0, rtol=1e-7)
    assert d["PAD_GEAR_RATIO"] == "178L" and d["PAD_ENCODER_COUNTS_PER_REV"] == "40000L"
    assert np.isclose(_c_float(d["PAD_VQ_LIMIT_V"]), np.sqrt(50.0**2 - 10.0**2), rtol=1e-7)
    assert np.isclose(
        _c_float(d["PAD_SPEED_SCALE_RAD_S_PER_COUNT"]), 2 * np.pi / (40000 * 2.5e-4), rtol=1e-7
    )
    assert np.isclose(_c_float(d["PAD_ANGLE_ADVANCE_S"]), 178 * 1.5 * 2.5e-4, rtol=1e-7)
    assert np.isclose(
        _c_float(d["PAD_ANGLE_OFFSET_RAD"]), 0.5 * 178 * 2 * np.pi / 40000, rtol=1e-7
    )
    assert d["PAD_INTEGRATOR_FORM_BACKWARD_EULER"] == "1"
    assert d["PAD_GAINS_TOOL_VERSION"] == f'"{__version__}"'


def test_float_literals_round_trip_float32_exactly():
    rng = np.random.default_rng(3)
    bits = rng.integers(0, 2**32, 20_000, dtype=np.uint64).astype(np.uint32)
    values = bits.view(np.float32)
    values = values[np.isfinite(values)]
    extremes = np.array(
        [
            np.finfo(np.float32).max,
            np.finfo(np.float32).tiny,
            np.float32(1e-45),
            50.0,
            -0.5,
            0.1,
            3.14159274,
        ],
        np.float32,
    )
    for v in np.concatenate([values, extremes, -extremes]):
        text = format_f32(v)
        back = _c_float(text)
        assert back.view(np.uint32) == v.view(np.uint32), (v, text)
        assert re.fullmatch(r"\(?-?[0-9.]+(e[+-]\d+)?f\)?", text), text
    with pytest.raises(InputError):
        format_f32(float("inf"))


def test_json_sidecar_carries_the_same_numbers(tmp_path):
    inputs = _inputs()
    h, j = tmp_path / "g.h", tmp_path / "g.json"
    text = write_header(h, inputs, 24, json_path=j)
    data = json.loads(j.read_text())
    d = _defines(text)
    assert data["crc32"] == d["PAD_GAINS_CRC32"].rstrip("UL")
    assert data["params_sha256"] == d["PAD_GAINS_PARAMS_SHA256"].strip('"')
    assert data["command"] == COMMAND
    assert np.float32(data["tuning"]["phase_margin_deg"]) == _c_float(d["PAD_PHASE_MARGIN_DEG"])
    assert np.float32(data["constants_f32"]["ki_ts"]) == _c_float(d["PAD_KI_TS_V_S_PER_RAD"])
    assert data["fixed_point"]["constants"]["ki_ts"]["integer"] == int(
        d["PAD_KI_TS_V_S_PER_RAD_Q"].rstrip("L")
    )
    assert data == {**header_json(inputs, 24), "crc32": data["crc32"]}


def test_q24_header_integers_and_quantisation_error():
    inputs = _inputs()
    text = render_header(inputs, 24)
    d = _defines(text)
    assert d["PAD_GAINS_Q_BITS"] == "24L"
    ki_ts = inputs.controller.design_constants["ki_ts"]  # Q is rounded from float64
    q = int(d["PAD_KI_TS_V_S_PER_RAD_Q"].rstrip("L"))
    assert q == round(ki_ts * 2**24) and abs(q / 2**24 - ki_ts) <= 2**-25
    assert d["PAD_VD_V_Q"] == f"{10 * 2**24}L"  # 10 V is exact in Q24
    for name, value in d.items():
        if name.endswith("_Q"):
            assert re.fullmatch(r"\(?-?\d+L\)?", value), (name, value)
            assert -(2**31) <= int(value.strip("()L")) < 2**31
    rel = header_json(inputs, 24)["fixed_point"]["constants"]["ki_ts"]["rel_error"]
    assert rel == pytest.approx(q / 2**24 / ki_ts - 1, abs=1e-15) and abs(rel) < 2**-24 / ki_ts
    assert f"{rel:+.2e}" in text


def test_crossover_after_quantisation_on_the_tuned_loop(tuned):
    """A coarse Q format moves Ki*Ts; the crossover moves by 1/n of that, n the loop's slope.

    Locally |L| ∝ Ki · ω^(−n) with n = −d ln|L| / d ln ω at the crossover, read off the
    tuned loop's own frequency response (for a plain integrator and mechanical pole
    n = 1 + x²/(1 + x²), x = ω_c/ω_p; the sample hold and delay bend it a little).
    """
    from pad_design.loop import DiscreteLoop
    from pad_design.sampled_plant import sampled_plant_matrices

    # Q12..Q16 are refused by default (the angle scale is off by > 1e-3): allow them here
    inputs = replace(HeaderInputs.from_tuning(tuned, COMMAND), max_quantisation_error=1.0)
    # the format among Q12..Q16 that moves Ki*Ts by the most: a visible shift
    q_bits = max(
        range(12, 17),
        key=lambda q: abs(
            header_json(inputs, q)["fixed_point"]["constants"]["ki_ts"]["rel_error"]
        ),
    )
    fx = header_json(inputs, q_bits)["fixed_point"]
    rel_ki = fx["constants"]["ki_ts"]["rel_error"]
    rel_fc = fx["crossover_after_quantisation_hz"] / inputs.crossover_hz - 1
    ctl = tuned.controller
    loop = DiscreteLoop(sampled_plant_matrices(tuned.params, 0.0, vd_v=ctl.vd_v), ctl)
    w_c, eps = 2 * np.pi * inputs.crossover_hz, 1e-4
    mag = np.abs(loop.response(np.array([w_c * (1 - eps), w_c * (1 + eps)])))
    n = -(np.log(mag[1]) - np.log(mag[0])) / (np.log1p(eps) - np.log1p(-eps))
    assert 1.0 < n < 2.0
    assert abs(rel_ki) > 1e-3
    assert rel_fc / rel_ki == pytest.approx(1 / n, rel=2e-3)
    text = render_header(inputs, q_bits)
    assert _c_float(_defines(text)["PAD_CROSSOVER_QUANTISED_HZ"]) == np.float32(
        fx["crossover_after_quantisation_hz"]
    )


def test_crossover_after_quantisation_uses_the_loop_model():
    seen = []

    def crossover_of(ctl: SpeedController) -> float:
        seen.append(ctl.ki_v_per_rad)
        return 12.7 * ctl.ki_v_per_rad / 35.0

    inputs = replace(_inputs(), crossover_of=crossover_of, max_quantisation_error=1.0)
    d = _defines(render_header(inputs, 12))
    q = int(d["PAD_KI_TS_V_S_PER_RAD_Q"].rstrip("L"))
    assert seen and seen[0] == pytest.approx(q / 2**12 * 4000.0, rel=1e-12)
    assert _c_float(d["PAD_CROSSOVER_QUANTISED_HZ"]) == np.float32(12.7 * seen[0] / 35.0)


def test_gain_rounding_to_zero_or_overflowing_is_refused(tmp_path):
    # Ki = 0.1 V/rad: Ki*Ts = 2.5e-5 is 0.41 LSB in Q14 and rounds to 0; 0.82 LSB in Q15 -> 1
    with pytest.raises(
        InputError, match=r"PAD_KI_TS_V_S_PER_RAD = 2.5e-05 rounds to zero in Q14.*q15"
    ):
        render_header(_inputs(ki=0.1, max_quantisation_error=1.0), 14)
    loose = _inputs(ki=0.1, max_quantisation_error=1.0)
    assert "#define PAD_KI_TS_V_S_PER_RAD_Q 1L" in render_header(loose, 15)
    # 2*pi/40000 rad per count needs Q12
    with pytest.raises(InputError, match=r"PAD_ANGLE_SCALE_RAD_PER_COUNT .* rounds to zero in Q6"):
        render_header(_inputs(), 6)
    # the 49 V V_q limit does not fit Q26 (range ±32)
    with pytest.raises(InputError, match=r"PAD_VQ_LIMIT_V = 48.98\d* overflows 32 bits in Q26"):
        render_header(_inputs(), 26)
    # a refused run leaves the existing header untouched
    target = tmp_path / "pad_gains.h"
    target.write_text("old")
    with pytest.raises(InputError):
        write_header(target, _inputs(), 6, json_path=tmp_path / "pad_gains.json")
    assert target.read_text() == "old" and not (tmp_path / "pad_gains.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pad_gains.h"]


def test_quantise_rounds_to_nearest_and_checks_range():
    assert quantise("x", 0.75, 2).integer == 3
    assert quantise("x", -0.625, 2).integer == -3  # half away from zero
    assert quantise("x", 0.0, 24).integer == 0  # zero stays zero (Kp of an I controller)
    assert quantise("x", 127.99999994, 24).integer == 2**31 - 1
    with pytest.raises(InputError, match="overflows"):
        quantise("x", 128.0, 24)
    with pytest.raises(InputError, match="q5 or more"):
        quantise("x", 0.02, 4)


@pytest.mark.parametrize(
    ("text", "bits"), [("float", None), ("q24", 24), ("Q15", 15), ("q1", 1), ("q30", 30)]
)
def test_parse_format(text, bits):
    assert parse_format(text) == bits


@pytest.mark.parametrize("text", ["q0", "q31", "iq24", "double", "q", "24"])
def test_parse_format_rejects(text):
    with pytest.raises(InputError, match="use float, q24 or qN"):
        parse_format(text)
