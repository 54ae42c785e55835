"""Bench data: the files :func:`pad_design.identification.result.identify` reads, checked.

Three kinds, documented in ``docs/identification.md``:

* a rotor-removed frequency response per axis, either measured
  (``frequency_hz, magnitude, phase_deg`` or ``frequency_hz, re, im``, optional
  ``coherence``) or as time series of excitation and response
  (``t_s, v_x_v | v_y_v | v_v, response``), turned into an FRF by the H1
  estimator (:func:`pad_design.identification.frf.h1_estimate`);
* drive logs: the CSV ``pad-design simulate --csv`` writes, or a firmware's log
  with at least time (or a sample rate), counts (or θ) and V_d, V_q (or V_x, V_y);
* stall tests: ``load_nm, frequency_hz, voltage_v, drive, stalled``.

Every defect is one line naming the file, the row (1 = the header) and the column,
raised as :class:`BenchDataError` (an :class:`~pad_design.errors.InputError`:
exit code 2 from the CLI). The csv module reads the files; no pandas needed.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pad_design.errors import InputError
from pad_design.identification.frf import RESPONSES, FrequencyResponse, h1_estimate
from pad_design.params import Load

__all__ = [
    "NO_LOAD",
    "BenchDataError",
    "DriveLog",
    "StallPoint",
    "read_frf",
    "read_log",
    "read_stall",
]

#: a bench file larger than this is refused (a 60 s log at 4 kHz is about 10 MB)
MAX_BENCH_BYTES = 256 * 2**20
#: fewer rows than this cannot identify anything
MIN_FRF_POINTS = 8
MIN_SERIES_SAMPLES = 256
MIN_LOG_SAMPLES = 200

#: columns whose unit is in the name; a spelling with another unit is refused by name
_TIME_WRONG_UNITS = ("t_ms", "t_us", "time_ms", "time_us", "t_min")
_FREQ_WRONG_UNITS = ("frequency_khz", "frequency_rad_s", "omega_rad_s", "f_khz")


#: a run with no known load (no torque, no lever): the default of a log
NO_LOAD = Load(0.0, 0.0, 0.0, 0.05, 0.0)


class BenchDataError(InputError):
    """A bench file is unreadable, incomplete or inconsistent (exit code 2)."""


@dataclass(frozen=True)
class DriveLog:
    """A drive log: the shaft angle and the commanded voltages, sampled.

    Attributes
    ----------
    t_s
        Sample times (s), strictly increasing (dropped samples leave gaps).
    theta_rad
        Shaft angle in the encoder's count direction (rad): ``2π·counts/CPR`` or the
        logged θ. The direction is identified (``drive.encoder_direction`` of the result).
    v_d_v, v_q_v
        The commanded rotating-frame voltages (V), in the encoder's frame; NaN
        where the log has only V_x, V_y.
    v_x_v, v_y_v
        The applied stationary-frame voltages (V), or None.
    load
        The known load of the run (constant torque and/or lever); the default none.
    source
        File name, for messages and provenance.
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    v_d_v: np.ndarray
    v_q_v: np.ndarray
    v_x_v: np.ndarray | None = None
    v_y_v: np.ndarray | None = None
    load: Load = NO_LOAD
    source: str = "log"

    @property
    def has_dq(self) -> bool:
        """The log carries V_d and V_q (else it is replayed from V_x, V_y)."""
        return bool(np.all(np.isfinite(self.v_d_v)) and np.all(np.isfinite(self.v_q_v)))

    @property
    def known_torque(self) -> bool:
        """The run had a load of known torque (it fixes the scale of J, B, G)."""
        return self.load.torque_nm != 0.0 or self.load.lever_mass_kg > 0.0


@dataclass(frozen=True)
class StallPoint:
    """One stall test (Fig. 8): did the drive carry ``load_nm`` at this point?

    ``load_nm`` is the largest load torque of the test (for a lever, m g L),
    positive braking; ``frequency_hz`` the electric frequency; ``voltage_v`` the
    amplitude (open loop) or V_d (vector control), peak.
    """

    load_nm: float
    frequency_hz: float
    voltage_v: float
    drive: str
    stalled: bool
    source: str = "stall"
    row: int = 0


# --------------------------------------------------------------------------- reading
def _read_table(path: str | Path, what: str) -> tuple[str, list[str], list[list[str]]]:
    """(name, header, rows) of a CSV file; one-line errors for what is not a table."""
    if not isinstance(path, (str, Path)):
        raise BenchDataError(f"{what}: expected a file path, got {type(path).__name__}")
    p = Path(path)
    name = str(p)
    if not p.exists():
        raise BenchDataError(f"{what} {name!r} does not exist")
    if not p.is_file():
        raise BenchDataError(f"{what} {name!r} is not a regular file")
    if p.stat().st_size > MAX_BENCH_BYTES:
        raise BenchDataError(
            f"{name}: {p.stat().st_size} bytes; a bench file is at most "
            f"{MAX_BENCH_BYTES // 2**20} MiB"
        )
    try:
        text = p.read_text("utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise BenchDataError(f"{name}: cannot read it as UTF-8 text ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise BenchDataError(f"{name}: empty (expected a header row and data rows)")
    try:
        table = list(csv.reader(lines))
    except csv.Error as exc:
        raise BenchDataError(f"{name}: not a CSV table ({exc})") from None
    header = [h.strip() for h in table[0]]
    seen = set()
    for col in header:
        if col == "":
            raise BenchDataError(f"{name}: row 1: an empty column name")
        if col in seen:
            raise BenchDataError(f"{name}: row 1: column {col!r} appears twice")
        seen.add(col)
    return name, header, table[1:]


def _column(
    name: str, header: list[str], rows: list[list[str]], col: str, *, finite: bool = True
) -> np.ndarray:
    """Column ``col`` as floats; a bad cell is named by row (1 = header) and column."""
    j = header.index(col)
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        if len(row) != len(header):
            raise BenchDataError(
                f"{name}: row {i + 2}: {len(row)} cells, the header has {len(header)}"
            )
        cell = row[j].strip()
        try:
            value = float(cell) if cell else math.nan
        except ValueError:
            raise BenchDataError(
                f"{name}: row {i + 2}, column {col!r}: {cell!r} is not a number"
            ) from None
        if finite and not math.isfinite(value):
            raise BenchDataError(
                f"{name}: row {i + 2}, column {col!r}: {cell or 'an empty cell'!r} is not a "
                "finite number"
            )
        out[i] = value
    return out


def _first(header: list[str], *names: str) -> str | None:
    return next((n for n in names if n in header), None)


def _refuse_wrong_units(name: str, header: list[str], wrong: tuple[str, ...], right: str) -> None:
    for col in header:
        if col.lower() in wrong:
            raise BenchDataError(f"{name}: row 1, column {col!r}: give it as {right!r} (SI)")


def _check_times(name: str, col: str, t: np.ndarray) -> None:
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        i = int(bad[0])
        raise BenchDataError(
            f"{name}: row {i + 3}, column {col!r}: {t[i + 1]:.9g} does not follow "
            f"{t[i]:.9g}; time must increase strictly"
        )


def _check_length(name: str, n: int, least: int, what: str) -> None:
    if n < least:
        raise BenchDataError(
            f"{name}: {n} data rows; at least {least} are needed to identify {what}"
        )


def read_frf(path: str | Path, response: str = "displacement", axis: str = "x"):
    """Read a rotor-removed test: an FRF table, or time series turned into an FRF (H1).

    Parameters
    ----------
    path
        CSV with ``frequency_hz`` and ``magnitude, phase_deg`` or ``re, im``
        (optional ``coherence``); or ``t_s``, the excitation (``v_x_v``, ``v_y_v``
        or ``v_v``, V) and ``response`` (SI: m, m/s or C).
    response
        What the response is: ``"displacement"``, ``"velocity"`` or ``"charge"``.
    axis
        ``"x"`` or ``"y"``, for messages.

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    BenchDataError
        Missing columns, non-numbers, NaN, non-increasing frequency or time,
        non-positive magnitudes, coherence outside [0, 1], too few rows.
    """
    if response not in RESPONSES:
        raise BenchDataError(f"response {response!r} is not one of {', '.join(RESPONSES)}")
    name, header, rows = _read_table(path, f"--frf-{axis}")
    _refuse_wrong_units(name, header, _FREQ_WRONG_UNITS, "frequency_hz")
    _refuse_wrong_units(name, header, _TIME_WRONG_UNITS, "t_s")
    if "frequency_hz" in header:
        return _read_frf_table(name, header, rows, response)
    if "t_s" in header:
        excitation = _first(header, f"v_{axis}_v", "v_x_v", "v_y_v", "v_v")
        if excitation is None or "response" not in header:
            raise BenchDataError(
                f"{name}: row 1: a time-series test needs columns t_s, v_{axis}_v (or v_v) "
                f"and response; found {', '.join(header)}"
            )
        _check_length(name, len(rows), MIN_SERIES_SAMPLES, "a frequency response")
        t = _column(name, header, rows, "t_s")
        _check_times(name, "t_s", t)
        dt = np.diff(t)
        if np.max(dt) - np.min(dt) > 1e-6 * np.median(dt):
            i = int(np.argmax(np.abs(dt - np.median(dt))))
            raise BenchDataError(
                f"{name}: row {i + 3}, column 't_s': the time series must be uniformly "
                f"sampled (step {dt[i]:.6g} s, median {np.median(dt):.6g} s)"
            )
        u = _column(name, header, rows, excitation)
        y = _column(name, header, rows, "response")
        if np.ptp(u) == 0:
            raise BenchDataError(f"{name}: column {excitation!r} is constant: no excitation")
        return h1_estimate(t, u, y, response=response, source=name)
    raise BenchDataError(
        f"{name}: row 1: expected frequency_hz (an FRF) or t_s (time series) among the "
        f"columns; found {', '.join(header)}"
    )


def _read_frf_table(name: str, header: list[str], rows: list[list[str]], response: str):
    _check_length(name, len(rows), MIN_FRF_POINTS, "a mode")
    f = _column(name, header, rows, "frequency_hz")
    _check_times(name, "frequency_hz", f)  # strictly increasing, the same test
    if f[0] <= 0:
        raise BenchDataError(f"{name}: row 2, column 'frequency_hz': {f[0]:g} must be > 0 Hz")
    if {"magnitude", "phase_deg"} <= set(header):
        mag = _column(name, header, rows, "magnitude")
        bad = np.flatnonzero(mag <= 0)
        if bad.size:
            raise BenchDataError(
                f"{name}: row {int(bad[0]) + 2}, column 'magnitude': {mag[bad[0]]:g} must be "
                "> 0 (a linear magnitude in SI per volt, not dB)"
            )
        h = mag * np.exp(1j * np.deg2rad(_column(name, header, rows, "phase_deg")))
    elif {"re", "im"} <= set(header):
        h = _column(name, header, rows, "re") + 1j * _column(name, header, rows, "im")
        bad = np.flatnonzero(h == 0)
        if bad.size:
            raise BenchDataError(f"{name}: row {int(bad[0]) + 2}: the response is zero")
    else:
        raise BenchDataError(
            f"{name}: row 1: an FRF needs magnitude and phase_deg, or re and im; found "
            f"{', '.join(header)}"
        )
    coherence = None
    if "coherence" in header:
        coherence = _column(name, header, rows, "coherence")
        bad = np.flatnonzero((coherence < 0) | (coherence > 1))
        if bad.size:
            raise BenchDataError(
                f"{name}: row {int(bad[0]) + 2}, column 'coherence': {coherence[bad[0]]:g} "
                "is outside [0, 1]"
            )
    return FrequencyResponse(f, h, response, coherence, name)


def read_log(
    path: str | Path,
    *,
    counts_per_rev: int,
    sample_rate_hz: float | None = None,
    load: Load | None = None,
) -> DriveLog:
    """Read a drive log (the ``simulate --csv`` format, or a firmware's log).

    Columns (others are ignored): ``t_s`` (or give ``sample_rate_hz``);
    ``counts`` (encoder counts, needs ``counts_per_rev``) or ``theta`` (shaft
    angle, rad); ``v_d`` and ``v_q`` (V, the commanded rotating-frame voltages),
    or ``v_x`` and ``v_y`` (V, the applied voltages; used when V_d, V_q are
    absent or empty, as in an open-loop run). Names may carry the unit suffix
    (``theta_rad``, ``v_d_v``).

    Parameters
    ----------
    path
        The CSV file.
    counts_per_rev
        Encoder counts per shaft revolution (after decoding).
    sample_rate_hz
        The log's sample rate when it has no ``t_s`` column.
    load
        The known load of the run (default none).

    Raises
    ------
    BenchDataError
        Missing columns, non-numbers, NaN, non-increasing time, too few rows.
    """
    name, header, rows = _read_table(path, "--log")
    _refuse_wrong_units(name, header, _TIME_WRONG_UNITS, "t_s")
    for col in header:
        if col.lower() in ("theta_deg", "theta_rev"):
            raise BenchDataError(f"{name}: row 1, column {col!r}: give θ in rad as 'theta'")
    if not (_first(header, "counts", "theta", "theta_rad")):
        raise BenchDataError(
            f"{name}: row 1: a log needs counts or theta (rad); found {', '.join(header)}"
        )
    has_dq = bool(_first(header, "v_d", "v_d_v") and _first(header, "v_q", "v_q_v"))
    has_xy = bool(_first(header, "v_x", "v_x_v") and _first(header, "v_y", "v_y_v"))
    if not (has_dq or has_xy):
        raise BenchDataError(
            f"{name}: row 1: a log needs v_d and v_q, or v_x and v_y (V); found "
            f"{', '.join(header)}"
        )
    _check_length(name, len(rows), MIN_LOG_SAMPLES, "the shaft dynamics")
    if "t_s" in header:
        t = _column(name, header, rows, "t_s")
        _check_times(name, "t_s", t)
    elif sample_rate_hz is not None:
        t = np.arange(len(rows)) / sample_rate_hz
    else:
        raise BenchDataError(
            f"{name}: row 1: no t_s column; give the log's sample rate (--sample-rate)"
        )
    c_col = _first(header, "counts")
    th_col = _first(header, "theta", "theta_rad")
    if c_col is not None:
        counts = _column(name, header, rows, c_col)
        bad = np.flatnonzero(counts != np.round(counts))
        if bad.size:
            raise BenchDataError(
                f"{name}: row {int(bad[0]) + 2}, column 'counts': {counts[bad[0]]:g} is not a "
                "whole number of counts"
            )
        theta = counts * (2 * math.pi / counts_per_rev)
    elif th_col is not None:
        theta = _column(name, header, rows, th_col)
    else:
        raise BenchDataError(
            f"{name}: row 1: a log needs counts or theta (rad); found {', '.join(header)}"
        )
    vd_col, vq_col = _first(header, "v_d", "v_d_v"), _first(header, "v_q", "v_q_v")
    vx_col, vy_col = _first(header, "v_x", "v_x_v"), _first(header, "v_y", "v_y_v")
    v_x = v_y = None
    if vx_col and vy_col:
        v_x = _column(name, header, rows, vx_col)
        v_y = _column(name, header, rows, vy_col)
    dq = False
    if vd_col and vq_col:
        v_d = _column(name, header, rows, vd_col, finite=False)
        v_q = _column(name, header, rows, vq_col, finite=False)
        ok = np.isfinite(v_d) & np.isfinite(v_q)
        dq = bool(np.all(ok))
        if not dq and (v_x is None or np.any(ok)):  # partly empty: a defect, not open loop
            i = int(np.flatnonzero(~ok)[0])
            col = vd_col if not np.isfinite(v_d[i]) else vq_col
            raise BenchDataError(f"{name}: row {i + 2}, column {col!r}: not a finite number")
    if not dq:
        if v_x is None:
            raise BenchDataError(
                f"{name}: row 1: a log needs v_d and v_q, or v_x and v_y (V); found "
                f"{', '.join(header)}"
            )
        v_d = np.full(len(rows), np.nan)
        v_q = np.full(len(rows), np.nan)
    return DriveLog(
        t_s=t,
        theta_rad=theta,
        v_d_v=v_d,
        v_q_v=v_q,
        v_x_v=v_x,
        v_y_v=v_y,
        load=load if load is not None else NO_LOAD,
        source=name,
    )


_YES = {"yes", "true", "1", "stalled", "y"}
_NO = {"no", "false", "0", "carried", "n"}


def read_stall(path: str | Path) -> list[StallPoint]:
    """Read stall tests: ``load_nm, frequency_hz, voltage_v, drive, stalled``.

    ``drive`` is ``vector`` (``voltage_v`` is V_d) or ``open`` (the amplitude, peak);
    ``stalled`` is yes/no (true/false, 1/0).
    """
    name, header, rows = _read_table(path, "--stall")
    _refuse_wrong_units(name, header, _FREQ_WRONG_UNITS, "frequency_hz")
    for col in ("load_nm", "frequency_hz", "voltage_v", "drive", "stalled"):
        if col not in header:
            raise BenchDataError(
                f"{name}: row 1: missing column {col!r}; a stall table has load_nm, "
                "frequency_hz, voltage_v, drive, stalled"
            )
    _check_length(name, len(rows), 1, "a contact threshold")
    load = _column(name, header, rows, "load_nm")
    f = _column(name, header, rows, "frequency_hz")
    v = _column(name, header, rows, "voltage_v")
    points = []
    for i, row in enumerate(rows):
        drive = row[header.index("drive")].strip().lower()
        if drive not in ("vector", "open"):
            raise BenchDataError(
                f"{name}: row {i + 2}, column 'drive': {drive!r}; allowed: vector, open"
            )
        flag = row[header.index("stalled")].strip().lower()
        if flag not in _YES | _NO:
            raise BenchDataError(
                f"{name}: row {i + 2}, column 'stalled': {flag!r}; allowed: yes, no"
            )
        if f[i] < 0 or v[i] <= 0:
            col, val = ("frequency_hz", f[i]) if f[i] < 0 else ("voltage_v", v[i])
            raise BenchDataError(
                f"{name}: row {i + 2}, column {col!r}: {val:g} must be "
                f"{'≥ 0' if col == 'frequency_hz' else '> 0'}"
            )
        points.append(StallPoint(load[i], f[i], v[i], drive, flag in _YES, name, i + 2))
    return points
