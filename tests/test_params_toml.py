"""The one TOML writer (pad_design.params_toml): what it writes is what load_params reads,
whatever the name and notes hold, for every file the tool writes."""

from __future__ import annotations

import numpy as np
import pytest

from pad_design.errors import InputError
from pad_design.params import load_params, preset
from pad_design.params_toml import Entry, parameter_file, params_file

P = preset()
HOSTILE = (
    'motor "B"',
    "back\\slash \\n not a newline",
    "two\nlines\n[drive]\nvd_setpoint_v = 40",  # would inject a key in a hand-written file
    "non-ASCII µ θ — 電機",
    '\'single\' and """triple""" quotes',
    "",
)


@pytest.mark.parametrize("text", HOSTILE)
def test_a_hostile_name_and_note_round_trip_and_inject_nothing(tmp_path, text):
    body = parameter_file(text, {"motor": {"orbit_radius_m": Entry(26e-6, "bench", text)}},
                          comment=[text, "second line"])  # fmt: skip
    path = tmp_path / "m.toml"
    path.write_text(body, encoding="utf-8")
    loaded = load_params(path)
    assert loaded.name == text
    assert loaded.motor.orbit_radius_m == 26e-6
    assert loaded.drive == P.drive and loaded.load == P.load  # nothing injected
    assert all(ln.startswith("#") for ln in body.split('base = "pad7344"')[0].splitlines())


def test_a_whole_parameter_set_round_trips_from_any_base(tmp_path):
    """params_file writes every value that differs from the preset: the file is that motor
    (an 8 kHz drive, a lever, a changed motor), not the preset with a few fields."""
    mine = P.replace(name="eight kHz", drive={"sample_rate_hz": 8000.0, "vd_setpoint_v": 12.5},
                     load={"lever_mass_kg": 0.03, "lever_length_m": 0.05},
                     motor={"viscous_nms": 1.1e-4, "gear_ratio": 178})  # fmt: skip
    path = tmp_path / "set.toml"
    path.write_text(params_file(mine, "test", ["a set"]), encoding="utf-8")
    assert load_params(path) == mine
    assert "gear_ratio" not in path.read_text()  # the preset's own value: not repeated


def test_what_cannot_be_written_is_refused():
    with pytest.raises(InputError, match="not a parameter"):
        parameter_file("x", {"motor": {"rho": Entry(1.0, "s")}})
    with pytest.raises(InputError, match="not finite"):
        parameter_file("x", {"motor": {"viscous_nms": Entry(np.nan, "s")}})


def test_a_robustness_motor_file_is_the_sampled_motor_of_the_studys_set(tmp_path):
    """A study on an 8 kHz drive with a lever writes motors that are 8 kHz, with the lever:
    the motor the study judged, loadable by --params, with every sampled value exact."""
    import pad_design as pd

    base = P.replace(name="8k", drive={"sample_rate_hz": 8000.0},
                     load={"lever_mass_kg": 0.03, "lever_length_m": 0.05})  # fmt: skip
    study = pd.robustness_study(base, samples=4, seed=3, scenarios=())
    for i in range(4):
        path = tmp_path / f"m{i}.toml"
        path.write_text(study.motor_toml(i), encoding="utf-8")
        loaded = load_params(path)
        assert loaded.drive == base.drive and loaded.load == base.load
        for t, v in zip(study.tolerances, study.sample[i], strict=True):
            assert getattr(loaded.motor, t.name) == float(v)
