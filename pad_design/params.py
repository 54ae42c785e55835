"""The parameter model: one typed, frozen description of motor, drive and load.

About 440 lines: each of the ~40 fields carries its dimension, range and doc, and the
TOML loader validates every one of them with a one-line error.

All fields are SI. Each field carries its dimension and allowed range in its
``metadata``; the TOML loader validates against exactly that, so the ranges
live in one place. Quantities that follow from others (total mass, stiffness
from the free resonance, equivalent inertia, ...) are properties, never
stored twice.

The embedded preset ``pad7344`` (``pad_design/data/pad7344.toml``) records for
each value its unit and its provenance: given by the paper, public fact,
inferred, or assumed, with the reasoning.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from pad_design import _equations as _eq
from pad_design.errors import ParameterError
from pad_design.units import InputError, allowed_units, parse_quantity, si_unit

__all__ = [
    "Drive",
    "Load",
    "Motor",
    "PadParams",
    "ParameterError",
    "Rigid",
    "load_params",
    "max_counts_per_sample",
    "preset",
]

STANDARD_GRAVITY_M_S2 = 9.80665
#: a parameter file larger than this is refused (the preset is a few KiB)
MAX_PARAMS_BYTES = 256 * 1024


def _q(
    dimension: str, lo: float, hi: float, doc: str, *, lo_open: bool = True, integer: bool = False
) -> Any:
    """A field spec: dimension, allowed range (lo, hi], integer-ness and a doc line."""
    return field(
        metadata={
            "dimension": dimension,
            "lo": lo,
            "hi": hi,
            "lo_open": lo_open,
            "integer": integer,
            "doc": doc,
        }
    )


def _group(dimension: str, hi: float, doc: str) -> Any:
    """An optional override (None: follows from the motor's physical values), in (0, hi]."""
    return field(
        default=None,
        metadata={
            "dimension": dimension,
            "lo": 0.0,
            "hi": hi,
            "lo_open": True,
            "integer": False,
            "optional": True,
            "doc": doc,
        },
    )


def _choice(choices: tuple[str, ...], doc: str) -> Any:
    return field(metadata={"choices": choices, "doc": doc})


def _flag(doc: str) -> Any:
    return field(metadata={"boolean": True, "doc": doc})


@dataclass(frozen=True)
class Motor:
    """Electromechanical parameters of the PAD (symbols of the paper in brackets)."""

    def __post_init__(self) -> None:
        _validate_section("motor", self)

    gear_ratio: float = _q(
        "dimensionless",
        1,
        10_000,
        "gear ratio k: electric revolutions per shaft revolution",
        lo_open=False,
        integer=True,
    )
    orbit_radius_m: float = _q("length", 0.0, 1e-3, "orbit radius ρ of the wobbling ring")
    actuator_mass_kg: float = _q("mass", 0.0, 1.0, "modal mass M of the benders", lo_open=False)
    ring_mass_kg: float = _q("mass", 0.0, 1.0, "mass M_s of the wobbling crown ring")
    shaft_inertia_kgm2: float = _q(
        "inertia", 0.0, 1.0, "inertia J_r of shaft, gear, coupling and encoder"
    )
    f_x_hz: float = _q("frequency", 0.0, 1e6, "free resonance of the x benders (rotor removed)")
    f_y_hz: float = _q("frequency", 0.0, 1e6, "free resonance of the y benders (rotor removed)")
    zeta_x: float = _q("dimensionless", 0.0, 1.0, "modal damping ratio of the x benders")
    zeta_y: float = _q("dimensionless", 0.0, 1.0, "modal damping ratio of the y benders")
    force_factor_n_per_v: float = _q("force_factor", 0.0, 100.0, "electromechanical ratio N")
    capacitance_f: float = _q("capacitance", 0.0, 1.0, "blocked capacitance C per channel")
    viscous_nms: float = _q(
        "rotary_damping", 0.0, 1.0, "shaft-referred viscous loss B", lo_open=False
    )
    coulomb_nm: float = _q(
        "torque", 0.0, 1.0, "shaft-referred Coulomb friction torque", lo_open=False
    )
    rated_torque_nm: float = _q("torque", 0.0, 1.0, "rated torque of the motor")
    transmission_error_rad: float = _q(
        "angle",
        0.0,
        0.5,
        "amplitude ε of the gearing's transmission error A(θ) − kθ = ε sin(kθ + φ_ε), "
        "electric rad: a speed ripple ≈ ε at the electric period",
        lo_open=False,
    )
    transmission_error_phase_rad: float = _q(
        "angle", -1e3, 1e3, "phase φ_ε of the transmission error", lo_open=False
    )

    @property
    def total_mass_kg(self) -> float:
        """M_T = M + M_s, the mass carried by the bender springs."""
        return self.actuator_mass_kg + self.ring_mass_kg

    @property
    def stiffness_x_n_per_m(self) -> float:
        """K_x = M_T (2π f_x)²."""
        return self.total_mass_kg * (2 * math.pi * self.f_x_hz) ** 2

    @property
    def stiffness_y_n_per_m(self) -> float:
        """K_y = M_T (2π f_y)²."""
        return self.total_mass_kg * (2 * math.pi * self.f_y_hz) ** 2

    @property
    def stiffness_mean_n_per_m(self) -> float:
        """K_s of the paper, the mean of K_x and K_y."""
        return 0.5 * (self.stiffness_x_n_per_m + self.stiffness_y_n_per_m)

    @property
    def damping_x_ns_per_m(self) -> float:
        """Modal damping coefficient d_x = 2 ζ_x M_T ω_x."""
        return 2 * self.zeta_x * self.total_mass_kg * 2 * math.pi * self.f_x_hz

    @property
    def damping_y_ns_per_m(self) -> float:
        """Modal damping coefficient d_y = 2 ζ_y M_T ω_y."""
        return 2 * self.zeta_y * self.total_mass_kg * 2 * math.pi * self.f_y_hz

    @property
    def damping_mean_ns_per_m(self) -> float:
        """The single damping coefficient d of the paper's Rayleigh function (5)."""
        return 0.5 * (self.damping_x_ns_per_m + self.damping_y_ns_per_m)


@dataclass(frozen=True)
class Drive:
    """Amplifier, sampling and sensor parameters of the drive electronics."""

    def __post_init__(self) -> None:
        _validate_section("drive", self)

    voltage_limit_v: float = _q(
        "voltage", 0.0, 10_000.0, "amplifier limit per channel, peak (100 Vpp → 50 V)"
    )
    sample_rate_hz: float = _q(
        "frequency", 100.0, 1e7, "control loop sample rate f_s (100 Hz to 10 MHz)", lo_open=False
    )
    delay_samples: int = _q(
        "counts",
        0,
        10,
        "computation delay between sampling and output, in samples",
        lo_open=False,
        integer=True,
    )
    encoder_ppr: int = _q("counts", 0, 1e9, "encoder lines per revolution", integer=True)
    encoder_decoding: int = _q(
        "counts", 0, 4, "quadrature decoding factor (1, 2 or 4)", integer=True
    )
    encoder_direction: int = _q(
        "counts",
        -1,
        1,
        "+1: the counter counts up as the shaft turns forward (θ grows); -1: down",
        lo_open=False,
        integer=True,
    )
    counter_bits: int = _q(
        "counts",
        16,
        32,
        "width of the firmware's position counter (16 or 32)",
        integer=True,
        lo_open=False,
    )
    counter_modulus: int = _q(
        "counts",
        0,
        2**32,
        "0: the counter runs free and wraps at 2^counter_bits; N: it counts 0 .. N-1 "
        "(e.g. eQEP with QPOSMAX = CPR - 1)",
        lo_open=False,
        integer=True,
    )
    vd_setpoint_v: float = _q(
        "voltage", 0.0, 10_000.0, "d-axis voltage set-point V_d", lo_open=False
    )
    limit_strategy: str = _choice(
        ("circle", "channel"),
        "voltage limiting: 'circle' keeps V_d and limits V_q so |V| ≤ limit; "
        "'channel' limits V_q to ±limit and lets each amplifier channel clip at ±limit",
    )
    angle_compensation: bool = _flag(
        "advance the output angle by the measured speed × (delay + ½) samples"
    )
    output_updates: int = _q(
        "counts",
        1,
        64,
        "dq → xy output transforms per control period (V_q is computed once per period; "
        "each update turns the vector by the measured speed): output rate = this × f_s",
        lo_open=False,
        integer=True,
    )

    @property
    def sample_time_s(self) -> float:
        """T_s = 1 / f_s."""
        return 1.0 / self.sample_rate_hz

    @property
    def output_rate_hz(self) -> float:
        """Rate of the dq → xy output transform, ``output_updates`` × f_s."""
        return self.output_updates * self.sample_rate_hz

    @property
    def counts_per_rev(self) -> int:
        """Encoder counts per shaft revolution after quadrature decoding."""
        return int(self.encoder_ppr * self.encoder_decoding)


@dataclass(frozen=True)
class Load:
    """Mechanical load on the shaft: constant torque, added inertia, and a lever with a weight.

    The lever torque is ``-m g L cos(θ - θ0)`` (θ0 the shaft angle at which the
    lever is horizontal); its inertia m L² adds to the shaft's.
    """

    def __post_init__(self) -> None:
        _validate_section("load", self)

    torque_nm: float = _q(
        "torque",
        -1.0,
        1.0,
        "constant load torque (positive drives the shaft forward)",
        lo_open=False,
    )
    inertia_kgm2: float = _q("inertia", 0.0, 1.0, "inertia added to the shaft", lo_open=False)
    lever_mass_kg: float = _q(
        "mass", 0.0, 10.0, "mass of the weight on the lever (0: no lever)", lo_open=False
    )
    lever_length_m: float = _q(
        "length", 0.0, 1.0, "lever length L from the shaft axis to the weight"
    )
    lever_zero_angle_rad: float = _q(
        "angle", -1e3, 1e3, "shaft angle at which the lever is horizontal", lo_open=False
    )

    @property
    def lever_inertia_kgm2(self) -> float:
        """m L² of the weight on the lever."""
        return self.lever_mass_kg * self.lever_length_m**2

    @property
    def lever_torque_amplitude_nm(self) -> float:
        """m g L, the largest gravity torque of the lever."""
        return self.lever_mass_kg * STANDARD_GRAVITY_M_S2 * self.lever_length_m

    @property
    def total_inertia_kgm2(self) -> float:
        """Inertia the load adds to the shaft, the added inertia plus the lever's."""
        return self.inertia_kgm2 + self.lever_inertia_kgm2


@dataclass(frozen=True)
class Rigid:
    """Measured groups of the engaged shaft equation (13b), ``J_eq Ω̇ + B Ω = G V_q + T``.

    What a bench fixes without the full physical split (``pad-design identify`` from drive
    logs): each field left None follows from the motor's physical values; one that is set
    overrides them *everywhere*, because :class:`PadParams` folds it into the physical
    field it fixes (with the others as they stand, eq. (13b) derived):

    * ``torque_constant_nm_per_v`` G = k N ρ fixes N = G / (k ρ);
    * ``inertia_kgm2`` J_eq = J_r + M_T k² ρ² (the motor's, no load) fixes J_r;
    * ``damping_nms`` B = k² d ρ² + B_visc fixes B_visc.

    The plant, the tuner, the simulator, the header and the studies all read the
    physical values, so they all see the groups. What needs ρ, N or M_T apart (the
    contact force (13a), the free ring) rests on the values the groups were folded
    with: :meth:`PadParams.rigid_basis` names them. The Coulomb torque T_c and the
    encoder direction are physical fields already (``motor.coulomb_nm``,
    ``drive.encoder_direction``).
    """

    def __post_init__(self) -> None:
        _validate_section("rigid", self)

    torque_constant_nm_per_v: float | None = _group(
        "torque_constant", 1.0, "G = k N ρ, shaft torque per volt of V_q (overrides N)"
    )
    inertia_kgm2: float | None = _group(
        "inertia", 1.0, "J_eq = J_r + M_T k² ρ², the motor's without load (overrides J_r)"
    )
    damping_nms: float | None = _group(
        "rotary_damping", 1.0, "B = k² d ρ² + B_visc, total shaft damping (overrides B_visc)"
    )

    @property
    def is_set(self) -> bool:
        """Any group overrides the motor."""
        return any(getattr(self, f.name) is not None for f in fields(self))

    def fixes(self) -> dict[str, str]:
        """``motor field`` → ``rigid field`` for every override that is set."""
        return {
            physical: group
            for group, physical in _FIXES.items()
            if getattr(self, group) is not None
        }

    def folded(self, motor: Motor) -> Motor:
        """``motor`` with the physical fields the set groups fix solved for (eq. (13b)).

        Raises
        ------
        ParameterError
            When a group is below what the motor's other values already give it (J_eq
            under the ring's reflected M_T k² ρ², B under the benders' k² d ρ²).
        """
        m = motor
        # (J_eq, B_ring, G) of the derivation; linear in J_r and N
        j_ring, b_ring, g_per_n = _eq.rigid_coefficients(
            m.gear_ratio, m.orbit_radius_m, m.total_mass_kg, 0.0, 1.0, m.damping_mean_ns_per_m
        )
        values: dict[str, float] = {}
        if self.torque_constant_nm_per_v is not None:
            values["force_factor_n_per_v"] = self.torque_constant_nm_per_v / g_per_n
        if self.inertia_kgm2 is not None:
            values["shaft_inertia_kgm2"] = self.inertia_kgm2 - j_ring
            if values["shaft_inertia_kgm2"] <= 0:
                raise ParameterError(
                    f"rigid.inertia_kgm2 = {self.inertia_kgm2:.4g} kg·m² is not above the "
                    f"ring's reflected M_T k² ρ² = {j_ring:.4g} kg·m² of the motor's masses "
                    "and orbit radius; lower motor.actuator_mass_kg/ring_mass_kg or "
                    "motor.orbit_radius_m"
                )
        if self.damping_nms is not None:
            values["viscous_nms"] = self.damping_nms - b_ring
            if values["viscous_nms"] < 0:
                raise ParameterError(
                    f"rigid.damping_nms = {self.damping_nms:.4g} N·m·s is below the benders' "
                    f"reflected k² d ρ² = {b_ring:.4g} N·m·s of the motor's damping and orbit "
                    "radius; lower motor.zeta_x/zeta_y or motor.orbit_radius_m"
                )
        return replace(m, **values) if values else m


#: the physical motor field each group fixes
_FIXES = {
    "torque_constant_nm_per_v": "force_factor_n_per_v",
    "inertia_kgm2": "shaft_inertia_kgm2",
    "damping_nms": "viscous_nms",
}
#: the physical values a fold takes as they stand, per group
_FOLD_BASIS = {
    "torque_constant_nm_per_v": ("gear_ratio", "orbit_radius_m"),
    "inertia_kgm2": ("gear_ratio", "orbit_radius_m", "actuator_mass_kg", "ring_mass_kg"),
    "damping_nms": ("gear_ratio", "orbit_radius_m", "zeta_x", "zeta_y", "f_x_hz", "f_y_hz",
                    "actuator_mass_kg", "ring_mass_kg"),
}  # fmt: skip


@dataclass(frozen=True)
class PadParams:
    """Motor, drive and load together, with the name of the set they came from."""

    def __post_init__(self) -> None:
        for section, cls in _SECTIONS.items():
            if not isinstance(getattr(self, section), cls):
                raise ParameterError(
                    f"{section} must be a {cls.__name__}, got {getattr(self, section)!r}"
                )
        if not isinstance(self.name, str):
            raise ParameterError(f"name must be a string, got {self.name!r}")
        if self.rigid.is_set:  # the override wins: fold it into the physical values
            object.__setattr__(self, "motor", self.rigid.folded(self.motor))
        _validate_cross(self)

    motor: Motor
    drive: Drive
    load: Load
    name: str = "pad7344"
    #: measured groups of (13b) that override the motor's physical values (:class:`Rigid`)
    rigid: Rigid = field(default_factory=Rigid)

    def physical(self) -> PadParams:
        """The same motor with the :class:`Rigid` overrides dropped: they are folded into
        the physical values already, which may then be changed freely (a tolerance study
        perturbs them)."""
        return replace(self, rigid=Rigid())

    def rigid_basis(self) -> tuple[str, ...]:
        """The motor fields the set groups were folded with, as they stand (``()`` with no
        override): what a result needing ρ, N or M_T apart (the contact force, the free
        ring) rests on besides the measured groups."""
        basis = {
            name: None for group in self.rigid.fixes().values() for name in _FOLD_BASIS[group]
        }
        return tuple(f"motor.{name}" for name in basis)

    def replace(self, **sections: Any) -> PadParams:
        """Return a copy with whole sections or fields replaced.

        ``params.replace(load={"lever_mass_kg": 0.03})`` replaces fields of a
        section; ``params.replace(load=Load(...))`` replaces the section. A motor field
        that a :class:`Rigid` override (the current one, or one given here) fixes cannot
        be changed: the fold would put it back (``physical()`` drops the overrides and
        keeps their values; un-setting one, ``rigid={"…": None}``, keeps the folded value).
        """
        updates: dict[str, Any] = {}
        for key, value in sections.items():
            if key == "name":
                updates[key] = value
                continue
            if key not in _SECTIONS:
                raise ParameterError(
                    f"replace: unknown section {key!r}; allowed: motor, drive, load, rigid, name"
                )
            current = getattr(self, key)
            if isinstance(value, dict):
                specs = field_specs(key)
                parsed = {}
                for name, v in value.items():
                    if name not in specs:
                        raise ParameterError(
                            f"{key}: unknown field {name!r}; allowed: {', '.join(specs)}"
                        )
                    # SI numbers as they are; strings with units as in a TOML file
                    parsed[name] = (
                        _parse_entry(key, name, v, specs[name])
                        if isinstance(v, str) and "dimension" in specs[name]
                        else v
                    )
                value = replace(current, **parsed)  # __post_init__ validates every field
            elif not isinstance(value, _SECTIONS[key]):
                raise ParameterError(
                    f"replace: {key} must be a dict of fields or a {_SECTIONS[key].__name__}, "
                    f"got {type(value).__name__}"
                )
            updates[key] = value
        if "motor" in updates:  # a field an override fixes would be folded back: refuse
            fixed = updates.get("rigid", self.rigid).fixes()
            for name, group in fixed.items():
                if getattr(updates["motor"], name) != getattr(self.motor, name):
                    raise ParameterError(
                        f"motor.{name} is fixed by the override rigid.{group}; change that "
                        "(replace(rigid={...})) or drop the overrides (.physical())"
                    )
        return replace(self, **updates)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The parameter values as plain SI numbers, keyed by section and field (``rigid``
        only when an override is set, with the overrides that are)."""
        out = {s: dataclasses.asdict(getattr(self, s)) for s in ("motor", "drive", "load")}
        if self.rigid.is_set:
            rigid = dataclasses.asdict(self.rigid)
            out["rigid"] = {k: v for k, v in rigid.items() if v is not None}
        return out

    def sha256(self) -> str:
        """SHA-256 of the canonical parameter set (sorted keys, values printed with repr)."""
        canonical = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), default=repr)
        return hashlib.sha256(canonical.encode()).hexdigest()


_SECTIONS: dict[str, type] = {"motor": Motor, "drive": Drive, "load": Load, "rigid": Rigid}


def field_specs(section: str) -> dict[str, dict[str, Any]]:
    """Return the metadata (dimension, range, doc) of every field of ``section``."""
    return {f.name: dict(f.metadata) for f in fields(_SECTIONS[section])}


def _parse_entry(section: str, name: str, raw: Any, spec: dict[str, Any]) -> Any:
    where = f"{section}.{name}"
    if isinstance(raw, dict):
        unknown = set(raw) - set(ENTRY_KEYS)
        if unknown:
            raise ParameterError(
                f"{where}: unknown key(s) {sorted(unknown)}; allowed: {', '.join(ENTRY_KEYS)}"
            )
        if "value" not in raw:
            raise ParameterError(f"{where}: table has no 'value'")
        _check_provenance(where, raw)
        value, unit = raw["value"], raw.get("unit", "")
        if "choices" in spec or "boolean" in spec:
            raw = value
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{where}: value must be a number, got {value!r}")
            if not isinstance(unit, str):
                raise ParameterError(f"{where}: unit must be a string, got {unit!r}")
            raw = f"{value!r} {unit}" if unit else value
    if "choices" in spec:
        if raw not in spec["choices"]:
            raise ParameterError(f"{where}: {raw!r} is not one of {list(spec['choices'])}")
        return raw
    if "boolean" in spec:
        if not isinstance(raw, bool):
            raise ParameterError(f"{where}: expected true or false, got {raw!r}")
        return raw
    if not isinstance(raw, (str, int, float)) or isinstance(raw, bool):
        raise ParameterError(
            f"{where}: expected a quantity ({allowed_units(spec['dimension'])}), got {raw!r}"
        )
    try:
        value = parse_quantity(raw, spec["dimension"], name=where, allow_negative=True)
    except InputError as exc:
        raise ParameterError(str(exc)) from None
    return _checked(where, raw, value, spec)


#: the keys of a value's table, the value and its unit and its provenance (where it came
#: from, a note, its 95 % interval in the value's unit and its status, "identified" or
#: "conditional on …", as ``pad-design identify`` writes them)
ENTRY_KEYS = ("value", "unit", "source", "note", "interval", "status")


def _check_provenance(where: str, raw: dict[str, Any]) -> None:
    for key in ("source", "note", "status"):
        if key in raw and not isinstance(raw[key], str):
            raise ParameterError(f"{where}: {key} must be a string, got {raw[key]!r}")
    if "interval" in raw:
        iv = raw["interval"]
        ok = (
            isinstance(iv, list)
            and len(iv) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in iv)
            and all(math.isfinite(x) for x in iv)
            and iv[0] <= iv[1]
        )
        if not ok:
            raise ParameterError(
                f"{where}: interval must be [lo, hi], two finite numbers with lo ≤ hi, got {iv!r}"
            )


def _checked(where: str, raw: Any, value: float, spec: dict[str, Any]) -> float | int:
    """``value`` (SI) if it lies in the field's range (and is whole where it must be)."""
    lo, hi = spec["lo"], spec["hi"]
    ok_lo = value > lo if spec["lo_open"] else value >= lo
    if not (math.isfinite(value) and ok_lo and value <= hi):
        bracket = "(" if spec["lo_open"] else "["
        raise ParameterError(
            f"{where} = {raw!r} is outside the allowed range {bracket}{lo:g}, {hi:g}] (SI)"
        )
    if spec["integer"]:
        if value != int(value):
            raise ParameterError(f"{where} = {raw!r} must be a whole number")
        return int(value)
    return value


def _validate_section(section: str, obj: Any) -> None:
    """Every field of a section against its spec: the same ranges as the TOML loader."""
    for f in fields(obj):
        spec, value, where = f.metadata, getattr(obj, f.name), f"{section}.{f.name}"
        if "choices" in spec:
            if value not in spec["choices"]:
                raise ParameterError(f"{where}: {value!r} is not one of {list(spec['choices'])}")
        elif "boolean" in spec:
            if not isinstance(value, bool):
                raise ParameterError(f"{where}: expected true or false, got {value!r}")
        elif "dimension" in spec:
            if value is None and spec.get("optional"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(
                    f"{where}: expected a number in SI ({si_unit(spec['dimension']) or 'no unit'})"
                    f", got {value!r}"
                )
            _checked(where, value, float(value), spec)


def max_counts_per_sample(counts_per_rev: int, gear_ratio: float) -> int:
    """The largest plausible count increment in one sample: one electric turn, CPR/k.

    Twice the Nyquist limit of the sampled electric angle (f_e ≤ f_s/2 is half a
    turn per sample); a larger jump is a corrupted reading (a fault)."""
    return math.ceil(counts_per_rev / gear_ratio)


def _validate_cross(p: PadParams) -> None:
    d = p.drive
    if d.encoder_decoding not in (1, 2, 4):
        raise ParameterError(f"drive.encoder_decoding = {d.encoder_decoding} must be 1, 2 or 4")
    if d.encoder_direction not in (-1, 1):
        raise ParameterError(f"drive.encoder_direction = {d.encoder_direction} must be 1 or -1")
    if d.counter_bits not in (16, 32):
        raise ParameterError(f"drive.counter_bits = {d.counter_bits} must be 16 or 32")
    if d.counter_modulus == 1 or d.counter_modulus > 2**d.counter_bits:
        raise ParameterError(
            f"drive.counter_modulus = {d.counter_modulus}: 0 (free-running) or 2 .. "
            f"2^counter_bits = {2**d.counter_bits}"
        )
    wrap = d.counter_modulus or 2**d.counter_bits
    per_sample = max_counts_per_sample(d.counts_per_rev, p.motor.gear_ratio)
    if wrap < 4 * per_sample:
        raise ParameterError(
            f"drive.counter_modulus/counter_bits: the counter wraps every {wrap} counts, less "
            f"than 4 x the {per_sample} counts a sample may bring; the count "
            "difference would be ambiguous"
        )
    if d.vd_setpoint_v > d.voltage_limit_v:
        raise ParameterError(
            f"drive.vd_setpoint_v = {d.vd_setpoint_v:g} V exceeds drive.voltage_limit_v = "
            f"{d.voltage_limit_v:g} V; it must be ≤ the limit"
        )
    if p.load.lever_mass_kg > 0 and p.load.lever_length_m <= 0:
        raise ParameterError("load.lever_length_m must be > 0 when load.lever_mass_kg > 0")


def _build(data: dict[str, Any], base: PadParams | None, origin: str) -> PadParams:
    if not isinstance(data, dict):
        raise ParameterError(f"{origin}: expected a table of sections")
    name = data.get("name", base.name if base else Path(origin).stem)
    if not isinstance(name, str):
        raise ParameterError(f"{origin}: 'name' must be a string, got {name!r}")
    unknown = set(data) - {*_SECTIONS, "name", "base", "description"}
    if unknown:
        raise ParameterError(
            f"{origin}: unknown section(s) {sorted(unknown)}; "
            "allowed: motor, drive, load, rigid, name, base"
        )
    built = {}
    for section, cls in _SECTIONS.items():
        raw_section = data.get(section, {})
        if not isinstance(raw_section, dict):
            raise ParameterError(f"{origin}: [{section}] must be a table")
        specs = field_specs(section)
        unknown = set(raw_section) - set(specs)
        if unknown:
            raise ParameterError(
                f"{section}: unknown key(s) {sorted(unknown)}; allowed: {', '.join(specs)}"
            )
        values = {}
        for fname, spec in specs.items():
            if fname in raw_section:
                values[fname] = _parse_entry(section, fname, raw_section[fname], spec)
            elif base is not None:
                values[fname] = getattr(getattr(base, section), fname)
            elif spec.get("optional"):
                values[fname] = None
            else:
                raise ParameterError(
                    f"{section}.{fname} is missing "
                    '(a file with base = "none" must set every field)'
                )
        built[section] = cls(**values)
    params = PadParams(name=name, **built)
    _check_fold(built["motor"], params, data.get("motor", {}), origin)
    return params


def _check_fold(given: Motor, params: PadParams, raw_motor: dict[str, Any], origin: str) -> None:
    """A file that sets a physical value a group fixes must agree with the group (to 1e-4 of
    the group: a 6-digit file's rounding, magnified in J_r = J_eq − M_T k² ρ², stays in)."""
    for physical, group in params.rigid.fixes().items():
        if physical in raw_motor and not _same_group(given, params, group):
            raise ParameterError(
                f"{Path(origin).name}: motor.{physical} = {getattr(given, physical):.6g} "
                f"disagrees with rigid.{group} = {getattr(params.rigid, group):.6g}, which "
                f"gives {getattr(params.motor, physical):.6g} with the file's other values; "
                "set one of them"
            )


def _same_group(given: Motor, params: PadParams, group: str) -> bool:
    j_eq, b_ring, g = _eq.rigid_coefficients(
        given.gear_ratio,
        given.orbit_radius_m,
        given.total_mass_kg,
        given.shaft_inertia_kgm2,
        given.force_factor_n_per_v,
        given.damping_mean_ns_per_m,
    )
    mine = {
        "torque_constant_nm_per_v": g,
        "inertia_kgm2": j_eq,
        "damping_nms": b_ring + given.viscous_nms,
    }[group]
    target = getattr(params.rigid, group)
    return abs(mine - target) <= 1e-4 * target


_PRESETS = ("pad7344",)


def preset(name: str = "pad7344") -> PadParams:
    """Return an embedded parameter preset (default: the PAD 7344)."""
    if name not in _PRESETS:
        raise ParameterError(f"unknown preset {name!r}; available: {', '.join(_PRESETS)}")
    text = resources.files("pad_design.data").joinpath(f"{name}.toml").read_text("utf-8")
    return _build(tomllib.loads(text), None, name)


def load_params(path: str | Path | None = None) -> PadParams:
    """Load a parameter set from a TOML file, or the embedded preset when ``path`` is None.

    A file overrides the preset named by its top-level ``base`` key (default
    ``"pad7344"``); ``base = "none"`` makes it a complete set in which every
    field is required. Values are tables ``{value = 25, unit = "um"}`` or
    strings ``"25 um"``; bare numbers only for dimensionless fields.

    Raises
    ------
    ParameterError
        For an unreadable file, unknown or missing keys, wrong types or
        units, and non-finite or out-of-range values; the message names the
        field, the value and what is allowed.
    """
    if path is None:
        return preset()
    if not isinstance(path, (str, Path)):
        raise ParameterError(f"parameter file must be a path, got {type(path).__name__}")
    p = Path(path)
    if p.exists() and not p.is_file():
        raise ParameterError(f"parameter file {str(p)!r} is not a regular file")
    if p.is_file() and p.stat().st_size > MAX_PARAMS_BYTES:
        raise ParameterError(
            f"parameter file {str(p)!r} is {p.stat().st_size} bytes; a parameter file is at most "
            f"{MAX_PARAMS_BYTES // 1024} KiB"
        )
    try:
        text = p.read_text("utf-8")
    except FileNotFoundError:
        raise ParameterError(f"parameter file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"cannot read parameter file {str(p)!r}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{p.name}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ParameterError(
            f"{p.name}: tables nested too deeply to be a parameter file"
        ) from None
    base_name = data.get("base", "pad7344")
    if base_name == "none":
        base = None
    elif isinstance(base_name, str) and base_name in _PRESETS:
        base = preset(base_name)
    else:
        raise ParameterError(
            f"{p.name}: base = {base_name!r}; allowed: 'none' or one of {list(_PRESETS)}"
        )
    return _build(data, base, str(p))
