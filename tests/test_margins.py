"""The dense-scan margin routine against closed forms and python-control (continuous)."""

import math

import control
import numpy as np
import pytest

from pad_design.margins import frequency_grid, loop_margins


def test_integrator_gain_delay_closed_form():
    """L = K e^{−sτ}/s: ω_c = K, PM = 90° − K τ, phase crossing at π/(2τ), GM = π/(2τK)."""
    k, tau = 80.0, 2e-3
    grid = frequency_grid(0.1, 1e4, 3000)
    m = loop_margins(lambda w: k * np.exp(-1j * w * tau) / (1j * w), grid)
    assert m.crossover_w_rad_s == pytest.approx(k, rel=1e-9)
    assert m.pm_deg == pytest.approx(90 - math.degrees(k * tau), abs=1e-7)
    assert m.phase_crossings[0].w_rad_s == pytest.approx(math.pi / (2 * tau), rel=1e-9)
    assert m.gm == pytest.approx(math.pi / (2 * tau * k), rel=1e-9)
    assert m.delay_margin_s == pytest.approx(math.radians(m.pm_deg) / k, rel=1e-9)
    # every later phase crossing ω = (2n + 1/2)π/τ is found too (none missed)
    expected = [(2 * n + 0.5) * math.pi / tau for n in range(len(m.phase_crossings))]
    np.testing.assert_allclose([c.w_rad_s for c in m.phase_crossings], expected, rtol=1e-9)
    assert len(m.phase_crossings) == int((1e4 * tau / math.pi - 0.5) // 2) + 1


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_discrete_integrator_closed_form(delay):
    """L(z) = K T_s z^{−d}/(z − 1): sin(ω_c T_s/2) = K T_s/2, PM = 90° − ω_c T_s (d + ½)."""
    ts, k = 2.5e-4, 200.0
    grid = frequency_grid(0.1, math.pi / ts, 3000)

    def loop(w):
        z = np.exp(1j * w * ts)
        return k * ts * z ** (-delay) / (z - 1)

    m = loop_margins(loop, grid, nyquist=True)
    wc = 2 / ts * math.asin(k * ts / 2)
    assert m.crossover_w_rad_s == pytest.approx(wc, rel=1e-9)
    assert m.pm_deg == pytest.approx(90 - math.degrees(wc * ts * (delay + 0.5)), abs=1e-7)

    # closed-loop bandwidth: |T| falls to |T(ω_min)|/√2 ≈ 1/√2 (T(1) = 1 for an integrator)
    def t_mag(w):
        v = loop(np.array([w]))[0]
        return abs(v / (1 + v))

    wb = m.bandwidth_w_rad_s
    assert t_mag(wb) == pytest.approx(t_mag(grid[0]) / math.sqrt(2), rel=1e-9)
    assert t_mag(wb) == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert t_mag(0.999 * wb) > t_mag(wb) > t_mag(1.001 * wb)
    if delay == 0:  # phase −90° − ωT_s/2 reaches −180° only at Nyquist: L = −K T_s/2
        assert m.phase_crossings[-1].w_rad_s == pytest.approx(math.pi / ts)
        assert m.gm == pytest.approx(2 / (k * ts), rel=1e-9)


def test_resonant_loop_finds_both_crossings_of_the_peak():
    """L = k ω_n²/(s² + 2ζω_n s + ω_n²) with a peak above 1: |L| = 1 twice (quadratic in ω²)."""
    k, wn, zeta = 0.5, 2 * np.pi * 720, 0.02

    def loop(w):
        s = 1j * w
        return k * wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)

    grid = frequency_grid(1.0, 1e5, 2000, dense_hz=[720.0], dense_width_hz=50.0)
    m = loop_margins(loop, grid)
    # (wn² − x)² + 4ζ²wn² x = k² wn⁴ with x = ω²
    b = 4 * zeta**2 * wn**2 - 2 * wn**2
    c = wn**4 * (1 - k**2)
    x = np.sort(np.roots([1.0, b, c]).real)
    np.testing.assert_allclose([g.w_rad_s for g in m.gain_crossings], np.sqrt(x), rtol=1e-9)
    # the grid is dense enough to see the known peak |L|max = k/(2ζ√(1−ζ²))
    peak = k / (2 * zeta * math.sqrt(1 - zeta**2))
    assert np.abs(loop(grid)).max() == pytest.approx(peak, rel=1e-4)
    # Ms against brute force on 400 000 points over the resonance and the |L| = 1 crossings
    # (|1 + L| is smallest above ω_n, where the phase is near −180°)
    fine = 2 * np.pi * np.linspace(600.0, 1200.0, 400_001)
    ms_true = np.max(1 / np.abs(1 + loop(fine)))
    assert m.ms == pytest.approx(ms_true, rel=1e-6)


@pytest.mark.parametrize(
    "num,den",
    [
        ([50.0], [1, 12, 20, 0]),
        ([4.0, 4.0], [1, 3, 6, 1, 0]),
        ([1e4], [1, 0.8, 400, 0]),  # lightly damped second-order times an integrator
    ],
)
def test_against_python_control_on_continuous_systems(num, den):
    sys = control.tf(num, den)
    gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys, returnall=False)
    grid = frequency_grid(1e-3, 1e4, 6000)
    m = loop_margins(lambda w: sys(1j * w), grid)
    assert m.pm_deg == pytest.approx(pm, abs=1e-4)
    assert m.pm_w_rad_s == pytest.approx(wgc, rel=1e-5)
    if gm > 1:
        assert m.gm == pytest.approx(gm, rel=1e-5)
        assert m.gm_w_rad_s == pytest.approx(wpc, rel=1e-5)
    else:  # an unstable loop: the margin is a gain reduction (reported as gm_down)
        assert m.gm_down == pytest.approx(gm, rel=1e-5)
        assert m.phase_crossings[0].w_rad_s == pytest.approx(wpc, rel=1e-5)
