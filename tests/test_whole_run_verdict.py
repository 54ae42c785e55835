"""simulate's tracking verdict over the whole run (issue 27, item 3).

The speed is judged tooth by tooth after the run settles, not as one mean over the last
turn: a lever run that swings 0.6–1.7× within each turn is not "tracking" however its
mean comes out, and the verdict does not move with the lever's zero angle.
"""

import math

import numpy as np
import pytest

from pad_design.cli.main import main
from pad_design.params import preset
from pad_design.params_toml import params_file
from pad_design.simulation.drive import VectorDrive
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.simulation.report import SPEED_BAND, pullout_report, speed_through_run
from pad_design.tuning import tune

K = 178


@pytest.mark.parametrize(("ripple", "turn_hz"), [(0.05, 0.5), (0.3, 0.5), (0.3, 20.0)])
def test_the_tooth_speed_of_a_closed_form_ripple(ripple, turn_hz):
    """θ = Ω t + (aΩ/ω) sin ωt: the speed 1 + a cos ωt of Ω; over a tooth's window w the
    mean is 1 + a sinc(ωw/2) cos(ω(t − w/2)), so the extremes are 1 ± a·sinc(ωw/2), and the
    run settles where that first comes within the band."""
    omega = 3.53  # 100 Hz electric
    w_l = 2 * math.pi * turn_hz
    t = np.arange(0, 4.0, 1 / 4000)
    theta = omega * t + ripple * omega / w_l * np.sin(w_l * t)
    settled, lo, hi, t_worst, th_worst = speed_through_run(t, theta, omega, K)
    window = 2 * math.pi / (K * omega)
    x = w_l * window / 2
    amp = ripple * math.sin(x) / x
    assert lo == pytest.approx(1 - amp, abs=2e-4) and hi == pytest.approx(1 + amp, abs=2e-4)
    assert abs(np.interp(t_worst, t, theta) - th_worst) < 1e-9
    # settled where the closed form first comes within the band
    tt = t[t >= t[0] + window]
    inside = np.abs(amp * np.cos(w_l * (tt - window / 2))) <= SPEED_BAND
    assert settled == pytest.approx(tt[np.argmax(inside)], abs=2 / 4000)


def test_a_run_that_never_reaches_the_band_has_not_settled():
    t = np.arange(0, 1.0, 1 / 4000)
    out = speed_through_run(t, 0.5 * 3.53 * t, 3.53, K)  # half the target throughout
    assert all(math.isnan(x) for x in out)


def _lever(zero_rad):
    return preset().replace(
        load={"lever_mass_kg": 0.03, "lever_length_m": 0.05, "lever_zero_angle_rad": zero_rad}
    )


@pytest.mark.parametrize("zero_rad", [0.0, math.pi / 2])
def test_a_lever_run_is_judged_through_every_turn_whatever_its_zero(zero_rad):
    """Fig. 8's lever at 100 Hz electric for two turns: the default PI fails "does not hold
    the speed" with either zero (its mean over the last turn can still be within 5 %); the
    speed-band design passes with either, the worst tooth within ±10 %."""
    params = _lever(zero_rad)
    target = 2 * math.pi * 100.0 / K
    duration = 0.5 + 2 * 2 * math.pi / target
    verdicts = {}
    for band in (None, 0.10):
        ctrl = tune(params, 13.0, controller="pi", speeds_hz=(0.0, 100.0), speed_band=band)
        run = simulate(PadModel(params), VectorDrive(ctrl.controller, target), duration)
        rep = pullout_report(run, load=params.load)
        assert rep.lever_peak_reached  # the run passed the lever's worst angle
        verdicts[band] = rep
    loose, held = verdicts[None], verdicts[0.10]
    assert not loose.tracking and not loose.pulled_out
    assert any("does not hold the speed" in r for r in loose.reasons)
    assert loose.speed_ratio_max > 1.3 and loose.speed_ratio_min < 0.7
    assert held.passed and held.tracking
    assert 1 - SPEED_BAND <= held.speed_ratio_min <= held.speed_ratio_max <= 1 + SPEED_BAND
    assert "every tooth" in held.format()


def test_a_vd_that_leaves_vq_no_room_is_refused(tmp_path, capsys):
    """Fig. 7 typed with the preset's circle limiting: V_d 50 V at the 50 V limit leaves V_q
    0 V; refused in one line naming both and the fix. With channel limiting it runs."""
    csv = tmp_path / "run.csv"
    csv.write_text("keep me")
    args = ["simulate", "--vd", "50V", "--frequency", "500Hz", "--csv", str(csv)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "V_q a limit of 0 V" in err and "channel" in err
    assert csv.read_text() == "keep me"
    path = tmp_path / "channel.toml"
    path.write_text(params_file(preset().replace(drive={"limit_strategy": "channel"}), "t"))
    rc = main(["simulate", "--params", str(path), "--vd", "50V", "--frequency", "500Hz",
               "--duration", "0.2s", "--quiet"])  # fmt: skip
    assert rc in (0, 1) and "V_q a limit" not in capsys.readouterr().err


def test_a_vq_limit_below_the_load_is_said_with_the_numbers(capsys):
    """A 30 g lever at 5 cm (14.7 mN·m) with V_d 45 V: V_q's limit (21.8 V) is below the V_q
    its peak needs at the run's speed (the sampled plant's operating point, B·Ω and the
    hold included: more than m g L/G = 39.7 V); simulate says so before it runs. With the
    preset's V_d = 10 V (limit 49 V) it does not."""
    import re

    main(["simulate", "--load", "lever:mass=30g,length=5cm", "--vd", "45V", "--duration",
          "0.2s", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    need = float(re.search(r"needs V_q ([0-9.]+) V", err)[1])
    assert 39.7 < need < 45 and "above the V_q limit 21.8 V" in err
    main(["simulate", "--load", "lever:mass=30g,length=5cm", "--duration", "0.2s", "--quiet"])
    assert "needs V_q" not in capsys.readouterr().err


def test_speed_band_in_open_loop_is_refused(capsys):
    assert main(["simulate", "--mode", "open", "--speed-band", "10%", "--duration", "0.1s"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--speed-band" in err and "--mode open" in err
