"""The firmware gain header: every constant the C2000 loop needs, with provenance.

About 600 lines: the header's sections are written here in the order the file reads.
Every loop constant's name, unit and doc comes from one table,
:data:`pad_design.qformat.LOOP_CONSTANTS` (its float and its Q define); the other
defines (identity, rate checks, tuning results, encoder layout) are written once, here.

:func:`render_header` turns what the tuning produced (:class:`HeaderInputs`)
into a C header; :func:`header_json` gives the same numbers as a JSON-ready
dict; :func:`write_header` writes both atomically.

The loop constants are exactly :attr:`SpeedController.constants
<pad_design.controller.SpeedController.constants>` (float32, printed with
``%.9g`` so that they read back bit for bit), so the reference C controller
(:mod:`pad_design.firmware.reference`) and the Python step compute with the
same numbers. With ``q_bits`` set the loop constants are also written as
Q\\ *N* integers (``L`` suffix) with their quantisation errors.

The output is deterministic: no timestamp unless ``SOURCE_DATE_EPOCH`` is
set, and ``PAD_GAINS_CRC32`` is the CRC-32 (zlib / IEEE 802.3) of the
header's bytes without its own ``#define PAD_GAINS_CRC32`` line.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pad_design import __version__
from pad_design.controller import SpeedController
from pad_design.errors import InputError
from pad_design.io import atomic_write_text, json_safe
from pad_design.params import PadParams
from pad_design.qformat import (
    DEFAULT_MAX_QUANTISATION_ERROR,
    LOOP_CONSTANTS,
    QValue,
    c_integer,
    quantised_constants,
)

if TYPE_CHECKING:  # annotation only: the tuning layer passes its result in
    from pad_design.tuning import TuningResult
    from pad_design.verification import Criteria

__all__ = [
    "CRC_DEFINE",
    "HeaderInputs",
    "check_prefix",
    "constants_crc32",
    "crc32_of_header",
    "format_f32",
    "header_json",
    "render_header",
    "render_header_files",
    "write_header",
]

CRC_DEFINE = "#define PAD_GAINS_CRC32"
INTEGRATOR_FORM = "backward Euler"  # I[n] = I[n-1] + Ki*Ts*e[n]; C(z) = Ki*Ts*z/(z-1)


def format_f32(value: float | np.floating) -> str:
    """A C ``float`` literal that reads back as exactly ``np.float32(value)``.

    ``%.9g`` is enough digits for any float32; an ``f`` suffix keeps the
    constant single precision where ``double`` is 64-bit; negative values are
    parenthesised so that macros expand safely.
    """
    v = float(np.float32(value))
    if not math.isfinite(v):
        raise InputError(f"cannot write {value!r} as a C float constant (not finite)")
    text = f"{v:.9g}"
    if not any(ch in text for ch in ".en"):
        text += ".0"
    text += "f"
    return f"({text})" if v < 0 or text.startswith("-") else text


@dataclass(frozen=True)
class HeaderInputs:
    """What the header records: the controller and the tuning's results.

    Parameters
    ----------
    controller
        The tuned :class:`~pad_design.controller.SpeedController`.
    params
        The parameter set it was tuned for (its SHA-256 goes in the header).
    bandwidth_hz
        Target bandwidth of the tuning.
    crossover_hz, pm_deg, gm_db, gm_f_hz, ms, settling_s
        Achieved crossover, phase margin, gain margin and its frequency,
        peak sensitivity Ms and settling time of the discrete loop.
    command
        The full command that produced the header (recorded as provenance).
    discretisation
        How the loop was discretised for the margins.
    crossover_of
        Optional ``controller -> crossover_hz`` of the discrete loop, used to
        report the crossover after quantising the gains (Q formats).
    verification
        One line: the verdict over the speed grid and its worst point.
    verified
        Whether the design passed every criterion at every grid speed. A header is
        rendered for an unverified design only with ``allow_unverified``, and then
        refuses to build unless the firmware defines ``PAD_ALLOW_UNVERIFIED_GAINS``.
    grid_hz, criteria
        What "verified" means: the electric speeds of the grid (Hz) and the
        :class:`~pad_design.verification.Criteria` held at each (``PAD_VERIFIED_*``);
        empty / None when unknown.
    """

    controller: SpeedController
    params: PadParams
    bandwidth_hz: float
    crossover_hz: float
    pm_deg: float
    gm_db: float
    gm_f_hz: float
    ms: float
    settling_s: float
    command: str
    discretisation: str = "plant ZOH at Ts with the computation delay; integrator backward Euler"
    crossover_of: Callable[[SpeedController], float] | None = None
    verification: str = ""
    verified: bool = False
    max_quantisation_error: float = DEFAULT_MAX_QUANTISATION_ERROR
    grid_hz: tuple[float, ...] = ()
    criteria: Criteria | None = None

    @classmethod
    def from_tuning(cls, result: TuningResult, command: str) -> HeaderInputs:
        """Build the inputs from a :class:`pad_design.tuning.TuningResult`.

        Margins are those of the discrete loop at the design speed; the
        crossover after quantisation is the tuning layer's
        :meth:`~pad_design.tuning.TuningResult.crossover_of_hz` (the same loop and grid).
        """
        m = result.design_margins
        params = result.params
        crossover_of = result.crossover_of_hz

        return cls(
            controller=result.controller,
            params=params,
            bandwidth_hz=float(result.bandwidth_hz),
            crossover_hz=float(result.crossover_hz),
            pm_deg=float(m.pm_deg),
            gm_db=float(m.gm_db),
            gm_f_hz=float(m.gm_w_rad_s) / (2 * math.pi),
            ms=float(m.ms),
            settling_s=float(result.settling_s),
            command=command,
            discretisation=f"plant ZOH at Ts with {params.drive.delay_samples} sample(s) "
            f"delay, at {result.design_speed_hz:g} Hz electric; integrator "
            f"{INTEGRATOR_FORM}",
            crossover_of=crossover_of,
            verification=_verification_line(result),
            verified=bool(result.passed),
            grid_hz=tuple(float(p.f_e_hz) for p in result.points),
            criteria=result.criteria,
        )


def _verification_line(result: TuningResult) -> str:
    """'PASS over 0-500 Hz electric (6 points); worst 500 Hz: PM .., GM .. dB, Ms ..'."""
    speeds = [p.f_e_hz for p in result.points]
    w = result.worst
    return (
        f"{'PASS' if result.passed else 'FAIL'} over {min(speeds):g}-{max(speeds):g} Hz "
        f"electric ({len(speeds)} points); worst {w.f_e_hz:g} Hz: PM {w.margins.pm_deg:.1f} deg, "
        f"GM {w.margins.gm_db:.1f} dB, Ms {w.margins.ms:.2f}"
    )


def _quantised_controller(controller: SpeedController, q: dict[str, QValue]) -> SpeedController:
    from dataclasses import replace

    ts = controller.ts_s
    return replace(
        controller, ki_v_per_rad=q["ki_ts"].quantised / ts, kp_v_s_per_rad=q["kp"].quantised
    )


def _epoch_line(source_date_epoch: str | None) -> str | None:
    if source_date_epoch is None:
        return None
    try:
        stamp = _dt.datetime.fromtimestamp(int(source_date_epoch), tz=_dt.UTC)
    except (ValueError, OverflowError, OSError):
        raise InputError(
            f"SOURCE_DATE_EPOCH = {source_date_epoch!r} is not a Unix time (whole seconds)"
        ) from None
    return stamp.strftime("%Y-%m-%dT%H:%M:%SZ")


def _check_representable(c: SpeedController) -> None:
    cpr, k = c.counts_per_rev, c.gear_ratio
    if cpr * k >= 2**32:
        raise InputError(
            f"counts_per_rev * gear_ratio = {cpr * k} does not fit 32 bits; the "
            "firmware computes (counts mod CPR)*k in uint32_t (allowed < 2^32)"
        )
    if c.limit_strategy not in ("circle", "channel"):
        raise InputError(f"limit strategy {c.limit_strategy!r}; allowed: circle, channel")


def _summary(inputs: HeaderInputs, q_bits: int | None) -> dict[str, Any]:
    """The numbers of the header as plain Python values (shared by header and JSON)."""
    c = inputs.controller
    _check_representable(c)
    consts = c.constants
    summary: dict[str, Any] = {
        "pad_design_version": __version__,
        "command": inputs.command,
        "params_name": inputs.params.name,
        "params_sha256": inputs.params.sha256(),
        "format": "float" if q_bits is None else f"q{q_bits}",
        "tuning": {
            "target_bandwidth_hz": float(inputs.bandwidth_hz),
            "crossover_hz": float(inputs.crossover_hz),
            "phase_margin_deg": float(inputs.pm_deg),
            "gain_margin_db": float(inputs.gm_db),
            "gain_margin_freq_hz": float(inputs.gm_f_hz),
            "sensitivity_peak_ms": float(inputs.ms),
            "settling_time_s": float(inputs.settling_s),
            "discretisation": inputs.discretisation,
            "verification": inputs.verification,
            "verified_grid_electric_hz": [float(f) for f in inputs.grid_hz],
            "criteria": None
            if (cr := inputs.criteria) is None
            else {
                "phase_margin_min_deg": cr.pm_min_deg,
                "gain_margin_min_db": cr.gm_min_db,
                "max_sensitivity_max": cr.ms_max,
            },
        },
        "loop": {
            "fs_hz": 1.0 / c.ts_s,
            "ts_s": c.ts_s,
            "ki_v_per_rad": c.ki_v_per_rad,
            "kp_v_s_per_rad": c.kp_v_s_per_rad,
            "integrator_form": INTEGRATOR_FORM,
            "anti_windup": "clamping",
            "limit_strategy": c.limit_strategy,
            "gear_ratio": c.gear_ratio,
            "counts_per_rev": c.counts_per_rev,
            "delay_samples": c.delay_samples,
            "angle_compensation": bool(c.angle_compensation),
        },
        "constants_f32": {k: float(v) for k, v in consts.items()},
        "vd_schedule": None
        if c.vd_schedule is None
        else {
            "speed_step_counts_per_sample": c.vd_schedule.speed_step_counts,
            "vq_step_v": c.vd_schedule.vq_step_v,
            "table_v": [[float(np.float32(v)) for v in row] for row in c.vd_schedule.table_v],
            "table_crc32": f"0x{constants_crc32(list(c.vd_schedule.flat_f32())):08X}",
        },
    }
    if q_bits is not None:
        q = quantised_constants(c, q_bits, inputs.max_quantisation_error)
        qc = _quantised_controller(c, q)
        crossover_q = None if inputs.crossover_of is None else float(inputs.crossover_of(qc))
        summary["fixed_point"] = {
            "q_bits": q_bits,
            "lsb": 2.0**-q_bits,
            "constants": {
                k: {
                    "integer": v.integer,
                    "value": v.value,
                    "quantised": v.quantised,
                    "rel_error": v.rel_error,
                }
                for k, v in q.items()
            },
            "crossover_after_quantisation_hz": crossover_q,
        }
    return summary


def header_json(inputs: HeaderInputs, q_bits: int | None = None) -> dict[str, Any]:
    """The header's numbers as a JSON-ready dict (the ``--header-json`` sidecar)."""
    return _summary(inputs, q_bits)


def crc32_of_header(text: str, prefix: str = "PAD_") -> int:
    """CRC-32 of ``text`` (UTF-8) with its ``#define PAD_GAINS_CRC32`` line removed."""
    define = CRC_DEFINE.replace("PAD_", prefix, 1)
    body = "".join(line for line in text.splitlines(keepends=True) if not line.startswith(define))
    return zlib.crc32(body.encode("utf-8")) & 0xFFFFFFFF


class _Writer:
    """Collects header lines; every define gets a doc comment."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def raw(self, *lines: str) -> None:
        self.lines.extend(lines)

    def define(self, name: str, value: str, doc: str) -> None:
        self.lines.append(f"/** {doc} */")
        self.lines.append(f"#define {name} {value}")

    def loop_constant(self, controller: SpeedController, key: str, note: str = "") -> None:
        """The float define of a loop constant, its name and doc from ``LOOP_CONSTANTS``."""
        name, unit, doc = LOOP_CONSTANTS[key]
        self.define(name, format_f32(controller.constants[key]), f"{doc}{note} [{unit}]")

    def section(self, title: str) -> None:
        self.lines.extend(["", f"/* ---- {title} " + "-" * max(3, 66 - len(title)) + " */", ""])


def _g(x: float) -> str:
    return f"{x:.9g}"


def _figure(w, name: str, value: float, comment: str) -> None:
    """A design figure the step does not use: its value, or, where the design gives none
    (a step response that never settles: an unverified design), ``NAME_NOT_FINITE 1``."""
    if math.isfinite(value):
        w.define(name, format_f32(value), comment)
    else:
        w.define(f"{name}_NOT_FINITE", "1", f"{comment.rsplit(' [', 1)[0]}: {value} in the design")


def render_header(
    inputs: HeaderInputs,
    q_bits: int | None = None,
    *,
    guard: str = "PAD_GAINS_H",
    source_date_epoch: str | None = None,
    allow_unverified: bool = False,
    prefix: str = "PAD_",
) -> str:
    """Render the C header text.

    Parameters
    ----------
    inputs
        Controller and tuning results.
    q_bits
        None for a float header, N for Q\\ *N* integer loop constants as well.
    guard
        Include-guard macro.
    source_date_epoch
        Overrides the ``SOURCE_DATE_EPOCH`` environment variable; when either
        is set a generation time is recorded, otherwise none (reproducible).
    prefix
        The macros' prefix (and the guard's), e.g. ``"M1_"`` for a second axis; the
        macros the firmware defines (``PAD_FIRMWARE_*``) keep theirs.
    allow_unverified
        Render the header of a design that failed verification
        (``inputs.verified`` False); it then ``#error``\\ s unless the firmware
        defines ``PAD_ALLOW_UNVERIFIED_GAINS``.

    Raises
    ------
    InputError
        A constant rounds to zero or overflows in Q\\ *N*, or the encoder
        scaling does not fit 32-bit arithmetic.
    """
    check_prefix(prefix)
    if not inputs.verified and not allow_unverified:
        raise InputError(
            "the gains are not verified"
            + (f" ({inputs.verification})" if inputs.verification else "")
            + "; a header is written only for a verified design, or with --allow-unverified "
            "(allow_unverified=True), and then refuses to build unless the firmware "
            "defines PAD_ALLOW_UNVERIFIED_GAINS"
        )
    s = _summary(inputs, q_bits)
    c = inputs.controller
    t, lp = s["tuning"], s["loop"]
    if source_date_epoch is None:
        source_date_epoch = os.environ.get("SOURCE_DATE_EPOCH")
    stamp = _epoch_line(source_date_epoch)
    w = _Writer()
    w.raw(
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "/*",
        " * GENERATED FILE - DO NOT EDIT.",
        f" * Written by pad-design {__version__}; regenerate it with the command below.",
        " *",
        f" * command:        {_comment_safe(inputs.command)}",
        f" * parameter set:  {_comment_safe(inputs.params.name)}, SHA-256 {s['params_sha256']}",
        f" * target:         bandwidth {_g(t['target_bandwidth_hz'])} Hz, "
        f"fs {_g(lp['fs_hz'])} Hz, Ts {_g(lp['ts_s'])} s",
        f" * discretisation: {t['discretisation']}",
        f" * achieved:       crossover {_g(t['crossover_hz'])} Hz, PM {_g(t['phase_margin_deg'])} "
        f"deg, GM {_g(t['gain_margin_db'])} dB at {_g(t['gain_margin_freq_hz'])} Hz,",
        f" *                 Ms {_g(t['sensitivity_peak_ms'])}, settling time "
        f"{_g(t['settling_time_s'])} s",
    )
    if t["verification"]:
        w.raw(f" * verified:       {_comment_safe(t['verification'])}")
    if stamp is not None:
        w.raw(f" * generated:      {stamp} (SOURCE_DATE_EPOCH)")
    w.raw(
        " *",
        " * Types for a TI C2000 (C28x): int is 16 bits there, so counts and Q values are",
        " * int32_t/uint32_t (L literals); double may be 64-bit, so every float constant has",
        " * an f suffix and is printed with %.9g, which reads back as the same float32.",
        " * The reference controller matches Python bit for bit only when the compiler",
        " * does not contract a*b + c into an FMA: build it with -ffp-contract=off",
        " * (arm-none-eabi-gcc contracts by default; TI cl2000: --fp_mode=strict).",
        " *",
        " * The firmware must define PAD_FIRMWARE_LOOP_HZ (its loop rate, integer Hz),",
        " * PAD_FIRMWARE_ENCODER_CPR, PAD_FIRMWARE_COUNTER_BITS and PAD_FIRMWARE_DELAY_SAMPLES",
        " * before including this file"
        + (", and PAD_FIRMWARE_Q_BITS (its Q format)." if q_bits is not None else "."),
        " */",
    )

    w.section("identity")
    w.define("PAD_GAINS_TOOL_VERSION", f'"{__version__}"', "pad-design version that wrote this")
    w.define(
        "PAD_GAINS_PARAMS_SHA256",
        f'"{s["params_sha256"]}"',
        "SHA-256 of the canonical parameter set (PadParams.sha256())",
    )
    w.define("PAD_GAINS_FORMAT", f'"{s["format"]}"', "number format of the loop constants")
    w.define(
        "PAD_GAINS_VERIFIED",
        "1" if inputs.verified else "0",
        "1: every criterion held at every grid speed; 0: written with --allow-unverified",
    )
    if inputs.grid_hz:
        grid = sorted(inputs.grid_hz)
        w.define(
            "PAD_VERIFIED_GRID_POINTS", f"{len(grid)}", "electric speeds the loop was verified at"
        )
        w.define("PAD_VERIFIED_GRID_HZ", "{ " + ", ".join(format_f32(f) for f in grid) + " }",
                 "those speeds, electric [Hz], as a float initialiser")  # fmt: skip
        w.define("PAD_VERIFIED_TOP_HZ", format_f32(grid[-1]),
                 "the grid's top, electric [Hz] (the reference's clamp, "
                 "PAD_OMEGA_REF_MAX_RAD_S, adds tune's step test)")  # fmt: skip
    if (cr := inputs.criteria) is not None:
        for name, value, doc in (
            ("PAD_VERIFIED_PM_MIN_DEG", cr.pm_min_deg, "criterion: phase margin at least [deg]"),
            ("PAD_VERIFIED_GM_MIN_DB", cr.gm_min_db, "criterion: gain margin at least [dB]"),
            ("PAD_VERIFIED_MS_MAX", cr.ms_max, "criterion: peak sensitivity Ms at most [1]"),
        ):
            _figure(w, name, value, f"{doc}, at every grid speed")
    if not inputs.verified:
        w.raw(
            "#if !defined(PAD_ALLOW_UNVERIFIED_GAINS)",
            '#error "pad_gains.h: these gains FAILED verification (see the header comment); '
            'define PAD_ALLOW_UNVERIFIED_GAINS to build with them anyway"',
            "#endif",
        )
    w.raw(
        "/** CRC-32 (zlib) of this file without this line; report it over telemetry */",
        f"{CRC_DEFINE} 0x@CRC@UL",
    )

    w.section("loop rate, and the firmware's own (build fails on a mismatch)")
    fs_mhz = round(lp["fs_hz"] * 1000.0)
    w.define("PAD_FS_HZ", format_f32(lp["fs_hz"]), "control loop sample rate fs [Hz]")
    w.define("PAD_TS_S", format_f32(lp["ts_s"]), "sample time Ts = 1/fs [s]")
    w.define("PAD_GAINS_LOOP_MILLIHZ", f"{fs_mhz}L", "fs in mHz, integer, for the #if check")
    w.raw(
        "#if !defined(PAD_FIRMWARE_LOOP_HZ)",
        "#error \"pad_gains.h: define PAD_FIRMWARE_LOOP_HZ (the firmware's loop rate in Hz) "
        'before including it"',
        "#elif (PAD_FIRMWARE_LOOP_HZ) * 1000L != PAD_GAINS_LOOP_MILLIHZ",
        f'#error "pad_gains.h: PAD_FIRMWARE_LOOP_HZ disagrees with the {_g(lp["fs_hz"])} Hz '
        'these gains were tuned for; regenerate the header"',
        "#endif",
    )
    if q_bits is None:
        w.raw(
            "#if defined(PAD_FIRMWARE_Q_BITS)",
            '#error "pad_gains.h: this header is float; the firmware uses Q format '
            'PAD_FIRMWARE_Q_BITS (regenerate with --format qN)"',
            "#endif",
        )
    else:
        w.define(
            "PAD_GAINS_Q_BITS",
            f"{q_bits}L",
            f"Q format of the *_Q constants: value = integer / 2^{q_bits}",
        )
        w.raw(
            "#if !defined(PAD_FIRMWARE_Q_BITS)",
            f'#error "pad_gains.h: this header is Q{q_bits}; define PAD_FIRMWARE_Q_BITS"',
            "#elif (PAD_FIRMWARE_Q_BITS) != PAD_GAINS_Q_BITS",
            f'#error "pad_gains.h: PAD_FIRMWARE_Q_BITS disagrees with the header\'s Q{q_bits}"',
            "#endif",
            "#if defined(GLOBAL_Q)",
            f"#if GLOBAL_Q != {q_bits}",
            f'#error "pad_gains.h: IQmath GLOBAL_Q disagrees with the header\'s Q{q_bits}"',
            "#endif",
            "#endif",
        )

    w.section("tuning results (for telemetry and checks; not used by the loop)")
    w.define(
        "PAD_TARGET_BANDWIDTH_HZ",
        format_f32(t["target_bandwidth_hz"]),
        "target bandwidth of the tuning [Hz]",
    )
    _figure(w, "PAD_CROSSOVER_HZ", t["crossover_hz"],
            "achieved gain crossover of the discrete loop [Hz]")  # fmt: skip
    _figure(w, "PAD_PHASE_MARGIN_DEG", t["phase_margin_deg"], "phase margin [deg]")
    if math.isfinite(t["gain_margin_db"]):
        w.define("PAD_GAIN_MARGIN_DB", format_f32(t["gain_margin_db"]), "gain margin [dB]")
        w.define(
            "PAD_GAIN_MARGIN_FREQ_HZ",
            format_f32(t["gain_margin_freq_hz"]),
            "frequency of the gain margin (phase crossover) [Hz]",
        )
    else:
        w.define("PAD_GAIN_MARGIN_INFINITE", "1", "the loop has no phase crossover")
    _figure(w, "PAD_SENSITIVITY_PEAK", t["sensitivity_peak_ms"],
            "peak sensitivity Ms = max |1/(1+L)| [1]")  # fmt: skip
    _figure(w, "PAD_SETTLING_TIME_S", t["settling_time_s"],
            "settling time of the speed step response [s]")  # fmt: skip

    w.section("speed controller (paper sec. IV-B): V_q = Kp*e + I, e = Omega_ref - Omega_meas")
    w.define(
        "PAD_KI_V_PER_RAD",
        format_f32(c.ki_v_per_rad),
        "continuous integral gain Ki: V_q = Ki * integral(e dt) [V/rad]",
    )
    w.loop_constant(c, "kp")
    w.loop_constant(c, "ki_ts")
    w.define(
        "PAD_INTEGRATOR_FORM_BACKWARD_EULER",
        "1",
        "integrator form: backward Euler, I[n] = I[n-1] + Ki*Ts*e[n], C(z) = Kp + Ki*Ts*z/(z-1)",
    )
    w.define(
        "PAD_ANTI_WINDUP_CLAMPING",
        "1",
        "anti-windup: I clamped to [-VQ_LIMIT - Kp*e, VQ_LIMIT - Kp*e] every sample",
    )

    w.section("voltages and limits")
    circle = c.limit_strategy == "circle"
    w.loop_constant(c, "vd")
    w.loop_constant(c, "v_limit")
    w.loop_constant(
        c,
        "vq_limit",
        "; sqrt(V_LIMIT^2 - V_D^2), so |V| <= V_LIMIT"
        if circle
        else "; V_LIMIT (each channel then clips)",
    )
    w.define(
        "PAD_INTEGRATOR_LIMIT_V",
        "PAD_VQ_LIMIT_V",
        "integrator clamp (with Kp = 0 the integrator is V_q itself) [V]",
    )
    w.define(
        "PAD_LIMIT_STRATEGY_CIRCLE" if circle else "PAD_LIMIT_STRATEGY_CHANNEL",
        "1",
        "limiting strategy: "
        + (
            "keep V_d, limit V_q to the circle"
            if circle
            else "V_q to +-V_LIMIT, then per-channel clip"
        ),
    )

    _schedule_section(w, c, q_bits)

    w.section("encoder and electric angle (alpha = k*theta)")
    w.define(
        "PAD_GEAR_RATIO",
        f"{c.gear_ratio}L",
        "gear ratio k: electric revolutions per shaft revolution",
    )
    w.define(
        "PAD_ENCODER_COUNTS_PER_REV",
        f"{c.counts_per_rev}L",
        "encoder counts per shaft revolution after quadrature decoding (CPR)",
    )
    w.define(
        "PAD_ENCODER_DIRECTION",
        "1" if c.encoder_direction > 0 else "(-1)",
        "+1: the counter counts up as the shaft turns forward; -1: down (check it: a "
        "positive V_q must turn the shaft forward)",
    )
    w.define(
        "PAD_COUNTER_BITS",
        f"{c.counter_bits}L",
        "width of the position counter; a free-running counter wraps at 2^bits",
    )
    w.define(
        "PAD_COUNTER_MODULUS",
        f"{c.counter_modulus}UL",
        "0: the counter runs free; N: it counts 0 .. N-1 (eQEP QPOSMAX = N-1)",
    )
    w.define(
        "PAD_MAX_DELTA_COUNTS",
        f"{c.max_delta}L",
        "a count increment larger than this in one sample latches PAD_FAULT_ENCODER_JUMP "
        "(2 x the verified top count rate + 2, at most one electric turn)",
    )
    w.define(
        "PAD_MAX_DELTA_CHANGE_COUNTS",
        f"{c.max_delta_change}L",
        "so does a count increment that differs from the last by more than this: 1.5 x what "
        "the limit's torque plus the rated load can do to the inertia in a sample, + 2",
    )
    w.section("faults and the verified range")
    w.loop_constant(c, "hold_v")
    w.loop_constant(c, "ref_max")
    w.loop_constant(c, "stuck_vq")
    w.loop_constant(c, "stuck_ref_min")
    w.define(
        "PAD_FAULT_STOP_DECEL_Q16",
        f"{c.stop_decel_q16}L",
        "fault reaction: the open-loop vector's deceleration, counts per sample^2 x 2^16 (half "
        "of what the limit's torque leaves over the rated load, over the inertia)",
    )
    w.define(
        "PAD_STALL_SAMPLES",
        f"{c.stall_samples}L",
        f"stall: this many samples ({c.stall_time_s * 1e3:g} ms) without a count in the "
        "reference's direction while the loop pushes latch PAD_FAULT_STALL",
    )
    w.define(
        "PAD_STUCK_SAMPLES",
        f"{c.stuck_samples}L",
        f"stuck encoder: this many samples ({c.stuck_time_s * 1e3:g} ms) without a count "
        "latch PAD_FAULT_ENCODER_STUCK",
    )
    for macro, value, what in (
        ("ENCODER_CPR", c.counts_per_rev, "its encoder's counts per revolution"),
        ("COUNTER_BITS", c.counter_bits, "its counter width"),
        ("DELAY_SAMPLES", c.delay_samples, "the samples between encoder read and output"),
    ):
        w.raw(
            f"#if !defined(PAD_FIRMWARE_{macro})",
            f'#error "pad_gains.h: define PAD_FIRMWARE_{macro} ({what}) before including it"',
            f"#elif (PAD_FIRMWARE_{macro}) != {value}",
            f'#error "pad_gains.h: PAD_FIRMWARE_{macro} disagrees with the {value} these gains '
            'were verified for; regenerate the header"',
            "#endif",
        )
    w.define(
        "PAD_ALIGN_SWEEP_SAMPLES",
        f"{c.align_sweep_samples}L",
        f"alignment: open-loop sweep of {c.align_turns} electric turns at "
        f"{c.align_frequency_hz:g} Hz, at the amplifier limit [samples]",
    )
    w.define(
        "PAD_ALIGN_SAMPLES",
        f"{c.alignment_samples}L",
        "alignment: the sweep, then the hold at electric angle 0 [samples]",
    )
    w.define(
        "PAD_ALIGN_STEP_RAD",
        format_f32(c.align_step_rad),
        "alignment: electric angle step of the sweep per sample [rad]",
    )
    w.define(
        "PAD_ALIGN_STEP_TURNS",
        f"{c.align_step_turns}UL",
        "the same step as a binary angle (2^32 = one turn), for the Q controller",
    )
    w.define(
        "PAD_ALIGN_REST_SAMPLES",
        f"{c.align_rest_samples}L",
        f"alignment: the rotor is at rest after this many samples ({c.align_rest_s * 1e3:g} ms) "
        "without a count; the offset is read then",
    )
    w.define(
        "PAD_ALIGN_TIMEOUT_SAMPLES",
        f"{c.align_timeout_samples}L",
        f"alignment: no rest within this many samples ({c.align_timeout_s:g} s) latches "
        "PAD_FAULT_ALIGNMENT",
    )
    w.define(
        "PAD_ALIGN_DIRECTION_SAMPLES",
        f"{c.align_direction_samples}L",
        "alignment: the direction test turns the vector a quarter electric turn forward "
        "in this many samples",
    )
    w.define(
        "PAD_ALIGN_DIRECTION_COUNTS",
        f"{c.align_direction_counts}L",
        "alignment: the shaft counts of that quarter turn, CPR/(4k); the counter must move "
        "forward by half of it, else PAD_FAULT_DIRECTION",
    )
    w.define(
        "PAD_ALIGN_LOW_V",
        format_f32(c.align_low_v_f32),
        "alignment: the second rest's voltage (0.85 x the limit): the load angle is read "
        "from how far the rotor falls back [V]",
    )
    w.define(
        "PAD_ALIGN_INV_RATIO",
        format_f32(c.align_inv_ratio_f32),
        "alignment: the limit over that voltage, 1/0.85 (tan e1 = sin d / (this - cos d))",
    )
    w.define(
        "PAD_ALIGN_INV_RATIO_Q30",
        f"{c.align_inv_ratio_q30}L",
        "the same in Q30, for the Q controller",
    )
    w.define(
        "PAD_ALIGN_COUNTS_PER_ELECTRIC_RAD",
        format_f32(c.align_counts_per_electric_rad_f32),
        "CPR/(2 pi k): shaft counts per electric radian [counts/rad]",
    )
    w.define(
        "PAD_ALIGN_DIRECTION_STEP_RAD",
        format_f32(c.align_direction_step_rad),
        "alignment: the direction test's electric angle step per sample [rad]",
    )
    w.define(
        "PAD_ALIGN_DIRECTION_STEP_TURNS",
        f"{c.align_direction_step_turns}UL",
        "the same step as a binary angle (2^32 = one turn), for the Q controller",
    )
    w.loop_constant(c, "speed_scale")
    w.loop_constant(c, "angle_scale")
    w.define(
        "PAD_OUTPUT_UPDATES",
        f"{c.output_updates}L",
        "dq -> xy output updates per period the gains were verified with (the reference "
        "controller writes once per period: 1)",
    )
    w.define(
        "PAD_DELAY_SAMPLES",
        f"{c.delay_samples}L",
        "computation delay between encoder read and output, samples",
    )
    w.define(
        "PAD_ANGLE_COMPENSATION",
        "1" if c.angle_compensation else "0",
        "1: output angle advanced by Omega_meas*k*(delay + 1/2)*Ts",
    )
    w.loop_constant(c, "advance_s")
    w.define(
        "PAD_ANGLE_ADVANCE_LIMIT_RAD",
        format_f32(np.float32(math.pi)),
        "the angle advance is clamped to +-this (float32 pi) [rad]",
    )
    w.loop_constant(c, "angle_offset")

    fx = s.get("fixed_point")
    if fx is not None:
        w.section(
            f"fixed point Q{q_bits}: integer = round(value * 2^{q_bits}), LSB {2.0**-q_bits:.3g}"
        )
        w.raw(
            "/* The fixed-point reference controller (pad_controller_q.c, --reference-c) uses",
            " * the gain, voltage, limit and speed-scale constants below; it computes the",
            " * electric angle exactly from CPR, k and the delay as a binary angle (2^32 = one",
            " * turn), so the angle-scale, advance and pi constants are for firmware that keeps",
            " * the angle in Q radians. Products are int64, rounded half up. */",
        )
        for qv in quantised_constants(c, q_bits, inputs.max_quantisation_error).values():
            name = qv.name + "_Q"
            w.define(
                name,
                c_integer(qv.integer),
                f"{qv.name} in Q{q_bits}: {qv.quantised:.9g} (rel. error {qv.rel_error:+.2e})",
            )
        w.define(
            "PAD_ALIGN_LOW_V_Q",
            c_integer(c.fixed_point(q_bits, 1.0).align_low_v_q),
            f"PAD_ALIGN_LOW_V in Q{q_bits}",
        )
        xq = fx["crossover_after_quantisation_hz"]
        if xq is not None:
            w.define(
                "PAD_CROSSOVER_QUANTISED_HZ",
                format_f32(xq),
                f"crossover of the discrete loop with the Q{q_bits} gains [Hz]",
            )
        else:
            w.raw("/* crossover after quantisation: not computed (no loop model given) */")

    w.section("integrity of the numbers (independent of the file's bytes)")
    names = [LOOP_CONSTANTS[key][0] for key in LOOP_CONSTANTS]
    w.define(
        "PAD_GAINS_F32_CONSTANTS",
        "{ " + ", ".join(names) + " }",
        "the float loop constants in this order, as a float initialiser",
    )
    w.define(
        "PAD_GAINS_F32_CONSTANTS_CRC32",
        f"0x{constants_crc32([c.constants[key] for key in LOOP_CONSTANTS]):08X}UL",
        "CRC-32 (IEEE 802.3, as zlib) of PAD_GAINS_F32_CONSTANTS as little-endian IEEE-754 "
        "float32 bytes: check it on the target against what is in flash",
    )
    if q_bits is not None:
        qvals = quantised_constants(c, q_bits, inputs.max_quantisation_error)
        w.define(
            "PAD_GAINS_Q_CONSTANTS",
            "{ " + ", ".join(qv.name + "_Q" for qv in qvals.values()) + " }",
            "the Q loop constants in this order, as an int32_t initialiser",
        )
        w.define(
            "PAD_GAINS_Q_CONSTANTS_CRC32",
            f"0x{constants_crc32([qv.integer for qv in qvals.values()], 'int32'):08X}UL",
            "CRC-32 (IEEE 802.3) of PAD_GAINS_Q_CONSTANTS as little-endian int32 bytes",
        )

    w.raw("", f"#endif /* {guard} */", "")
    text = "\n".join(w.lines)
    if prefix != "PAD_":
        text = _with_prefix(text, prefix)
    crc = crc32_of_header(text, prefix)
    return text.replace("0x@CRC@UL", f"0x{crc:08X}UL")


def _schedule_section(w: _Writer, c: SpeedController, q_bits: int | None) -> None:
    """The V_d schedule's grid and table (PAD_VD_SCHEDULE 0 without one)."""
    sch = c.vd_schedule
    w.section("V_d schedule: V_d = table(|delta counts|, |V_q|), bilinear (pad_controller.c)")
    w.define(
        "PAD_VD_SCHEDULE",
        "0" if sch is None else "1",
        "1: V_d from the table below at each step; 0: the constant PAD_VD_V",
    )
    w.raw(
        "#if defined(PAD_FIRMWARE_VD_SCHEDULE) && (PAD_FIRMWARE_VD_SCHEDULE) != PAD_VD_SCHEDULE",
        "#error \"pad_gains.h: PAD_FIRMWARE_VD_SCHEDULE disagrees with this header's V_d "
        'schedule; regenerate it (pad-design tune --vd-schedule) or change the firmware"',
        "#endif",
    )
    if sch is None:
        return
    n_s, n_q = sch.shape
    w.define("PAD_VD_SCHEDULE_SPEED_NODES", f"{n_s}L", "speed nodes of the table")
    w.define("PAD_VD_SCHEDULE_VQ_NODES", f"{n_q}L", "|V_q| nodes of the table")
    w.define(
        "PAD_VD_SCHEDULE_SPEED_SHIFT",
        f"{sch.speed_shift}L",
        f"speed node step 2^shift = {sch.speed_step_counts} counts per sample",
    )
    w.define(
        "PAD_VD_SCHEDULE_VQ_SCALE",
        format_f32(np.float32(sch.vq_scale)),
        f"1 / the |V_q| node step of {sch.vq_step_v:g} V [1/V]",
    )
    w.define(
        "PAD_VD_SCHEDULE_TABLE_V",
        "{ " + ", ".join(format_f32(v) for v in sch.flat_f32()) + " }",
        "V_d [V] at (speed node i, |V_q| node j), row i after row i - 1 (float initialiser)",
    )
    w.define(
        "PAD_VD_SCHEDULE_TABLE_CRC32",
        f"0x{constants_crc32(list(sch.flat_f32())):08X}UL",
        "CRC-32 (IEEE 802.3, as zlib) of the table as little-endian float32 bytes",
    )
    if q_bits is not None:
        fpc = c.fixed_point(q_bits, 1.0)
        w.define(
            "PAD_VD_SCHEDULE_VQ_SHIFT_Q",
            f"{fpc.vq_shift}L",
            f"|V_q| node step in Q{q_bits}: 2^shift LSB ({sch.vq_step_v:g} V)",
        )
        w.define(
            "PAD_VD_SCHEDULE_TABLE_V_Q",
            "{ " + ", ".join(c_integer(int(v)) for v in fpc.vd_table_q) + " }",
            f"the table in Q{q_bits} (int32_t initialiser)",
        )
        w.define(
            "PAD_VD_SCHEDULE_TABLE_Q_CRC32",
            f"0x{constants_crc32([int(v) for v in fpc.vd_table_q], 'int32'):08X}UL",
            "CRC-32 (IEEE 802.3) of the Q table as little-endian int32 bytes",
        )
    w.raw(
        "#if PAD_VD_SCHEDULE_SPEED_NODES < 2 || PAD_VD_SCHEDULE_VQ_NODES < 2 || "
        "PAD_VD_SCHEDULE_SPEED_SHIFT < 0 || PAD_VD_SCHEDULE_SPEED_SHIFT > 15",
        '#error "pad_gains.h: the V_d schedule\'s grid is malformed; regenerate the header"',
        "#endif",
    )


def _with_prefix(text: str, prefix: str) -> str:
    """Every ``PAD_`` macro of the header renamed to ``prefix…`` (the firmware's own kept)."""
    import re

    return re.sub(r"\bPAD_(?!(?:FIRMWARE_|ALLOW_UNVERIFIED_GAINS\b))", prefix, text)


def check_prefix(prefix: str) -> str:
    """A macro prefix: upper-case letters, digits and underscores, ending in ``_``."""
    import re

    if not re.fullmatch(r"[A-Z][A-Z0-9_]*_", prefix or ""):
        raise InputError(
            f"--prefix {prefix!r}: a C macro prefix of capitals, digits and '_', ending in "
            "'_' (e.g. M1_)"
        )
    if prefix.startswith("PAD_FIRMWARE_"):
        raise InputError(f"--prefix {prefix!r} collides with the firmware's PAD_FIRMWARE_ macros")
    return prefix


def constants_crc32(values, kind: str = "float32") -> int:
    """CRC-32 (as zlib) of ``values`` packed as little-endian float32 or int32."""
    import struct

    fmt = "<" + ("f" if kind == "float32" else "i") * len(values)
    return zlib.crc32(struct.pack(fmt, *values)) & 0xFFFFFFFF


def _comment_safe(text: str) -> str:
    """Text inside a C comment: no ``*/`` or ``/*``, no line break, ASCII."""
    text = " ".join(str(text).split())
    text = text.replace("*/", "* /").replace("/*", "/ *")
    return text.encode("ascii", "backslashreplace").decode("ascii")


def write_header(
    path: str | os.PathLike[str],
    inputs: HeaderInputs,
    q_bits: int | None = None,
    *,
    json_path: str | os.PathLike[str] | None = None,
    allow_unverified: bool = False,
) -> str:
    """Render and write the header (and optionally its JSON sidecar) atomically.

    Everything is rendered before anything is written, so a refused format
    leaves existing files untouched. Returns the header text.
    """
    text, data = render_header_files(
        inputs, q_bits, with_json=json_path is not None, allow_unverified=allow_unverified
    )
    atomic_write_text(path, text)
    if data is not None:
        atomic_write_text(json_path, data)
    return text


def render_header_files(
    inputs: HeaderInputs,
    q_bits: int | None = None,
    *,
    with_json: bool = False,
    allow_unverified: bool = False,
    prefix: str = "PAD_",
) -> tuple[str, str | None]:
    """The header text and (``with_json``) its JSON sidecar text, nothing written.

    The sidecar carries the header's CRC; NaN and ±inf are null in it.
    """
    guard = f"{prefix}GAINS_H"
    text = render_header(
        inputs, q_bits, allow_unverified=allow_unverified, prefix=prefix, guard=guard
    )
    if not with_json:
        return text, None
    data = header_json(inputs, q_bits)
    data["crc32"] = f"0x{crc32_of_header(text, prefix):08X}"
    return text, json.dumps(json_safe(data), indent=2, sort_keys=True) + "\n"
