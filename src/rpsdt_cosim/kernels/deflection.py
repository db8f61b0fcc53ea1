"""The Newton step of the deflection's secant solver: the causal recurrence row after row."""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def causal_rows(residual: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """``d`` (m, 6) with ``d[0] = r[0]`` and ``d[k + 1] = r[k + 1] + gain @ d[k]``, row by row."""
    m, n = residual.shape
    d: np.ndarray = residual.copy()
    for k in range(1, m):
        for i in range(n):
            acc = d[k, i]
            for j in range(n):
                acc += gain[i, j] * d[k - 1, j]
            d[k, i] = acc
    return d
