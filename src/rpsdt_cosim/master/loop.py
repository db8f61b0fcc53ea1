"""The RPsDT master: free phases at h_s, contact and near-contact phases as pseudostep handshakes at h_c.

Each pass of the loop (one pseudostep's data flow):

1. read every substructure's outputs and build the contacting bodies' poses;
2. find the phase from the signed distance of the simulated geometry (FCL);
3. free: the robot stays put, the contact wrench is zero, the FMUs step h_s;
   contact / near-contact: trial pose -> ``TransferSystem.set_trial`` -> ``get_daq`` (the wrench at
   static equilibrium) -> FMU inputs, held over the step, exactly as eq. (3) uses the force measured at
   the start of each pseudostep; the FMUs step h_c;
4. record, and advance time as an integer count of ticks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from rpsdt_cosim.errors import RpsdtError
from rpsdt_cosim.fmu.substructure import Substructure as FmuSubstructure
from rpsdt_cosim.fmu.substructure import initialize_connected
from rpsdt_cosim.master.adaptive import FreeStepController, StateSaver, can_roll_back
from rpsdt_cosim.master.bodies import BodyPoseReader
from rpsdt_cosim.master.energy import StepEnergy
from rpsdt_cosim.master.history import PseudostepRecord, RunHistory
from rpsdt_cosim.master.interface import Interface
from rpsdt_cosim.master.noise import WrenchScatter, sensor_floor
from rpsdt_cosim.master.rotating_bound import RotatingGapBound
from rpsdt_cosim.master.state import (
    CONTACT,
    FREE,
    GAP_BOUND_MARGIN_M,
    NEAR,
    NS_PER_TICK,
    GapFunction,
    MasterState,
    Point,
    Recorder,
    gap_bound,
)
from rpsdt_cosim.master.step_control import ContactStepController
from rpsdt_cosim.master.substructure import Substructure
from rpsdt_cosim.scenario.model import Scenario, ticks_to_seconds
from rpsdt_cosim.scenario.spec import WRENCH_ROLES
from rpsdt_cosim.spatial import Pose, Wrench
from rpsdt_cosim.transfer.protocol import DaqReading, TransferSystem, TrialDemand

# MasterState, the phases and the gap bound live in master/state.py; they are re-exported here.
__all__ = ["CONTACT", "FREE", "NEAR", "GapFunction", "Master", "MasterState", "Recorder", "gap_bound"]


def _energy_fields(closed: StepEnergy | None, error_j: float, error_rel: float) -> dict[str, float]:
    applied, measured = (closed.applied_j, closed.measured_j) if closed is not None else (0.0, 0.0)
    return {"work_applied_j": applied, "work_measured_j": measured, "interface_energy_error_j": error_j,
            "interface_energy_error_rel": error_rel}


def _wrench_roles(wrench: Wrench) -> dict[str, float]:
    return dict(zip(WRENCH_ROLES, map(float, wrench.as_array()), strict=True))


class Master:
    """Couples the scenario's substructures to a transfer system and runs the loop to the stop time."""

    #: Take fixed free steps in the tight loop of ``_coast`` where it applies; False: every step regular.
    coasting: bool = True

    def __init__(
        self,
        scenario: Scenario,
        substructures: Mapping[str, Substructure],
        transfer: TransferSystem,
        gap: GapFunction,
        recorder: Recorder,
        progress: Callable[[MasterState], None] | None = None,
        checkpoint: Callable[[Master], None] | None = None,
    ) -> None:
        self.sc = scenario
        self.subs = dict(substructures)
        self.transfer = transfer
        self.gap = gap
        self.recorder = recorder
        self.progress = progress
        self.checkpoint = checkpoint
        self.state = MasterState(ticks=scenario.start_ticks, coupling=scenario.steps.coupling)
        self.history = RunHistory(output_names={n: s.recorded_names for n, s in self.subs.items()})
        self._body_a = BodyPoseReader(scenario.bodies[scenario.body_a], self.subs)
        self._body_b = BodyPoseReader(scenario.bodies[scenario.body_b], self.subs)
        self._sub_b = self.subs[scenario.bodies[scenario.body_b].substructure]
        a_sub = scenario.bodies[scenario.body_a].substructure
        self._sub_a = self.subs[a_sub] if (a_sub and scenario.reaction_on_a) else None
        self._wrench_b = Wrench.zero()
        self._wrench_is_zero = True
        self._steps_since_record = 0
        self._flag_subs = [sub for sub in self.subs.values()
                           if {"contact_started", "in_contact"} & set(sub.input_roles)]
        self._flags_set: tuple[float, float] | None = None
        self._sub_list = list(self.subs.values())
        self._connections = [(self.subs[to_sub], to_role, self.subs[from_sub], from_role)
                             for to_sub, to_role, from_sub, from_role in scenario.connections]
        # The cheap "cannot have closed" bound: for bodies that only translate, the gap after a step is at
        # least the last measured gap minus how far both origins moved since. Rotating bodies are queried
        # every step (what a rotation moves depends on the shape's extent).
        self._bound_ok = self._body_a.translation_only and self._body_b.translation_only
        self._query: tuple[float, tuple[float, float, float], tuple[float, float, float]] | None = None
        # The exact query of such bodies from their origins alone, where the gap function offers it.
        translating = getattr(gap, "translating", None) if self._bound_ok else None
        self._gap_from_origins: Callable[[Point, Point], float] | None = (
            translating(self._body_a.rotation, self._body_b.rotation) if translating is not None else None)
        self._skip_above_m = scenario.steps.near_contact_m + GAP_BOUND_MARGIN_M
        # Rotating bodies: the bound with each body's reach (master/rotating_bound.py), where the gap gives it.
        self._rotating = None if self._bound_ok else RotatingGapBound.for_gap(gap)
        # The coupling scheme and the interface energy monitor (master/interface.py); zoh writes what the
        # master always wrote.
        ad = scenario.steps.adaptive_h_c
        # The measured wrench's scatter matters only to the h_c controller; the ideal transfer has none.
        scatter = (WrenchScatter(sensor_floor(scenario.transfer), robust=scenario.transfer.kind != "ideal")
                   if ad is not None else None)
        self.interface = Interface(scenario.steps.coupling, self._sub_b, self._sub_a, scenario.steps.coupling_k0,
                                   note=self._note, scatter=scatter)
        self.state.coupling = self.interface.scheme
        self.h_c_control: ContactStepController | None = (
            ContactStepController(ad, scenario.steps.h_c_ticks, order=1 if self.interface.scheme == "zoh" else 2)
            if ad is not None else None)
        self.adaptive: FreeStepController | None = None
        self._saver: StateSaver | None = None
        h_s, max_ticks = scenario.steps.h_s_ticks, scenario.steps.free_step_max_ticks
        # Long steps need a rollback in every FMU, and no connections: a connected input is held over the
        # communication step, so a longer step would change the coupling itself.
        if max_ticks > h_s and not scenario.connections and can_roll_back(self._sub_list):
            self.adaptive = FreeStepController(h_s, max_ticks, scenario.steps.near_contact_m)
            self._saver = StateSaver([sub for sub in self._sub_list if isinstance(sub, FmuSubstructure)])

    def _note(self, message: str) -> None:
        self.recorder.write("/events", self.state.ticks * NS_PER_TICK,
                            {"source": "master", "level": "info", "message": message})

    @property
    def free_stepping(self) -> str:
        """``adaptive`` when free phases take long steps with rollback, else ``fixed``."""
        return "adaptive" if self.adaptive is not None else "fixed"

    # -- one pass ---------------------------------------------------------------------------------------
    def _poses(self) -> tuple[Pose, Pose]:
        return self._body_a.pose(), self._body_b.pose()

    def _set_contact_flags(self, in_contact: bool) -> None:
        """Inputs with the roles ``contact_started`` (latched at first touch) and ``in_contact`` (now).

        Written only when they change: an FMU input holds its value, and a restored FMU state (rollback)
        holds the flags it was saved with, which are the current ones.
        """
        started = 1.0 if self.state.contact_started else 0.0
        now = (started, float(in_contact))
        if now == self._flags_set or not self._flag_subs:
            return
        self._flags_set = now
        flags = {"contact_started": started, "in_contact": now[1]}
        for sub in self._flag_subs:
            sub.set_inputs(flags)

    def _apply_connections(self) -> None:
        for to_sub, to_role, from_sub, from_role in self._connections:
            to_sub.set_inputs({to_role: from_sub.role(from_role)})

    def _measure_gap(self, exact: bool) -> tuple[float, bool]:
        """The gap after a step (m) and whether it was measured: a lower bound where one shows it is free.

        Unless ``exact``, the geometry query is skipped when the last measured gap minus the distance both
        (translating) bodies moved since is still above the near-contact band: then the phase is free
        either way, and the bound stands in for the gap (it is never recorded or logged).
        """
        query, rotating = self._query, self._rotating
        if not exact and query is not None:
            bound = gap_bound(query, self._body_a.origin_m(), self._body_b.origin_m())
            if bound > self._skip_above_m:
                return bound, False
        if not exact and rotating is not None:
            pose_a, pose_b = self._body_a.pose(), self._body_b.pose()
            bound = rotating.bound(pose_a, pose_b)
            if bound > self._skip_above_m:
                return bound, False
        if self._gap_from_origins is not None:
            origin_a, origin_b = self._body_a.origin_m(), self._body_b.origin_m()
            gap = self._gap_from_origins(origin_a, origin_b)
            self._query = (gap, origin_a, origin_b)
            return gap, True
        pose_a, pose_b = self._body_a.pose(), self._body_b.pose()
        gap = float(self.gap(pose_a, pose_b))
        if self._bound_ok:
            self._query = (gap, self._body_a.origin_m(), self._body_b.origin_m())
        elif rotating is not None:
            rotating.remember(gap, pose_a, pose_b)
        return gap, True

    def _set_wrench(self, wrench_b: Wrench, pose_a: Pose, pose_b: Pose) -> None:
        self._wrench_b = wrench_b
        self._wrench_is_zero = not (np.any(wrench_b.force_n) or np.any(wrench_b.torque_nm))
        self._sub_b.set_inputs(_wrench_roles(wrench_b))
        if self._sub_a is not None:
            # Reaction on A, in A's frame about A's origin: minus B's wrench moved through T_A_B.
            rel = pose_a.inverse() @ pose_b
            w_a = wrench_b.expressed_in(rel)
            self._sub_a.set_inputs(_wrench_roles(Wrench(-w_a.force_n, -w_a.torque_nm)))

    def _contact_step(self, pose_a: Pose, pose_b: Pose) -> int:
        """One pseudostep and the coupling's inputs for the step it starts; returns the step (ticks)."""
        st, sc = self.state, self.sc
        h = sc.steps.h_c_ticks if self.h_c_control is None else self.h_c_control.next_ticks()
        step = min(h, sc.stop_ticks - st.ticks)
        self._pseudostep(pose_a, pose_b, step)
        return step

    def _pseudostep(self, pose_a: Pose, pose_b: Pose, step: int) -> DaqReading:
        st = self.state
        rel = pose_a.inverse() @ pose_b
        self.transfer.set_trial(TrialDemand(st.n_pseudo_steps, st.time_s, rel))
        daq = self.transfer.get_daq()
        closed = self.interface.measured(st.time_s, ticks_to_seconds(step), daq.wrench_b_sim, pose_a, pose_b)
        plan = self.interface.coupling.last_plan
        if self.interface.scheme == "zoh" or plan is None:
            self._wrench_b = daq.wrench_b_sim
        else:
            self._wrench_b = Wrench.from_array(plan.start)
        self._wrench_is_zero = not (np.any(self._wrench_b.force_n) or np.any(self._wrench_b.torque_nm))
        if closed is not None:
            st.interface_energy_error_j, st.interface_energy_exchanged_j = closed.error_j, closed.exchanged_j
        if self.h_c_control is not None:
            # touching by the simulated geometry: the emulated lab's wrench scatters even without contact
            self.h_c_control.observe(closed, touching=st.phase == CONTACT, gap=(st.time_s, st.gap_m))
        st.n_pseudo_steps += 1
        st.lab_time_s += daq.lab_time_s
        st.peak_force_n = max(st.peak_force_n, daq.wrench_b_sim.force_magnitude_n)
        st.max_tracking_error_m = max(st.max_tracking_error_m, daq.tracking_error_m)
        st.max_tracking_error_deg = max(st.max_tracking_error_deg, daq.tracking_error_deg)
        record = PseudostepRecord(
            index=st.n_pseudo_steps - 1,
            t=st.time_s,
            phase=st.phase,
            contact_index=st.n_contact_phases,
            gap_m=st.gap_m,
            demand=rel.to_list(),
            achieved=daq.pose_achieved_a_b_sim.to_list(),
            tracking_error_m=daq.tracking_error_m,
            tracking_error_deg=daq.tracking_error_deg,
            wrench_b_sim=daq.wrench_b_sim.as_array().tolist(),
            wrench_sensor_lab=daq.wrench_sensor_lab.as_array().tolist(),
            sslc_state=daq.sslc_state,
            lab_time_s=daq.lab_time_s,
            lab_time_total_s=st.lab_time_s,
            penetration_lab_m=daq.penetration_lab_m,
            h_c_s=ticks_to_seconds(step),
            **_energy_fields(closed, self.interface.energy.error_j, self.interface.energy.error_rel),
        )
        self.history.pseudosteps.append(record)
        self.recorder.write("/pseudostep", st.ticks * NS_PER_TICK, record.to_message())
        if st.n_pseudo_steps > self.sc.max_pseudo_steps:
            raise RpsdtError(
                f"{self.sc.path}: run.max_pseudo_steps = {self.sc.max_pseudo_steps} reached at t = "
                f"{st.time_s:.6f} s; raise it if the test really needs more pseudosteps."
            )
        return daq

    def _classify(self, gap_m: float) -> str:
        if gap_m <= 0.0:
            return CONTACT
        if gap_m <= self.sc.steps.near_contact_m:
            return NEAR
        return FREE

    def _record(self, force: bool) -> None:
        st = self.state
        self._steps_since_record += 1
        if not force and self._steps_since_record < self.sc.record_every:
            return
        self._steps_since_record = 0
        t_ns = st.ticks * NS_PER_TICK
        t = st.time_s
        values = {}
        for name, sub in self.subs.items():
            values[name] = sub.values
            msg: dict[str, Any] = {"t": t}
            msg.update(zip(sub.recorded_names, sub.values, strict=True))
            self.recorder.write(f"/substructure/{name}", t_ns, msg)
        wrench = [0.0] * 6 if self._wrench_is_zero else self._wrench_b.as_array().tolist()
        self.recorder.write("/contact", t_ns, {"t": t, "phase": st.phase, "gap_m": st.gap_m,
                                               "contact_index": st.n_contact_phases, "wrench_b_sim": wrench})
        self.history.add_sample(t, values, st.gap_m, wrench, st.phase)

    # -- the loop ---------------------------------------------------------------------------------------
    def initialize(self) -> None:
        # Connected inputs are set inside initialization mode, so t = 0 already shows the connected values.
        fmus = [sub for sub in self._sub_list if isinstance(sub, FmuSubstructure)]
        if len(fmus) == len(self._sub_list):
            initialize_connected(fmus, self._connections, self.state.time_s)  # type: ignore[arg-type]
        else:  # scripted substructures (tests): each initialises itself, then the connections apply
            for sub in self._sub_list:
                sub.initialize(self.state.time_s)
            self._apply_connections()
        self.transfer.setup()

    def _enter_phase(self) -> bool:
        """Classify the last gap, count contact phases and close a left zone; True inside the zone."""
        st = self.state
        phase = self._classify(st.gap_m)
        in_zone = phase != FREE
        if phase == CONTACT and st.phase != CONTACT:
            st.n_contact_phases += 1
            st.contact_started = True
        if st.in_zone and not in_zone:
            st.lab_time_s += self.transfer.end_contact_phase()
            closed = self.interface.zone_ended(*self._poses())
            if closed is not None:
                st.interface_energy_error_j, st.interface_energy_exchanged_j = closed.error_j, closed.exchanged_j
            if self.h_c_control is not None:
                self.h_c_control.zone_ended()
        st.phase, st.in_zone = phase, in_zone
        return in_zone

    def _free_step_ticks(self) -> int:
        st, sc = self.state, self.sc
        left = sc.stop_ticks - st.ticks
        if self.adaptive is None:
            return min(sc.steps.h_s_ticks, left)
        return self.adaptive.next_step_ticks(st.ticks, left)

    def _step_fmus(self, step: int) -> bool:
        """Step every FMU by ``step`` ticks and read their outputs; True if one returned early (FMI 3.0)."""
        t, h = self.state.time_s, ticks_to_seconds(step)
        early = False
        for sub in self._sub_list:
            early |= sub.step(t, h)
        for sub in self._sub_list:
            sub.refresh()
        return early

    def _coast(self, progress_every: int) -> bool:
        """Fixed free steps of h_s in one tight loop while the phase stays free; True if it took any.

        Each step is what the regular pass would make of it: the gap is the last measured gap less how far
        the (translating) bodies moved since, unless that bound no longer clears the near-contact band or
        a record is due, when it is measured and the step recorded as the regular pass does. The loop
        leaves the pass to the regular one at a measured gap that is not free, before a progress report
        and before the stop time. Flags, time arithmetic and counters are the regular pass's, so the run
        is the same to the bit.
        """
        st, sc, query = self.state, self.sc, self._query
        if query is None:
            return False
        h_s = sc.steps.h_s_ticks
        n = (sc.stop_ticks - st.ticks) // h_s - 1
        if self.progress is not None:
            n = min(n, progress_every - 1 - st.n_steps % progress_every)
        if n <= 0:
            return False
        self._set_contact_flags(False)
        g_q, (ax, ay, az), (bx, by, bz) = query
        clear, sqrt, every = self._skip_above_m, math.sqrt, sc.record_every
        origin_a, origin_b = self._body_a.origin_m, self._body_b.origin_m
        steppers = [sub.step for sub in self._sub_list]
        readers = [sub.refresh for sub in self._sub_list]
        h = ticks_to_seconds(h_s)
        ticks, n_steps, since_record, gap = st.ticks, st.n_steps, self._steps_since_record, st.gap_m
        for _ in range(n):
            t = ticks_to_seconds(ticks)
            for step in steppers:
                step(t, h)
            for read in readers:
                read()
            ticks += h_s
            n_steps += 1
            # gap_bound written out: the call alone would add ~8 % to a coasted step, the master's overhead.
            (cx, cy, cz), (dx, dy, dz) = origin_a(), origin_b()
            bound = g_q - sqrt((cx - ax) ** 2 + (cy - ay) ** 2 + (cz - az) ** 2) \
                - sqrt((dx - bx) ** 2 + (dy - by) ** 2 + (dz - bz) ** 2)
            if bound > clear and since_record + 1 < every:
                since_record, gap = since_record + 1, bound
                continue
            # The gap is measured (the bound closed in, or a record is due) and the step recorded.
            st.ticks, st.n_steps, self._steps_since_record = ticks, n_steps, since_record
            st.gap_m, _ = self._measure_gap(exact=True)
            free = self._classify(st.gap_m) == FREE
            self._record(force=not free)
            if not free or self._query is None:
                return True
            since_record, gap = self._steps_since_record, st.gap_m
            g_q, (ax, ay, az), (bx, by, bz) = self._query
        st.ticks, st.n_steps, st.gap_m, self._steps_since_record = ticks, n_steps, gap, since_record
        return True

    def _try_long_step(self, step: int) -> bool:
        """A long free step from a saved state; False (and everything rolled back) if the gap closed."""
        assert self._saver is not None and self.adaptive is not None
        query = self._query
        self._saver.save()
        early = self._step_fmus(step)
        gap, _ = self._measure_gap(exact=True)
        if early or self._classify(gap) != FREE:
            self._saver.restore()
            self._query = query
            self.adaptive.rolled_back(self.state.ticks, step)
            return False
        self.adaptive.n_long_steps += 1
        self.state.gap_m = gap
        return True

    def run(self) -> MasterState:
        """Run from the current state to the stop time; returns the final state.

        Each pass of the loop is a contact pass (a pseudostep and a step of the contact step) inside the
        contact zone, or a free pass (coasting, a long adaptive step or one step of h_s) outside it.
        """
        st, sc = self.state, self.sc
        if st.n_steps == 0:
            self._start()
        # Fixed free steps coast (see _coast) where the gap bound applies and no input is coupled per step.
        can_coast = self.coasting and self.adaptive is None and self._bound_ok and not self._connections
        try:
            while st.ticks < sc.stop_ticks:
                if self._enter_phase():
                    self._contact_pass()
                else:
                    self._free_pass(can_coast)
        finally:
            if self._saver is not None:
                self._saver.free()
        return st

    #: A progress report at least every this many steps.
    PROGRESS_EVERY = 2000

    def _start(self) -> None:
        """The first pass's gap, measured, and the first record."""
        st = self.state
        st.gap_m, _ = self._measure_gap(exact=True)
        if self.adaptive is not None:
            self.adaptive.observe(st.ticks, st.gap_m)
        self._record(force=True)

    def _contact_pass(self) -> None:
        """Inside the zone: a pseudostep, the coupling's inputs, and one contact step of the FMUs."""
        st, sc = self.state, self.sc
        step = self._contact_step(*self._poses())
        if self.adaptive is not None:
            self.adaptive.reset()
        self._apply_connections()
        self._set_contact_flags(st.phase == CONTACT)
        self._step_fmus(step)
        st.ticks += step
        st.n_steps += 1
        st.gap_m, _ = self._measure_gap(exact=True)
        if self.adaptive is not None:
            self.adaptive.observe(st.ticks, st.gap_m)
        self._record(force=True)
        every = sc.checkpoint_every
        if every and self.checkpoint is not None and st.n_pseudo_steps % every == 0:
            self.checkpoint(self)
        if self.progress is not None:
            self.progress(st)

    def _free_pass(self, can_coast: bool) -> None:
        """Outside the zone: zero wrench, then coasting, one long adaptive step or one step of h_s."""
        st, sc, adaptive = self.state, self.sc, self.adaptive
        if not self._wrench_is_zero:
            self._set_wrench(Wrench.zero(), *self._poses())
            self.interface.clear()
        if can_coast and self._coast(self.PROGRESS_EVERY):
            return
        step = self._free_step_ticks()
        self._apply_connections()
        self._set_contact_flags(st.phase == CONTACT)
        long_step = step > sc.steps.h_s_ticks
        if long_step:
            if not self._try_long_step(step):
                return  # retaken at h_s from the same state: the loop goes round again
        else:
            self._step_fmus(step)
        st.ticks += step
        st.n_steps += 1
        if not long_step:
            # Exact where it is seen (records) and where the step controller needs it.
            exact = (self._steps_since_record + 1 >= sc.record_every
                     or (adaptive is not None and st.ticks >= adaptive.fine_until_ticks))
            st.gap_m, exact = self._measure_gap(exact)
            if adaptive is not None and exact:
                adaptive.observe(st.ticks, st.gap_m)
        elif adaptive is not None:
            adaptive.observe(st.ticks, st.gap_m)
        # Every long step is recorded: each stands for many steps of h_s, so skipping some would leave free
        # flight with hardly a sample (record_every counts communication steps).
        self._record(force=long_step or self._classify(st.gap_m) != FREE)
        if self.progress is not None and (long_step or st.n_steps % self.PROGRESS_EVERY == 0):
            self.progress(st)

    def final_pose_b_in_a(self) -> np.ndarray | None:
        """Where body A's frame origin sits in body B's frame now (for AAR: the nozzle tip in the drogue)."""
        try:
            pose_a, pose_b = self._poses()
        except Exception:  # substructures already closed or never initialised
            return None
        return (pose_b.inverse() @ pose_a).position_m

    # -- checkpoints ------------------------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """The master's own state as JSON-ready data (FMU and transfer states are saved beside it)."""
        snap: dict[str, Any] = {"state": dataclasses.asdict(self.state),
                                "wrench_b": self._wrench_b.as_array().tolist(),
                                "steps_since_record": self._steps_since_record}
        if self.adaptive is not None:
            snap["adaptive"] = self.adaptive.snapshot()
        snap["interface"] = self.interface.snapshot()
        if self.h_c_control is not None:
            snap["h_c_control"] = self.h_c_control.snapshot()
        return snap

    def restore(self, snapshot: dict[str, Any], history: RunHistory) -> None:
        """Continue from ``snapshot``, with the history recorded up to it."""
        self.state = MasterState(**snapshot["state"])
        self._wrench_b = Wrench.from_array(snapshot["wrench_b"])
        self._wrench_is_zero = not np.any(self._wrench_b.as_array())
        self._steps_since_record = int(snapshot["steps_since_record"])
        self._flags_set = None  # the restored FMU states hold their own flags: write them afresh
        self._query = None
        if self._rotating is not None:
            self._rotating.forget()
        if self.adaptive is not None and "adaptive" in snapshot:
            self.adaptive.restore(snapshot["adaptive"])
        if "interface" in snapshot:
            self.interface.restore(snapshot["interface"])
        if self.h_c_control is not None and "h_c_control" in snapshot:
            self.h_c_control.restore(snapshot["h_c_control"])
        self.history = history
