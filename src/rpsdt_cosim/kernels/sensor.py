"""The F/T sensor's stream of one motion digitised in one compiled pass (``FtSensor.sample_path``).

Per sample and channel, as the numpy path forms it: ``(true + bias) + noise * std``, clipped at full
scale (a channel at full scale flags its sample), ``round(x / lsb) * lsb - tare offset``, rounding half
to even as ``np.round`` does. The same elementwise operations in the same order, so the same bits; one pass
instead of a dozen (m * per_row, 6) temporaries, each large enough that allocating it costs page faults.
The normal draws stay numpy's (the generator's stream is the sensor's memory).
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def digitised_stream(true: np.ndarray, per_row: int, noise: np.ndarray, bias: np.ndarray, std: np.ndarray,
                     full_scale: np.ndarray, lsb: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """Samples (m * per_row, 6) of the true rows ``true`` (m, 6) held ``per_row`` samples each, with the
    standard normal draws ``noise`` (m * per_row, 6); the number of samples with a channel at full scale
    and whether the last one had."""
    n = noise.shape[0]
    out = np.empty((n, 6))
    n_saturated, last = 0, False
    for k in range(n):
        row = k // per_row
        saturated = False
        for c in range(6):
            x = (true[row, c] + bias[c]) + noise[k, c] * std[c]
            r = full_scale[c]
            if not abs(x) < r:
                x = min(max(x, -r), r)
                saturated = saturated or abs(x) >= r
            out[k, c] = np.rint(x / lsb[c]) * lsb[c] - offset[c]
        if saturated:
            n_saturated += 1
        last = saturated
    return out, n_saturated, last
