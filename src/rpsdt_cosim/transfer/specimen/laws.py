"""Adapters from the specimen laws of ``transfer.specimen`` to the seams ``NormalLaw`` and ``LabSpecimen``.

The laws' parameters are read from the scenario at load (:mod:`rpsdt_cosim.scenario.specimen_tables`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer.specimen.lab_specimen import ContactPath, ContactSample
from rpsdt_cosim.transfer.specimen.probe_drogue import ProbeDrogueContact
from rpsdt_cosim.transfer.specimen.tennis_ball import TennisBallLaw, TennisBallParams, TennisBallState


class TennisBallNormalLaw:
    """The tennis ball as a quasi-static specimen: hysteresis and creep, never the viscous term."""

    def __init__(self, params: TennisBallParams) -> None:
        self.law = TennisBallLaw(params)

    def force(self, delta_m: float, lab_dt_s: float = 0.0) -> float:
        return self.law.force(delta_m, lab_dt_s)

    def force_path(self, deltas_m: Sequence[float], lab_dt_s: float = 0.0) -> list[float]:
        return self.law.force_path(deltas_m, lab_dt_s)

    def peek(self, delta_m: float) -> float:
        return self.law.peek(delta_m)

    def state(self) -> dict[str, Any]:
        return self.law.state().to_dict()

    def restore(self, state: Mapping[str, Any]) -> None:
        self.law.restore(TennisBallState.from_dict(dict(state)))


class ProbeDrogueSpecimen:
    """The scaled probe (specimen A, on the KUKA) against the scaled drogue (specimen B, on the ABB)."""

    def __init__(self, contact: ProbeDrogueContact) -> None:
        self.contact = contact

    def evaluate(self, pose_lab_a: Pose, pose_lab_b: Pose, lab_dt_s: float) -> ContactSample:
        result = self.contact.wrench_on_drogue(pose_lab_a, pose_lab_b, lab_dt_s)
        return ContactSample(result.wrench_drogue, result.penetration_m)

    def peek(self, pose_lab_a: Pose, pose_lab_b: Pose) -> ContactSample:
        result = self.contact.peek(pose_lab_a, pose_lab_b)
        return ContactSample(result.wrench_drogue, result.penetration_m)

    def evaluate_path(self, poses_lab_a: PoseBatch, poses_lab_b: PoseBatch, lab_dt_s: float,
                      advance: bool = True) -> ContactPath:
        """``evaluate`` (or ``peek``) at every row in turn: :meth:`ProbeDrogueContact.evaluate_path`."""
        wrench, penetration = self.contact.evaluate_path(poses_lab_a, poses_lab_b, lab_dt_s, advance)
        return ContactPath(wrench, penetration)

    def state(self) -> dict[str, Any]:
        return self.contact.state().to_dict()

    def restore(self, state: dict[str, Any]) -> None:
        self.contact.restore(dict(state))
