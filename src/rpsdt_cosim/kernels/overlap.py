"""The broad phase of :class:`rpsdt_cosim.geometry.batch.BatchOverlaps`: sphere-against-box culling, and the
separating-plane proofs that spare fcl a cylinder that only nears a polytope."""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def dot3(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> float:
    """A 3-vector dot product summed as numpy's ``einsum`` sums a length-3 reduction, ``(p0 + p2) + p1``,
    so the kernels give its bits (where numpy went through BLAS, whose fused multiply-adds cannot be
    repeated here, only a comparison depends on the result)."""
    return (a0 * b0 + a2 * b2) + a1 * b1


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
            bx = box_axes[j]
            e0 = max(abs(r0 * bx[0, 0] + r1 * bx[1, 0] + r2_ * bx[2, 0]) - box_half[j, 0], 0.0)
            e1 = max(abs(r0 * bx[0, 1] + r1 * bx[1, 1] + r2_ * bx[2, 1]) - box_half[j, 1], 0.0)
            e2 = max(abs(r0 * bx[0, 2] + r1 * bx[1, 2] + r2_ * bx[2, 2]) - box_half[j, 2], 0.0)
            if dot3(e0, e1, e2, e0, e1, e2) <= r2:
                fa_out[k] = f
                jb_out[k] = j
                k += 1
    return fa_out[:k], jb_out[:k]


@njit
def cylinder_apart_one(c0: float, c1: float, c2: float, a0: float, a1: float, a2: float, r: float, h: float, p: int,
                       normals: np.ndarray, offsets: np.ndarray, vertices: np.ndarray) -> bool:
    """Whether a separating plane proves the cylinder (centre ``c``, unit axis ``a``, radius, half-length)
    apart from polytope ``p``: :func:`cylinder_convex_apart` for one cylinder."""
    n_f, n_v = normals.shape[1], vertices.shape[1]
    for f in range(n_f):  # a face plane of the polytope beyond the cylinder's lowest point
        nf0, nf1, nf2 = normals[p, f, 0], normals[p, f, 1], normals[p, f, 2]
        c_n = dot3(nf0, nf1, nf2, c0, c1, c2)
        a_n = dot3(nf0, nf1, nf2, a0, a1, a2)
        lowest = c_n - h * abs(a_n) - r * math.sqrt(max(1.0 - a_n ** 2, 0.0))
        if lowest > offsets[p, f]:
            return True
    # a cap plane, or the direction across the axis toward the polytope's centroid
    lo, hi = math.inf, -math.inf
    m0 = m1 = m2 = 0.0
    for v in range(n_v):
        r0, r1, r2 = vertices[p, v, 0] - c0, vertices[p, v, 1] - c1, vertices[p, v, 2] - c2
        along = dot3(r0, r1, r2, a0, a1, a2)
        lo, hi = min(lo, along), max(hi, along)
        m0, m1, m2 = m0 + r0, m1 + r1, m2 + r2
    if lo > h or hi < -h:
        return True
    m0, m1, m2 = m0 / n_v, m1 / n_v, m2 / n_v
    d = dot3(m0, m1, m2, a0, a1, a2)
    t0, t1, t2 = m0 - d * a0, m1 - d * a1, m2 - d * a2
    norm = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if not norm > 0.0:
        return False
    low = math.inf
    for v in range(n_v):
        r0, r1, r2 = vertices[p, v, 0] - c0, vertices[p, v, 1] - c1, vertices[p, v, 2] - c2
        low = min(low, dot3(r0, r1, r2, t0, t1, t2))
    return bool(low > r * norm)


@njit
def cylinder_convex_apart(centre: np.ndarray, axis: np.ndarray, cyl_radius: np.ndarray, half_length: np.ndarray,
                          ci: np.ndarray, normals: np.ndarray, offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(K,) True where a separating plane proves cylinder k apart from polytope ``ci[k]``, as
    :func:`rpsdt_cosim.geometry.closed_forms.cylinder_apart` (its three tests, on the stacked tables)."""
    n = centre.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        out[k] = cylinder_apart_one(centre[k, 0], centre[k, 1], centre[k, 2], axis[k, 0], axis[k, 1], axis[k, 2],
                                    cyl_radius[k], half_length[k], ci[k], normals, offsets, vertices)
    return out


@njit
def sphere_convex_one(c0: float, c1: float, c2: float, r: float, p: int, normals: np.ndarray, offsets: np.ndarray,
                      faces: np.ndarray, out_dir: np.ndarray, out_lim: np.ndarray, p0: np.ndarray, d: np.ndarray,
                      dd: np.ndarray, overlaps_only: bool, s: np.ndarray, out: np.ndarray) -> None:
    """One sphere (centre ``c``, radius ``r``) against polytope ``p`` of the tables: ``out`` = (signed distance,
    normal (3), point_a (3), point_b (3)); ``s`` (F,) is scratch. See :func:`sphere_convex_at`."""
    n_f, n_q, n_e = normals.shape[1], faces.shape[2], p0.shape[1]
    best = 0
    for f in range(n_f):
        s[f] = dot3(normals[p, f, 0], normals[p, f, 1], normals[p, f, 2], c0, c1, c2) - offsets[p, f]
        if s[f] > s[best]:
            best = f
    s_max = s[best]
    nb0, nb1, nb2 = normals[p, best, 0], normals[p, best, 1], normals[p, best, 2]
    n0, n1, n2 = -nb0, -nb1, -nb2
    q0, q1, q2 = c0 - s_max * nb0, c1 - s_max * nb1, c2 - s_max * nb2
    dist_signed = s_max - r
    search = (s_max > 0.0 and s_max < r) if overlaps_only else s_max > 0.0
    if search:  # outside the nearest plane: over its polygon, its projection is the closest point
        for qi in range(n_q):
            v = faces[p, best, qi]
            o = out_dir[p, best, qi]
            if dot3(q0 - v[0], q1 - v[1], q2 - v[2], o[0], o[1], o[2]) > 0.0:
                break
        else:
            search = False
    if search:
        face_best, fb = math.inf, 0
        for f in range(n_f):
            inside = True
            for qi in range(n_q):
                o = out_dir[p, f, qi]
                if not o[0] * c0 + o[1] * c1 + o[2] * c2 <= out_lim[p, f, qi]:
                    inside = False
                    break
            fd = abs(s[f]) if inside else math.inf
            if fd < face_best:
                face_best, fb = fd, f
        edge_best, e0, e1, e2 = math.inf, 0.0, 0.0, 0.0
        for e in range(n_e):
            u = dot3(c0 - p0[p, e, 0], c1 - p0[p, e, 1], c2 - p0[p, e, 2], d[p, e, 0], d[p, e, 1],
                     d[p, e, 2]) / dd[p, e]
            u = min(max(u, 0.0), 1.0)
            x0, x1, x2 = p0[p, e, 0] + u * d[p, e, 0], p0[p, e, 1] + u * d[p, e, 1], p0[p, e, 2] + u * d[p, e, 2]
            g0, g1, g2 = x0 - c0, x1 - c1, x2 - c2
            d2 = dot3(g0, g1, g2, g0, g1, g2)
            if d2 < edge_best:
                edge_best, e0, e1, e2 = d2, x0, x1, x2
        edge_dist = math.sqrt(edge_best)
        if face_best <= edge_dist:
            sf = s[fb]
            q0, q1, q2 = c0 - sf * normals[p, fb, 0], c1 - sf * normals[p, fb, 1], c2 - sf * normals[p, fb, 2]
            dist = face_best
        else:
            q0, q1, q2 = e0, e1, e2
            dist = edge_dist
        n0, n1, n2 = (q0 - c0) / dist, (q1 - c1) / dist, (q2 - c2) / dist
        dist_signed = dist - r
    out[0] = dist_signed
    out[1], out[2], out[3] = n0, n1, n2
    out[4], out[5], out[6] = c0 + r * n0, c1 + r * n1, c2 + r * n2
    out[7], out[8], out[9] = q0, q1, q2


@njit
def sphere_convex_at(centre: np.ndarray, radius: np.ndarray, ci: np.ndarray, normals: np.ndarray,
                     offsets: np.ndarray, faces: np.ndarray, out_dir: np.ndarray, out_lim: np.ndarray, p0: np.ndarray,
                     d: np.ndarray, dd: np.ndarray, overlaps_only: bool
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`rpsdt_cosim.geometry.closed_forms.sphere_convex_at` sphere by sphere: signed distance, normal
    (sphere -> polytope) and witness points of sphere k against polytope ``ci[k]`` of the tables.

    ``faces`` and ``out_dir`` are (P, F, Q, 3), the others as :class:`ConvexTables` holds them per polytope.
    Inside or over the nearest face plane's polygon the nearest face answers; otherwise the exact closest
    point over every face polygon and edge (the nearer wins, a face on a tie): :func:`sphere_convex_one`.
    """
    n = centre.shape[0]
    signed = np.empty(n)
    normal = np.empty((n, 3))
    point_a = np.empty((n, 3))
    point_b = np.empty((n, 3))
    s = np.empty(normals.shape[1])
    out = np.empty(10)
    for k in range(n):
        sphere_convex_one(centre[k, 0], centre[k, 1], centre[k, 2], radius[k], ci[k], normals, offsets, faces,
                          out_dir, out_lim, p0, d, dd, overlaps_only, s, out)
        signed[k] = out[0]
        normal[k, 0], normal[k, 1], normal[k, 2] = out[1], out[2], out[3]
        point_a[k, 0], point_a[k, 1], point_a[k, 2] = out[4], out[5], out[6]
        point_b[k, 0], point_b[k, 1], point_b[k, 2] = out[7], out[8], out[9]
    return signed, normal, point_a, point_b


@njit
def gap_bounds(centres: np.ndarray, radius: np.ndarray, box_c: np.ndarray, box_axes: np.ndarray,
               box_half: np.ndarray) -> np.ndarray:
    """(NA, NB) lower bounds of the element distances, every bounding sphere (centres (NA, 3), radii) to every
    bounding box (centres, axes as columns (NB, 3, 3), half edges): ``geometry.parts._gap_bounds`` for all
    body pairs at once. Its einsum sums in an order of its own, so the bounds may differ in the last bit;
    they only cull (which element pairs fcl is asked about, in which order), never set a distance."""
    na, nb = centres.shape[0], box_c.shape[0]
    out = np.empty((na, nb))
    for i in range(na):
        x0, x1, x2 = centres[i, 0], centres[i, 1], centres[i, 2]
        for j in range(nb):
            d0, d1, d2 = x0 - box_c[j, 0], x1 - box_c[j, 1], x2 - box_c[j, 2]
            total = 0.0
            for col in range(3):
                local = d0 * box_axes[j, 0, col] + d1 * box_axes[j, 1, col] + d2 * box_axes[j, 2, col]
                e = max(abs(local) - box_half[j, col], 0.0)
                total += e * e
            out[i, j] = math.sqrt(total) - radius[i]
    return out
