"""The per-cycle work of :class:`rpsdt_cosim.transfer.emulated.EmulatedTransfer` during a motion: load the
specimens at the poses the robots reach, sample the sensor, check every sample and the joint loads.

``_MotionMonitor`` is the cycle-by-cycle reference (``RsiControllerEmulator.execute``); ``_BatchMonitor``
does a whole motion at once (``execute_batch``) and stops at the same cycle.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.spatial import Pose, PoseBatch, Wrench, cross_rows
from rpsdt_cosim.transfer import motion_tail
from rpsdt_cosim.transfer.imperfections import fused_ball, fused_probe
from rpsdt_cosim.transfer.imperfections.deflection import CausalSecant
from rpsdt_cosim.transfer.motion_tail import SensedMotion
from rpsdt_cosim.transfer.specimen.lab_specimen import ContactPath, ContactSample, NormalContactSpecimen
from rpsdt_cosim.transfer.specimen.laws import ProbeDrogueSpecimen

if TYPE_CHECKING:
    from rpsdt_cosim.transfer.emulated import EmulatedTransfer

#: Most Jacobi passes of the deflection over one motion (see ``_BatchMonitor._load_deflected``).
_MAX_DEFLECTION_PASSES = 40
#: The passes stop once the wrenches that deflect and those that result agree to this (N, N m).
_DEFLECTION_TOL = 1e-9


class DeflectionCounter:
    """How many deflection solves and passes over a motion ran (read by ``benchmarks/``; never printed)."""

    solves = 0
    passes = 0
    fused = 0  # solves done row by row in one compiled call (no passes)
    fused_fallbacks = 0  # compiled solves that met a row needing fcl and left the motion to the passes
    row_by_row = 0  # solves whose passes toggled, finished one row at a time

    @classmethod
    def reset(cls) -> None:
        cls.solves = cls.passes = cls.fused = cls.fused_fallbacks = cls.row_by_row = 0


class _MotionMonitor:
    """The per-cycle work during a motion: load the specimens, sample the sensor, check every sample."""

    def __init__(self, owner: EmulatedTransfer, motion_cycles: int, start_cycle: int, advance: bool) -> None:
        self.o = owner
        self.motion_end = start_cycle + motion_cycles
        self.advance = advance
        self.settle_samples: list[np.ndarray] = []
        self.last_sample = ContactSample(Wrench.zero(), 0.0)
        self.last_poses: tuple[Pose, Pose] | None = None
        self.tau_rows: list[np.ndarray] = []

    def __call__(self, k: int, t_lab_s: float, q_meas: np.ndarray) -> bool:
        o = self.o
        t_abs = o._t0_lab + t_lab_s
        pose_a, pose_b = o._specimen_poses(q_meas)
        if o._imp_poses:  # deflected by the previous cycle's wrench, as _BatchMonitor does
            pa, pb = o._imp.specimen_batches(q_meas[None, :], o._last_wrench_b[None, :], o._rel_target, o._fixed,
                                             self.advance)
            pose_a, pose_b = pa[0], pb[0]
        self.last_poses = (pose_a, pose_b)
        dt = o.cfg.cycle_s
        sample = o.specimen.evaluate(pose_a, pose_b, dt) if self.advance else o.specimen.peek(pose_a, pose_b)
        self.last_sample = sample
        o._last_wrench_b = np.array(sample.wrench_b.as_array(), dtype=float)
        w_sensor = sample.wrench_b.expressed_in(o._pose_sensor_b)
        if o._imp_sensor:
            one_b = PoseBatch(pose_b.rotation[None], pose_b.position_m[None])
            row = o._imp.sensor_input(w_sensor.as_array()[None, :], one_b, np.array([t_abs]))[0]
            w_sensor = Wrench.from_array(row)
        block = o.sensor.sample_block(w_sensor, o._samples_per_cycle)
        tau = o._imp.joint_torques(o._last_wrench_b[None, :], o._rel_target)
        self.tau_rows.append(tau[0])
        over = o._loads.stop_row(tau)
        if not o._block_within_limits(block):
            period = 1.0 / o.sensor.params.sample_rate_hz
            for i, row in enumerate(block):
                t_sample = t_abs - dt + (i + 1) * period
                verdict = o.sslc.check_sample(Wrench.from_array(row), t_sample)
                if not verdict.ok:
                    o._stop_message = verdict.message
                    return False
        if over is not None:
            j = over[1]
            verdict = o.sslc.check_joint_torque(o._loads.labels[j], float(tau[0, j]),
                                                o._loads.stop_fraction * float(o._loads.ratings_nm[j]), t_abs)
            o._stop_message = verdict.message
            return False
        if k == self.motion_end:
            o.sslc.motion_done(t_abs)
        if k > self.motion_end:
            self.settle_samples.append(block)
        return True

    def settle_array(self) -> np.ndarray:
        """The samples of the settling time so far, (n, 6), oldest first."""
        return np.vstack(self.settle_samples) if self.settle_samples else np.zeros((0, 6))

    def torque_array(self) -> np.ndarray:
        return np.vstack(self.tau_rows) if self.tau_rows else np.zeros((0, len(self.o._loads.labels)))


class _BatchMonitor:
    """``_MotionMonitor`` for a whole motion at once, as ``RsiControllerEmulator.execute_batch`` calls it."""

    #: Secant steps between the deflection's passes (``imperfections.deflection``). Off: they cut the
    #: passes by 11-19 % (AAR, drop test) to the same answers (4e-12 relative in the summaries) but not the
    #: CPU time (benchmarks/deflection.py); plain Jacobi passes are the reference.
    deflection_secant = False
    #: The drop test's and the AAR's motions solved row by row in one compiled call where that applies
    #: (``fused_ball``, ``fused_probe``).
    fused = True

    def __init__(self, owner: EmulatedTransfer, motion_cycles: int, advance: bool) -> None:
        self.o = owner
        self.motion_cycles = motion_cycles
        self.advance = advance
        self.settle = np.zeros((0, 6))
        self.last_sample = ContactSample(Wrench.zero(), 0.0)
        self.last_poses: tuple[Pose, Pose] | None = None  # lab poses of A and B after the last cycle
        self.tau = np.zeros((0, 0))

    def torque_array(self) -> np.ndarray:
        return self.tau

    def __call__(self, first_cycle: int, q_meas: np.ndarray) -> int | None:
        o = self.o
        specimen_state, sensor_state, imp_state = o.specimen.state(), o.sensor.state(), o._imp.state()
        wrench_before = o._last_wrench_b
        poses, contact, sensed = self._load(q_meas, first_cycle)
        self.tau = sensed.tau
        stop = self._check(first_cycle, sensed)
        if stop is not None:
            # The cycles after the stop never happened: the specimen's memory and the noise stream go back
            # and run again exactly to the stopping cycle.
            o.specimen.restore(specimen_state)
            o.sensor.restore(sensor_state)
            o._imp.restore(imp_state)
            o._last_wrench_b = wrench_before
            poses, contact, sensed = self._load(q_meas[: stop + 1], first_cycle)
            self.tau = self.tau[: stop + 1]
        o._last_wrench_b = np.array(contact.wrench_b[-1], dtype=float)
        self.last_sample = contact.sample(len(contact.penetration_m) - 1)
        self.last_poses = (poses[0][len(poses[0]) - 1], poses[1][len(poses[1]) - 1])
        self.settle = sensed.samples[self.motion_cycles * o._samples_per_cycle :]
        return stop

    def settle_array(self) -> np.ndarray:
        return self.settle

    def _load(self, q_meas: np.ndarray,
              first_cycle: int) -> tuple[tuple[PoseBatch, PoseBatch], ContactPath, SensedMotion]:
        """Every cycle's specimen poses, the specimen loaded at them in order, and what the lab senses of
        it: the sensor's samples, those the SSLC must test one by one, the joint loads."""
        o = self.o
        if o._imp_poses:
            poses_a, poses_b, contact = self._load_deflected(q_meas)
        else:
            poses_a, poses_b = o._specimen_pose_batches(q_meas)
            contact = self._evaluate(poses_a, poses_b)
        if kernels.enabled() and motion_tail.applies(o):  # the rest in one compiled call
            return (poses_a, poses_b), contact, motion_tail.sensed_motion(o, contact.wrench_b, poses_b, first_cycle)
        # wrench_b.expressed_in(pose_sensor_b) for every row.
        R, t = o._pose_sensor_b.rotation, o._pose_sensor_b.position_m
        force = contact.wrench_b[:, :3] @ R.T
        torque = contact.wrench_b[:, 3:] @ R.T + cross_rows(t, force)
        true = np.hstack((force, torque))
        if o._imp_sensor:
            t_rows = o._t0_lab + (first_cycle + np.arange(true.shape[0])) * o.cfg.cycle_s
            true = o._imp.sensor_input(true, poses_b, t_rows)
        samples = o.sensor.sample_path(true, o._samples_per_cycle)
        tau = o._imp.joint_torques(contact.wrench_b, o._rel_target)
        suspect = np.flatnonzero(~o._clearly_within_limits(samples))
        return (poses_a, poses_b), contact, SensedMotion(samples, tau, suspect, o._loads.stop_row(tau))

    def _load_deflected(self, q_meas: np.ndarray) -> tuple[PoseBatch, PoseBatch, ContactPath]:
        """Poses deflected by the previous cycle's wrench: passes over the motion until the wrenches that
        deflect agree with those that result to 1e-9 N. A plain (Jacobi) pass is exact one row further and
        cuts the rest by the gain of wrench on deflecting wrench (~2e-3 on the drop test, ~2e-2 on the
        AAR); the optional secant steps (``imperfections.deflection``) cut it by that gain's error. Passes
        that toggle instead (a stick/slip switch) end in a row-by-row solve. The drop test's motions are
        solved row by row in one compiled call (``imperfections.fused_ball``), the AAR's likewise
        (``imperfections.fused_probe``), the passes staying their reference and fallback."""
        o = self.o
        solved = self._load_fused(q_meas) if self.advance and self.fused else None
        if solved is not None:
            return solved
        spec_state, imp_state = o.specimen.state(), o._imp.state()
        w_prev = np.tile(o._last_wrench_b, (q_meas.shape[0], 1))
        mixer = CausalSecant(o._imp.deflection_gain if self.deflection_secant else np.zeros((6, 6)))
        DeflectionCounter.solves += 1
        for it in range(_MAX_DEFLECTION_PASSES):
            DeflectionCounter.passes += 1
            if it:
                o.specimen.restore(spec_state)
                o._imp.restore(imp_state)
            pa, pb = o._imp.specimen_batches(q_meas, w_prev, o._rel_target, o._fixed, self.advance)
            contact = self._evaluate(pa, pb)
            w_next = np.vstack((o._last_wrench_b[None, :], contact.wrench_b[:-1]))
            residual = float(np.max(np.abs(w_next - w_prev), initial=0.0))
            if residual <= _DEFLECTION_TOL:
                break
            if self.advance and it + 1 == _MAX_DEFLECTION_PASSES:
                # The passes toggle (a stick/slip switch at a late row: each state's deflection gives the
                # other until the rows before it are exact, one row a pass): the rows from the first
                # that disagrees, row by row. (A row-by-row AAR motion costs ~30 passes: only at the cap.)
                first = int(np.argmax(np.max(np.abs(w_next - w_prev), axis=1) > _DEFLECTION_TOL))
                return self._load_row_by_row(q_meas, spec_state, imp_state, w_prev, first)
            w_prev = mixer.next(w_prev, w_next, residual) if self.deflection_secant else w_next
        if self.deflection_secant:
            o._imp.deflection_gain = mixer.gain
        return pa, pb, contact

    def _load_fused(self, q_meas: np.ndarray) -> tuple[PoseBatch, PoseBatch, ContactPath] | None:
        """The motion solved row by row in one compiled call, where a kernel covers the lab; None for the passes."""
        o = self.o
        solved = None
        if fused_ball.applies(o._imp, o.specimen, o._fixed):
            solved = fused_ball.deflected_ball_path(o._imp, cast(NormalContactSpecimen, o.specimen), q_meas,
                                                    o._last_wrench_b, o._fixed, o.cfg.cycle_s)
        elif fused_probe.applies(o._imp, o.specimen):
            solved = fused_probe.deflected_probe_path(o._imp, cast(ProbeDrogueSpecimen, o.specimen), q_meas,
                                                      o._last_wrench_b, o._rel_target, o.cfg.cycle_s)
        else:
            return None
        if solved is None:
            DeflectionCounter.fused_fallbacks += 1
            return None
        DeflectionCounter.solves += 1
        DeflectionCounter.fused += 1
        return solved

    def _load_row_by_row(self, q_meas: np.ndarray, spec_state: dict[str, Any], imp_state: dict[str, Any],
                         w_trial: np.ndarray, start: int) -> tuple[PoseBatch, PoseBatch, ContactPath]:
        """The deflected motion one row at a time from row ``start``, each with the wrench of the row before:
        the fixed point the passes converge to (``_MotionMonitor``'s order), for a motion they do not settle
        on. The rows before ``start``, where the trial ``w_trial`` already agrees with its result to the
        tolerance, are loaded at once with it."""
        o = self.o
        o.specimen.restore(spec_state)
        o._imp.restore(imp_state)
        DeflectionCounter.row_by_row += 1
        w = o._last_wrench_b
        parts: list[tuple[PoseBatch, PoseBatch, ContactPath]] = []
        if start > 0:
            pa, pb = o._imp.specimen_batches(q_meas[:start], w_trial[:start], o._rel_target, o._fixed, True)
            parts.append((pa, pb, self._evaluate(pa, pb)))
            w = parts[-1][2].wrench_b[-1]
        for k in range(start, q_meas.shape[0]):
            pa, pb = o._imp.specimen_batches(q_meas[k : k + 1], w[None, :], o._rel_target, o._fixed, True)
            parts.append((pa, pb, self._evaluate(pa, pb)))
            w = parts[-1][2].wrench_b[0]

        def stack(batches: list[PoseBatch]) -> PoseBatch:
            return PoseBatch(np.concatenate([np.asarray(b.rotation) for b in batches]),
                             np.concatenate([np.asarray(b.position_m) for b in batches]))

        path = ContactPath(np.concatenate([p[2].wrench_b for p in parts]),
                           np.concatenate([p[2].penetration_m for p in parts]))
        return stack([p[0] for p in parts]), stack([p[1] for p in parts]), path

    def _evaluate(self, poses_a: PoseBatch, poses_b: PoseBatch) -> ContactPath:
        o = self.o
        dt, spec = o.cfg.cycle_s, o.specimen
        evaluate_path = getattr(spec, "evaluate_path", None)
        if evaluate_path is not None:
            contact: ContactPath = evaluate_path(poses_a, poses_b, dt, self.advance)
        else:  # a specimen without a path method: cycle by cycle, as _MotionMonitor does
            rows = [spec.evaluate(poses_a[k], poses_b[k], dt) if self.advance else spec.peek(poses_a[k], poses_b[k])
                    for k in range(len(poses_b))]
            contact = ContactPath(np.array([r.wrench_b.as_array() for r in rows]).reshape(-1, 6),
                                  np.array([r.penetration_m for r in rows]))
        return contact

    def _check(self, first_cycle: int, sensed: SensedMotion) -> int | None:
        """Every sample through the SSLC in order; the row of the cycle it stopped in, or None.

        A vectorised test clears the samples that are within every limit by a relative 1e-9 (far beyond
        rounding); the rest go through ``Sslc.check_sample`` one by one, as the reference sends them.
        """
        o = self.o
        spc, h = o._samples_per_cycle, o.cfg.cycle_s
        period = 1.0 / o.sensor.params.sample_rate_hz
        samples, tau, suspect, over = sensed.samples, sensed.tau, sensed.suspect, sensed.over
        if over is not None:  # samples after the cycle a joint went over its limit are never taken
            suspect = suspect[suspect // spc <= over[0]]
        motion_end_row = self.motion_cycles - 1
        done = False
        for s in suspect.tolist():
            row = int(s) // spc
            if row > motion_end_row and not done:
                o.sslc.motion_done(o._t0_lab + (first_cycle + motion_end_row) * h)
                done = True
            t_abs = o._t0_lab + (first_cycle + row) * h
            verdict = o.sslc.check_sample(Wrench.from_array(samples[s]), t_abs - h + (s % spc + 1) * period)
            if not verdict.ok:
                o._stop_message = verdict.message
                return row
        if over is not None:
            row, j = over
            if row > motion_end_row and not done:
                o.sslc.motion_done(o._t0_lab + (first_cycle + motion_end_row) * h)
            verdict = o.sslc.check_joint_torque(o._loads.labels[j], float(tau[row, j]),
                                                o._loads.stop_fraction * float(o._loads.ratings_nm[j]),
                                                o._t0_lab + (first_cycle + row) * h)
            o._stop_message = verdict.message
            return row
        if not done and motion_end_row < samples.shape[0] // spc:
            o.sslc.motion_done(o._t0_lab + (first_cycle + motion_end_row) * h)
        return None
