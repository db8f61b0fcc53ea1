"""``EmulatedTransfer``: the robot lab in software, behind the ``TransferSystem`` protocol.

One pseudostep runs as it would in the lab (paper Sections II.B-C):

1. the setup maps the demanded relative pose into the lab (scale, split between the robots);
2. each robot's Cartesian P2P motion (cubic translation, SLERP orientation) is inverted into joint
   references every 12 ms cycle; reach, joint limits, speeds and the SSLC workspace are all checked
   before the first command;
3. the RSI controller emulator executes the joint velocity commands with its 120 ms dead time and
   tracking dynamics for t_exc, then settles for t_s with the error-compensation gain K = 1;
4. every cycle the specimens are loaded at the pose the robots actually reached, and every F/T sample of
   the cycle is checked by the SSLC (a violation stops the robots within that sample's cycle);
5. the wrench is the mean of the sensor's averaging window at the end of t_s.

All robots share one controller emulator over their stacked joints, so they move in lockstep on the
same 12 ms clock, as two RSI channels driven by one soft-real-time task would.

Steps 3-4 run a whole motion at a time by default (``_BatchMonitor`` with ``execute_batch``): the
controller's cycles, then for all of them the poses reached, the specimen (its law still stepped cycle by
cycle, in order), the sensor stream and the check of every sample. The first sample over a limit stops
the robot at its cycle exactly as the cycle-by-cycle reference (``_MotionMonitor`` with ``execute``,
``vectorised = False``) does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rpsdt_cosim.errors import SafetyStop, TransferError
from rpsdt_cosim.scenario.transfer_tables import ControllerSettings
from rpsdt_cosim.spatial import Pose, PoseBatch, Wrench
from rpsdt_cosim.transfer.controller import ControllerConfig, MotionResult, RsiControllerEmulator
from rpsdt_cosim.transfer.emulated_monitors import _BatchMonitor, _MotionMonitor
from rpsdt_cosim.transfer.imperfections import IDEAL, SOURCES, ErrorBudget, JointLoadLog, LabImperfections, Payload
from rpsdt_cosim.transfer.motion_tail import TailConstants
from rpsdt_cosim.transfer.protocol import DaqReading, TrialDemand
from rpsdt_cosim.transfer.robot import CartesianP2P, JointMotionPlan, RobotModel, plan_joint_motion
from rpsdt_cosim.transfer.sensor import FtSensor
from rpsdt_cosim.transfer.setup import LabSetup
from rpsdt_cosim.transfer.specimen.lab_specimen import LabSpecimen
from rpsdt_cosim.transfer.sslc import Sslc, SslcState, safe_stop_message

#: Speed of a repositioning move (standoff, retract) when it is longer than t_exc allows (m/s).
REPOSITION_SPEED_M_S = 0.05
_ERROR_MAXIMA = ("apparent_error_m", "apparent_error_deg", "compensation_error_sim_n")


@dataclass
class RobotStation:
    """One robot in the lab: its model (TCP = the specimen frame it carries) and base pose."""

    name: str
    model: RobotModel
    base_lab: Pose
    carries: str  # "a" or "b"
    joints: slice


@dataclass(frozen=True)
class EmulationTiming:
    t_exc_s: float
    t_s_s: float
    orientation_profile: str
    standoff_m: float


class EmulatedTransfer:
    """The emulated lab: robots, RSI controller, SSLC, F/T sensor and specimens (see module docstring)."""

    #: Run each motion at once (``execute_batch``, ``_BatchMonitor``); False: the cycle-by-cycle reference.
    vectorised: bool = True
    #: Plan by inverting every cycle on its own (the reference planner) instead of all cycles at once.
    per_cycle_ik: bool = False

    def __init__(
        self,
        setup: LabSetup,
        specimen: LabSpecimen,
        robots: list[RobotStation],
        controller: ControllerConfig,
        sensor: FtSensor,
        sslc: Sslc,
        timing: EmulationTiming,
        q_start: np.ndarray,
        budget: ErrorBudget = IDEAL,
        payloads: dict[str, Payload] | None = None,
    ) -> None:
        self.setup_map, self.specimen, self.robots = setup, specimen, robots
        self.cfg, self.sensor, self.sslc, self.timing = controller, sensor, sslc, timing
        self.controller = RsiControllerEmulator(controller, q_start)
        self._q_cmd = np.array(q_start, dtype=float)  # last commanded joint target: seeds the next plan
        self._carrier = {r.carries: r for r in robots}
        self._base_inverse = {r.name: r.base_lab.inverse() for r in robots}  # T_base_lab, fixed
        b_robot = self._carrier.get("b")
        # Sensor frame relative to specimen B: the sensor sits on the flange of B's robot.
        t_flange_b = b_robot.model.tool if b_robot is not None else Pose()
        self._pose_sensor_b = sensor.pose_flange_sensor.inverse() @ t_flange_b
        self._pose_b_sensor = self._pose_sensor_b.inverse()
        self._imp = LabImperfections(budget, robots, np.asarray(q_start, dtype=float), payloads or {},
                                     self._pose_b_sensor)
        self._imp_poses = any(budget.on(s) for s in ("compliance", "backlash", "calibration", "frames"))
        self._imp_sensor = (any(budget.on(s) for s in ("ft_crosstalk", "ft_drift"))
                            or self._imp.payload_sensor is not None)
        lim0 = sslc.limits
        self._loads = JointLoadLog(self._imp.joint_labels, self._imp.ratings_nm, lim0.joint_torque_warn_fraction,
                                   lim0.joint_torque_stop_fraction)
        self._last_wrench_b = np.zeros(6)  # the contact wrench on B of the last cycle (deflects the next)
        self._rel_target = Pose()
        self.error_rows: list[dict[str, Any]] = []  # per trial: true and apparent error, compensation error
        self._err_max = dict.fromkeys(_ERROR_MAXIMA, 0.0)  # their maxima over the run (checkpointed)
        rate = sensor.params.sample_rate_hz
        self._samples_per_cycle = round(rate * controller.cycle_s)
        if abs(self._samples_per_cycle - rate * controller.cycle_s) > 1e-9:
            raise TransferError(f"sensor rate {rate} Hz is not a whole number of samples per {controller.cycle_s} s "
                                "cycle; choose a rate that is")
        self._fixed = {"a": setup.meeting_frame_lab, "b": setup.meeting_frame_lab}
        self._lab_time_s = 0.0
        self._t0_lab = 0.0
        self._in_phase = False
        self._stop_message = ""
        self._daq: DaqReading | None = None
        self._last_force_dir_a = np.zeros(3)
        lim = sslc.limits
        # Squared magnitude limits, a relative 1e-9 inside: what _clearly_within_limits lets pass unchecked.
        self._clear_force2 = (lim.max_force_n * (1.0 - 1e-9)) ** 2
        self._clear_torque2 = (lim.max_torque_nm * (1.0 - 1e-9)) ** 2
        self._tail_constants: TailConstants | None = None  # transfer.motion_tail's, built on the first motion

    # -- poses ------------------------------------------------------------------------------------------
    def _specimen_poses(self, q: np.ndarray) -> tuple[Pose, Pose]:
        poses = dict(self._fixed)
        for r in self.robots:
            poses[r.carries] = r.base_lab @ r.model.fk(q[r.joints])
        return poses["a"], poses["b"]

    def _specimen_pose_batches(self, q: np.ndarray) -> tuple[PoseBatch, PoseBatch]:
        """Lab poses of both specimens at every row of joint positions ``q`` (m, n)."""
        m = q.shape[0]
        poses = {key: PoseBatch.repeat(pose, m) for key, pose in self._fixed.items()}
        for r in self.robots:
            poses[r.carries] = r.model.fk_batch(q[:, r.joints]).premultiplied(r.base_lab)
        return poses["a"], poses["b"]

    def _clearly_within_limits(self, samples: np.ndarray) -> np.ndarray:
        """Per sample (n, 6): within every SSLC wrench limit by more than rounding could blur (else False)."""
        lim = self.sslc.limits
        sq = samples * samples  # column sums below: numpy's strided sum(axis=...) is several times slower
        force2, torque2 = sq[:, 0] + sq[:, 1] + sq[:, 2], sq[:, 3] + sq[:, 4] + sq[:, 5]
        ok: np.ndarray = (force2 <= self._clear_force2) & (torque2 <= self._clear_torque2)
        if lim.max_force_axis_n is not None:
            ok &= np.all(np.abs(samples[:, :3]) <= np.asarray(lim.max_force_axis_n), axis=1)
        if lim.max_torque_axis_nm is not None:
            ok &= np.all(np.abs(samples[:, 3:]) <= np.asarray(lim.max_torque_axis_nm), axis=1)
        return ok

    def _block_within_limits(self, block: np.ndarray) -> bool:
        lim = self.sslc.limits
        f = np.einsum("ij,ij->i", block[:, :3], block[:, :3])
        m = np.einsum("ij,ij->i", block[:, 3:], block[:, 3:])
        ok = bool(np.all(f <= lim.max_force_n**2) and np.all(m <= lim.max_torque_nm**2))
        if ok and lim.max_force_axis_n is not None:
            ok = bool(np.all(np.abs(block[:, :3]) <= np.asarray(lim.max_force_axis_n)))
        if ok and lim.max_torque_axis_nm is not None:
            ok = bool(np.all(np.abs(block[:, 3:]) <= np.asarray(lim.max_torque_axis_nm)))
        return ok

    # -- motions ----------------------------------------------------------------------------------------
    def _plan(self, targets: dict[str, Pose], duration_s: float) -> tuple[JointMotionPlan, list[Pose]]:
        plans, tcp_lab = [], []
        for r in self.robots:
            q0 = self._q_cmd[r.joints]
            start = r.model.fk(q0)
            target = self._base_inverse[r.name] @ targets[r.carries]
            path = CartesianP2P(start, target, duration_s, self.timing.orientation_profile)  # type: ignore[arg-type]
            plans.append(plan_joint_motion(r.model, path, q0, self.cfg.cycle_s, per_cycle_ik=self.per_cycle_ik))
            tcp_lab += [r.base_lab @ start, r.base_lab @ path.pose_at(duration_s / 2), targets[r.carries]]
        first = plans[0]
        if len(plans) == 1:
            return first, tcp_lab
        q_ref = np.hstack([p.q_ref for p in plans])
        v_ff = np.hstack([p.v_ff for p in plans])
        return JointMotionPlan(first.times_s, q_ref, v_ff, first.cycle_s), tcp_lab

    def _move(
        self, targets: dict[str, Pose], duration_s: float, advance: bool
    ) -> tuple[MotionResult, _MotionMonitor | _BatchMonitor]:
        plan, tcp_lab = self._plan(targets, duration_s)
        self._imp.begin_motion(np.asarray(plan.q_ref[-1]))
        self._rel_target = targets["a"].inverse() @ targets["b"]
        verdict = self.sslc.begin_pseudostep(tcp_lab, self._lab_time_s)
        if not verdict.ok:
            raise SafetyStop(verdict.stop_message("the motion was refused before it started"))
        self._t0_lab = self._lab_time_s - self.controller.t_lab_s
        monitor: _MotionMonitor | _BatchMonitor
        if self.vectorised:
            monitor = _BatchMonitor(self, plan.v_ff.shape[0], advance)
            result = self.controller.execute_batch(plan, self.timing.t_s_s, monitor)
        else:
            monitor = _MotionMonitor(self, plan.v_ff.shape[0], self.controller.cycle, advance)
            result = self.controller.execute(plan, self.timing.t_s_s, monitor)
        self._lab_time_s += result.lab_time_s
        self._q_cmd = np.array(plan.q_ref[-1])
        tau = monitor.torque_array()
        if tau.size:
            self._loads.record(self._lab_time_s, tau, tau[-1], {})
        if result.stopped_early:
            raise SafetyStop(self._stop_message or safe_stop_message(self._lab_time_s, "the motion stopped early"))
        self.sslc.settled(self._lab_time_s)
        return result, monitor

    def _reposition_time(self, targets: dict[str, Pose]) -> float:
        a, b = self._specimen_poses(self.controller.q_rad)
        dist = max(a.distance_to(targets["a"])[0], b.distance_to(targets["b"])[0])
        return max(self.timing.t_exc_s, math.ceil(dist / REPOSITION_SPEED_M_S / self.cfg.cycle_s) * self.cfg.cycle_s)

    def _standoff_targets(self, rel_lab: Pose) -> dict[str, Pose]:
        """The relative pose backed off by the standoff along the approach direction (in A's frame)."""
        direction: np.ndarray = self._last_force_dir_a
        if not np.any(direction):
            direction = rel_lab.position_m
        norm = float(np.linalg.norm(direction))
        if norm < 1e-12:
            direction, norm = np.array([0.0, 0.0, 1.0]), 1.0
        backed = Pose(rel_lab.position_m + self.timing.standoff_m * direction / norm, rel_lab.quat_wxyz)
        a, b = self.setup_map.specimen_poses(backed)
        return {"a": a, "b": b}

    def _finish_move(self) -> None:
        self.sslc.measured(self._lab_time_s)

    # -- protocol ---------------------------------------------------------------------------------------
    def setup(self) -> None:
        self.sensor.tare()

    def close(self) -> None:
        return None

    def set_trial(self, demand: TrialDemand) -> None:
        rel_lab = self.setup_map.relative_to_lab(demand.pose_a_b_sim)
        pose_a, pose_b = self.setup_map.specimen_poses(rel_lab)
        targets = {"a": pose_a, "b": pose_b}
        lab_before = self._lab_time_s
        if not self._in_phase:
            # Enter every contact phase from a standoff along the approach, never through the specimen.
            standoff = self._standoff_targets(rel_lab)
            self._move(standoff, self._reposition_time(standoff), advance=True)
            self._finish_move()
            self._in_phase = True
        _result, monitor = self._move(targets, self.timing.t_exc_s, advance=True)
        measured = self.sensor.measure_static_array(monitor.settle_array())
        self._finish_move()
        q_seen = self._imp.encoded(self.controller.q_rad)  # what the lab PC knows of its joints
        seen_a, seen_b = self._specimen_poses(q_seen)
        comp_error = np.zeros(6)
        if self._imp.payload_estimate is not None:
            compensation = self._imp.compensation(seen_b.rotation)
            measured = Wrench.from_array(measured.as_array() - compensation)
            last_b = getattr(monitor, "last_poses", None)
            true_b = last_b[1] if last_b is not None else seen_b
            comp_error = self._imp.true_weight_change(true_b.rotation) - compensation
        wrench_b_lab = measured.expressed_in(self._pose_b_sensor)
        if wrench_b_lab.force_magnitude_n > 5.0 * self.sensor.params.force_noise_std_n:
            self._last_force_dir_a = pose_a.rotation.T @ (pose_b.rotation @ wrench_b_lab.force_n)
        last = getattr(monitor, "last_poses", None)  # the batch path has them from its last cycle already
        ach_a, ach_b = last if last is not None else self._specimen_poses(self.controller.q_rad)
        rel_achieved = ach_a.inverse() @ ach_b
        err_m, err_rad = rel_achieved.distance_to(rel_lab)
        app_m, app_rad = (seen_a.inverse() @ seen_b).distance_to(rel_lab)
        comp_b = Wrench.from_array(comp_error).expressed_in(self._pose_b_sensor)
        self.error_rows.append({
            "sim_time_s": demand.sim_time_s, "tracking_error_m": err_m, "tracking_error_deg": math.degrees(err_rad),
            "apparent_error_m": app_m, "apparent_error_deg": math.degrees(app_rad),
            "compensation_error_lab_n": comp_b.force_magnitude_n,
            "compensation_error_sim_n": self.setup_map.wrench_to_sim(comp_b).force_magnitude_n,
            "force_lab_n": wrench_b_lab.force_magnitude_n,
        })
        for key in _ERROR_MAXIMA:
            self._err_max[key] = max(self._err_max[key], float(self.error_rows[-1][key]))
        self._daq = DaqReading(
            wrench_b_sim=self.setup_map.wrench_to_sim(wrench_b_lab),
            wrench_sensor_lab=measured,
            pose_achieved_a_b_sim=self.setup_map.relative_to_sim(rel_achieved),
            tracking_error_m=err_m,
            tracking_error_deg=math.degrees(err_rad),
            lab_time_s=self._lab_time_s - lab_before,
            sslc_state=self.sslc.current.value,
            penetration_lab_m=monitor.last_sample.penetration_m,
        )

    def get_daq(self) -> DaqReading:
        if self._daq is None:
            raise TransferError("get_daq() before any set_trial()")
        return self._daq

    def end_contact_phase(self) -> float:
        """Back off to the standoff along the last contact normal; returns the lab time it took."""
        if not self._in_phase:
            return 0.0
        before = self._lab_time_s
        a, b = self._specimen_poses(self.controller.q_rad)
        targets = self._standoff_targets(a.inverse() @ b)
        self._move(targets, self.timing.t_exc_s, advance=True)
        self._finish_move()
        self.sslc.end_contact_phase(self._lab_time_s)
        self._in_phase = False
        return self._lab_time_s - before

    @property
    def lab_time_s(self) -> float:
        return self._lab_time_s

    def state(self) -> dict[str, Any]:
        return {
            "lab_time_s": self._lab_time_s,
            "q_cmd": self._q_cmd.tolist(),
            "in_phase": self._in_phase,
            "last_force_dir_a": self._last_force_dir_a.tolist(),
            "controller": self.controller.state(),
            "sslc": self.sslc.state(),
            "sensor": self.sensor.state(),
            "specimen": self.specimen.state(),
            "imperfections": self._imp.state(),
            "joint_loads": self._loads.state(),
            "last_wrench_b": self._last_wrench_b.tolist(),
            "error_maxima": dict(self._err_max),
        }

    def restore(self, state: dict[str, Any]) -> None:
        self._lab_time_s = float(state["lab_time_s"])
        self._q_cmd = np.array(state["q_cmd"], dtype=float)
        self._in_phase = bool(state["in_phase"])
        self._last_force_dir_a = np.array(state["last_force_dir_a"], dtype=float)
        self.controller.restore(state["controller"])
        self.sslc.restore(state["sslc"])
        self.sensor.restore(state["sensor"])
        self.specimen.restore(state["specimen"])
        if "imperfections" in state:
            self._imp.restore(state["imperfections"])
            self._loads.restore(state["joint_loads"])
            self._last_wrench_b = np.array(state["last_wrench_b"], dtype=float)
            self._err_max = {k: float(v) for k, v in state["error_maxima"].items()}

    @property
    def imperfections(self) -> LabImperfections:
        return self._imp

    @property
    def joint_loads(self) -> JointLoadLog:
        return self._loads

    def set_encoder_resolution(self, resolution_rad: float) -> None:
        """Let the controller's compensation loop see the joints through encoders of this resolution (rad)."""
        self.cfg = replace(self.cfg, encoder_resolution_rad=resolution_rad)
        state = self.controller.state()
        self.controller = RsiControllerEmulator(self.cfg, np.array(state["q_rad"]))
        self.controller.restore(state)

    def lab_error_summary(self) -> dict[str, Any]:
        """Summary keys of the error budget and the joint-load supervision (added to summary.json)."""
        out: dict[str, Any] = dict(self._loads.summary())
        out["max_apparent_tracking_error_m"] = self._err_max["apparent_error_m"]
        out["max_apparent_tracking_error_deg"] = self._err_max["apparent_error_deg"]
        out["max_compensation_error_sim_n"] = self._err_max["compensation_error_sim_n"]
        out["error_budget"] = {s: self._imp.budget.on(s) for s in SOURCES}
        return out


def stacked_controller_config(robots: list[RobotStation], settings: ControllerSettings) -> ControllerConfig:
    """One controller config over all robots' joints: speeds from the models, the rest from the scenario."""
    return ControllerConfig.from_settings(settings, tuple(float(v) for r in robots for v in r.model.v_max))


__all__ = ["EmulatedTransfer", "EmulationTiming", "RobotStation", "SslcState", "stacked_controller_config"]
