"""The chord Newton solve of ``kinematics_batch.ik_batch_columns`` over all cycles of a motion, compiled.

:func:`chord_solve`: the first residual (the targets' offset from the seed's pose), the first chord step,
the fitted second residual (measured at a few rows, spread over all by the quadratic fit in the path
parameters), then :func:`chord_iterations`. Per iteration and row: the chain's FK
(:func:`.kinematics.fk_columns`), the residual ``[p_target - p; log(R_target R^T)]`` as
``_column_residual`` forms it (the skew part and the trace of ``R_target R^T`` from the paired columns,
the series of ``angle / sin`` below 1e-4 rad, ``arctan2`` above), the chord step ``J0^-1 e``, and the same
tests: accept once every row is within the tolerances, give up when the error does not halve or a step
is too large. numpy forms ``J0^-1 e`` through BLAS (whose summation order and fused multiply-adds a loop
cannot repeat) and measures the fitted rows with Pinocchio, so the joints agree with the numpy path to
rounding (~1e-15 rad), not to the bit; both are verified against the same tolerances.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.kinematics import fk_columns


@njit
def _residual(paired: np.ndarray, positions: np.ndarray, cols: np.ndarray, p: np.ndarray, err: np.ndarray) -> bool:
    """``err`` (6, m) in place from reached columns ``cols`` (3, 3, m) and positions ``p`` (3, m); False past
    120 deg (a residual the warm-started iteration is not for). ``paired`` (3, 3, 3, m): the target's
    columns in the orders of ``_TARGET_PAIRED``."""
    m = positions.shape[1]
    sin2 = np.empty(m)
    trace = np.empty(m)
    sin2_max, trace_min = -math.inf, math.inf
    for r in range(m):
        for i in range(3):
            err[i, r] = positions[i, r] - p[i, r]
        # M = R_target R^T: M[2,1], M[0,2], M[1,0] less M[1,2], M[2,0], M[0,1] (the skew part), and the diagonal.
        s = np.zeros((3, 3))
        for c in range(3):
            s[0, 0] += paired[c, 0, 0, r] * cols[c, 1, r]
            s[0, 1] += paired[c, 0, 1, r] * cols[c, 2, r]
            s[0, 2] += paired[c, 0, 2, r] * cols[c, 0, r]
            s[1, 0] += paired[c, 1, 0, r] * cols[c, 2, r]
            s[1, 1] += paired[c, 1, 1, r] * cols[c, 0, r]
            s[1, 2] += paired[c, 1, 2, r] * cols[c, 1, r]
            s[2, 0] += paired[c, 2, 0, r] * cols[c, 0, r]
            s[2, 1] += paired[c, 2, 1, r] * cols[c, 1, r]
            s[2, 2] += paired[c, 2, 2, r] * cols[c, 2, r]
        v0, v1, v2 = 0.5 * (s[0, 0] - s[1, 0]), 0.5 * (s[0, 1] - s[1, 1]), 0.5 * (s[0, 2] - s[1, 2])
        err[3, r], err[4, r], err[5, r] = v0, v1, v2
        sin2[r] = (v0 * v0 + v2 * v2) + v1 * v1
        trace[r] = (s[2, 0] + s[2, 1]) + s[2, 2]
        sin2_max, trace_min = max(sin2_max, sin2[r]), min(trace_min, trace[r])
    if sin2_max < 1e-8 and trace_min > 0.0:  # angle / sin(angle) = 1 + s^2/6 + 3 s^4/40 to 1e-22
        for r in range(m):
            f = 1.0 + sin2[r] * (1.0 / 6.0 + sin2[r] * (3.0 / 40.0))
            for i in range(3, 6):
                err[i, r] *= f
        return True
    for r in range(m):
        if 0.5 * (trace[r] - 1.0) < -0.5:
            return False
    for r in range(m):
        sin_angle = math.sqrt(sin2[r])
        if sin_angle > 1e-300:
            f = math.atan2(sin_angle, 0.5 * (trace[r] - 1.0)) / sin_angle
            for i in range(3, 6):
                err[i, r] *= f
    return True


@njit
def _chord(J0_inv: np.ndarray, err: np.ndarray) -> np.ndarray:
    """``J0^-1 e`` (n, m) for residuals ``err`` (6, m), summed in the order of the rows of ``e``."""
    n, m = J0_inv.shape[0], err.shape[1]
    out = np.empty((n, m))
    for j in range(n):
        for r in range(m):
            acc = 0.0
            for i in range(6):
                acc += J0_inv[j, i] * err[i, r]
            out[j, r] = acc
    return out


@njit
def chord_iterations(q: np.ndarray, J0_inv: np.ndarray, paired: np.ndarray, positions: np.ndarray,
                     axis_signs: np.ndarray, axes: np.ndarray, trans: np.ndarray, rots: np.ndarray,
                     has_rot: np.ndarray, mode: np.ndarray, source: np.ndarray, tol_position_m: float,
                     tol_rotation_rad: float, max_step_rad: float, iterations: int) -> tuple[np.ndarray, bool]:
    """The joints (n, m) after the iterations from ``q`` (n, m), and whether they were verified within the
    tolerances (False: not contracting, a step too large, a residual past 120 deg, or out of iterations)."""
    n, m = q.shape
    q = q.copy()
    err = np.empty((6, m))
    previous = math.inf
    for _ in range(iterations):
        cos_q = np.cos(q)
        sin_q = np.sin(q)
        for j in range(n):
            for r in range(m):
                sin_q[j, r] *= axis_signs[j]
        cols, p = fk_columns(cos_q, sin_q, axes, trans, rots, has_rot, mode, source)
        if not _residual(paired, positions, cols, p, err):
            return q, False
        worst_p = worst_r = 0.0
        for r in range(m):
            worst_p = max(worst_p, (err[0, r] * err[0, r] + err[1, r] * err[1, r]) + err[2, r] * err[2, r])
            worst_r = max(worst_r, (err[3, r] * err[3, r] + err[4, r] * err[4, r]) + err[5, r] * err[5, r])
        err_p, err_r = math.sqrt(worst_p), math.sqrt(worst_r)
        step = _chord(J0_inv, err)
        largest = np.abs(step).max()
        if err_p <= tol_position_m and err_r <= tol_rotation_rad:
            q += step  # verified; the chord step takes the residual a factor ~|q - seed| further down
            return q, True
        size = max(err_p, err_r)
        if size >= 0.5 * previous or largest > max_step_rad:
            return q, False
        q += step
        previous = size
    return q, False


@njit
def chord_solve(seed: np.ndarray, J0_inv: np.ndarray, paired: np.ndarray, positions: np.ndarray,
                fit_rows: np.ndarray, fit_T: np.ndarray, axis_signs: np.ndarray, axes: np.ndarray,
                trans: np.ndarray, rots: np.ndarray, has_rot: np.ndarray, mode: np.ndarray, source: np.ndarray,
                tol_position_m: float, tol_rotation_rad: float, max_step_rad: float, iterations: int
                ) -> tuple[np.ndarray, bool]:
    """The joints (n, m) of the ``m`` targets from the ``seed`` (n,), and whether they were verified.

    ``fit_rows`` (k,) and ``fit_T`` (k, m): the rows whose residual after the first step is measured and
    the quadratic fit that spreads it over all rows (k = 0: no fit)."""
    n, m = seed.shape[0], positions.shape[1]
    cos_s = np.empty((n, 1))
    sin_s = np.empty((n, 1))
    for j in range(n):
        cos_s[j, 0], sin_s[j, 0] = math.cos(seed[j]), math.sin(seed[j]) * axis_signs[j]
    c1, p1 = fk_columns(cos_s, sin_s, axes, trans, rots, has_rot, mode, source)
    cols = np.empty((3, 3, m))
    p = np.empty((3, m))
    for r in range(m):
        cols[:, :, r] = c1[:, :, 0]
        p[:, r] = p1[:, 0]
    err = np.empty((6, m))
    if not _residual(paired, positions, cols, p, err):
        return np.empty((n, m)), False
    q = _chord(J0_inv, err)
    for j in range(n):
        for r in range(m):
            q[j, r] += seed[j]
    k = fit_rows.shape[0]
    if k:
        qk = np.empty((n, k))
        paired_k = np.empty((3, 3, 3, k))
        positions_k = np.empty((3, k))
        for i in range(k):
            qk[:, i] = q[:, fit_rows[i]]
            paired_k[:, :, :, i] = paired[:, :, :, fit_rows[i]]
            positions_k[:, i] = positions[:, fit_rows[i]]
        sin_k = np.sin(qk)
        for j in range(n):
            for i in range(k):
                sin_k[j, i] *= axis_signs[j]
        ck, pk = fk_columns(np.cos(qk), sin_k, axes, trans, rots, has_rot, mode, source)
        measured = np.empty((6, k))
        if _residual(paired_k, positions_k, ck, pk, measured):  # (past 120 deg: no prediction)
            predicted = np.zeros((6, m))
            for i in range(6):
                for r in range(m):
                    for f in range(k):
                        predicted[i, r] += measured[i, f] * fit_T[f, r]
            q += _chord(J0_inv, predicted)
    return chord_iterations(q, J0_inv, paired, positions, axis_signs, axes, trans, rots, has_rot, mode, source,
                            tol_position_m, tol_rotation_rad, max_step_rad, iterations)
