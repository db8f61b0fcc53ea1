"""The broad phase of :class:`rpsdt_cosim.geometry.batch.BatchOverlaps`: sphere-against-box culling, and the
separating-plane proofs that spare fcl a cylinder that only nears a polytope."""

from __future__ import annotations

import math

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


@njit
def cylinder_convex_apart(centre: np.ndarray, axis: np.ndarray, cyl_radius: np.ndarray, half_length: np.ndarray,
                          ci: np.ndarray, normals: np.ndarray, offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(K,) True where a separating plane proves cylinder k apart from polytope ``ci[k]``, as
    :func:`rpsdt_cosim.geometry.closed_forms.cylinder_apart` (its three tests, on the stacked tables)."""
    n = centre.shape[0]
    n_f, n_v = normals.shape[1], vertices.shape[1]
    out = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        p = ci[k]
        c0, c1, c2 = centre[k, 0], centre[k, 1], centre[k, 2]
        a0, a1, a2 = axis[k, 0], axis[k, 1], axis[k, 2]
        r, h = cyl_radius[k], half_length[k]
        apart = False
        for f in range(n_f):  # a face plane of the polytope beyond the cylinder's lowest point
            nf0, nf1, nf2 = normals[p, f, 0], normals[p, f, 1], normals[p, f, 2]
            c_n = nf0 * c0 + nf1 * c1 + nf2 * c2
            a_n = nf0 * a0 + nf1 * a1 + nf2 * a2
            lowest = c_n - h * abs(a_n) - r * math.sqrt(max(1.0 - a_n ** 2, 0.0))
            if lowest > offsets[p, f]:
                apart = True
                break
        if not apart:  # a cap plane, or the direction across the axis toward the polytope's centroid
            lo, hi = math.inf, -math.inf
            m0 = m1 = m2 = 0.0
            for v in range(n_v):
                r0, r1, r2 = vertices[p, v, 0] - c0, vertices[p, v, 1] - c1, vertices[p, v, 2] - c2
                along = r0 * a0 + r1 * a1 + r2 * a2
                lo, hi = min(lo, along), max(hi, along)
                m0, m1, m2 = m0 + r0, m1 + r1, m2 + r2
            if lo > h or hi < -h:
                apart = True
            else:
                m0, m1, m2 = m0 / n_v, m1 / n_v, m2 / n_v
                d = m0 * a0 + m1 * a1 + m2 * a2
                t0, t1, t2 = m0 - d * a0, m1 - d * a1, m2 - d * a2
                norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
                if norm > 0.0:
                    low = math.inf
                    for v in range(n_v):
                        r0, r1, r2 = vertices[p, v, 0] - c0, vertices[p, v, 1] - c1, vertices[p, v, 2] - c2
                        low = min(low, r0 * t0 + r1 * t1 + r2 * t2)
                    apart = low > r * norm
        out[k] = apart
    return out
