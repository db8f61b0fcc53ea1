"""The AAR's deflected motion solved row by row in one compiled call: the probe (A, on one robot) against
the drogue (B, on the other).

Each cycle of a motion is deflected by the contact wrench of the cycle before (``LabImperfections.
specimen_batches``); the pass solver of ``transfer.emulated_monitors`` iterates over the whole motion
until the wrenches agree to 1e-9 N. Here the rows go in order, each with the wrench of the row before,
so one sweep is the fixed point itself. Per row, as the numpy paths do it:

1. each robot's compliance deflection ``K^-1 J^T W`` of the previous row's wrench (the wrench on B in B's
   frame; for the robot carrying A its reaction moved to A's origin by the motion's target ``T_A_B``),
   added to the link positions behind the backlash (which the caller applies first);
2. both calibrated chains' FK (:func:`.deflected_ball._fk_row`) with their true bases, tool errors and
   touch-off offsets: the lab poses of probe and drogue, and ``T_drogue_probe``;
3. the overlap geometry of ``geometry.batch.BatchOverlaps.overlaps_stacked`` for that row
   (:func:`_row_overlaps`): the deepest element pair per body pair, the first candidate winning a tie;
4. the stick/slip friction and latch-roller law of ``ProbeDrogueContact.evaluate_path``
   (:func:`_row_contact`): the wrench on the drogue and the penetration.

A row whose geometry needs fcl (a shaft cylinder no separating plane proves apart from a polytope, or an
element pair without a closed form) stops the sweep: the kernel returns its index and the caller falls
back to the passes. Rounding differs from the numpy paths where those go through BLAS (the matrix
products of the placements, the Jacobian and the wrench transforms): poses agree to ~1e-16 m.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.contact_forms import cylinder_sphere_one, sphere_cylinder_one, sphere_sphere_one
from rpsdt_cosim.kernels.deflected_ball import _fk_row
from rpsdt_cosim.kernels.friction import spring_on_cone
from rpsdt_cosim.kernels.overlap import cylinder_apart_one, dot3, sphere_convex_one

#: Element kinds, as ``geometry.batch`` numbers them.
SPHERE, CYLINDER, CONVEX = 0, 1, 2


Arrays = tuple[np.ndarray, ...]
#: Element kinds, as ``geometry.batch`` numbers them.
SPHERE, CYLINDER, CONVEX = 0, 1, 2


@njit
def _external(w: np.ndarray, carries_a: bool, rel_R: np.ndarray, rel_t: np.ndarray, R_tcp: np.ndarray,
              out: np.ndarray) -> None:
    """``LabImperfections.external_wrench_rows`` for one row: the wrench ``w`` on B (B's frame) as the load
    on this robot's specimen, in its base axes about its TCP."""
    f0, f1, f2, m0, m1, m2 = w[0], w[1], w[2], w[3], w[4], w[5]
    if carries_a:  # the reaction, moved from B's origin to A's (rel = T_A_B)
        g0 = rel_R[0, 0] * f0 + rel_R[0, 1] * f1 + rel_R[0, 2] * f2
        g1 = rel_R[1, 0] * f0 + rel_R[1, 1] * f1 + rel_R[1, 2] * f2
        g2 = rel_R[2, 0] * f0 + rel_R[2, 1] * f1 + rel_R[2, 2] * f2
        h0 = rel_R[0, 0] * m0 + rel_R[0, 1] * m1 + rel_R[0, 2] * m2 + (rel_t[1] * g2 - rel_t[2] * g1)
        h1 = rel_R[1, 0] * m0 + rel_R[1, 1] * m1 + rel_R[1, 2] * m2 + (rel_t[2] * g0 - rel_t[0] * g2)
        h2 = rel_R[2, 0] * m0 + rel_R[2, 1] * m1 + rel_R[2, 2] * m2 + (rel_t[0] * g1 - rel_t[1] * g0)
        f0, f1, f2, m0, m1, m2 = -g0, -g1, -g2, -h0, -h1, -h2
    for i in range(3):
        out[i] = R_tcp[i, 0] * f0 + R_tcp[i, 1] * f1 + R_tcp[i, 2] * f2
        out[3 + i] = R_tcp[i, 0] * m0 + R_tcp[i, 1] * m1 + R_tcp[i, 2] * m2


@njit
def _robot_row(q_link: np.ndarray, ext: np.ndarray, jac: np.ndarray, stiffness: np.ndarray, signs: np.ndarray,
               axes: np.ndarray, trans: np.ndarray, rots: np.ndarray, has_rot: np.ndarray, frames: np.ndarray,
               q: np.ndarray, R_tcp: np.ndarray, p_tcp: np.ndarray, tmp: np.ndarray, p_mid: np.ndarray,
               R_out: np.ndarray, p_out: np.ndarray) -> None:
    """One robot's specimen pose in the lab (``R_out``, ``p_out``) at link positions ``q_link`` deflected by the
    load ``ext`` (base axes): compliance (Jacobian and stiffness), the true chain (axis signs, axes,
    translations, rotations, has-rotation), base, tool error and touch-off offset (``frames`` as
    ``fused_ball._frames`` lays them out). Arrays, not the robot's tuple: numba compiles a tuple handed on
    to a callee into far more code."""
    for j in range(q.shape[0]):
        tau = 0.0
        for i in range(6):
            tau += ext[i] * jac[i, j]
        q[j] = q_link[j] + tau / stiffness[j]
    _fk_row(q, signs, axes, trans, rots, has_rot, R_tcp, p_tcp, tmp)
    f = frames  # base (f[0]) and tool error (f[1]) as homogeneous matrices, indexed: no views to compile
    for i in range(3):  # R_base @ T_tcp, then @ T_tool, then the touch-off offset
        p_mid[i] = f[0, i, 0] * p_tcp[0] + f[0, i, 1] * p_tcp[1] + f[0, i, 2] * p_tcp[2] + f[0, i, 3]
        for c in range(3):
            tmp[i, c] = f[0, i, 0] * R_tcp[0, c] + f[0, i, 1] * R_tcp[1, c] + f[0, i, 2] * R_tcp[2, c]
    for i in range(3):
        p_out[i] = (tmp[i, 0] * f[1, 0, 3] + tmp[i, 1] * f[1, 1, 3] + tmp[i, 2] * f[1, 2, 3] + p_mid[i]) - f[3, 3, i]
        for c in range(3):
            R_out[i, c] = tmp[i, 0] * f[1, 0, c] + tmp[i, 1] * f[1, 1, c] + tmp[i, 2] * f[1, 2, c]


@njit
def _culled(x: np.ndarray, ia: int, j: int, thin_axes: np.ndarray, thin_c: np.ndarray, slab_reach: np.ndarray,
            box_c: np.ndarray, box_axes: np.ndarray, box_half: np.ndarray, r2: float) -> bool:
    """Whether a's bounding sphere ``ia`` (centre ``x`` in b, radius squared ``r2``) cannot reach b's box
    ``j``: the two tests of :func:`.overlap.sphere_box_candidates` (slab of the thinnest axis, then the
    sphere-box bound), in its arithmetic."""
    s = x[0] * thin_axes[0, j] + x[1] * thin_axes[1, j] + x[2] * thin_axes[2, j] - thin_c[j]
    if not abs(s) <= slab_reach[ia, j]:
        return True
    r0, r1, r2_ = x[0] - box_c[j, 0], x[1] - box_c[j, 1], x[2] - box_c[j, 2]
    e0 = max(abs(r0 * box_axes[j, 0, 0] + r1 * box_axes[j, 1, 0] + r2_ * box_axes[j, 2, 0]) - box_half[j, 0], 0.0)
    e1 = max(abs(r0 * box_axes[j, 0, 1] + r1 * box_axes[j, 1, 1] + r2_ * box_axes[j, 2, 1]) - box_half[j, 1], 0.0)
    e2 = max(abs(r0 * box_axes[j, 0, 2] + r1 * box_axes[j, 1, 2] + r2_ * box_axes[j, 2, 2]) - box_half[j, 2], 0.0)
    return not dot3(e0, e1, e2, e0, e1, e2) <= r2


@njit
def _pair(ka: int, kb: int, ra: float, ha: float, j: int, centre: np.ndarray, axis: np.ndarray, pos_b: np.ndarray,
          axis_b: np.ndarray, radius_b: np.ndarray, half_b: np.ndarray, out: np.ndarray) -> bool:
    """The closed form of a's element (kind ``ka``, radius ``ra``, half-length ``ha``; placed at ``centre`` along
    ``axis``) and b's element ``j`` into ``out`` for the pairs without a polytope (the row loop takes those):
    the tip on the seat or a roller, the shaft on a roller; False if the pair has none (fcl: the caller stops)."""
    if ka == SPHERE and kb == CYLINDER:
        sphere_cylinder_one(centre, ra, pos_b[j], axis_b[j], radius_b[j], half_b[j], out)
    elif ka == SPHERE and kb == SPHERE:
        sphere_sphere_one(centre, ra, pos_b[j], radius_b[j], out)
    elif ka == CYLINDER and kb == SPHERE:  # a shaft past a latch roller
        cylinder_sphere_one(centre, axis, ra, ha, pos_b[j], radius_b[j], out)
    else:
        return False
    return True


@njit
def _near_boxes(R: np.ndarray, t: np.ndarray, hull: np.ndarray, thin_axes: np.ndarray, thin_c: np.ndarray,
                thin_half: np.ndarray, near: np.ndarray) -> int:
    """b's boxes (ascending, into ``near``; their count returned) whose slab a sphere around all of a's
    bounding spheres reaches: ``hull`` = (centre in a's frame (3), radius, margin). A box it misses no
    element sphere reaches (``|x . n - c| <= |X . n - c| + |x - X|`` and ``|x - X| + r <= radius``; the
    margin, 1e-9 m, dwarfs the rounding), so only these go through the reference's tests."""
    x0 = R[0, 0] * hull[0] + R[0, 1] * hull[1] + R[0, 2] * hull[2] + t[0]
    x1 = R[1, 0] * hull[0] + R[1, 1] * hull[1] + R[1, 2] * hull[2] + t[1]
    x2 = R[2, 0] * hull[0] + R[2, 1] * hull[1] + R[2, 2] * hull[2] + t[2]
    reach = hull[3] + hull[4]
    n = 0
    for j in range(thin_c.shape[0]):
        if abs(x0 * thin_axes[0, j] + x1 * thin_axes[1, j] + x2 * thin_axes[2, j] - thin_c[j]) <= thin_half[j] + reach:
            near[n] = j
            n += 1
    return n


@njit
def _row_overlaps(R: np.ndarray, t: np.ndarray, ga: Arrays, gb: Arrays, tab: Arrays, n_b_bodies: int,
                  best: np.ndarray, hit: np.ndarray, out: np.ndarray) -> bool:
    """``BatchOverlaps.overlaps_stacked`` for one row ``T_b_a`` = (R, t): per body pair ``best[p]`` = the
    deepest overlapping element pair's (signed distance, normal, point_a, point_b), ``hit[p]``; False if
    the row needs fcl. Candidates go in the reference's order (a's elements, then b's boxes that
    :func:`_near_boxes` keeps), and a later one replaces the pair's best only if strictly deeper: the
    first wins a tie."""
    kind_a, body_a, sphere_c, pos_a, axis_a = ga[0], ga[1], ga[2], ga[3], ga[4]
    kind_b, body_b, ci, thin_axes, thin_c, slab_reach = gb[0], gb[1], gb[2], gb[3], gb[4], gb[5]
    box_c, box_axes, box_half, pos_b, axis_b, radius_b, half_b = gb[6], gb[7], gb[8], gb[9], gb[10], gb[11], gb[12]
    far2 = gb[14]
    normals, offsets, faces, out_dir, out_lim, p0, d, dd, vertices = (tab[0], tab[1], tab[2], tab[3], tab[4], tab[5],
                                                                      tab[6], tab[7], tab[8])
    for p in range(hit.shape[0]):
        hit[p] = False
    near = np.empty(body_b.shape[0], dtype=np.int64)
    n_near = _near_boxes(R, t, ga[8], thin_axes, thin_c, gb[13], near)
    if n_near == 0:
        return True
    x, centre, axis = np.empty(3), np.empty(3), np.empty(3)
    s = np.empty(normals.shape[1])
    for ia in range(kind_a.shape[0]):
        ka, ra, ha, r2 = kind_a[ia], ga[5][ia], ga[6][ia], ga[7][ia] ** 2
        for i in range(3):  # a's bounding sphere, its element origin and axis, in b
            x[i] = R[i, 0] * sphere_c[ia, 0] + R[i, 1] * sphere_c[ia, 1] + R[i, 2] * sphere_c[ia, 2] + t[i]
            centre[i] = R[i, 0] * pos_a[ia, 0] + R[i, 1] * pos_a[ia, 1] + R[i, 2] * pos_a[ia, 2] + t[i]
            axis[i] = dot3(R[i, 0], R[i, 1], R[i, 2], axis_a[ia, 0], axis_a[ia, 1], axis_a[ia, 2])
        for jj in range(n_near):
            j = near[jj]
            r0, r1, r2_ = x[0] - box_c[j, 0], x[1] - box_c[j, 1], x[2] - box_c[j, 2]
            # first a cheaper bound that only drops pairs the reference's box test would: a centre farther
            # from the box's centre than sqrt(far2) = sphere radius + half diagonal + 1e-9 m
            if r0 * r0 + r1 * r1 + r2_ * r2_ > far2[ia, j] or _culled(x, ia, j, thin_axes, thin_c, slab_reach, box_c,
                                                                       box_axes, box_half, r2):
                continue
            kb = kind_b[j]
            if ka == SPHERE and kb == CONVEX:  # the common pairs written here: a call per pair costs more
                sphere_convex_one(centre[0], centre[1], centre[2], ra, ci[j], normals, offsets, faces, out_dir,
                                  out_lim, p0, d, dd, True, s, out)
            elif ka == CYLINDER and kb == CONVEX:
                if cylinder_apart_one(centre[0], centre[1], centre[2], axis[0], axis[1], axis[2], ra, ha, ci[j],
                                      normals, offsets, vertices):
                    continue
                return False
            elif not _pair(ka, kb, ra, ha, j, centre, axis, pos_b, axis_b, radius_b, half_b, out):
                return False
            p = body_a[ia] * n_b_bodies + body_b[j]
            if out[0] < 0.0 and (not hit[p] or out[0] < best[p, 0]):
                hit[p] = True
                for i in range(10):
                    best[p, i] = out[i]
    return True


@njit
def _row_contact(R: np.ndarray, t: np.ndarray, hit: np.ndarray, best: np.ndarray, law: np.ndarray, k_t: float,
                 prev: np.ndarray, prev_valid: np.ndarray, wrench: np.ndarray) -> float:
    """``ProbeDrogueContact.evaluate_path`` for one row in contact: the stick/slip recursion of each hit body
    pair from its anchor in ``prev`` (advanced in place), the wrench on the drogue summed into ``wrench``
    in the pairs' order; returns the deepest penetration. ``law`` (P, 2): normal stiffness, friction
    coefficient per pair (the latch rollers': their own stiffness, no friction)."""
    pen = 0.0
    for p in range(hit.shape[0]):
        if not hit[p]:
            prev_valid[p] = False  # a pair not touching in this row loses its anchor
            continue
        depth = -best[p, 0]
        nx, ny, nz = best[p, 1], best[p, 2], best[p, 3]
        cx, cy, cz = 0.5 * (best[p, 4] + best[p, 7]), 0.5 * (best[p, 5] + best[p, 8]), 0.5 * (best[p, 6] + best[p, 9])
        # T_probe_drogue applied to the point, as the reference forms it: R^T c - R^T t.
        qx = (R[0, 0] * cx + R[1, 0] * cy + R[2, 0] * cz) - (R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2])
        qy = (R[0, 1] * cx + R[1, 1] * cy + R[2, 1] * cz) - (R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2])
        qz = (R[0, 2] * cx + R[1, 2] * cy + R[2, 2] * cz) - (R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2])
        f_n = law[p, 0] * depth
        limit = law[p, 1] * f_n
        if prev_valid[p]:
            ax, ay, az, px, py, pz = prev[p, 0], prev[p, 1], prev[p, 2], prev[p, 3], prev[p, 4], prev[p, 5]
        else:  # first touch: the spring starts unstretched
            ax, ay, az, px, py, pz = cx, cy, cz, qx, qy, qz
        sx = R[0, 0] * px + R[0, 1] * py + R[0, 2] * pz + t[0] - ax
        sy = R[1, 0] * px + R[1, 1] * py + R[1, 2] * pz + t[1] - ay
        sz = R[2, 0] * px + R[2, 1] * py + R[2, 2] * pz + t[2] - az
        gx, gy, gz, slipped = spring_on_cone(sx, sy, sz, nx, ny, nz, k_t, limit)
        if slipped:  # re-anchor with the spring on the friction cone
            ax, ay, az, px, py, pz = cx + gx / k_t, cy + gy / k_t, cz + gz / k_t, qx, qy, qz
        prev[p, 0], prev[p, 1], prev[p, 2], prev[p, 3], prev[p, 4], prev[p, 5] = ax, ay, az, px, py, pz
        prev_valid[p] = True
        fx, fy, fz = f_n * nx - gx, f_n * ny - gy, f_n * nz - gz
        wrench[0] += fx
        wrench[1] += fy
        wrench[2] += fz
        wrench[3] += cy * fz - cz * fy
        wrench[4] += cz * fx - cx * fz
        wrench[5] += cx * fy - cy * fx
        pen = max(pen, depth)
    return pen


@njit
def probe_drogue_rows(q_a: np.ndarray, q_b: np.ndarray, w0: np.ndarray, rob_a: Arrays, rob_b: Arrays,
                      rel_R: np.ndarray, rel_t: np.ndarray, ga: Arrays, gb: Arrays, tab: Arrays, n_b_bodies: int,
                      law: np.ndarray, k_t: float, anchors: np.ndarray, valid: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                 np.ndarray, np.ndarray, np.ndarray, int, int]:
    """Lab poses of the probe (m, 3, 3), (m, 3) and the drogue, ``T_drogue_probe`` per row, the wrenches on the
    drogue (m, 6) in its frame, the penetrations (m,), the friction anchors (P, 6) and their valid flags
    (P,) after the last row, the rows in contact, and the rows done (m, or the first row that needs fcl).

    ``q_a``, ``q_b`` (m, n) link positions of the robots carrying probe and drogue, behind their backlash;
    ``w0`` the wrench before the motion; ``rob_*`` each robot's Jacobian and TCP rotation at the motion's
    target, then what :func:`_robot_row` takes after the Jacobian, in its order; ``rel_R``, ``rel_t``
    the motion's target ``T_A_B``; ``ga``, ``gb``, ``tab`` the element arrays of ``BatchOverlaps`` (a: kind,
    body, sphere centre, origin, axis, radius, half-length, sphere radius, the sphere around them all as
    :func:`_near_boxes` takes it; b: kind, body, polytope index, the culling's thin axes, slab centres,
    slab reaches, box centres, axes, half edges, origin, axis, radius, half-length, slab half-widths,
    :func:`_culled`'s squared reach per (a element, b box);
    the polytope tables: normals, offsets, faces, out-dirs, out-limits, edge starts,
    directions, squared lengths, vertices); ``law`` (P, 2) and ``k_t`` the contact law; ``anchors``,
    ``valid`` the friction memory before the motion (drogue point, probe point per body pair).
    """
    m = q_a.shape[0]
    Ra, pa, Rb, pb = np.empty((m, 3, 3)), np.empty((m, 3)), np.empty((m, 3, 3)), np.empty((m, 3))
    Rdp, tdp = np.empty((m, 3, 3)), np.empty((m, 3))
    wrench, pen = np.zeros((m, 6)), np.zeros(m)
    w, ext, dp = w0.copy(), np.empty(6), np.empty(3)
    qa, qb = np.empty(q_a.shape[1]), np.empty(q_b.shape[1])
    R_tcp, p_tcp, tmp, p_mid = np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty(3)
    n_pairs = law.shape[0]
    best, hit, out = np.zeros((n_pairs, 10)), np.zeros(n_pairs, dtype=np.bool_), np.empty(10)
    prev, prev_valid = anchors.copy(), valid.copy()
    n_contact = 0
    ja, rTa, ka, sa, xa, ta, ra, ha, fa = rob_a
    jb, rTb, kb, sb, xb, tb, rb, hb, fb = rob_b
    for k in range(m):
        # 1-2. both robots deflected by the previous row's wrench; T_drogue_probe = T_lab_d^-1 T_lab_p
        _external(w, True, rel_R, rel_t, rTa, ext)
        _robot_row(q_a[k], ext, ja, ka, sa, xa, ta, ra, ha, fa, qa, R_tcp, p_tcp, tmp, p_mid, Ra[k], pa[k])
        _external(w, False, rel_R, rel_t, rTb, ext)
        _robot_row(q_b[k], ext, jb, kb, sb, xb, tb, rb, hb, fb, qb, R_tcp, p_tcp, tmp, p_mid, Rb[k], pb[k])
        for i in range(3):
            dp[i] = pa[k, i] - pb[k, i]
        for i in range(3):  # R_d^T R_p and R_d^T (p_p - p_d), summed as the reference's einsum
            tdp[k, i] = (Rb[k, 0, i] * dp[0] + Rb[k, 1, i] * dp[1]) + Rb[k, 2, i] * dp[2]
            for c in range(3):
                Rdp[k, i, c] = (Rb[k, 0, i] * Ra[k, 0, c] + Rb[k, 1, i] * Ra[k, 1, c]) + Rb[k, 2, i] * Ra[k, 2, c]
        # 3-4. the overlaps, then the law
        if not _row_overlaps(Rdp[k], tdp[k], ga, gb, tab, n_b_bodies, best, hit, out):
            return Ra, pa, Rb, pb, Rdp, tdp, wrench, pen, prev, prev_valid, n_contact, k
        if hit.any():
            pen[k] = _row_contact(Rdp[k], tdp[k], hit, best, law, k_t, prev, prev_valid, wrench[k])
            n_contact += 1
        else:  # a row out of contact drops every anchor
            for p in range(n_pairs):
                prev_valid[p] = False
        for i in range(6):
            w[i] = wrench[k, i]
    return Ra, pa, Rb, pb, Rdp, tdp, wrench, pen, prev, prev_valid, n_contact, m
