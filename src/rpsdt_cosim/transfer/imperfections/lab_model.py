"""The imperfect lab as the emulator uses it: where the specimens really are, what the sensor really sees.

:class:`LabImperfections` sits between the controller's motor positions and the specimens: per robot the
backlash and compliance of :mod:`.joints`, the perturbed kinematics and frames of :mod:`.calibration`,
the touch-off registration; for the sensor the payload's weight (:mod:`.payload`) and the cross-talk and
drift of :mod:`.ft`.  Per motion, :meth:`begin_motion` fixes the Jacobians and gravity torques at the
motion's target (over one pseudostep the joints move by well under 1e-2 rad, so they change < 1 %).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from rpsdt_cosim.spatial import Pose, PoseBatch, cross3, cross_rows
from rpsdt_cosim.transfer.imperfections.budget import ErrorBudget
from rpsdt_cosim.transfer.imperfections.calibration import perturbed_robot, small_pose
from rpsdt_cosim.transfer.imperfections.ft import FtErrors
from rpsdt_cosim.transfer.imperfections.joints import Backlash, compliance_deflection, encode
from rpsdt_cosim.transfer.imperfections.payload import GRAVITY_LAB, Payload, estimated
from rpsdt_cosim.transfer.imperfections.robots import ROBOT_ERROR_DATA, RobotErrorData
from rpsdt_cosim.transfer.robot import RobotModel

Vector = np.ndarray


class StationLike(Protocol):
    name: str
    model: RobotModel
    base_lab: Pose
    carries: str
    joints: slice


@dataclass
class _Robot:
    """One robot's error sources and what ``begin_motion`` fixed for the motion under way."""

    station: StationLike
    data: RobotErrorData
    true_model: RobotModel
    base_true: Pose
    tool_error: Pose
    backlash: Backlash | None
    stiffness: Vector | None
    offset_lab: Vector
    payload_tcp: Payload | None  # weight carried beyond the flange, CG in the TCP frame
    jacobian: Vector
    R_base_tcp: Vector
    gravity_nm: Vector


class LabImperfections:
    """Error sources of the robots and the sensor for one emulated lab (see the module docstring)."""

    def __init__(self, budget: ErrorBudget, stations: Sequence[StationLike], q_start: Vector,
                 payloads: dict[str, Payload], pose_b_sensor: Pose) -> None:
        self.budget = budget
        rng = np.random.default_rng(budget.seed)
        self.robots: list[_Robot] = []
        self.pose_b_sensor = pose_b_sensor
        for st in stations:
            data = ROBOT_ERROR_DATA[st.model.name]
            q0 = np.asarray(q_start[st.joints], dtype=float)
            true_model = st.model
            if budget.on("calibration"):
                true_model = perturbed_robot(st.model, rng, budget.calibration_pos_m, budget.calibration_rot_rad)
            base_err, tool_err = Pose(), Pose()
            if budget.on("frames"):
                base_err = small_pose(rng, budget.frame_pos_m, budget.frame_rot_rad)
                tool_err = small_pose(rng, budget.frame_pos_m, budget.frame_rot_rad)
            backlash = (Backlash(np.asarray(data.backlash_rad) * budget.backlash_scale, q0)
                        if budget.on("backlash") else None)
            stiffness = (np.asarray(data.stiffness_nm_per_rad) * budget.stiffness_scale
                         if budget.on("compliance") else None)
            payload = payloads.get(st.name)
            robot = _Robot(st, data, true_model, st.base_lab @ base_err, tool_err, backlash, stiffness,
                           np.zeros(3), payload, np.zeros((6, st.model.n_joints)), np.eye(3),
                           np.zeros(st.model.n_joints))
            # Touch-off at the start pose: the position offset there is measured and absorbed.
            nominal0 = (st.base_lab @ st.model.fk(q0)).position_m
            robot.offset_lab = self._true_batch(robot, q0[None, :]).position_m[0] - nominal0
            self.robots.append(robot)
        carrier_b = next((r for r in self.robots if r.station.carries == "b"), None)
        self._sensor_robot = carrier_b
        tcp_payload = payloads.get(carrier_b.station.name) if carrier_b is not None else None
        self.payload_sensor: Payload | None = None
        self.payload_estimate: Payload | None = None
        if tcp_payload is not None and tcp_payload.mass_kg > 0.0 and budget.on("payload"):
            # Given with its CG in the specimen (TCP) frame; the sensor sees it about its own origin.
            sensor_b = pose_b_sensor.inverse()
            c = sensor_b.rotation @ np.asarray(tcp_payload.cg_sensor_m) + sensor_b.position_m
            sensor_payload = Payload(tcp_payload.mass_kg, (float(c[0]), float(c[1]), float(c[2])))
            self.payload_sensor = sensor_payload
            self.payload_estimate = estimated(sensor_payload, budget.payload_mass_error, budget.payload_cg_error_m, rng)
        self.ft = FtErrors(rng, budget.ft_crosstalk_std if budget.on("ft_crosstalk") else 0.0,
                           budget.ft_drift_force_n_per_h if budget.on("ft_drift") else 0.0,
                           budget.ft_drift_torque_nm_per_h if budget.on("ft_drift") else 0.0)
        self.encoder_resolution_rad = (min(r.data.encoder_resolution_rad for r in self.robots)
                                       if budget.on("encoder") and self.robots else 0.0)
        # The deflection solver's gain of wrench on deflecting wrench, carried from motion to motion.
        self.deflection_gain = np.zeros((6, 6))
        # What transfer.imperfections.fused_ball built for this lab once: (specimen, pose of A, arrays).
        self.fused_cache: tuple[object, Pose, tuple[Vector, ...]] | None = None
        # What transfer.imperfections.fused_probe built for this lab once: (specimen's contact, arrays).
        self.fused_probe_cache: tuple[object, tuple[Any, ...]] | None = None
        self._R_tare_true = np.eye(3)
        self._R_tare_nominal = np.eye(3)
        if carrier_b is not None:
            q0b = np.asarray(q_start[carrier_b.station.joints], dtype=float)
            self._R_tare_true = self._true_batch(carrier_b, q0b[None, :]).rotation[0] @ pose_b_sensor.rotation
            nominal_b = carrier_b.station.base_lab @ carrier_b.station.model.fk(q0b)
            self._R_tare_nominal = nominal_b.rotation @ pose_b_sensor.rotation
        self.begin_motion(np.asarray(q_start, dtype=float))

    # -- per motion ----------------------------------------------------------------------------------------
    def begin_motion(self, q_target: Vector) -> None:
        """Fix the Jacobians, TCP rotations and gravity torques at the motion's target joints (rad)."""
        for r in self.robots:
            q = np.asarray(q_target[r.station.joints], dtype=float)
            model = r.station.model
            r.jacobian = model.jacobian(q)
            r.R_base_tcp = model.fk(q).rotation
            r.gravity_nm = np.array(pin.computeGeneralizedGravity(model._model, model._data, q), dtype=float)

    # -- where the specimens are ---------------------------------------------------------------------------
    def _true_batch(self, r: _Robot, q_link: Vector) -> PoseBatch:
        poses = r.true_model.fk_batch(q_link).premultiplied(r.base_true)
        if np.any(r.tool_error.quat_wxyz[1:]) or np.any(r.tool_error.position_m):
            poses = poses.postmultiplied(r.tool_error)
        return PoseBatch(poses.rotation, poses.position_m - r.offset_lab)

    def external_wrench_rows(self, r: _Robot, wrench_b_rows: Vector, rel_a_b: Pose) -> Vector:
        """The contact wrench on ``r``'s specimen (m, 6), in its base axes about its TCP."""
        W = np.asarray(wrench_b_rows, dtype=float).reshape(-1, 6)
        if r.station.carries == "a":  # the reaction, moved from B's origin to A's (rel = T_A_B)
            Rr, t = rel_a_b.rotation, rel_a_b.position_m
            f = W[:, :3] @ Rr.T
            m = W[:, 3:] @ Rr.T + cross_rows(t, f)
            W = -np.hstack((f, m))
        R = r.R_base_tcp
        return np.hstack((W[:, :3] @ R.T, W[:, 3:] @ R.T))

    def specimen_batches(self, q_rows: Vector, wrench_prev_b: Vector, rel_a_b: Pose,
                         fixed: dict[str, Pose], advance: bool) -> tuple[PoseBatch, PoseBatch]:
        """Lab poses of A and B at motor positions ``q_rows`` (m, N), each row deflected by the wrench of the
        row before (``wrench_prev_b`` (m, 6), on B in B's frame): the structure yields within a cycle."""
        m = q_rows.shape[0]
        poses = {key: PoseBatch.repeat(pose, m) for key, pose in fixed.items()}
        for r in self.robots:
            q = q_rows[:, r.station.joints]
            if r.backlash is not None:
                q = r.backlash.apply(q, advance)
            if r.stiffness is not None:
                q = q + compliance_deflection(r.jacobian, self.external_wrench_rows(r, wrench_prev_b, rel_a_b),
                                              r.stiffness)
            poses[r.station.carries] = self._true_batch(r, q)
        return poses["a"], poses["b"]

    # -- what the sensor sees -------------------------------------------------------------------------------
    def sensor_input(self, contact_sensor_rows: Vector, pose_b_rows: PoseBatch, t_lab_rows: Vector) -> Vector:
        """True sensor-frame wrenches (m, 6) before noise: contact, weight change since the tare, cross-talk, drift."""
        rows = np.asarray(contact_sensor_rows, dtype=float)
        if self.payload_sensor is not None:
            R_sensor = pose_b_rows.rotation @ self.pose_b_sensor.rotation
            rows = rows + self.payload_sensor.change_since_tare(R_sensor, self._R_tare_true)
        return self.ft.apply(rows, t_lab_rows)

    def compensation(self, R_lab_b_nominal: Vector) -> Vector:
        """The weight change the lab subtracts (6,), from its estimate at the orientation it believes in."""
        if self.payload_estimate is None:
            return np.zeros(6)
        R_sensor = R_lab_b_nominal @ self.pose_b_sensor.rotation
        out: Vector = self.payload_estimate.change_since_tare(R_sensor[None], self._R_tare_nominal)[0]
        return out

    def true_weight_change(self, R_lab_b_true: Vector) -> Vector:
        """The weight change really on the sensor (6,) at a true orientation of B."""
        if self.payload_sensor is None:
            return np.zeros(6)
        R_sensor = R_lab_b_true @ self.pose_b_sensor.rotation
        out: Vector = self.payload_sensor.change_since_tare(R_sensor[None], self._R_tare_true)[0]
        return out

    # -- joint loads ----------------------------------------------------------------------------------------
    def joint_torques(self, wrench_b_rows: Vector, rel_a_b: Pose) -> Vector:
        """Motor torques (m, N) holding the arms against gravity, the payload and the contact wrench."""
        W = np.asarray(wrench_b_rows, dtype=float).reshape(-1, 6)
        out = []
        for r in self.robots:
            ext = self.external_wrench_rows(r, W, rel_a_b)
            if r.payload_tcp is not None:
                ext = ext + weight_at_tcp(r)
            out.append(r.gravity_nm[None, :] - ext @ r.jacobian)
        return np.hstack(out) if out else np.zeros((W.shape[0], 0))

    @property
    def ratings_nm(self) -> Vector:
        return np.concatenate([np.asarray(r.data.torque_rating_nm) for r in self.robots])

    @property
    def joint_labels(self) -> list[str]:
        return [f"{r.station.name} A{j + 1}" for r in self.robots for j in range(r.station.model.n_joints)]

    def encoded(self, q: Vector) -> Vector:
        return encode(q, self.encoder_resolution_rad)

    # -- checkpoints ----------------------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        return {"backlash": [r.backlash.state() if r.backlash is not None else None for r in self.robots],
                "deflection_gain": self.deflection_gain.tolist()}

    def restore(self, state: dict[str, Any]) -> None:
        if "deflection_gain" in state:  # a checkpoint from before the secant solver: plain first passes
            self.deflection_gain = np.array(state["deflection_gain"], dtype=float)
        for r, link in zip(self.robots, state["backlash"], strict=True):
            if r.backlash is not None and link is not None:
                r.backlash.restore(link)


def weight_at_tcp(r: _Robot) -> Vector:
    """The payload's weight as a wrench at the TCP (1, 6), base axes (payload CG given in the TCP frame)."""
    assert r.payload_tcp is not None
    g_base = r.station.base_lab.rotation.T @ GRAVITY_LAB
    f = r.payload_tcp.mass_kg * g_base
    arm = r.R_base_tcp @ np.asarray(r.payload_tcp.cg_sensor_m, dtype=float)
    return np.hstack((f, cross3(arm, f)))[None, :]
