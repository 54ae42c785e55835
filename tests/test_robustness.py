"""Tolerance studies (``pad-design robustness``): sampling, batching, yield, sensitivities.

The yield of a one-parameter study is checked against the boundary found independently
(brentq on the contact margin of :func:`pad_design.contact.contact_margins`); the batched
scenario runs against single runs of the same motors; the Latin-hypercube property
against its definition.
"""

import math
import re
import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

from pad_design.cli.main import main
from pad_design.contact import contact_margins
from pad_design.errors import InputError
from pad_design.params import load_params, preset
from pad_design.robustness import (
    DEFAULT_WIDTH,
    LEVER,
    SCENARIOS,
    Tolerance,
    default_tolerances,
    parse_tolerance,
    robustness_study,
    sample_motors,
)
from pad_design.simulation.drive import VectorDrive, tuned_controller
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import pullout_report
from pad_design.tuning import tune
from pad_design.verification import DEFAULT_SPEEDS_HZ

P = preset()


def test_default_tolerances_follow_the_preset_values_provenance():
    from importlib import resources

    raw = tomllib.loads(resources.files("pad_design.data").joinpath("pad7344.toml").read_text())
    for t in default_tolerances(P):
        value = getattr(P.motor, t.name)
        width = DEFAULT_WIDTH[raw["motor"][t.name]["source"]]
        assert (t.lo, t.hi) == pytest.approx((value * (1 - width), value * (1 + width)))
    by = {t.name: t for t in default_tolerances(P)}
    assert by["f_x_hz"].hi / P.motor.f_x_hz == pytest.approx(1.02)  # paper: tight
    assert by["shaft_inertia_kgm2"].hi / P.motor.shaft_inertia_kgm2 == pytest.approx(1.3)


def test_tolerance_specs_and_their_errors():
    t = parse_tolerance("force_factor_n_per_v=±15%", P)
    assert (t.lo, t.hi) == pytest.approx((0.85 * 0.1203, 1.15 * 0.1203))
    t = parse_tolerance("orbit_radius_m=±2um", P)
    assert (t.lo, t.hi) == pytest.approx((15.3e-6, 19.3e-6))
    t = parse_tolerance("zeta_x=0.01..0.05", P)
    assert (t.lo, t.hi) == (0.01, 0.05)
    for bad, needle in (
        ("gear_ratio=±1%", "not one of"),
        ("zeta_x", "expected"),
        ("zeta_x=0.05..0.01", "lo ≤ hi"),
        ("zeta_x=±150%", "[0, 100)"),
    ):
        with pytest.raises(InputError, match=re.escape(needle)):
            parse_tolerance(bad, P)


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_samples_fill_the_box_and_lhs_stratifies(method):
    tol = default_tolerances(P)
    x, sets = sample_motors(P, tol, 64, method=method, seed=3)
    lo = np.array([t.lo for t in tol])
    hi = np.array([t.hi for t in tol])
    assert x.shape == (64, len(tol)) and np.all(x >= lo) and np.all(x <= hi)
    assert sets[5].motor.zeta_x == x[5, [t.name for t in tol].index("zeta_x")]
    if method == "lhs":  # one sample in each of the 64 strata of every dimension
        strata = np.floor((x - lo) / (hi - lo) * 64).astype(int)
        for j in range(len(tol)):
            assert sorted(strata[:, j]) == list(range(64))


def test_a_batch_of_different_motors_is_each_motors_own_run():
    """PadModel(motors=...) integrates each member with its own motor, bit for bit."""
    ctrl = tune(P, bandwidth_hz=13.0).controller
    _, sets = sample_motors(P, default_tolerances(P), 3, seed=1)
    batch = simulate(PadModel(P, 3, motors=[s.motor for s in sets]), VectorDrive(ctrl, 17.0), 0.2)
    for i, s in enumerate(sets):
        one = simulate(PadModel(s), VectorDrive(ctrl, 17.0), 0.2)
        assert np.array_equal(one["theta"][:, 0], batch["theta"][:, i])
        assert one.min_normal_force_n[0] == batch.min_normal_force_n[i]


def test_a_one_parameter_study_yields_what_its_boundary_says():
    """N varied alone over a range where the contact margin crosses its 0.02 N limit: the
    yield is the fraction of the range above the boundary, found by brentq on the contact
    margin (exact to one stratum for a Latin hypercube); the sensitivity is all N's."""
    lo, hi = 0.05, 0.11
    ctrl = tune(P, bandwidth_hz=13.0).controller

    def excess(n):
        m = P.replace(motor={"force_factor_n_per_v": n})
        return min(c.margin_load_n for c in contact_margins(m, ctrl, DEFAULT_SPEEDS_HZ)) - 0.02

    boundary = brentq(excess, lo, hi, xtol=1e-7)
    expected = (hi - boundary) / (hi - lo)
    assert 0.2 < expected < 0.8  # the range straddles the boundary
    tol = [Tolerance("force_factor_n_per_v", lo, hi), Tolerance("coulomb_nm", 2e-4, 4e-4)]
    n = 64
    res = robustness_study(P, samples=n, tolerances=tol, scenarios=(), seed=2)
    assert abs(res.yield_fraction - expected) <= 1 / n + 1e-9
    low, high = res.yield_interval()
    assert low < expected < high
    assert not res.passed["contact"][np.argmin(res.sample[:, 0])]
    sens = res.sensitivities()["contact_margin_n"]
    assert sens["force_factor_n_per_v"] > 0.8 and sens["coulomb_nm"] < 0.2
    worst = res.worst(1)[0]
    assert res.score()[worst] == res.score().min() and "contact" in res.failed(worst)
    assert res.sample[worst, 0] < boundary


def test_the_lever_scenario_batched_agrees_with_single_runs_and_reaches_the_peak():
    """Fig. 8's lever at 100 Hz, V_d 10 V on eight motors with ρ from 12 to 30 µm: the
    batch's verdicts are those of single runs of the same motors, some carry the lever past
    its peak and some lose the contact."""
    tol = [Tolerance("orbit_radius_m", 12e-6, 30e-6)]
    res = robustness_study(P, samples=8, tolerances=tol, scenarios=("lever_100hz",), seed=4)
    ok = res.passed["lever_100hz"]
    assert ok.any() and not ok.all()
    assert np.all(res.reached["lever_100hz"][ok])
    scenario = SCENARIOS[0]
    nominal = P.replace(load=LEVER, drive={"vd_setpoint_v": scenario.vd_v})
    ctrl, _ = tuned_controller(nominal, 13.0, controller="pi")
    ref = 2 * math.pi * scenario.frequency_hz / P.motor.gear_ratio
    for i in (int(np.flatnonzero(ok)[0]), int(np.flatnonzero(~ok)[0])):
        one = nominal.replace(motor={"orbit_radius_m": float(res.sample[i, 0])})
        run = simulate(
            PadModel(one),
            VectorDrive(ctrl, lambda t: ref * min(t / scenario.ramp_s, 1.0)),
            scenario.duration_s,
            record_every=8,
        )
        rep = pullout_report(run, 0, target_speed_rad_s=ref, load=LEVER)
        alone = rep.lever_peak_reached and rep.teeth_slipped == 0 and run.contact_losses[0] == 0
        assert alone == ok[i]


def test_robustness_cli_writes_every_output_and_the_worst_motors_load(tmp_path, capsys):
    args = [
        "robustness",
        "--samples",
        "16",
        "--scenarios",
        "none",
        "--only",
        "--tolerance",
        "force_factor_n_per_v=0.05N/V..0.11N/V",
        "--csv",
        str(tmp_path / "motors.csv"),
        "--json",
        str(tmp_path / "study.json"),
        "--worst",
        "2",
        "--worst-dir",
        str(tmp_path / "worst"),
        "--min-yield",
        "100%",
    ]
    assert main(args) == 1  # some motors fail the contact margin
    out = capsys.readouterr().out
    assert "yield" in out and "95 % interval" in out and "below --min-yield" in out
    lines = (tmp_path / "motors.csv").read_text().splitlines()
    assert len(lines) == 17 and lines[0].startswith("motor,force_factor_n_per_v")
    files = sorted((tmp_path / "worst").iterdir())
    assert len(files) == 2
    worst = load_params(files[0])
    assert 0.05 <= worst.motor.force_factor_n_per_v <= 0.11
    assert main([*args[:-2], "--min-yield", "0%"]) == 0
    capsys.readouterr()
    assert main(["robustness", "--tolerance", "nope=1%"]) == 2
    assert "not one of" in capsys.readouterr().err
    assert main(["robustness", "--samples", "1"]) == 2
    assert main(["robustness", "--scenarios", "lever_1hz"]) == 2


def test_tune_for_yield_finds_the_edge_of_the_target_on_the_same_motors():
    """The bandwidth returned meets the target yield and the next bandwidth tried above it,
    within the resolution, does not (the bisection's own evaluations, the same motors)."""
    from pad_design.robustness import tune_for_yield

    tol = [Tolerance("shaft_inertia_kgm2", 1e-7, 1.2e-6), Tolerance("viscous_nms", 5e-5, 3e-4)]
    found = tune_for_yield(P, 0.9, samples=16, tolerances=tol, low_hz=5.0, high_hz=60.0)
    tried = dict(found.tried)
    assert tried[found.bandwidth_hz] >= 0.9
    above = min(bw for bw in tried if bw > found.bandwidth_hz)
    assert tried[above] < 0.9 and above - found.bandwidth_hz <= 0.25
    assert 5.0 < found.bandwidth_hz < 60.0
    assert found.study.bandwidth_hz == found.bandwidth_hz


def test_robustness_cli_target_yield(capsys):
    args = ["robustness", "--samples", "8", "--scenarios", "none", "--only", "--tolerance"]
    args += ["shaft_inertia_kgm2=1e-7kg*m2..1.2e-6kg*m2", "--target-yield", "90%"]
    assert main([*args, "--bandwidth", "60Hz"]) == 0
    out = capsys.readouterr().out
    assert "largest bandwidth with a yield ≥ 90.0%" in out and "bandwidth" in out
    assert main([*args[:-2], "--target-yield", "0"]) == 2
