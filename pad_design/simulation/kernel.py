"""The simulator's compiled core (``csrc/``, C), bound with ``ctypes``: the one
implementation of the physics, the RK4 and the whole-trajectory loop.

Nothing in the core is retyped: the engaged rigid model (13) with its normal force (13a)
and tooth force, the free ring, the mesh A(θ) and the charges are printed from the
derivation into ``csrc/pad_equations.h`` and the array layout from
``pad_design.simulation.layout`` into ``csrc/pad_layout.h``
(``python -m pad_design.regenerate``; tests/test_generated.py fails when they are stale).
Written by hand in ``csrc/pad_core.c``: the switching between the two modes (documented
in :mod:`pad_design.simulation.model`), the shaft losses and loads, the classical RK4
over one control period and the whole-trajectory loop (per member, every period's drive
sample, its RK4 substeps and its recorded channels). The controller inside is the
firmware's own step, ``pad_controller.c`` as ``--reference-c`` ships it, with the gains
of :attr:`SpeedController.step_constants
<pad_design.controller.SpeedController.step_constants>` read at run time; or, with
``firmware=``, the step of a firmware directory (:func:`firmware_step`).

Parameters reach the core as two float64 arrays: ``p`` (motor and contact constants,
``(batch, P_COUNT)``, a row per member) and ``pm`` (per-member values,
``(M_COUNT, batch)``). States are laid out ``(state, batch)`` as in
:mod:`pad_design.simulation.model`. Members are split over threads (ctypes releases the
GIL); :func:`set_num_threads` sets how many.
"""

from __future__ import annotations

import ctypes
import itertools
import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait

import numpy as np

from pad_design.errors import InputError
from pad_design.simulation import build, layout
from pad_design.simulation.layout import M_COUNT, P_COUNT, W_ROWS

__all__ = [
    "PARALLEL_MIN_BATCH",
    "advance_period",
    "align_step",
    "contact_batch",
    "controller_step",
    "derivatives",
    "firmware_step",
    "gains_struct",
    "get_num_threads",
    "is_compiled",
    "q_controller_step",
    "q_gains_struct",
    "run_periods",
    "set_num_threads",
    "warm_up",
]

#: batches at least this large are split over threads (a thread costs ~20 µs per call)
PARALLEL_MIN_BATCH = 16

_P = ctypes.c_void_p
_I64 = ctypes.c_int64


class _Gains(ctypes.Structure):
    """``pad_rt_gains_t`` (csrc/pad_core.h)."""

    _fields_ = [
        *((name, ctypes.c_float) for name in (
            "ki_ts", "kp", "vq_limit", "v_limit", "vd", "speed_scale", "angle_scale",
            "advance_s", "angle_offset", "vd_vq_scale", "hold_v", "ref_max", "stuck_vq",
            "stuck_ref_min",
        )),
        *((name, ctypes.c_int32) for name in (
            "cpr", "gear_ratio", "counter_bits", "counter_modulus", "direction", "max_delta",
            "stuck_samples", "max_delta_change", "stop_decel", "stall_samples",
        )),
        *((name, ctypes.c_float) for name in (
            "align_step", "align_direction_step", "align_low_v", "align_inv_ratio",
            "align_counts_per_rad",
        )),
        *((name, ctypes.c_int32) for name in (
            "align_sweep", "align_rest", "align_timeout", "align_direction",
            "align_direction_counts", "vd_speed_nodes", "vd_vq_nodes", "vd_speed_shift",
        )),
        ("vd_table", _P),
    ]  # fmt: skip


class _QGains(ctypes.Structure):
    """``pad_rt_q_gains_t`` (csrc/pad_core.h)."""

    _fields_ = [
        *((name, ctypes.c_int32) for name in (
            "q_bits", "ki_ts", "kp", "vd", "vq_limit", "v_limit", "speed_scale", "hold_v",
            "ref_max", "stuck_vq", "stuck_ref_min", "stuck_samples", "stall_samples", "cpr",
            "gear_ratio", "counter_bits", "counter_modulus", "direction", "max_delta",
            "max_delta_change", "stop_decel",
        )),
        ("align_step_turns", ctypes.c_uint32),
        ("align_direction_step_turns", ctypes.c_uint32),
        ("align_low_v", ctypes.c_int32),
        ("align_inv_ratio_q30", ctypes.c_int32),
        *((name, ctypes.c_int32) for name in (
            "align_sweep", "align_rest", "align_timeout", "align_direction",
            "align_direction_counts", "delay", "angle_compensation", "vd_speed_nodes",
            "vd_vq_nodes", "vd_speed_shift", "vd_vq_shift",
        )),
        ("vd_table", _P),
    ]  # fmt: skip


class _Run(ctypes.Structure):
    """``pad_run_t`` (csrc/pad_core.h)."""

    _fields_ = [
        *((name, _I64) for name in (
            "batch", "n_state", "substeps", "kind", "drive_kind", "delay", "n_rec",
            "record_every",
        )),
        ("h", ctypes.c_double),
        ("tolerance", ctypes.c_double),
        *((name, _P) for name in (
            "x", "p", "pm", "mode", "work", "summary", "counts", "rec", "dc", "gains",
            "gains_vd", "q_gains", "step", "cstate", "integrator", "q_integrator", "fault",
        )),
        ("table", _P * 3),
        ("scale", _P * 3),
        ("table_rows", _I64 * 3),
        ("table_cols", _I64 * 3),
        *((name, _P) for name in ("queue", "channels", "envelope", "limit_steps")),
    ]  # fmt: skip


def _library(lib=None):
    lib = lib or build.core_library()
    if not getattr(lib, "_pad_typed", False):
        lib.pad_core_advance_period.argtypes = [_P, _P, _P, _I64, _I64]
        lib.pad_core_run_periods.argtypes = [_P, _I64, _I64, _I64, _I64]
        lib.pad_core_derivatives.argtypes = [_P, _P, _P, _P]
        lib.pad_core_contact.argtypes = [_P, _P, _P, _P]
        lib.pad_core_step_batch.argtypes = [_P, _P, _I64, *([_P] * 9)]
        lib.pad_core_step_q_batch.argtypes = [_P, _I64, *([_P] * 9)]
        lib.pad_core_align_batch.argtypes = [_P, _P, _I64, *([_P] * 10)]
        lib.pad_core_struct_size.argtypes = [ctypes.c_int]
        lib.pad_core_struct_size.restype = _I64
        for which, struct in enumerate((_Run, _Gains, _QGains)):
            if lib.pad_core_struct_size(which) != ctypes.sizeof(struct):
                raise RuntimeError(
                    f"the simulator core's {struct.__doc__.split('``')[1]} is "
                    f"{lib.pad_core_struct_size(which)} bytes, its binding's "
                    f"{ctypes.sizeof(struct)}: csrc/pad_core.h and kernel.py disagree"
                )
        for fn in ("pad_core_advance_period", "pad_core_run_periods", "pad_core_derivatives",
                   "pad_core_contact", "pad_core_step_batch",
                   "pad_core_step_q_batch", "pad_core_align_batch"):  # fmt: skip
            getattr(lib, fn).restype = None
        lib._pad_typed = True
    return lib


def _ptr(a: np.ndarray, dtype, name: str) -> int:
    """The address of ``a``, which must be C-contiguous of ``dtype`` (the core writes to it)."""
    if a.dtype != dtype or not a.flags.c_contiguous:
        raise TypeError(f"{name}: the core needs a C-contiguous {np.dtype(dtype)} array")
    return a.ctypes.data


# ---- threads ------------------------------------------------------------------------------

_THREADS = max(int(os.environ.get("PAD_DESIGN_NUM_THREADS", os.cpu_count() or 1)), 1)
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def set_num_threads(n: int) -> None:
    """Split batches over ``n`` threads (default: ``$PAD_DESIGN_NUM_THREADS`` or the CPUs)."""
    global _THREADS
    if isinstance(n, bool) or not (isinstance(n, int) and n >= 1):
        raise InputError(f"threads = {n!r}; it must be a whole number ≥ 1")
    _THREADS = n


def get_num_threads() -> int:
    """The number of threads batches are split over."""
    return _THREADS


def _split(fn, batch: int) -> None:
    """``fn(b0, b1)`` over contiguous ranges of members, on threads for large batches."""
    global _POOL
    threads = min(_THREADS, batch) if batch >= PARALLEL_MIN_BATCH else 1
    if threads <= 1:
        fn(0, batch)
        return
    with _POOL_LOCK:
        if _POOL is None or _POOL._max_workers < threads:
            _POOL = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="pad-core")
        pool = _POOL
    # more ranges than threads, taken in turn: members differ in cost (speed, contact)
    edges = np.linspace(0, batch, min(batch, 8 * threads) + 1).round().astype(int)
    futures = [pool.submit(fn, int(a), int(b)) for a, b in itertools.pairwise(edges)]
    try:
        for f in futures:
            f.result()
    finally:  # a signal (SIGTERM, Ctrl-C) lands here: the threads still write the arrays
        wait(futures)


# ---- the arrays of a run ------------------------------------------------------------------


def _base_run(
    kind, x, p, pm, mode, work, summary, counts, rec, h=0.0, substeps=1, tolerance=None
) -> _Run:
    n_state, batch = x.shape
    if p.shape != (batch, P_COUNT) or pm.shape != (M_COUNT, batch):
        raise ValueError("p must be (batch, P_COUNT) and pm (M_COUNT, batch)")
    if work.shape != (batch, W_ROWS, n_state):
        raise ValueError("work must be (batch, W_ROWS, n_state)")
    run = _Run()
    run.batch, run.n_state, run.substeps, run.kind = batch, n_state, int(substeps), int(kind)
    run.h = float(h)
    run.tolerance = 0.0 if tolerance is None else float(tolerance)
    run.x = _ptr(x, np.float64, "x")
    run.p = _ptr(p, np.float64, "p")
    run.pm = _ptr(pm, np.float64, "pm")
    run.mode = _ptr(mode, np.int64, "mode")
    run.work = _ptr(work, np.float64, "work")
    run.summary = _ptr(summary, np.float64, "summary")
    run.counts = _ptr(counts, np.int64, "counts")
    run.rec = _ptr(rec, np.float64, "rec")
    return run


def gains_struct(constants: tuple) -> tuple[ctypes.Structure, tuple]:
    """The core's gains from :attr:`SpeedController.step_constants
    <pad_design.controller.SpeedController.step_constants>`; returns the structure and
    the arrays it points into (keep them alive while it is used)."""
    (ki_ts, kp, vq_lim, v_lim, vd, speed_scale, angle_scale, advance_s, angle_offset,
     cpr, k, counter_bits, counter_modulus, direction, max_delta, max_change, stop_decel,
     hold_v, ref_max, stuck_vq, stuck_ref_min, stuck_samples, stall_samples,
     table, n_vq, speed_shift, vq_scale) = constants  # fmt: skip
    table = np.ascontiguousarray(table, np.float32)
    g = _Gains()
    g.ki_ts, g.kp, g.vq_limit, g.v_limit = ki_ts, kp, vq_lim, v_lim
    g.vd = float(np.asarray(vd, np.float32).flat[0])
    g.speed_scale, g.angle_scale, g.advance_s = speed_scale, angle_scale, advance_s
    g.angle_offset, g.vd_vq_scale = angle_offset, vq_scale
    g.hold_v, g.ref_max, g.stuck_vq, g.stuck_ref_min = hold_v, ref_max, stuck_vq, stuck_ref_min
    g.stuck_samples, g.max_delta_change = int(stuck_samples), int(max_change)
    g.stop_decel, g.stall_samples = int(stop_decel), int(stall_samples)
    g.cpr, g.gear_ratio, g.counter_bits = int(cpr), int(k), int(counter_bits)
    g.counter_modulus, g.direction, g.max_delta = (
        int(counter_modulus),
        int(direction),
        int(max_delta),
    )
    g.vd_vq_nodes, g.vd_speed_shift = int(n_vq), int(speed_shift)
    g.vd_speed_nodes = table.size // int(n_vq)
    g.vd_table = table.ctypes.data
    return g, (table,)


def q_gains_struct(fixed) -> tuple[ctypes.Structure, tuple]:
    """The core's fixed-point gains from a
    :class:`~pad_design.controller.FixedPointController`; returns the structure and the
    arrays it points into (keep them alive while it is used)."""
    c, i = fixed.controller, fixed.ints
    g = _QGains()
    g.q_bits = fixed.q_bits
    g.ki_ts, g.kp, g.vd, g.vq_limit = i["ki_ts"], i["kp"], i["vd"], i["vq_limit"]
    g.v_limit, g.speed_scale = i["v_limit"], i["speed_scale"]
    g.hold_v, g.ref_max, g.stuck_vq = i["hold_v"], i["ref_max"], i["stuck_vq"]
    g.stuck_ref_min, g.stuck_samples = i["stuck_ref_min"], c.stuck_samples
    g.stall_samples = c.stall_samples
    g.max_delta_change, g.stop_decel = c.max_delta_change, c.stop_decel_q16
    g.cpr, g.gear_ratio, g.counter_bits = c.counts_per_rev, c.gear_ratio, c.counter_bits
    g.counter_modulus, g.direction, g.max_delta = (
        c.counter_modulus, c.encoder_direction, c.max_delta,
    )  # fmt: skip
    g.delay, g.angle_compensation = c.delay_samples, int(bool(c.angle_compensation))
    table = np.ascontiguousarray(fixed.vd_table_q, np.int32)
    sch = c.vd_schedule
    if sch is None:
        g.vd_speed_shift, g.vd_vq_shift, g.vd_speed_nodes, g.vd_vq_nodes = -1, 0, 2, 2
        table = np.zeros(4, np.int32)
    else:
        g.vd_speed_shift, g.vd_vq_shift = sch.speed_shift, fixed.vq_shift
        g.vd_speed_nodes, g.vd_vq_nodes = sch.shape
    g.vd_table = table.ctypes.data
    return g, (table,)


def q_controller_step(fixed, state, counts, omega_ref, firmware=None):
    """The firmware's fixed-point step (the core's built-in ``pad_controller_q.c``) over a
    batch: ``state`` a :class:`~pad_design.controller.fixed_step.FixedPointState` (updated
    in place), ``counts`` the counter, ``omega_ref`` in rad/s (rounded to Q\\ *N* as
    :meth:`~pad_design.controller.FixedPointController.to_q`); returns (V_x, V_y, V_q) in
    volts (float32, the Q\\ *N* values exactly)."""
    batch = np.shape(counts)[0]
    gains, keep = q_gains_struct(fixed)
    integ = np.ascontiguousarray(state.integrator_q, np.int32).copy()
    ints = _ctrl_ints(state, batch)
    fault = np.array(state.fault, np.uint8, copy=True).reshape(batch)
    cnt = np.ascontiguousarray(np.broadcast_to(np.asarray(counts, np.int64), (batch,)))
    ref = np.ascontiguousarray(np.broadcast_to(np.asarray(omega_ref, np.float32), (batch,)))
    v_x, v_y, v_q = (np.empty(batch, np.float32) for _ in range(3))
    _library(firmware).pad_core_step_q_batch(
        ctypes.byref(gains), batch, integ.ctypes.data, ints.ctypes.data, fault.ctypes.data,
        cnt.ctypes.data, ref.ctypes.data, v_x.ctypes.data, v_y.ctypes.data, v_q.ctypes.data,
        None if firmware is None else firmware_step(firmware),
    )  # fmt: skip
    del keep
    state.integrator_q = integ.astype(np.int64)
    state.position, state.fault = ints[layout.CS_POSITION].copy(), fault
    state.hold, state.stuck = ints[layout.CS_HOLD].copy(), ints[layout.CS_STUCK].copy()
    state.last_delta = ints[layout.CS_LAST_DELTA].copy()
    state.hold_frac = ints[layout.CS_HOLD_FRAC].copy()
    state.hold_rate = ints[layout.CS_HOLD_RATE].copy()
    state.stall = ints[layout.CS_STALL].copy()
    state.last_counts = cnt.copy()
    return v_x, v_y, v_q


def _set_alignment(g, controller, q: bool, fixed=None) -> None:
    """The alignment's constants of ``controller`` (and ``fixed``'s) into a gains structure."""
    c = controller
    g.align_sweep, g.align_rest = c.align_sweep_samples, c.align_rest_samples
    g.align_timeout, g.align_direction = c.align_timeout_samples, c.align_direction_samples
    g.align_direction_counts = c.align_direction_counts
    if q:
        g.align_step_turns = c.align_step_turns
        g.align_direction_step_turns = c.align_direction_step_turns
        g.align_low_v, g.align_inv_ratio_q30 = fixed.align_low_v_q, c.align_inv_ratio_q30
    else:
        g.align_step, g.align_direction_step = c.align_step_rad, c.align_direction_step_rad
        g.align_low_v, g.align_inv_ratio = c.align_low_v_f32, c.align_inv_ratio_f32
        g.align_counts_per_rad = c.align_counts_per_electric_rad_f32


def align_step(controller, state, align, counts, *, fixed=None, firmware=None):
    r"""The firmware's alignment (``pad_ctrl_align_step``, or with ``fixed`` a
    :class:`~pad_design.controller.FixedPointController` ``pad_ctrl_q_align_step``; the
    core's built-in, or ``firmware``'s) over a batch: ``state`` the controller's state
    (float or fixed point) and ``align`` an
    :class:`~pad_design.controller.alignment.AlignmentState`, both updated in place;
    returns (V_x, V_y, status) as :meth:`SpeedController.align_step
    <pad_design.controller.SpeedController.align_step>` (the Q\ *N* volts exactly)."""
    batch = np.shape(counts)[0]
    gains, keep = gains_struct(controller.step_constants)
    _set_alignment(gains, controller, q=False)
    q_gains, q_keep = (None, ()) if fixed is None else q_gains_struct(fixed)
    if q_gains is not None:
        _set_alignment(q_gains, controller, q=True, fixed=fixed)
    integ = np.zeros(batch, np.float32)
    q_integ = np.zeros(batch, np.int32)
    if fixed is None:
        integ[:] = state.integrator_v
    else:
        q_integ[:] = state.integrator_q
    ints = _ctrl_ints(state, batch)
    fault = np.array(state.fault, np.uint8, copy=True).reshape(batch)
    al = np.ascontiguousarray(
        np.stack([align.phase, align.n, align.rest, align.mark, align.base]), np.int64
    )
    cnt = np.ascontiguousarray(np.broadcast_to(np.asarray(counts, np.int64), (batch,)))
    v_x, v_y = np.empty(batch, np.float32), np.empty(batch, np.float32)
    status = np.empty(batch, np.int32)
    fn = None if firmware is None else ctypes.cast(firmware.pad_sil_align, ctypes.c_void_p).value
    _library(firmware).pad_core_align_batch(
        ctypes.byref(gains), None if q_gains is None else ctypes.byref(q_gains), batch,
        integ.ctypes.data, q_integ.ctypes.data, ints.ctypes.data, fault.ctypes.data,
        al.ctypes.data, cnt.ctypes.data, v_x.ctypes.data, v_y.ctypes.data, status.ctypes.data,
        fn,
    )  # fmt: skip
    del keep, q_keep
    if fixed is None:
        state.integrator_v = integ
    else:
        state.integrator_q = q_integ.astype(np.int64)
    state.position, state.offset = ints[layout.CS_POSITION].copy(), ints[layout.CS_OFFSET].copy()
    state.hold, state.stuck = ints[layout.CS_HOLD].copy(), ints[layout.CS_STUCK].copy()
    state.last_delta = ints[layout.CS_LAST_DELTA].copy()
    state.hold_frac = ints[layout.CS_HOLD_FRAC].copy()
    state.hold_rate = ints[layout.CS_HOLD_RATE].copy()
    state.stall = ints[layout.CS_STALL].copy()
    state.fault, state.last_counts = fault, cnt.copy()
    align.phase, align.n, align.rest, align.mark, align.base = (al[i].copy() for i in range(5))
    return v_x, v_y, status.astype(np.int64)


def _ctrl_ints(state, batch: int) -> np.ndarray:
    """A controller state's integer rows in the core's ``cstate`` layout (``CS_*``)."""
    ints = np.zeros((layout.CS_COUNT, batch), np.int64)
    for row, name in ((layout.CS_LAST, "last_counts"), (layout.CS_POSITION, "position"),
                      (layout.CS_OFFSET, "offset"), (layout.CS_HOLD, "hold"),
                      (layout.CS_STUCK, "stuck"), (layout.CS_LAST_DELTA, "last_delta"),
                      (layout.CS_HOLD_FRAC, "hold_frac"),
                      (layout.CS_HOLD_RATE, "hold_rate"),
                      (layout.CS_STALL, "stall")):  # fmt: skip
        ints[row] = np.broadcast_to(np.asarray(getattr(state, name), np.int64), (batch,))
    return ints


def advance_period(
    kind, x, v_x, v_y, h, substeps, p, pm, mode, work, summary, counts, rec, tolerance=None
):
    """Advance ``x`` in place by one control period (``substeps`` RK4 steps of ``h``, or
    with ``tolerance`` the error-controlled step over ``substeps · h``) under the held
    voltages ``v_x``, ``v_y`` (per member).

    ``mode`` (int64, per member) is 1 while engaged, 0 while free; it, the running
    ``summary`` (rows ``S_*``) and ``counts`` (rows ``C_*``) are updated in place. ``rec``
    (rows ``R_*``) receives the period's F_N minimum and trapezoidal mean (0 while free),
    and the relative angle and ring radius at its start. ``work`` is scratch.
    """
    lib = _library()
    run = _base_run(kind, x, p, pm, mode, work, summary, counts, rec, h, substeps, tolerance)
    vx = np.ascontiguousarray(v_x, np.float64)
    vy = np.ascontiguousarray(v_y, np.float64)
    ref = ctypes.byref(run)
    _split(lambda b0, b1: lib.pad_core_advance_period(
        ref, vx.ctypes.data, vy.ctypes.data, b0, b1), x.shape[1])  # fmt: skip


def firmware_step(lib) -> int:
    """The address of a firmware library's step adapter (``pad_sil_step``), for
    :func:`run_periods`' ``step``."""
    return ctypes.cast(lib.pad_sil_step, ctypes.c_void_p).value


def run_periods(
    kind, n0, n1, x, substeps, h, p, pm, mode, work, summary, counts, rec, drive_kind, dc,
    sc, sc_vd, cstate, integ, fault, sched, queue, channels, envelope, limit_steps,
    record_every, firmware=None, tolerance=None, fixed=None, q_integ=None,
):  # fmt: skip
    """Periods n0 … n1 − 1 of every member, each member's whole stretch in one call:
    the drive's sample (the controller's step for vector drives), the held voltage over
    the period by RK4, the recorded channels (rows in the order of
    ``integrate.CHANNELS``). Arrays as :class:`~pad_design.simulation.drive.KernelPlan`
    lays them out; ``firmware``: a library from
    :func:`~pad_design.simulation.build.firmware_library` whose step runs instead of the
    built-in one; ``tolerance``: the error-controlled step; ``fixed``: a
    :class:`~pad_design.controller.FixedPointController` whose step runs instead of the
    float one, its integrator in ``q_integ`` (int32, Q\\ *N*)."""
    lib = _library(firmware)
    run = _base_run(kind, x, p, pm, mode, work, summary, counts, rec, h, substeps, tolerance)
    run.drive_kind, run.delay = int(drive_kind), queue.shape[1]
    run.n_rec, run.record_every = channels.shape[1], int(record_every)
    gains, keep = gains_struct(sc)
    gains_vd, keep_vd = gains_struct(sc_vd)
    run.dc = _ptr(dc, np.float64, "dc")
    run.gains, run.gains_vd = ctypes.addressof(gains), ctypes.addressof(gains_vd)
    keep_q = None
    if fixed is not None:
        q_gains, keep_q = q_gains_struct(fixed)
        keep_q = (q_gains, keep_q)
        run.q_gains = ctypes.addressof(q_gains)
        run.q_integrator = _ptr(q_integ, np.int32, "q_integ")
    run.step = firmware_step(firmware) if firmware is not None else None
    run.cstate = _ptr(cstate, np.int64, "cstate")
    run.integrator = _ptr(integ, np.float32, "integrator")
    run.fault = _ptr(fault, np.uint8, "fault")
    tables = [np.ascontiguousarray(t, np.float64) for t in sched]
    for i in range(3):
        table, scale = tables[2 * i], tables[2 * i + 1]
        run.table[i], run.scale[i] = table.ctypes.data, scale.ctypes.data
        run.table_rows[i], run.table_cols[i] = table.shape
    run.queue = _ptr(queue, np.float64, "queue")
    run.channels = _ptr(channels, np.float64, "channels")
    run.envelope = _ptr(envelope, np.float64, "envelope")
    run.limit_steps = _ptr(limit_steps, np.int64, "limit_steps")
    ref = ctypes.byref(run)
    _split(lambda b0, b1: lib.pad_core_run_periods(ref, n0, n1, b0, b1), x.shape[1])
    del keep, keep_vd, keep_q, tables


def derivatives(p, pm, x, v_x, v_y, mode, out):
    """dx/dt of every member in its mode (``x``, ``out``: (n_state, batch)); for
    reference integrators within one mode."""
    n_state, batch = x.shape
    x = np.ascontiguousarray(x, np.float64)
    mode = np.ascontiguousarray(mode, np.int64)
    scratch = _scratch(batch, n_state)  # (alive until the call returns)
    run = _base_run(0, x, p, pm, mode, *scratch)
    vx, vy = _voltages(v_x, v_y, batch)
    res = np.empty((n_state, batch))
    _library().pad_core_derivatives(ctypes.byref(run), vx.ctypes.data, vy.ctypes.data,
                                    res.ctypes.data)  # fmt: skip
    out[...] = res


def contact_batch(p, pm, x, v_x, v_y, mode):
    """Contact quantities of every member: array (4, batch) of r (m), F_N (N), F_t (N),
    and the engagement margin (N, = F_N); F_N = F_t = 0 out of contact."""
    n_state, batch = x.shape
    x = np.ascontiguousarray(x, np.float64)
    mode = np.ascontiguousarray(mode, np.int64)
    scratch = _scratch(batch, n_state)  # (alive until the call returns)
    run = _base_run(0, x, p, pm, mode, *scratch)
    vx, vy = _voltages(v_x, v_y, batch)
    out = np.empty((4, batch))
    _library().pad_core_contact(ctypes.byref(run), vx.ctypes.data, vy.ctypes.data,
                                out.ctypes.data)  # fmt: skip
    return out


def _scratch(batch, n_state):
    return (
        np.zeros((batch, W_ROWS, n_state)),
        np.zeros((layout.S_COUNT, batch)),
        np.zeros((layout.C_COUNT, batch), np.int64),
        np.zeros((layout.R_COUNT, batch)),
    )


def _voltages(v_x, v_y, batch):
    vx = np.ascontiguousarray(np.broadcast_to(np.asarray(v_x, np.float64), (batch,)))
    vy = np.ascontiguousarray(np.broadcast_to(np.asarray(v_y, np.float64), (batch,)))
    return vx, vy


def controller_step(
    integ, last, position, offset, fault, hold, hold_frac, hold_rate, stuck, stall, last_delta,
    counts, omega_ref, *constants, firmware=None,
):  # fmt: skip
    """The firmware's step (the core's built-in ``pad_controller.c``, or ``firmware``'s:
    a library from :func:`~pad_design.simulation.build.firmware_library`) over a batch,
    with the arguments of :func:`~pad_design.controller.float_step.step_f32`; pass it as
    ``impl`` to :meth:`~pad_design.controller.SpeedController.step`. The built-in step is
    bit-identical to the numpy step (tests/test_core.py)."""
    from types import SimpleNamespace

    batch = np.shape(counts)[0]
    vd = np.ascontiguousarray(np.broadcast_to(np.asarray(constants[4], np.float32), (batch,)))
    gains, keep = gains_struct(constants)
    integ_new = np.array(integ, np.float32, copy=True).reshape(batch)
    fault_new = np.array(fault, np.uint8, copy=True).reshape(batch)
    ints = _ctrl_ints(SimpleNamespace(last_counts=last, position=position, offset=offset,
                                      hold=hold, hold_frac=hold_frac, hold_rate=hold_rate,
                                      stuck=stuck, stall=stall, last_delta=last_delta),
                      batch)  # fmt: skip
    cnt = np.ascontiguousarray(np.broadcast_to(np.asarray(counts, np.int64), (batch,)))
    ref = np.ascontiguousarray(np.broadcast_to(np.asarray(omega_ref, np.float32), (batch,)))
    v_x, v_y, v_q = (np.empty(batch, np.float32) for _ in range(3))
    _library(firmware).pad_core_step_batch(
        ctypes.byref(gains), vd.ctypes.data, batch, integ_new.ctypes.data, ints.ctypes.data,
        fault_new.ctypes.data, cnt.ctypes.data, ref.ctypes.data, v_x.ctypes.data,
        v_y.ctypes.data, v_q.ctypes.data, None if firmware is None else firmware_step(firmware),
    )  # fmt: skip
    del keep
    return (v_x, v_y, v_q, integ_new, ints[layout.CS_POSITION].copy(), fault_new,
            *(ints[row].copy() for row in (layout.CS_HOLD, layout.CS_HOLD_FRAC,
                                           layout.CS_HOLD_RATE, layout.CS_STUCK,
                                           layout.CS_STALL, layout.CS_LAST_DELTA)))  # fmt: skip


def is_compiled() -> bool:
    """True when the core loads without compiling (the install's build is current, or an
    on-demand build of these sources is in the cache)."""
    return build.is_built()


def warm_up() -> float:
    """Load the core (compiling it if the sources changed since the install); return the
    seconds it took."""
    import time

    t0 = time.perf_counter()
    _library()
    return time.perf_counter() - t0
