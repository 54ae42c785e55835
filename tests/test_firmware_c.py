"""The generated header and the reference C controller, compiled and run.

The harness (tests/c/harness.c) drives the C step; the same input sequences
drive :meth:`pad_design.controller.SpeedController.step` (vectorised over the
sequences). Float32 outputs must agree bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from firmware_support import (
    C_FLAGS,
    CXX_FLAGS,
    FIRMWARE,
    GCC,
    GXX,
    HARNESS_C,
    c_outputs,
    controllers,
    header_inputs,
    python_outputs,
    run,
    sequences,
)

from pad_design.controller import SpeedController
from pad_design.firmware.header import render_header
from pad_design.firmware.reference import reference_sources
from pad_design.params import preset

N_SEQ, N_STEPS = 50, 2000  # 100 000 steps in all


def _write_sources(directory: Path, controller: SpeedController, params) -> None:
    (directory / "pad_gains.h").write_text(render_header(header_inputs(controller, params)))
    for name, text in reference_sources().items():
        (directory / name).write_text(text)


def _compile_harness(directory: Path, extra: list[str]) -> Path:
    assert GCC is not None, "the firmware tests need gcc"
    exe = directory / ("harness" + "".join(f.strip("-=") for f in extra))
    res = run(
        [
            GCC,
            *C_FLAGS,
            *extra,
            *FIRMWARE,
            "-I.",
            "-o",
            str(exe),
            "pad_controller.c",
            str(HARNESS_C),
            "-lm",
        ],
        directory,
    )
    assert res.returncode == 0, res.stderr
    return exe


@pytest.fixture(scope="module")
def preset_params():
    return preset()


@pytest.fixture(scope="module", params=["default", "fig7", "schedule"])
def build(request, tmp_path_factory, preset_params):
    """Sources for one controller, and the harness built with and without -ffp-contract=off."""
    ctl = controllers(preset_params)[request.param]
    d = tmp_path_factory.mktemp(f"fw_{request.param}")
    _write_sources(d, ctl, preset_params)
    exes = {
        flags: _compile_harness(d, list(flags))
        for flags in (("-O2", "-ffp-contract=off"), ("-O2",), ("-O0", "-ffp-contract=off"))
    }
    return ctl, d, exes


#: contraction allowed, on a CPU with FMA: what arm-none-eabi-gcc does by default
FMA_FLAGS = ("-O2", "-march=native", "-ffp-contract=fast")


def test_with_fma_contraction_the_outputs_stay_within_a_bound(build):
    """The header says -ffp-contract=off for bit-exactness; with FMAs the step still
    agrees within a few float32 ulps of the voltages (bounded, not exact)."""
    ctl, d, _ = build
    exe = _compile_harness(d, list(FMA_FLAGS))
    asm = run(
        [GCC, *C_FLAGS, *FMA_FLAGS, *FIRMWARE, "-I.", "-S", "-o", "-", "pad_controller.c"], d
    )
    contracted = "vfmadd" in asm.stdout or "vfmsub" in asm.stdout or "vfnmadd" in asm.stdout
    rng = np.random.default_rng(99)
    starts, integ0, counts, omega_ref = sequences(rng, 20, 2000)
    py = python_outputs(
        ctl, ctl.init_state(len(starts), starts, integ0), counts, omega_ref, np.float32
    )
    c_out = c_outputs(exe, d, starts, integ0, counts, omega_ref, "<f4")
    diff = np.abs(c_out.astype(np.float64) - py.astype(np.float64))
    lim = float(ctl.constants["v_limit"])
    assert diff.max() <= 1e-4 * lim, diff.max()  # 5 mV of a 50 V limit
    if contracted:  # the compiler did fuse: then the outputs are not bit-identical
        assert (c_out.view(np.uint32) != py.view(np.uint32)).any()


def test_c_controller_equals_python_step_bit_for_bit(build):
    ctl, d, exes = build
    rng = np.random.default_rng(20240607)
    starts, integ0, counts, omega_ref = sequences(rng, N_SEQ, N_STEPS)
    py = python_outputs(
        ctl, ctl.init_state(len(starts), starts, integ0), counts, omega_ref, np.float32
    )

    # the sequences exercise what they claim to
    lim = ctl.constants["vq_limit"]
    sat = np.abs(py[:, :, 2]) == lim
    assert 0.01 < sat.mean() < 0.8  # (faults hold V_q at 0 part of the time)
    assert (sat[:, :-1] & ~sat[:, 1:]).sum() > 10  # leaves saturation (recovery) often
    assert (counts > 2**31).any() and (counts < -(2**31)).any() and (counts > 2**32).any()
    assert N_SEQ * N_STEPS >= 100_000
    if ctl.limit_strategy == "channel":
        assert (np.abs(py[:, :, :2]) == ctl.constants["v_limit"]).mean() > 0.01
    if ctl.vd_schedule is not None:  # the table is read: V_d varies, unlike the constant's
        from dataclasses import replace

        plain = replace(ctl, vd_schedule=None)
        const = python_outputs(
            plain, plain.init_state(len(starts), starts, integ0), counts, omega_ref, np.float32
        )
        moved = np.hypot(*(py[:, :, :2] - const[:, :, :2]).transpose(2, 0, 1)) > 1e-3
        # (most steps sit at |V_q|'s limit, where the table is the set-point, or after a
        # glitch latched the fault: outputs 0)
        assert moved.mean() > 0.05

    for flags, exe in exes.items():
        c_out = c_outputs(exe, d, starts, integ0, counts, omega_ref, "<f4")
        mismatch = py.view(np.uint32) != c_out.view(np.uint32)
        assert not mismatch.any(), (
            f"{flags}: {mismatch.sum()} of {mismatch.size} outputs differ, first at "
            f"{np.argwhere(mismatch)[0]}"
        )


def test_harness_detects_a_one_ulp_change(build, preset_params):
    """Honesty check: nudging Ki·Ts by one float32 ulp makes the comparison fail."""
    ctl, d, exes = build
    from dataclasses import replace

    ki_ts = ctl.constants["ki_ts"]
    nudged_ki = float(np.nextafter(ki_ts, np.float32(1.0))) / ctl.ts_s
    nudged = replace(ctl, ki_v_per_rad=nudged_ki)
    assert nudged.constants["ki_ts"] != ki_ts
    rng = np.random.default_rng(7)
    starts, integ0, counts, omega_ref = sequences(rng, 8, 500)
    exe = exes[("-O2", "-ffp-contract=off")]
    c_out = c_outputs(exe, d, starts, integ0, counts, omega_ref, "<f4")
    py = python_outputs(
        nudged, nudged.init_state(len(starts), starts, integ0), counts, omega_ref, np.float32
    )
    assert (py.view(np.uint32) != c_out.view(np.uint32)).any()


def _compile(tmp: Path, compiler: str, flags: list[str], source: str, *defs: str):
    (tmp / "unit.c").write_text(source)
    lang = ["-x", "c++"] if compiler == GXX else []
    return run([compiler, *flags, *defs, "-I.", *lang, "-c", "unit.c", "-o", "unit.o"], tmp)


@pytest.mark.parametrize("lang", ["c99", "c++11"])
def test_header_and_controller_compile_strictly(tmp_path, preset_params, lang):
    ctl = controllers(preset_params)["default"]
    _write_sources(tmp_path, ctl, preset_params)
    compiler, flags = (GCC, C_FLAGS) if lang == "c99" else (GXX, CXX_FLAGS)
    src = (tmp_path / "pad_controller.c").read_text()
    res = _compile(tmp_path, compiler, flags, src, *FIRMWARE)
    assert res.returncode == 0, res.stderr
    # the Q header too, on its own
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, preset_params), 24))
    res = _compile(
        tmp_path,
        compiler,
        flags,
        '#include "pad_gains.h"\nlong pad_ki = PAD_KI_TS_V_S_PER_RAD_Q;\n',
        *FIRMWARE,
        "-DPAD_FIRMWARE_Q_BITS=24",
    )
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(
    ("q_bits", "defs", "message"),
    [
        (None, ["-DPAD_FIRMWARE_LOOP_HZ=8000"], "PAD_FIRMWARE_LOOP_HZ disagrees with the 4000 Hz"),
        (None, [], "define PAD_FIRMWARE_LOOP_HZ"),
        (None, [*FIRMWARE, "-DPAD_FIRMWARE_Q_BITS=24"], "this header is float"),
        (
            24,
            [*FIRMWARE, "-DPAD_FIRMWARE_Q_BITS=15"],
            "PAD_FIRMWARE_Q_BITS disagrees with the header's Q24",
        ),
        (24, [*FIRMWARE], "this header is Q24; define PAD_FIRMWARE_Q_BITS"),
        (
            24,
            [*FIRMWARE, "-DPAD_FIRMWARE_Q_BITS=24", "-DGLOBAL_Q=20"],
            "IQmath GLOBAL_Q disagrees",
        ),
    ],
)
def test_error_guards_fail_the_firmware_build(tmp_path, preset_params, q_bits, defs, message):
    ctl = controllers(preset_params)["default"]
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, preset_params), q_bits))
    src = '#include "pad_gains.h"\nfloat pad_ki = PAD_KI_TS_V_S_PER_RAD;\n'
    res = _compile(tmp_path, GCC, C_FLAGS, src, *defs)
    assert res.returncode != 0
    assert message in res.stderr
    good = [*FIRMWARE] + (["-DPAD_FIRMWARE_Q_BITS=24"] if q_bits else [])
    assert _compile(tmp_path, GCC, C_FLAGS, src, *good).returncode == 0


def _without(prefix: str) -> list[str]:
    return [d for d in FIRMWARE if not d.startswith(prefix)]


_SETTING_GUARDS = [
    ("-DPAD_FIRMWARE_ENCODER_CPR", "40000", "80000", "encoder's counts per revolution",
     "PAD_FIRMWARE_ENCODER_CPR disagrees with the 40000"),
    ("-DPAD_FIRMWARE_COUNTER_BITS", "32", "16", "its counter width",
     "PAD_FIRMWARE_COUNTER_BITS disagrees with the 32"),
    ("-DPAD_FIRMWARE_DELAY_SAMPLES", "1", "2", "the samples between encoder read and output",
     "PAD_FIRMWARE_DELAY_SAMPLES disagrees with the 1"),
]  # fmt: skip


@pytest.mark.parametrize("q_bits", [None, 24])
@pytest.mark.parametrize(("define", "right", "wrong", "missing", "mismatch"), _SETTING_GUARDS)
def test_every_setting_guard_fails_the_build_missing_or_mismatched(
    tmp_path, preset_params, q_bits, define, right, wrong, missing, mismatch
):
    """Each firmware setting the gains were verified for (encoder CPR, counter width,
    delay), float and Q24 alike: left undefined, the build stops naming it; defined to
    another value, it stops saying it disagrees; the verified value builds."""
    ctl = controllers(preset_params)["default"]
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, preset_params), q_bits))
    src = '#include "pad_gains.h"\nint pad_unit = 1;\n'
    q = ["-DPAD_FIRMWARE_Q_BITS=24"] if q_bits else []
    assert f"{define}={right}" in FIRMWARE
    res = _compile(tmp_path, GCC, C_FLAGS, src, *_without(define), *q)
    assert res.returncode != 0 and f"define {define[2:]}" in res.stderr and missing in res.stderr
    res = _compile(tmp_path, GCC, C_FLAGS, src, *_without(define), f"{define}={wrong}", *q)
    assert res.returncode != 0 and mismatch in res.stderr
    assert _compile(tmp_path, GCC, C_FLAGS, src, *FIRMWARE, *q).returncode == 0


def test_the_vd_schedule_guard_and_the_q_controller_on_a_float_header(tmp_path, preset_params):
    """A firmware built for a V_d schedule against a header without one (and the reverse)
    stops; the fixed-point controller refuses a float header."""
    ctls = controllers(preset_params)
    src = '#include "pad_gains.h"\nint pad_unit = 1;\n'
    for name, has in (("default", 0), ("schedule", 1)):
        header = render_header(header_inputs(ctls[name], preset_params))
        (tmp_path / "pad_gains.h").write_text(header)
        assert f"#define PAD_VD_SCHEDULE {has}" in header
        res = _compile(tmp_path, GCC, C_FLAGS, src, *FIRMWARE,
                       f"-DPAD_FIRMWARE_VD_SCHEDULE={1 - has}")  # fmt: skip
        assert res.returncode != 0 and "PAD_FIRMWARE_VD_SCHEDULE disagrees" in res.stderr
        ok = _compile(tmp_path, GCC, C_FLAGS, src, *FIRMWARE, f"-DPAD_FIRMWARE_VD_SCHEDULE={has}")
        assert ok.returncode == 0, ok.stderr
    (tmp_path / "pad_gains.h").write_text(
        render_header(header_inputs(ctls["default"], preset_params))
    )
    sources = reference_sources(24)
    (tmp_path / "pad_controller_q.h").write_text(sources["pad_controller_q.h"])
    res = _compile(tmp_path, GCC, C_FLAGS, sources["pad_controller_q.c"], *FIRMWARE)
    assert res.returncode != 0 and "needs a fixed-point pad_gains.h" in res.stderr
