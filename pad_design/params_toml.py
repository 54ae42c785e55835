"""The one writer of parameter files: every TOML file the tool writes (a parameter set,
an identified motor, the worst motors of a study) is rendered here, through tomli-w.

A parameter file is what :func:`pad_design.params.load_params` reads: ``base``, ``name``
and per section ``field = {value, unit, source, note, interval, status}``
(:data:`pad_design.params.ENTRY_KEYS`). tomli-w escapes every string
(quotes, backslashes, newlines, non-ASCII), so a name or a note cannot end a string or
inject a key; the only text written by hand is the comment header, one ``#`` line per
line of the comment.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import tomli_w

from pad_design.errors import InputError
from pad_design.params import PadParams, field_specs, preset
from pad_design.units import ascii_unit

__all__ = ["Entry", "parameter_file", "params_file"]


@dataclass(frozen=True)
class Entry:
    """One value of a parameter file: in SI (the field's own unit), with provenance.

    ``interval`` is its 95 % interval (SI), ``status`` what it rests on ("identified",
    "conditional on …"): ``pad-design identify`` writes both."""

    value: float | int | str | bool
    source: str
    note: str = ""
    interval: tuple[float, float] | None = None
    status: str = ""


def _table(section: str, name: str, entry: Entry) -> dict:
    spec = field_specs(section).get(name)
    if spec is None:
        raise InputError(f"{section}.{name} is not a parameter; allowed: "
                         f"{', '.join(field_specs(section))}")  # fmt: skip
    value = entry.value
    out: dict = {}
    if "choices" in spec or "boolean" in spec or isinstance(value, (str, bool)):
        out["value"] = value
    else:
        number = int(value) if spec.get("integer") else float(value)
        if not math.isfinite(number):
            raise InputError(f"{section}.{name} = {value!r} cannot be written (not finite)")
        out["value"] = number
        out["unit"] = ascii_unit(spec.get("dimension", "dimensionless"))
    out["source"] = entry.source
    if entry.note:
        out["note"] = entry.note
    if entry.interval is not None:
        lo, hi = (float(x) for x in entry.interval)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise InputError(f"{section}.{name}: interval {entry.interval!r} cannot be written")
        out["interval"] = [lo, hi]
    if entry.status:
        out["status"] = entry.status
    return out


def parameter_file(
    name: str,
    sections: Mapping[str, Mapping[str, Entry]],
    comment: Iterable[str] = (),
    base: str = "pad7344",
) -> str:
    """The text of a parameter file.

    Parameters
    ----------
    name
        The set's name (any text: it is escaped).
    sections
        ``{"motor": {"rho_m": Entry(...)}, ...}``; values in SI, the unit written with
        each number.
    comment
        Lines of the comment header (each may hold newlines: every line gets its ``#``).
    base
        The built-in set the file overrides.
    """
    doc: dict = {"base": base, "name": str(name)}
    for section, entries in sections.items():
        if entries:
            doc[section] = {k: _table(section, k, e) for k, e in entries.items()}
    head = []
    for line in comment:
        head += [f"# {ln}".rstrip() for ln in str(line).splitlines() or [""]]
    return "\n".join(head) + ("\n" if head else "") + tomli_w.dumps(doc)


def params_file(params: PadParams, source: str, comment: Iterable[str] = (),
                sources: Mapping[str, str] | None = None) -> str:  # fmt: skip
    """``params`` as a complete parameter file: every value that differs from the embedded
    preset (so the file is that motor, whatever base it came from), each with ``source``
    (``sources``: ``{"section.field": source}`` where another applies)."""
    ref, mine = preset().to_dict(), params.to_dict()
    sources = sources or {}
    sections = {
        section: {
            k: Entry(v, sources.get(f"{section}.{k}", source))
            for k, v in values.items()
            if v is not None and v != ref.get(section, {}).get(k)
        }
        for section, values in mine.items()
    }
    return parameter_file(params.name, sections, comment)
