"""The broad phase of :class:`rpsdt_cosim.geometry.batch.BatchOverlaps`: sphere-against-box culling."""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def sphere_box_candidates(centres: np.ndarray, na: int, radius: np.ndarray, thin_axes: np.ndarray,
                          thin_c: np.ndarray, slab_reach: np.ndarray, cols: np.ndarray, box_c: np.ndarray,
                          box_axes: np.ndarray, box_half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (flat sphere index, box index) pairs whose sphere reaches the box, in (sphere, box) order.

    ``centres`` (m * na, 3) are a's bounding-sphere centres row by row, ``radius`` (na,) their radii; only
    b's boxes ``cols`` (ascending) are tried. A pair passes the slab of the box's thinnest axis
    (``|x . axis - c| <= slab_reach``) and then the exact sphere-box bound (``|excess|^2 <= r^2``) written as
    the numpy reference writes it, so the surviving set is the reference's.
    """
    n_flat, n_cols = centres.shape[0], cols.shape[0]
    fa_out = np.empty(n_flat * n_cols, dtype=np.int64)
    jb_out = np.empty(n_flat * n_cols, dtype=np.int64)
    k = 0
    for f in range(n_flat):
        ia = f % na
        x0, x1, x2 = centres[f, 0], centres[f, 1], centres[f, 2]
        r2 = radius[ia] ** 2
        for c in range(n_cols):
            j = cols[c]
            s = x0 * thin_axes[0, j] + x1 * thin_axes[1, j] + x2 * thin_axes[2, j] - thin_c[j]
            if not abs(s) <= slab_reach[ia, j]:
                continue
            r0, r1, r2_ = x0 - box_c[j, 0], x1 - box_c[j, 1], x2 - box_c[j, 2]
            e2 = 0.0
            for axis in range(3):
                local = r0 * box_axes[j, 0, axis] + r1 * box_axes[j, 1, axis] + r2_ * box_axes[j, 2, axis]
                e = abs(local) - box_half[j, axis]
                if e < 0.0:
                    e = 0.0
                e2 += e * e
            if e2 <= r2:
                fa_out[k] = f
                jb_out[k] = j
                k += 1
    return fa_out[:k], jb_out[:k]
