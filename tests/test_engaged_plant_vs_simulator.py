"""The linear engaged plant against the nonlinear simulator's measured response, at every speed.

One model: :mod:`pad_design.plant` linearises the sampled drive on the engaged rigid
model (13), which is what :class:`~pad_design.simulation.model.PadModel` integrates
while in contact. These tests measure the simulator (sine injection, least squares
over whole periods) and compare. The operating V_d is 15 V so that the contact holds
inside every hold up to 700 Hz electric (checked in each run: a run that lost contact
would compare something else).
"""

import itertools
import math

import numpy as np
import pytest

from pad_design.contact import hold_margins, smallest_vd
from pad_design.controller import SpeedController
from pad_design.loop import DiscreteLoop
from pad_design.params import preset
from pad_design.sampled_plant import operating_point, sampled_plant_matrices
from pad_design.simulation.drive import VectorDrive, VqDrive
from pad_design.simulation.integrate import simulate
from pad_design.simulation.model import PadModel
from pad_design.tuning import tune

P0 = preset()
K = P0.motor.gear_ratio
TS = P0.drive.sample_time_s
CPR = P0.drive.counts_per_rev
VD = 15.0
SPEEDS_HZ = (0.0, 100.0, 300.0, 500.0, 700.0)


def params_at(f_e_hz: float, vd_v: float = VD):
    """The preset at V_d; Coulomb friction off at standstill (no small-signal slope there)."""
    p = P0.replace(drive={"vd_setpoint_v": vd_v})
    return p.replace(motor={"coulomb_nm": 0.0}) if f_e_hz == 0 else p


def phasor(t, y, f_hz, t_on, window_s):
    sel = (t >= t_on) & (t < t_on + window_s - 1e-12)
    z = np.exp(-2j * math.pi * f_hz * t[sel])
    return np.sum((y[sel] - y[sel].mean()) * z)


def spread_angles(n: int, cpr: int = CPR) -> np.ndarray:
    """n shaft angles stratified over one electric period and, at once, over one count."""
    pos = np.floor(np.arange(n) / n * cpr / K)
    return (pos + (np.arange(n) + 0.5) / n) * 2 * math.pi / cpr


# ------------------------------------------------------------------ open loop, 1–190 Hz
OPEN_F_HZ = np.array([1.0, 3.0, 10.0, 30.0, 70.0, 150.0, 190.0])  # 200 Hz = 2 f_e at 100 Hz
OPEN_T_ON, OPEN_WIN = 0.1, 1.0
#: tooth phases each measurement is repeated at: the linear plant is the engaged model with
#: its periodic terms (the x/y asymmetry, the mesh's transmission error) averaged over a
#: tooth, and verification bounds those terms by the small-gain index γ. Moving, the rotor
#: sweeps every phase in each run; the phases average what one start would leave.
OPEN_PHASES = 2


@pytest.fixture(scope="module", params=SPEEDS_HZ, ids=lambda f: f"{f:g}Hz")
def open_loop_run(request):
    f_e = request.param
    p = params_at(f_e)
    if f_e == 0:  # parked, the rotor sits in the periodic terms' detent: measured on its own
        # (test_the_parked_rotor_sits_in_the_mesh_detent_the_small_gain_index_bounds)
        p = p.replace(motor={"f_y_hz": p.motor.f_x_hz, "transmission_error_rad": 0.0})
    op = operating_point(p, 2 * math.pi * f_e, VD)
    n = OPEN_F_HZ.size
    amp_q = 1.0 if f_e == 100 else 2.0  # at 100 Hz 2 V would reverse the shaft (friction)
    amp_d = 1.0

    def wave(t):
        return (
            np.sin(2 * math.pi * OPEN_F_HZ * (t - OPEN_T_ON)) if t >= OPEN_T_ON else 0 * OPEN_F_HZ
        )

    def vq(t):
        return op.vq_v + np.tile(np.concatenate([amp_q * wave(t), 0 * OPEN_F_HZ]), OPEN_PHASES)

    def vd(t):
        return op.vd_v + np.tile(np.concatenate([0 * OPEN_F_HZ, amp_d * wave(t)]), OPEN_PHASES)

    drive = VqDrive(SpeedController.from_params(p, 0.0, vd_v=VD), vq, vd)
    theta0 = np.repeat(np.arange(OPEN_PHASES) / OPEN_PHASES * 2 * math.pi / K, 2 * n)
    res = simulate(
        PadModel(p, 2 * n * OPEN_PHASES),
        drive,
        OPEN_T_ON + OPEN_WIN + TS,
        theta0_rad=theta0,
        omega0_rad_s=op.omega_sample_rad_s,
    )
    return f_e, p, op, res, amp_q, amp_d


def test_open_loop_vq_to_speed_and_vd_to_normal_force_match_the_linear_plant(open_loop_run):
    f_e, p, _op, res, amp_q, amp_d = open_loop_run
    t = res.t_s
    n = OPEN_F_HZ.size
    # the scenario: engaged throughout the measurement, no tooth slipped, at the speed
    window = t >= OPEN_T_ON
    assert np.all(res["f_n"][window] > 0) and np.all(res.teeth_slipped_abs == 0)
    mean_speed = (res["theta"][-1] - res["theta"][0]) / (t[-1] - t[0])
    assert mean_speed == pytest.approx(2 * math.pi * f_e / K, rel=0.02, abs=0.1)
    plant = sampled_plant_matrices(p, 2 * math.pi * f_e, vd_v=VD)
    w = 2 * math.pi * OPEN_F_HZ
    lin_q, lin_d = plant.response("omega", "v_q", w), plant.response("f_n", "v_d", w)
    for i, f in enumerate(OPEN_F_HZ):
        u = np.where(t >= OPEN_T_ON, np.sin(2 * math.pi * f * (t - OPEN_T_ON)), 0.0)
        u_ph = phasor(t, u, f, OPEN_T_ON, OPEN_WIN)
        cols = 2 * n * np.arange(OPEN_PHASES)  # the same input at each tooth phase
        h_q = np.mean(
            [phasor(t, res["omega"][:, c + i], f, OPEN_T_ON, OPEN_WIN) for c in cols]
        ) / (amp_q * u_ph)
        h_d = np.mean(
            [phasor(t, res["f_n_mean"][:, c + n + i], f, OPEN_T_ON, OPEN_WIN) for c in cols]
        ) / (amp_d * u_ph)
        for name, ratio in (("V_q→Ω", h_q / lin_q[i]), ("V_d→F_N", h_d / lin_d[i])):
            where = f"{name} at {f:g} Hz, f_e = {f_e:g} Hz"
            assert abs(20 * np.log10(abs(ratio))) < 0.5, where
            assert abs(np.degrees(np.angle(ratio))) < 3.0, where


def test_faster_output_is_the_same_model_in_plant_and_simulator():
    """With 4 output updates per period at 500 Hz electric: V_q → Ω within 0.5 dB and 3°."""
    f_e, m = 500.0, 4
    p = params_at(f_e).replace(drive={"output_updates": m})
    op = operating_point(p, 2 * math.pi * f_e, VD)
    f_hz = np.array([10.0, 30.0, 150.0])

    def vq(t):
        return op.vq_v + (np.sin(2 * math.pi * f_hz * (t - OPEN_T_ON)) if t >= OPEN_T_ON else 0)

    drive = VqDrive(SpeedController.from_params(p, 0.0, vd_v=VD), vq)
    res = simulate(
        PadModel(p, f_hz.size),
        drive,
        OPEN_T_ON + OPEN_WIN + TS,
        omega0_rad_s=op.omega_sample_rad_s,
    )
    t = res.t_s
    assert np.all(res["f_n"][t >= OPEN_T_ON] > 0)
    lin = sampled_plant_matrices(p, 2 * math.pi * f_e, vd_v=VD).response(
        "omega", "v_q", 2 * math.pi * f_hz
    )
    one = sampled_plant_matrices(params_at(f_e), 2 * math.pi * f_e, vd_v=VD)
    lin_one = one.response("omega", "v_q", 2 * math.pi * f_hz)
    for i, f in enumerate(f_hz):
        u = np.where(t >= OPEN_T_ON, np.sin(2 * math.pi * f * (t - OPEN_T_ON)), 0.0)
        h = phasor(t, res["omega"][:, i], f, OPEN_T_ON, OPEN_WIN) / phasor(
            t, u, f, OPEN_T_ON, OPEN_WIN
        )
        ratio = h / lin[i]
        assert abs(20 * np.log10(abs(ratio))) < 0.5 and abs(np.degrees(np.angle(ratio))) < 3.0
    assert abs(lin[0]) > 1.05 * abs(lin_one[0])  # the shorter hold gives back the sinc


def test_the_gain_falls_with_speed_as_the_hold_predicts():
    """The V_q → mean-speed DC gain falls with speed (sinc and the hold's damping), not rises.

    Closed form (module docstring of pad_design.plant): G·sinc(a) / (B + G V_q0 k S)
    with a = ω_e T_s/2 and S = (2/T_s)(sin a/ω_e² − (T_s/2) cos a/ω_e).
    """
    from pad_design.model import rigid_coefficients

    rc = rigid_coefficients(P0)
    g, b = rc.torque_constant_nm_per_v, rc.damping_nms
    gains = []
    for f_e in (100.0, 300.0, 500.0, 700.0):
        w_e = 2 * math.pi * f_e
        plant = sampled_plant_matrices(P0, w_e)
        w = np.array([2 * math.pi * 0.01])
        dc = plant.response("theta", "v_q", w)[0] * (1 - np.exp(-1j * w[0] * TS)) / TS
        a = w_e * TS / 2
        s = (2 / TS) * (math.sin(a) / w_e**2 - (TS / 2) * math.cos(a) / w_e)
        closed = g * math.sin(a) / a / (b + g * plant.operating.vq_v * K * s)
        assert abs(dc) == pytest.approx(closed, rel=0.01)
        gains.append(abs(dc))
    assert all(x > y for x, y in itertools.pairwise(gains))
    assert gains[-1] < 0.9 * g / b


def test_the_parked_rotor_sits_in_the_mesh_detent_the_small_gain_index_bounds():
    """At standstill under vector control the rotor parks in a detent: the vector is placed
    at kθ while the ring sits at A(θ) = kθ + ε sin(kθ + φ_ε), so V_d makes a torque
    −G V_d ε sin(kθ + φ_ε), a spring of stiffness kGεV_d — the mesh stiffness that the
    small-gain index γ adds to the asymmetry's (pad_design.plant.mesh_stiffness_nm_per_rad).
    Measured small-signal (a 2 048× finer encoder, so that counts do not dither the
    detent; equal axes, so that the mesh is the only periodic term): the simulator's
    V_q → Ω is the linear sampled plant closed by that spring, within 0.5 dB and 3°, and
    at 1–3 Hz it is far (> 6 dB) from the plant without it. The rotor parks where the
    spring is stable, kθ + φ_ε ≡ 0 (a sign error in the mesh would park it at π).
    (Coulomb friction is off here, as at every standstill point of these tests: with the
    preset's 0.3 mN·m, far above G V_d ε ≈ 37 µN·m, a real rotor sticks where it stops.)"""
    from pad_design.plant import mesh_stiffness_nm_per_rad

    p = params_at(0.0).replace(
        motor={"f_y_hz": P0.motor.f_x_hz},
        # as fine as the firmware step's uint32 (counts mod CPR)·k allows
        drive={"encoder_ppr": P0.drive.encoder_ppr * 512, "counter_bits": 32},
    )
    assert p.motor.transmission_error_rad > 0
    f_hz = np.array([1.0, 3.0, 10.0, 30.0, 70.0])
    t_on, win, amp = 0.3, 1.0, 0.02  # 0.02 V: the shaft moves < 0.2 rad electric

    def vq(t):
        return amp * np.sin(2 * math.pi * f_hz * (t - t_on)) if t >= t_on else 0 * f_hz

    drive = VqDrive(SpeedController.from_params(p, 0.0, vd_v=VD), vq, VD)
    # start a quarter period off the detent: the rotor rolls into it before t_on
    phase = p.motor.transmission_error_phase_rad
    theta0 = (0.5 * math.pi - phase) / K
    res = simulate(PadModel(p, f_hz.size), drive, t_on + win + TS, theta0_rad=theta0)
    t = res.t_s
    assert np.all(res.teeth_slipped_abs == 0) and np.all(res["f_n"] > 0)
    moved = np.ptp(res["theta"][t >= t_on], axis=0) * K
    assert np.all(moved < 0.4)  # small-signal: a fraction of a radian electric
    parked = np.angle(np.exp(1j * (K * res["theta"][np.searchsorted(t, t_on), :] + phase)))
    assert np.all(np.abs(parked) < 0.05)  # rolled from a quarter period into the stable point
    k_det = mesh_stiffness_nm_per_rad(p, VD, 0.0)
    plant = sampled_plant_matrices(p, 0.0, vd_v=VD)
    w = 2 * math.pi * f_hz
    p_wv, p_wt = plant.response("omega", "v_q", w), plant.response("omega", "t_load", w)
    p_tv, p_tt = plant.response("theta", "v_q", w), plant.response("theta", "t_load", w)
    with_detent = p_wv - k_det * p_wt * p_tv / (1 + k_det * p_tt)  # t_load = −k_det θ
    for i, f in enumerate(f_hz):
        u = np.where(t >= t_on, np.sin(2 * math.pi * f * (t - t_on)), 0.0)
        h = phasor(t, res["omega"][:, i], f, t_on, win) / (amp * phasor(t, u, f, t_on, win))
        ratio = h / with_detent[i]
        assert abs(20 * np.log10(abs(ratio))) < 0.5, f"{f:g} Hz"
        assert abs(np.degrees(np.angle(ratio))) < 3.0, f"{f:g} Hz"
        if f <= 3.0:  # the detent is what was measured: the plant alone is far off
            assert abs(20 * np.log10(abs(h / p_wv[i]))) > 6.0


# ------------------------------------------------------------------ closed loop
CLOSED_F_HZ = np.array([6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 20.0, 24.0])
CLOSED_T_ON, CLOSED_WIN, CLOSED_AMP = 0.15, 0.5, 2.0


def _crossing(f_hz, mag):
    """First downward crossing of |x| = 1, interpolated in log-log."""
    i = np.flatnonzero((mag[:-1] >= 1) & (mag[1:] < 1))[0]
    a = np.log(mag[i]) / (np.log(mag[i]) - np.log(mag[i + 1]))
    return float(np.exp(np.log(f_hz[i]) + a * (np.log(f_hz[i + 1]) - np.log(f_hz[i]))))


@pytest.mark.parametrize("f_e", SPEEDS_HZ, ids=lambda f: f"{f:g}Hz")
def test_tune_crossover_and_bandwidth_are_the_simulators(f_e):
    p = params_at(f_e)
    result = tune(p, 13.0, speeds_hz=(f_e,))
    point = result.points[0]
    w0 = 2 * math.pi * f_e / K
    op = operating_point(p, 2 * math.pi * f_e, VD)

    def ref(t):
        s = np.sin(2 * math.pi * CLOSED_F_HZ * (t - CLOSED_T_ON)) if t >= CLOSED_T_ON else 0
        return w0 + CLOSED_AMP * s * np.ones(CLOSED_F_HZ.size)

    res = simulate(
        PadModel(p, CLOSED_F_HZ.size),
        VectorDrive(result.controller, ref),
        CLOSED_T_ON + CLOSED_WIN + TS,
        omega0_rad_s=op.omega_sample_rad_s,
    )
    t = res.t_s
    assert np.all(res["f_n"][t >= 0.01] > 0) and np.all(res.teeth_slipped_abs == 0)
    speed = np.vstack([np.zeros((1, CLOSED_F_HZ.size)), np.diff(res["theta"], axis=0) / TS])
    t_cl = []
    for i, f in enumerate(CLOSED_F_HZ):
        u = np.where(t >= CLOSED_T_ON, np.sin(2 * math.pi * f * (t - CLOSED_T_ON)), 0.0)
        t_cl.append(
            phasor(t, speed[:, i], f, CLOSED_T_ON, CLOSED_WIN)
            / (CLOSED_AMP * phasor(t, u, f, CLOSED_T_ON, CLOSED_WIN))
        )
    t_cl = np.array(t_cl)
    loop_sim = t_cl / (1 - t_cl)  # Ω_meas/Ω_ref = L/(1 + L)
    fc_sim = _crossing(CLOSED_F_HZ, np.abs(loop_sim))
    bw_sim = _crossing(CLOSED_F_HZ, np.abs(t_cl) * math.sqrt(2))
    assert point.margins.crossover_w_rad_s / (2 * math.pi) == pytest.approx(fc_sim, rel=0.10)
    assert point.margins.bandwidth_w_rad_s / (2 * math.pi) == pytest.approx(bw_sim, rel=0.10)


def _ensemble_step(f_e, step_rad_s=4.0, n=16, t_on=0.05, duration=0.25, p=None):
    p = params_at(f_e) if p is None else p
    result = tune(p, 13.0, speeds_hz=(f_e,))
    w0 = 2 * math.pi * f_e / K
    op = operating_point(p, 2 * math.pi * f_e, VD)
    # the step may go past the range tune verified (f_e + 100 Hz), where the step clamps the
    # reference: widened, the linear claim is the test's
    ctrl = result.controller.with_speed_range(f_e + 2 * step_rad_s * K / (2 * math.pi))
    res = simulate(
        PadModel(p, n),
        VectorDrive(ctrl, lambda t: w0 + (step_rad_s if t >= t_on else 0.0)),
        t_on + duration,
        omega0_rad_s=op.omega_sample_rad_s,
        theta0_rad=spread_angles(n, p.drive.counts_per_rev),
    )
    # the ensemble mean of the mean speed dθ/T_s decorrelates the encoder's pattern
    t = res.t_s[1:]
    speed = np.mean(np.diff(res["theta"], axis=0), axis=1) / TS - w0
    sel = t >= t_on
    return result, t[sel] - t_on, speed[sel] / step_rad_s, res


def _settling(t, y):
    """2 % settling of a normalised step response (inf: not settled for good)."""
    outside = np.flatnonzero(np.abs(y - 1) > 0.02)
    if outside.size == 0:
        return 0.0
    return math.inf if outside[-1] + 1 >= t.size else float(t[outside[-1] + 1])


#: 16× the preset's lines: one count per sample (0.039 rad/s) inside the 2 % band (0.071)
FINE_PPR = 16 * P0.drive.encoder_ppr


@pytest.mark.parametrize("f_e", SPEEDS_HZ, ids=lambda f: f"{f:g}Hz")
def test_tune_settling_is_the_simulators(f_e):
    """2 % settling of the ensemble-mean step, against tune's linear figure, within 10 %.

    With an encoder that resolves the settling band (tune says so), at every speed.
    The preset's encoder does not (one count per sample is 9× the band): there the
    count locks of the next test delay the settling, and tune says that instead.
    """
    fine = params_at(f_e).replace(drive={"encoder_ppr": FINE_PPR})
    step = 2 * math.pi * 100.0 / K  # tune's own step (100 Hz electric)
    result, t, y, res = _ensemble_step(f_e, step_rad_s=step, p=fine)
    point = result.points[0]
    assert result.encoder_resolves_settling
    assert not tune(params_at(f_e), 13.0, speeds_hz=(f_e,)).encoder_resolves_settling
    assert np.all(res.teeth_slipped_abs == 0)
    assert np.mean(y[-200:]) == pytest.approx(1.0, abs=0.005)  # the speed tracked the step
    settling_sim = _settling(t, y)
    assert settling_sim >= point.step.settling_s * 0.95  # never faster than the linear loop
    assert point.step.settling_s == pytest.approx(settling_sim, rel=0.10)


def test_quantised_angle_prediction_locks_the_speed_at_whole_counts_per_sample():
    """Where the linear settling does not hold: steps that stall on a whole count rate.

    The drive advances the angle by Ω_meas k (d + ½) T_s with Ω_meas a whole number
    of counts per sample: the voltage vector then turns at a fixed rate and V_d's
    synchronous stiffness holds the rotor to it, as a stepper, until V_q has grown
    enough to break away. The linear plant cannot show this (it sees no encoder),
    so the measured settling exceeds tune's there: at 300 and 500 Hz electric on
    the preset. Shown on the symmetric motor (K_x = K_y, perfect gearing), where nothing
    else ripples.
    """
    sym = params_at(300.0).replace(motor={"f_y_hz": P0.motor.f_x_hz, "transmission_error_rad": 0})
    result, t, y, _ = _ensemble_step(300.0, p=sym)
    point = result.points[0]
    w0 = 2 * math.pi * 300.0 / K
    counts_per_sample = (w0 + 4.0 * y) * TS * CPR / (2 * math.pi)
    locked = np.abs(counts_per_sample - np.round(counts_per_sample)) < 0.01
    run = max(len(r) for r in "".join("1" if v else "0" for v in locked[t < 0.1]).split("0"))
    assert run * TS > 0.010  # the ensemble mean sat on a whole count rate for > 10 ms
    assert _settling(t, y) > 1.3 * point.step.settling_s
    # on the preset at 300 and 500 Hz the same lock makes the step settle late
    # (the preset's mesh ripple at the electric period dithers the lock, as the K_x ≠ K_y
    # ripple does: less late there than on the symmetric motor)
    for f_e in (300.0, 500.0):
        result, t, y, _ = _ensemble_step(f_e)
        assert _settling(t, y) > 1.1 * result.points[0].step.settling_s, f_e


# ------------------------------------------------------------------ the contact margin
@pytest.mark.parametrize(
    "f_e,updates",
    ((100.0, 1), (250.0, 1), (400.0, 1), (400.0, 2), (250.0, 4)),
    ids=lambda v: f"{v:g}",
)
def test_predicted_smallest_vd_is_where_the_simulator_loses_contact(f_e, updates):
    """The sampled (13a) with the flank wedge: the ring leaves the gear below V_d,min, not above.

    A braking load of 10 mN·m is ramped in; the run at V_d,min + 0.3 V keeps contact,
    at V_d,min − 0.3 V − Δ_mesh it loses it (±0.5 V at 100 Hz and with four updates), having
    reached the load (V_q at its steady value). Δ_mesh is the bound's share of the gearing's
    transmission error (V_d,min less the V_d,min without it, ≈ 0.3–0.4 V here): the bound
    takes the mesh's worst angle error together with the encoder band's worst, which one run
    at one speed does not meet together (measured: 0.3 V short of it in 0.3 s, at 250 Hz),
    with one output update per period and with a faster output (2 and 4 updates, which
    shrink the hold and lower V_d,min). Losing contact inside a hold is not yet a slip:
    3 V below, the ring still drops back into the same tooth gap every time.
    """
    load = -10e-3
    p = P0.replace(drive={"output_updates": updates})
    w_e = 2 * math.pi * f_e
    vq = operating_point(p, w_e, 10.0, load).vq_v
    vd_min = smallest_vd(p, w_e, vq, 0.0, load)
    assert 3.0 < vd_min < 25.0
    if updates > 1:  # the faster output needs less V_d than one update per period
        assert vd_min < smallest_vd(P0, w_e, vq, 0.0, load) - 2.0
    # ±0.3 V where the simulation reaches the encoder band's worst case (measured within
    # 0.1 V at 250 and 400 Hz); at 100 Hz a 0.3 s run meets it 0.4 V short (the bound is
    # conservative there), and with four updates rare worst cases sit just above: ±0.5 V
    band = 0.3 if (updates <= 2 and f_e > 100) else 0.5
    mesh_v = vd_min - smallest_vd(p, w_e, vq, 0.0, load, mesh_error=False)
    assert 0.0 < mesh_v < 0.6  # the mesh error asks for more V_d, a fraction of a volt
    vds = np.array([vd_min - band - mesh_v, vd_min + band, vd_min - 3.0])
    for substeps in (10, 20):
        losses, slips = [], []
        for vd in vds:
            ctl = SpeedController.from_params(p, 36.9, 0.0, float(vd))
            model = PadModel(
                p, 1, torque_fn=lambda t, th, om: np.full(th.shape, load * min(t / 0.1, 1.0))
            )
            res = simulate(
                model, VectorDrive(ctl, w_e / K), 0.3, omega0_rad_s=w_e / K, substeps=substeps
            )
            assert res["v_q"][-1, 0] == pytest.approx(vq, rel=0.05)
            losses.append(int(res.contact_losses[0]))
            slips.append(int(res.teeth_slipped_abs[0]))
        assert losses[0] > 0 and losses[1] == 0, (substeps, losses)
        assert losses[2] > losses[0] and slips == [0, 0, 0]
    # and the margin the prediction sees at V_d,min is zero by construction
    assert hold_margins(p, w_e, vd_min, vq, load)[1] == pytest.approx(0.0, abs=1e-6)


def test_slow_sampling_makes_the_angle_prediction_unstable_in_both_models():
    """At 1 kHz the V_d stiffness and the predicted angle form an unstable loop, in both models:
    the linear plant has a pole outside the unit circle, the simulator's Δα oscillates
    (> 0.1 rad rms) and the oscillation eats the contact force (its minimum under a quarter
    of the stable run's, or the ring leaves the gear)."""
    fn_stable = None
    for fs_hz, unstable in ((4000.0, False), (1000.0, True)):
        p = P0.replace(drive={"sample_rate_hz": fs_hz})
        radius = float(np.abs(np.linalg.eigvals(sampled_plant_matrices(p, 0.0).a)).max())
        assert (radius > 1.0 + 1e-3) == unstable
        res = simulate(PadModel(p), VqDrive(SpeedController.from_params(p, 0.0), 2.0), 0.3)
        da = res["delta_alpha"][res.t_s > 0.15, 0]
        assert (np.std(da) > 0.1) == unstable, fs_hz
        fn_min = float(np.min(res["f_n"]))
        if unstable:
            assert fn_min < 0.25 * fn_stable
        else:
            fn_stable = fn_min
            assert res.contact_losses[0] == 0 and fn_stable > 0.3


def test_discrete_loop_on_the_engaged_plant_closes_stably_at_every_grid_speed():
    ctl = tune(P0, 13.0).controller
    for f_e in SPEEDS_HZ:
        loop = DiscreteLoop(sampled_plant_matrices(P0, 2 * math.pi * f_e), ctl)
        assert np.abs(loop.closed_loop_poles()).max() < 1.0
