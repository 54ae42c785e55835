"""The fixed-point step and its C reference: compiled, run, and compared.

* The C fixed-point controller (``pad_controller_q.c``, tests/c/harness.c with -DPAD_HARNESS_Q) and
  :meth:`pad_design.controller.FixedPointController.step` are driven by the same
  100 000-step input sequences: outputs within 1 LSB (they are mirrored
  operation for operation, so they are in fact equal).
* The fixed-point step against the float32 step it parameterises: one step
  from identical states within a quantisation error bound derived term by
  term (:func:`_float_vs_fixed_bound`), and a closed loop on the sampled plant
  whose speed responses agree within a bound from the plant's impulse response.
"""

from __future__ import annotations

import math
from dataclasses import replace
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

from pad_design.controller import FixedPointController, SpeedController, sincos_q30
from pad_design.controller.float_step import F32, SINCOS_F32_CONSTANTS
from pad_design.errors import InputError
from pad_design.firmware.header import render_header
from pad_design.firmware.reference import reference_sources
from pad_design.params import preset

N_SEQ, N_STEPS = 50, 2000  # 100 000 steps in all
U32 = 2.0**-24  # float32 unit roundoff: |fl(x) − x| ≤ U32·|x|


@pytest.fixture(scope="module")
def preset_params():
    return preset()


def _write_q_sources(directory: Path, controller: SpeedController, params, q_bits: int) -> None:
    (directory / "pad_gains.h").write_text(
        render_header(
            replace(header_inputs(controller, params), max_quantisation_error=1.0), q_bits
        )
    )
    for name, text in reference_sources(q_bits).items():
        (directory / name).write_text(text)


def _compile_q_harness(directory: Path, q_bits: int, extra: list[str]) -> Path:
    assert GCC is not None, "the firmware tests need gcc"
    exe = directory / ("harness_q" + "".join(f.strip("-=") for f in extra))
    cmd = [
        GCC,
        *C_FLAGS,
        *extra,
        *FIRMWARE,
        f"-DPAD_FIRMWARE_Q_BITS={q_bits}",
        "-I.",
        "-o",
        str(exe),
    ]
    res = run([*cmd, "-DPAD_HARNESS_Q", "pad_controller_q.c", str(HARNESS_C)], directory)
    assert res.returncode == 0, res.stderr
    return exe


CASES = {
    "default_q24": ("default", 24),
    "fig7_q24": ("fig7", 24),
    "default_q16": ("default", 16),
    "schedule_q22": ("schedule", 22),
}


@pytest.fixture(scope="module", params=list(CASES))
def build_q(request, tmp_path_factory, preset_params):
    """Q sources for one controller and format, and the harness at -O2, -O0 and with UBSan.

    The UBSan build aborts on any signed overflow or bad shift (undefined
    behaviour the C2000 compiler could exploit).
    """
    name, q_bits = CASES[request.param]
    fpc = controllers(preset_params)[name].fixed_point(q_bits, 1.0)  # bit-exactness, any Q
    d = tmp_path_factory.mktemp(f"fwq_{request.param}")
    _write_q_sources(d, fpc.controller, preset_params, q_bits)
    variants = (("-O2",), ("-O0",), ("-O1", "-fsanitize=undefined", "-fno-sanitize-recover=all"))
    exes = {flags: _compile_q_harness(d, q_bits, list(flags)) for flags in variants}
    return fpc, d, exes


def _qsequences(fpc: FixedPointController, rng: np.random.Generator, n_seq: int, n_steps: int):
    """test_firmware_c's sequences with the reference and the integrator in Q format."""
    starts, integ0, counts, omega_ref = sequences(rng, n_seq, n_steps)
    return starts, fpc.to_q(integ0), counts, fpc.to_q(omega_ref)


def _python_q_outputs(fpc: FixedPointController, starts, integ0_q, counts, omega_ref_q):
    state = fpc.init_state(batch=len(starts), counts=starts, integrator_q=integ0_q)
    return python_outputs(fpc, state, counts, omega_ref_q, np.int64)


def _c_q_outputs(exe: Path, directory: Path, starts, integ0_q, counts, omega_ref_q):
    out = c_outputs(exe, directory, starts, integ0_q, counts, omega_ref_q, "<i4")
    return out.astype(np.int64)


def test_c_fixed_point_controller_matches_python_step(build_q):
    fpc, d, exes = build_q
    rng = np.random.default_rng(20240611)
    seqs = _qsequences(fpc, rng, N_SEQ, N_STEPS)
    py = _python_q_outputs(fpc, *seqs)

    # the sequences exercise what they claim to
    counts = seqs[2]
    sat = np.abs(py[:, :, 2]) == fpc.ints["vq_limit"]
    assert 0.01 < sat.mean() < 0.8  # (faults hold V_q at 0 part of the time)
    assert (sat[:, :-1] & ~sat[:, 1:]).sum() > 10  # leaves saturation (recovery) often
    assert (counts > 2**31).any() and (counts < -(2**31)).any() and (counts > 2**32).any()
    assert N_SEQ * N_STEPS >= 100_000
    if fpc.controller.limit_strategy == "channel":
        assert (np.abs(py[:, :, :2]) == fpc.ints["v_limit"]).mean() > 0.01
    if fpc.controller.vd_schedule is not None:  # the schedule is read (V_d varies)
        from dataclasses import replace

        plain = replace(fpc.controller, vd_schedule=None).fixed_point(fpc.q_bits, 1.0)
        const = _python_q_outputs(plain, *seqs)
        assert (np.abs(py[:, :, :2] - const[:, :, :2]).max(axis=2) > 1000).mean() > 0.05

    for flags, exe in exes.items():
        c_out = _c_q_outputs(exe, d, *seqs)
        diff = np.abs(c_out - py)
        assert diff.max() <= 1, f"{flags}: max |C − Python| = {diff.max()} LSB (allowed 1)"
        # mirrored operation for operation: in fact equal (max observed difference 0 LSB)
        assert diff.max() == 0, f"{flags}: {np.count_nonzero(diff)} outputs differ by 1 LSB"


def test_harness_detects_a_one_lsb_change_of_a_gain(build_q):
    """Honesty check: Ki·Ts one LSB larger in Python makes the comparison fail by > 1 LSB."""
    fpc, d, exes = build_q
    nudged = replace(fpc, ints={**fpc.ints, "ki_ts": fpc.ints["ki_ts"] + 1})
    rng = np.random.default_rng(7)
    seqs = _qsequences(fpc, rng, 8, 500)
    c_out = _c_q_outputs(exes[("-O2",)], d, *seqs)
    assert np.array_equal(c_out, _python_q_outputs(fpc, *seqs))
    assert np.abs(c_out - _python_q_outputs(nudged, *seqs)).max() > 1


@pytest.mark.parametrize("lang", ["c99", "c++11"])
def test_fixed_point_controller_compiles_strictly(tmp_path, preset_params, lang):
    ctl = controllers(preset_params)["default"]
    _write_q_sources(tmp_path, ctl, preset_params, 24)
    compiler, flags = (GCC, C_FLAGS) if lang == "c99" else (GXX, CXX_FLAGS)
    lang_flags = ["-x", "c++"] if lang == "c++11" else []
    base = [compiler, *flags, *FIRMWARE, "-I.", *lang_flags, "-c", "pad_controller_q.c"]
    res = run([*base, "-DPAD_FIRMWARE_Q_BITS=24", "-o", "q.o"], tmp_path)
    assert res.returncode == 0, res.stderr
    # with a float header it refuses to build, naming the fix
    (tmp_path / "pad_gains.h").write_text(render_header(header_inputs(ctl, preset_params)))
    res = run([*base, "-o", "q.o"], tmp_path)
    assert res.returncode != 0 and "needs a fixed-point pad_gains.h" in res.stderr


def test_sincos_q30_is_within_its_stated_error():
    """|error| ≤ 1.3e-8: the Cephes polynomial's own error plus the Q30 roundings.

    The polynomial error is computed here in float64 from the float32
    coefficients; the roundings add at most 8·2⁻³¹ (eight rounded products of
    magnitude ≤ 1) plus the binary angle's ½·2⁻³² turn.
    """
    r = np.linspace(-math.pi / 4, math.pi / 4, 100_001)
    z = r * r
    s1, s2, s3, c1, c2, c3 = (
        float(SINCOS_F32_CONSTANTS[f"PAD_{n}"]) for n in ("S1", "S2", "S3", "C1", "C2", "C3")
    )
    poly_err = max(
        np.abs(((s3 * z + s2) * z + s1) * z * r + r - np.sin(r)).max(),
        np.abs(((c3 * z + c2) * z + c1) * z * z - 0.5 * z + 1 - np.cos(r)).max(),
    )
    bound = poly_err + 8 * 2.0**-31 + math.pi * 2.0**-32
    assert bound <= 1.3e-8
    rng = np.random.default_rng(11)
    turns = np.concatenate(
        [rng.integers(0, 2**32, 200_000), np.arange(-4, 5) * 2**29 % 2**32, [2**32 - 1]]
    )
    s, c = sincos_q30(turns)
    alpha = turns / 2.0**32 * 2 * math.pi
    assert np.abs(s / 2.0**30 - np.sin(alpha)).max() <= bound
    assert np.abs(c / 2.0**30 - np.cos(alpha)).max() <= bound
    assert s[turns == 0][0] == 0 and c[turns == 0][0] == 2**30  # exact at 0


def _float_vs_fixed_bound(ctl, fpc, integ_v, delta, omega_ref, alpha_f, alpha_exact, out_f):
    """|fixed − float| bound per sample for (V_x, V_y, V_q), from identical state and inputs.

    Terms (L = 2^−N, u = 2^−24, constants c_f32 and their Q integers differ by ≤ L/2):

    * e: exact e* = Ω_ref − delta·ss; fixed e is exact up to |delta|·L/2 (speed
      scale); float e carries u·(|Ω_meas| + |e|);
    * p = Kp·e and I + Ki·T_s·e: fixed rounding L/2 and gain quantisation L/2·|e|
      each, plus gain·δe; float u·|product| and u·|sum|; the clamps are
      1-Lipschitz, their limits differ by L/2 + u·(lim + |p|);
    * V_x = cos·V_d − sin·V_q: sin/cos differ by the float angle's error
      |α_f − α*| (measured against the exact rational angle), the float
      sincos's 2 ulp (2⁻²²) and the fixed sincos's 1.3e-8; the products add
      u·(|cos·V_d| + |sin·V_q| + |V_x|) in float and L/2 in fixed, V_d and the
      channel limit L/2 each.

    Every factor 1.01 covers the second-order terms of the float rounding.
    """
    n_lsb = fpc.lsb
    c = ctl.constants
    ki, kp, lim = float(c["ki_ts"]), float(c["kp"]), float(c["vq_limit"])
    omega_m = np.abs(delta * float(c["speed_scale"]))
    e = np.abs(omega_ref - delta * float(c["speed_scale"]))
    d_e = np.abs(delta) * n_lsb / 2 + U32 * (omega_m + e) * 1.01
    p = kp * e
    d_p = (n_lsb / 2) * (1 + e) + kp * d_e + U32 * p
    i_new = np.abs(integ_v) + ki * e
    d_i = (n_lsb / 2) * (1 + e) + ki * d_e + U32 * (ki * e + i_new)
    # clamp(x, lo, hi) is 1-Lipschitz: its error is the largest of the three errors
    d_i = np.maximum(d_i, n_lsb / 2 + U32 * (lim + p) + d_p)
    v_q = np.abs(out_f[2])
    d_vq = np.maximum(d_i + d_p + U32 * v_q, n_lsb / 2)
    d_sc = np.abs(alpha_f - alpha_exact) + 2.0**-22 + 1.3e-8
    vd = float(c["vd"])
    v_bounds = []
    for v in out_f[:2]:
        d_v = vd * d_sc + n_lsb / 2 + v_q * d_sc + d_vq + n_lsb / 2
        d_v += U32 * (vd + v_q + np.abs(v)) * 1.01
        v_bounds.append(np.maximum(d_v, n_lsb / 2))  # the channel clamp
    return np.stack([*v_bounds, d_vq])


@pytest.mark.parametrize("name", ["default", "fig7"])
def test_fixed_step_agrees_with_float_step_within_the_quantisation_bound(preset_params, name):
    ctl = controllers(preset_params)[name]
    q_bits = 24
    fpc = ctl.fixed_point(q_bits, 1.0)
    rng = np.random.default_rng(5)
    batch = 200_000
    # states and references on a grid both formats hold exactly: I a multiple of 2^-18 V
    # (float32 ulp at 32-64 V), Omega_ref of 2^-16 rad/s; |e| < 128 rad/s (no saturation)
    integ_q = rng.integers(-48 * 2**18, 48 * 2**18, batch) * 2 ** (q_bits - 18)
    omega_q = rng.integers(-60 * 2**16, 60 * 2**16, batch) * 2 ** (q_bits - 16)
    last = rng.integers(-(2**31), 2**31, batch)
    delta = rng.integers(-90, 91, batch)
    counts = last + delta
    integ_v = (integ_q / 2.0**q_bits).astype(F32)
    omega_ref = (omega_q / 2.0**q_bits).astype(F32)
    assert np.array_equal(fpc.to_q(integ_v), integ_q) and np.array_equal(
        fpc.to_q(omega_ref), omega_q
    )

    st_f = ctl.init_state(batch, counts=last, integrator_v=integ_v)
    out_f = np.array(ctl.step(st_f, counts, omega_ref), np.float64)
    st_q = fpc.init_state(batch, counts=last, integrator_q=integ_q)
    out_q = np.array(fpc.step(st_q, counts, omega_q)) * fpc.lsb

    omega_meas = delta.astype(F32) * ctl.constants["speed_scale"]
    alpha_f = ctl.electric_angle(counts, omega_meas).astype(np.float64)
    k, cpr = ctl.gear_ratio, ctl.counts_per_rev
    half = 2 * ((np.mod(counts, cpr) * k) % cpr) + k  # the middle of the count
    if ctl.angle_compensation:
        half = half + np.clip(delta * k * (2 * ctl.delay_samples + 1), -cpr, cpr)
    alpha_exact = math.pi * half / cpr
    bound = _float_vs_fixed_bound(
        ctl, fpc, integ_v.astype(np.float64), delta, omega_ref, alpha_f, alpha_exact, out_f
    )
    diff = np.abs(out_q - out_f)
    ratio = diff / bound
    assert ratio.max() <= 1.0, f"max |fixed − float| / bound = {ratio.max():.3f}"
    # the bound is not vacuous: for every output, somewhere the difference reaches 30 % of it
    assert ratio.max(axis=1).min() > 0.3
    # and the steps really differ (two different arithmetics)
    assert diff.max() > 0
    # V_q and the states: integrators equal within the same bound
    assert np.all(np.abs(st_q.integrator_q * fpc.lsb - st_f.integrator_v) <= bound[2])


def test_closed_loop_speed_responses_agree(preset_params):
    """Float and Q24 controllers on the sampled plant (pad_design.plant): the same speed.

    The plant is linear, so Ω_q − Ω_f = h ∗ (V_q,q − V_q,f) with h the sampled
    plant's impulse response v_q → Ω; hence |ΔΩ| ≤ ‖h‖₁ · max|ΔV_q|. The step
    is in position form (I = Ki·T_s·ΣΩ_ref − Ki·(2π/CPR)·counts), so ΔV_q is
    Ki·2π/CPR per count the two encoders read differently (at most one: their
    trajectories differ by far less than a count, so a flip happens only at an
    edge) plus the accumulated roundings, ≤ n·(L/2 + u·max|V_q|) per controller
    and the Ki·T_s quantisation (≤ L/2 relative to Ki·T_s) times max|V_q|.
    """
    from pad_design.sampled_plant import sampled_plant_matrices

    ctl = SpeedController.from_params(preset_params, ki_v_per_rad=36.6929359)
    fpc = ctl.fixed_point(24)
    plant = sampled_plant_matrices(preset_params, 0.0)
    n_steps, omega_step = 1000, 2.0
    cpr = ctl.counts_per_rev

    def run(fixed: bool):
        x = np.zeros(plant.a.shape[0])
        st = fpc.init_state(1) if fixed else ctl.init_state(1)
        omega, counts_seen, v_q_seen, theta = (np.empty(n_steps) for _ in range(4))
        for n in range(n_steps):
            counts = np.array([math.floor(plant.c[2] @ x * cpr / (2 * math.pi))])
            ref = omega_step if n >= 20 else 0.0
            if fixed:
                v_q = fpc.step(st, counts, fpc.to_q([ref]))[2][0] * fpc.lsb
            else:
                v_q = float(ctl.step(st, counts, np.array([ref], F32))[2][0])
            x = plant.a @ x + plant.b @ np.array([0.0, v_q, 0.0])  # V_d at its set-point
            omega[n], counts_seen[n], v_q_seen[n] = plant.c[1] @ x, counts[0], v_q
            theta[n] = plant.c[2] @ x
        return omega, counts_seen, v_q_seen, theta

    om_f, cnt_f, vq_f, th_f = run(fixed=False)
    om_q, cnt_q, vq_q, th_q = run(fixed=True)

    # the loop works: the mean speed over the last 500 steps is the reference (a position
    # loop on counts follows the integrated reference to within a count)
    ts = ctl.ts_s
    for th in (th_f, th_q):
        assert (th[-1] - th[-501]) / (500 * ts) == pytest.approx(omega_step, rel=0.01)
    assert np.abs(vq_f).max() < ctl.vq_limit_v  # linear: V_q never saturates

    x, h = plant.b[:, 1].copy(), []
    for _ in range(3 * n_steps):
        h.append(plant.c[1] @ x)
        x = plant.a @ x
    h_l1 = float(np.abs(h).sum())
    assert abs(h[-1]) < 1e-12 * h_l1  # the impulse response has died out: ‖h‖₁ is complete
    assert np.abs(cnt_q - cnt_f).max() <= 1
    v_max = np.abs(vq_f).max()
    dv_bound = (
        ctl.ki_v_per_rad * 2 * math.pi / cpr
        + n_steps * (fpc.lsb / 2 + 4 * U32 * v_max)
        + (fpc.lsb / 2) / float(ctl.constants["ki_ts"]) * v_max
    )
    assert np.abs(vq_q - vq_f).max() <= dv_bound
    tol = h_l1 * dv_bound  # 0.04 rad/s here, 2 % of the step
    assert np.abs(om_q - om_f).max() <= tol
    assert tol < 0.03 * omega_step


def test_fixed_point_refuses_unrepresentable_setups(preset_params):
    ctl = controllers(preset_params)["default"]
    with pytest.raises(InputError, match="rounds to zero in Q6"):
        ctl.fixed_point(6)
    with pytest.raises(InputError, match="overflows 32 bits in Q26"):
        ctl.fixed_point(26)
    with pytest.raises(InputError, match="CPR < 2"):
        replace(ctl, counts_per_rev=2**30, gear_ratio=1).fixed_point(24)
    # rounded from the float64 design value, not from its float32 image
    assert ctl.fixed_point(24).ints["ki_ts"] == round(ctl.design_constants["ki_ts"] * 2**24)


def test_tune_writes_the_fixed_point_reference(tmp_path, monkeypatch):
    from pad_design.cli.main import main

    monkeypatch.chdir(tmp_path)
    argv = ["tune", "--bandwidth", "13Hz", "--header", "g.h", "--format", "q24"]
    assert main([*argv, "--reference-c", ".", "--quiet"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["g.h", "pad_controller_q.c", "pad_controller_q.h"]
    assert (tmp_path / "pad_controller_q.c").read_text() == reference_sources(24)[
        "pad_controller_q.c"
    ]
    assert "#define PAD_GAINS_Q_BITS 24L" in (tmp_path / "g.h").read_text()


def test_the_fixed_point_schedule_is_the_float_one_within_its_rounding(preset_params):
    """vd_schedule_q against the float32 vd_schedule_f32 at random (Δcounts, V_q): within one
    LSB per rounding (three) plus the table's half-LSB quantisation, in Q22 and Q16; and
    exactly the table's Q value at every node."""
    from pad_design.controller.float_step import vd_schedule_f32

    ctl = controllers(preset_params)["schedule"]
    sch = ctl.vd_schedule
    rng = np.random.default_rng(8)
    for q_bits in (22, 16):
        fpc = ctl.fixed_point(q_bits, 1.0)
        delta = rng.integers(-60, 61, 20_000)
        v_q = rng.uniform(-55, 55, 20_000).astype(F32)
        v_q_q = fpc.to_q(v_q)
        v_q = (v_q_q * fpc.lsb).astype(F32)  # both formats hold the same V_q
        flat = sch.flat_f32()
        f = vd_schedule_f32(delta, v_q, flat, sch.shape[1], sch.speed_shift, F32(sch.vq_scale))
        q = fpc.vd_schedule_q(delta, v_q_q)
        assert np.max(np.abs(q * fpc.lsb - f.astype(np.float64))) <= 4 * fpc.lsb + 1e-5
        i, j = np.meshgrid(np.arange(sch.shape[0]), np.arange(sch.shape[1]), indexing="ij")
        nodes = fpc.vd_schedule_q(
            i.ravel() * sch.speed_step_counts, fpc.to_q(j.ravel() * sch.vq_step_v)
        )
        assert np.array_equal(nodes, fpc.vd_table_q)
