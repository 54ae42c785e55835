"""Figures checked against a method the tool does not share (issue 29, item 3).

The header's file CRC recomputed with binascii from the documented span (the file's
bytes without its own ``#define PAD_GAINS_CRC32`` line), not with the tool's function;
the yield's Wilson interval against its closed form; the 95 % z-quantile the intervals
use against scipy's normal quantile.
"""

import binascii
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import norm

from pad_design.cli.main import main
from pad_design.robustness import RobustnessResult


@pytest.mark.parametrize("extra", [[], ["--controller", "pi", "--speeds", "0,100Hz"]])
def test_the_header_crc_is_the_documented_span_recomputed_independently(tmp_path, extra):
    header = tmp_path / "pad_gains.h"
    assert main(["tune", "--bandwidth", "13Hz", *extra, "--header", str(header), "--quiet"]) == 0
    raw = header.read_bytes()
    lines = raw.split(b"\n")
    crc_lines = [ln for ln in lines if ln.startswith(b"#define PAD_GAINS_CRC32 ")]
    assert len(crc_lines) == 1
    written = int(re.match(rb"#define PAD_GAINS_CRC32 0x([0-9A-F]{8})UL", crc_lines[0])[1], 16)
    span = b"\n".join(ln for ln in lines if ln is not crc_lines[0])
    assert binascii.crc32(span) & 0xFFFFFFFF == written
    # and it covers the file: one changed byte anywhere in the span changes it
    i = raw.index(b"PAD_KI_V_PER_RAD")
    tampered = span.replace(b"PAD_KI_V_PER_RAD", b"PAD_KI_V_PER_RAE", 1)
    assert i > 0 and binascii.crc32(tampered) & 0xFFFFFFFF != written


def _wilson(k: int, n: int, z: float) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize(("k", "n"), [(0, 20), (7, 20), (19, 20), (950, 1000), (1000, 1000)])
@pytest.mark.parametrize("confidence", [0.95, 0.90])
def test_the_yield_interval_is_wilsons_closed_form(k, n, confidence):
    passed = np.zeros(n, bool)
    passed[:k] = True
    study = SimpleNamespace(passed={"all": passed}, n=n)
    lo, hi = RobustnessResult.yield_interval(study, confidence)
    want = _wilson(k, n, norm.ppf(0.5 + confidence / 2))
    assert (lo, hi) == pytest.approx(want, abs=1e-12)
    assert lo <= k / n <= hi


def test_the_95_percent_intervals_use_the_95_percent_quantile():
    """One quantile for every 95 % interval of identify (the FRF fit, the shaft fit, the
    Monte Carlo draws), and it is the normal's 97.5 % point."""
    from pad_design.identification import frf, result, shaft

    assert frf.Z95 == pytest.approx(norm.ppf(0.975), rel=1e-12)
    assert shaft.Z95 is frf.Z95 and result.Z95 is frf.Z95
