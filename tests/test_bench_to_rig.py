"""Bench to rig, as a user runs it on a motor that is not the preset (issue 26).

The motor: N = 0.09 N/V, viscous loss 1.1e-4 N·m·s, J_r = 4e-7 kg·m², the rest the
preset's; its G, B and J_eq are 25–35 % off the preset's. Three ``pad-design simulate
--csv`` logs of it (vector control at 100 and 300 Hz electric, and 100 Hz under a
known 4 mN·m brake) go through ``pad-design identify -o``; the written file is what
``tune --params`` and the header use. The truth is the simulator's motor, never the fit.
"""

import math
import re
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from pad_design.cli.main import main
from pad_design.controller import SpeedController
from pad_design.identification.result import BASE_J_EQ
from pad_design.model import rigid_coefficients
from pad_design.params import ParameterError, load_params, preset
from pad_design.params_toml import params_file
from pad_design.tuning import tune
from pad_design.verification import verify

P = preset()
TRUE = P.replace(
    motor={"force_factor_n_per_v": 0.09, "viscous_nms": 1.1e-4, "shaft_inertia_kgm2": 4e-7},
    name="bench motor",
)
GROUPS = {  # rigid section name → RigidCoefficients attribute
    "torque_constant_nm_per_v": "torque_constant_nm_per_v",
    "damping_nms": "damping_nms",
    "inertia_kgm2": "inertia_kgm2",
}
NAME = 'bench "B" \\ µ'


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench_to_rig")
    (d / "true.toml").write_text(params_file(TRUE, "test: the motor on the bench"))
    runs = {
        "step.csv": ["--frequency", "100Hz"],
        "step2.csv": ["--frequency", "300Hz"],
        "brake.csv": ["--frequency", "100Hz", "--load", "4mNm"],
    }
    for name, extra in runs.items():
        args = ["simulate", "--params", str(d / "true.toml"), *extra, "--csv", str(d / name)]
        assert main([*args, "--quiet"]) == 0
    return d


@pytest.fixture(scope="module")
def identified(bench):
    out = bench / "me.toml"
    logs = ["--log", str(bench / "step.csv"), "--log", str(bench / "step2.csv")]
    args = ["identify", *logs, "--log", f"{bench / 'brake.csv'}@4mNm", "--name", NAME]
    rc = main([*args, "-o", str(out), "--json", str(bench / "me.json")])
    return rc, out


def test_the_file_holds_the_measured_groups_and_they_contain_the_true_motor(identified):
    rc, path = identified
    assert rc == 0  # PASS: every value written is determined
    written = tomllib.loads(path.read_text())
    loaded = load_params(path)
    assert loaded.name == NAME  # the hostile --name round-trips
    truth, got = rigid_coefficients(TRUE), rigid_coefficients(loaded)
    before = rigid_coefficients(P)
    for group, attr in GROUPS.items():
        entry = written["rigid"][group]
        lo, hi = entry["interval"]
        t = getattr(truth, attr)
        assert lo <= t <= hi, f"{group}: true {t:.5g} outside [{lo:.5g}, {hi:.5g}]"
        assert entry["status"] == "identified"
        # what loads is what was written (the override wins over the base's physics) …
        assert getattr(got, attr) == pytest.approx(entry["value"], rel=1e-9)
        # … and it is informative: far nearer the truth than the preset the file overrides
        assert abs(getattr(got, attr) / t - 1) < 0.1 * abs(getattr(before, attr) / t - 1)
    lo, hi = written["motor"]["coulomb_nm"]["interval"]
    assert lo <= TRUE.motor.coulomb_nm <= hi
    # the replay's bias on B that sets its 2.5 % resolution (shaft.METHOD_RESOLUTION;
    # the 1 % it had would have missed the truth here)
    b_error = written["rigid"]["damping_nms"]["value"] / truth.damping_nms - 1
    assert 0.01 < abs(b_error) < 0.025
    # the file says which physical values the groups were folded with (the base's)
    head = path.read_text().split("base =")[0]
    assert "[rigid] is folded into the physical values with the base's" in head
    assert "motor.orbit_radius_m" in head and "motor.actuator_mass_kg" in head


LEVER = {"lever_mass_kg": 0.015, "lever_length_m": 0.05}  # half Fig. 8's: G is 25 % lower


@pytest.mark.parametrize("load", ["none", "lever"])
def test_tune_on_the_file_crosses_over_at_13hz_on_the_true_motor(identified, tmp_path, load):
    """``tune --params`` on the written file, the header it writes, evaluated on the true
    motor: the crossover within 2 % of the 13 Hz asked for at rest and of the true motor's
    own design at every speed of the grid, every point verified. Unloaded, the integral
    controller's crossover (far below B/J_eq) rests on G/B, which the preset has within
    2 % of this motor's; under the lever, G/J counts and the preset's design crosses more
    than 20 % low: the file is what makes it right."""
    _, path = identified
    true, kind, speeds, grid = TRUE, "i", [], (0.0, 100.0, 200.0, 300.0, 400.0, 500.0)
    if load == "lever":  # the lever's speeds (Fig. 8): above 100 Hz the contact fails
        speeds, grid = ["--speeds", "0,50,100Hz"], (0.0, 50.0, 100.0)
        text = path.read_text() + "\n[load]\n" + "".join(f"{k} = {v}\n" for k, v in
                                                     (("lever_mass_kg", '"15 g"'),
                                                      ("lever_length_m", '"5 cm"')))  # fmt: skip
        path = tmp_path / "me_lever.toml"
        path.write_text(text)
        true, kind = TRUE.replace(load=LEVER), "pi"
    header = tmp_path / "pad_gains.h"
    assert main(["tune", "--bandwidth", "13Hz", "--params", str(path), "--controller", kind,
                 *speeds, "--header", str(header), "--quiet"]) == 0  # fmt: skip
    gains = {}
    for name in ("PAD_KI_V_PER_RAD", "PAD_KP_V_S_PER_RAD"):
        line = next(ln for ln in header.read_text().splitlines() if f"define {name} " in ln)
        gains[name] = float(re.search(rf"{name}\s+\(?([-+]?[0-9.]+(?:[eE][-+]?\d+)?)", line)[1])
    shipped = SpeedController.from_params(
        true, gains["PAD_KI_V_PER_RAD"], gains["PAD_KP_V_S_PER_RAD"]
    )
    on_true = verify(true, shipped, grid)
    assert all(pt.passed for pt in on_true)
    assert on_true[0].margins.crossover_w_rad_s / (2 * math.pi) == pytest.approx(13.0, rel=0.02)
    ideal = verify(true, tune(true, 13.0, controller=kind, speeds_hz=grid).controller, grid)
    assert len(on_true) == len(ideal) >= 3
    for pt, best in zip(on_true, ideal, strict=True):
        got, want = pt.margins.crossover_w_rad_s, best.margins.crossover_w_rad_s
        assert got == pytest.approx(want, rel=0.02), pt
    if load == "lever":
        c = tune(P.replace(load=LEVER), 13.0, controller="pi", speeds_hz=grid).controller
        on_preset = verify(true, SpeedController.from_params(true, c.ki_v_per_rad,
                                                             c.kp_v_s_per_rad), grid)  # fmt: skip
        assert on_preset[0].margins.crossover_w_rad_s / (2 * math.pi) < 0.8 * 13.0


def test_without_the_brake_g_and_b_are_conditional_and_the_run_does_not_pass(
    bench, tmp_path, capsys
):
    out = tmp_path / "nobrake.toml"
    logs = ["--log", str(bench / "step.csv"), "--log", str(bench / "step2.csv")]
    assert main(["identify", *logs, "-o", str(out)]) == 1
    last = capsys.readouterr().out.strip().splitlines()[-2]  # then "wrote …"
    assert last.startswith("NOT DETERMINED") and "known load" in last
    assert "rigid.inertia_kgm2" in last
    written = tomllib.loads(out.read_text())
    assert "inertia_kgm2" not in written["rigid"]  # not determined: not written
    for group in ("torque_constant_nm_per_v", "damping_nms"):
        assert written["rigid"][group]["status"] == f"conditional on {BASE_J_EQ}"
    assert written["motor"]["coulomb_nm"]["status"] == f"conditional on {BASE_J_EQ}"
    assert "NOT DETERMINED" in out.read_text().split("base =")[0]  # the header says so


def test_an_override_reaches_every_consumer(tmp_path):
    """A file with only the groups of the true motor is, to every consumer, the true motor:
    the plant's coefficients, the tuner's gains, the header, the contact margin, the
    simulator's run and a tolerance study's nominal motor; the preset (the file's base)
    is measurably different in each, so an ignored override fails here."""
    from pad_design.contact import contact_margins
    from pad_design.robustness import Tolerance, sample_motors
    from pad_design.simulation.drive import VectorDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    truth = rigid_coefficients(TRUE)
    text = params_file(
        P.replace(rigid={g: getattr(truth, a) for g, a in GROUPS.items()}, name="groups"),
        "test",
    )
    path = tmp_path / "groups.toml"
    path.write_text(text)
    over = load_params(path)
    assert over.rigid.is_set and "motor.orbit_radius_m" in over.rigid_basis()

    def outputs(params):
        result = tune(params, bandwidth_hz=13.0)
        ctrl = result.controller
        margin = contact_margins(params, ctrl, [100.0])[0]
        run = simulate(PadModel(params), VectorDrive(ctrl, 2 * math.pi * 0.3), 0.3)
        omega = run["omega"][:, 0]
        _, sample = sample_motors(params, [Tolerance("zeta_x", 0.019, 0.021)], 2)
        return {
            "J": rigid_coefficients(params).inertia_kgm2,
            "ki": ctrl.ki_v_per_rad,
            "contact_n": margin.fn_min_load_n,
            "speed": float(np.mean(omega[-400:])),
            "rise": float(np.argmax(omega > 0.5 * 2 * math.pi * 0.3)),
            "study_G": rigid_coefficients(sample[0]).torque_constant_nm_per_v,
        }

    got, want, base = outputs(over), outputs(TRUE), outputs(P)
    for key in got:
        assert got[key] == pytest.approx(want[key], rel=1e-6), key
    for key in ("J", "contact_n", "study_G"):
        assert abs(base[key] / want[key] - 1) > 0.1, key
    assert abs(base["ki"] / want["ki"] - 1) > 0.01  # the integral design rests on G/B
    # the header a user ships is the same but for the command, the set's hash and the CRC
    # over it: every gain, limit and threshold alike
    headers = []
    for params_path in (path, tmp_path / "true.toml"):
        if params_path.name == "true.toml":
            params_path.write_text(params_file(TRUE.replace(name="groups"), "test"))
        h = tmp_path / f"{params_path.stem}.h"
        args = ["tune", "--bandwidth", "13Hz", "--params", str(params_path), "--header"]
        assert main([*args, str(h), "--quiet"]) == 0
        headers.append([ln for ln in h.read_text().splitlines() if not any(
                            w in ln for w in ("SHA", "CRC32", "command:"))])  # fmt: skip
    assert headers[0] == headers[1]


def test_an_override_conflicting_with_the_physics_is_refused(tmp_path):
    """J_eq below what the ring alone reflects, a file setting N and G apart, a motor field
    the override fixes changed through replace: each a one-line error naming it."""
    ring = rigid_coefficients(P).inertia_kgm2 - P.motor.shaft_inertia_kgm2
    with pytest.raises(ParameterError, match=r"rigid\.inertia_kgm2.*ring's reflected"):
        P.replace(rigid={"inertia_kgm2": 0.5 * ring})
    over = P.replace(rigid={"torque_constant_nm_per_v": 3e-4})
    with pytest.raises(ParameterError, match="fixed by the override"):
        over.replace(motor={"force_factor_n_per_v": 0.1})
    with pytest.raises(ParameterError, match="fixed by the override"):  # a whole Motor
        over.replace(motor=replace(over.motor, force_factor_n_per_v=0.1))
    with pytest.raises(ParameterError, match="fixed by the override"):  # with another group
        over.replace(motor={"force_factor_n_per_v": 0.1}, rigid={"inertia_kgm2": 6e-7})
    with pytest.raises(ParameterError, match="fixed by the override"):  # a group added now
        P.replace(motor={"viscous_nms": 2e-4}, rigid={"damping_nms": 3e-4})
    # a field no override fixes moves freely, and the override still holds
    moved = over.replace(motor={"orbit_radius_m": 20e-6})
    assert rigid_coefficients(moved).torque_constant_nm_per_v == pytest.approx(3e-4)
    assert over.physical().replace(motor={"force_factor_n_per_v": 0.1}).rigid.is_set is False
    path = tmp_path / "both.toml"
    path.write_text(
        '[motor]\nforce_factor_n_per_v = "0.2 N/V"\n'
        '[rigid]\ntorque_constant_nm_per_v = "3e-4 N*m/V"\n'
    )
    with pytest.raises(ParameterError, match=r"disagrees with rigid\.torque_constant"):
        load_params(path)
    # agreeing ones load (identify writes both when the FRFs split G into N and ρ)
    n = 3e-4 / (P.motor.gear_ratio * P.motor.orbit_radius_m)
    path.write_text(
        f'[motor]\nforce_factor_n_per_v = "{n:.6g} N/V"\n'
        '[rigid]\ntorque_constant_nm_per_v = "3e-4 N*m/V"\n'
    )
    assert rigid_coefficients(load_params(path)).torque_constant_nm_per_v == pytest.approx(3e-4)


def test_the_mass_split_no_result_rests_on(tmp_path):
    """identify leaves the split of M_T into M and M_s to the base and still says PASS
    (result.INERT_CONDITIONS): no equation takes M or M_s apart. Two motors with the same
    M_T split 1:2 and 2:1 give the same plant coefficients, contact margin and simulated run,
    under vector control and in open loop (the free ring included)."""
    from pad_design.contact import contact_margins
    from pad_design.identification.result import BASE_SPLIT, INERT_CONDITIONS
    from pad_design.simulation.drive import OpenLoopDrive, VectorDrive
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel

    assert BASE_SPLIT in INERT_CONDITIONS
    m_t = P.motor.total_mass_kg
    a = P.replace(motor={"actuator_mass_kg": m_t / 3, "ring_mass_kg": 2 * m_t / 3})
    b = P.replace(motor={"actuator_mass_kg": 2 * m_t / 3, "ring_mass_kg": m_t / 3})
    ctrl = tune(a, bandwidth_hz=13.0).controller
    assert tune(b, bandwidth_hz=13.0).controller.ki_v_per_rad == ctrl.ki_v_per_rad
    assert contact_margins(a, ctrl, [100.0, 400.0]) == contact_margins(b, ctrl, [100.0, 400.0])
    open_loop = OpenLoopDrive(5.0, 300.0, P.drive.sample_time_s, 178)
    for drive in (VectorDrive(ctrl, 2 * math.pi * 1.0), open_loop):
        runs = [simulate(PadModel(p), drive, 0.1) for p in (a, b)]
        assert runs[0].contact_losses[0] == runs[1].contact_losses[0]
        np.testing.assert_allclose(runs[0]["omega"], runs[1]["omega"], rtol=1e-9, atol=1e-12)
        assert np.max(np.abs(runs[0]["omega"])) > 0.5  # the shaft turned
    # and the free ring is in the second run: a 300 Hz step at 5 V loses the contact
    assert runs[0].contact_losses[0] > 0


@pytest.mark.parametrize(
    ("entry", "needle"),
    [
        ('torque_constant_nm_per_v = "nan N*m/V"', "torque_constant_nm_per_v"),
        ('torque_constant_nm_per_v = "-3e-4 N*m/V"', "outside the allowed range"),
        ('torque_constant_nm_per_v = "0 N*m/V"', "outside the allowed range"),
        ('torque_constant_nm_per_v = "3e-4 N/V"', "N·m/V"),
        ("inertia_kgm2 = 4e-7", "inertia_kgm2"),
        ('damping_nms = { value = 1e-4, unit = "N*m*s", interval = [2e-4, 1e-4] }', "interval"),
        ('damping_nms = { value = 1e-4, unit = "N*m*s", status = 3 }', "status"),
        ('damping_nms = "1e-9 N*m*s"', "below the benders' reflected"),
        ('stiffness = "1 N/m"', "unknown key"),
    ],
)
def test_a_bad_rigid_entry_is_one_line_and_exit_2(tmp_path, capsys, entry, needle):
    path = tmp_path / "bad.toml"
    path.write_text(f"[rigid]\n{entry}\n")
    with pytest.raises(ParameterError, match=re.escape(needle)):
        load_params(path)
    header = tmp_path / "pad_gains.h"
    header.write_text("keep me")
    args = ["tune", "--bandwidth", "13Hz", "--params", str(path), "--header", str(header)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle.split()[0] in err
    assert header.read_text() == "keep me"
