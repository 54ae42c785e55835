"""The engaged shaft from drive logs: J_eq, B, k N ρ, Coulomb, encoder offset and direction.

The model is the rigid engaged shaft equation (13b) with the losses and a known load,

    J_eq Ω̇ = G (V_q cos δ − V_d sin δ) − B Ω − T_c tanh(Ω/Ω_s) + T_load(θ),

where G = k N ρ, B the total damping (bender damping reflected, k² d ρ², plus the
viscous loss), V_d, V_q the commanded voltages in the encoder's frame and δ the
electric angle by which that frame is off the ring's (the encoder offset).

Two passes, as in System Identification practice:

1. *equation error*: (13b) integrated from each log's start, with Ω from the counts by
   a Savitzky–Golay filter (:func:`scipy.signal.savgol_filter`), then linear least
   squares in (J, B, T_c, G cos δ, G sin δ): a first guess;
2. *output error through the simulator*: every log is replayed through
   :class:`~pad_design.simulation.model.RigidModel` and the firmware's own output path
   (:class:`~pad_design.simulation.drive.VqDrive`: delay, angle advance, transform,
   hold; or :class:`~pad_design.simulation.drive.VoltageDrive` for a log of V_x, V_y),
   and :func:`scipy.optimize.least_squares` matches the simulated speed to the
   measured one, averaged over windows of ``window`` samples (which the count
   quantisation cannot bias). The Jacobian is one batched run of the simulator with a
   member per perturbed parameter.

Intervals (95 %) combine the statistical part, the Jacobian's s²(JᵀJ)⁻¹ inflated for the
residuals' autocorrelation (Newey–West), with the replay's own resolution
(:data:`METHOD_RESOLUTION`, GUM "type B"): what the replay leaves out, chiefly the mesh's
transmission error against the encoder's quantisation and the x/y stiffness asymmetry
(the replay's ring is massless), moves the estimates on the synthetic motors of
``tests/test_identification.py`` (one with twice the base's ε, one with f_x, f_y 70 Hz
apart) by nearly as much, and B by 1.9 % on the motor of ``tests/test_bench_to_rig.py``
(N = 0.09 N/V, three ``pad-design simulate`` logs at 100 and 300 Hz electric; 0.7–1.1 %
with ε = 0, the rest is the mesh's ripple): without it their true values fall outside the
statistical intervals (``tools/mutate.py``, mutant "the replay's resolution left out"). δ is known
only to the half count by which floor() lags. These are the limits of this
method measured on those motors, not a guarantee for others.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pad_design.errors import InputError
from pad_design.identification.bench_data import NO_LOAD, DriveLog
from pad_design.identification.frf import Z95
from pad_design.params import PadParams

__all__ = ["ShaftFit", "fit_shaft"]

#: a fit whose RMS speed error exceeds this fraction of the RMS measured speed is poor
MAX_RELATIVE_RMS = 0.10
#: the Coulomb smoothing of the simulator (ContactModel's default)
_OMEGA_S = 0.05
#: the replay's resolution at 95 %, combined with the statistical interval; relative for
#: J_eq, B and G, N·m for T_c, counts (electric angle of one count) for δ
METHOD_RESOLUTION = {
    "inertia_kgm2": 0.01,
    "damping_nms": 0.025,
    "torque_constant_nm_per_v": 0.01,
    "coulomb_nm": 12e-6,
    "offset_rad": 0.5,
}
#: the parameters of the output-error fit, in order
NAMES = ("inertia_kgm2", "damping_nms", "torque_constant_nm_per_v", "coulomb_nm", "offset_rad")


@dataclass(frozen=True)
class ShaftFit:
    """The identified shaft of the engaged motor.

    Attributes
    ----------
    values
        ``inertia_kgm2`` (J_eq, ring reflected, without the logs' loads),
        ``damping_nms`` (B total), ``torque_constant_nm_per_v`` (G = k N ρ),
        ``coulomb_nm`` and ``offset_rad`` (δ, electric) as fitted.
    intervals
        95 % interval of each value.
    covariance
        Of the fit's internal coordinates (ln J, ln B, ln G, T_c/T_c,scale, δ).
    direction
        +1 when the counter counts up as the shaft turns forward, −1 otherwise.
    scale_known
        A log had a known load torque; without one J, B, G and T_c are not determined.
    relative_rms
        RMS of the windowed-speed error over the RMS windowed speed.
    traces
        Per log: (t_s, measured windowed speed, simulated windowed speed), rad/s.
    problems
        Why the fit is poor (empty when it is good).
    """

    values: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    covariance: np.ndarray = field(repr=False)
    direction: int
    scale_known: bool
    relative_rms: float
    traces: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = field(repr=False)
    first_guess: dict[str, float]
    problems: tuple[str, ...] = ()
    coordinates: np.ndarray = field(default=None, repr=False)
    free: tuple[str, ...] = NAMES

    @property
    def passed(self) -> bool:
        """The fit is good enough to use."""
        return not self.problems

    def sample(self, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        """``n`` draws of the values from the fit's normal approximation (for propagation)."""
        draws = rng.multivariate_normal(self.coordinates, self.covariance, size=n)
        return _values_from(draws.T, self.free, self.values)

    def plot(self, axes=None):
        """Measured and simulated speed of every log (matplotlib imported here)."""
        from pad_design.plotting.identification import plot_shaft

        return plot_shaft(self, axes)


def _values_from(x, free, fixed) -> dict:
    """The physical values from internal coordinates (arrays or floats)."""
    out = dict(fixed)
    it = dict(zip(free, x, strict=True))
    for name in ("inertia_kgm2", "damping_nms", "torque_constant_nm_per_v"):
        if name in it:
            out[name] = np.exp(it[name])
    if "coulomb_nm" in it:
        out["coulomb_nm"] = it["coulomb_nm"] * _TC_SCALE
    if "offset_rad" in it:
        out["offset_rad"] = it["offset_rad"]
    return out


#: samples per window of the integrated equation error (the first guess)
_EE_WINDOW = 16
#: the replay's encoder resolution over the log's
_FINE = 64
#: T_c's internal coordinate is T_c / this (N·m), so that all coordinates are O(1)
_TC_SCALE = 1e-3


@dataclass(eq=False)
class _Prepared:
    """A log on the drive's sample grid."""

    log: DriveLog
    n: np.ndarray  # the rows' sample indices
    theta: np.ndarray  # forward shaft angle at the rows (rad)
    v_d: np.ndarray  # per sample of the grid (held over dropped rows)
    v_q: np.ndarray
    v_x: np.ndarray | None
    v_y: np.ndarray | None
    omega0: float
    windows: np.ndarray  # row indices of the window edges


def _grid(log: DriveLog, ts: float, direction: int, window: int) -> _Prepared:
    t = log.t_s - log.t_s[0]
    n = np.round(t / ts).astype(np.int64)
    if np.any(np.diff(n) <= 0):
        i = int(np.flatnonzero(np.diff(n) <= 0)[0])
        raise InputError(
            f"{log.source}: rows {i + 2} and {i + 3} fall in the same control period "
            f"({ts * 1e6:.4g} µs): a log is read at most once per sample"
        )
    theta = direction * log.theta_rad
    full = np.arange(n[-1] + 1)
    idx = np.searchsorted(n, full, side="right") - 1  # the last row at or before each sample

    def held(v):
        return None if v is None else np.asarray(v, float)[idx]

    ends = np.arange(0, len(n), window)
    # the initial speed: slope at t = 0 of a quadratic through the first rows
    first = slice(0, min(12, len(n)))
    omega0 = float(np.polyfit(t[first], theta[first], 2)[1])
    return _Prepared(
        log,
        n,
        theta,
        held(log.v_d_v),
        held(log.v_q_v),
        held(log.v_x_v),
        held(log.v_y_v),
        omega0,
        ends,
    )


def _direction(logs: list[DriveLog], params: PadParams) -> int:
    """+1 if the counts rise with the forward torque (V_q, or the open-loop phase rate)."""
    k = params.motor.gear_ratio
    score = 0.0
    for log in logs:
        d_theta = np.diff(log.theta_rad)
        if log.has_dq:
            score += float(np.sum(log.v_q_v[:-1] * d_theta))
        else:
            phase = np.unwrap(np.arctan2(log.v_y_v, log.v_x_v))
            score += float(np.sum(np.diff(phase) * d_theta)) / k
    if score == 0:
        raise InputError(
            "the logs do not show which way the shaft turns (no speed, or no V_q): "
            "a log with the shaft running is needed"
        )
    return 1 if score > 0 else -1


def _windowed(t: np.ndarray, theta: np.ndarray, ends: np.ndarray) -> np.ndarray:
    return np.diff(theta[ends]) / np.diff(t[ends])


def _equation_error(preps: list[_Prepared], params: PadParams, scale_known: bool):
    """First guess (J, B, G, T_c, δ) by linear least squares on the integrated equation.

    (13b) integrated over windows of :data:`_EE_WINDOW` samples, J ΔΩ + B Δθ +
    T_c ∫tanh(Ω/Ω_s) − G cos δ ∫V_q + G sin δ ∫V_d = ∫T_load, needs θ (the counts,
    exact) and Ω only once smoothed: no second derivative of a quantised angle.
    """
    from scipy.signal import savgol_filter

    from pad_design.model import load_torque, rigid_coefficients

    ts = params.drive.sample_time_s
    delay = params.drive.delay_samples
    k = params.motor.gear_ratio
    blocks, rhs = [], []
    for p in preps:
        grid = np.arange(p.n[-1] + 1)
        theta = np.interp(grid, p.n, p.theta)
        win = min(9, (len(grid) // 4) * 2 + 1)
        omega = savgol_filter(theta, win, 2, deriv=1, delta=ts)
        if p.log.has_dq:
            v_d = np.concatenate([np.full(delay, p.v_d[0]), p.v_d])[: len(grid)]
            v_q = np.concatenate([np.full(delay, p.v_q[0]), p.v_q])[: len(grid)]
        else:  # the applied V_x, V_y projected on the measured electric angle
            v_d = p.v_x * np.cos(k * theta) + p.v_y * np.sin(k * theta)
            v_q = -p.v_x * np.sin(k * theta) + p.v_y * np.cos(k * theta)
        ld = p.log.load
        t_load = load_torque(ld, theta) * np.ones_like(theta)  # (the inertia is not a torque)

        cum = {
            name: np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1])) * ts])
            for name, x in (
                ("tanh", np.tanh(omega / _OMEGA_S)),
                ("v_q", v_q),
                ("v_d", v_d),
                ("load", t_load),
            )
        }
        # over short windows (a few mechanical time constants), not from the start: the
        # integrals' drift would otherwise swamp J's column
        i0 = np.arange(win, len(grid) - _EE_WINDOW - win, _EE_WINDOW // 2)
        i1 = i0 + _EE_WINDOW

        def span(x, i0=i0, i1=i1):
            return x[i1] - x[i0]

        blocks.append(
            np.column_stack(
                [
                    span(omega),
                    span(theta),
                    span(cum["tanh"]),
                    -span(cum["v_q"]),
                    span(cum["v_d"]),
                ]
            )
        )
        rhs.append(span(cum["load"]) - ld.total_inertia_kgm2 * span(omega))
    a = np.vstack(blocks)
    b = np.concatenate(rhs)
    j_base = rigid_coefficients(params).inertia_kgm2 - params.load.total_inertia_kgm2
    if scale_known:
        sol = np.linalg.lstsq(a, b, rcond=None)[0]
    else:  # J is the base's; the others are fixed relative to it
        sol = np.linalg.lstsq(a[:, 1:], b - j_base * a[:, 0], rcond=None)[0]
        sol = np.concatenate([[j_base], sol])
    j, b_tot, t_c, a1, a2 = (float(v) for v in sol)
    return {
        "inertia_kgm2": j if j > 0 else j_base,
        "damping_nms": b_tot if b_tot > 0 else 1e-6,
        "torque_constant_nm_per_v": math.hypot(a1, a2) or 1e-6,
        "coulomb_nm": max(t_c, 0.0),
        "offset_rad": math.atan2(a2, a1),
    }


class _Replay:
    """Runs the logs through the simulator for a batch of candidate shafts."""

    def __init__(self, preps: list[_Prepared], params: PadParams, substeps: int) -> None:

        self.preps = preps
        self.substeps = substeps
        # the engaged rigid model with a negligible ring: J, B and G are then the members'
        m = params.motor
        # and an encoder FINE times finer, read half a coarse count low: the firmware's
        # floor() on average, without its steps (which would make the cost jagged in the
        # parameters); the quantisation's mean lag is then in δ, as the firmware sees it
        self.params = params.replace(
            motor={"actuator_mass_kg": 1e-7, "ring_mass_kg": 1e-7},
            drive={
                "voltage_limit_v": 10_000.0,
                "vd_setpoint_v": 0.0,
                "encoder_direction": 1,
                "encoder_ppr": params.drive.encoder_ppr * _FINE,
                "counter_modulus": 0,
                "counter_bits": 32,
            },
            load=NO_LOAD,
        )
        self.g_replay = m.gear_ratio * m.force_factor_n_per_v * m.orbit_radius_m
        self.ts = params.drive.sample_time_s

    def speeds(self, values: list[dict[str, float]]) -> list[np.ndarray]:
        """Per log, the simulated windowed speeds, shape (n_windows, len(values))."""
        out: list[np.ndarray | None] = [None] * len(self.preps)
        for kind in ("dq", "xy"):
            which = [i for i, p in enumerate(self.preps) if p.log.has_dq == (kind == "dq")]
            if which:
                for i, sp in zip(which, self._run(kind, which, values), strict=True):
                    out[i] = sp
        return out  # type: ignore[return-value]

    def _run(self, kind: str, which: list[int], values: list[dict[str, float]]):
        from pad_design.controller import SpeedController
        from pad_design.simulation.drive import VoltageDrive, VqDrive
        from pad_design.simulation.integrate import simulate
        from pad_design.simulation.model import RigidModel

        preps = [self.preps[i] for i in which]
        n_c = len(values)
        batch = len(preps) * n_c
        members = [(p, v) for p in preps for v in values]
        n_max = max(int(p.n[-1]) + 1 for p in preps)
        loads = [p.log.load for p, _ in members]
        model = RigidModel(self.params, batch=batch, loads=loads)
        model.set_member_mechanics(  # the ring's own inertia is negligible here (≈ 1e-12)
            shaft_inertia_kgm2=np.array([v["inertia_kgm2"] for _, v in members]),
            viscous_nms=np.array([v["damping_nms"] for _, v in members]),
            coulomb_nm=np.array([v["coulomb_nm"] for _, v in members]),
        )
        gain = np.array([v["torque_constant_nm_per_v"] for _, v in members]) / self.g_replay
        delta = np.array([v["offset_rad"] for _, v in members])
        c, s = np.cos(delta), np.sin(delta)

        def series(name):
            rows = []
            for p, _ in members:
                v = getattr(p, name)
                rows.append(np.concatenate([v, np.full(n_max - len(v), v[-1])]))
            return np.array(rows).T  # (n_max, batch)

        ts = self.ts
        if kind == "dq":
            v_d, v_q = series("v_d"), series("v_q")
            # the ring sees the command turned by −δ, scaled to the member's G
            vq_true = gain * (v_q * c - v_d * s)
            vd_true = gain * (v_d * c + v_q * s)

            def at(table):
                return lambda t: table[min(round(t / ts), n_max - 1)]

            ctl = SpeedController.from_params(self.params, 0.0)
            drive = VqDrive(ctl, at(vq_true), at(vd_true), encoder_zero_counts=-_FINE // 2)
        else:
            v_x, v_y = series("v_x"), series("v_y")
            vx_true = gain * (v_x * c + v_y * s)
            vy_true = gain * (-v_x * s + v_y * c)

            def at(table):
                return lambda t: table[min(round(t / ts), n_max - 1)]

            drive = VoltageDrive(at(vx_true), at(vy_true), ts)
        theta0 = np.array([p.theta[0] for p, _ in members])
        omega0 = np.array([v["omega0_rad_s"][i] for i in which for v in values])
        run = simulate(
            model,
            drive,
            n_max * ts,
            substeps=self.substeps,
            theta0_rad=theta0,
            omega0_rad_s=omega0,
        )
        theta = run["theta"]
        out = []
        for i, p in enumerate(preps):
            cols = slice(i * n_c, (i + 1) * n_c)
            th = theta[p.n][:, cols]  # (rows, n_c)
            t = p.log.t_s
            e = p.windows
            out.append(np.diff(th[e], axis=0) / np.diff(t[e])[:, None])
        return out


def fit_shaft(
    logs: list[DriveLog],
    params: PadParams,
    *,
    window: int = 8,
    substeps: int = 8,
    max_iterations: int = 30,
) -> ShaftFit:
    """Identify the engaged shaft from drive logs (module docstring).

    Parameters
    ----------
    logs
        Drive logs (:func:`~pad_design.identification.bench_data.read_log`).
    params
        The base parameters: gear ratio, encoder, sample rate, delay and output path
        of the drive that wrote the logs.
    window
        Samples per speed window of the output-error residual.
    substeps
        RK4 steps per sample of the replay.
    max_iterations
        Jacobian evaluations of the output-error fit at most.

    Returns
    -------
    ShaftFit
    """
    from scipy.optimize import least_squares

    if not logs:
        raise InputError("no drive log given")
    direction = _direction(logs, params)
    ts = params.drive.sample_time_s
    preps = [_grid(log, ts, direction, window) for log in logs]
    for p in preps:
        if len(p.windows) < 4:
            raise InputError(
                f"{p.log.source}: {len(p.n)} rows make fewer than 4 speed windows of "
                f"{window} samples: too short to identify the shaft"
            )
    scale_known = any(log.known_torque for log in logs)
    guess = _equation_error(preps, params, scale_known)
    free = NAMES if scale_known else NAMES[1:]
    fixed = dict(guess)
    measured = [_windowed(p.log.t_s, p.theta, p.windows) for p in preps]
    y = np.concatenate(measured)
    replay = _Replay(preps, params, substeps)

    def coords(values):
        out = []
        for name in free:
            v = values[name]
            if name in ("inertia_kgm2", "damping_nms", "torque_constant_nm_per_v"):
                out.append(math.log(v))
            elif name == "coulomb_nm":
                out.append(v / _TC_SCALE)
            else:
                out.append(v)
        return np.array(out)

    # forward-difference steps in the coordinates: the physical ones, then each log's
    # initial speed Ω₀ (a nuisance parameter: a log may start at speed, and a wrong Ω₀
    # would bias J_eq, which the first milliseconds after each step determine)
    n_free = len(free)
    steps = np.array([{"coulomb_nm": 0.02}.get(n, 0.01) for n in free] + [0.05] * len(preps))

    def candidate(x: np.ndarray) -> dict:
        v = _values_from(x[:n_free], free, fixed)
        v["omega0_rad_s"] = x[n_free:]
        return v

    def residuals_of(xs: np.ndarray) -> np.ndarray:
        """(n_res, n_candidates) residuals for candidate coordinates xs (n_x, n_c)."""
        vals = [candidate(xs[:, j]) for j in range(xs.shape[1])]
        sims = replay.speeds(vals)
        return np.concatenate(sims, axis=0) - y[:, None]

    cache: dict[bytes, np.ndarray] = {}

    def fun(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = residuals_of(x[:, None])[:, 0]
        return cache[key]

    def jac(x):
        xs = np.column_stack([x] + [x + steps[i] * np.eye(len(x))[i] for i in range(len(x))])
        r = residuals_of(xs)
        cache.clear()
        cache[x.tobytes()] = r[:, 0]
        return (r[:, 1:] - r[:, :1]) / steps

    # two starts: the equation error's guess and the base motor's own shaft (the equation
    # error is poorly conditioned when T_c and the offset's constant torque look alike);
    # the output error begins from the one whose replay is closer to the logs
    from pad_design.model import rigid_coefficients

    rc = rigid_coefficients(params.replace(load=NO_LOAD))
    base_guess = dict(
        guess,
        inertia_kgm2=rc.inertia_kgm2 if scale_known else guess["inertia_kgm2"],
        damping_nms=rc.damping_nms,
        torque_constant_nm_per_v=rc.torque_constant_nm_per_v,
        coulomb_nm=params.motor.coulomb_nm,
    )
    starts = [np.concatenate([coords(g), [p.omega0 for p in preps]]) for g in (guess, base_guess)]
    first = residuals_of(np.column_stack(starts))
    x0 = starts[int(np.argmin(np.sum(first**2, axis=0)))]
    if not np.all(np.isfinite(fun(x0))):
        raise InputError("the replay of the logs diverged from the first guess")
    lower = np.array(
        [0.0 if n == "coulomb_nm" else -np.inf for n in free] + [-np.inf] * len(preps)
    )
    sol = least_squares(
        fun,
        x0,
        jac=jac,
        bounds=(lower, np.inf),
        method="trf",
        x_scale="jac",
        max_nfev=max_iterations,
    )
    res = sol.fun
    s2 = float(res @ res) / max(res.size - len(sol.x), 1)
    jm = jac(sol.x)
    inflation = _inflation(res, [len(m) for m in measured])
    cov = np.linalg.pinv(jm.T @ jm) * s2 * inflation
    count_rad = 2 * math.pi * params.motor.gear_ratio / params.drive.counts_per_rev
    for i, name in enumerate(free):  # the method's resolution, in the coordinates
        res95 = METHOD_RESOLUTION[name]
        if name == "coulomb_nm":
            res95 = res95 / _TC_SCALE
        elif name == "offset_rad":
            res95 = res95 * count_rad
        cov[i, i] += (res95 / Z95) ** 2
    cov = cov[:n_free, :n_free]  # the physical parameters (Ω₀ marginalised)
    values = _values_from(sol.x[:n_free], free, fixed)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    intervals = {}
    for i, name in enumerate(free):
        lo, hi = sol.x[i] - Z95 * sd[i], sol.x[i] + Z95 * sd[i]
        a, b = (
            _values_from(np.array([lo]), (name,), {})[name],
            _values_from(np.array([hi]), (name,), {})[name],
        )
        intervals[name] = (float(min(a, b)), float(max(a, b)))
    sims = replay.speeds([candidate(sol.x)])
    traces = []
    for p, m, s in zip(preps, measured, sims, strict=True):
        t_mid = 0.5 * (p.log.t_s[p.windows[1:]] + p.log.t_s[p.windows[:-1]])
        traces.append((p.log.source, t_mid, m, s[:, 0]))
    relative_rms = float(math.sqrt(np.mean(res**2)) / math.sqrt(np.mean(y**2)))
    problems = []
    if relative_rms > MAX_RELATIVE_RMS:
        problems.append(
            f"the drive logs: the fitted shaft misses the measured speed by {relative_rms:.1%} "
            f"RMS (at most {MAX_RELATIVE_RMS:.0%}); check the loads given with each log, "
            "the sample rate and the encoder resolution"
        )
    return ShaftFit(
        values={k: float(v) for k, v in values.items()},
        intervals=intervals,
        covariance=cov,
        direction=direction,
        scale_known=scale_known,
        relative_rms=relative_rms,
        traces=traces,
        first_guess=guess,
        problems=tuple(problems),
        coordinates=sol.x[:n_free],
        free=free,
    )


def _inflation(res: np.ndarray, lengths: list[int], max_lag: int = 50) -> float:
    """The long-run variance factor 1 + 2 Σ_k w_k ρ_k of the residuals (Bartlett weights
    w_k = 1 − k/(L+1), L = ``max_lag``), within each log: s²(JᵀJ)⁻¹ assumes independent
    residuals, and a replay's residuals are correlated (Newey–West)."""
    lags = np.arange(1, max_lag + 1)
    acf = np.zeros(max_lag)
    den = 0.0
    start = 0
    for n in lengths:
        r = res[start : start + n]
        start += n
        den += float(r @ r)
        for k in lags[lags < n]:
            acf[k - 1] += float(r[:-k] @ r[k:])
    if den <= 0:
        return 1.0
    rho = acf / den
    w = 1.0 - lags / (max_lag + 1)
    return max(1.0, 1.0 + 2.0 * float(np.sum(w * rho)))
