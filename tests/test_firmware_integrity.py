"""Firmware output an engineer would flash: verified gains only, accurate Q formats,
a CRC of the numbers the target can check, safe comments, a macro prefix per axis.

Each C claim is compiled with gcc and run (or refused by the compiler, as promised).
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path

import pytest
from firmware_support import C_FLAGS, FIRMWARE, GCC, controllers, header_inputs, run

from pad_design.cli.main import main
from pad_design.errors import InputError
from pad_design.firmware.header import constants_crc32, render_header
from pad_design.params import preset
from pad_design.qformat import LOOP_CONSTANTS, quantised_constants

P = preset()
CTL = controllers(P)["default"]
#: a design that fails its criteria: a phase margin of 89° cannot be met
FAILING = ["tune", "--bandwidth", "13Hz", "--speeds", "0,100Hz", "--phase-margin", "89deg"]


def _compile(directory: Path, source: str, *defs: str, run_it: bool = False):
    (directory / "unit.c").write_text(source)
    exe = directory / "unit"
    res = run([GCC, *C_FLAGS, *FIRMWARE, *defs, "-I.", "-o", str(exe), "unit.c"], directory)
    if res.returncode or not run_it:
        return res
    return run([str(exe)], directory)


# ---------------------------------------------------------------- 1. only verified gains
def test_a_failing_design_writes_no_header_and_says_why(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main([*FAILING, "--header", "g.h", "--json", "r.json"])
    out, err = capsys.readouterr()
    assert code == 1 and "result: FAIL" in out and "PM" in out
    assert err.count("\n") == 1 and "no output written" in err and "--allow-unverified" in err
    assert list(tmp_path.iterdir()) == []


def test_an_unverified_header_refuses_to_build_unless_the_firmware_allows_it(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert main([*FAILING, "--header", "pad_gains.h", "--allow-unverified", "--quiet"]) == 1
    text = Path("pad_gains.h").read_text()
    assert "#define PAD_GAINS_VERIFIED 0" in text and "FAIL over" in text
    src = '#include "pad_gains.h"\nint main(void) { return PAD_GAINS_VERIFIED; }\n'
    refused = _compile(tmp_path, src)
    assert refused.returncode != 0 and "FAILED verification" in refused.stderr
    allowed = _compile(tmp_path, src, "-DPAD_ALLOW_UNVERIFIED_GAINS", run_it=True)
    assert allowed.returncode == 0  # main returns PAD_GAINS_VERIFIED = 0


def test_a_verified_header_says_so_and_builds(tmp_path):
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(CTL, P)))
    res = _compile(
        tmp_path,
        '#include "pad_gains.h"\nint main(void) { return PAD_GAINS_VERIFIED; }\n',
        run_it=True,
    )
    assert res.returncode == 1  # PAD_GAINS_VERIFIED 1


def test_the_header_says_what_verified_means(tmp_path, capsys, monkeypatch):
    """A design verified only up to 200 Hz with PM 40° says so in its header: the grid
    and the criteria tune held are macros the firmware can check (compiled), so that
    'PAD_GAINS_VERIFIED 1' is not read as the whole speed range at the default margins."""
    monkeypatch.chdir(tmp_path)
    args = ["tune", "--bandwidth", "13Hz", "--speeds", "0,100,200Hz", "--phase-margin",
            "40deg", "--header", "pad_gains.h", "--quiet"]  # fmt: skip
    assert main(args) == 0
    text = Path("pad_gains.h").read_text()
    assert "#define PAD_GAINS_VERIFIED 1" in text
    assert "#define PAD_VERIFIED_PM_MIN_DEG 40.0f" in text
    assert (
        "#define PAD_VERIFIED_GM_MIN_DB 6.0f" in text
        and "#define PAD_VERIFIED_MS_MAX 2.0f" in text
    )
    src = (
        '#include "pad_gains.h"\n'
        "static const float grid[] = PAD_VERIFIED_GRID_HZ;\n"
        "int main(void) {\n"
        "    if (sizeof grid / sizeof grid[0] != PAD_VERIFIED_GRID_POINTS) return 1;\n"
        "    if (grid[0] != 0.0f || grid[2] != 200.0f) return 2;\n"
        "    if (PAD_VERIFIED_TOP_HZ != 200.0f) return 2;\n"
        "    return PAD_VERIFIED_GRID_POINTS == 3 ? 0 : 3;\n"
        "}\n"
    )
    res = _compile(tmp_path, src, run_it=True)
    assert res.returncode == 0, (res.returncode, res.stderr)


def test_the_api_refuses_an_unverified_header_unless_asked():
    unverified = replace(header_inputs(CTL, P), verified=False, verification="FAIL over 0-0 Hz")
    with pytest.raises(InputError, match=r"not verified.*allow_unverified"):
        render_header(unverified)
    assert "#define PAD_GAINS_VERIFIED 0" in render_header(unverified, allow_unverified=True)


def test_an_unverified_design_whose_figures_are_not_finite_still_gets_its_header(tmp_path):
    """--allow-unverified writes a header for every design tune can compute: the Fig. 8
    lever's PI never settles (settling time NaN) and may have no phase crossover; such a
    figure is a ``_NOT_FINITE`` flag, not a crash, and the header builds only with the
    opt-in define, as any unverified one."""
    inputs = replace(header_inputs(CTL, P), verified=False, verification="FAIL over 0-0 Hz",
                     settling_s=math.nan, pm_deg=math.inf)  # fmt: skip
    with pytest.raises(InputError, match="not verified"):
        render_header(inputs)
    text = render_header(inputs, allow_unverified=True)
    assert "#define PAD_SETTLING_TIME_S_NOT_FINITE 1" in text
    assert "#define PAD_PHASE_MARGIN_DEG_NOT_FINITE 1" in text
    values = [ln.split()[2] for ln in text.splitlines() if ln.startswith("#define ")
              and len(ln.split()) > 2]  # fmt: skip
    assert not any("nan" in v or "inf" in v for v in values)
    (tmp_path / "pad_gains.h").write_text(text)
    src = '#include "pad_gains.h"\nint main(void) { return PAD_SETTLING_TIME_S_NOT_FINITE; }\n'
    assert _compile(tmp_path, src).returncode != 0
    assert _compile(tmp_path, src, "-DPAD_ALLOW_UNVERIFIED_GAINS", run_it=True).returncode == 1


# --------------------------------------------------- 5. accurate, not only representable
def test_every_q_format_the_tool_accepts_meets_the_error_bound():
    accepted = []
    for q_bits in range(1, 31):
        try:
            qvals = quantised_constants(CTL, q_bits)
        except InputError as exc:
            assert re.search(r"PAD_\w+ = ", str(exc)), str(exc)  # names the constant
            continue
        accepted.append(q_bits)
        for qv in qvals.values():
            assert abs(qv.rel_error) <= 1e-3, (q_bits, qv.name, qv.rel_error)
    assert 24 in accepted and 12 not in accepted and 16 not in accepted
    # Q16's angle scale is 2.9 % off: refused, naming it and the format that would do
    with pytest.raises(InputError, match=r"PAD_ANGLE_SCALE_RAD_PER_COUNT .* Q16.*q22"):
        quantised_constants(CTL, 16)
    # a looser bound admits it, as --max-quantisation-error does
    assert quantised_constants(CTL, 16, max_rel_error=0.05)["angle_scale"].integer > 0


def test_q_constants_are_rounded_from_the_design_values_not_their_float32_images():
    q = quantised_constants(CTL, 24)
    design = CTL.design_constants
    for key in LOOP_CONSTANTS:
        want = design[key]
        if key == "ref_max":  # "no clamp" (float32's largest) is the largest Q value
            want = min(want, (2**31 - 1) * 2.0**-24)
        assert q[key].integer == round(want * 2**24), key
    assert q["pi"].integer == round(math.pi * 2**24)  # not float32(π)·2^24, one LSB more


def test_the_cli_refuses_an_inaccurate_format_before_writing(tmp_path, capsys):
    header = tmp_path / "g.h"
    code = main(["tune", "--bandwidth", "13Hz", "--header", str(header), "--format", "q16"])
    err = capsys.readouterr().err
    assert code == 2 and "off by" in err and "--max-quantisation-error" in err
    assert not header.exists()
    argv = [
        "tune",
        "--bandwidth",
        "13Hz",
        "--header",
        str(header),
        "--format",
        "q16",
        "--max-quantisation-error",
        "0.05",
        "--quiet",
    ]
    assert main(argv) == 0 and "#define PAD_GAINS_Q_BITS 16L" in header.read_text()


# --------------------------------------------------------------- 6. integrity, integration
CRC_C = r"""
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include "pad_gains.h"
static uint32_t crc32(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
}
int main(void)
{
    static const float f[] = PAD_GAINS_F32_CONSTANTS;
    int ok = crc32((const unsigned char *)f, sizeof f) == PAD_GAINS_F32_CONSTANTS_CRC32;
#ifdef PAD_GAINS_Q_CONSTANTS
    static const int32_t q[] = PAD_GAINS_Q_CONSTANTS;
    ok = ok && crc32((const unsigned char *)q, sizeof q) == PAD_GAINS_Q_CONSTANTS_CRC32;
#endif
    printf("%s\n", ok ? "match" : "MISMATCH");
    return ok ? 0 : 1;
}
"""


@pytest.mark.parametrize("q_bits", [None, 24], ids=["float", "q24"])
def test_the_target_recomputes_the_constants_crc_from_the_macros(tmp_path, q_bits):
    text = render_header(header_inputs(CTL, P), q_bits)
    (tmp_path / "pad_gains.h").write_text(text)
    defs = ["-DPAD_FIRMWARE_Q_BITS=24"] if q_bits else []
    res = _compile(tmp_path, CRC_C, *defs, run_it=True)
    assert res.returncode == 0 and res.stdout.strip() == "match", res.stdout + res.stderr


def test_the_constants_crc_follows_the_numbers_not_the_file():
    base = render_header(header_inputs(CTL, P))
    crc = re.search(r"PAD_GAINS_F32_CONSTANTS_CRC32 (0x[0-9A-F]+)UL", base).group(1)
    assert int(crc, 16) == constants_crc32([CTL.constants[k] for k in LOOP_CONSTANTS])
    other_command = render_header(replace(header_inputs(CTL, P), command="pad-design tune -x"))
    assert f"PAD_GAINS_F32_CONSTANTS_CRC32 {crc}UL" in other_command  # same numbers
    assert other_command != base  # a different file (and file CRC)
    retuned = replace(CTL, ki_v_per_rad=CTL.ki_v_per_rad * 1.01)
    assert f"CONSTANTS_CRC32 {crc}UL" not in render_header(header_inputs(retuned, P))


def test_a_comment_breaking_command_line_cannot_break_the_header(tmp_path):
    nasty = "pad-design tune --json 'a*/b.json' /* x\n#define EVIL 1 é"
    text = render_header(replace(header_inputs(CTL, P), command=nasty))
    assert "*/b.json" not in text  # the comment is not closed early
    assert not any(line.startswith("#define EVIL") for line in text.splitlines())
    assert text.isascii()
    (tmp_path / "pad_gains.h").write_text(text)
    src = '#include "pad_gains.h"\nint main(void) { return 0; }\n'
    res = _compile(tmp_path, src, run_it=True)
    assert res.returncode == 0, res.stderr


def test_two_axes_headers_with_prefixes_live_in_one_program(tmp_path, capsys):
    for prefix, name in (("PAD_", "axis0.h"), ("M1_", "axis1.h")):
        argv = ["tune", "--bandwidth", "13Hz", "--header", str(tmp_path / name), "--quiet"]
        assert main([*argv, "--prefix", prefix]) == 0
    axis1 = (tmp_path / "axis1.h").read_text()
    assert "#ifndef M1_GAINS_H" in axis1 and "#define M1_KI_TS_V_S_PER_RAD" in axis1
    assert "PAD_FIRMWARE_LOOP_HZ" in axis1  # the firmware's own macro keeps its name
    assert re.search(r"\bPAD_(?!FIRMWARE_|ALLOW_UNVERIFIED)", axis1) is None
    src = (
        '#include "axis0.h"\n#include "axis1.h"\n'
        "int main(void) { return (PAD_KI_TS_V_S_PER_RAD == M1_KI_TS_V_S_PER_RAD) ? 0 : 1; }\n"
    )
    assert _compile(tmp_path, src, run_it=True).returncode == 0
    # the file CRC of the prefixed header is computed over its own text
    from pad_design.firmware.header import crc32_of_header

    crc = int(re.search(r"#define M1_GAINS_CRC32 0x([0-9A-F]+)UL", axis1).group(1), 16)
    assert crc == crc32_of_header(axis1, "M1_")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--prefix", "m1_"], "C macro prefix"),
        (["--prefix", "M1"], "ending in '_'"),
        (["--prefix", "PAD_FIRMWARE_"], "collides"),
        (["--prefix", "M1_", "--reference-c", "src"], "reads the PAD_ macros"),
        (["--max-quantisation-error", "2"], "must be in (0, 1)"),
    ],
)
def test_bad_firmware_options_are_refused_in_one_line(extra, needle, tmp_path, capsys):
    argv = ["tune", "--bandwidth", "13Hz", "--header", str(tmp_path / "g.h"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err
    assert not (tmp_path / "g.h").exists()


def test_the_accepted_q_formats_of_the_preset_are_the_documented_q22_to_q25():
    """docs/firmware.md: "Q22–Q25 pass" with the default tuning."""
    from pad_design.tuning import tune

    ctl = tune(P, 13.0, speeds_hz=(0.0,)).controller
    ok = []
    for q_bits in range(1, 31):
        try:
            quantised_constants(ctl, q_bits)
        except InputError:
            continue
        ok.append(q_bits)
    assert ok == [22, 23, 24, 25]
