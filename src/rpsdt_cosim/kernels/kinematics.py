"""Forward kinematics of a serial chain of revolute joints over many configurations, one compiled loop.

The chain comes as arrays (:func:`chain_arrays`); the loop forms each row in the order and with the
products of :func:`rpsdt_cosim.transfer.robot.kinematics_batch._fk_columns` (placements added only where
non-zero, signed-permutation placements as copies, the first joint's rotation without products when it
turns the base frame), so both give the same bits. cos and sin come from numpy, for the same reason.
Scalar loops only: numba compiles slice assignments and tuple indexing into far more code (this kernel
took 10 s to compile with them, 2 s without; the first run on a machine pays it).
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit

# Per joint: axis (-1 for the TCP), whether the placement rotation is the identity, how each of its
# columns is formed (0 sum of products, 1 a copy, -1 a negated copy) and from which column when copied.
ChainArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def chain_arrays(chain: list[tuple[int, float, np.ndarray, np.ndarray | None]]) -> ChainArrays:
    """``serial_chain``'s list as arrays: axes (J,), translations (J, 3), rotations (J, 3, 3), has-rotation
    (J,), column modes (J, 3) and copied-column indices (J, 3)."""
    n = len(chain)
    axes = np.array([link[0] for link in chain], dtype=np.int64)
    trans = np.array([np.asarray(link[2], dtype=float) for link in chain]).reshape(n, 3)
    rots = np.zeros((n, 3, 3))
    has_rot = np.zeros(n, dtype=np.int64)
    mode = np.zeros((n, 3), dtype=np.int64)
    source = np.zeros((n, 3), dtype=np.int64)
    for i, (_axis, _sign, _t, R) in enumerate(chain):
        if R is None:
            continue
        has_rot[i], rots[i] = 1, R
        for b in range(3):
            nonzero = [a for a in range(3) if R[a, b] != 0.0]
            if len(nonzero) == 1 and abs(R[nonzero[0], b]) == 1.0:
                mode[i, b] = 1 if R[nonzero[0], b] > 0.0 else -1
                source[i, b] = nonzero[0]
    return axes, trans, rots, has_rot, mode, source


@njit
def fk_columns(cos_q: np.ndarray, sin_q: np.ndarray, axes: np.ndarray, trans: np.ndarray, rots: np.ndarray,
               has_rot: np.ndarray, mode: np.ndarray, source: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation columns (3, 3, m) (column, component, row) and TCP positions (3, m) from ``cos_q``, ``sin_q``
    (n, m) (sin already signed by the joint axis)."""
    m = cos_q.shape[1]
    n_links = axes.shape[0]
    cols_out = np.empty((3, 3, m))
    p_out = np.empty((3, m))
    first_base = (axes[0] >= 0 and has_rot[0] == 0 and trans[0, 0] == 0.0 and trans[0, 1] == 0.0
                  and trans[0, 2] == 0.0)
    cols = np.zeros((3, 3))
    new = np.zeros((3, 3))
    for r in range(m):
        for b in range(3):
            for comp in range(3):
                cols[b, comp] = 0.0
        if first_base:
            a0 = axes[0]
            j, k = (a0 + 1) % 3, (a0 + 2) % 3  # the two columns the turn mixes: (1, 2), (2, 0), (0, 1)
            cols[a0, a0] = 1.0
            cols[j, j] = cos_q[0, r]
            cols[k, k] = cos_q[0, r]
            cols[j, k] = sin_q[0, r]
            cols[k, j] = -sin_q[0, r]
            start = 1
        else:
            cols[0, 0] = 1.0
            cols[1, 1] = 1.0
            cols[2, 2] = 1.0
            start = 0
        p0 = 0.0
        p1 = 0.0
        p2 = 0.0
        for i in range(start, n_links):
            for a in range(3):
                ta = trans[i, a]
                if ta != 0.0:
                    p0 += cols[a, 0] * ta
                    p1 += cols[a, 1] * ta
                    p2 += cols[a, 2] * ta
            if has_rot[i] == 1:
                for b in range(3):
                    if mode[i, b] == 1:
                        for comp in range(3):
                            new[b, comp] = cols[source[i, b], comp]
                    elif mode[i, b] == -1:
                        for comp in range(3):
                            new[b, comp] = -cols[source[i, b], comp]
                    else:
                        for comp in range(3):
                            acc = 0.0
                            for a in range(3):
                                if rots[i, a, b] != 0.0:
                                    acc += cols[a, comp] * rots[i, a, b]
                            new[b, comp] = acc
                for b in range(3):
                    for comp in range(3):
                        cols[b, comp] = new[b, comp]
            ax = axes[i]
            if ax < 0:
                break
            c, s = cos_q[i, r], sin_q[i, r]
            j, k = (ax + 1) % 3, (ax + 2) % 3
            for comp in range(3):
                cj, ck = cols[j, comp], cols[k, comp]
                cols[j, comp] = c * cj + s * ck
                cols[k, comp] = c * ck - s * cj
        for b in range(3):
            for comp in range(3):
                cols_out[b, comp, r] = cols[b, comp]
        p_out[0, r] = p0
        p_out[1, r] = p1
        p_out[2, r] = p2
    return cols_out, p_out
