"""The drop test's deflected motion solved row by row in one compiled call: the tennis ball under the plate.

Each cycle of a motion is deflected by the contact wrench of the cycle before (``LabImperfections.
specimen_batches``); the pass solver of ``transfer.emulated_monitors`` iterates over the whole motion
until the wrenches agree to 1e-9 N. Here the rows go in order, so each row already has the wrench of the
row before it, and one sweep is the fixed point itself. Per row, as the numpy paths do it:

1. the compliance deflection ``K^-1 J^T W`` of the previous row's wrench (B carried: the wrench on B in
   the TCP's axes), added to the link positions behind the backlash (which the wrench does not change:
   the caller applies it first);
2. the calibrated (true) chain's FK (:func:`_fk_row`, the chain of :func:`.kinematics.fk_columns`),
   the true base, the tool error and the touch-off offset: the plate's lab pose;
3. the plate's collision box against the ball's base plate, the face-vertex certificate of
   ``geometry.box_distance`` (a row it cannot certify stops the sweep: the caller falls back to passes);
4. the ball's law (:func:`.tennis_ball.law_step`) on the compression, the force on the ball's axis,
   the wrench on the plate in its frame.

Rounding differs from the numpy paths (BLAS products, the order of the FK's products): poses agree to
~1e-16 m, wrenches to ~1e-12 N (tests/transfer/test_deflection_solvers.py), far inside the passes' 1e-9 N.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.tennis_ball import law_step


@njit
def _over_faces(rot_f: np.ndarray, pos_f: np.ndarray, half_f: np.ndarray, rot_v: np.ndarray, pos_v: np.ndarray,
                half_v: np.ndarray, out: np.ndarray) -> bool:
    """``geometry.box_distance._over_faces`` for one row: ``out`` = (height, normal (3), V's lowest point (3)),
    and whether the face certifies the distance."""
    rel = np.empty((3, 3))
    for j in range(3):
        for c in range(3):
            rel[j, c] = rot_f[0, j] * rot_v[0, c] + rot_f[1, j] * rot_v[1, c] + rot_f[2, j] * rot_v[2, c]
    centre = np.empty(3)
    for j in range(3):
        centre[j] = ((pos_v[0] - pos_f[0]) * rot_f[0, j] + (pos_v[1] - pos_f[1]) * rot_f[1, j]
                     + (pos_v[2] - pos_f[2]) * rot_f[2, j])
    axis, best = 0, -np.inf
    for j in range(3):
        h = abs(centre[j]) - half_f[j] - (abs(rel[j, 0]) * half_v[0] + abs(rel[j, 1]) * half_v[1]
                                          + abs(rel[j, 2]) * half_v[2])
        if h > best:
            axis, best = j, h
    side = 1.0 if centre[axis] >= 0.0 else -1.0
    step = np.empty(3)
    for c in range(3):
        step[c] = -side * np.sign(rel[axis, c]) * half_v[c]
    certified = best > 0.0
    lowest = np.empty(3)
    for j in range(3):
        lowest[j] = centre[j] + rel[j, 0] * step[0] + rel[j, 1] * step[1] + rel[j, 2] * step[2]
        if j != axis and not abs(lowest[j]) <= half_f[j]:
            certified = False
    out[0] = best
    for j in range(3):
        out[1 + j] = rot_f[j, axis] * side
        out[4 + j] = pos_f[j] + rot_f[j, 0] * lowest[0] + rot_f[j, 1] * lowest[1] + rot_f[j, 2] * lowest[2]
    return certified


@njit
def _fk_row(q: np.ndarray, axis_signs: np.ndarray, axes: np.ndarray, trans: np.ndarray, rots: np.ndarray,
            has_rot: np.ndarray, R: np.ndarray, p: np.ndarray, tmp: np.ndarray) -> None:
    """TCP rotation ``R`` and position ``p`` of the chain at joint angles ``q``, in place: per link the
    placement (translation, then rotation), then the joint's turn about its axis -- the chain of
    :func:`.kinematics.fk_columns` without its per-call arrays (rounding may differ in the last bit)."""
    for i in range(3):
        p[i] = 0.0
        for c in range(3):
            R[i, c] = 1.0 if i == c else 0.0
    for link in range(axes.shape[0]):
        t0, t1, t2 = trans[link, 0], trans[link, 1], trans[link, 2]
        for i in range(3):
            p[i] += R[i, 0] * t0 + R[i, 1] * t1 + R[i, 2] * t2
        if has_rot[link] == 1:
            for i in range(3):
                for c in range(3):
                    tmp[i, c] = R[i, 0] * rots[link, 0, c] + R[i, 1] * rots[link, 1, c] + R[i, 2] * rots[link, 2, c]
            for i in range(3):
                for c in range(3):
                    R[i, c] = tmp[i, c]
        ax = axes[link]
        if ax < 0:
            break
        cq, sq = math.cos(q[link]), math.sin(q[link]) * axis_signs[link]
        j = ax + 1 if ax < 2 else 0  # the two columns the turn mixes: (1, 2), (2, 0), (0, 1)
        k = ax + 2 if ax < 1 else ax - 1
        for i in range(3):
            rj, rk = R[i, j], R[i, k]
            R[i, j] = cq * rj + sq * rk
            R[i, k] = cq * rk - sq * rj


@njit
def _rotation(a: np.ndarray, k: int) -> np.ndarray:
    """``a[k, :3, :3]`` as a contiguous copy."""
    out = np.empty((3, 3))
    for i in range(3):
        for c in range(3):
            out[i, c] = a[k, i, c]
    return out


@njit
def _column(a: np.ndarray, k: int, c: int) -> np.ndarray:
    """``a[k, :3, c]`` as a contiguous copy."""
    out = np.empty(3)
    for i in range(3):
        out[i] = a[k, i, c]
    return out


@njit
def _row(a: np.ndarray, k: int, i: int) -> np.ndarray:
    """``a[k, i, :3]`` as a contiguous copy."""
    out = np.empty(3)
    for c in range(3):
        out[c] = a[k, i, c]
    return out


@njit
def ball_plate_rows(q_link: np.ndarray, w0: np.ndarray, jacobian: np.ndarray, R_tcp: np.ndarray,
                    stiffness: np.ndarray, axis_signs: np.ndarray, axes: np.ndarray, trans: np.ndarray,
                    rots: np.ndarray, has_rot: np.ndarray, frames: np.ndarray, ball: np.ndarray,
                    law: np.ndarray, creeping: bool, phi_inf: np.ndarray, decay: np.ndarray,
                    decay_recovery: np.ndarray, mem: np.ndarray, phi: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """The plate's lab poses (m, 3, 3) and (m, 3), the wrenches on it (m, 6), the ball's compression (m,)
    and the rows done (m, or the first row the box certificate failed at).

    ``q_link`` (m, n) link positions behind the backlash; ``w0`` the wrench before the motion; ``stiffness``
    (n,) N m/rad per joint (inf: rigid); the chain as :func:`.kinematics.chain_arrays` gives it (its first
    four arrays) with the joints' axis signs; ``frames`` (4, 4, 4): the true base, tool error and plate
    shape poses as homogeneous matrices, then the touch-off offset in row 3, columns 0:3 of the fourth;
    ``ball`` (4, 4, 4): the ball's base box (rotation, position), its half edges, the plate box's half edges, and in the
    last matrix (standoff of both, half the ball's standoff, centre x, y, z). ``mem``, ``phi``: the law's
    memory (:func:`.tennis_ball.law_step`), advanced in place.
    """
    m, n = q_link.shape
    Rb_out = np.empty((m, 3, 3))
    pb_out = np.empty((m, 3))
    wrench = np.zeros((m, 6))
    pen = np.empty(m)
    # Contiguous copies by loops, not slices: numba compiles views and slice expressions into far more code.
    # The indices as int64, not literals: numba compiles a helper once per literal value it is called with.
    i0, i1, i2, i3 = np.int64(0), np.int64(1), np.int64(2), np.int64(3)
    R_base, p_base = _rotation(frames, i0), _column(frames, i0, i3)
    R_tool, p_tool = _rotation(frames, i1), _column(frames, i1, i3)
    R_shape, p_shape = _rotation(frames, i2), _column(frames, i2, i3)
    offset = _row(frames, i3, i3)
    rot_a, pos_a, half_a, half_b = _rotation(ball, i0), _column(ball, i0, i3), _row(ball, i1, i0), _row(ball, i2, i0)
    standoff, lever0 = ball[3, 0, 0], ball[3, 0, 1]
    centre = _row(ball, i3, i1)
    w = w0.copy()
    q = np.empty(n)
    R_tcp_row = np.empty((3, 3))
    p_tcp = np.empty(3)
    tmp = np.empty((3, 3))
    face = np.empty(7)
    ext = np.empty(6)
    Rt = np.empty((3, 3))
    pb = np.empty(3)
    rot_b = np.empty((3, 3))
    pos_b = np.empty(3)
    f_b = np.empty(3)
    r_b = np.empty(3)
    normal = np.empty(3)
    for k in range(m):
        # 1. joint deflection by the previous row's wrench, in the TCP's base axes
        for i in range(3):
            ext[i] = w[0] * R_tcp[i, 0] + w[1] * R_tcp[i, 1] + w[2] * R_tcp[i, 2]
            ext[3 + i] = w[3] * R_tcp[i, 0] + w[4] * R_tcp[i, 1] + w[5] * R_tcp[i, 2]
        for j in range(n):
            tau = 0.0
            for i in range(6):
                tau += ext[i] * jacobian[i, j]
            q[j] = q_link[k, j] + tau / stiffness[j]
        # 2. the true chain, base, tool error and touch-off: the plate's lab pose
        _fk_row(q, axis_signs, axes, trans, rots, has_rot, R_tcp_row, p_tcp, tmp)
        for i in range(3):  # R_base @ R_tcp, R_base @ p + p_base
            pb[i] = R_base[i, 0] * p_tcp[0] + R_base[i, 1] * p_tcp[1] + R_base[i, 2] * p_tcp[2] + p_base[i]
            for c in range(3):
                Rt[i, c] = (R_base[i, 0] * R_tcp_row[0, c] + R_base[i, 1] * R_tcp_row[1, c]
                            + R_base[i, 2] * R_tcp_row[2, c])
        for i in range(3):  # the tool error: T @ T_tool; then the touch-off offset
            pb_out[k, i] = (Rt[i, 0] * p_tool[0] + Rt[i, 1] * p_tool[1] + Rt[i, 2] * p_tool[2] + pb[i]) - offset[i]
            for c in range(3):
                Rb_out[k, i, c] = Rt[i, 0] * R_tool[0, c] + Rt[i, 1] * R_tool[1, c] + Rt[i, 2] * R_tool[2, c]
        Rb, pbk = Rb_out[k], pb_out[k]
        # 3. the plate's box over the ball's base: A's faces, then B's
        for i in range(3):
            pos_b[i] = Rb[i, 0] * p_shape[0] + Rb[i, 1] * p_shape[1] + Rb[i, 2] * p_shape[2] + pbk[i]
            for c in range(3):
                rot_b[i, c] = Rb[i, 0] * R_shape[0, c] + Rb[i, 1] * R_shape[1, c] + Rb[i, 2] * R_shape[2, c]
        # (the witness points are not needed: the ball's force acts on its axis)
        if _over_faces(rot_a, pos_a, half_a, rot_b, pos_b, half_b, face):
            sign = 1.0
        elif _over_faces(rot_b, pos_b, half_b, rot_a, pos_a, half_a, face):
            sign = -1.0
        else:
            return Rb_out, pb_out, wrench, pen, k
        distance = face[0]
        for i in range(3):
            normal[i] = sign * face[1 + i]
        gap = distance - standoff
        # 4. the ball's law and the wrench on the plate
        delta = -gap
        force = law_step(delta, law, creeping, phi_inf, decay, decay_recovery, mem, phi)
        pen[k] = max(delta, 0.0)
        if force != 0.0:
            lever = lever0 + 0.5 * min(gap, 0.0)
            for i in range(3):  # R_b^T (F n) and R_b^T (point - p_b), the point on the ball's axis
                f_b[i] = (Rb[0, i] * (force * normal[0]) + Rb[1, i] * (force * normal[1])
                          + Rb[2, i] * (force * normal[2]))
                r_b[i] = (Rb[0, i] * (centre[0] + lever * normal[0] - pbk[0])
                          + Rb[1, i] * (centre[1] + lever * normal[1] - pbk[1])
                          + Rb[2, i] * (centre[2] + lever * normal[2] - pbk[2]))
            wrench[k, 0], wrench[k, 1], wrench[k, 2] = f_b[0], f_b[1], f_b[2]
            wrench[k, 3] = r_b[1] * f_b[2] - r_b[2] * f_b[1]
            wrench[k, 4] = r_b[2] * f_b[0] - r_b[0] * f_b[2]
            wrench[k, 5] = r_b[0] * f_b[1] - r_b[1] * f_b[0]
        for i in range(6):
            w[i] = wrench[k, i]
    return Rb_out, pb_out, wrench, pen, m
