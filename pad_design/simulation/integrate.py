"""Batched fixed-step RK4 of the sampled-data loop, with decimated recording.

The whole run is one compiled call (the kernel's
``run_periods_*``): per member and control period T_s the drive samples the shaft
angle (the controller's own float32 step inside), the voltage is held over the
period (zero-order hold) while ``substeps`` RK4 steps of ``h = T_s / substeps``
advance the member, switching between the engaged and the free ring at located
events, and the channels are recorded every ``record_every`` periods into
preallocated arrays. The drive's schedules are tabulated first
(:func:`pad_design.simulation.drive.tabulate`).

The per-period loop of :func:`simulate` (the drive in Python, one compiled call of
:func:`pad_design.simulation.kernel.advance_period` per period) runs the drives the
compiled loop does not take (``output_updates`` > 1, the alignment, a user load
``torque_fn``) and is the reference the compiled loop is tested against, bit for bit
(tests/test_compiled_loop.py). Either way the kernel keeps the run's minimum F_N,
contact losses, time out of contact and tooth slips without storing substeps, and per
period the F_N minimum and mean.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pad_design.errors import InfeasibleError, InputError
from pad_design.simulation import kernel as _kernel
from pad_design.simulation import layout
from pad_design.units import as_real

__all__ = ["PeriodStepper", "SimulationResult", "simulate", "warm_up"]

#: recorded channels: ``f_n`` is the minimum over each period and ``f_n_mean`` its mean (N);
#: ``rel_angle`` the free ring's angle relative to kθ at the period's start (0 engaged)
CHANNELS = (
    "theta",
    "omega",
    "f_n",
    "f_n_mean",
    "delta_alpha",
    "v_x",
    "v_y",
    "v_q",
    "rel_angle",
    "r",
)


class PeriodStepper:
    """Advance a model's batch state over whole control periods with the compiled RK4.

    Holds the kernel's scratch, the mode of each member and the running
    summaries (min F_N, contact losses, tooth slips, time out of contact) of one run.

    Parameters
    ----------
    model
        :class:`~pad_design.simulation.model.PadModel` or ``RigidModel``.
    substeps
        RK4 steps per period.
    """

    def __init__(self, model, substeps: int, tolerance: float | None = None) -> None:
        if not (isinstance(substeps, int) and substeps >= 1):
            raise InputError(f"substeps = {substeps!r}; it must be a whole number ≥ 1")
        self.model = model
        self.substeps = substeps
        #: None: fixed-step RK4; a number: the error-controlled step at that tolerance
        self.tolerance = tolerance
        batch, n_state = model.batch, model.n_state
        kn = layout
        self.work = np.zeros((batch, kn.W_ROWS, n_state))
        #: 1 engaged, 0 free, per member
        self.mode = model.initial_mode()
        #: rows kernel.S_*: min F_N, relative angle in flight, last angle, θ at the first
        #: slip, time out of contact
        self.summary = np.zeros((kn.S_COUNT, batch))
        self.summary[kn.S_MIN_FN] = np.inf
        self.summary[kn.S_THETA_SLIP] = np.nan
        #: rows kernel.C_*: net teeth slipped, all slips, contact losses
        self.counts = np.zeros((kn.C_COUNT, batch), np.int64)
        #: rows kernel.R_*: F_N min and mean over the last period, relative angle and r at
        #: its start
        self.period = np.zeros((kn.R_COUNT, batch))

    def step(self, x: np.ndarray, v_x: np.ndarray, v_y: np.ndarray, ts_s: float) -> None:
        """Advance ``x`` (C-contiguous ``(n_state, batch)``) in place by one period ``ts_s``."""
        _kernel.advance_period(
            self.model.kind,
            x,
            np.ascontiguousarray(v_x, float),
            np.ascontiguousarray(v_y, float),
            ts_s / self.substeps,
            self.substeps,
            self.model.p,
            self.model.pm,
            self.mode,
            self.work,
            self.summary,
            self.counts,
            self.period,
            self.tolerance,
        )


@dataclass
class SimulationResult:
    """A batch of simulated runs: decimated channels and whole-run summaries.

    Channels have shape ``(n_records, batch)`` at times ``t_s`` (the control
    samples kept, every ``record_every``-th); summaries have shape ``(batch,)``
    and cover every substep.
    """

    mode: str
    gear_ratio: int
    ts_s: float
    substeps: int
    duration_s: float
    t_s: np.ndarray
    channels: dict[str, np.ndarray]
    min_normal_force_n: np.ndarray
    teeth_slipped: np.ndarray
    """Net teeth slipped (signed, positive when the ring runs ahead of the shaft)."""
    teeth_slipped_abs: np.ndarray
    """Every tooth skip counted once, either direction."""
    time_free_s: np.ndarray
    """Time out of contact (the ring free), s."""
    contact_losses: np.ndarray
    """How many times the ring left the gear."""
    time_in_limit_s: np.ndarray
    theta_first_slip_rad: np.ndarray
    """Shaft angle at the first tooth skip (NaN if none), the stall angle of Fig. 8."""
    delta_alpha_min_rad: np.ndarray
    delta_alpha_max_rad: np.ndarray
    """Δα envelope in electric rad (divide by k for mechanical rad)."""
    final_state: np.ndarray
    omega_ref_rad_s: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def batch(self) -> int:
        """Number of runs."""
        return self.min_normal_force_n.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def plot(self, index: int = 0, axes=None, title: str = ""):
        """Speed, Δα (electric rad) and F_N of run ``index`` against time; returns the axes.

        See :func:`pad_design.plotting.pullout.plot_run` (matplotlib is imported here).
        """
        from pad_design.plotting.pullout import plot_run

        return plot_run(self, index, axes, title)


#: the recorded channels of one call may use at most this much memory
MAX_RECORD_BYTES = 4 * 2**30
#: the state is checked for non-finite values this often (periods) and at the end
DIVERGENCE_CHECK_PERIODS = 200


#: RK4 is stable for |λh| < 2.78 on the imaginary axis; keep a margin below it
RK4_STABLE_OMEGA_H = 2.0


def _check_step_size(model, h_s: float, substeps: int) -> None:
    """Refuse an RK4 step too long for the free ring's bender mode (the stiffest)."""
    motors = getattr(model, "motors", [model.params.motor])
    omega = 2 * math.pi * max(max(m.f_x_hz, m.f_y_hz) for m in motors)
    if omega * h_s > RK4_STABLE_OMEGA_H:
        need = math.ceil(substeps * omega * h_s / RK4_STABLE_OMEGA_H)
        raise InputError(
            f"the RK4 step T_s/{substeps} = {h_s:.3g} s is too long for the "
            f"{omega / (2 * math.pi):.4g} Hz bender mode (ω·h = {omega * h_s:.2f} > "
            f"{RK4_STABLE_OMEGA_H:g}): use substeps ≥ {need}"
        )


def _check_finite(x: np.ndarray, n: int, ts: float, substeps: int) -> None:
    """A non-finite state is an error naming the likely cause, never a verdict."""
    bad = ~np.all(np.isfinite(x), axis=0)
    if np.any(bad):
        members = np.flatnonzero(bad)
        raise InfeasibleError(
            f"the simulated state became non-finite by t = {(n + 1) * ts:.6g} s in run(s) "
            f"{', '.join(str(i) for i in members[:5])}{' …' if members.size > 5 else ''}: a "
            f"non-finite or out-of-range input (amplitude, load, initial state), or an "
            f"integration that diverged (RK4 step T_s/{substeps} = {ts / substeps:.3g} s "
            "against the stiffest mode, or an unstable sampled loop, e.g. too low a sample "
            "rate); check the inputs, or raise substeps"
        )


#: with a progress callback, the compiled loop returns to Python this many times per run
PROGRESS_CHUNKS = 20
#: and at least every this many member-substeps (about a second on one core), so that a
#: signal (Ctrl-C, SIGTERM) is handled within about a second whatever the run's length
MAX_SUBSTEPS_PER_CALL = 2_000_000


def _run_compiled(model, drive, plan, stepper, x, n_total, ts, record_every, recorded, on_sample):
    """Run every period in the compiled loop (in chunks of periods when ``on_sample`` wants
    progress); returns (Δα min, Δα max, periods in the limit) per member."""
    batch = model.batch
    plan.constants[layout.D_K] = model.k  # Δα = (angle of the voltage) − kθ, the model's k
    envelope = np.empty((layout.E_COUNT, batch))
    envelope[layout.E_DA_MIN], envelope[layout.E_DA_MAX] = np.inf, -np.inf
    envelope[layout.E_PSI] = plan.psi
    limit_steps = np.zeros(batch, np.int64)
    chunk = n_total if on_sample is None else -(-n_total // PROGRESS_CHUNKS)
    chunk = max(min(chunk, MAX_SUBSTEPS_PER_CALL // (batch * stepper.substeps)), 1)
    for n0 in range(0, n_total, chunk):
        n1 = min(n0 + chunk, n_total)
        _kernel.run_periods(
            model.kind, n0, n1, x, stepper.substeps, ts / stepper.substeps, model.p, model.pm,
            stepper.mode, stepper.work, stepper.summary, stepper.counts, stepper.period,
            plan.kind, plan.constants, plan.step_constants, plan.vd_step_constants,
            plan.cstate, plan.integrator, plan.fault, plan.schedules, plan.queue, recorded,
            envelope, limit_steps, record_every, plan.firmware, stepper.tolerance,
            plan.fixed, plan.q_integrator,
        )  # fmt: skip
        _check_finite(x, n1 - 1, ts, stepper.substeps)
        if on_sample is not None:
            on_sample(n1, n_total)
    plan.write_back(drive, envelope[layout.E_PSI])
    return envelope[layout.E_DA_MIN], envelope[layout.E_DA_MAX], limit_steps


def _run_per_period(model, drive, stepper, x, n_total, ts, record_every, recorded, on_sample):
    """Run every period with the drive sampled from Python and one compiled call of the
    kernel per period: the reference of :func:`_run_compiled`, and the path of the drives
    it does not take (``output_updates`` > 1, the alignment, a user load ``torque_fn``).
    Returns (Δα min, Δα max, periods in the limit) per member."""
    batch = model.batch
    k_gear = float(model.k)
    ch = dict(zip(CHANNELS, recorded, strict=True))
    limit_steps = np.zeros(batch, np.int64)
    da_min = np.full(batch, np.inf)
    da_max = np.full(batch, -np.inf)
    vector = drive.mode == "vector"
    for n in range(n_total):
        t = n * ts
        model.sample_user_torque(t, x)
        theta = x[4]
        out = drive.sample(n, t, theta)
        da = out.angle_rad - k_gear * theta
        if vector:
            da = math.pi - np.mod(math.pi - da, 2 * math.pi)
        np.minimum(da_min, da, out=da_min)
        np.maximum(da_max, da, out=da_max)
        limit_steps += out.in_limit
        keep = bool(record_every) and n % record_every == 0
        if keep:
            j = n // record_every
            ch["theta"][j] = theta
            ch["omega"][j] = x[5]
            ch["delta_alpha"][j] = da
            ch["v_x"][j] = out.v_x if np.ndim(out.v_x) == 1 else out.v_x[0]
            ch["v_y"][j] = out.v_y if np.ndim(out.v_y) == 1 else out.v_y[0]
            ch["v_q"][j] = out.v_q_cmd
        if np.ndim(out.v_x) == 1:
            stepper.step(x, out.v_x, out.v_y, ts)
            fn_min, fn_mean = stepper.period[layout.R_FN_MIN], stepper.period[layout.R_FN_MEAN]
            start = stepper.period[[layout.R_REL_ANGLE, layout.R_RADIUS]].copy()
        else:  # faster output: the m updates of the period in turn, each held T_s/m
            m = out.v_x.shape[0]
            fn_min, fn_mean = np.full(batch, np.inf), np.zeros(batch)
            for i in range(m):
                stepper.step(x, out.v_x[i], out.v_y[i], ts / m)
                if i == 0:
                    start = stepper.period[[layout.R_REL_ANGLE, layout.R_RADIUS]].copy()
                fn_min = np.minimum(fn_min, stepper.period[layout.R_FN_MIN])
                fn_mean = fn_mean + stepper.period[layout.R_FN_MEAN] / m
        if keep:  # the period's contact quantities
            ch["f_n"][j], ch["f_n_mean"][j] = fn_min, fn_mean
            ch["rel_angle"][j], ch["r"][j] = start
        if on_sample is not None and n % 100 == 0:
            on_sample(n, n_total)
        if n % DIVERGENCE_CHECK_PERIODS == DIVERGENCE_CHECK_PERIODS - 1 or n == n_total - 1:
            _check_finite(x, n, ts, stepper.substeps)
    return da_min, da_max, limit_steps


def simulate(
    model,
    drive,
    duration_s: float,
    *,
    substeps: int = 10,
    tolerance: float | None = None,
    record_every: int = 1,
    theta0_rad: np.ndarray | float = 0.0,
    omega0_rad_s: np.ndarray | float = 0.0,
    on_sample: Callable[[int, int], None] | None = None,
    on_start: Callable[[], None] | None = None,
) -> SimulationResult:
    """Simulate the sampled drive on ``model`` for ``duration_s``.

    Parameters
    ----------
    model
        :class:`~pad_design.simulation.model.PadModel` or
        :class:`~pad_design.simulation.model.RigidModel`.
    drive
        :class:`~pad_design.simulation.drive.VectorDrive` or
        :class:`~pad_design.simulation.drive.OpenLoopDrive`.
    duration_s
        Length of the run; rounded to whole control periods.
    substeps
        RK4 steps per control period (≥ 1; the default 10 is the accuracy
        reference of the tests).
    tolerance
        None (default): the fixed-step RK4. A number in (0, 1e-3]: instead, the
        error-controlled Dormand–Prince 5(4) step with the contact's separation and
        re-engagement located as events; the tolerance bounds each step's error in
        units of an electric radian (θ), 1 rad/s (Ω) and ρ (the free ring). Not yet the
        default (docs/simulation.md says what it is checked against).
    record_every
        Keep the channels every this many control periods (0: summaries only).
    theta0_rad, omega0_rad_s
        Initial shaft angle and speed (scalars or per member).
    on_sample
        Progress callback ``fn(n, n_total)``: called about ``PROGRESS_CHUNKS`` times per
        run (every 100 periods in the per-period loop).
    on_start
        Called once the run's settings are checked, before the first period (whose
        first call of a fresh install compiles the kernels): e.g. to say so.

    Returns
    -------
    SimulationResult

    Examples
    --------
    Vector control at 17 rad/s on the preset, half a second:

    >>> import pad_design as pd
    >>> p = pd.preset()
    >>> controller = pd.tune(p, bandwidth_hz=13.0).controller
    >>> run = pd.simulate(pd.PadModel(p), pd.VectorDrive(controller, 17.0), 0.5)
    >>> pd.pullout_report(run).passed
    True
    >>> run.plot()  # doctest: +SKIP
    """
    duration_s = as_real(duration_s, "duration_s")
    if duration_s <= 0:
        raise InputError(f"duration = {duration_s!r} s; it must be > 0")
    for name, value, lo in (("substeps", substeps, 1), ("record_every", record_every, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
            raise InputError(f"{name} = {value!r} must be a whole number ≥ {lo}")
    for name, value in (("theta0_rad", theta0_rad), ("omega0_rad_s", omega0_rad_s)):
        arr = np.asarray(value)
        if arr.dtype.kind not in "iuf" or not np.all(np.isfinite(arr)):
            raise InputError(f"{name} = {value!r} must be finite numbers")
    if tolerance is not None:
        tolerance = as_real(tolerance, "tolerance")
        if not (0.0 < tolerance <= 1e-3):
            raise InputError(f"tolerance = {tolerance!r}; allowed: 0 < tolerance ≤ 1e-3")
    else:
        _check_step_size(model, drive.ts_s / substeps, substeps)
    stepper = PeriodStepper(model, substeps, tolerance)
    ts = drive.ts_s
    n_total = max(round(duration_s / ts), 1)
    batch = model.batch
    x = np.ascontiguousarray(model.initial_state(theta0_rad, omega0_rad_s, drive.initial_vd_v))
    drive.start(x[4].copy())
    n_rec = -(-n_total // record_every) if record_every else 0
    record_bytes = n_rec * batch * len(CHANNELS) * 8
    if record_bytes > MAX_RECORD_BYTES:
        raise InputError(
            f"duration {duration_s:g} s × {batch} run(s) would record "
            f"{record_bytes / 2**30:.3g} GiB (limit {MAX_RECORD_BYTES / 2**30:g} GiB); "
            "shorten the run or record less often"
        )
    recorded = np.empty((len(CHANNELS), n_rec, batch))
    if on_start is not None:
        on_start()
    plan = drive.plan(n_total) if hasattr(drive, "plan") and model.torque_fn is None else None
    if plan is not None:  # the whole run in compiled code
        da_min, da_max, limit_steps = _run_compiled(
            model, drive, plan, stepper, x, n_total, ts, record_every, recorded, on_sample
        )
    else:  # the drive stepped from Python, one compiled call per period
        da_min, da_max, limit_steps = _run_per_period(
            model, drive, stepper, x, n_total, ts, record_every, recorded, on_sample
        )
    ref = getattr(drive, "speed_ref", None)
    omega_ref = None
    if ref is not None:
        omega_ref = np.broadcast_to(
            np.asarray(ref(n_total * ts) if callable(ref) else ref, float), (batch,)
        ).copy()
    summary, counts = stepper.summary, stepper.counts
    return SimulationResult(
        mode=drive.mode,
        gear_ratio=int(model.k),
        ts_s=ts,
        substeps=substeps,
        duration_s=n_total * ts,
        t_s=np.arange(n_rec) * (record_every * ts) if n_rec else np.empty(0),
        channels=dict(zip(CHANNELS, recorded, strict=True)),
        min_normal_force_n=summary[layout.S_MIN_FN].copy(),
        teeth_slipped=counts[layout.C_NET_TEETH].copy(),
        teeth_slipped_abs=counts[layout.C_ALL_TEETH].copy(),
        time_free_s=summary[layout.S_FREE_TIME].copy(),
        contact_losses=counts[layout.C_LOSSES].copy(),
        time_in_limit_s=limit_steps * ts,
        theta_first_slip_rad=summary[layout.S_THETA_SLIP].copy(),
        delta_alpha_min_rad=da_min,
        delta_alpha_max_rad=da_max,
        final_state=x.copy(),
        omega_ref_rad_s=omega_ref,
    )


def warm_up() -> float:
    """Load the C core (building it if its sources changed since the install) and run
    each drive kind; return the seconds it took
    (:func:`pad_design.simulation.kernel.warm_up`, then a two-period run of each drive kind
    on one member and on two)."""
    import time

    from pad_design.controller import SpeedController
    from pad_design.params import preset
    from pad_design.simulation.drive import OpenLoopDrive, VectorDrive
    from pad_design.simulation.model import PadModel

    t0 = time.perf_counter()
    _kernel.warm_up()
    params = preset()
    ctl = SpeedController.from_params(params, ki_v_per_rad=1.0)  # any gains: the types count
    for batch in (1, 2):  # the serial and the parallel build
        for drive in (
            VectorDrive(ctl, 1.0),
            OpenLoopDrive(10.0, 1.0, ctl.ts_s, params.motor.gear_ratio),
        ):
            simulate(PadModel(params, batch), drive, 2 * ctl.ts_s)
    return time.perf_counter() - t0
