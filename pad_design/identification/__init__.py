"""Identification: fit the model to your motor's bench data and write a parameter file.

Modules: :mod:`.bench_data` (the file formats, checked), :mod:`.frf` (H1 estimate and
modal fit of the rotor-removed response), :mod:`.shaft` (J_eq, B, G, Coulomb and the
encoder from drive logs, output error through the simulator), :mod:`.stall` (the
contact threshold from stall tests), :mod:`.result` (:func:`.result.identify`, the combination,
intervals and the TOML), :mod:`.synthetic` (bench data made by the simulator, to
rehearse on a known motor).
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "identify": "result",
    "IdentificationResult": "result",
    "IdentifiedValue": "result",
    "BenchDataError": "bench_data",
    "DriveLog": "bench_data",
    "FrequencyResponse": "frf",
    "StallPoint": "bench_data",
    "read_frf": "bench_data",
    "read_log": "bench_data",
    "read_stall": "bench_data",
    "ModeFit": "frf",
    "fit_mode": "frf",
    "h1_estimate": "frf",
    "ShaftFit": "shaft",
    "fit_shaft": "shaft",
    "ThresholdFit": "stall",
    "fit_threshold": "stall",
    "write_bench": "synthetic",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    module = _NAMES.get(name)
    if module is None:
        raise AttributeError(f"module 'pad_design.identification' has no attribute {name!r}")
    return getattr(importlib.import_module(f"pad_design.identification.{module}"), name)
