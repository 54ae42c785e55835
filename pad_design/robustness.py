"""Tolerance studies: many motors within the parameters' tolerances, the gains fixed.

The inferred and assumed values of a parameter set are guesses with tolerances; what they
do to the margins and to the pull-out is found by running many motors. Each field of
:data:`UNCERTAIN` gets a tolerance (given, or from the provenance of the preset's value:
:data:`DEFAULT_WIDTH`), the motors are a quasi-random sample of the box
(:mod:`scipy.stats.qmc`: Latin hypercube, or scrambled Sobol), and each motor is judged,
with the controller designed for the nominal set, by

* the linear verification over the speed grid (:func:`pad_design.verification.verify`:
  PM, GM, Ms) and the contact margin over a hold
  (:func:`pad_design.contact.contact_margins`);
* the paper's nonlinear scenarios (:data:`SCENARIOS`), all the motors of a scenario in one
  batched run of the simulator (:class:`~pad_design.simulation.model.PadModel` takes one
  motor per member), each scenario asserting that it reached its condition (the lever
  passed its peak torque).

The yield is the fraction of motors meeting every criterion, with a Wilson 95 % interval
(:func:`scipy.stats.binomtest`); the worst motors are written as parameter files; the
sensitivity of each margin to each parameter is SALib's RBD-FAST first-order index
(``SALib.analyze.rbd_fast.analyze``): it works on the Latin-hypercube sample the study
already has (no Saltelli design of (d + 2)·N runs), and SALib is the maintained library
for it.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from pad_design.errors import InputError
from pad_design.params import Load, PadParams, field_specs
from pad_design.units import parse_quantity

__all__ = [
    "DEFAULT_WIDTH",
    "LEVER",
    "SCENARIOS",
    "UNCERTAIN",
    "RobustnessResult",
    "Scenario",
    "Tolerance",
    "YieldTuning",
    "default_tolerances",
    "linear_checks",
    "parse_tolerance",
    "provenance",
    "robustness_study",
    "sample_motors",
    "tune_for_yield",
]

#: the motor fields a study varies (the gear ratio, the rating and the phase of the mesh
#: error are not uncertain in that sense; the capacitance moves no verdict)
UNCERTAIN = (
    "orbit_radius_m",
    "actuator_mass_kg",
    "ring_mass_kg",
    "shaft_inertia_kgm2",
    "f_x_hz",
    "f_y_hz",
    "zeta_x",
    "zeta_y",
    "force_factor_n_per_v",
    "viscous_nms",
    "coulomb_nm",
    "transmission_error_rad",
)
#: default half-width of a tolerance, relative to the value, by the value's provenance
DEFAULT_WIDTH = {
    "paper": 0.02,
    "public": 0.02,
    "identified": 0.05,
    "calibrated": 0.10,
    "inferred": 0.20,
    "assumed": 0.30,
}
#: the paper's lever: 30 g at 5 cm, hanging at θ = 0, horizontal (braking most) at π/2
LEVER = Load(0.0, 0.0, 0.03, 0.05, 0.5 * math.pi)


@dataclass(frozen=True)
class Scenario:
    """A nonlinear pull-out scenario of the paper, run on every motor of a study."""

    name: str
    frequency_hz: float
    vd_v: float
    limit_strategy: str
    ramp_s: float
    duration_s: float
    description: str


#: Fig. 8 closed loop (the lever at 100 Hz, V_d = 10 V) and Fig. 7 (the lever at 500 Hz,
#: V_d = 50 V, per-channel limits): a PI at the study's bandwidth, designed on the nominal
SCENARIOS = (
    Scenario(
        "lever_100hz", 100.0, 10.0, "circle", 0.2, 3.0, "Fig. 8: the lever at 100 Hz, V_d 10 V"
    ),
    Scenario(
        "lever_500hz", 500.0, 50.0, "channel", 0.5, 4.0, "Fig. 7: the lever at 500 Hz, V_d 50 V"
    ),
)


@dataclass(frozen=True)
class Tolerance:
    """A uniform tolerance on one motor field: [lo, hi] in SI."""

    name: str
    lo: float
    hi: float
    source: str = "given"

    def __post_init__(self) -> None:
        if self.name not in UNCERTAIN:
            raise InputError(
                f"tolerance on {self.name!r}: allowed fields are {', '.join(UNCERTAIN)}"
            )
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo <= self.hi):
            raise InputError(
                f"tolerance on {self.name}: [{self.lo!r}, {self.hi!r}] must be finite, lo ≤ hi"
            )


def provenance(name: str = "pad7344") -> dict[str, str]:
    """The ``source`` of each motor value of an embedded preset (paper, assumed, …)."""
    text = resources.files("pad_design.data").joinpath(f"{name}.toml").read_text("utf-8")
    motor = tomllib.loads(text)["motor"]
    return {k: v.get("source", "assumed") for k, v in motor.items() if isinstance(v, dict)}


def default_tolerances(params: PadParams) -> list[Tolerance]:
    """A tolerance per :data:`UNCERTAIN` field: ± :data:`DEFAULT_WIDTH` of its value by the
    provenance the preset records for it (a field at 0 is left fixed)."""
    sources = provenance()
    out = []
    for name in UNCERTAIN:
        value = getattr(params.motor, name)
        if value == 0:
            continue
        w = DEFAULT_WIDTH.get(sources.get(name, "assumed"), DEFAULT_WIDTH["assumed"])
        out.append(Tolerance(name, value * (1 - w), value * (1 + w), sources.get(name, "")))
    return out


def parse_tolerance(text: str, params: PadParams) -> Tolerance:
    """``name=±15%``, ``name=±2um`` (about the value) or ``name=lo..hi`` (with units)."""
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not sep or not spec:
        raise InputError(f"--tolerance {text!r}: expected NAME=±X%, NAME=±Q or NAME=LO..HI")
    if name not in UNCERTAIN:
        raise InputError(f"--tolerance {text!r}: {name!r} is not one of {', '.join(UNCERTAIN)}")
    dim = field_specs("motor")[name]["dimension"]
    value = getattr(params.motor, name)
    where = f"--tolerance {name}"
    if ".." in spec:
        lo_s, _, hi_s = spec.partition("..")
        lo = parse_quantity(lo_s.strip(), dim, name=where, allow_negative=False)
        hi = parse_quantity(hi_s.strip(), dim, name=where, allow_negative=False)
    elif spec[0] in "±+" or spec.startswith("+-"):
        body = spec.lstrip("±+-").strip()
        if body.endswith("%"):
            try:
                rel = float(body[:-1]) / 100
            except ValueError:
                raise InputError(f"{where}: {spec!r} is not a percentage") from None
            if not (0 <= rel < 1):
                raise InputError(f"{where}: {spec!r}: a relative tolerance in [0, 100) %")
            lo, hi = value * (1 - rel), value * (1 + rel)
        else:
            half = parse_quantity(body, dim, name=where)
            lo, hi = value - half, value + half
    else:
        raise InputError(f"--tolerance {text!r}: expected NAME=±X%, NAME=±Q or NAME=LO..HI")
    if lo > hi or lo < 0:
        raise InputError(f"{where}: [{lo:.4g}, {hi:.4g}] must be ≥ 0 with lo ≤ hi")
    return Tolerance(name, lo, hi, "given")


def sample_motors(
    params: PadParams,
    tolerances: Sequence[Tolerance],
    n: int,
    *,
    method: str = "lhs",
    seed: int = 0,
) -> tuple[np.ndarray, list[PadParams]]:
    """``n`` motors from the box of ``tolerances``: (the sample (n, d) in SI, the sets).

    ``method``: ``"lhs"`` (Latin hypercube, :class:`scipy.stats.qmc.LatinHypercube`) or
    ``"sobol"`` (scrambled, :class:`scipy.stats.qmc.Sobol`).
    """
    from scipy.stats import qmc

    if not (isinstance(n, int) and n >= 2):
        raise InputError(f"samples = {n!r}; at least 2 motors")
    if not tolerances:
        raise InputError("no tolerances: nothing varies")
    d = len(tolerances)
    if method == "lhs":
        unit = qmc.LatinHypercube(d=d, seed=seed).random(n)
    elif method == "sobol":
        unit = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    else:
        raise InputError(f"sampling method {method!r}: allowed lhs, sobol")
    lo = np.array([t.lo for t in tolerances])
    hi = np.array([t.hi for t in tolerances])
    x = qmc.scale(unit, lo, hi) if np.all(hi > lo) else lo + unit * (hi - lo)
    sets = []
    # measured groups (params.Rigid) are folded into the physical values already: the
    # tolerances perturb those, about the measured motor
    physical = params.physical()
    for row in x:
        motor = {t.name: float(v) for t, v in zip(tolerances, row, strict=True)}
        sets.append(physical.replace(motor=motor))
    return x, sets


@dataclass
class RobustnessResult:
    """A tolerance study: the sample, every motor's margins and verdicts, the summaries.

    Attributes
    ----------
    tolerances
        The box sampled.
    sample
        (n, d) parameter values, SI, in the order of ``tolerances``.
    margins
        Per criterion, (n,) arrays: ``pm_deg``, ``gm_db``, ``ms`` (worst over the grid),
        ``contact_margin_n`` (worst F_N,min over a hold), and per scenario
        ``<name>_min_fn_n`` (the simulated F_N minimum).
    passed
        Per criterion, (n,) booleans; ``all`` is their conjunction.
    """

    params: PadParams
    bandwidth_hz: float
    tolerances: list[Tolerance]
    sample: np.ndarray
    margins: dict[str, np.ndarray]
    passed: dict[str, np.ndarray]
    method: str
    seed: int
    scenarios: tuple[str, ...] = ()
    reached: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of motors."""
        return self.sample.shape[0]

    @property
    def yield_fraction(self) -> float:
        """Fraction of motors meeting every criterion."""
        return float(np.mean(self.passed["all"]))

    def yield_interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Wilson interval of the yield (:meth:`scipy.stats.binomtest.proportion_ci`)."""
        from scipy.stats import binomtest

        ci = binomtest(int(np.sum(self.passed["all"])), self.n).proportion_ci(
            confidence, method="wilson"
        )
        return float(ci.low), float(ci.high)

    def score(self) -> np.ndarray:
        """The smallest normalised margin of each motor (< 0: a criterion failed)."""
        m = self.margins
        parts = [
            (m["pm_deg"] - 45.0) / 45.0,
            (m["gm_db"] - 6.0) / 6.0,
            (2.0 - m["ms"]) / 2.0,
            m["contact_margin_n"] / 0.1,
        ]
        for s in self.scenarios:
            parts.append(np.where(self.passed[s], 1.0, -1.0))
        return np.min(np.vstack(parts), axis=0)

    def worst(self, count: int = 5) -> list[int]:
        """Indices of the ``count`` motors with the smallest :meth:`score`."""
        return [int(i) for i in np.argsort(self.score())[:count]]

    def motor_toml(self, index: int) -> str:
        """Motor ``index`` as a parameter file (ready for ``--params``): the study's whole
        set with the motor's sampled values, written by
        :func:`pad_design.params_toml.params_file` (a study on an 8 kHz drive writes 8 kHz
        motors)."""
        from pad_design.params_toml import params_file

        failed = ", ".join(self.failed(index)) or "none"
        comment = [f"motor {index} of a robustness study ({self.method}, seed {self.seed}, "
                   f"{self.n} motors); failed: {failed}"]  # fmt: skip
        sampled = {t.name: float(v) for t, v in zip(self.tolerances, self.sample[index],
                                                    strict=True)}  # fmt: skip
        # the whole motor: the study's set (its drive, load, base motor) with the sample
        motor = self.params.replace(name=f"robustness_{index}", motor=sampled)
        sources = {f"motor.{k}": "robustness sample" for k in sampled}
        return params_file(motor, f"the study's set {self.params.name!r}", comment, sources)

    def failed(self, index: int) -> list[str]:
        """The criteria motor ``index`` fails."""
        return [k for k, v in self.passed.items() if k != "all" and not v[index]]

    def sensitivities(self) -> dict[str, dict[str, float]]:
        """RBD-FAST first-order indices of every margin to every parameter (SALib)."""
        from SALib.analyze import rbd_fast

        problem = {
            "num_vars": len(self.tolerances),
            "names": [t.name for t in self.tolerances],
            "bounds": [[t.lo, t.hi if t.hi > t.lo else t.lo + 1e-12] for t in self.tolerances],
        }
        out = {}
        for key, y in self.margins.items():
            y = np.asarray(y, float)
            if not np.all(np.isfinite(y)) or np.ptp(y) == 0:
                continue
            s1 = rbd_fast.analyze(problem, self.sample, y, M=10, print_to_console=False)["S1"]
            out[key] = {n: float(v) for n, v in zip(problem["names"], s1, strict=True)}
        return out

    def table(self) -> str:
        """The report printed by ``pad-design robustness``."""
        lo, hi = self.yield_interval()
        lines = [
            f"robustness: {self.n} motors ({self.method}, seed {self.seed}), gains designed "
            f"on {self.params.name!r} at {self.bandwidth_hz:g} Hz",
            f"{'parameter':24s} {'low':>11s} {'high':>11s}  from",
        ]
        for t in self.tolerances:
            lines.append(f"{t.name:24s} {t.lo:11.4g} {t.hi:11.4g}  {t.source}")
        lines.append(f"{'criterion':24s} {'pass':>6s}  worst")
        for key, ok in self.passed.items():
            if key == "all":
                continue
            m = self.margins.get(_margin_of(key))
            worst = "" if m is None else f"{np.min(m) if key != 'ms' else np.max(m):.4g}"
            lines.append(f"{key:24s} {np.mean(ok):6.1%}  {worst}")
        lines.append(
            f"yield {self.yield_fraction:.1%} (95 % interval {lo:.1%} – {hi:.1%}), "
            f"{int(np.sum(self.passed['all']))} of {self.n} motors meet every criterion"
        )
        worst = self.worst(3)
        lines.append(
            "worst motors: "
            + ", ".join(f"{i} ({', '.join(self.failed(i)) or 'pass'})" for i in worst)
        )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready: tolerances, yield and interval, pass rates, worst motors."""
        lo, hi = self.yield_interval()
        return {
            "samples": self.n,
            "method": self.method,
            "seed": self.seed,
            "bandwidth_hz": self.bandwidth_hz,
            "tolerances": [vars(t) for t in self.tolerances],
            "yield": self.yield_fraction,
            "yield_interval_95": [lo, hi],
            "pass_rate": {k: float(np.mean(v)) for k, v in self.passed.items()},
            "worst": [
                {
                    "index": i,
                    "failed": self.failed(i),
                    "values": dict(
                        zip(
                            [t.name for t in self.tolerances],
                            map(float, self.sample[i]),
                            strict=True,
                        )
                    ),
                }
                for i in self.worst(5)
            ],
        }

    def rows(self) -> tuple[list[str], list[list]]:
        """(header, rows) of the per-motor CSV: parameters, margins, verdicts."""
        names = [t.name for t in self.tolerances]
        header = ["motor", *names, *self.margins, *(f"pass_{k}" for k in self.passed)]
        rows = []
        for i in range(self.n):
            rows.append(
                [
                    i,
                    *map(float, self.sample[i]),
                    *(float(v[i]) for v in self.margins.values()),
                    *(bool(v[i]) for v in self.passed.values()),
                ]
            )
        return header, rows

    def plot(self, directory=None) -> list:
        """Margin histograms and sensitivity bars (matplotlib imported here)."""
        from pad_design.plotting.robustness import plot_result

        return plot_result(self, directory)


def _margin_of(key: str) -> str:
    return {"pm": "pm_deg", "gm": "gm_db", "ms": "ms", "contact": "contact_margin_n"}.get(
        key, f"{key}_min_fn_n"
    )


def linear_checks(
    params: PadParams, controller, speeds_hz: Sequence[float]
) -> tuple[float, float, float, float, bool]:
    """(PM°, GM dB, Ms, contact margin N, every grid point verified) of one motor.

    The worst of each over ``speeds_hz`` (electric, Hz) for ``controller`` on ``params``:
    :func:`pad_design.verification.verify` and
    :func:`pad_design.contact.contact_margins` (F_N,min over a hold under the design load).
    """
    from pad_design.contact import contact_margins
    from pad_design.verification import verify

    points = verify(params, controller, speeds_hz)
    pm = min(p.margins.pm_deg for p in points)
    gm = min(p.margins.gm_db for p in points)
    ms = max(p.margins.ms for p in points)
    contact = contact_margins(params, controller, speeds_hz)
    margin = min(c.margin_load_n for c in contact)
    return pm, gm, ms, margin, all(p.passed for p in points)


def _scenario_runs(
    params: PadParams,
    sets: list[PadParams],
    bandwidth_hz: float,
    scenario: Scenario,
    progress: Callable[[float], None] | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(passed, F_N minimum, lever peak reached) of every motor in one batched run."""
    from pad_design.simulation.drive import Ramp, VectorDrive, tuned_controller
    from pad_design.simulation.integrate import simulate
    from pad_design.simulation.model import PadModel
    from pad_design.simulation.report import pullout_report

    nominal = params.replace(
        load=LEVER,
        drive={"limit_strategy": scenario.limit_strategy, "vd_setpoint_v": scenario.vd_v},
    )
    ctrl, _ = tuned_controller(nominal, bandwidth_hz, controller="pi")
    k = params.motor.gear_ratio
    ref = 2 * math.pi * scenario.frequency_hz / k
    model = PadModel(nominal, len(sets), motors=[s.motor for s in sets])
    res = simulate(
        model,
        VectorDrive(ctrl, Ramp(ref, 0.0, scenario.ramp_s)),
        scenario.duration_s,
        record_every=8,
        on_sample=None if progress is None else (lambda n, total: progress(n / total)),
    )
    passed = np.zeros(len(sets), bool)
    reached = np.zeros(len(sets), bool)
    for i in range(len(sets)):
        rep = pullout_report(res, i, target_speed_rad_s=ref, load=LEVER)
        reached[i] = bool(rep.lever_peak_reached)
        # a verdict only where the run reached its condition: the lever past its peak
        passed[i] = reached[i] and rep.teeth_slipped == 0 and res.contact_losses[i] == 0
    return passed, res.min_normal_force_n.copy(), reached


#: motors per chunk of a study: enough to fill a batch, small enough to share out
STUDY_CHUNK = 250


@dataclass(frozen=True)
class _StudyChunk:
    """Motors of a study that run together: their linear checks, then each scenario
    as one compiled batch."""

    params: PadParams
    sets: list
    controller: object
    speeds_hz: tuple
    bandwidth_hz: float
    scenarios: tuple

    def run(self, progress: Callable[[float], None] | None = None):
        """(linear checks (n, 5), per scenario (passed, F_N minimum, lever peak reached))."""
        n = len(self.sets)
        steps = n + len(self.scenarios) * max(n // 4, 1)  # a scenario costs ~ n/4 checks
        lin = np.zeros((n, 5))
        for i, s in enumerate(self.sets):
            lin[i] = linear_checks(s, self.controller, self.speeds_hz)
            if progress is not None and i % 10 == 0:
                progress(n * (i + 1) / steps)
        runs = []
        for j, scenario in enumerate(self.scenarios):
            base = n + j * max(n // 4, 1)

            def tick(f, base=base):
                if progress is not None:
                    progress(n * (base + f * max(n // 4, 1)) / steps)

            runs.append(_scenario_runs(self.params, self.sets, self.bandwidth_hz, scenario, tick))
        return lin, runs


def _run_study_chunk(task: _StudyChunk):
    """A chunk on a worker (module level: what Dask pickles by reference)."""
    return task.run()


def robustness_study(
    params: PadParams,
    *,
    samples: int = 1000,
    tolerances: Sequence[Tolerance] | None = None,
    bandwidth_hz: float = 13.0,
    method: str = "lhs",
    seed: int = 0,
    scenarios: Sequence[str] = tuple(s.name for s in SCENARIOS),
    speeds_hz: Sequence[float] | None = None,
    progress: Callable[[float], None] | None = None,
    scheduler=None,
    chunk_size: int = STUDY_CHUNK,
) -> RobustnessResult:
    """Run a tolerance study of ``samples`` motors around ``params`` (module docstring).

    Parameters
    ----------
    params
        The nominal set: the gains are designed on it (integral controller at
        ``bandwidth_hz`` for the linear checks, a PI for the lever scenarios).
    samples
        Number of motors.
    tolerances
        The box (default :func:`default_tolerances`).
    bandwidth_hz
        Speed-loop crossover.
    method, seed
        Sampling (``"lhs"`` or ``"sobol"``) and its seed.
    scenarios
        Names from :data:`SCENARIOS` to simulate (empty: the linear checks only).
    speeds_hz
        Electric speeds of the linear verification (default the tuner's grid).
    progress
        ``fn(fraction)`` as the study advances.
    scheduler
        A dask.distributed scheduler (address, ``LocalCluster`` or ``Client``): the
        chunks of ``chunk_size`` motors (their linear checks and scenario batches) run
        on its workers. The result is the same to the bit as without it.
    chunk_size
        Motors per chunk (each chunk's scenarios run as one compiled batch).

    Returns
    -------
    RobustnessResult
    """
    from pad_design.tuning import tune
    from pad_design.verification import DEFAULT_SPEEDS_HZ

    tolerances = list(default_tolerances(params) if tolerances is None else tolerances)
    known = {s.name: s for s in SCENARIOS}
    for name in scenarios:
        if name not in known:
            raise InputError(f"scenario {name!r}: allowed {', '.join(known)}")
    from pad_design.simulation.distribute import chunks, client_for, map_chunks

    pieces = chunks(range(samples), chunk_size)  # the chunk size checked before any run
    client = client_for(scheduler) if scheduler is not None else None
    x, sets = sample_motors(params, tolerances, samples, method=method, seed=seed)
    controller = tune(params, bandwidth_hz=bandwidth_hz).controller
    speeds = tuple(DEFAULT_SPEEDS_HZ if speeds_hz is None else speeds_hz)
    tasks = [
        _StudyChunk(params, [sets[i] for i in piece], controller, speeds, bandwidth_hz,
                    tuple(known[n] for n in scenarios))
        for piece in pieces
    ]  # fmt: skip
    try:
        if client is None:
            done = 0

            def tick(motors_done: float) -> None:
                if progress is not None:
                    progress((done + motors_done) / samples)

            outputs = []
            for task in tasks:
                outputs.append(task.run(tick))
                done += len(task.sets)
        else:
            sizes = np.cumsum([0] + [len(t.sets) for t in tasks])
            outputs = map_chunks(
                _run_study_chunk,
                tasks,
                scheduler=client,
                progress=None if progress is None else lambda n: progress(sizes[n] / samples),
            )
    finally:
        if client is not None and client is not scheduler:
            client.close()
    lin = np.concatenate([o[0] for o in outputs])
    margins = {
        "pm_deg": lin[:, 0],
        "gm_db": lin[:, 1],
        "ms": lin[:, 2],
        "contact_margin_n": lin[:, 3],
    }
    passed = {
        "pm": margins["pm_deg"] >= 45.0,
        "gm": margins["gm_db"] >= 6.0,
        "ms": margins["ms"] <= 2.0,
        "contact": margins["contact_margin_n"] >= 0.02,
    }
    reached = {}
    for j, name in enumerate(scenarios):
        ok, fn_min, peak = (np.concatenate([o[1][j][r] for o in outputs]) for r in range(3))
        passed[name], margins[f"{name}_min_fn_n"], reached[name] = ok, fn_min, peak
    passed["all"] = np.logical_and.reduce([v for k, v in passed.items()])
    if progress is not None:
        progress(1.0)
    return RobustnessResult(
        params=params,
        bandwidth_hz=bandwidth_hz,
        tolerances=tolerances,
        sample=x,
        margins=margins,
        passed=passed,
        method=method,
        seed=seed,
        scenarios=tuple(scenarios),
        reached=reached,
    )


@dataclass(frozen=True)
class YieldTuning:
    """The largest bandwidth whose yield stays at or above a target (:func:`tune_for_yield`).

    ``bandwidth_hz`` is NaN when even the lowest bandwidth tried misses the target;
    ``tried`` lists every (bandwidth, yield) evaluated, on the same sample of motors.
    """

    target: float
    bandwidth_hz: float
    study: RobustnessResult | None
    tried: tuple[tuple[float, float], ...]


def tune_for_yield(
    params: PadParams,
    target: float,
    *,
    samples: int = 200,
    tolerances: Sequence[Tolerance] | None = None,
    low_hz: float = 2.0,
    high_hz: float | None = None,
    resolution_hz: float = 0.25,
    method: str = "lhs",
    seed: int = 0,
    scenarios: Sequence[str] = (),
    progress: Callable[[float], None] | None = None,
) -> YieldTuning:
    """The largest bandwidth in [``low_hz``, ``high_hz``] whose yield is ≥ ``target``.

    Bisection to ``resolution_hz`` on the same sample of motors (same ``seed``), the yield
    taken to fall as the bandwidth rises (the margins shrink); every bandwidth tried is
    kept in ``YieldTuning.tried``. ``scenarios`` default to none (the linear checks;
    the nonlinear runs multiply the cost).
    """
    from pad_design.tuning import max_bandwidth_hz

    if not 0 < target <= 1:
        raise InputError(f"target yield {target!r}: a fraction in (0, 1]")
    high_hz = max_bandwidth_hz(params) if high_hz is None else high_hz
    if not 0 < low_hz < high_hz:
        raise InputError(f"bandwidth range [{low_hz:g}, {high_hz:g}] Hz: need 0 < low < high")
    tried: list[tuple[float, float]] = []
    studies: dict[float, RobustnessResult] = {}

    def yield_at(bw: float) -> float:
        res = robustness_study(
            params,
            samples=samples,
            tolerances=tolerances,
            bandwidth_hz=bw,
            method=method,
            seed=seed,
            scenarios=scenarios,
        )
        studies[bw] = res
        tried.append((bw, res.yield_fraction))
        if progress is not None:
            progress(min(len(tried) / 10, 1.0))
        return res.yield_fraction

    if yield_at(low_hz) < target:
        return YieldTuning(target, math.nan, studies[low_hz], tuple(tried))
    if yield_at(high_hz) >= target:
        return YieldTuning(target, high_hz, studies[high_hz], tuple(tried))
    lo, hi = low_hz, high_hz
    while hi - lo > resolution_hz:
        mid = 0.5 * (lo + hi)
        if yield_at(mid) >= target:
            lo = mid
        else:
            hi = mid
    return YieldTuning(target, lo, studies[lo], tuple(tried))
