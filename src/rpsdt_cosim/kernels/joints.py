"""Joint-level loops: the backlash play operator over a motion's rows."""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def play_rows(q_motor_rows: np.ndarray, link0: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Link positions (m, n) of the play operator for motor rows (m, n) in order, and the last link row.

    Row by row ``link = min(max(link, q - half), q + half)``, as :meth:`Backlash.apply`'s numpy loop.
    """
    m, n = q_motor_rows.shape
    out = np.empty((m, n))
    link = link0.copy()
    for i in range(m):
        for j in range(n):
            q = q_motor_rows[i, j]
            lo, hi = q - half[j], q + half[j]
            v = link[j]
            if not v >= lo:  # np.maximum: NaN wins
                v = lo if not np.isnan(v) else v
            if not v <= hi:
                v = hi if not np.isnan(v) else v
            link[j] = v
            out[i, j] = v
    return out, link
