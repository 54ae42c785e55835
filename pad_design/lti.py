"""A few linear-system operations, in numpy (used by the plant and the loop).

Written here rather than taken from python-control because they run inside the
tuner's inner loops over hundreds of frequencies and grid speeds, where building
``control`` systems costs more than the arithmetic, and because python-control
imports matplotlib (kept off the fast path). ``tests/test_plant.py`` checks the
results against python-control.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ss_frequency_response", "tf2ss"]


def ss_frequency_response(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    d: float,
    w_rad_s: np.ndarray,
    ts_s: float | None = None,
) -> np.ndarray:
    """SISO frequency response ``c (xI − a)⁻¹ b + d`` with numpy, vectorised over ``w``.

    ``x = exp(jωT_s)`` for a discrete system (``ts_s`` given), ``x = jω`` otherwise.
    """
    w = np.asarray(w_rad_s, dtype=float)
    x = np.exp(1j * w * ts_s) if ts_s is not None else 1j * w
    n = a.shape[0]
    b, c = np.asarray(b, float).reshape(n), np.asarray(c, float).reshape(n)
    lam, vec = np.linalg.eig(a)
    if np.linalg.cond(vec) < 1e8:  # modal form: Σ r_i / (x − λ_i)
        residues = (c @ vec) * np.linalg.solve(vec, b)
        return (residues[None, :] / (x[:, None] - lam[None, :])).sum(axis=1) + d
    m = x[:, None, None] * np.eye(n) - a[None, :, :]
    rhs = np.broadcast_to(b.reshape(n, 1), (w.size, n, 1))
    return np.linalg.solve(m, rhs)[:, :, 0] @ c + d


def tf2ss(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Controllable canonical form of a proper SISO (num, den), den monic."""
    n = den.size - 1
    num = np.concatenate([np.zeros(den.size - num.size), num])
    d = num[0]
    r = num[1:] - d * den[1:]
    a = np.zeros((n, n))
    if n:
        a[0, :] = -den[1:]
        a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    if n:
        b[0, 0] = 1.0
    return a, b, r.reshape(1, n), float(d)
