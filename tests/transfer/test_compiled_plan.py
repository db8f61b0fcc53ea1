"""The joint plan in one compiled call (``command._plan_compiled``, ``kernels.path``) against the numpy
batch planner it stands in front of.

The kernel samples the path with the numpy path's operations in its order (the C library's ``sin`` in
both), so where it plans, the plan is the numpy path's to the bit; where it does not vouch (a check
fails, a motion too large for one Jacobian), it declines and the numpy path plans or raises as before.
"""

from __future__ import annotations

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import KinematicsError
from rpsdt_cosim.spatial import Pose, quat_from_axis_angle, quat_multiply
from rpsdt_cosim.transfer.robot import CartesianP2P, JointMotionPlan, RobotModel, command, plan_joint_motion

pytestmark = pytest.mark.skipif(not kernels.enabled(), reason="the compiled plan is a kernel")

H = 0.012
Q0 = np.radians([0.0, -25.8923, 136.1849, 0.0, -20.2926, 0.0])  # the drop test's KUKA over the ball


@pytest.fixture(scope="module")
def kuka() -> RobotModel:
    return RobotModel.load("kuka_kr5_sixx_r650", tool=Pose([0.0, 0.0, 0.05]))


def _path(robot: RobotModel, shift_m: float, turn_rad: float, profile: str, t_exc_s: float = 2.0) -> CartesianP2P:
    start = robot.fk(Q0)
    turn = quat_multiply(quat_from_axis_angle([0.2, 1.0, 0.3], turn_rad), start.quat_wxyz)
    target = Pose(start.position_m + shift_m * np.array([0.3, -0.5, -1.0]), turn)
    return CartesianP2P(start, target, t_exc_s, profile)  # type: ignore[arg-type]


def _numpy_plan(robot: RobotModel, path: CartesianP2P, q0: np.ndarray, speed: float = 1.0) -> JointMotionPlan:
    compiled = command._plan_compiled
    command._plan_compiled = lambda *args: None  # type: ignore[assignment]
    try:
        return plan_joint_motion(robot, path, q0, H, speed)
    finally:
        command._plan_compiled = compiled


@pytest.mark.parametrize(
    ("shift_m", "turn_rad", "profile"),
    [(2e-4, 0.0, "linear"), (2e-4, 0.0, "cubic"), (2e-4, 1e-3, "cubic"), (5e-3, 0.02, "linear"),
     (2e-4, 1e-7, "linear")],
    ids=["pseudostep", "pseudostep-cubic", "pseudostep-turning", "5mm-turning", "below-the-slerp-cutoff"],
)
def test_the_compiled_plan_is_the_numpy_plan_to_the_bit(kuka: RobotModel, shift_m: float, turn_rad: float,
                                                        profile: str) -> None:
    path = _path(kuka, shift_m, turn_rad, profile)
    planned = command._plan_compiled(kuka, path, *command._timing(167, H, 2.0, profile), Q0, H, 1.0)
    assert planned is not None
    want = _numpy_plan(kuka, path, Q0)
    np.testing.assert_array_equal(planned.times_s, want.times_s)
    np.testing.assert_array_equal(planned.q_ref, want.q_ref)
    np.testing.assert_array_equal(planned.v_ff, want.v_ff)
    assert not planned.q_ref.flags.writeable


def test_a_motion_too_large_for_one_jacobian_is_left_to_the_numpy_path(kuka: RobotModel) -> None:
    path = _path(kuka, 0.1, -0.2, "cubic")
    assert command._plan_compiled(kuka, path, *command._timing(167, H, 2.0, "cubic"), Q0, H, 1.0) is None
    np.testing.assert_array_equal(plan_joint_motion(kuka, path, Q0, H).q_ref, _numpy_plan(kuka, path, Q0).q_ref)


def test_a_too_fast_motion_is_declined_and_raises_the_numpy_paths_error(kuka: RobotModel) -> None:
    path = _path(kuka, 5e-3, 0.02, "linear", t_exc_s=0.05)  # 5 mm in 50 ms: fine for a joint at full speed
    times, profile = command._timing(5, H, 0.05, "linear")
    assert command._plan_compiled(kuka, path, times, profile, Q0, H, 1.0) is not None
    assert command._plan_compiled(kuka, path, times, profile, Q0, H, 0.02) is None  # 2 % of the rated speed
    with pytest.raises(KinematicsError, match="lengthen t_exc_s") as compiled_first:
        plan_joint_motion(kuka, path, Q0, H, 0.02)
    with pytest.raises(KinematicsError) as numpy_only:
        _numpy_plan(kuka, path, Q0, 0.02)
    assert str(compiled_first.value) == str(numpy_only.value)


def test_a_plan_that_does_not_start_where_the_robot_is_is_declined(kuka: RobotModel) -> None:
    path = _path(kuka, 2e-4, 0.0, "linear")
    elsewhere = Q0 + np.radians([0.0, 0.0, 0.0, 0.0, 0.0, 10.0])  # A6 10 deg off: > a cycle at 720 deg/s
    assert command._plan_compiled(kuka, path, *command._timing(167, H, 2.0, "linear"), elsewhere, H, 1.0) is None
    with pytest.raises(KinematicsError, match="does not start where the robot is"):
        plan_joint_motion(kuka, path, elsewhere, H)


def test_a_plan_past_a_joint_limit_is_declined(kuka: RobotModel) -> None:
    tight = RobotModel.load("kuka_kr5_sixx_r650", tool=Pose([0.0, 0.0, 0.05]))
    path = _path(tight, 5e-3, 0.02, "linear")
    plan = _numpy_plan(tight, path, Q0)
    moving = int(np.argmax(np.abs(plan.q_end - plan.q_start)))
    limit = 0.5 * (plan.q_start[moving] + plan.q_end[moving])  # half-way along the joint that moves most
    if plan.q_end[moving] > plan.q_start[moving]:
        tight.q_max = tight.q_max.copy()
        tight.q_max[moving] = limit
    else:
        tight.q_min = tight.q_min.copy()
        tight.q_min[moving] = limit
    assert command._plan_compiled(tight, path, *command._timing(167, H, 2.0, "linear"), Q0, H, 1.0) is None
    with pytest.raises(KinematicsError, match="beyond its limit"):
        plan_joint_motion(tight, path, Q0, H)

