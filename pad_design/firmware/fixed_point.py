"""Q-format (fixed-point) numbers for the firmware header.

A value ``x`` in Q\\ *N* is the 32-bit signed integer ``round(x · 2^N)``
(TI IQmath's ``_IQN``; Q24 is IQ24). This module parses the ``--format``
choice and quantises constants, refusing values that would round to zero
or not fit 32 bits.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from pad_design.errors import InputError

__all__ = ["INT32_MAX", "INT32_MIN", "QValue", "parse_format", "quantise"]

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
    scaled = value * 2.0**q_bits
    integer = int(math.copysign(math.floor(abs(scaled) + 0.5), scaled))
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
