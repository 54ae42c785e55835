"""pad-design: design, verify and ship the vector control of a piezoelectric actuator drive.

The façade: the main entry points by short names, loaded on first use so that
``import pad_design`` stays fast and imports neither sympy, matplotlib, the simulator's
core nor python-control::

    import pad_design as pd

    p = pd.preset()                      # the embedded PAD 7344 (or pd.load_params(file))
    result = pd.tune(p, bandwidth_hz=13.0)
    print(result.table())
    run = pd.simulate(pd.PadModel(p), pd.VectorDrive(result.controller, 17.0), 0.5)
    pd.write_header("pad_gains.h", pd.HeaderInputs.from_tuning(result, "notebook"))

Every name is also importable from its module (listed in :data:`API`).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: façade name -> the module that defines it
API = {
    "PadParams": "pad_design.params",
    "Rigid": "pad_design.params",
    "preset": "pad_design.params",
    "load_params": "pad_design.params",
    "PadDesignError": "pad_design.errors",
    "InputError": "pad_design.errors",
    "parse_quantity": "pad_design.units",
    "dq_plant": "pad_design.plant",
    # (the module pad_design.sampled_plant shadows its own function's name here: use
    # pad_design.sampled_plant.sampled_plant, or these)
    "sampled_plant_matrices": "pad_design.sampled_plant",
    "operating_point": "pad_design.sampled_plant",
    "free_ring_plant": "pad_design.plant",
    "SpeedController": "pad_design.controller",
    "tune": "pad_design.tuning",
    "TuningResult": "pad_design.tuning",
    "PadModel": "pad_design.simulation.model",
    "VectorDrive": "pad_design.simulation.drive",
    "OpenLoopDrive": "pad_design.simulation.drive",
    "simulate": "pad_design.simulation.integrate",
    "SimulationResult": "pad_design.simulation.integrate",
    "pullout_report": "pad_design.simulation.report",
    "pullout_map": "pad_design.simulation.sweep",
    "fault_campaign": "pad_design.firmware.campaign",
    "FaultCampaign": "pad_design.firmware.campaign",
    "identify": "pad_design.identification.result",
    "IdentificationResult": "pad_design.identification.result",
    "robustness_study": "pad_design.robustness",
    "HeaderInputs": "pad_design.firmware.header",
    "write_header": "pad_design.firmware.header",
    "write_reference_sources": "pad_design.firmware.reference",
}

__all__ = ["API", "__version__", *API]


def __getattr__(name: str) -> Any:
    module = API.get(name)
    if module is None:
        raise AttributeError(f"module 'pad_design' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once loaded, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(API))
