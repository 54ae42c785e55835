"""The controller step's arithmetic against closed forms (counter wrap, limits, angle)."""

import math

import numpy as np
import pytest

from pad_design.controller import SpeedController
from pad_design.controller.float_step import F32
from pad_design.params import preset

P = preset()


@pytest.mark.parametrize("impl", ("numpy", "core"))
def test_a_32_bit_counter_wrap_is_a_small_step(impl):
    """From 2³¹ − 5 to −2³¹ + 5 a 32-bit counter moved +10 counts, not −2³² + 10."""
    ctl = SpeedController.from_params(P, 0.0)
    kw = {}
    if impl == "core":  # the firmware's C step inside the simulator core
        from pad_design.simulation.kernel import controller_step

        kw["impl"] = controller_step
    state = ctl.init_state(1, counts=2**31 - 5)
    ctl.step(state, np.array([-(2**31) + 5]), np.zeros(1, F32), **kw)
    # the integrator saw the speed of +10 counts in one sample (Ki = 0: read it off V_q·0)
    omega_meas = 10 * 2 * math.pi / (ctl.counts_per_rev * ctl.ts_s)
    ctl1 = SpeedController.from_params(P, 1.0)
    state = ctl1.init_state(1, counts=2**31 - 5)
    _, _, v_q = ctl1.step(state, np.array([-(2**31) + 5]), np.zeros(1, F32), **kw)
    assert float(v_q[0]) == pytest.approx(-ctl1.ts_s * omega_meas, rel=1e-5)


def test_the_circle_limit_keeps_the_voltage_vector_inside_the_amplifier_limit():
    for vd in (0.0, 10.0, 30.0, 49.0):
        ctl = SpeedController.from_params(P, 1.0, vd_v=vd)
        assert math.hypot(vd, ctl.vq_limit_v) == pytest.approx(P.drive.voltage_limit_v, rel=1e-6)
    chan = SpeedController.from_params(P.replace(drive={"limit_strategy": "channel"}), 1.0)
    assert chan.vq_limit_v == pytest.approx(P.drive.voltage_limit_v)
