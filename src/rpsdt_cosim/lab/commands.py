"""The supervisory process's joint-space command generator and its pseudostep jobs.

A pseudostep is a *job*: a generator that mirrors ``EmulatedTransfer.set_trial`` step by step but yields
each robot motion (a :class:`Motion`) to the soft-real-time loop instead of running it; the loop feeds
the motion one RSI cycle at a time and sends the job the :class:`MotionOutcome` when its last cycle's
samples are in.  So the order of SSLC transitions, planning and measurement is the in-process
emulation's, and only the cycles travel over the network.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rpsdt_cosim.errors import SafetyStop
from rpsdt_cosim.lab import parts as lab_parts
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import REPOSITION_SPEED_M_S, EmulatedTransfer
from rpsdt_cosim.transfer.protocol import DaqReading
from rpsdt_cosim.transfer.robot import JointMotionPlan

#: Extra settling cycles allowed when sensor samples were lost, so a full averaging window arrives.
MAX_EXTENSION_CYCLES = 50


@dataclass
class MotionOutcome:
    """What the loop reports of a finished motion."""

    cycles: int
    q_meas_rad: np.ndarray
    settle_samples: np.ndarray
    penetration_m: float
    stopped: str = ""


@dataclass
class Motion:
    """One P2P motion at the controller's cycle: feed-forward for ``t_exc``, then compensation for ``t_s``.

    The command of each cycle is the plan's ``v_ff`` row, then ``K (q_ref_end - q_meas) / tau_c`` from the
    joints in the RSI datagram it answers, exactly as ``RsiControllerEmulator.execute`` computes it.
    """

    plan: JointMotionPlan
    n_settle: int
    gain_per_s: float
    window: int
    spc: int
    t0_lab_s: float
    start_cycle: int = -1
    issued: int = 0
    extensions: int = 0
    settle: dict[int, list[float]] = field(default_factory=dict)
    penetration_m: float = 0.0
    motion_done_sent: bool = False

    @property
    def n_motion(self) -> int:
        return int(self.plan.v_ff.shape[0])

    @property
    def total(self) -> int:
        return self.n_motion + self.n_settle + self.extensions

    def command(self, q_meas: np.ndarray) -> list[float]:
        """The velocity command (rad/s) for the next cycle, given the joints measured now (rad)."""
        i = self.issued
        self.issued += 1
        if i < self.n_motion:
            return [float(v) for v in self.plan.v_ff[i]]
        target = self.plan.q_ref[-1]
        return [float(self.gain_per_s * (r - q)) for r, q in zip(target, q_meas, strict=True)]

    def cycles_run(self, robot_cycle: int) -> int:
        """Cycles of this motion the robot has run, from the cycle counter of its latest datagram."""
        return robot_cycle - self.start_cycle if self.start_cycle >= 0 else 0

    def add_sample(self, cycle: int, seq: int, row: list[float], penetration_m: float) -> None:
        """Keep a sample of the settling time (cycles after the motion's last feed-forward cycle)."""
        run = cycle - self.start_cycle
        if self.start_cycle >= 0 and self.n_motion < run <= self.total:
            self.settle[seq] = row
            self.penetration_m = penetration_m

    def settle_array(self) -> np.ndarray:
        rows = [self.settle[s] for s in sorted(self.settle)]
        return np.array(rows, dtype=float).reshape(-1, 6)

    def want_more(self) -> bool:
        """After the last cycle: too few samples of the window arrived; settle a few cycles more."""
        missing = self.window - len(self.settle)
        if missing <= 0 or self.extensions >= MAX_EXTENSION_CYCLES:
            return False
        self.extensions += min(math.ceil(missing / self.spc), MAX_EXTENSION_CYCLES - self.extensions)
        return True


Job = Generator[Motion, MotionOutcome, dict[str, Any]]


class PseudostepState:
    """What the supervisor remembers between pseudosteps (the ``EmulatedTransfer`` fields it mirrors)."""

    def __init__(self, parts: EmulatedTransfer) -> None:
        self.parts = parts
        self.lab_time_s = 0.0
        self.q_cmd = np.array(parts.controller.q_rad)
        self.q_meas = np.array(parts.controller.q_rad)
        self.in_phase = False
        self.last_force_dir_a = np.zeros(3)
        self._pose_b_sensor = lab_parts.pose_sensor_b(parts).inverse()

    def state(self) -> dict[str, Any]:
        return {"lab_time_s": self.lab_time_s, "q_cmd": self.q_cmd.tolist(), "in_phase": self.in_phase,
                "last_force_dir_a": self.last_force_dir_a.tolist(), "sslc": self.parts.sslc.state()}

    def restore(self, snap: dict[str, Any]) -> None:
        self.lab_time_s = float(snap["lab_time_s"])
        self.q_cmd = np.array(snap["q_cmd"], dtype=float)
        self.in_phase = bool(snap["in_phase"])
        self.last_force_dir_a = np.array(snap["last_force_dir_a"], dtype=float)
        self.parts.sslc.restore(snap["sslc"])

    # -- jobs -------------------------------------------------------------------------------------------
    def _move(self, targets: dict[str, Pose], duration_s: float) -> Generator[Motion, MotionOutcome, MotionOutcome]:
        p = self.parts
        plan, tcp_lab = lab_parts.plan(p, self.q_cmd, targets, duration_s)
        verdict = p.sslc.begin_pseudostep(tcp_lab, self.lab_time_s)
        if not verdict.ok:
            raise SafetyStop(verdict.stop_message("the motion was refused before it started"))
        cfg = p.cfg
        motion = Motion(plan, cfg.cycles_for(p.timing.t_s_s), cfg.settle_gain_k / cfg.compensation_time_constant_s,
                        p.sensor.params.window_samples, lab_parts.samples_per_cycle(p), self.lab_time_s)
        outcome = yield motion
        self.lab_time_s += outcome.cycles * cfg.cycle_s
        self.q_cmd = np.array(plan.q_ref[-1])
        self.q_meas = outcome.q_meas_rad
        if outcome.stopped:
            raise SafetyStop(outcome.stopped)  # the supervisor's verdict text, built once (transfer.sslc)
        p.sslc.settled(self.lab_time_s)
        return outcome

    def _reposition_time(self, targets: dict[str, Pose]) -> float:
        a, b = lab_parts.specimen_poses(self.parts, self.q_meas)
        dist = max(a.distance_to(targets["a"])[0], b.distance_to(targets["b"])[0])
        h, t_exc = self.parts.cfg.cycle_s, self.parts.timing.t_exc_s
        return max(t_exc, math.ceil(dist / REPOSITION_SPEED_M_S / h) * h)

    def trial(self, pose_a_b_sim: Pose) -> Job:
        """One pseudostep, as ``EmulatedTransfer.set_trial``; returns the DaqReading's fields."""
        p = self.parts
        rel_lab = p.setup_map.relative_to_lab(pose_a_b_sim)
        pose_a, pose_b = p.setup_map.specimen_poses(rel_lab)
        lab_before = self.lab_time_s
        if not self.in_phase:
            standoff = lab_parts.standoff_targets(p, rel_lab, self.last_force_dir_a)
            yield from self._move(standoff, self._reposition_time(standoff))
            p.sslc.measured(self.lab_time_s)
            self.in_phase = True
        outcome = yield from self._move({"a": pose_a, "b": pose_b}, p.timing.t_exc_s)
        measured = p.sensor.measure_static_array(outcome.settle_samples)
        p.sslc.measured(self.lab_time_s)
        wrench_b_lab = measured.expressed_in(self._pose_b_sensor)
        if wrench_b_lab.force_magnitude_n > 5.0 * p.sensor.params.force_noise_std_n:
            self.last_force_dir_a = pose_a.rotation.T @ (pose_b.rotation @ wrench_b_lab.force_n)
        ach_a, ach_b = lab_parts.specimen_poses(p, self.q_meas)
        rel_achieved = ach_a.inverse() @ ach_b
        err_m, err_rad = rel_achieved.distance_to(rel_lab)
        from rpsdt_cosim.lab.wire import daq_to_dict

        return daq_to_dict(DaqReading(
            wrench_b_sim=p.setup_map.wrench_to_sim(wrench_b_lab), wrench_sensor_lab=measured,
            pose_achieved_a_b_sim=p.setup_map.relative_to_sim(rel_achieved), tracking_error_m=err_m,
            tracking_error_deg=math.degrees(err_rad), lab_time_s=self.lab_time_s - lab_before,
            sslc_state=p.sslc.current.value, penetration_lab_m=outcome.penetration_m))

    def end_contact_phase(self) -> Job:
        """Back off to the standoff, as ``EmulatedTransfer.end_contact_phase``; returns the lab time."""
        if not self.in_phase:
            return {"lab_time_s": 0.0}
        before = self.lab_time_s
        a, b = lab_parts.specimen_poses(self.parts, self.q_meas)
        targets = lab_parts.standoff_targets(self.parts, a.inverse() @ b, self.last_force_dir_a)
        yield from self._move(targets, self.parts.timing.t_exc_s)
        self.parts.sslc.measured(self.lab_time_s)
        self.parts.sslc.end_contact_phase(self.lab_time_s)
        self.in_phase = False
        return {"lab_time_s": self.lab_time_s - before}
