"""The master's side of the interface: the coupling scheme, the energy monitor and the FMU inputs they set.

One ``Interface`` per run. At every pseudostep the master hands it the measured wrench and the poses;
it closes the step that ended there on the energy monitor, plans the step that starts (master/coupling.py)
and writes the plan to body B's substructure (and the reaction to A's, when the scenario asks for it):
the wrench roles, their time derivatives for an FMU that can interpolate its inputs, and the stiffness
roles. Under ``zoh`` it writes exactly what the master always wrote, so those runs stay the same to the bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from rpsdt_cosim.master.coupling import Coupling, Plan, own_displacement, stiffness_role
from rpsdt_cosim.master.energy import EnergyMonitor, StepEnergy, displacement
from rpsdt_cosim.master.noise import WrenchScatter, noise_gain2
from rpsdt_cosim.scenario.spec import WRENCH_ROLES
from rpsdt_cosim.spatial import Pose, Wrench


class InputSink(Protocol):
    """What the interface needs of a substructure (fmu.substructure.Substructure, or a test's fake)."""

    input_roles: tuple[str, ...]

    def set_inputs(self, values: dict[str, float]) -> None: ...


def _roles(values: np.ndarray) -> dict[str, float]:
    return dict(zip(WRENCH_ROLES, map(float, values), strict=True))


def _can_interpolate(sub: InputSink) -> bool:
    return bool(getattr(sub, "can_interpolate_inputs", False))


@dataclass
class _OpenStep:
    measured: np.ndarray
    plan: Plan
    rel: Pose
    b: tuple[np.ndarray, np.ndarray]
    h_s: float
    #: g^2 of master/noise.py: how the measurements' scatter enters this step's energy error.
    gain2: float = 2.0


class Interface:
    """Applies the measured wrench by the scenario's scheme and keeps the energy books."""

    def __init__(self, scheme: str, sub_b: InputSink, sub_a: InputSink | None,
                 k0_diagonal: tuple[float, ...] = (), note: Callable[[str], None] | None = None,
                 scatter: WrenchScatter | None = None) -> None:
        self.sub_b, self.sub_a = sub_b, sub_a
        #: The measured wrench's scatter, for the h_c controller (None: no scatter, as with the ideal transfer).
        self.scatter = scatter
        roles = set(sub_b.input_roles)
        self._k_roles = [(w, q, stiffness_role(w, q)) for w in range(6) for q in range(6)
                         if stiffness_role(w, q) in roles]
        k0 = np.diag(np.asarray(k0_diagonal, dtype=float)) if k0_diagonal else np.zeros((6, 6))
        self.coupling = Coupling(scheme, can_interpolate=_can_interpolate(sub_b),
                                 takes_stiffness=bool(self._k_roles), k_initial=k0)
        self.energy = EnergyMonitor()
        self._open: _OpenStep | None = None
        self._extras_set = False  # rates or stiffness written and not yet cleared
        if note is not None and scheme != self.coupling.effective:
            note(f"coupling = '{scheme}': the FMU of body B declares no stiffness input roles (k_<wrench>_<coord>, "
                 f"e.g. k_fz_z); it gets the '{self.coupling.effective}' scheme instead.")
        if note is not None and self.coupling.effective == "predictor" and not self.coupling.can_interpolate:
            note("coupling = 'predictor': the FMU of body B cannot interpolate its inputs "
                 "(canInterpolateInputs = false); the predicted wrench is held at its mid-step value.")

    @property
    def scheme(self) -> str:
        return self.coupling.effective

    def measured(self, t: float, h_s: float, wrench: Wrench, pose_a: Pose, pose_b: Pose) -> StepEnergy | None:
        """A pseudostep measured ``wrench`` at these poses: close the last step, plan and write the next."""
        rel = pose_a.inverse() @ pose_b
        w = wrench.as_array()
        b = (pose_b.position_m, pose_b.rotation)
        if self.scatter is not None:
            self.scatter.observe(w)
        closed = self._close(rel, b, w)
        plan = self.coupling.plan(t, h_s, w, *b)
        prev = self._open
        extrapolated = (self.scheme != "zoh" and prev is not None and prev.h_s > 0.0 and bool(np.any(w))
                        and bool(np.any(prev.measured)))
        gain2 = noise_gain2(extrapolated, h_s / prev.h_s if extrapolated and prev is not None else 0.0)
        self._open = _OpenStep(w, plan, rel, b, h_s, gain2)
        self._write(plan, rel)
        return closed

    def zone_ended(self, pose_a: Pose, pose_b: Pose) -> StepEnergy | None:
        """The bodies left the contact zone: the last step ends at zero wrench; the scheme forgets the zone."""
        closed = self._close(pose_a.inverse() @ pose_b, (pose_b.position_m, pose_b.rotation), np.zeros(6))
        self._open = None
        self.coupling.end_zone()
        if self.scatter is not None:
            self.scatter.zone_ended()
        return closed

    def clear(self) -> None:
        """Zero the rates and stiffness the scheme wrote (the free phase's wrench is zero and held)."""
        if self._extras_set:
            self._extras_set = False
            self._write_extras(np.zeros(6), np.zeros((6, 6)), self.coupling.can_interpolate, bool(self._k_roles))

    def _close(self, rel: Pose, b: tuple[np.ndarray, np.ndarray], w_end: np.ndarray) -> StepEnergy | None:
        o = self._open
        if o is None:
            return None
        dq = displacement(o.rel, rel)
        applied = o.plan.applied(o.h_s, own_displacement(o.b, b))
        noise = self.scatter.work_sigma(dq, o.gain2) if self.scatter is not None else 0.0
        return self.energy.close(applied, (o.measured, w_end), dq, noise)

    def _write(self, plan: Plan, rel: Pose) -> None:
        self.sub_b.set_inputs(_roles(plan.start))
        if self.sub_a is not None:
            # Reaction on A, in A's frame about A's origin: minus B's wrench moved through T_A_B (held).
            w_a = Wrench.from_array(plan.start).expressed_in(rel)
            self.sub_a.set_inputs(_roles(-w_a.as_array()))
        rate = plan.rate if (plan.rate is not None and not plan.held_midpoint) else None
        if rate is None and plan.stiffness is None:
            self.clear()  # a held step after interpolated ones: the FMU must not keep the old rate
        else:
            self._extras_set = True
            self._write_extras(rate if rate is not None else np.zeros(6),
                               plan.stiffness if plan.stiffness is not None else np.zeros((6, 6)),
                               rate is not None and self.coupling.can_interpolate, plan.stiffness is not None)

    def _write_extras(self, rate: np.ndarray, k: np.ndarray, rates: bool, stiffness: bool) -> None:
        if rates:
            setter = getattr(self.sub_b, "set_input_derivatives", None)
            if setter is not None:
                setter(_roles(rate))
        if stiffness and self._k_roles:
            self.sub_b.set_inputs({role: float(k[w, q]) for w, q, role in self._k_roles})

    def snapshot(self) -> dict[str, Any]:
        """Everything the interface remembers, JSON-ready (a resumed run continues the same books)."""
        o = self._open
        return {"energy": self.energy.snapshot(), "coupling": self.coupling.snapshot(),
                "extras_set": self._extras_set,
                "scatter": None if self.scatter is None else self.scatter.snapshot(),
                "open": None if o is None else {"measured": o.measured.tolist(), "plan": o.plan.to_json(),
                                                "rel": o.rel.to_list(), "b_position": o.b[0].tolist(),
                                                "b_rotation": o.b[1].tolist(), "h_s": o.h_s, "gain2": o.gain2}}

    def restore(self, snap: dict[str, Any]) -> None:
        self.energy.restore(snap["energy"])
        self.coupling.restore(snap["coupling"])
        self._extras_set = bool(snap["extras_set"])
        if self.scatter is not None and snap.get("scatter") is not None:
            self.scatter.restore(snap["scatter"])
        o = snap["open"]
        self._open = None if o is None else _OpenStep(
            np.array(o["measured"]), Plan.from_json(o["plan"]), Pose.from_list(o["rel"]),
            (np.array(o["b_position"]), np.array(o["b_rotation"])), float(o["h_s"]), float(o.get("gain2", 2.0)))
