"""The quantity parser: every spelling the CLI documents, round trips and rejections."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pad_design.errors import InputError
from pad_design.units import DIMENSIONS, format_quantity, parse_quantity


@pytest.mark.parametrize(
    ("text", "dimension", "expected"),
    [
        ("13Hz", "frequency", 13.0),
        ("13 Hz", "frequency", 13.0),
        ("0.013kHz", "frequency", 13.0),
        ("81.7rad/s", "frequency", 81.7 / (2 * math.pi)),
        ("4kHz", "frequency", 4000.0),
        ("100V", "voltage", 100.0),
        ("100Vpp", "voltage", 50.0),
        ("50Vpk", "voltage", 50.0),
        ("15mNm", "torque", 15e-3),
        ("15 mN·m", "torque", 15e-3),
        ("0.5s", "time", 0.5),
        ("250us", "time", 250e-6),
        ("250 µs", "time", 250e-6),
        ("168rpm", "angular_speed", 168 * 2 * math.pi / 60),
        ("0.56rev/s", "angular_speed", 0.56 * 2 * math.pi),
        ("25um", "length", 25e-6),
        ("2.5e-7 kg*m2", "inertia", 2.5e-7),
        ("2.5e-7 kg·m²", "inertia", 2.5e-7),
        ("30g", "mass", 0.03),
        ("1 uF", "capacitance", 1e-6),
        ("90deg", "angle", math.pi / 2),
    ],
)
def test_documented_spellings(text, dimension, expected):
    assert parse_quantity(text, dimension) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "dimension", "fragment"),
    [
        ("13", "frequency", "has no unit"),
        ("13 V", "frequency", "not a frequency unit"),
        ("nanHz", "frequency", "not a finite number"),
        ("infHz", "frequency", "not a finite number"),
        ("-5Hz", "frequency", "negative"),
        ("Hz", "frequency", "cannot read"),
        ("13 Hzz", "frequency", "not a frequency unit"),
        ("", "torque", "cannot read"),
        ("15 mNm extra", "torque", "not a torque unit"),
        ("1e999 Hz", "frequency", "not a finite number"),
    ],
)
def test_rejections_name_the_problem(text, dimension, fragment):
    with pytest.raises(InputError, match=fragment) as exc:
        parse_quantity(text, dimension, name="--x")
    assert str(exc.value).startswith("--x")
    assert "\n" not in str(exc.value)


def test_zero_rejected_when_not_allowed():
    with pytest.raises(InputError, match="zero"):
        parse_quantity("0Hz", "frequency", allow_zero=False)
    assert parse_quantity("0Hz", "frequency") == 0.0


def test_bare_numbers_only_for_dimensionless():
    assert parse_quantity(178, "dimensionless") == 178.0
    with pytest.raises(InputError, match="has no unit"):
        parse_quantity(25, "length")
    with pytest.raises(InputError):
        parse_quantity(True, "dimensionless")


finite = st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False)


@given(
    value=finite, dimension=st.sampled_from(sorted(set(DIMENSIONS) - {"dimensionless", "counts"}))
)
def test_round_trip_through_every_unit(value, dimension):
    """value·factor printed in a unit parses back to the same SI value."""
    for unit, factor in DIMENSIONS[dimension].items():
        if unit in ("", "nm_length"):
            continue
        parsed = parse_quantity(f"{value!r} {unit}", dimension)
        assert parsed == pytest.approx(value * factor, rel=1e-12)


@given(
    value=finite, dimension=st.sampled_from(["frequency", "voltage", "torque", "time", "length"])
)
def test_format_then_parse_is_identity(value, dimension):
    text = format_quantity(value, dimension, digits=17)
    assert parse_quantity(text, dimension) == pytest.approx(value, rel=1e-15)


@given(value=st.floats(max_value=-1e-300, allow_nan=False, allow_infinity=False))
def test_negative_rejected_unless_allowed(value):
    with pytest.raises(InputError, match="negative"):
        parse_quantity(f"{value!r} Hz", "frequency")
    assert parse_quantity(f"{value!r} Hz", "frequency", allow_negative=True) == pytest.approx(
        value
    )


@given(garbage=st.text(alphabet="abcxyz/%#@!", min_size=1, max_size=6))
def test_unknown_units_rejected(garbage):
    if garbage.lower() in DIMENSIONS["frequency"]:
        return
    with pytest.raises(InputError):
        parse_quantity(f"1 {garbage}", "frequency")


def test_force_units_against_their_definitions():
    """Independent of the unit table: 1 mN is 10⁻³ N, and N/V scale the same way."""
    from pad_design.units import parse_quantity

    assert parse_quantity("20mN", "force") == pytest.approx(0.020, rel=1e-15)
    assert parse_quantity("0.5N", "force") == 0.5
    assert parse_quantity("114.4mN/V", "force_factor") == pytest.approx(0.1144, rel=1e-15)
