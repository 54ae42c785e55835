"""The reference C controllers: the Python steps, line for line, in C99.

The sources are templates (``pad_design/firmware/templates``) with the
sine/cosine constants filled in from :mod:`pad_design.controller`, so the C
and the Python step share every constant: the loop constants through
``pad_gains.h`` (:mod:`pad_design.firmware.header`), the polynomial here.

* float32 (``--format float``): ``pad_controller.c/.h`` mirror
  :meth:`pad_design.controller.SpeedController.step`, bit for bit;
* fixed point (``--format qN``): ``pad_controller_q.c/.h`` mirror
  :meth:`pad_design.controller.FixedPointController.step`, integer for integer.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import numpy as np

from pad_design import __version__
from pad_design.controller import sincos_q30_constants
from pad_design.controller.alignment import (
    ATAN_F32_CONSTANTS,
    ATAN_TURNS_Q32,
    CORDIC_STEPS,
    alignment_defines,
)
from pad_design.controller.float_step import (
    DELTA_UNKNOWN,
    FAULT_ENCODER,
    FAULT_NAMES,
    SINCOS_F32_CONSTANTS,
)
from pad_design.firmware.header import format_f32
from pad_design.io import atomic_write_text
from pad_design.qformat import c_integer

__all__ = ["Q_SOURCE_NAMES", "SOURCE_NAMES", "reference_sources", "write_reference_sources"]

SOURCE_NAMES = ("pad_controller.h", "pad_controller.c")
Q_SOURCE_NAMES = ("pad_controller_q.h", "pad_controller_q.c")


def reference_sources(q_bits: int | None = None) -> dict[str, str]:
    """The reference controller's C sources, by file name.

    Parameters
    ----------
    q_bits
        None: the float32 controller, ``pad_controller.c/.h``, which include a
        float header from :func:`pad_design.firmware.header.render_header`.
        N: the fixed-point controller, ``pad_controller_q.c/.h``, which need a
        Q\\ *N* header (``render_header(inputs, N)``); the sources themselves
        do not depend on N (they read ``PAD_GAINS_Q_BITS``).
    """
    if q_bits is None:
        names, key = SOURCE_NAMES, "@SINCOS_CONSTANTS@"
        consts = "\n".join(
            f"#define {name} {format_f32(np.float32(v))}"
            for name, v in {**SINCOS_F32_CONSTANTS, **ATAN_F32_CONSTANTS}.items()
        )
    else:
        names, key = Q_SOURCE_NAMES, "@SINCOS_Q30_CONSTANTS@"
        consts = "\n".join(
            [f"#define {name} {c_integer(v)}" for name, v in sincos_q30_constants().items()]
            + [f"#define PAD_CORDIC_STEPS {CORDIC_STEPS}",
               "#define PAD_ATAN_TURNS_Q32 { " + ", ".join(f"{v}LL" for v in ATAN_TURNS_Q32)
               + " }"]
        )  # fmt: skip
    templates = resources.files("pad_design.firmware").joinpath("templates")
    # the counter arithmetic is one snippet, in both controllers under their own name
    delta = templates.joinpath("count_delta.c.in").read_text("utf-8").rstrip("\n")
    delta = delta.replace("@NAME@", "pad_count_delta" if q_bits is None else "pad_q_count_delta")
    faults = "\n".join(
        [f"#define PAD_FAULT_{n.upper()} {bit}U" for bit, n in FAULT_NAMES.items()]
        + [
            f"#define PAD_FAULT_ENCODER {FAULT_ENCODER}U"
            " /* clearing these asks for an alignment */"
        ]
        + [f"#define PAD_{name} {value}U" for name, value in alignment_defines().items()]
        + [f"#define PAD_DELTA_UNKNOWN (-{-DELTA_UNKNOWN - 1}L - 1L) /* no last increment */"]
    )
    # the fault checks, the alignment and the clear: snippets, in both controllers under
    # their own names
    names_q = {
        "@P@": "pad_q", "@CTRL@": "pad_ctrl_q", "@STATE_T@": "pad_ctrl_q_state_t",
        "@ALIGN_T@": "pad_align_q_state_t", "@OUTPUT_T@": "pad_ctrl_q_output_t",
        "@INTEGRATOR_ZERO@": "integrator_q = 0",
    }  # fmt: skip
    names_f = {
        "@P@": "pad", "@CTRL@": "pad_ctrl", "@STATE_T@": "pad_ctrl_state_t",
        "@ALIGN_T@": "pad_align_state_t", "@OUTPUT_T@": "pad_ctrl_output_t",
        "@INTEGRATOR_ZERO@": "integrator_v = 0.0f",
    }  # fmt: skip
    snippets = {}
    for placeholder, file in (("@ALIGN_STEP@", "align_step.c.in"),
                              ("@FAULT_CHECKS@", "fault_checks.c.in")):  # fmt: skip
        text = templates.joinpath(file).read_text("utf-8").rstrip("\n")
        for marker, value in (names_f if q_bits is None else names_q).items():
            text = text.replace(marker, value)
        snippets[placeholder] = text
    out = {}
    for name in names:
        text = templates.joinpath(name).read_text("utf-8")
        text = text.replace("@VERSION@", __version__).replace(key, consts)
        text = text.replace("@COUNT_DELTA@", delta).replace("@FAULT_DEFINES@", faults)
        for placeholder, snippet in snippets.items():
            text = text.replace(placeholder, snippet)
        out[name] = text
    return out


def write_reference_sources(
    directory: str | os.PathLike[str], q_bits: int | None = None
) -> list[Path]:
    """Write the reference controller sources for ``q_bits`` into ``directory`` (atomically)."""
    paths = []
    for name, text in reference_sources(q_bits).items():
        path = Path(directory) / name
        atomic_write_text(path, text)
        paths.append(path)
    return paths
