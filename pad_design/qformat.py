"""Q-format (fixed-point) numbers: the controller's fixed-point step and the firmware header.

A value ``x`` in Q\\ *N* is the 32-bit signed integer ``round(x · 2^N)``
(TI IQmath's ``_IQN``; Q24 is IQ24). This module parses the ``--format``
choice, names the controller's loop constants (with the C macro each becomes)
and quantises them, refusing values that would round to zero or not fit 32
bits. It sits below the controller and the firmware package, which both use it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from pad_design.errors import InputError

__all__ = [
    "INT32_MAX",
    "INT32_MIN",
    "LOOP_CONSTANTS",
    "QValue",
    "c_integer",
    "parse_format",
    "quantise",
    "quantised_constants",
    "round_half_away",
]

INT32_MAX = 2**31 - 1
INT32_MIN = -(2**31)
_Q_RE = re.compile(r"^q(\d{1,2})$")


def parse_format(text: str) -> int | None:
    """Parse a header format: ``"float"`` → None, ``"q24"`` / ``"qN"`` → N (1 ≤ N ≤ 30).

    Raises
    ------
    InputError
        For anything else.
    """
    t = str(text).strip().lower()
    if t == "float":
        return None
    m = _Q_RE.match(t)
    if m and 1 <= int(m.group(1)) <= 30:
        return int(m.group(1))
    raise InputError(f"--format {text!r} is not allowed; use float, q24 or qN with 1 <= N <= 30")


@dataclass(frozen=True)
class QValue:
    """A constant quantised to Q\\ *N*: the integer, and what it stands for."""

    name: str
    value: float
    q_bits: int
    integer: int

    @property
    def quantised(self) -> float:
        """The value the integer represents, ``integer / 2^N``."""
        return self.integer / 2.0**self.q_bits

    @property
    def rel_error(self) -> float:
        """Relative quantisation error ``(quantised − value) / value`` (0 for value 0)."""
        return 0.0 if self.value == 0 else (self.quantised - self.value) / self.value


def round_half_away(x: np.ndarray | float) -> np.ndarray:
    """Round to the nearest integer, halves away from zero (as C's ``lround``), as float64."""
    x = np.asarray(x, np.float64)
    return np.copysign(np.floor(np.abs(x) + 0.5), x)


def c_integer(value: int) -> str:
    """A C ``long`` literal; negative ones parenthesised so that macros expand safely."""
    return f"({value}L)" if value < 0 else f"{value}L"


def quantise(name: str, value: float, q_bits: int) -> QValue:
    """Round ``value`` to Q\\ *q_bits* (round half away from zero).

    Raises
    ------
    InputError
        When a non-zero value rounds to 0 (the gain would vanish) or the
        integer does not fit a signed 32-bit word.
    """
    if not math.isfinite(value):
        raise InputError(f"{name} = {value!r} is not finite; it cannot be written in Q{q_bits}")
    integer = int(round_half_away(value * 2.0**q_bits))
    if value != 0 and integer == 0:
        raise InputError(
            f"{name} = {value:.9g} rounds to zero in Q{q_bits} (LSB {2.0**-q_bits:.3g}); "
            f"use a format with more fractional bits (--format q{_bits_needed(value)} or more, "
            f"or float)"
        )
    if not INT32_MIN <= integer <= INT32_MAX:
        limit = 2.0 ** (31 - q_bits)
        raise InputError(
            f"{name} = {value:.9g} overflows 32 bits in Q{q_bits} (range ±{limit:g}); "
            f"use a format with fewer fractional bits or float"
        )
    return QValue(name=name, value=float(value), q_bits=q_bits, integer=integer)


def _bits_needed(value: float) -> int:
    """Smallest N for which ``value`` does not round to zero in Q\\ *N*."""
    return max(1, math.ceil(-math.log2(2.0 * abs(value))))


#: loop constants of SpeedController.constants -> (macro stem, unit text, doc)
LOOP_CONSTANTS: dict[str, tuple[str, str, str]] = {
    "ki_ts": (
        "PAD_KI_TS_V_S_PER_RAD",
        "V*s/rad",
        "per-sample integral gain Ki*Ts, what the loop uses: I[n] = I[n-1] + Ki*Ts*e[n]",
    ),
    "kp": (
        "PAD_KP_V_S_PER_RAD",
        "V*s/rad",
        "proportional gain Kp: V_q = Kp*e + I (0 for the integral-only controller)",
    ),
    "vd": ("PAD_VD_V", "V", "d-axis voltage set-point V_d (peak)"),
    "vq_limit": (
        "PAD_VQ_LIMIT_V",
        "V",
        "limit of |V_q|, also the integrator clamp: I in [-lim - Kp*e, lim - Kp*e]",
    ),
    "v_limit": (
        "PAD_V_LIMIT_V",
        "V",
        "amplifier limit per channel, peak; V_x and V_y clipped to +-this",
    ),
    "speed_scale": (
        "PAD_SPEED_SCALE_RAD_S_PER_COUNT",
        "rad/s per count",
        "2*pi/(CPR*Ts): Omega_meas = (int32 count difference) * this",
    ),
    "angle_scale": (
        "PAD_ANGLE_SCALE_RAD_PER_COUNT",
        "rad per count",
        "2*pi/CPR: alpha = (((counts mod CPR)*k) mod CPR) * this, integer first "
        "(CPR/k is not an integer)",
    ),
    "advance_s": (
        "PAD_ANGLE_ADVANCE_S",
        "s",
        "k*(delay + 1/2)*Ts, or 0 without compensation: advance = Omega_meas * this",
    ),
    "angle_offset": (
        "PAD_ANGLE_OFFSET_RAD",
        "rad",
        "k*pi/CPR: half a count of electric angle, added after the advance: the count "
        "floor(theta*CPR/2pi) reads theta half a count low on average",
    ),
    "hold_v": (
        "PAD_FAULT_HOLD_V",
        "V",
        "fault reaction: V_d held along the angle latched with the fault, V_q = 0, so that "
        "the ring keeps the gear as a detent (0: every output 0, which drops a hanging load)",
    ),
    "ref_max": (
        "PAD_OMEGA_REF_MAX_RAD_S",
        "rad/s",
        "the speed reference is clamped to +-this: the top of the verified speed range",
    ),
    "stuck_vq": (
        "PAD_STUCK_VQ_V",
        "V",
        "stuck encoder: counted only while |I| exceeds this (twice the Coulomb breakaway V_q)",
    ),
    "stuck_ref_min": (
        "PAD_STUCK_REF_MIN_RAD_S",
        "rad/s",
        "stuck encoder: counted only while |Omega_ref| asks for 4 counts in PAD_STUCK_SAMPLES",
    ),
}
"""The loop constants in one table, ``SpeedController.constants`` key -> (C name, unit,
doc); the header's float and Q defines are written from it."""


#: the largest relative quantisation error a Q format may give any loop constant
DEFAULT_MAX_QUANTISATION_ERROR = 1e-3


def quantised_constants(
    controller: Any, q_bits: int, max_rel_error: float = DEFAULT_MAX_QUANTISATION_ERROR
) -> dict[str, QValue]:
    """The loop constants rounded to Q\\ *q_bits* from their float64 design values.

    Raises
    ------
    InputError
        A constant that cannot be represented (rounds to zero, overflows), or whose
        relative quantisation error exceeds ``max_rel_error``: the format is
        representable but not accurate (e.g. the angle scale 2π/CPR in Q12).
    """
    out = {}
    for key, (stem, _unit, _doc) in LOOP_CONSTANTS.items():
        value = float(controller.design_constants[key])
        if key == "ref_max":  # "no clamp" (float32's largest) is the largest Q value
            value = min(value, INT32_MAX * 2.0**-q_bits)
        out[key] = quantise(stem, value, q_bits)
    out["pi"] = quantise("PAD_ANGLE_ADVANCE_LIMIT_RAD", math.pi, q_bits)
    for qv in out.values():
        if abs(qv.rel_error) > max_rel_error:
            raise InputError(
                f"{qv.name} = {qv.value:.9g} is off by {qv.rel_error:+.2e} (relative) in "
                f"Q{q_bits}, more than the allowed ±{max_rel_error:.2g}; use a format with "
                f"more fractional bits (--format q{_bits_for(qv.value, max_rel_error)} or "
                "more, or float), or "
                "raise --max-quantisation-error"
            )
    return out


def _bits_for(value: float, max_rel_error: float) -> int:
    """The fewest fractional bits that put half an LSB within ``max_rel_error`` of ``value``."""
    return max(1, math.ceil(math.log2(0.5 / (abs(value) * max_rel_error))))
