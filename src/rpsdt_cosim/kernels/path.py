"""A P2P motion's joint plan in one compiled call (``transfer.robot.command``): the Cartesian path sampled
at every cycle (cubic translation, SLERP orientation), its rotations as the IK's column layout, the chord
solve of :func:`.inverse.chord_solve`, and the plan's checks (joint limits, the first cycle's jump, the
speeds).

The sampling repeats ``CartesianP2P.sample_fractions`` and ``command._rotation_columns`` operation for
operation (``math.sin`` is the C library's, as numpy's float64 ``sin`` is here), so the targets are the
numpy path's bits; the solve and the velocity commands are the kernel's own, as before.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.inverse import chord_solve

# command._R_FIRST, _R_SECOND, _R_SIGN, _R_SCALE, _R_BASE: entry k = 3 column + component of a rotation is
# base + scale (q_i q_j + sign q_k q_l) with (i, j) = divmod(first, 4), (k, l) = divmod(second, 4).
_FIRST = np.array([10, 6, 7, 6, 5, 11, 7, 11, 5])
_SECOND = np.array([15, 3, 2, 3, 15, 1, 2, 1, 10])
_SIGN = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0, 1.0])
_SCALE = np.array([-2.0, 2.0, 2.0, 2.0, -2.0, 2.0, 2.0, 2.0, -2.0])
_BASE = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
# kinematics_batch._TARGET_PAIRED: the target columns the IK's residual pairs with the reached ones.
_TARGET_PAIRED = np.array([[2, 0, 1], [1, 2, 0], [0, 1, 2]])
_SMALL_HALF_ANGLE = 1e-6  # planner._SMALL_HALF_ANGLE


@njit
def path_targets(profile: np.ndarray, p_start: np.ndarray, p_target: np.ndarray, q_start: np.ndarray,
                 q_arc_end: np.ndarray, half_angle: float, q_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The IK's targets along the path: the paired rotation columns (3, 3, 3, m) and positions (3, m) at
    the path fractions ``profile`` (m, 2) ``[sigma, s]``, the last row the exact target."""
    m = profile.shape[0]
    positions = np.empty((3, m))
    paired = np.empty((3, 3, 3, m))
    q = np.empty(4)
    cols = np.empty(9)
    sin_omega = math.sin(half_angle)
    for r in range(m):
        sigma, s = profile[r, 0], profile[r, 1]
        for a in range(3):
            positions[a, r] = (1.0 - sigma) * p_start[a] + sigma * p_target[a]
        if r == m - 1:
            for a in range(3):
                positions[a, r] = p_target[a]
            for c in range(4):
                q[c] = q_target[c]
        elif s >= 1.0:
            for c in range(4):
                q[c] = q_arc_end[c]
        elif half_angle < _SMALL_HALF_ANGLE:
            for c in range(4):
                q[c] = (1.0 - s) * q_start[c] + s * q_arc_end[c]
            norm = math.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
            for c in range(4):
                q[c] = q[c] / norm
        else:
            w0 = math.sin((1.0 - s) * half_angle) / sin_omega
            w1 = math.sin(s * half_angle) / sin_omega
            for c in range(4):
                q[c] = w0 * q_start[c] + w1 * q_arc_end[c]
        for k in range(9):
            i, j = divmod(_FIRST[k], 4)
            u, v = divmod(_SECOND[k], 4)
            cols[k] = _BASE[k] + _SCALE[k] * (q[i] * q[j] + _SIGN[k] * (q[u] * q[v]))
        for x in range(3):
            for o in range(3):
                for c in range(3):
                    paired[x, o, c, r] = cols[3 * x + _TARGET_PAIRED[o, c]]
    return paired, positions


@njit
def planned_joints(profile: np.ndarray, p_start: np.ndarray, p_target: np.ndarray, q_start: np.ndarray,
                   q_arc_end: np.ndarray, half_angle: float, q_target: np.ndarray, seed: np.ndarray,
                   J0_inv: np.ndarray, fit_rows: np.ndarray, fit_T: np.ndarray, axis_signs: np.ndarray,
                   axes: np.ndarray, trans: np.ndarray, rots: np.ndarray, has_rot: np.ndarray, mode: np.ndarray,
                   source: np.ndarray, tol_position_m: float, tol_rotation_rad: float, max_step_rad: float,
                   iterations: int, q_min: np.ndarray, q_max: np.ndarray, q_now: np.ndarray, jump_rad: np.ndarray,
                   speed_rad_s: np.ndarray, cycle_s: float) -> tuple[np.ndarray, np.ndarray, bool, float]:
    """Joint references (m, n), velocity commands (m - 1, n), whether the plan passed (solved and verified,
    inside the joint limits, a first reference within ``jump_rad`` of ``q_now``, every command within
    ``speed_rad_s``) and the largest joint change from the ``seed`` (for the singularity margin)."""
    paired, positions = path_targets(profile, p_start, p_target, q_start, q_arc_end, half_angle, q_target)
    q, verified = chord_solve(seed, J0_inv, paired, positions, fit_rows, fit_T, axis_signs, axes, trans, rots,
                              has_rot, mode, source, tol_position_m, tol_rotation_rad, max_step_rad, iterations)
    n, m = q.shape
    q_ref = np.empty((m, n))
    v_ff = np.empty((max(m - 1, 0), n))
    ok = verified
    moved = 0.0
    for r in range(m):
        for j in range(n):
            value = q[j, r]
            q_ref[r, j] = value
            ok = ok and q_min[j] <= value <= q_max[j]
            moved = max(moved, abs(value - seed[j]))
    for j in range(n):
        ok = ok and not abs(q_ref[0, j] - q_now[j]) > jump_rad[j]
    for r in range(m - 1):
        for j in range(n):
            v = (q_ref[r + 1, j] - q_ref[r, j]) / cycle_s
            v_ff[r, j] = v
            ok = ok and abs(v) / speed_rad_s[j] <= 1.0
    return q_ref, v_ff, ok, moved
