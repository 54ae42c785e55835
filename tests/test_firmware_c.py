"""The generated header and the reference C controller, compiled and run.

The harness (tests/c/harness.c) drives the C step; the same input sequences
drive :meth:`pad_design.controller.SpeedController.step` (vectorised over the
sequences). Float32 outputs must agree bit for bit.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pad_design.controller import SpeedController
from pad_design.firmware.header import HeaderInputs, render_header
from pad_design.firmware.reference import reference_sources
from pad_design.params import preset

HARNESS_C = Path(__file__).parent / "c" / "harness.c"
GCC = shutil.which("gcc")
GXX = shutil.which("g++")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CXX_FLAGS = ["-std=c++11", "-Wall", "-Wextra", "-Werror"]
RATE = "-DPAD_FIRMWARE_LOOP_HZ=4000"

N_SEQ, N_STEPS = 50, 2000  # 100 000 steps in all


def _inputs(controller: SpeedController, params) -> HeaderInputs:
    return HeaderInputs(
        controller=controller,
        params=params,
        bandwidth_hz=13.0,
        crossover_hz=13.0,
        pm_deg=80.0,
        gm_db=16.0,
        gm_f_hz=300.0,
        ms=1.2,
        settling_s=0.03,
        command="pytest",
    )


def _write_sources(directory: Path, controller: SpeedController, params) -> None:
    (directory / "pad_gains.h").write_text(render_header(_inputs(controller, params)))
    for name, text in reference_sources().items():
        (directory / name).write_text(text)


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120)


def _compile_harness(directory: Path, extra: list[str]) -> Path:
    assert GCC is not None, "the firmware tests need gcc"
    exe = directory / ("harness" + "".join(f.strip("-=") for f in extra))
    res = _run(
        [
            GCC,
            *C_FLAGS,
            *extra,
            RATE,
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


def _controllers(params):
    """The default integral controller, and a PI with channel limits at V_d = 50 V (Fig. 7)."""
    default = SpeedController.from_params(params, ki_v_per_rad=35.0)
    fig7 = SpeedController.from_params(
        params.replace(drive={"limit_strategy": "channel", "angle_compensation": False}),
        ki_v_per_rad=60.0,
        kp_v_s_per_rad=0.4,
        vd_v=50.0,
    )
    return {"default": default, "fig7": fig7}


@pytest.fixture(scope="module", params=["default", "fig7"])
def build(request, tmp_path_factory, preset_params):
    """Sources for one controller, and the harness built with and without -ffp-contract=off."""
    ctl = _controllers(preset_params)[request.param]
    d = tmp_path_factory.mktemp(f"fw_{request.param}")
    _write_sources(d, ctl, preset_params)
    exes = {
        flags: _compile_harness(d, list(flags))
        for flags in (("-O2", "-ffp-contract=off"), ("-O2",), ("-O0", "-ffp-contract=off"))
    }
    return ctl, d, exes


def _sequences(rng: np.random.Generator, n_seq: int, n_steps: int):
    """Random references and encoder readings that saturate, recover and wrap the counter."""
    starts = np.concatenate(
        [
            2**31 - rng.integers(0, 20_000, n_seq // 4),  # true counts cross +2^31
            -(2**31) + rng.integers(0, 20_000, n_seq // 4),  # ... and go below -2^31
            rng.integers(-50_000, 50_000, n_seq // 4),
            rng.integers(-(2**31), 2**31, n_seq - 3 * (n_seq // 4)),
        ]
    ).astype(np.int64)
    # piecewise-constant speed (counts/sample) and reference (rad/s), segments of ~200 steps
    seg = rng.integers(0, 10, (n_seq, n_steps)).cumsum(axis=1) // 900
    n_seg = int(seg.max()) + 1
    speed = rng.normal(0, 12, (n_seq, n_seg))
    speed[rng.random((n_seq, n_seg)) < 0.1] *= 8  # fast: the advance clamp is hit
    ref = rng.normal(0, 10, (n_seq, n_seg))
    ref[rng.random((n_seq, n_seg)) < 0.25] *= 30  # far off: V_q saturates
    ref[rng.random((n_seq, n_seg)) < 0.05] = -0.0
    delta = np.rint(np.take_along_axis(speed, seg, 1)).astype(np.int64)
    # the rows that start near ±2^31 run towards it (at least 10 counts per sample)
    half = n_seq // 2
    toward = np.where(starts[:half] < 0, -1, 1)[:, None]
    delta[:half] = (np.abs(delta[:half]) + 10) * toward
    delta += rng.integers(-2, 3, delta.shape)
    jumps = rng.random(delta.shape) < 2e-3  # glitches, up to the int32 range
    delta[jumps] = rng.integers(-(2**31) + 1, 2**31 - 1, int(jumps.sum()))
    counts = starts[:, None] + np.cumsum(delta, axis=1)
    omega_ref = np.take_along_axis(ref, seg, 1).astype(np.float32)
    integ0 = rng.uniform(-40, 40, n_seq).astype(np.float32)
    return starts, integ0, counts, omega_ref


def _python_outputs(ctl: SpeedController, starts, integ0, counts, omega_ref):
    state = ctl.init_state(batch=len(starts), counts=starts, integrator_v=integ0)
    out = np.empty((len(starts), counts.shape[1], 3), np.float32)
    for n in range(counts.shape[1]):
        v_x, v_y, v_q = ctl.step(state, counts[:, n], omega_ref[:, n])
        out[:, n, 0], out[:, n, 1], out[:, n, 2] = v_x, v_y, v_q
    return out


def _c_outputs(exe: Path, directory: Path, starts, integ0, counts, omega_ref):
    n_seq, n_steps = counts.shape
    parts = [np.array([n_seq, n_steps], "<u4").tobytes()]
    for i in range(n_seq):
        parts += [
            np.array([starts[i] % 2**32], "<u4").tobytes(),
            np.array([integ0[i]], "<f4").tobytes(),
            (counts[i] % 2**32).astype("<u4").tobytes(),  # the 32-bit counter register
            omega_ref[i].astype("<f4").tobytes(),
        ]
    (directory / "in.bin").write_bytes(b"".join(parts))
    res = _run([str(exe), "in.bin", "out.bin"], directory)
    assert res.returncode == 0, res.stderr
    return np.fromfile(directory / "out.bin", "<f4").reshape(n_seq, n_steps, 3)


def test_c_controller_equals_python_step_bit_for_bit(build):
    ctl, d, exes = build
    rng = np.random.default_rng(20240607)
    starts, integ0, counts, omega_ref = _sequences(rng, N_SEQ, N_STEPS)
    py = _python_outputs(ctl, starts, integ0, counts, omega_ref)

    # the sequences exercise what they claim to
    lim = ctl.constants["vq_limit"]
    sat = np.abs(py[:, :, 2]) == lim
    assert 0.05 < sat.mean() < 0.8
    assert (sat[:, :-1] & ~sat[:, 1:]).sum() > 20  # leaves saturation (recovery) often
    assert (counts > 2**31).any() and (counts < -(2**31)).any() and (counts > 2**32).any()
    assert N_SEQ * N_STEPS >= 100_000
    if ctl.limit_strategy == "channel":
        assert (np.abs(py[:, :, :2]) == ctl.constants["v_limit"]).mean() > 0.01

    for flags, exe in exes.items():
        c_out = _c_outputs(exe, d, starts, integ0, counts, omega_ref)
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
    starts, integ0, counts, omega_ref = _sequences(rng, 8, 500)
    exe = exes[("-O2", "-ffp-contract=off")]
    c_out = _c_outputs(exe, d, starts, integ0, counts, omega_ref)
    py = _python_outputs(nudged, starts, integ0, counts, omega_ref)
    assert (py.view(np.uint32) != c_out.view(np.uint32)).any()


def _compile(tmp: Path, compiler: str, flags: list[str], source: str, *defs: str):
    (tmp / "unit.c").write_text(source)
    lang = ["-x", "c++"] if compiler == GXX else []
    return _run([compiler, *flags, *defs, "-I.", *lang, "-c", "unit.c", "-o", "unit.o"], tmp)


@pytest.mark.parametrize("lang", ["c99", "c++11"])
def test_header_and_controller_compile_strictly(tmp_path, preset_params, lang):
    ctl = _controllers(preset_params)["default"]
    _write_sources(tmp_path, ctl, preset_params)
    compiler, flags = (GCC, C_FLAGS) if lang == "c99" else (GXX, CXX_FLAGS)
    src = (tmp_path / "pad_controller.c").read_text()
    res = _compile(tmp_path, compiler, flags, src, RATE)
    assert res.returncode == 0, res.stderr
    # the Q header too, on its own
    (tmp_path / "pad_gains.h").write_text(render_header(_inputs(ctl, preset_params), 24))
    res = _compile(
        tmp_path,
        compiler,
        flags,
        '#include "pad_gains.h"\nlong pad_ki = PAD_KI_TS_V_S_PER_RAD_Q;\n',
        RATE,
        "-DPAD_FIRMWARE_Q_BITS=24",
    )
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize(
    ("q_bits", "defs", "message"),
    [
        (None, ["-DPAD_FIRMWARE_LOOP_HZ=8000"], "PAD_FIRMWARE_LOOP_HZ disagrees with the 4000 Hz"),
        (None, [], "define PAD_FIRMWARE_LOOP_HZ"),
        (None, [RATE, "-DPAD_FIRMWARE_Q_BITS=24"], "this header is float"),
        (
            24,
            [RATE, "-DPAD_FIRMWARE_Q_BITS=15"],
            "PAD_FIRMWARE_Q_BITS disagrees with the header's Q24",
        ),
        (24, [RATE], "this header is Q24; define PAD_FIRMWARE_Q_BITS"),
        (24, [RATE, "-DPAD_FIRMWARE_Q_BITS=24", "-DGLOBAL_Q=20"], "IQmath GLOBAL_Q disagrees"),
    ],
)
def test_error_guards_fail_the_firmware_build(tmp_path, preset_params, q_bits, defs, message):
    ctl = _controllers(preset_params)["default"]
    (tmp_path / "pad_gains.h").write_text(render_header(_inputs(ctl, preset_params), q_bits))
    src = '#include "pad_gains.h"\nfloat pad_ki = PAD_KI_TS_V_S_PER_RAD;\n'
    res = _compile(tmp_path, GCC, C_FLAGS, src, *defs)
    assert res.returncode != 0
    assert message in res.stderr
    good = [RATE] + (["-DPAD_FIRMWARE_Q_BITS=24"] if q_bits else [])
    assert _compile(tmp_path, GCC, C_FLAGS, src, *good).returncode == 0
