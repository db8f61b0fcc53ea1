"""The stick/slip recursion of the probe-drogue contact over a motion's contacts, in order."""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit


@njit
def spring_on_cone(sx: float, sy: float, sz: float, nx: float, ny: float, nz: float, k_t: float,
                   limit: float) -> tuple[float, float, float, bool]:
    """The tangential spring's force on the probe for the anchor stretch ``s`` across the normal ``n``, and
    whether it slipped: then it is capped on the friction cone (``|g| = limit``), and the caller re-anchors."""
    sn = sx * nx + sy * ny + sz * nz
    gx, gy, gz = -k_t * (sx - sn * nx), -k_t * (sy - sn * ny), -k_t * (sz - sn * nz)
    magnitude = math.sqrt(gx * gx + gy * gy + gz * gz)
    if magnitude <= limit:
        return gx, gy, gz, False
    s = limit / magnitude
    return gx * s, gy * s, gz * s, True


@njit
def stick_slip(row: np.ndarray, which: np.ndarray, rot: np.ndarray, trans: np.ndarray, normal: np.ndarray,
               point: np.ndarray, point_p: np.ndarray, limit: np.ndarray, k_t: float, start: np.ndarray,
               start_valid: np.ndarray, advance: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Friction forces (n, 3) on the probe of the contacts ``(row, which)`` (rows ascending, pairs ascending
    within a row), and the anchors (P, 6) / valid flags (P,) after the last contact row, with that row.

    The loop of :meth:`ProbeDrogueContact.evaluate_path`'s reference, with the anchors of each body pair
    ``(drogue point, probe point)`` in arrays indexed by pair instead of dicts keyed by name: a row takes
    the anchors of the row before if that row was in contact (with ``advance``; without, every row starts
    from ``start``), a first touch anchors an unstretched spring, a slip re-anchors on the friction cone.
    ``rot`` (n, 9) and ``trans`` (n, 3) are T_drogue_probe at each contact's row.
    """
    n = row.shape[0]
    friction = np.empty((n, 3))
    prev, prev_valid = start.copy(), start_valid.copy()
    new, new_valid = start.copy(), start_valid.copy()
    current = -1
    for c in range(n):
        k = row[c]
        if k != current:  # a new row: the previous row's anchors, unless a row out of contact came between
            if not advance:
                prev[:, :], prev_valid[:] = start, start_valid
            elif k == current + 1:
                prev[:, :], prev_valid[:] = new, new_valid
            else:
                prev_valid[:] = False
            new_valid[:] = False
            current = k
        w = which[c]
        cx, cy, cz = point[c, 0], point[c, 1], point[c, 2]
        qx, qy, qz = point_p[c, 0], point_p[c, 1], point_p[c, 2]
        if prev_valid[w]:
            ax, ay, az, px, py, pz = prev[w, 0], prev[w, 1], prev[w, 2], prev[w, 3], prev[w, 4], prev[w, 5]
        else:  # first touch: the spring starts unstretched
            ax, ay, az, px, py, pz = cx, cy, cz, qx, qy, qz
        r = rot[c]
        sx = r[0] * px + r[1] * py + r[2] * pz + trans[c, 0] - ax
        sy = r[3] * px + r[4] * py + r[5] * pz + trans[c, 1] - ay
        sz = r[6] * px + r[7] * py + r[8] * pz + trans[c, 2] - az
        gx, gy, gz, slipped = spring_on_cone(sx, sy, sz, normal[c, 0], normal[c, 1], normal[c, 2], k_t, limit[c])
        if slipped:  # re-anchor with the spring on the friction cone
            ax, ay, az, px, py, pz = cx + gx / k_t, cy + gy / k_t, cz + gz / k_t, qx, qy, qz
        new[w, 0], new[w, 1], new[w, 2], new[w, 3], new[w, 4], new[w, 5] = ax, ay, az, px, py, pz
        new_valid[w] = True
        friction[c, 0], friction[c, 1], friction[c, 2] = gx, gy, gz
    return friction, new, new_valid, current
