"""Parameter model: loading, overriding, and at least 20 distinct bad inputs."""

import dataclasses
import textwrap

import pytest

from pad_design.params import Load, ParameterError, load_params, preset


def write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def test_preset_is_frozen_si_and_complete():
    import tomllib
    from importlib.resources import files

    p = preset()
    raw = tomllib.loads(files("pad_design").joinpath("data/pad7344.toml").read_text())
    assert raw["motor"]["orbit_radius_m"]["unit"] == "um"  # the file in µm, the model in m
    assert p.motor.gear_ratio == 178
    assert p.motor.orbit_radius_m == pytest.approx(raw["motor"]["orbit_radius_m"]["value"] * 1e-6)
    assert p.drive.voltage_limit_v == pytest.approx(50.0)  # 100 Vpp
    assert p.drive.counts_per_rev == 40_000
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.motor.gear_ratio = 100  # type: ignore[misc]


def test_partial_file_overrides_only_what_it_names(tmp_path):
    path = write(
        tmp_path,
        """
        [motor]
        orbit_radius_m = "30 um"
        [load]
        lever_mass_kg = { value = 30, unit = "g" }
    """,
    )
    p = load_params(path)
    base = preset()
    assert p.motor.orbit_radius_m == pytest.approx(30e-6)
    assert p.load.lever_mass_kg == pytest.approx(0.03)
    assert p.motor.f_x_hz == base.motor.f_x_hz
    assert p.drive == base.drive


def test_full_file_round_trips(tmp_path):
    base = preset()
    lines = ['base = "none"', 'name = "copy"']
    for section in ("motor", "drive", "load"):
        lines.append(f"[{section}]")
        for key, value in dataclasses.asdict(getattr(base, section)).items():
            spec = dataclasses.fields(getattr(base, section))
            meta = next(f.metadata for f in spec if f.name == key)
            if isinstance(value, bool):
                lines.append(f"{key} = {'true' if value else 'false'}")
            elif isinstance(value, str):
                lines.append(f'{key} = "{value}"')
            else:
                from pad_design.units import si_unit

                lines.append(
                    f'{key} = {{ value = {value!r}, unit = "{si_unit(meta["dimension"])}" }}'
                )
    p = load_params(write(tmp_path, "\n".join(lines)))
    assert p.to_dict() == base.to_dict()
    assert p.sha256() == base.sha256()


def test_hash_changes_with_any_value():
    base = preset()
    assert base.replace(motor={"orbit_radius_m": 26e-6}).sha256() != base.sha256()
    assert (
        base.replace(load=Load(**{**dataclasses.asdict(base.load), "torque_nm": 1e-3})).sha256()
        != base.sha256()
    )


BAD_FILES = {
    "unknown key": ('[motor]\nradius = "25 um"\n', "unknown key"),
    "unknown section": ("[rotor]\nx = 1\n", "unknown section"),
    "missing key in full file": ('base = "none"\n[motor]\ngear_ratio = 178\n', "missing"),
    "bad base": ('base = "pad9999"\n', "base"),
    "wrong unit dimension": ('[motor]\norbit_radius_m = "25 V"\n', "not a length unit"),
    "no unit": ("[motor]\norbit_radius_m = 25\n", "has no unit"),
    "negative mass": ('[motor]\nring_mass_kg = "-1 g"\n', "outside the allowed range"),
    "zero radius": ('[motor]\norbit_radius_m = "0 um"\n', "outside the allowed range"),
    "negative radius": ('[motor]\norbit_radius_m = "-25 um"\n', "outside the allowed range"),
    "zero f_y": ('[motor]\nf_y_hz = "0 Hz"\n', "outside the allowed range"),
    "negative f_y": ('[motor]\nf_y_hz = "-740 Hz"\n', "outside the allowed range"),
    "nan": ('[motor]\nf_x_hz = "nan Hz"\n', "not a finite number"),
    "inf": ('[motor]\nf_x_hz = { value = inf, unit = "Hz" }\n', "not a finite number"),
    "zeta above 1": ("[motor]\nzeta_x = 1.5\n", "outside the allowed range"),
    "string for number": (
        '[motor]\ngear_ratio = { value = "many", unit = "" }\n',
        "must be a number",
    ),
    "boolean for number": ("[motor]\ngear_ratio = true\n", "expected a quantity"),
    "non-integer gear ratio": ("[motor]\ngear_ratio = 177.5\n", "whole number"),
    "bad strategy": ('[drive]\nlimit_strategy = "square"\n', "not one of"),
    "bad flag": ('[drive]\nangle_compensation = "yes"\n', "true or false"),
    "vd above limit": ('[drive]\nvd_setpoint_v = "60 V"\n', "exceeds drive.voltage_limit_v"),
    "decoding 3": ("[drive]\nencoder_decoding = 3\n", "must be 1, 2 or 4"),
    "delay too long": ("[drive]\ndelay_samples = 11\n", "outside the allowed range"),
    "unknown table key": (
        '[motor]\nf_x_hz = { value = 720, unit = "Hz", tolerance = 5 }\n',
        "unknown key",
    ),
    "table without value": ('[motor]\nf_x_hz = { unit = "Hz" }\n', "no 'value'"),
    "section not a table": ("motor = 3\n", "must be a table"),
    "not toml": ("[motor\n", "not valid TOML"),
    "lever without length": (
        '[load]\nlever_mass_kg = "30 g"\nlever_length_m = "0 m"\n',
        "outside the allowed range",
    ),
    "zero sample rate": ('[drive]\nsample_rate_hz = "0 Hz"\n', "outside the allowed range"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_parameter_files_give_clear_errors(tmp_path, case):
    text, fragment = BAD_FILES[case]
    with pytest.raises(ParameterError, match=fragment) as exc:
        load_params(write(tmp_path, text))
    message = str(exc.value)
    assert "\n" not in message
    assert len(message) < 300


def test_error_names_field_value_and_range(tmp_path):
    with pytest.raises(ParameterError) as exc:
        load_params(write(tmp_path, '[motor]\norbit_radius_m = "-25 um"\n'))
    msg = str(exc.value)
    assert "motor.orbit_radius_m" in msg and "-25 um" in msg and "(0, 0.001]" in msg


def test_missing_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_params(tmp_path / "nope.toml")


def test_replace_validates_cross_field_rules():
    with pytest.raises(ParameterError, match="vd_setpoint_v"):
        preset().replace(drive={"vd_setpoint_v": 80.0})


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    from pad_design.io import atomic_open, atomic_write_text

    target = tmp_path / "out.txt"
    atomic_write_text(target, "old")
    with pytest.raises(RuntimeError), atomic_open(target) as fh:
        fh.write("half-written")
        raise RuntimeError("simulated failure")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temporary left behind


def test_atomic_write_gives_new_files_ordinary_permissions(tmp_path):
    import os

    from pad_design.io import atomic_write_text

    umask = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "new.txt", "x")
    finally:
        os.umask(umask)
    assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o644
