"""The lab driven in real time: one controller cycle per call, no waiting for static equilibrium.

:class:`EmulatedRealtimeLab` reuses the emulated lab's parts as they are (``EmulatedTransfer``'s robots,
``RsiControllerEmulator``, specimen, F/T sensor and SSLC); what changes is only how they are driven:

* every 12 ms cycle the demanded relative pose is inverted (``RobotModel.ik``, seeded with the last
  cycle's solution) into joint targets, and the PC sends the velocity ``(q_target - q_rest) / h``, where
  ``q_rest`` is where the joints come to rest if nothing more is sent (measured joints, the lag's travel
  ``tau_l v`` and the commands still in the 120 ms FIFO, all known to the PC).  Through an ideal
  controller this is dead-beat: the joints reach each demand ``d`` cycles later; a velocity gain error
  ``e`` of the controller decays as ``|e|^(1/(d+1))`` per cycle instead of drifting, so the paper's
  settling-time gain K (which is not used here: there is no settling) is not needed;
* the cycle runs through ``RsiControllerEmulator.execute`` as a one-cycle plan, so the dead time, the
  tracking lag, the speed clamp, the command quantisation and the safe-stop braking are the emulator's;
* after the cycle the specimen is loaded at the pose the robots actually reached, the sensor streams the
  cycle's samples (12 at 1 kHz) and the SSLC checks every one of them, as during a pseudostep's motion;
  the reading is the mean of the cycle's samples (the PC receives the stream once per cycle);
* the SSLC also checks the demanded TCP poses against its workspace every cycle.

:class:`IdealRealtimeLab` loads the specimen at the demand itself, optionally ``delay_cycles`` cycles
late: the pure transport delay whose closed form :mod:`.stability` gives (verification).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rpsdt_cosim.errors import KinematicsError, SafetyStop, TransferError
from rpsdt_cosim.spatial import Pose, Wrench
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.ideal import IdealTransfer
from rpsdt_cosim.transfer.robot import CartesianP2P, JointMotionPlan, plan_joint_motion
from rpsdt_cosim.transfer.specimen.lab_specimen import ContactSample
from rpsdt_cosim.transfer.sslc import SslcState, safe_stop_message

#: Speed of the move to the test's start pose before the clock starts (m/s), as the PsD repositioning.
APPROACH_SPEED_M_S = 0.05


@dataclass(frozen=True)
class RealtimeReading:
    """What one cycle gives back: the wrench for the FMUs and how the lab followed the demand."""

    wrench_b_sim: Wrench
    wrench_sensor_lab: Wrench
    pose_achieved_a_b_sim: Pose
    tracking_error_m: float
    tracking_error_deg: float
    penetration_lab_m: float
    sslc_state: str


class RealtimeLab(Protocol):
    """A transfer system driven one control cycle at a time."""

    @property
    def cycle_s(self) -> float: ...

    @property
    def lab_time_s(self) -> float: ...

    #: The nominal delay of the force path (s): dead time, tracking lag and the hold of one cycle.
    @property
    def nominal_delay_s(self) -> float: ...

    def start(self, demand_sim: Pose) -> float:
        """Bring the specimens to the first demand (out of the test clock); returns the lab time it took."""

    def cycle(self, demand_sim: Pose) -> RealtimeReading:
        """Send one cycle's demand and return the reading at the end of the cycle."""

    def finish(self) -> None:
        """The test is over: hold the robots (the SSLC leaves its real-time state)."""


class _OneCycle:
    """A one-cycle joint plan for ``RsiControllerEmulator.execute`` (``JointPlanLike``)."""

    def __init__(self, q_from: np.ndarray, q_to: np.ndarray, cycle_s: float) -> None:
        self.times_s = np.array([0.0, cycle_s])
        self.q_ref = np.vstack((q_from, q_to))
        self.v_ff = ((q_to - q_from) / cycle_s)[None, :]
        self.cycle_s = cycle_s


class EmulatedRealtimeLab:
    """The emulated lab of an ``EmulatedTransfer``, driven cycle by cycle (see module docstring)."""

    def __init__(self, transfer: EmulatedTransfer) -> None:
        self.t = transfer
        self.cfg = transfer.cfg
        self._h = transfer.cfg.cycle_s
        sensor = transfer.sensor
        b_robot = next((r for r in transfer.robots if r.carries == "b"), None)
        t_flange_b = b_robot.model.tool if b_robot is not None else Pose()
        self._pose_sensor_b = sensor.pose_flange_sensor.inverse() @ t_flange_b
        self._pose_b_sensor = self._pose_sensor_b.inverse()
        self._spc = round(sensor.params.sample_rate_hz * self._h)
        self._base_inverse = {r.name: r.base_lab.inverse() for r in transfer.robots}
        self._q_demand = np.array(transfer.controller.q_rad)
        self._t0_lab = 0.0
        self._last: tuple[ContactSample, np.ndarray, Pose, Pose] | None = None
        self._stop_message = ""

    @property
    def cycle_s(self) -> float:
        return self._h

    @property
    def lab_time_s(self) -> float:
        return self._t0_lab + self.t.controller.t_lab_s

    @property
    def nominal_delay_s(self) -> float:
        return self.cfg.dead_time_s + self.cfg.tracking_time_constant_s + 0.5 * self._h

    def _poses_at(self, q: np.ndarray) -> tuple[Pose, Pose]:
        fixed = self.t.setup_map.meeting_frame_lab
        poses = {"a": fixed, "b": fixed}
        for r in self.t.robots:
            poses[r.carries] = r.base_lab @ r.model.fk(q[r.joints])
        return poses["a"], poses["b"]

    def _targets(self, demand_sim: Pose) -> tuple[Pose, dict[str, Pose]]:
        rel_lab = self.t.setup_map.relative_to_lab(demand_sim)
        a, b = self.t.setup_map.specimen_poses(rel_lab)
        return rel_lab, {"a": a, "b": b}

    def start(self, demand_sim: Pose) -> float:
        t, sslc = self.t, self.t.sslc
        _rel, targets = self._targets(demand_sim)
        q0 = np.array(t.controller.q_rad)
        now_a, now_b = self._poses_at(q0)
        dist = max(now_a.distance_to(targets["a"])[0], now_b.distance_to(targets["b"])[0])
        duration = max(t.timing.t_exc_s, math.ceil(dist / APPROACH_SPEED_M_S / self._h) * self._h)
        plans, tcp = [], []
        for r in t.robots:
            start = r.model.fk(q0[r.joints])
            path = CartesianP2P(start, self._base_inverse[r.name] @ targets[r.carries], duration,
                                t.timing.orientation_profile)  # type: ignore[arg-type]
            plans.append(plan_joint_motion(r.model, path, q0[r.joints], self._h))
            tcp += [r.base_lab @ start, targets[r.carries]]
        plan = plans[0] if len(plans) == 1 else JointMotionPlan(
            plans[0].times_s, np.hstack([p.q_ref for p in plans]), np.hstack([p.v_ff for p in plans]), self._h)
        before = self.lab_time_s
        sslc.begin_pseudostep(tcp, before).raise_if_stopped()
        t.controller.execute(plan, t.timing.t_s_s)
        sslc.motion_done(self.lab_time_s)
        sslc.settled(self.lab_time_s)
        sslc.measured(self.lab_time_s)
        self._q_demand = np.array(plan.q_ref[-1])
        # The real-time test is one long motion for the SSLC: MOVING until it ends or stops.
        sslc.begin_pseudostep(tcp[1::2], self.lab_time_s).raise_if_stopped()
        return self.lab_time_s - before

    def _on_cycle(self, k: int, t_lab_s: float, q_meas: np.ndarray) -> bool:
        t, h = self.t, self._h
        pose_a, pose_b = self._poses_at(q_meas)
        sample = t.specimen.evaluate(pose_a, pose_b, h)
        block = t.sensor.sample_block(sample.wrench_b.expressed_in(self._pose_sensor_b), self._spc)
        self._last = (sample, block, pose_a, pose_b)
        period = 1.0 / t.sensor.params.sample_rate_hz
        t_abs = self._t0_lab + t_lab_s
        for i, row in enumerate(block):
            verdict = t.sslc.check_sample(Wrench.from_array(row), t_abs - h + (i + 1) * period)
            if not verdict.ok:
                self._stop_message = verdict.stop_message("real-time test")
                return False
        return True

    def cycle(self, demand_sim: Pose) -> RealtimeReading:
        t, h = self.t, self._h
        rel_lab, targets = self._targets(demand_sim)
        verdict = t.sslc.check_motion_allowed(list(targets.values()), self.lab_time_s)
        if not verdict.ok:
            t.sslc.transition(SslcState.SAFE_STOP, verdict.message, self.lab_time_s)
            raise SafetyStop(verdict.stop_message("the real-time demand leaves the workspace"))
        q_target = self._q_demand.copy()
        for r in t.robots:
            try:
                q_target[r.joints] = r.model.ik(self._base_inverse[r.name] @ targets[r.carries],
                                                self._q_demand[r.joints])
            except KinematicsError as exc:
                # A demand the robot cannot follow is where an unstable test goes: the supervisor stops it.
                reason = f"the demand cannot be followed: {exc}"
                t.sslc.transition(SslcState.SAFE_STOP, reason, self.lab_time_s)
                raise SafetyStop(safe_stop_message(self.lab_time_s, reason, "real-time test")) from exc
        self._q_demand = q_target
        snap = t.controller.state()
        pending = np.array(snap["pending_commands_rad_s"], dtype=float).reshape(-1, self.cfg.n_joints)
        q_rest = (np.array(snap["q_rad"]) + self.cfg.tracking_time_constant_s * np.array(snap["v_rad_s"])
                  + h * pending.sum(axis=0))
        result = t.controller.execute(_OneCycle(q_rest, q_target, h), 0.0, self._on_cycle)
        if result.stopped_early:
            raise SafetyStop(self._stop_message)
        if self._last is None:
            raise TransferError("the controller ran no cycle")
        sample, block, pose_a, pose_b = self._last
        measured = Wrench.from_array(block.mean(axis=0))
        wrench_b_lab = measured.expressed_in(self._pose_b_sensor)
        achieved = pose_a.inverse() @ pose_b
        err_m, err_rad = achieved.distance_to(rel_lab)
        return RealtimeReading(t.setup_map.wrench_to_sim(wrench_b_lab), measured,
                               t.setup_map.relative_to_sim(achieved), err_m, math.degrees(err_rad),
                               sample.penetration_m, t.sslc.current.value)

    def finish(self) -> None:
        sslc = self.t.sslc
        if sslc.current is SslcState.MOVING:
            sslc.motion_done(self.lab_time_s)
            sslc.settled(self.lab_time_s)
            sslc.measured(self.lab_time_s)
            sslc.end_contact_phase(self.lab_time_s)


class IdealRealtimeLab:
    """The ideal transfer in real time: the specimen at the demand of ``delay_cycles`` cycles ago."""

    def __init__(self, transfer: IdealTransfer, cycle_s: float, delay_cycles: int = 0) -> None:
        if cycle_s <= 0.0 or delay_cycles < 0:
            raise TransferError(f"ideal real-time lab needs cycle_s > 0 and delay_cycles >= 0, got {cycle_s}, "
                                f"{delay_cycles}")
        self.t, self._h, self.delay_cycles = transfer, cycle_s, delay_cycles
        self._queue: deque[Pose] = deque()
        self._cycles = 0

    @property
    def cycle_s(self) -> float:
        return self._h

    @property
    def lab_time_s(self) -> float:
        return self._cycles * self._h

    @property
    def nominal_delay_s(self) -> float:
        return (self.delay_cycles + 0.5) * self._h

    def start(self, demand_sim: Pose) -> float:
        self._queue = deque([demand_sim] * self.delay_cycles)
        return 0.0

    def cycle(self, demand_sim: Pose) -> RealtimeReading:
        self._queue.append(demand_sim)
        loaded = self._queue.popleft()
        setup = self.t.setup_map
        rel_lab = setup.relative_to_lab(loaded)
        sample = self.t.specimen.evaluate(*setup.specimen_poses(rel_lab), self._h)
        self._cycles += 1
        err_m, err_rad = setup.relative_to_lab(demand_sim).distance_to(rel_lab)
        return RealtimeReading(setup.wrench_to_sim(sample.wrench_b), sample.wrench_b, loaded, err_m,
                               math.degrees(err_rad), sample.penetration_m, "ideal")

    def finish(self) -> None:
        return None


__all__ = ["EmulatedRealtimeLab", "IdealRealtimeLab", "RealtimeLab", "RealtimeReading"]
