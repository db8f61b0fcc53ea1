"""The robots in the Foxglove scene of a short emulated drop test, decoded from run.mcap: every link frame is
Pinocchio's forward kinematics of the joint angles logged on /lab/joints, the KUKA's plate covers the
simulated plate, and the contact point lies on the plate's lower face, on the squeezed ball's axis."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_foxglove_scene import _read  # the mcap + protobuf reader of the scene test

from rpsdt_cosim.runner import load_checked
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.robot.kinematics import RobotModel

ROOT = Path(__file__).resolve().parents[2]
D = 0.067  # the ball's diameter (scenarios/droptest.toml)
#: Link frames against Pinocchio: both sides are double-precision FK of the same angles, so 1 nm is rounding.
FK_TOL_M = 1e-9
#: The contact point against the surfaces it must lie on: closed-form geometry, rounding only.
SURFACE_TOL_M = 1e-9


@pytest.fixture(scope="module")
def drop(drop_run: Path) -> tuple[Path, Any]:
    return drop_run, load_checked(ROOT / "scenarios" / "droptest.toml")  # its robot, as the run had it


def _pose(tf: Any) -> Pose:
    t, q = tf.translation, tf.rotation
    return Pose([t.x, t.y, t.z], [q.w, q.x, q.y, q.z])


def test_link_frames_are_the_forward_kinematics_of_the_logged_joints(drop: tuple[Path, Any]) -> None:
    out, sc = drop
    names, messages = _read(out / "run.mcap")
    assert names["/lab/joints"] == "rpsdt.LabJoints"
    joints = dict(messages["/lab/joints"])
    assert len(messages["/lab/joints"]) == len(messages["/pseudostep"]) + 1  # every pseudostep, and t = 0
    spec = sc.transfer.robots[0]
    model = RobotModel.load(spec.model, tool=spec.tool_pose)
    checked, moved = 0, []
    for t, msg in messages["/foxglove/tf"]:
        frames = {tf.child_frame_id: tf for tf in msg.transforms}
        if "lab/kuka/link_6" not in frames:
            continue
        q = np.array(joints[t]["kuka"])  # the joints logged at the same time as these frames
        for link, want in model.link_poses(q).items():
            got = _pose(frames[f"lab/kuka/{link}"])
            assert frames[f"lab/kuka/{link}"].parent_frame_id == "lab/kuka/base"
            np.testing.assert_allclose(got.position_m, want.position_m, atol=FK_TOL_M, rtol=0)
            assert abs(abs(float(np.dot(got.quat_wxyz, want.quat_wxyz))) - 1.0) < 1e-12
        np.testing.assert_allclose(_pose(frames["lab/kuka/tcp"]).position_m, model.fk(q).position_m,
                                   atol=FK_TOL_M, rtol=0)
        checked += 1
        moved.append(q.copy())
    assert checked > 10
    assert np.ptp(np.array(moved), axis=0).max() > 0.01  # the robot moves (rad) as the plate comes down


def _frames_at_pseudosteps(messages: dict[str, Any], child: str) -> Iterator[tuple[dict[str, Any], dict[str, Pose]]]:
    """At each transform message that places ``child`` at a pseudostep's time: that pseudostep's message and
    every frame's latest pose relative to its parent (the frames accumulate over the log, as a viewer's do)."""
    steps = dict(messages["/pseudostep"])
    parent: dict[str, Pose] = {}
    for t, msg in messages["/foxglove/tf"]:
        for tf in msg.transforms:
            parent[tf.child_frame_id] = _pose(tf)
        if child in {tf.child_frame_id for tf in msg.transforms} and t in steps:
            yield steps[t], parent


def test_the_robot_carries_its_plate_onto_the_simulated_one(drop: tuple[Path, Any]) -> None:
    out, _ = drop
    _, messages = _read(out / "run.mcap")
    worst, n = 0.0, 0
    for step, parent in _frames_at_pseudosteps(messages, "lab/kuka/tcp"):
        tcp_sim = parent["lab"] @ parent["lab/kuka/base"] @ parent["lab/kuka/tcp"]
        # At geometric scale 1 the lab's ball sits on the simulated ball (the sim frame): the plate the
        # robot holds is where the pseudostep says it reached, up to the error budget the nominal
        # kinematics drawn here do not know (this scenario's tracking error: 122 um).
        reached = Pose.from_list(step["achieved"])
        worst = max(worst, float(np.linalg.norm(tcp_sim.position_m - reached.position_m)))
        n += 1
    print(f"\nlab TCP against the reached plate: worst {worst * 1e6:.1f} um over {n} frames")
    assert n > 10 and worst < 0.3e-3


def test_contact_point_on_the_plate_face_and_the_ball_axis(drop: tuple[Path, Any]) -> None:
    out, _ = drop
    _, messages = _read(out / "run.mcap")
    plate = dict(messages["/substructure/plate"])
    contact = dict(messages["/contact"])
    found = 0
    for t, msg in messages["/foxglove/scene"]:
        entities = {e.id: e for e in msg.entities}
        if "contact" not in entities:
            continue
        e = entities["contact"]
        assert e.frame_id == "body/plate"
        p = e.spheres[0].pose.position  # in the plate's frame: the centre of its lower face
        z = plate[t]["z"]
        assert abs(p.z) < SURFACE_TOL_M  # on the plate's lower face
        assert np.hypot(p.x, p.y) < SURFACE_TOL_M  # on the ball's vertical axis
        # ... and so on the squeezed ball's top: the gap is z - D, the ball's top at z.
        assert contact[t]["gap_m"] == pytest.approx(z - D, abs=1e-12)
        arrow = entities["wrench"].arrows
        if arrow:  # the force arrow starts at the contact point
            a = arrow[0].pose.position
            assert (a.x, a.y, a.z) == pytest.approx((p.x, p.y, p.z), abs=1e-15)
        found += 1
    assert found > 3


def test_two_robots_realise_the_reached_relative_pose_at_lab_scale(aar_run: Path) -> None:
    # AAR: the KUKA carries the probe (A), the ABB the drogue (B), each taking half the motion, at 1/5 scale.
    _, messages = _read(aar_run / "run.mcap")
    worst, n = 0.0, 0
    for step, parent in _frames_at_pseudosteps(messages, "lab/abb/link_6"):
        assert {f"lab/{r}/link_{k}" for r in ("kuka", "abb") for k in range(1, 7)} <= set(parent)
        assert "lab/abb/sensor" in parent and "lab/kuka/sensor" not in parent  # the F/T sensor is under the drogue
        a = parent["lab/kuka/base"] @ parent["lab/kuka/tcp"]
        b = parent["lab/abb/base"] @ parent["lab/abb/tcp"]
        reached = Pose.from_list(step["achieved"])
        worst = max(worst, float(np.linalg.norm((a.inverse() @ b).position_m - 0.2 * reached.position_m)))
        n += 1
    print(f"\nAAR: lab TCPs against the reached relative pose x 0.2: worst {worst * 1e6:.1f} um over {n} frames")
    # The error budget the nominal kinematics do not know: this run's tracking error is a few hundred um
    # at full scale, a fifth of that in the lab.
    assert n > 10 and worst < 0.5e-3
