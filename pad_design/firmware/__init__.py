"""Firmware output: the C gain header and the reference C controller.

* :mod:`pad_design.firmware.header` — ``pad_gains.h`` and its JSON sidecar;
* Q-format quantisation lives below, in :mod:`pad_design.qformat` (the controller uses it too);
* :mod:`pad_design.firmware.reference` — the C controller steps that mirror
  :meth:`pad_design.controller.SpeedController.step` (float32) and
  :meth:`pad_design.controller.FixedPointController.step` (Q format) operation
  for operation;
* the ``pad-design tune`` header options are in :mod:`pad_design.cli.firmware_options`.

The names below are imported on first use, so that importing the package stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HeaderInputs", "header_json", "render_header", "write_header"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from pad_design.firmware import header

        return getattr(header, name)
    raise AttributeError(f"module 'pad_design.firmware' has no attribute {name!r}")
