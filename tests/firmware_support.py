"""Shared by the firmware tests: compilers and flags, input sequences, and the C harness.

``tests/c/harness.c`` runs the float controller, or the fixed-point one when compiled
with ``-DPAD_HARNESS_Q``; :func:`c_outputs` and :func:`python_outputs` drive the C and
the Python step with the same sequences, for either number format.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

from pad_design.controller import SpeedController
from pad_design.firmware.header import HeaderInputs

HARNESS_C = Path(__file__).parent / "c" / "harness.c"
GCC = shutil.which("gcc")
GXX = shutil.which("g++")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CXX_FLAGS = ["-std=c++11", "-Wall", "-Wextra", "-Werror"]
RATE = "-DPAD_FIRMWARE_LOOP_HZ=4000"
#: the firmware settings the header checks, for the preset (as a firmware defines them)
FIRMWARE = [
    RATE,
    "-DPAD_FIRMWARE_ENCODER_CPR=40000",
    "-DPAD_FIRMWARE_COUNTER_BITS=32",
    "-DPAD_FIRMWARE_DELAY_SAMPLES=1",
]


def header_inputs(controller: SpeedController, params) -> HeaderInputs:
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
        verified=True,
    )


def run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120)


def controllers(params):
    """The default integral controller, a PI with channel limits at V_d = 50 V (Fig. 7), and
    the default with a V_d schedule (designed up to 500 Hz electric)."""
    default = SpeedController.from_params(params, ki_v_per_rad=35.0)
    fig7 = SpeedController.from_params(
        params.replace(drive={"limit_strategy": "channel", "angle_compensation": False}),
        ki_v_per_rad=60.0,
        kp_v_s_per_rad=0.4,
        vd_v=50.0,
    )
    from dataclasses import replace

    from pad_design.vd_schedule import design_vd_schedule

    schedule = replace(default, vd_schedule=design_vd_schedule(params, default, 500.0))
    return {"default": default, "fig7": fig7, "schedule": schedule}


def sequences(rng: np.random.Generator, n_seq: int, n_steps: int):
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
    # stuck stretches: no count for 40-400 samples (the stuck-encoder check)
    for row in rng.choice(n_seq, n_seq // 2, replace=False):
        at = int(rng.integers(0, n_steps))
        delta[row, at : at + int(rng.integers(40, 400))] = 0
    counts = starts[:, None] + np.cumsum(delta, axis=1)
    omega_ref = np.take_along_axis(ref, seg, 1).astype(np.float32)
    bad = rng.random(omega_ref.shape) < 1e-3  # non-finite references
    omega_ref[bad] = rng.choice(np.array([np.nan, np.inf, -np.inf], np.float32), int(bad.sum()))
    integ0 = rng.uniform(-40, 40, n_seq).astype(np.float32)
    return starts, integ0, counts, omega_ref


#: the harness (and the tests that mirror it) clear every fault this often (steps)
CLEAR_EVERY = 251


def python_outputs(controller, state, counts, omega_ref, dtype) -> np.ndarray:
    """(V_x, V_y, V_q) per sequence and step from ``controller.step`` (float or fixed point),
    the faults cleared every :data:`CLEAR_EVERY` steps as the harness does."""
    out = np.empty((counts.shape[0], counts.shape[1], 3), dtype)
    for n in range(counts.shape[1]):
        v_x, v_y, v_q = controller.step(state, counts[:, n], omega_ref[:, n])
        out[:, n, 0], out[:, n, 1], out[:, n, 2] = v_x, v_y, v_q
        if n % CLEAR_EVERY == CLEAR_EVERY - 1:
            state.clear_fault()
    return out


def c_outputs(exe: Path, directory: Path, starts, integ0, counts, omega_ref, value: str):
    """Run the harness on the sequences; ``value`` is "<f4" (float) or "<i4" (Q format)."""
    n_seq, n_steps = counts.shape
    parts = [np.array([n_seq, n_steps], "<u4").tobytes()]
    for i in range(n_seq):
        parts += [
            np.array([starts[i] % 2**32], "<u4").tobytes(),
            np.array([integ0[i]]).astype(value).tobytes(),
            (counts[i] % 2**32).astype("<u4").tobytes(),  # the 32-bit counter register
            np.asarray(omega_ref[i]).astype(value).tobytes(),
        ]
    (directory / "in.bin").write_bytes(b"".join(parts))
    res = run([str(exe), "in.bin", "out.bin"], directory)
    assert res.returncode == 0, res.stderr
    return np.fromfile(directory / "out.bin", value).reshape(n_seq, n_steps, 3)
