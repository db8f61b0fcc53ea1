"""The real-time hybrid-test loop: the FMUs and the lab advance together, one controller cycle at a time.

Each cycle ``k`` (simulated time = lab time since the test started, ``t_k = k h``, ``h = 12 ms``):

1. read the substructures' outputs and form the relative pose of the contacting bodies (the demand);
2. optionally predict it ``horizon`` ahead (:mod:`.compensation`), the delay the lab will add;
3. send it to the lab for one cycle (:mod:`.lab`): the robots move towards it through the dead time
   and the lag, the specimen is loaded at the pose they reach, the SSLC checks every F/T sample;
4. feed the cycle's reading back as the FMU wrench input, held over the cycle (the sensor stream reaches
   the PC once per cycle, so a finer hold would only repeat it), and step the FMUs to ``t_k + h`` in
   ``substeps`` equal communication steps (connections between FMUs are exchanged at each; each FMU
   integrates internally at its own step).

There is no waiting for static equilibrium and no contact/free switch of the method: the robots follow
the simulation all along, as in an RT hybrid test.  Phases (free, near-contact, contact) are still
classified from the simulated gap, for the records and the contact flags the FMUs may take.

This module does not import the pseudodynamic master (the two are sibling layers): the runner hands in
the master's state and history objects, which it fills in the same way, so summaries and figures are
the same code for both methods.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.fmu.substructure import Substructure
from rpsdt_cosim.realtime.compensation import DemandPredictor, rotation_vector
from rpsdt_cosim.realtime.lab import RealtimeLab, RealtimeReading
from rpsdt_cosim.scenario.model import Scenario, seconds_to_ticks, ticks_to_seconds
from rpsdt_cosim.scenario.spec import WRENCH_ROLES
from rpsdt_cosim.spatial import Pose, Wrench

FREE, NEAR, CONTACT = "free", "near_contact", "contact"


class LoopState(Protocol):
    """What the loop keeps up to date (``master.loop.MasterState`` has these fields)."""

    ticks: int
    n_steps: int
    n_contact_phases: int
    phase: str
    in_zone: bool
    lab_time_s: float
    peak_force_n: float
    max_tracking_error_m: float
    max_tracking_error_deg: float
    gap_m: float
    contact_started: bool

    @property
    def time_s(self) -> float: ...


class Recorder(Protocol):
    def add_channel(self, topic: str, schema_name: str | None = None,
                    json_schema: Mapping[str, Any] | None = None) -> None: ...

    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None: ...


_NUMBER: dict[str, Any] = {"type": ["number", "null"]}
#: ``/realtime``: what the cycle sent besides the ``/pseudostep`` record (whose ``demand`` is the FMUs').
REALTIME_SCHEMA: dict[str, Any] = {
    "title": "/realtime", "type": "object", "required": ["t", "sent", "interface_work_j"],
    "properties": {
        "t": {**_NUMBER, "description": "simulated time at the start of the cycle (s)"},
        "sent": {"type": "array", "items": {"type": "number"}, "minItems": 7, "maxItems": 7,
                 "description": "relative pose of B in A sent to the lab, after compensation (simulation frame)"},
        "interface_work_j": {**_NUMBER, "description": "work of the fed-back wrench on B so far (J)"},
    },
}


AddSample = Callable[[float, dict[str, list[float]], float, list[float], str], None]


def _wrench_roles(wrench: Wrench) -> dict[str, float]:
    return dict(zip(WRENCH_ROLES, map(float, wrench.as_array()), strict=True))


class RealtimeLoop:
    """Runs a scenario as a real-time hybrid test (see module docstring).

    Parameters
    ----------
    scenario, substructures
        The validated scenario and its instantiated, initialised FMUs.
    lab
        The lab driven per cycle.
    poses
        ``() -> (pose_a, pose_b)``: the contacting bodies in the simulation frame, from the FMU outputs.
    gap
        ``(pose_a, pose_b) -> m``: the simulated signed distance.
    state, add_sample, add_record
        Where the run's state, sampled outputs and per-cycle records go.
    recorder, progress
        The MCAP log and the progress callback.
    """

    def __init__(self, scenario: Scenario, substructures: Mapping[str, Substructure], lab: RealtimeLab,
                 poses: Callable[[], tuple[Pose, Pose]], gap: Callable[[Pose, Pose], float], state: LoopState,
                 add_sample: AddSample, add_record: Callable[[dict[str, Any]], None], recorder: Recorder,
                 progress: Callable[[Any], None] | None = None) -> None:
        self.sc, self.subs, self.lab = scenario, dict(substructures), lab
        self.poses, self.gap, self.state = poses, gap, state
        self.add_sample, self.add_record, self.recorder, self.progress = add_sample, add_record, recorder, progress
        rt = scenario.transfer.realtime
        self.compensation, self.substeps, self.order = rt.compensation, rt.substeps, rt.order
        self.horizon_s = rt.horizon_s if rt.horizon_s > 0.0 else lab.nominal_delay_s
        cycle_ticks = seconds_to_ticks(lab.cycle_s)
        if cycle_ticks % self.substeps:
            raise ScenarioError(f"{scenario.path}: transfer.realtime.substeps = {self.substeps} does not divide "
                                f"the {lab.cycle_s * 1e3:g} ms cycle into whole nanoseconds.")
        self.cycle_ticks, self.sub_ticks = cycle_ticks, cycle_ticks // self.substeps
        self.predictor = (DemandPredictor(self.order, self.horizon_s, lab.cycle_s)
                          if self.compensation == "polynomial" else None)
        bodies = scenario.bodies
        self._sub_b = self.subs[bodies[scenario.body_b].substructure]
        a_sub = bodies[scenario.body_a].substructure
        self._sub_a = self.subs[a_sub] if (a_sub and scenario.reaction_on_a) else None
        self._flag_subs = [s for s in self.subs.values() if {"contact_started", "in_contact"} & set(s.input_roles)]
        self._connections = [(self.subs[ts], tr, self.subs[fs], fr) for ts, tr, fs, fr in scenario.connections]
        self.n_cycles = 0
        self.approach_lab_s = 0.0
        self.interface_work_j = 0.0
        self.max_work_j = 0.0
        self.stopped = False

    # -- coupling (the master's rules: wrench on B, its reaction on A if asked, flags, connections) -------
    def _set_wrench(self, wrench_b: Wrench, pose_a: Pose, pose_b: Pose) -> None:
        self._sub_b.set_inputs(_wrench_roles(wrench_b))
        if self._sub_a is not None:
            w_a = wrench_b.expressed_in(pose_a.inverse() @ pose_b)
            self._sub_a.set_inputs(_wrench_roles(Wrench(-w_a.force_n, -w_a.torque_nm)))

    def _set_flags(self, in_contact: bool) -> None:
        flags = {"contact_started": float(self.state.contact_started), "in_contact": float(in_contact)}
        for sub in self._flag_subs:
            sub.set_inputs(flags)

    def _classify(self, gap_m: float) -> str:
        if gap_m <= 0.0:
            return CONTACT
        return NEAR if gap_m <= self.sc.steps.near_contact_m else FREE

    def _sample(self, wrench: list[float]) -> None:
        st = self.state
        t, t_ns = st.time_s, st.ticks
        values = {}
        for name, sub in self.subs.items():
            values[name] = sub.values
            msg: dict[str, Any] = {"t": t}
            msg.update(zip(sub.recorded_names, sub.values, strict=True))
            self.recorder.write(f"/substructure/{name}", t_ns, msg)
        self.recorder.write("/contact", t_ns, {"t": t, "phase": st.phase, "gap_m": st.gap_m,
                                               "contact_index": st.n_contact_phases, "wrench_b_sim": wrench})
        self.add_sample(t, values, st.gap_m, wrench, st.phase)

    def _work(self, before: Pose, after: Pose, wrench_b: Wrench) -> float:
        """Work of the held wrench on B over the cycle (J): force along B's travel, moment along its turn,
        both in A's frame."""
        R = before.rotation
        f_a, m_a = R @ wrench_b.force_n, R @ wrench_b.torque_nm
        turn = before.inverse() @ after
        dphi_a = R @ rotation_vector(turn.quat_wxyz)
        return float(f_a @ (after.position_m - before.position_m) + m_a @ dphi_a)

    def _record(self, demand: Pose, sent: Pose, reading: RealtimeReading) -> None:
        st = self.state
        record = {
            "index": self.n_cycles - 1, "t": st.time_s, "phase": st.phase, "contact_index": st.n_contact_phases,
            "gap_m": st.gap_m, "demand": demand.to_list(), "achieved": reading.pose_achieved_a_b_sim.to_list(),
            "tracking_error_m": reading.tracking_error_m, "tracking_error_deg": reading.tracking_error_deg,
            "wrench_b_sim": reading.wrench_b_sim.as_array().tolist(),
            "wrench_sensor_lab": reading.wrench_sensor_lab.as_array().tolist(),
            "sslc_state": reading.sslc_state, "lab_time_s": self.lab.cycle_s, "lab_time_total_s": st.lab_time_s,
            "penetration_lab_m": reading.penetration_lab_m,
        }
        self.recorder.write("/pseudostep", st.ticks, record)
        self.recorder.write("/realtime", st.ticks, {"t": st.time_s, "sent": sent.to_list(),
                                                     "interface_work_j": self.interface_work_j})
        self.add_record(record)

    # -- the loop -----------------------------------------------------------------------------------------
    def run(self) -> None:
        """Run from the start to the stop time (or until the SSLC stops it: ``SafetyStop`` propagates)."""
        st, sc = self.state, self.sc
        self.recorder.add_channel("/realtime", "rpsdt.Realtime", REALTIME_SCHEMA)
        pose_a, pose_b = self.poses()
        st.gap_m = float(self.gap(pose_a, pose_b))
        st.phase = self._classify(st.gap_m)
        self._sample([0.0] * 6)
        self.approach_lab_s = self.lab.start(pose_a.inverse() @ pose_b)
        sub_list = list(self.subs.values())
        try:
            while st.ticks < sc.stop_ticks:
                pose_a, pose_b = self.poses()
                demand = pose_a.inverse() @ pose_b
                sent = self.predictor(demand) if self.predictor is not None else demand
                # The phase at the start of the cycle: contact counting and the flags the FMUs take.
                phase = self._classify(st.gap_m)
                if phase == CONTACT and st.phase != CONTACT:
                    st.n_contact_phases += 1
                    st.contact_started = True
                st.phase, st.in_zone = phase, phase != FREE
                reading = self.lab.cycle(sent)
                self.n_cycles += 1
                st.lab_time_s = self.lab.lab_time_s
                st.peak_force_n = max(st.peak_force_n, reading.wrench_b_sim.force_magnitude_n)
                st.max_tracking_error_m = max(st.max_tracking_error_m, reading.tracking_error_m)
                st.max_tracking_error_deg = max(st.max_tracking_error_deg, reading.tracking_error_deg)
                self._record(demand, sent, reading)
                self._set_wrench(reading.wrench_b_sim, pose_a, pose_b)
                self._set_flags(phase == CONTACT)
                for _ in range(self.substeps):
                    step = min(self.sub_ticks, sc.stop_ticks - st.ticks)  # the last cycle ends at the stop time
                    if step <= 0:
                        break
                    for to_sub, to_role, from_sub, from_role in self._connections:
                        to_sub.set_inputs({to_role: from_sub.role(from_role)})
                    t, h_sub = st.time_s, ticks_to_seconds(step)
                    for sub in sub_list:
                        sub.step(t, h_sub)
                    for sub in sub_list:
                        sub.refresh()
                    st.ticks += step
                    st.n_steps += 1
                after_a, after_b = self.poses()
                self.interface_work_j += self._work(demand, after_a.inverse() @ after_b, reading.wrench_b_sim)
                self.max_work_j = max(self.max_work_j, self.interface_work_j)
                st.gap_m = float(self.gap(after_a, after_b))
                self._sample(reading.wrench_b_sim.as_array().tolist())
                if self.progress is not None:
                    self.progress(st)
        except Exception:
            self.stopped = True
            raise
        self.lab.finish()

    def summary(self) -> dict[str, Any]:
        """The ``realtime`` block of ``summary.json``."""
        return {"realtime": {
            "compensation": self.compensation,
            "horizon_s": self.horizon_s if self.predictor is not None else 0.0,
            "order": self.order if self.predictor is not None else 0,
            "cycle_s": self.lab.cycle_s,
            "substeps": self.substeps,
            "nominal_delay_s": self.lab.nominal_delay_s,
            "n_cycles": self.n_cycles,
            "approach_lab_time_s": self.approach_lab_s,
            "test_lab_time_s": ticks_to_seconds(self.state.ticks - self.sc.start_ticks),
            "interface_work_j": self.interface_work_j if math.isfinite(self.interface_work_j) else None,
            "stopped": self.stopped,
        }}


__all__ = ["RealtimeLoop"]
