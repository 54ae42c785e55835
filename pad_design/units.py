"""Quantity parsing: the one place where text with units becomes SI numbers.

Every command-line option and every parameter file goes through
:func:`parse_quantity`. Inside the package all values are SI (Hz for
frequencies given as ``*_hz``, rad/s for angular speeds, V for voltage
*amplitudes*, N·m for torques, s for times).

Voltage convention: a bare ``V`` is a peak value (an amplitude or a dq
component); ``Vpp`` is peak-to-peak and is halved; ``Vpk`` is explicit peak.
"""

from __future__ import annotations

import math
import re
from typing import Any

from pad_design.errors import InputError

__all__ = ["DIMENSIONS", "as_real", "ascii_unit", "format_quantity", "parse_quantity"]

_TWO_PI = 2.0 * math.pi

#: each dimension with its unit spellings and their factors to SI. Spellings are
#: case-sensitive where an SI prefix makes case matter (m milli / M mega, n nano / N
#: newton, p pico); the others are also read in any case (``hz``, ``RPM``, ``vpp``).
#: Symbols are normalised first: ``·``, ``*`` and spaces dropped, ``µ`` → ``u``, ``²`` → ``2``.
DIMENSIONS: dict[str, dict[str, float]] = {
    "frequency": {  # SI: Hz (cycles per second)
        "Hz": 1.0,
        "kHz": 1e3,
        "MHz": 1e6,
        "mHz": 1e-3,
        "rad/s": 1.0 / _TWO_PI,
    },
    "angular_speed": {  # SI: rad/s
        "rad/s": 1.0,
        "rpm": _TWO_PI / 60.0,
        "rev/min": _TWO_PI / 60.0,
        "rev/s": _TWO_PI,
        "rps": _TWO_PI,
        "deg/s": math.pi / 180.0,
    },
    "voltage": {  # SI: V peak
        "V": 1.0,
        "Vpk": 1.0,
        "Vpp": 0.5,
        "Vpk-pk": 0.5,
        "mV": 1e-3,
        "kV": 1e3,
    },
    "torque": {  # SI: N·m
        "Nm": 1.0,
        "mNm": 1e-3,
        "uNm": 1e-6,
    },
    "time": {  # SI: s
        "s": 1.0,
        "ms": 1e-3,
        "us": 1e-6,
        "ns": 1e-9,
    },
    "length": {  # SI: m
        "m": 1.0,
        "cm": 1e-2,
        "mm": 1e-3,
        "um": 1e-6,
        "nm": 1e-9,
    },
    "mass": {"kg": 1.0, "g": 1e-3, "mg": 1e-6},
    "inertia": {  # SI: kg·m²
        "kgm2": 1.0,
        "gcm2": 1e-7,
        "gmm2": 1e-9,
        "kgmm2": 1e-6,
    },
    "stiffness": {"N/m": 1.0, "N/mm": 1e3, "N/um": 1e6},
    "force": {"N": 1.0, "mN": 1e-3},
    "force_factor": {"N/V": 1.0, "mN/V": 1e-3},
    "torque_constant": {"Nm/V": 1.0, "mNm/V": 1e-3, "uNm/V": 1e-6},
    "capacitance": {"F": 1.0, "uF": 1e-6, "nF": 1e-9, "pF": 1e-12},
    "rotary_damping": {"Nms": 1.0, "Nms/rad": 1.0, "mNms": 1e-3, "uNms": 1e-6},
    "translational_damping": {"Ns/m": 1.0, "kg/s": 1.0},
    "acceleration": {"m/s2": 1.0},
    "angle": {"rad": 1.0, "deg": 3.141592653589793 / 180.0, "mrad": 1e-3},
    "gain_db": {"dB": 1.0, "": 1.0},
    "dimensionless": {"": 1.0, "1": 1.0},
    "counts": {"": 1.0, "ppr": 1.0, "counts": 1.0, "samples": 1.0},
}

#: first letters that make a spelling case-sensitive (SI prefixes and the newton)
_CASE_SENSITIVE_START = frozenset("mMnNpP")

_NUMBER = re.compile(
    r"^\s*([+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity))"
    r"\s*(.*?)\s*$",
    re.IGNORECASE | re.ASCII,
)


def _normalise_unit(unit: str) -> str:
    u = unit.strip()
    for a, b in (
        ("µ", "u"),
        ("μ", "u"),
        ("·", ""),
        ("*", ""),
        ("⋅", ""),
        (" ", ""),
        ("²", "2"),
        ("^2", "2"),
        ("_", "-"),
    ):
        u = u.replace(a, b)
    if u.lower() in ("vpkpk", "vp-p"):
        u = "Vpp"
    return u


def _lookup_unit(unit: str, units: dict[str, float]) -> str | None:
    """The spelling of ``units`` that ``unit`` means, or None (case rule: DIMENSIONS)."""
    if unit in units:
        return unit
    folded = [u for u in units if u.lower() == unit.lower()]
    if len(folded) == 1 and folded[0][:1] not in _CASE_SENSITIVE_START:
        return folded[0]
    return None


def allowed_units(dimension: str) -> str:
    """Return a human-readable list of the unit spellings accepted for ``dimension``."""
    pretty = {
        "frequency": "Hz, kHz, MHz, mHz (milli), rad/s",
        "angular_speed": "rad/s, rpm, rev/s, deg/s",
        "voltage": "V (peak), Vpk, Vpp, mV, kV",
        "torque": "N·m, mN·m (mNm), uN·m",
        "time": "s, ms, us, ns",
        "length": "m, cm, mm, um, nm",
        "mass": "kg, g, mg",
        "inertia": "kg·m², g·cm², kg·mm²",
        "stiffness": "N/m, N/mm, N/um",
        "force": "N, mN",
        "force_factor": "N/V, mN/V",
        "torque_constant": "N·m/V, mN·m/V, uN·m/V",
        "capacitance": "F, uF, nF, pF",
        "rotary_damping": "N·m·s, mN·m·s, uN·m·s",
        "translational_damping": "N·s/m",
        "acceleration": "m/s²",
        "angle": "rad, mrad, deg",
        "gain_db": "dB (or a bare number in dB)",
        "dimensionless": "no unit",
        "counts": "no unit",
    }
    return pretty.get(dimension, ", ".join(DIMENSIONS[dimension]))


def as_real(value: Any, name: str, *, lo: float = -math.inf, hi: float = math.inf) -> float:
    """``value`` as a finite float in [lo, hi], for API arguments given in SI.

    Raises
    ------
    InputError
        For anything but a real number (a string with a unit, a bool, None, …), NaN,
        ±inf, or a value outside [lo, hi]; the message names the argument.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np_floating())):
        raise InputError(
            f"{name} must be a number in SI units, got {value!r} "
            "(parse text such as '13Hz' with pad_design.units.parse_quantity)"
        )
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{name} = {value!r} is not a finite number")
    if not lo <= x <= hi:
        raise InputError(f"{name} = {x:.10g} is outside [{lo:.10g}, {hi:.10g}]")
    return x


def np_floating() -> type:
    """numpy's floating type when numpy is loaded (without importing it here)."""
    import sys

    np = sys.modules.get("numpy")
    return np.floating if np is not None else float


def parse_quantity(
    text: str | float | int,
    dimension: str,
    *,
    name: str = "value",
    allow_negative: bool = False,
    allow_zero: bool = True,
) -> float:
    """Parse ``text`` such as ``"13Hz"`` or ``"15 mN·m"`` into an SI float.

    Parameters
    ----------
    text
        The quantity. A bare number is accepted only for dimensionless and
        count quantities; everything else needs its unit.
    dimension
        A key of :data:`~pad_design.units.DIMENSIONS`, e.g. ``"frequency"``.
    name
        What the value is, used in error messages (e.g. ``"--bandwidth"``).
    allow_negative, allow_zero
        Whether negative values / zero are allowed.

    Returns
    -------
    float
        The value in SI units (frequency in Hz, angular speed in rad/s,
        voltage as a peak value in V, ...).

    Raises
    ------
    InputError
        When the number or unit cannot be read, the unit does not belong to
        ``dimension``, or the value is NaN, infinite, or out of sign range.
    """
    if dimension not in DIMENSIONS:
        raise ValueError(f"unknown dimension {dimension!r}")
    units = DIMENSIONS[dimension]
    if isinstance(text, bool):
        raise InputError(f"{name}: expected a {dimension.replace('_', ' ')}, got {text!r}")
    if isinstance(text, (int, float)):
        if "" not in units:
            raise InputError(
                f"{name}: {text!r} has no unit; use one of {allowed_units(dimension)}"
            )
        number, unit = float(text), ""
    else:
        match = _NUMBER.match(str(text))
        if not match:
            raise InputError(
                f"{name}: cannot read {text!r} as a number with a unit "
                f"(allowed units: {allowed_units(dimension)})"
            )
        number = float(match.group(1))
        spelled = _normalise_unit(match.group(2))
        unit = _lookup_unit(spelled, units)
        if unit is None and spelled == "" and number == 0.0:
            unit = next(iter(units))  # zero is zero in every unit ("--ramp 0")
        if unit is None:
            if spelled == "":
                raise InputError(
                    f"{name}: {text!r} has no unit; use one of {allowed_units(dimension)}"
                )
            raise InputError(
                f"{name}: unit {match.group(2)!r} is not a {dimension.replace('_', ' ')} unit "
                f"(allowed: {allowed_units(dimension)}; SI prefixes are case-sensitive: "
                "m milli, M mega, n nano, N newton)"
            )
    if not math.isfinite(number):
        raise InputError(f"{name}: {text!r} is not a finite number")
    value = number * units[unit]
    if value < 0 and not allow_negative:
        raise InputError(f"{name}: {text!r} is negative; it must be ≥ 0")
    if value == 0 and not allow_zero:
        raise InputError(f"{name}: {text!r} is zero; it must be > 0")
    return value


_SI_UNIT = {
    "frequency": "Hz",
    "angular_speed": "rad/s",
    "voltage": "V",
    "torque": "N·m",
    "time": "s",
    "length": "m",
    "mass": "kg",
    "inertia": "kg·m²",
    "stiffness": "N/m",
    "force": "N",
    "force_factor": "N/V",
    "torque_constant": "N·m/V",
    "capacitance": "F",
    "rotary_damping": "N·m·s",
    "translational_damping": "N·s/m",
    "acceleration": "m/s²",
    "angle": "rad",
    "gain_db": "dB",
    "dimensionless": "",
    "counts": "",
}


def si_unit(dimension: str) -> str:
    """Return the SI unit symbol used internally for ``dimension``."""
    return _SI_UNIT[dimension]


def ascii_unit(dimension: str) -> str:
    """The SI unit of ``dimension`` spelled in ASCII as :func:`parse_quantity` reads it
    (``kg*m2``, ``N*m*s``; '' for dimensionless quantities and counts): for files."""
    return {
        "inertia": "kg*m2",
        "rotary_damping": "N*m*s",
        "torque": "N*m",
        "force_factor": "N/V",
        "torque_constant": "N*m/V",
        "dimensionless": "",
        "counts": "",
    }.get(dimension, _SI_UNIT[dimension])


def format_quantity(value: float, dimension: str, digits: int = 6) -> str:
    """Format an SI value with its SI unit, e.g. ``format_quantity(13.0, "frequency")``."""
    unit = _SI_UNIT[dimension]
    return f"{value:.{digits}g} {unit}".strip()
