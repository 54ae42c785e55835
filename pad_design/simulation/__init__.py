"""Nonlinear simulator of the PAD with the sampled drive, and pull-out reports.

Modules: :mod:`.model` (ring, contact, mesh, shaft, loads), :mod:`.kernel`
(the ctypes binding of the C core ``csrc/``: physics, integrators, drive, the
firmware's step), :mod:`.build` (compiles and loads the core), :mod:`.drive`
(vector control and open loop, sampled), :mod:`.integrate` (batched RK4),
:mod:`.report` (:class:`~.report.PulloutReport`), :mod:`.sweep` (pull-out maps).
"""

from __future__ import annotations

import importlib
from typing import Any

#: the package's entry points by short name -> their module (loaded on first use)
_NAMES = {
    "simulate": "integrate",
    "SimulationResult": "integrate",
    "PadModel": "model",
    "RigidModel": "model",
    "VectorDrive": "drive",
    "OpenLoopDrive": "drive",
    "VqDrive": "drive",
    "pullout_report": "report",
    "PulloutReport": "report",
    "pullout_map": "sweep",
    "PulloutMap": "sweep",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str) -> Any:
    module = _NAMES.get(name)
    if module is None:
        raise AttributeError(f"module 'pad_design.simulation' has no attribute {name!r}")
    return getattr(importlib.import_module(f"pad_design.simulation.{module}"), name)
