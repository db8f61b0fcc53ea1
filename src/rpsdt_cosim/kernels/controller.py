"""The RSI controller's cycles of one motion and its settling time in one compiled loop.

``RsiControllerEmulator._advance`` per cycle and joint, with the demand ``u`` the command issued a dead time
earlier (gain error applied, clamped to the rated speed)::

    dv = v - u;  q += u h + dv c;  v = u + dv a

The settling commands are ``quantise(K / tau_c (q_ref_end - seen(q)))`` from the joints as the encoders
count them. This loop is that recursion itself, operation for operation (Python's ``round`` and
``np.rint`` both round half to even), so it gives the cycle-by-cycle reference's bits; the numpy batch
path (``controller.batch``, the lag's closed form over blocks of cycles) re-associates the sums and
agrees with both to ~1e-16 rad.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def motion_cycles(q0: np.ndarray, v0: np.ndarray, pending: np.ndarray, sent: np.ndarray, target: np.ndarray,
                  n_settle: int, gain: np.ndarray, v_max: np.ndarray, h: float, a: float, c: float,
                  settle_gain: float, quantum: float, resolution: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joints and velocities (N + 1, n) and the issued commands (N, n) of a motion's ``sent`` (K, n)
    commands and ``n_settle`` settling cycles, from joints ``q0``, ``v0`` with the dead time's ``pending``
    (d, n) commands queued (oldest first). ``quantum`` and ``resolution`` 0: no quantisation."""
    d, n = pending.shape[0], q0.shape[0]
    n_motion = sent.shape[0]
    total = n_motion + n_settle
    queue = np.empty((d + total, n))  # every command in the order it is executed
    q = np.empty((total + 1, n))
    v = np.empty((total + 1, n))
    qk = np.empty(n)
    vk = np.empty(n)
    for j in range(n):  # scalar loops only: numba compiles slice assignments into far more code
        for i in range(d):
            queue[i, j] = pending[i, j]
        for i in range(n_motion):
            queue[d + i, j] = sent[i, j]
        qk[j], vk[j] = q0[j], v0[j]
        q[0, j], v[0, j] = q0[j], v0[j]
    for k in range(total):
        if k >= n_motion:  # a settling command from the joints measured now
            for j in range(n):
                seen = np.rint(qk[j] / resolution) * resolution if resolution else qk[j]
                u = settle_gain * (target[j] - seen)
                queue[d + k, j] = np.rint(u / quantum) * quantum if quantum else u
        for j in range(n):
            demand = min(max(gain[j] * queue[k, j], -v_max[j]), v_max[j])
            dv = vk[j] - demand
            qk[j] += demand * h + dv * c
            vk[j] = demand + dv * a
            q[k + 1, j], v[k + 1, j] = qk[j], vk[j]
    issued = np.empty((total, n))
    for k in range(total):
        for j in range(n):
            issued[k, j] = queue[d + k, j]
    return q, v, issued
