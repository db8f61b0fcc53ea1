"""Joint-space command generator (the paper's Fig. 4(b)).

A Cartesian P2P motion is turned into what the robot interface takes: at every controller cycle ``k``
a joint reference ``q_ref[k]`` (kinematic inversion of the planned TCP pose at ``t_k = k * cycle``) and a
joint velocity feed-forward command ``v_ff[k] = (q_ref[k+1] - q_ref[k]) / cycle`` held over
``[t_k, t_k+1)``. Summing ``v_ff * cycle`` therefore lands exactly on the last reference.

Every reference and every velocity is checked against the robot's limits here, before the first command
is sent. The error-compensation loop (gain K during settling) is the controller's, not this module's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rpsdt_cosim.errors import KinematicsError
from rpsdt_cosim.kernels.path import planned_joints
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.robot import kinematics_batch
from rpsdt_cosim.transfer.robot.kinematics import RobotModel
from rpsdt_cosim.transfer.robot.planner import CartesianP2P, cubic_blend

Vector = NDArray[np.float64]

#: KUKA RSI cycle used in the paper (s).
DEFAULT_CYCLE_S = 0.012

# A t_exc that is a whole number of cycles up to rounding (3 s / 12 ms = 250.00000000000003) must not get
# an extra, nearly empty cycle.
_CYCLE_COUNT_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class JointMotionPlan:
    """Joint references and velocity commands of one P2P motion, one row per controller cycle.

    Attributes
    ----------
    times_s
        ``(K+1,)`` cycle start times ``k * cycle_s`` (s) from the start of the motion.
    q_ref
        ``(K+1, n)`` joint references (rad) at ``times_s``; ``q_ref[-1]`` reaches the target pose.
    v_ff
        ``(K, n)`` joint velocity commands (rad/s); ``v_ff[k]`` is held from ``times_s[k]`` to
        ``times_s[k+1]``.
    cycle_s
        Controller cycle (s).

    The arrays are read-only.
    """

    times_s: Vector
    q_ref: Vector
    v_ff: Vector
    cycle_s: float

    def __post_init__(self) -> None:
        k1, n = self.q_ref.shape
        if self.times_s.shape != (k1,) or self.v_ff.shape != (k1 - 1, n):
            raise ValueError(
                f"inconsistent plan shapes: times_s {self.times_s.shape}, q_ref {self.q_ref.shape}, "
                f"v_ff {self.v_ff.shape}; expected ({k1},), ({k1}, {n}), ({k1 - 1}, {n})"
            )
        for arr in (self.times_s, self.q_ref, self.v_ff):
            arr.flags.writeable = False

    @property
    def n_cycles(self) -> int:
        """Number ``K`` of velocity commands."""
        return int(self.v_ff.shape[0])

    @property
    def duration_s(self) -> float:
        """``K * cycle_s`` (s): the time the commands take, ``>= t_exc``."""
        return self.n_cycles * self.cycle_s

    @property
    def q_start(self) -> Vector:
        """First joint reference (rad)."""
        first: Vector = self.q_ref[0]
        return first

    @property
    def q_end(self) -> Vector:
        """Last joint reference (rad), at the target pose."""
        last: Vector = self.q_ref[-1]
        return last


def plan_joint_motion(
    robot: RobotModel,
    path: CartesianP2P,
    q_start: ArrayLike,
    cycle_s: float = DEFAULT_CYCLE_S,
    speed_fraction: float = 1.0,
    per_cycle_ik: bool = False,
) -> JointMotionPlan:
    """Joint references and velocity feed-forward for ``path``, checked against every limit.

    Parameters
    ----------
    robot
        Kinematic model (its tool defines the TCP that ``path`` moves; poses in the robot base frame).
    path
        The Cartesian P2P motion of the TCP.
    q_start
        Joint angles (rad) the robot is at, or was last commanded to, when the motion starts. It seeds the
        first inversion and so selects the configuration branch the whole motion stays on.
    cycle_s
        Controller cycle (s); the KUKA RSI cycle of the paper by default.
    speed_fraction
        Fraction of each joint's rated speed the commands may use, in (0, 1].
    per_cycle_ik
        Invert every cycle on its own with :meth:`RobotModel.ik` (the reference). By default the cycles are
        first solved all at once with :meth:`RobotModel.ik_batch`, to the same tolerances and limits, and
        only a motion it cannot vouch for (large, near a limit or a singularity) is inverted cycle by cycle.

    Returns
    -------
    JointMotionPlan
        ``K = ceil(t_exc / cycle_s)`` cycles; the last reference is the inverse kinematics of
        ``path.target``.

    Raises
    ------
    KinematicsError
        Before any motion, naming the robot, joint and time, if a planned pose is unreachable or singular,
        a reference is outside the joint limits, the path does not start where the robot is, or a
        velocity command exceeds ``speed_fraction`` times the joint's rated speed.
    """
    if not (math.isfinite(cycle_s) and cycle_s > 0.0):
        raise ValueError(f"cycle_s must be a positive number of seconds, got {cycle_s!r}")
    if not (0.0 < speed_fraction <= 1.0):
        raise ValueError(f"speed_fraction must be in (0, 1], got {speed_fraction!r}")
    n_cycles = max(1, math.ceil(path.t_exc_s / cycle_s - _CYCLE_COUNT_SLACK))
    times_s, profile = _timing(n_cycles, cycle_s, path.t_exc_s, path.orientation_profile)
    q0 = np.asarray(q_start, dtype=float)
    if not per_cycle_ik:
        compiled = _plan_compiled(robot, path, times_s, profile, q0, cycle_s, speed_fraction)
        if compiled is not None:
            return compiled
    q_ref = None if per_cycle_ik else _invert_batch(robot, path, profile, q0)
    if q_ref is None:
        q_ref = _invert(robot, path, times_s, q0)
    v_ff = (q_ref[1:] - q_ref[:-1]) / cycle_s
    _check_start(robot, q_ref[0], q0, cycle_s, speed_fraction)
    _check_positions(robot, q_ref, times_s)
    _check_speeds(robot, v_ff, times_s, path.t_exc_s, speed_fraction)
    return JointMotionPlan(times_s, q_ref, v_ff, cycle_s)


# (n_cycles, cycle_s, t_exc_s, orientation profile) -> (times_s, profile): every pseudostep of a test has
# the same timing, so its cycle times and path fractions are formed once (read-only, shared by the plans).
_TIMINGS: dict[tuple[int, float, float, str], tuple[Vector, Vector]] = {}


def _timing(n_cycles: int, cycle_s: float, t_exc_s: float, orientation: str) -> tuple[Vector, Vector]:
    """Cycle times (K+1,) (s) and the path fractions (K+1, 2) ``[sigma, s]`` at them, kept per timing."""
    key = (n_cycles, cycle_s, t_exc_s, orientation)
    cached = _TIMINGS.get(key)
    if cached is None:
        # Times from the integer cycle count, never a running float sum.
        times_s = np.arange(n_cycles + 1, dtype=float) * cycle_s
        tau = np.clip(times_s / t_exc_s, 0.0, 1.0)
        sigma = cubic_blend(tau)
        # The offsets from the start are linear in the translation and orientation fractions of the path.
        profile = np.stack([sigma, tau if orientation == "linear" else sigma], axis=1)
        times_s.flags.writeable = False
        profile.flags.writeable = False
        if len(_TIMINGS) > 64:  # a test uses one or two; never let it grow without bound
            _TIMINGS.clear()
        cached = _TIMINGS[key] = (times_s, profile)
    return cached


def _plan_compiled(robot: RobotModel, path: CartesianP2P, times_s: Vector, profile: Vector, q0: Vector,
                   cycle_s: float, speed_fraction: float) -> JointMotionPlan | None:
    """The plan in one compiled call (:func:`rpsdt_cosim.kernels.path.planned_joints`): sampling, the batch
    inversion and every check; None where it does not vouch for it (the numpy path then plans it, and
    raises what is wrong)."""
    inputs = kinematics_batch.compiled_plan_inputs(robot, profile)
    if inputs is None:
        return None
    start = kinematics_batch.chord_start(robot, q0)
    if start is None:
        return None
    seed, J0_inv, sigma0 = start
    q_start, q_arc_end, half_angle = path.arc
    allowed = robot.v_max * speed_fraction
    args = (profile, path.start.position_m, path.target.position_m, q_start, q_arc_end, half_angle,
            path.target.quat_wxyz, seed, J0_inv, *inputs, robot.q_min, robot.q_max, q0, allowed * cycle_s, allowed,
            cycle_s)
    q_ref, v_ff, ok, moved = planned_joints(*args)
    if not (ok and kinematics_batch.clear_of_singularities(robot, q_ref, seed, sigma0, moved)):
        return None
    return JointMotionPlan(times_s, q_ref, v_ff, cycle_s)


def _invert_batch(robot: RobotModel, path: CartesianP2P, profile: Vector, q_start: Vector) -> Vector | None:
    """All cycles' inverse kinematics at once, or None if :meth:`RobotModel.ik_batch` cannot vouch for them."""
    positions, quats = path.sample_fractions(profile[:, 0], profile[:, 1])
    # The last cycle is the exact target, as in _invert (sample() already returns it bit for bit).
    positions[-1], quats[-1] = path.target.position_m, path.target.quat_wxyz
    return kinematics_batch.ik_batch_columns(robot, _rotation_columns(quats), positions.T, q_start, profile)


# The rotation matrix of a unit quaternion (w, x, y, z), by columns (R00, R10, R20, R01, ...): entry
# base + scale * (q_i q_j + sign q_k q_l) with the products indexed 4 i + j, the very operations of
# quats_to_matrices (1 - 2 (y y + z z), 2 (x y + w z), ...), so the same numbers from a few calls.
_R_FIRST = np.array([10, 6, 7, 6, 5, 11, 7, 11, 5])
_R_SECOND = np.array([15, 3, 2, 3, 15, 1, 2, 1, 10])
_R_SIGN = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0, -1.0, 1.0])[:, None]
_R_SCALE = np.array([-2.0, 2.0, 2.0, 2.0, -2.0, 2.0, 2.0, 2.0, -2.0])[:, None]
_R_BASE = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])[:, None]


def _rotation_columns(quats_wxyz: Vector) -> Vector:
    """Rotation matrices of unit quaternions (m, 4) as columns (3, 3, m) (column, component, row), the
    layout :func:`.kinematics_batch.ik_batch_columns` takes."""
    qT = quats_wxyz.T
    products = (qT[:, None, :] * qT[None, :, :]).reshape(16, -1)
    pairs = products[_R_FIRST] + _R_SIGN * products[_R_SECOND]
    columns: Vector = (_R_BASE + _R_SCALE * pairs).reshape(3, 3, -1)
    return columns


def _invert(robot: RobotModel, path: CartesianP2P, times_s: Vector, q_start: Vector) -> Vector:
    """Inverse kinematics at every cycle, each warm-started from the previous ones."""
    positions, quats = path.sample(times_s)
    n_times = times_s.shape[0]
    q_ref = np.empty((n_times, robot.n_joints))
    seed = q_start
    for k in range(n_times):
        # The last cycle inverts the exact target, so the plan ends on it whatever the cycle rounding.
        target = path.target if k == n_times - 1 else Pose(positions[k], quats[k])
        try:
            q_ref[k] = robot.ik(target, seed)
        except KinematicsError as err:
            reason = str(err).removeprefix(f"{robot.name}: ")
            raise KinematicsError(
                f"{robot.name}: the planned motion fails at t = {times_s[k]:.3f} s of {path.t_exc_s:.3f} s "
                f"(cycle {k} of {n_times - 1}), before any motion: {reason}"
            ) from err
        # Linear extrapolation of the last two solutions: the seed is then O(cycle^2) from the answer and
        # one Newton iteration usually converges.
        seed = 2.0 * q_ref[k] - q_ref[k - 1] if k > 0 else q_ref[k]
    return q_ref


def _check_start(robot: RobotModel, q0: Vector, q_start: Vector, cycle_s: float, speed_fraction: float) -> None:
    # A first reference the robot could not reach within one cycle at full speed means the path does not
    # start where the robot is (or the seed picked another configuration branch).
    jump = np.abs(q0 - q_start)
    allowed = robot.v_max * speed_fraction * cycle_s
    bad = np.flatnonzero(jump > allowed)
    if bad.size:
        j = int(bad[0])
        raise KinematicsError(
            f"{robot.name}: the motion does not start where the robot is: {robot.joint_names[j]} would jump "
            f"from {math.degrees(q_start[j]):.3f} deg to {math.degrees(q0[j]):.3f} deg in the first cycle; "
            "start the path at fk(q_start) or pass the configuration the robot is in"
        )


def _check_positions(robot: RobotModel, q_ref: Vector, times_s: Vector) -> None:
    below = q_ref < robot.q_min
    above = q_ref > robot.q_max
    if below.any() or above.any():
        k, j = (int(i) for i in np.argwhere(below | above)[0])
        bound = robot.q_min[j] if below[k, j] else robot.q_max[j]
        raise KinematicsError(
            f"{robot.name}: {robot.joint_names[j]} would reach {math.degrees(q_ref[k, j]):.3f} deg at "
            f"t = {times_s[k]:.3f} s, beyond its limit of {math.degrees(bound):.3f} deg; move the target"
        )


def _check_speeds(robot: RobotModel, v_ff: Vector, times_s: Vector, t_exc_s: float, speed_fraction: float) -> None:
    ratio = np.abs(v_ff) / (robot.v_max * speed_fraction)
    if float(ratio.max()) <= 1.0:  # the usual case: no need to find where the worst one is
        return
    k, j = (int(i) for i in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
    worst = float(ratio[k, j])
    if worst > 1.0:
        # The joint path depends on t / t_exc only, so joint speeds scale as 1 / t_exc.
        raise KinematicsError(
            f"{robot.name}: the motion needs {robot.joint_names[j]} at "
            f"{math.degrees(abs(v_ff[k, j])):.1f} deg/s at t = {times_s[k]:.3f} s, above "
            f"{speed_fraction:g} x its rated {math.degrees(robot.v_max[j]):.1f} deg/s; lengthen t_exc_s to at "
            f"least about {t_exc_s * worst:.3f} s or shorten the motion"
        )
