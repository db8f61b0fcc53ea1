"""Batched forward and inverse kinematics of a :class:`~rpsdt_cosim.transfer.robot.kinematics.RobotModel`.

:func:`fk_batch` evaluates the TCP pose at many joint configurations at once from the model's serial chain
(:func:`serial_chain`); :func:`ik_batch` solves many nearby TCP targets at once with a chord Newton
iteration, or declines (returns None) where it cannot vouch for the result. ``RobotModel.fk_batch`` and
``RobotModel.ik_batch`` delegate here; they share the model's Pinocchio ``Data`` buffer, so the same
single-thread rule applies.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from rpsdt_cosim import kernels
from rpsdt_cosim.kernels.inverse import chord_solve
from rpsdt_cosim.kernels.kinematics import fk_columns
from rpsdt_cosim.spatial import PoseBatch

if TYPE_CHECKING:
    from rpsdt_cosim.transfer.robot.kinematics import RobotModel, Vector

# For a rotation about coordinate axis i, the two columns it mixes (right-handed: x -> (y, z), ...).
_MIXED_COLUMNS = ((1, 2), (2, 0), (0, 1))
# Bound on |d sigma_min / dq|_inf of the reach-scaled TCP Jacobian of a 6R arm (per rad of the largest joint
# change): each column's derivative has norm <= sqrt(1 + 2^2) per joint, six joints and six columns, with
# room to spare. It certifies a batch-solved motion free of singularities from the seed's sigma alone.
_SIGMA_LIPSCHITZ = 50.0
_BATCH_IK_ITERATIONS = 8
_dgesv: Any = lapack.dgesv
_NO_ROWS = np.zeros(0, dtype=np.int64)


def _snapped(values: ArrayLike) -> Vector:
    """Entries within 1e-15 of 0 or +-1 made exact (the cos(pi/2) = 6e-17 of a URDF's quarter turns), so
    fk_batch skips their products; they move a pose by less than 1e-15 m."""
    arr = np.array(values, dtype=float)
    arr[np.abs(arr) < 1e-15] = 0.0
    near_one = np.abs(np.abs(arr) - 1.0) < 1e-15
    arr[near_one] = np.sign(arr[near_one])
    return arr


def _rotate_columns(cols: list[Vector], R: Vector) -> list[Vector]:
    """Columns of ``[c0 c1 c2] @ R`` for column stacks ``c`` (m, 3): a signed permutation (a tool flipped
    by 180 deg) costs no products, anything else three per column."""
    out = []
    for b in range(3):
        nonzero = [a for a in range(3) if R[a, b] != 0.0]
        if len(nonzero) == 1 and abs(R[nonzero[0], b]) == 1.0:
            out.append(cols[nonzero[0]] if R[nonzero[0], b] > 0.0 else -cols[nonzero[0]])
        else:
            out.append(sum((cols[a] * R[a, b] for a in nonzero), np.zeros_like(cols[0])))
    return out


def serial_chain(robot: RobotModel) -> list[tuple[int, float, Vector, Vector | None]] | None:
    """``(axis, sign, t_parent_joint, R_parent_joint or None)`` per joint, the TCP last, for :func:`fk_batch`.

    Only for serial chains of revolute joints about a (signed) coordinate axis of their frame, which both
    URDFs here are; anything else returns None and :func:`fk_batch` loops over :meth:`RobotModel.fk`.
    """
    model, data = robot._model, robot._data
    if list(model.parents) != [0, *range(model.njoints - 1)] or model.nq != model.njoints - 1:
        return None
    pin.forwardKinematics(model, data, robot.q_home)
    chain: list[tuple[int, float, Vector, Vector | None]] = []
    for i in range(1, model.njoints):
        S = np.asarray(data.joints[i].S, dtype=float).reshape(6)
        axis = int(np.argmax(np.abs(S[3:])))
        if np.any(S[:3]) or abs(abs(S[3 + axis]) - 1.0) > 1e-15 or np.count_nonzero(S[3:]) != 1:
            return None
        placement = model.jointPlacements[i]
        R, t = _snapped(placement.rotation), _snapped(placement.translation)
        chain.append((axis, float(np.sign(S[3 + axis])), t, None if np.array_equal(R, np.eye(3)) else R))
    frame = model.frames[robot._tcp_id]
    if frame.parentJoint != model.njoints - 1:
        return None
    R_f, t_f = _snapped(frame.placement.rotation), _snapped(frame.placement.translation)
    chain.append((-1, 1.0, t_f, None if np.array_equal(R_f, np.eye(3)) else R_f))
    return chain


def fk_batch(robot: RobotModel, q: ArrayLike) -> PoseBatch:
    """TCP poses ``T_base_tcp`` at many joint configurations ``q`` (m, n) (rad) at once.

    Pinocchio's chain (joint placement, then the joint's rotation), formed column by column of the
    rotation over all rows: a 250-cycle motion costs ~0.1 ms here against ~13 us per :meth:`RobotModel.fk` call.
    Agrees with :meth:`RobotModel.fk` to rounding (~2e-16).
    """
    Q = np.asarray(q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != robot.n_joints or not np.all(np.isfinite(Q)):
        raise ValueError(f"{robot.name}: q must be (m, {robot.n_joints}) finite joint angles, got shape {Q.shape}")
    m = Q.shape[0]
    if robot._chain is None:
        poses = [robot.fk(row) for row in Q]
        return PoseBatch(np.array([p.rotation for p in poses]).reshape(m, 3, 3),
                         np.array([p.position_m for p in poses]).reshape(m, 3))
    cols, p = _fk_columns(robot, Q.T)
    # (column, component, configuration) -> (configuration, component, column)
    return PoseBatch(np.ascontiguousarray(cols.transpose(2, 1, 0)), np.ascontiguousarray(p.T))


def _fk_columns(robot: RobotModel, QT: Vector) -> tuple[Vector, Vector]:
    """The rotation's columns (3, 3, m) (column, component, configuration) and the TCP position (3, m)
    at the joint angles ``QT`` (n, m), the layout :func:`ik_batch` iterates in."""
    if robot._chain is None:
        poses = fk_batch(robot, QT.T)
        return poses.rotation.transpose(2, 1, 0), poses.position_m.T
    m = QT.shape[1]
    # cols[a] is column a of the rotation and p the frame origin, as (3, m): component by configuration.
    # numpy's cost here is per call, not per row, and a (m,) factor broadcasts fastest over that layout;
    # one cos and one sin for all joints, and no product with a zero.
    cos_q, sin_q = np.cos(QT), np.sin(QT) * robot._axis_signs[:, None]
    if kernels.enabled() and robot._chain_arrays is not None:  # the same products in the same order, compiled
        return fk_columns(np.ascontiguousarray(cos_q), np.ascontiguousarray(sin_q), *robot._chain_arrays)
    frame = np.zeros((3, 3, m))
    chain = robot._chain
    first_axis, _, t_first, R_first = chain[0]
    if first_axis >= 0 and not np.any(t_first) and R_first is None:
        # The first joint turns the base frame itself: its columns are c and +-s, no products needed
        # (c * 1 + s * 0 is c exactly).
        j, k = _MIXED_COLUMNS[first_axis]
        frame[first_axis, first_axis] = 1.0
        frame[j, j] = frame[k, k] = cos_q[0]
        frame[j, k] = sin_q[0]
        np.negative(sin_q[0], out=frame[k, j])
        start = 1
    else:
        for a in range(3):
            frame[a, a] = 1.0
        start = 0
    cols = [frame[0], frame[1], frame[2]]
    p = np.zeros((3, m))
    for i in range(start, len(chain)):
        axis, _sign, t, R_fixed = chain[i]
        for a in range(3):
            if t[a] != 0.0:
                p += cols[a] * t[a]
        if R_fixed is not None:
            cols = _rotate_columns(cols, R_fixed)
        if axis < 0:
            break
        c, s = cos_q[i], sin_q[i]
        j, k = _MIXED_COLUMNS[axis]
        cols[j], cols[k] = c * cols[j] + s * cols[k], c * cols[k] - s * cols[j]
    return np.array(cols), p  # np.array: a third of np.stack's overhead on three arrays


# Column orders of the reached rotation that _column_residual pairs with the target's: the two halves of
# the skew part of R_target R^T, then the diagonal (the trace).
_PAIRED = np.array([[1, 2, 0], [2, 0, 1], [0, 1, 2]])
# ... and the target's columns they pair with.
_TARGET_PAIRED = np.array([[2, 0, 1], [1, 2, 0], [0, 1, 2]])


def ik_batch(
    robot: RobotModel, targets: PoseBatch, q_seed: ArrayLike, profile: ArrayLike | None = None
) -> Vector | None:
    """Joint angles (m, n) (rad) for many nearby TCP targets, or None where this shortcut cannot vouch.

    A chord Newton iteration, ``q += J0^-1 e`` with the Jacobian ``J0`` at the seed, for all rows at once
    with :func:`fk_batch`; over a small motion (a pseudostep moves the joints by ~1e-3 rad) it contracts
    the error by ~|q - q_seed| per iteration. The first residual is the targets' offset from the seed's
    pose. ``profile`` (m, k), if given, are the path parameters the targets' offsets are linear in (a
    P2P motion's translation and orientation fractions): the second residual, quadratic in them to
    third order, is then fitted from a few rows solved with Pinocchio instead of a sweep over all rows.
    Whatever the shortcuts, the answer is accepted only once every row's residual, from a sweep, is
    within the :class:`IkOptions` tolerances (one more step then takes it to rounding); the rows must
    also be inside the joint limits, and the Jacobian's smallest scaled singular value provably stays
    above ``min_singular_value`` along the motion. Otherwise None: solve row by row with :meth:`RobotModel.ik`,
    whose errors say what is wrong.
    """
    columns = np.ascontiguousarray(np.asarray(targets.rotation, dtype=float).transpose(2, 1, 0))
    positions = np.ascontiguousarray(np.asarray(targets.position_m, dtype=float).T)
    return ik_batch_columns(robot, columns, positions, q_seed, profile)


def ik_batch_columns(
    robot: RobotModel, columns: Vector, positions: Vector, q_seed: ArrayLike, profile: ArrayLike | None = None
) -> Vector | None:
    """:func:`ik_batch` for targets given as rotation columns (3, 3, m) (column, component, target) and
    positions (3, m): the layout the iteration works in, so a planner that forms it directly skips a copy.
    The iteration keeps the joints as (n, m), which is the layout :func:`_fk_columns` wants."""
    opts = robot.ik_options
    start = chord_start(robot, q_seed)
    if start is None:
        return None
    seed, J0_inv, sigma0 = start
    # The targets' columns in the orders the residual pairs with the reached ones (_PAIRED), formed once.
    targets = (columns[:, _TARGET_PAIRED], positions)
    fit = _fit_rows(robot, np.asarray(profile, dtype=float)) if profile is not None else None
    if kernels.enabled() and robot._chain_arrays is not None:  # the same solve, compiled
        rows, fit_T = fit if fit is not None else (_NO_ROWS, np.zeros((0, positions.shape[1])))
        q, verified = chord_solve(seed, J0_inv, np.ascontiguousarray(targets[0]),
                                  np.ascontiguousarray(positions, dtype=float), rows, fit_T, robot._axis_signs,
                                  *robot._chain_arrays, opts.tol_position_m, opts.tol_rotation_rad,
                                  opts.max_step_rad, _BATCH_IK_ITERATIONS)
        return _accepted(robot, q, seed, sigma0) if verified else None
    placement = robot._data.oMf[robot._tcp_id]
    err = _column_residual(targets, np.array(placement.rotation).T[:, :, None],
                           np.array(placement.translation)[:, None])
    if err is None:
        return None
    q = seed[:, None] + J0_inv @ err
    if fit is not None:
        q += J0_inv @ _fitted_residual(robot, columns, positions, q, *fit)
    previous = math.inf
    for _ in range(_BATCH_IK_ITERATIONS):
        err = _column_residual(targets, *_fk_columns(robot, q))
        if err is None:
            return None
        # Largest squared position and rotation error over the rows, both from one sum and one max.
        worst = (err * err).reshape(2, 3, -1).sum(axis=1).max(axis=1)
        err_p, err_r = math.sqrt(float(worst[0])), math.sqrt(float(worst[1]))
        step = J0_inv @ err
        if err_p <= opts.tol_position_m and err_r <= opts.tol_rotation_rad:
            q += step  # verified within tolerance; the chord step shrinks the residual by ~|q - seed| more
            break
        size = max(err_p, err_r)
        if size >= 0.5 * previous or float(np.abs(step).max()) > opts.max_step_rad:
            return None  # not contracting (too large a motion for one Jacobian) or a cold start
        q += step
        previous = size
    else:
        return None
    return _accepted(robot, q, seed, sigma0)


def chord_start(robot: RobotModel, q_seed: ArrayLike) -> tuple[Vector, Vector, float] | None:
    """The chord iteration's seed (clipped into the limits), ``J0^-1`` and the seed's smallest scaled singular
    value; None if the seed is too near a singularity to start from. Leaves the seed's TCP placement in
    the model's data (:meth:`RobotModel.jacobian`)."""
    # np.clip, without its wrapper's overhead (the angles are checked finite)
    seed = np.minimum(np.maximum(robot._check_q(q_seed, "q_seed"), robot.q_min), robot.q_max)
    J0 = robot.jacobian(seed)
    sigma0 = robot._sigma_min(J0)
    if sigma0 < robot.ik_options.min_singular_value:
        return None
    # LAPACK directly (numpy's wrapper costs more than the 6x6 solve): the same gesv numpy's inv calls.
    _, _, J0_inv, info = _dgesv(J0, robot._eye)
    return (seed, J0_inv, sigma0) if info == 0 else None


def compiled_plan_inputs(robot: RobotModel, profile: Vector) -> tuple[Any, ...] | None:
    """What :func:`rpsdt_cosim.kernels.path.planned_joints` takes of the robot beyond the motion (None where
    the kernels are off or the chain has no compiled form): fit rows and fit, axis signs, the chain's
    arrays, the tolerances and the iteration count."""
    if not kernels.enabled() or robot._chain_arrays is None:
        return None
    opts = robot.ik_options
    fit = _fit_rows(robot, profile)
    rows, fit_T = fit if fit is not None else (_NO_ROWS, np.zeros((0, profile.shape[0])))
    return (rows, fit_T, robot._axis_signs, *robot._chain_arrays, opts.tol_position_m, opts.tol_rotation_rad,
            opts.max_step_rad, _BATCH_IK_ITERATIONS)


def _accepted(robot: RobotModel, q: Vector, seed: Vector, sigma0: float) -> Vector | None:
    """The verified joints ``q`` (n, m) as rows (m, n), if inside the limits and clear of singularities."""
    rows = np.ascontiguousarray(q.T)
    if (rows < robot.q_min).any() or (rows > robot.q_max).any():
        return None
    return rows if clear_of_singularities(robot, rows, seed, sigma0) else None


def clear_of_singularities(robot: RobotModel, q: Vector, seed: Vector, sigma0: float,
                            moved_rad: float | None = None) -> bool:
    """Whether every row of ``q`` provably has a scaled smallest singular value >= the IK's threshold.

    ``sigma_min`` moves by at most ``_SIGMA_LIPSCHITZ`` per rad of the largest joint change: the seed's
    value vouches for a small motion; a larger one is vouched for by the values at a few of its rows.
    """
    threshold = robot.ik_options.min_singular_value
    moved = float(np.abs(q - seed).max()) if moved_rad is None else moved_rad  # the largest joint change
    if sigma0 - _SIGMA_LIPSCHITZ * moved >= threshold:
        return True
    rows = np.unique(np.linspace(0, q.shape[0] - 1, 9).round().astype(int))
    sigma = np.array([robot._sigma_min(robot.jacobian(q[r])) for r in rows])
    reach = np.abs(q[:, None, :] - q[rows][None, :, :]).max(axis=2)  # (m, samples)
    return bool(np.all(np.max(sigma[None, :] - _SIGMA_LIPSCHITZ * reach, axis=1) >= threshold))


def _fit_rows(robot: RobotModel, profile: Vector) -> tuple[NDArray[np.int64], Vector] | None:
    """The rows whose residual :func:`_fitted_residual` measures, and its fit ``F^T`` (None: too few rows)."""
    m = profile.shape[0]
    rows = sorted({round(f * (m - 1)) for f in (0.25, 0.5, 0.75, 1.0)} | {m - 2} - {0})
    fit_T = _quadratic_fit(robot, profile, rows)
    return None if fit_T is None else (np.array(rows, dtype=np.int64), fit_T)


def _fitted_residual(robot: RobotModel, columns: Vector, positions: Vector, q: Vector, rows: NDArray[np.int64],
                     fit_T: Vector) -> Vector:
    """The residual (6, m) at every column of ``q`` (n, m), fitted as a quadratic form of the path parameters
    from the rows ``rows`` (``fit_T``: :func:`_quadratic_fit`).

    After one chord step from the seed the residual is ``-H(dq, dq) / 2`` to third order, with ``dq``
    linear in the profile parameters: a quadratic in them, so a handful of rows fixes its coefficients.
    """
    measured = np.empty((6, len(rows)))
    model, data, frame = robot._model, robot._data, robot._tcp_id
    for n, row in enumerate(rows.tolist()):
        pin.forwardKinematics(model, data, q[:, row])
        placement = pin.updateFramePlacement(model, data, frame)
        measured[:3, n] = positions[:, row] - placement.translation
        measured[3:, n] = pin.log3(columns[:, :, row].T @ placement.rotation.T)
    fitted: Vector = measured @ fit_T
    return fitted


def _quadratic_fit(robot: RobotModel, profile: Vector, rows: list[int]) -> Vector | None:
    """``F^T`` (len(rows), m) with ``F @ y[rows]`` the least-squares quadratic form in ``profile`` through
    the values ``y`` at ``rows``. The same for every pseudostep of a test (it depends on t_exc, the
    cycle and the orientation profile only), so it is kept."""
    key = (profile.shape, profile.tobytes(), tuple(rows))
    fit = robot._fits.get(key)
    if fit is None:
        k = profile.shape[1]
        pairs = [(i, j) for i in range(k) for j in range(i, k)]
        if len(rows) < len(pairs) or profile.shape[0] < 3:
            return None
        design = np.stack([profile[:, i] * profile[:, j] for i, j in pairs], axis=1)
        fit = np.ascontiguousarray((design @ np.linalg.pinv(design[rows], rcond=1e-12)).T)
        if len(robot._fits) > 64:  # a test uses one or two; never let it grow without bound
            robot._fits.clear()
        robot._fits[key] = fit
    return fit


def _column_residual(targets: tuple[Vector, Vector], cols: Vector, p: Vector) -> Vector | None:
    """``[p_target - p; log(R_target R^T)]`` (6, m) as :meth:`RobotModel._newton` forms it, or None past
    120 deg, for reached columns ``cols`` (3, 3, m or 1) and positions ``p`` (3, m or 1).

    ``targets`` are the target columns (3, 3, 3, m) (column, order, component, target) in the orders of
    ``_PAIRED`` and the positions (3, m). With ``M = R_target R^T``, ``M[a, b] = sum_c Rt[a, c] R[b, c]``:
    the skew part ``M[2,1] - M[1,2]``, ... is a difference of two sums over ``c`` of reordered column
    products, and the trace a third; one product and one sum form all three, the nine entries never.
    """
    paired, positions = targets
    err = np.empty((6, positions.shape[1]))
    np.subtract(positions, p, out=err[:3])
    sums = (paired * cols[:, _PAIRED]).sum(axis=0)  # (order, component, target)
    v = err[3:]
    np.subtract(sums[0], sums[1], out=v)
    v *= 0.5  # sin(angle) times the axis
    sin2 = np.einsum("im,im->m", v, v)
    trace = sums[2].sum(axis=0)
    if float(sin2.max()) < 1e-8 and float(trace.min()) > 0.0:
        # Below 1e-4 rad (and not near a half turn): angle / sin(angle) = 1 + s^2/6 + 3 s^4/40 to 1e-22.
        v *= 1.0 + sin2 * (1.0 / 6.0 + sin2 * (3.0 / 40.0))
        return err
    cos_angle = 0.5 * (trace - 1.0)
    if float(cos_angle.min()) < -0.5:  # not a warm-started residual: leave it to _newton
        return None
    sin_angle = np.sqrt(sin2)
    angle = np.arctan2(sin_angle, cos_angle)
    # angle / sin(angle) -> 1 at zero: the rotation vector is then v itself.
    v *= np.divide(angle, sin_angle, out=np.ones_like(angle), where=sin_angle > 1e-300)
    return err
