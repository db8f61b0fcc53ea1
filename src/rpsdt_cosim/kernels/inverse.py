"""The chord Newton solve of ``kinematics_batch.ik_batch_columns`` over all cycles of a motion, compiled.

:func:`chord_solve`: the first residual (the targets' offset from the seed's pose), the first chord step,
the fitted second residual (measured at a few rows, spread over all by the quadratic fit in the path
parameters), then the iterations. Per iteration and row: the chain's FK
(:func:`.kinematics.fk_columns`), the residual ``[p_target - p; log(R_target R^T)]`` as
``_column_residual`` forms it (the skew part and the trace of ``R_target R^T`` from the paired columns,
the series of ``angle / sin`` below 1e-4 rad, ``arctan2`` above), the chord step ``J0^-1 e``, and the same
tests: accept once every row is within the tolerances, give up when the error does not halve or a step
is too large. numpy forms ``J0^-1 e`` through BLAS (whose summation order and fused multiply-adds a loop
cannot repeat) and measures the fitted rows with Pinocchio, so the joints agree with the numpy path to
rounding (~1e-15 rad), not to the bit; both are verified against the same tolerances. Scalar loops only
(no slices, no array expressions): numba compiles those into far more code, paid on a machine's first run.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.kinematics import fk_columns


@njit
def _residual(paired: np.ndarray, positions: np.ndarray, cols: np.ndarray, p: np.ndarray, rows: np.ndarray,
              err: np.ndarray) -> bool:
    """``err`` (6, k) in place at the targets ``rows`` (k,) from reached columns ``cols`` (3, 3, k) and
    positions ``p`` (3, k); False past 120 deg (a residual the warm-started iteration is not for).
    ``paired`` (3, 3, 3, m): the target's columns in the orders of ``_TARGET_PAIRED``."""
    k = rows.shape[0]
    sin2 = np.empty(k)
    trace = np.empty(k)
    sin2_max, trace_min = -math.inf, math.inf
    for i in range(k):
        r = rows[i]
        for c in range(3):
            err[c, i] = positions[c, r] - p[c, i]
        # M = R_target R^T: M[2,1], M[0,2], M[1,0] less M[1,2], M[2,0], M[0,1] (the skew part), and the diagonal.
        s00 = s01 = s02 = s10 = s11 = s12 = s20 = s21 = s22 = 0.0
        for c in range(3):
            s00 += paired[c, 0, 0, r] * cols[c, 1, i]
            s01 += paired[c, 0, 1, r] * cols[c, 2, i]
            s02 += paired[c, 0, 2, r] * cols[c, 0, i]
            s10 += paired[c, 1, 0, r] * cols[c, 2, i]
            s11 += paired[c, 1, 1, r] * cols[c, 0, i]
            s12 += paired[c, 1, 2, r] * cols[c, 1, i]
            s20 += paired[c, 2, 0, r] * cols[c, 0, i]
            s21 += paired[c, 2, 1, r] * cols[c, 1, i]
            s22 += paired[c, 2, 2, r] * cols[c, 2, i]
        v0, v1, v2 = 0.5 * (s00 - s10), 0.5 * (s01 - s11), 0.5 * (s02 - s12)
        err[3, i], err[4, i], err[5, i] = v0, v1, v2
        sin2[i] = (v0 * v0 + v2 * v2) + v1 * v1
        trace[i] = (s20 + s21) + s22
        sin2_max, trace_min = max(sin2_max, sin2[i]), min(trace_min, trace[i])
    if sin2_max < 1e-8 and trace_min > 0.0:  # angle / sin(angle) = 1 + s^2/6 + 3 s^4/40 to 1e-22
        for i in range(k):
            f = 1.0 + sin2[i] * (1.0 / 6.0 + sin2[i] * (3.0 / 40.0))
            for c in range(3, 6):
                err[c, i] *= f
        return True
    for i in range(k):
        if 0.5 * (trace[i] - 1.0) < -0.5:
            return False
    for i in range(k):
        sin_angle = math.sqrt(sin2[i])
        if sin_angle > 1e-300:
            f = math.atan2(sin_angle, 0.5 * (trace[i] - 1.0)) / sin_angle
            for c in range(3, 6):
                err[c, i] *= f
    return True


@njit
def _reached(q: np.ndarray, rows: np.ndarray, axis_signs: np.ndarray, axes: np.ndarray, trans: np.ndarray,
             rots: np.ndarray, has_rot: np.ndarray, mode: np.ndarray, source: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The chain's FK at the columns ``rows`` of ``q`` (n, m)."""
    n, k = q.shape[0], rows.shape[0]
    cos_q = np.empty((n, k))
    sin_q = np.empty((n, k))
    for j in range(n):
        for i in range(k):
            angle = q[j, rows[i]]
            cos_q[j, i], sin_q[j, i] = math.cos(angle), math.sin(angle) * axis_signs[j]
    return fk_columns(cos_q, sin_q, axes, trans, rots, has_rot, mode, source)


@njit
def _add_chord(J0_inv: np.ndarray, err: np.ndarray, q: np.ndarray) -> float:
    """``q += J0^-1 e`` for residuals ``err`` (6, m); the largest step component."""
    n, m = q.shape
    largest = 0.0
    for j in range(n):
        for r in range(m):
            acc = 0.0
            for i in range(6):
                acc += J0_inv[j, i] * err[i, r]
            q[j, r] += acc
            largest = max(largest, abs(acc))
    return largest


@njit
def chord_solve(seed: np.ndarray, J0_inv: np.ndarray, paired: np.ndarray, positions: np.ndarray,
                fit_rows: np.ndarray, fit_T: np.ndarray, axis_signs: np.ndarray, axes: np.ndarray,
                trans: np.ndarray, rots: np.ndarray, has_rot: np.ndarray, mode: np.ndarray, source: np.ndarray,
                tol_position_m: float, tol_rotation_rad: float, max_step_rad: float, iterations: int
                ) -> tuple[np.ndarray, bool]:
    """The joints (n, m) of the ``m`` targets from the ``seed`` (n,), and whether they were verified within
    the tolerances (False: not contracting, a step too large, a residual past 120 deg, out of iterations).

    ``fit_rows`` (k,) and ``fit_T`` (k, m): the rows whose residual after the first step is measured and
    the quadratic fit that spreads it over all rows (k = 0: no fit)."""
    n, m = seed.shape[0], positions.shape[1]
    everything = np.arange(m)
    first = np.zeros(1, dtype=np.int64)
    q = np.empty((n, m))
    for j in range(n):
        for r in range(m):
            q[j, r] = seed[j]
    # The seed's pose against every target: the first residual.
    c1, p1 = _reached(q, first, axis_signs, axes, trans, rots, has_rot, mode, source)
    cols = np.empty((3, 3, m))
    p = np.empty((3, m))
    for r in range(m):
        for a in range(3):
            p[a, r] = p1[a, 0]
            for c in range(3):
                cols[a, c, r] = c1[a, c, 0]
    err = np.empty((6, m))
    if not _residual(paired, positions, cols, p, everything, err):
        return q, False
    _add_chord(J0_inv, err, q)
    k = fit_rows.shape[0]
    if k:
        ck, pk = _reached(q, fit_rows, axis_signs, axes, trans, rots, has_rot, mode, source)
        measured = np.empty((6, k))
        if _residual(paired, positions, ck, pk, fit_rows, measured):  # (past 120 deg: no prediction)
            for i in range(6):
                for r in range(m):
                    acc = 0.0
                    for f in range(k):
                        acc += measured[i, f] * fit_T[f, r]
                    err[i, r] = acc
            _add_chord(J0_inv, err, q)
    previous = math.inf
    for _ in range(iterations):
        cols, p = _reached(q, everything, axis_signs, axes, trans, rots, has_rot, mode, source)
        if not _residual(paired, positions, cols, p, everything, err):
            return q, False
        worst_p = worst_r = 0.0
        for r in range(m):
            worst_p = max(worst_p, (err[0, r] * err[0, r] + err[1, r] * err[1, r]) + err[2, r] * err[2, r])
            worst_r = max(worst_r, (err[3, r] * err[3, r] + err[4, r] * err[4, r]) + err[5, r] * err[5, r])
        err_p, err_r = math.sqrt(worst_p), math.sqrt(worst_r)
        if err_p <= tol_position_m and err_r <= tol_rotation_rad:
            _add_chord(J0_inv, err, q)  # verified; the chord step takes the residual ~|q - seed| further down
            return q, True
        size = max(err_p, err_r)
        if size >= 0.5 * previous:
            return q, False
        # (the joints after a refused step are not used: False discards them, as the numpy path's None)
        if _add_chord(J0_inv, err, q) > max_step_rad:
            return q, False
        previous = size
    return q, False
