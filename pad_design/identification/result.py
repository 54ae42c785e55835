"""From bench data to a parameter file: :func:`identify` and :class:`IdentificationResult`.

The fits (:mod:`.frf`, :mod:`.shaft`, :mod:`.stall`) give the directly measured
groups; the motor's fields follow from them (the module docstring of :mod:`.stall`):

* f_x, f_y, ζ_x, ζ_y, and N/M_T = (N/K)·ω² from the rotor-removed responses;
  C from a charge response;
* J_eq, B (total), G = k N ρ, T_c, the encoder direction and offset from the logs;
* K_s ρ / N, hence ρ = (K_s ρ/N)·(N/M_T)/ω̄², from the stall tests;
* then N = G/(kρ), M_T = N/(N/M_T), J_r = J_eq − M_T k²ρ², B_visc = B − k² d ρ².

Uncertainty is propagated by Monte Carlo: 4000 draws of the fits' normal
approximations (and of K_s ρ/N uniform in the stall bracket) through those relations;
each interval is the draws' 2.5–97.5 % range. A field the data cannot fix is *not
determined*: it keeps the base value, and a field computed from it is marked
*conditional* on it (the file then still reproduces the identified G and J_eq).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pad_design import _equations as eq
from pad_design.errors import InputError
from pad_design.identification.bench_data import (
    DriveLog,
    StallPoint,
    read_frf,
    read_log,
    read_stall,
)
from pad_design.identification.frf import Z95, FrequencyResponse, ModeFit, fit_mode
from pad_design.identification.shaft import ShaftFit, fit_shaft
from pad_design.identification.stall import ThresholdFit, fit_threshold
from pad_design.params import PadParams, field_specs, preset
from pad_design.units import si_unit

__all__ = ["IdentificationResult", "IdentifiedValue", "identify"]

#: Monte Carlo draws for the intervals
N_DRAWS = 4000


#: the assumptions a value may be conditional on, and the data that would remove each
BASE_J_EQ = "the base's J_eq"
BASE_RHO = "the base's orbit radius"
BASE_SPLIT = "the base's split of M_T into M and M_s"
DETERMINED_BY = {
    BASE_J_EQ: "a log under a known load (--log FILE@TORQUE)",
    BASE_RHO: "stall tests (--stall) with both axes' FRFs",
    BASE_SPLIT: "",
}
#: conditions no result rests on: the model uses only M_T = M + M_s (the split enters no
#: equation; tests/test_identification.py checks the plant and the simulator on it)
INERT_CONDITIONS = frozenset({BASE_SPLIT})


@dataclass(frozen=True)
class IdentifiedValue:
    """One parameter as identified.

    ``status`` is ``"identified"``, ``"conditional"`` (computed with base values the
    data could not fix) or ``"not determined"`` (the base value kept; no interval);
    ``conditions`` names the base values it rests on (for a value not determined, the one
    it is), each a key of ``DETERMINED_BY`` in this module.
    """

    section: str
    name: str
    value: float
    interval: tuple[float, float] | None
    status: str
    sources: tuple[str, ...]
    note: str = ""
    conditions: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """``section.name``."""
        return f"{self.section}.{self.name}"

    @property
    def status_text(self) -> str:
        """The status with what it rests on, e.g. ``"conditional on the base's J_eq"``."""
        if self.status == "conditional":
            return "conditional on " + " and ".join(self.conditions)
        return self.status

    @property
    def determined(self) -> bool:
        """Identified, or conditional only on what no result rests on (the mass split)."""
        return self.status == "identified" or (
            self.status == "conditional" and set(self.conditions) <= INERT_CONDITIONS
        )


@dataclass
class IdentificationResult:
    """What :func:`identify` found: the parameters, their intervals and the fits.

    Attributes
    ----------
    params
        The base parameters with every identified (and conditional) value replaced.
    values
        ``"motor.f_x_hz"`` → :class:`IdentifiedValue`, for every field the data touch.
    derived
        The measured groups: ``inertia_eq_kgm2``, ``damping_total_nms``,
        ``torque_constant_nm_per_v``, ``contact_threshold_v`` (K_s ρ/N),
        ``n_per_mt`` (N/M_T), ``offset_rad``, ``offset_counts`` … with intervals in
        ``derived_intervals``.
    frf_x, frf_y, shaft, threshold
        The fits (None when their data were not given).
    problems
        Why the identification is poor (the CLI's exit 1).
    """

    params: PadParams
    values: dict[str, IdentifiedValue]
    derived: dict[str, float]
    derived_intervals: dict[str, tuple[float, float]]
    frf_x: ModeFit | None = None
    frf_y: ModeFit | None = None
    shaft: ShaftFit | None = None
    threshold: ThresholdFit | None = None
    problems: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    draws: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    base: PadParams | None = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        """Every fit is good (no problems) and every value the file writes is determined
        (:attr:`IdentifiedValue.determined`)."""
        return not self.problems and not self.undetermined

    @property
    def undetermined(self) -> tuple[IdentifiedValue, ...]:
        """The values the data left to the base (not determined, or conditional on it)."""
        return tuple(v for v in self.values.values() if not v.determined)

    def verdict(self) -> str:
        """The run's last line: PASS, FAIL (a poor fit) or NOT DETERMINED naming the values
        and the data that would determine them."""
        if self.problems:
            return "FAIL: see POOR above"
        if not self.undetermined:
            return "PASS: every fit is good and every value written is determined"
        names = ", ".join(v.key for v in self.undetermined)
        needs = dict.fromkeys(
            DETERMINED_BY[c]
            for v in self.undetermined
            for c in v.conditions
            if DETERMINED_BY.get(c)
        )
        return (
            f"NOT DETERMINED: {names} rest on the base; "
            + ("; ".join(needs) if needs else "more data")
            + " would determine them"
        )

    @property
    def intervals(self) -> dict[str, tuple[float, float]]:
        """``"motor.f_x_hz"`` → 95 % interval, for the identified and conditional values."""
        return {k: v.interval for k, v in self.values.items() if v.interval is not None}

    # ------------------------------------------------------------------ output
    def table(self) -> str:
        """The report printed by ``pad-design identify``."""
        lines = [f"{'parameter':32s} {'value':>12s}   {'95 % interval':>27s}  status"]
        for v in self.values.values():
            unit = si_unit(field_specs(v.section)[v.name].get("dimension", "dimensionless"))
            iv = f"[{v.interval[0]:.5g}, {v.interval[1]:.5g}]" if v.interval is not None else "—"
            lines.append(
                f"{v.key:32s} {v.value:12.5g}   {iv:>27s}  {v.status_text}"
                + (f" ({unit})" if unit else "")
            )
        lines.append("measured groups:")
        for k, x in self.derived.items():
            iv = self.derived_intervals.get(k)
            # a zero-width interval is a value the data did not move: the base's
            measured = iv is not None and iv[1] > iv[0]
            ivs = f"[{iv[0]:.5g}, {iv[1]:.5g}]" if measured else "— (the base's, not measured)"
            lines.append(f"  {k:30s} {x:12.5g}   {ivs:>27s}")
        for fit, axis in ((self.frf_x, "x"), (self.frf_y, "y")):
            if fit is not None:
                coh = "—" if fit.coherence is None else f"{fit.coherence:.3f}"
                lines.append(
                    f"FRF {axis}: {len(fit.modes)} mode(s), fit error {fit.relative_rms:.2%} "
                    f"RMS over the half-power band, coherence {coh}, "
                    f"{'stable' if fit.stable else 'NOT stable'}"
                )
        if self.shaft is not None:
            lines.append(
                f"shaft: {len(self.shaft.traces)} log(s), speed error "
                f"{self.shaft.relative_rms:.2%} RMS, encoder direction {self.shaft.direction:+d}"
            )
        if self.threshold is not None:
            lo, hi = self.threshold.rho_bracket_m
            lines.append(
                f"stall tests: {len(self.threshold.points)} point(s) bracket ρ in "
                f"[{lo * 1e6:.4g}, {hi * 1e6:.4g}] µm"
            )
        lines += [f"note: {n}" for n in self.notes]
        lines += [f"POOR: {p}" for p in self.problems]
        lines.append(self.verdict())
        return "\n".join(lines)

    def to_toml(self) -> str:
        """A parameter file that overrides the base with the identified values.

        Each value is written in SI with its provenance: ``source = "identified"``, the
        files in ``note``, its 95 % ``interval`` and its ``status`` ("identified",
        "conditional on …"); the measured groups G, J_eq and B go to ``[rigid]``, where
        they override the physical values (:class:`pad_design.params.Rigid`). Values not
        determined are left out (the base's stand) and named in the comment header.
        Written by :func:`pad_design.params_toml.parameter_file`.
        """
        from pad_design.params_toml import Entry, parameter_file

        comment = [f"POOR FIT: {problem}" for problem in self.problems]
        comment += [
            "Parameters identified by pad-design identify from bench data.",
            "Values not listed are the embedded preset's; each note names the data used.",
        ]
        comment += [
            f"not determined (the base's value stands): {v.key}"
            for v in self.values.values()
            if v.status == "not determined"
        ]
        basis = [k for k in self.params.rigid_basis() if k not in self.values]
        if basis:  # the groups are folded with values the data did not give
            comment.append(
                "[rigid] is folded into the physical values with the base's "
                + ", ".join(basis)
                + ": the contact force and the free ring rest on them"
            )
        comment.append(self.verdict())
        reference = preset()
        sections: dict[str, dict[str, Entry]] = {}
        for section in ("motor", "drive", "load", "rigid"):
            rows: dict[str, Entry] = {}
            for v in self.values.values():
                if v.section == section and v.status != "not determined":
                    note = f"identified from {', '.join(v.sources)}"
                    if v.note:
                        note += f"; {v.note}"
                    spec = field_specs(section)[v.name]
                    value = v.value
                    if not ("choices" in spec or "boolean" in spec or isinstance(value, str)):
                        value = int(value) if spec.get("integer") else float(f"{value:.6g}")
                    interval = None
                    if v.interval is not None:
                        interval = tuple(float(f"{x:.6g}") for x in v.interval)
                    rows[v.name] = Entry(value, "identified", note, interval, v.status_text)
            # the base's own values where they differ from the preset (a base file)
            if self.base is not None:
                for fname, value in self.base.to_dict().get(section, {}).items():
                    if f"{section}.{fname}" in self.values:
                        continue
                    if value != reference.to_dict().get(section, {}).get(fname):
                        rows[fname] = Entry(value, "base", f"from the base set {self.base.name!r}")
            sections[section] = rows
        return parameter_file(self.params.name, sections, comment)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: values with intervals and status, the groups, fits and problems."""
        return {
            "passed": self.passed,
            "values": {
                k: {
                    "value": v.value,
                    "interval_95": list(v.interval) if v.interval else None,
                    "status": v.status,
                    "rests_on": list(v.conditions),
                    "determined": v.determined,
                    "sources": list(v.sources),
                    "note": v.note,
                }
                for k, v in self.values.items()
            },
            "derived": self.derived,
            "derived_intervals_95": {k: list(v) for k, v in self.derived_intervals.items()},
            "frf": {
                axis: None
                if fit is None
                else {
                    "f_hz": fit.f_hz,
                    "zeta": fit.zeta,
                    "gain": fit.gain,
                    "relative_rms": fit.relative_rms,
                    "coherence": fit.coherence,
                    "modes": [list(m) for m in fit.modes],
                    "stable": fit.stable,
                }
                for axis, fit in (("x", self.frf_x), ("y", self.frf_y))
            },
            "shaft": None
            if self.shaft is None
            else {
                "relative_rms": self.shaft.relative_rms,
                "direction": self.shaft.direction,
                "scale_known": self.shaft.scale_known,
                "values": self.shaft.values,
            },
            "stall_rho_bracket_m": None
            if self.threshold is None
            else list(self.threshold.rho_bracket_m),
            "notes": list(self.notes),
            "problems": list(self.problems),
        }

    def plot(self, directory: str | Path | None = None) -> list:
        """FRF overlays, speed overlays and the stall map; saved as PNG into ``directory``.

        Returns the figures (matplotlib is imported here).
        """
        from pad_design.plotting.identification import plot_result

        return plot_result(self, directory)


# ---------------------------------------------------------------------------- identify
def _mode_draws(fit: ModeFit, rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """Draws of (f, ζ, g) from the fit's intervals (normal in ln f, ln ζ and in g)."""

    def lognormal(lo, hi, centre):
        sd = (math.log(hi) - math.log(lo)) / (2 * Z95)
        return centre * np.exp(rng.normal(0.0, sd, n))

    g_lo, g_hi = fit.intervals["gain"]
    out = {
        "f": lognormal(*fit.intervals["f_hz"], fit.f_hz),
        "zeta": lognormal(*fit.intervals["zeta"], fit.zeta),
        "gain": fit.gain + rng.normal(0.0, (g_hi - g_lo) / (2 * Z95), n),
    }
    if fit.capacitance_f is not None:
        c_lo, c_hi = fit.intervals["capacitance_f"]
        out["c"] = fit.capacitance_f + rng.normal(0.0, (c_hi - c_lo) / (2 * Z95), n)
    return out


def _interval(x: np.ndarray) -> tuple[float, float]:
    lo, hi = np.percentile(x, [2.5, 97.5])
    return float(lo), float(hi)


def _as_logs(logs, params: PadParams, sample_rate_hz: float | None) -> list[DriveLog]:
    out = []
    for item in logs:
        if isinstance(item, DriveLog):
            out.append(item)
            continue
        load = None
        if isinstance(item, tuple):
            item, load = item
        out.append(
            read_log(
                item,
                counts_per_rev=params.drive.counts_per_rev,
                sample_rate_hz=sample_rate_hz,
                load=load,
            )
        )
    return out


def identify(
    *,
    frf_x: str | Path | FrequencyResponse | None = None,
    frf_y: str | Path | FrequencyResponse | None = None,
    logs: list | tuple = (),
    stall: str | Path | list[StallPoint] | None = None,
    base: PadParams | None = None,
    response: str = "displacement",
    sample_rate_hz: float | None = None,
    name: str = "identified",
    seed: int = 0,
    stall_bandwidth_hz: float = 13.0,
) -> IdentificationResult:
    """Fit the model to bench data and return the parameters with their uncertainty.

    Parameters
    ----------
    frf_x, frf_y
        Rotor-removed test of each axis: a file (FRF table or time series,
        :func:`~pad_design.identification.bench_data.read_frf`) or a
        :class:`~pad_design.identification.frf.FrequencyResponse`.
    logs
        Drive logs: files, ``(file, Load)`` pairs for runs with a known load, or
        :class:`~pad_design.identification.bench_data.DriveLog`.
    stall
        Stall tests: a file or a list of
        :class:`~pad_design.identification.bench_data.StallPoint`.
    base
        The parameters the data do not touch (gear ratio, encoder, sample rate, delay,
        limits, …) and the values kept where the data cannot decide; default the preset.
    response
        The rotor-removed response's kind: ``"displacement"``, ``"velocity"`` or
        ``"charge"``.
    sample_rate_hz
        The logs' sample rate when a log has no ``t_s`` column.
    name
        Name of the identified parameter set.
    seed
        Seed of the Monte Carlo propagation.
    stall_bandwidth_hz
        The speed-loop bandwidth the vector-control stall tests ran with (integral
        controller, as ``pad-design tune`` designs it).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InputError
        A bad file (:class:`~pad_design.identification.bench_data.BenchDataError`),
        or nothing to identify.

    Examples
    --------
    >>> import pad_design as pd                                   # doctest: +SKIP
    >>> result = pd.identify(frf_x="x.csv", frf_y="y.csv",
    ...                      logs=["steps.csv", ("loaded.csv", load)], stall="stall.csv")
    >>> print(result.table())
    >>> open("my_motor.toml", "w").write(result.to_toml())
    """
    base = preset() if base is None else base
    if not isinstance(base, PadParams):
        raise InputError(f"base must be a PadParams, got {type(base).__name__}")
    if frf_x is None and frf_y is None and not logs and stall is None:
        raise InputError("nothing to identify: give FRFs (frf_x, frf_y), logs or stall tests")
    fits: dict[str, ModeFit | None] = {}
    for axis, item in (("x", frf_x), ("y", frf_y)):
        if item is None:
            fits[axis] = None
            continue
        data = item if isinstance(item, FrequencyResponse) else read_frf(item, response, axis)
        fits[axis] = fit_mode(data)
    drive_logs = _as_logs(logs, base, sample_rate_hz)
    points = (
        None
        if stall is None
        else (list(stall) if isinstance(stall, (list, tuple)) else read_stall(stall))
    )
    shaft = fit_shaft(drive_logs, base) if drive_logs else None
    return _combine(base, fits["x"], fits["y"], shaft, points, name, seed, stall_bandwidth_hz)


def _combine(
    base: PadParams,
    fx: ModeFit | None,
    fy: ModeFit | None,
    shaft: ShaftFit | None,
    points: list[StallPoint] | None,
    name: str,
    seed: int,
    stall_bandwidth_hz: float = 13.0,
) -> IdentificationResult:
    rng = np.random.default_rng(seed)
    n = N_DRAWS
    m = base.motor
    k = m.gear_ratio
    values: dict[str, IdentifiedValue] = {}
    derived: dict[str, float] = {}
    derived_iv: dict[str, tuple[float, float]] = {}
    problems: list[str] = []
    notes: list[str] = []
    draws: dict[str, np.ndarray] = {}

    def put(section, fname, nominal, samples, status, sources, note="", conditions=()):
        iv = None if samples is None or status == "not determined" else _interval(samples)
        values[f"{section}.{fname}"] = IdentifiedValue(
            section, fname, float(nominal), iv, status, tuple(sources), note, tuple(conditions)
        )
        if samples is not None:
            draws[f"{section}.{fname}"] = samples

    def group(key, nominal, samples):
        derived[key] = float(nominal)
        if samples is not None:
            derived_iv[key] = _interval(samples)
            draws[key] = samples

    # ---- the benders
    modal: dict[str, tuple[float, np.ndarray]] = {}
    a_parts = []
    for axis, fit in (("x", fx), ("y", fy)):
        if fit is None:
            continue
        problems += fit.problems
        d = _mode_draws(fit, rng, n)
        src = (Path(fit.source).name,)
        put("motor", f"f_{axis}_hz", fit.f_hz, d["f"], "identified", src)
        put("motor", f"zeta_{axis}", fit.zeta, d["zeta"], "identified", src)
        modal[f"f_{axis}_hz"] = (fit.f_hz, d["f"])
        modal[f"zeta_{axis}"] = (fit.zeta, d["zeta"])
        w2, w2d = (2 * math.pi * fit.f_hz) ** 2, (2 * math.pi * d["f"]) ** 2
        if fit.response == "charge":
            put("motor", "capacitance_f", fit.capacitance_f, d["c"], "identified", src)
            group(f"n2_per_mt_{axis}", fit.gain * w2, d["gain"] * w2d)
        else:
            a_parts.append((fit.gain * w2, d["gain"] * w2d, src[0]))
            group(f"n_per_k_{axis}_m_per_v", fit.gain, d["gain"])
    if len(a_parts) == 2:  # one N and one M_T in the model: the axes must agree
        (a1, d1, _), (a2, d2, _) = a_parts
        s1, s2 = np.std(d1), np.std(d2)
        if abs(a1 - a2) > 3 * math.hypot(s1, s2) + 0.05 * max(a1, a2):
            notes.append(
                f"N/M_T differs between the axes ({a1:.4g} and {a2:.4g} N/(V·kg)); the model "
                "has one N and one M_T: their mean is used"
            )
    a_nom = a_draw = None
    if a_parts:
        a_nom = float(np.mean([p[0] for p in a_parts]))
        a_draw = np.mean([p[1] for p in a_parts], axis=0)
        group("n_per_mt_n_per_v_kg", a_nom, a_draw)
    # ---- the shaft
    shaft_d: dict[str, np.ndarray] = {}
    if shaft is not None:
        problems += shaft.problems
        shaft_d = shaft.sample(rng, n)
        srcs = tuple(Path(tr[0]).name for tr in shaft.traces)
        put(
            "drive",
            "encoder_direction",
            shaft.direction,
            None,
            "identified",
            srcs,
            "+1: the counter counts up as the shaft turns forward (positive V_q)",
        )
        for key, sname in (
            ("inertia_eq_kgm2", "inertia_kgm2"),
            ("damping_total_nms", "damping_nms"),
            ("torque_constant_nm_per_v", "torque_constant_nm_per_v"),
        ):
            group(key, shaft.values[sname], shaft_d.get(sname))
        group("offset_rad", shaft.values["offset_rad"], shaft_d.get("offset_rad"))
        counts = base.drive.counts_per_rev / (2 * math.pi * k)
        group(
            "offset_counts",
            shaft.values["offset_rad"] * counts,
            None if "offset_rad" not in shaft_d else shaft_d["offset_rad"] * counts,
        )
        status = "identified" if shaft.scale_known else "conditional"
        scale_cond = () if shaft.scale_known else (BASE_J_EQ,)
        why = "" if shaft.scale_known else "no log had a known load"
        put(
            "motor",
            "coulomb_nm",
            shaft.values["coulomb_nm"],
            shaft_d["coulomb_nm"],
            status,
            srcs,
            why,
            scale_cond,
        )
        # the measured groups themselves: they override the physical values (params.Rigid)
        for sname in ("torque_constant_nm_per_v", "damping_nms"):
            put("rigid", sname, shaft.values[sname], shaft_d[sname], status, srcs, why, scale_cond)
        if shaft.scale_known:
            put("rigid", "inertia_kgm2", shaft.values["inertia_kgm2"],
                shaft_d["inertia_kgm2"], "identified", srcs)  # fmt: skip
        else:
            put("rigid", "inertia_kgm2", shaft.values["inertia_kgm2"], None, "not determined",
                (), "kept from the base: no log had a known load", (BASE_J_EQ,))  # fmt: skip
        if not shaft.scale_known:
            notes.append(
                "no log had a known load torque: the steady speeds fix G/B and T_c/B, the "
                "transients J_eq/B only weakly; J_eq is the base's and B, G, T_c are scaled "
                "to it (give a log with a known load)"
            )
    # ---- the contact threshold and the fields that follow from ρ
    threshold = None
    have_modes = fx is not None and fy is not None and a_nom is not None
    if points is not None:
        if not (have_modes and shaft is not None):
            problems.append(
                "the stall tests need both axes' FRFs (displacement or velocity) and the "
                "drive logs to be interpreted"
            )
        else:
            threshold = fit_threshold(
                points,
                base,
                modes={
                    "f_x_hz": fx.f_hz,
                    "f_y_hz": fy.f_hz,
                    "zeta_x": fx.zeta,
                    "zeta_y": fy.zeta,
                    "n_per_mt": a_nom,
                },
                shaft=shaft.values,
                bandwidth_hz=stall_bandwidth_hz,
            )
            problems += threshold.problems
    if have_modes and shaft is not None:
        wx, wy = 2 * math.pi * fx.f_hz, 2 * math.pi * fy.f_hz
        w2_nom = 0.5 * (wx**2 + wy**2)
        w2_d = 0.5 * (
            (2 * math.pi * modal["f_x_hz"][1]) ** 2 + (2 * math.pi * modal["f_y_hz"][1]) ** 2
        )
        stall_src = ()
        if threshold is not None and threshold.determined:
            lo, hi = threshold.rho_bracket_m
            c_lo, c_hi = w2_nom * lo / a_nom, w2_nom * hi / a_nom
            c_d = rng.uniform(c_lo, c_hi, n)
            rho_nom, rho_d = 0.5 * (lo + hi), c_d * a_draw / w2_d
            group("contact_threshold_v", 0.5 * (c_lo + c_hi), c_d)
            status, cond = "identified", ()
            stall_src = (Path(points[0].source).name,)
        else:
            rho_nom, rho_d = m.orbit_radius_m, None
            status, cond = "conditional", (BASE_RHO,)
            put("motor", "orbit_radius_m", rho_nom, None, "not determined", (),
                "kept from the base", (BASE_RHO,))  # fmt: skip
        if rho_d is not None:
            put("motor", "orbit_radius_m", rho_nom, rho_d, status, stall_src)
        rho_use = rho_d if rho_d is not None else np.full(n, rho_nom)
        g_nom, g_d = shaft.values["torque_constant_nm_per_v"], shaft_d["torque_constant_nm_per_v"]
        j_nom, j_d = shaft.values["inertia_kgm2"], shaft_d["inertia_kgm2"]
        b_nom, b_d = shaft.values["damping_nms"], shaft_d["damping_nms"]
        srcs = tuple(
            dict.fromkeys(
                [Path(fx.source).name, Path(fy.source).name]
                + [Path(tr[0]).name for tr in shaft.traces]
                + list(stall_src)
            )
        )
        # G = k N ρ (eq. (13b)) is linear in N: divide by the derivation's G at N = 1
        n_nom = g_nom / eq.rigid_coefficients(k, rho_nom, 0.0, 0.0, 1.0, 0.0)[2]
        n_d = g_d / eq.rigid_coefficients(k, rho_use, 0.0, 0.0, 1.0, 0.0)[2]
        mt_nom, mt_d = n_nom / a_nom, n_d / a_draw
        if not shaft.scale_known:
            status = "conditional"
            cond = (*cond, BASE_J_EQ)
        put("motor", "force_factor_n_per_v", n_nom, n_d, status, srcs, "", cond)
        share = m.actuator_mass_kg / m.total_mass_kg
        mt_note = "only M_T = M + M_s is determined: split as in the base"
        group("total_mass_kg", mt_nom, mt_d)
        for fname, part in (("actuator_mass_kg", share), ("ring_mass_kg", 1 - share)):
            put("motor", fname, part * mt_nom, part * mt_d, "conditional", srcs, mt_note,
                (*cond, BASE_SPLIT))  # fmt: skip
        # the ring's shares of J_eq and B, from the derivation (eq. (13b))
        jr_nom = j_nom - eq.rigid_coefficients(k, rho_nom, mt_nom, 0.0, 1.0, 0.0)[0]
        jr_d = j_d - eq.rigid_coefficients(k, rho_use, mt_d, 0.0, 1.0, 0.0)[0]
        zx, zy = fx.zeta, fy.zeta
        d_nom = 0.5 * (2 * zx * mt_nom * wx + 2 * zy * mt_nom * wy)
        d_d = 0.5 * (
            2 * modal["zeta_x"][1] * mt_d * 2 * math.pi * modal["f_x_hz"][1]
            + 2 * modal["zeta_y"][1] * mt_d * 2 * math.pi * modal["f_y_hz"][1]
        )
        bv_nom = b_nom - eq.rigid_coefficients(k, rho_nom, mt_nom, 0.0, 1.0, d_nom)[1]
        bv_d = b_d - eq.rigid_coefficients(k, rho_use, mt_d, 0.0, 1.0, d_d)[1]
        for fname, nom, dr in (
            ("shaft_inertia_kgm2", jr_nom, jr_d),
            ("viscous_nms", bv_nom, bv_d),
        ):
            if nom <= 0:
                problems.append(
                    f"motor.{fname} = {nom:.4g} comes out ≤ 0 from the fits: the data are "
                    "inconsistent with the model"
                )
                continue
            put("motor", fname, nom, dr, status, srcs, "", cond)
    params = _apply(base, values, name, problems)
    return IdentificationResult(
        params=params,
        values=values,
        derived=derived,
        derived_intervals=derived_iv,
        frf_x=fx,
        frf_y=fy,
        shaft=shaft,
        threshold=threshold,
        problems=tuple(problems),
        notes=tuple(notes),
        draws=draws,
        base=base,
    )


def _apply(base: PadParams, values: dict[str, IdentifiedValue], name: str, problems) -> PadParams:
    """The base with the identified and conditional values; a value out of range is a
    problem (the field keeps the base's)."""
    from pad_design.errors import ParameterError

    params = base.physical().replace(name=name)
    # the physical values first, then the groups that override them (as the file loads)
    for v in sorted(values.values(), key=lambda v: v.section == "rigid"):
        if v.status == "not determined":
            continue
        value = int(v.value) if field_specs(v.section)[v.name].get("integer") else v.value
        try:
            params = params.replace(**{v.section: {v.name: value}})
        except ParameterError as exc:
            problems.append(f"{v.key}: the identified value is not a valid parameter ({exc})")
    return params
