"""The benders' rotor-removed frequency response: H1 estimate and modal fit.

The fit is nonlinear least squares (:func:`scipy.optimize.least_squares`) on the
second-order modal model of the ring on its benders,

    H(jω) = e^{−jωτ} sinc(f T_h) (jω)^p Σ_i g_i ω_i² / (ω_i² − ω² + 2jζ_i ω_i ω) + C,

with T_h the excitation's zero-order hold when the FRF comes from sampled time series
(0 for a measured FRF), p = 1 for a velocity response and 0 otherwise; C (the blocked
capacitance) only for a charge response (eq. (7a): Q = C V + N u, so g = N²/K there, N/K for
displacement and velocity). Why least squares on the modal model rather than LSCF
(pyEMA's choice for many modes and many channels): a PAD axis shows one dominant
mode, the model is the one the simulator integrates (``ring_acceleration``), and its
parameters are the motor's, with a Jacobian for the 95 % intervals. When more than
one peak shows, every peak gets its own mode and the bender mode is checked for
*stability*: fitted alone in a band around its peak and with all modes over the
whole band, its frequency and damping must agree (``ModeFit.stable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

__all__ = [
    "RESPONSES",
    "FrequencyResponse",
    "ModeFit",
    "fit_mode",
    "h1_estimate",
    "modal_response",
]

#: response kinds of a rotor-removed test and their SI units
RESPONSES = {"displacement": "m", "velocity": "m/s", "charge": "C"}


@dataclass(frozen=True)
class FrequencyResponse:
    """A measured frequency response of one axis, rotor removed.

    Attributes
    ----------
    f_hz
        Frequencies (Hz), increasing.
    h
        Complex response per volt: m/V (displacement), m/s/V (velocity) or C/V (charge).
    response
        ``"displacement"``, ``"velocity"`` or ``"charge"``.
    coherence
        γ² per frequency (H1 from time series, or a ``coherence`` column), or None.
    source
        The file (or a description) it came from.
    hold_s
        The excitation's zero-order hold (s) when the FRF was estimated from sampled
        time series (a DAC holds each sample): the fit includes its sinc(f·T) roll-off.
        0 for a measured FRF.
    """

    f_hz: np.ndarray
    h: np.ndarray
    response: str
    coherence: np.ndarray | None = None
    source: str = "FRF"
    hold_s: float = 0.0


#: a fit whose RMS error relative to |H| exceeds this over the half-power band is poor
MAX_RELATIVE_RMS = 0.10
#: mean coherence over the half-power band below this makes an H1 estimate poor
MIN_COHERENCE = 0.90
#: the half-power bandwidth 2ζf must span at least this many frequency bins (else the
#: window's leakage flattens the peak and biases ζ upwards)
MIN_BINS_PER_BANDWIDTH = 5
#: stabilisation: the mode alone and among all modes agree within these
STABLE_FREQUENCY_REL = 0.005
STABLE_DAMPING_REL = 0.15
#: the two-sided 95 % quantile of the normal distribution (every 95 % interval of identify)
Z95 = NormalDist().inv_cdf(0.975)


def h1_estimate(
    t_s: np.ndarray,
    excitation_v: np.ndarray,
    response_si: np.ndarray,
    *,
    response: str = "displacement",
    nperseg: int | None = None,
    source: str = "time series",
) -> FrequencyResponse:
    """The H1 estimate S_uy / S_uu of an FRF from excitation and response, with γ².

    Welch averaging (:func:`scipy.signal.csd`, Hann windows, 50 % overlap) with
    ``nperseg`` samples per segment (default: the largest power of two giving at
    least 8 segments), and the coherence (:func:`scipy.signal.coherence`).

    Parameters
    ----------
    t_s
        Uniform sample times (s).
    excitation_v
        Excitation voltage (V).
    response_si
        Response (SI: m, m/s or C).
    response
        Its kind: ``"displacement"``, ``"velocity"`` or ``"charge"``.
    nperseg
        Samples per Welch segment.
    source
        Description for messages.
    """
    from scipy import signal

    fs = 1.0 / float(np.median(np.diff(t_s)))
    n = len(t_s)
    if nperseg is None:
        nperseg = 2 ** math.floor(math.log2(max(n // 8, 16)))
    u = np.asarray(excitation_v, float) - np.mean(excitation_v)
    y = np.asarray(response_si, float) - np.mean(response_si)
    f, s_uy = signal.csd(u, y, fs=fs, nperseg=nperseg)
    _, s_uu = signal.welch(u, fs=fs, nperseg=nperseg)
    _, gamma2 = signal.coherence(u, y, fs=fs, nperseg=nperseg)
    keep = (f > 0) & (s_uu > 0)
    return FrequencyResponse(
        f[keep], s_uy[keep] / s_uu[keep], response, gamma2[keep], source, hold_s=1.0 / fs
    )


@dataclass(frozen=True)
class ModeFit:
    """The bender mode of one axis, fitted.

    Attributes
    ----------
    f_hz, zeta, gain
        Natural frequency (Hz), damping ratio and static gain (m/V: N/K; C/V for a
        charge response: N²/K) of the dominant mode.
    intervals
        95 % intervals ``{"f_hz": (lo, hi), "zeta": ..., "gain": ...}`` (and
        ``"capacitance_f"`` for a charge response), from the Jacobian.
    capacitance_f
        The blocked capacitance of a charge response (F), else None.
    relative_rms
        RMS of (fit − data)/|data| over the half-power band.
    coherence
        Mean γ² over the half-power band (None without coherence).
    modes
        Every fitted mode ``(f_hz, zeta, gain)`` (the dominant first).
    stable
        The dominant mode fitted alone and among all modes agrees (True with one mode).
    delay_s
        The fitted measurement delay τ (s).
    problems
        Why the fit is poor (empty when it is good).
    """

    f_hz: float
    zeta: float
    gain: float
    intervals: dict[str, tuple[float, float]]
    relative_rms: float
    coherence: float | None
    modes: tuple[tuple[float, float, float], ...]
    stable: bool
    delay_s: float
    response: str
    source: str
    data: FrequencyResponse = field(repr=False)
    capacitance_f: float | None = None
    problems: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """The fit is good enough to use (no problems)."""
        return not self.problems

    def model(self, f_hz: np.ndarray) -> np.ndarray:
        """The fitted response at ``f_hz`` (complex, per volt)."""
        return modal_response(
            f_hz,
            self.modes,
            self.delay_s,
            self.response,
            self.capacitance_f or 0.0,
            self.data.hold_s,
        )

    def plot(self, ax=None):
        """Magnitude and phase of data and fit (matplotlib imported here); returns the axes."""
        from pad_design.plotting.identification import plot_frf

        return plot_frf(self, ax)


def modal_response(
    f_hz: np.ndarray,
    modes: tuple[tuple[float, float, float], ...] | list,
    delay_s: float = 0.0,
    response: str = "displacement",
    capacitance_f: float = 0.0,
    hold_s: float = 0.0,
) -> np.ndarray:
    """The modal model of the module docstring at ``f_hz`` for ``modes`` ``(f, ζ, g)``."""
    w = 2 * np.pi * np.asarray(f_hz, float)
    total = np.zeros(w.shape, complex)
    for f_n, zeta, gain in modes:
        wn = 2 * np.pi * f_n
        total += gain * wn**2 / (wn**2 - w**2 + 2j * zeta * wn * w)
    if response == "velocity":
        total = total * 1j * w
    hold = np.sinc(np.asarray(f_hz, float) * hold_s)  # the DAC's zero-order hold
    return np.exp(-1j * w * delay_s) * hold * total + (
        capacitance_f if response == "charge" else 0.0
    )


def _peaks(f: np.ndarray, mag: np.ndarray) -> list[int]:
    """Indices of resonance peaks, the largest first (6 dB of prominence)."""
    from scipy.signal import find_peaks

    idx, _props = find_peaks(20 * np.log10(mag), prominence=6.0)
    if idx.size == 0:
        return [int(np.argmax(mag))]
    order = np.argsort(-mag[idx])
    return [int(idx[i]) for i in order]


def _initial_mode(f: np.ndarray, mag: np.ndarray, i: int) -> tuple[float, float, float]:
    """(f, ζ, g) from the peak: half-power bandwidth and peak height."""
    half = mag[i] / math.sqrt(2)
    lo = i
    while lo > 0 and mag[lo] > half:
        lo -= 1
    hi = i
    while hi < len(mag) - 1 and mag[hi] > half:
        hi += 1
    zeta = max((f[hi] - f[lo]) / (2 * f[i]), 1e-4)
    return float(f[i]), float(min(zeta, 0.5)), float(mag[i] * 2 * zeta)


def _fit(
    data: FrequencyResponse, keep: np.ndarray, start: list[tuple[float, float, float]]
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Least squares on the modal model over ``keep``: (x, cov, s, residual)."""
    from scipy.optimize import least_squares

    f, h = data.f_hz[keep], data.h[keep]
    charge = data.response == "charge"
    weight = 1.0 / np.maximum(np.abs(h), 1e-3 * np.max(np.abs(h)))
    if data.coherence is not None:
        weight = weight * np.sqrt(np.clip(data.coherence[keep], 1e-3, 1.0))
    n_modes = len(start)
    # x: per mode (ln f, ln ζ, g / g0), then τ (µs), then C / C0
    g0 = max(abs(g) for _, _, g in start) or 1.0
    c0 = (
        float(np.median(np.real(h[f < 0.5 * start[0][0]])))
        if charge and np.any(f < 0.5 * start[0][0])
        else (float(np.real(h[0])) if charge else 0.0)
    )
    c_scale = abs(c0) or g0
    x0 = [v for fn, z, g in start for v in (math.log(fn), math.log(z), g / g0)] + [0.0]
    if charge:
        x0.append(c0 / c_scale)

    def unpack(x):
        modes = [
            (math.exp(x[3 * i]), math.exp(x[3 * i + 1]), x[3 * i + 2] * g0) for i in range(n_modes)
        ]
        tau = x[3 * n_modes] * 1e-6
        cap = x[3 * n_modes + 1] * c_scale if charge else 0.0
        return modes, tau, cap

    def residual(x):
        modes, tau, cap = unpack(x)
        r = (modal_response(f, modes, tau, data.response, cap, data.hold_s) - h) * weight
        return np.concatenate([r.real, r.imag])

    sol = least_squares(residual, np.array(x0), method="lm", x_scale="jac", max_nfev=4000)
    # again, weighted by the first fit's |H| rather than the noisy data's (whose errors
    # would bias the weights, and with them the gain)
    modes, tau, cap = unpack(sol.x)
    weight = (
        weight
        * np.abs(h)
        / np.maximum(
            np.abs(modal_response(f, modes, tau, data.response, cap, data.hold_s)),
            1e-3 * np.max(np.abs(h)),
        )
    )
    sol = least_squares(residual, sol.x, method="lm", x_scale="jac", max_nfev=4000)
    res = sol.fun
    dof = max(res.size - sol.x.size, 1)
    s2 = float(res @ res) / dof
    jtj = sol.jac.T @ sol.jac
    cov = np.linalg.pinv(jtj) * s2 * _correlation_inflation(res[: res.size // 2])
    return sol.x, cov, math.sqrt(s2), unpack(sol.x)


def _correlation_inflation(r: np.ndarray) -> float:
    """(1 + ρ₁)/(1 − ρ₁) for residuals with lag-1 autocorrelation ρ₁ ≥ 0 (AR(1) model)."""
    if r.size < 4:
        return 1.0
    r = r - r.mean()
    denom = float(r @ r)
    rho = float(r[:-1] @ r[1:]) / denom if denom > 0 else 0.0
    rho = min(max(rho, 0.0), 0.95)
    return (1 + rho) / (1 - rho)


def fit_mode(data: FrequencyResponse, band_hz: tuple[float, float] | None = None) -> ModeFit:
    """Fit the bender mode (and any other peak) of a rotor-removed response.

    Parameters
    ----------
    data
        The measured response (:func:`h1_estimate` or
        :func:`~pad_design.identification.bench_data.read_frf`).
    band_hz
        Frequencies to fit (default: a quarter to three times the largest peak's
        frequency, where the modal model of a bender holds; points with γ² < 0.5 are
        left out).

    Returns
    -------
    ModeFit
        The dominant mode with 95 % intervals, the fit's quality and problems.
    """
    if data.response not in RESPONSES:
        raise ValueError(f"response {data.response!r} is not one of {', '.join(RESPONSES)}")
    f, h = data.f_hz, data.h
    w = 2 * np.pi * f
    modal = np.abs(h - (np.median(np.real(h[:3])) if data.response == "charge" else 0.0))
    if data.response == "velocity":
        modal = modal / w
    if band_hz is None:
        f_peak = f[_peaks(f, modal)[0]]
        band_hz = (0.25 * f_peak, 3.0 * f_peak)
    keep = (f >= band_hz[0]) & (f <= band_hz[1])
    if data.coherence is not None:
        keep &= data.coherence >= 0.5
    if np.count_nonzero(keep) < 8:
        keep = np.ones(f.shape, bool)
    kf, km = f[keep], modal[keep]
    peaks = _peaks(kf, km)[:4]
    start = [_initial_mode(kf, km, i) for i in peaks]
    x, cov, _, (modes, tau, cap) = _fit(data, keep, start)
    # the dominant mode alone, in a band of ± 6 half-power widths around its peak
    f1, z1, _ = modes[0]
    near = keep & (np.abs(f - f1) <= max(6 * 2 * z1 * f1, 0.05 * f1))
    stable = True
    if len(modes) > 1 and np.count_nonzero(near) >= 8:
        _, _, _, (alone, _, _) = _fit(data, near, [modes[0]])
        fa, za, _ = alone[0]
        stable = abs(fa - f1) <= STABLE_FREQUENCY_REL * f1 and abs(za - z1) <= (
            STABLE_DAMPING_REL * z1
        )
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    f_lo, f_hi = (math.exp(x[0] - Z95 * sd[0]), math.exp(x[0] + Z95 * sd[0]))
    z_lo, z_hi = (math.exp(x[1] - Z95 * sd[1]), math.exp(x[1] + Z95 * sd[1]))
    g_scale = modes[0][2] / x[2] if x[2] != 0 else 1.0
    g_lo, g_hi = sorted(((x[2] - Z95 * sd[2]) * g_scale, (x[2] + Z95 * sd[2]) * g_scale))
    intervals = {"f_hz": (f_lo, f_hi), "zeta": (z_lo, z_hi), "gain": (g_lo, g_hi)}
    if data.response == "charge":
        c_scale = cap / x[-1] if x[-1] != 0 else 1.0
        intervals["capacitance_f"] = tuple(
            sorted(((x[-1] - Z95 * sd[-1]) * c_scale, (x[-1] + Z95 * sd[-1]) * c_scale))
        )
    # quality over the half-power band of the dominant mode
    band = (np.abs(f - f1) <= 2 * z1 * f1) & keep
    if np.count_nonzero(band) < 3:
        band = near if np.count_nonzero(near) >= 3 else keep
    model = modal_response(f[band], modes, tau, data.response, cap, data.hold_s)
    rel = np.abs(model - h[band]) / np.abs(h[band])
    relative_rms = float(np.sqrt(np.mean(rel**2)))
    coherence = None if data.coherence is None else float(np.mean(data.coherence[band]))
    problems = []
    if relative_rms > MAX_RELATIVE_RMS:
        problems.append(
            f"{data.source}: the modal fit misses the data by {relative_rms:.1%} RMS over the "
            f"half-power band (at most {MAX_RELATIVE_RMS:.0%})"
        )
    if coherence is not None and coherence < MIN_COHERENCE:
        problems.append(
            f"{data.source}: coherence {coherence:.2f} over the half-power band (at least "
            f"{MIN_COHERENCE:.2f}): more averages or a stronger excitation"
        )
    resolution = float(np.median(np.diff(f)))
    if 2 * z1 * f1 < MIN_BINS_PER_BANDWIDTH * resolution:
        problems.append(
            f"{data.source}: the frequency resolution {resolution:.3g} Hz is too coarse for "
            f"the {2 * z1 * f1:.3g} Hz half-power bandwidth (at least "
            f"{MIN_BINS_PER_BANDWIDTH} bins across it): record longer"
        )
    if not stable:
        problems.append(
            f"{data.source}: the {f1:.4g} Hz mode is not stable between the one-mode and "
            f"the {len(modes)}-mode fits (frequency within {STABLE_FREQUENCY_REL:.1%}, "
            f"damping within {STABLE_DAMPING_REL:.0%})"
        )
    if not (modes[0][2] > 0 and 0 < z1 < 1):
        problems.append(
            f"{data.source}: the fitted mode is not a bender's (gain {modes[0][2]:.3g}, "
            f"ζ {z1:.3g}); check the response sign and kind"
        )
    return ModeFit(
        f_hz=f1,
        zeta=z1,
        gain=modes[0][2],
        intervals=intervals,
        relative_rms=relative_rms,
        coherence=coherence,
        modes=tuple(modes),
        stable=stable,
        delay_s=tau,
        response=data.response,
        source=data.source,
        data=data,
        capacitance_f=cap if data.response == "charge" else None,
        problems=tuple(problems),
    )
