"""The simulator's array layout: indices of the kernel's constants, per-member values,
summaries, counts and per-period records, the model kinds, and the angle wrap.

Shared by the compiled kernel (:mod:`pad_design.simulation.kernel`), the model that fills
the arrays (:mod:`pad_design.simulation.model`) and the integrator that reads them
(:mod:`pad_design.simulation.integrate`), so that none of them imports another for a number.
"""

from __future__ import annotations

import math

import numpy as np

# ---- indices into p (constants) ----
P_K, P_RHO, P_M_T, P_K_X, P_K_Y, P_D_X, P_D_Y, P_N = 0, 1, 2, 3, 4, 5, 6, 7
P_OMEGA_S, P_ENABLED, P_D_MEAN = 8, 9, 10
P_TE_AMP, P_TE_PHASE = 11, 12  # the gearing's transmission error ε, φ_ε (electric rad)
P_COUNT = 13
# ---- indices into pm (per member) ----
M_J_SHAFT, M_TORQUE, M_LEVER_MASS, M_LEVER_LENGTH, M_LEVER_ZERO, M_USER = 0, 1, 2, 3, 4, 5
#: the shaft's viscous and Coulomb losses (per member, so that a fit varies them in one batch)
M_B_VISC, M_T_COUL = 6, 7
M_COUNT = 8
#: model kinds: the switching PAD model, and the engaged model that never separates
KIND_FLEX, KIND_RIGID = 0, 1
#: rows of ``summary`` (float, per member, whole run)
S_MIN_FN, S_REL_ANGLE, S_LAST_E, S_THETA_SLIP, S_FREE_TIME = 0, 1, 2, 3, 4
S_COUNT = 5
#: rows of ``counts`` (int, per member, whole run)
C_NET_TEETH, C_ALL_TEETH, C_LOSSES = 0, 1, 2
C_COUNT = 3
#: rows of ``rec`` (float, per member, the last period)
R_FN_MIN, R_FN_MEAN, R_REL_ANGLE, R_RADIUS = 0, 1, 2, 3
R_COUNT = 4
#: rows of the per-member scratch ``work[b]``
W_ROWS = 8

# ---- the whole-trajectory loop (kernel.run_periods_*) ----
#: drive kinds: vector control (and its V_q-imposed variant), open-loop sine, given voltages
DRIVE_VECTOR, DRIVE_OPEN, DRIVE_VOLTAGE = 0, 1, 2
#: indices into the drive constants ``dc`` (float64)
D_K, D_CPR_OVER_2PI, D_V_LIMIT, D_VQ_LIMIT, D_TWO_PI_TS, D_USE_VD, D_USE_VQ = range(7)
D_COUNT = 7
#: rows of the controller's integer state ``cstate`` (int64, per member)
CS_LAST, CS_POSITION, CS_OFFSET, CS_ZERO, CS_DIRECTION = range(5)
CS_COUNT = 5
#: rows of the output queue ``queue[row, slot, member]`` (the controller's delay)
Q_V_X, Q_V_Y, Q_ANGLE, Q_LIMIT, Q_V_Q = range(5)
Q_COUNT = 5
#: rows of ``envelope`` (float, per member): Δα min and max, the open-loop phase ψ
E_DA_MIN, E_DA_MAX, E_PSI = range(3)
E_COUNT = 3


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wrap angles to (−π, π]."""
    return math.pi - np.mod(math.pi - x, 2.0 * math.pi)
