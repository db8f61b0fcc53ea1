"""The specimens as the transfer system sees them: two lab-scale parts and the wrench between them.

A ``LabSpecimen`` takes the lab poses of specimen A and specimen B and returns the wrench acting on B
(in B's specimen frame, about its origin). ``evaluate`` advances the specimen's memory (hysteresis,
creep, friction) by ``lab_dt_s`` of lab time; ``peek`` does not. A specimen may also offer
``evaluate_path`` (``PathSpecimen``): the same, for every cycle of a motion in one call.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from rpsdt_cosim.geometry.phase import BodyGeometry, proximity, proximity_path
from rpsdt_cosim.scenario.settings import check_bounds
from rpsdt_cosim.scenario.specimen_tables import LinearSpringParams
from rpsdt_cosim.spatial import Pose, PoseBatch, Wrench, cross3, cross_rows


@dataclass(frozen=True)
class ContactSample:
    """The contact state at one pair of lab poses."""

    wrench_b: Wrench
    penetration_m: float


@dataclass(frozen=True, eq=False)
class ContactPath:
    """The contact state along a motion, one row per cycle: ``ContactSample`` for many pose pairs.

    ``wrench_b`` (m, 6) ``[f, m]`` on B in B's frame about its origin (N, N m); ``penetration_m`` (m,).
    """

    wrench_b: np.ndarray
    penetration_m: np.ndarray

    def sample(self, k: int) -> ContactSample:
        """Row ``k`` as a ``ContactSample``."""
        row = self.wrench_b[k]
        return ContactSample(Wrench._trusted(row[:3].copy(), row[3:].copy()), float(self.penetration_m[k]))


class LabSpecimen(Protocol):
    def evaluate(self, pose_lab_a: Pose, pose_lab_b: Pose, lab_dt_s: float) -> ContactSample: ...

    def peek(self, pose_lab_a: Pose, pose_lab_b: Pose) -> ContactSample: ...

    def state(self) -> dict[str, Any]: ...

    def restore(self, state: dict[str, Any]) -> None: ...


class PathSpecimen(LabSpecimen, Protocol):
    """A specimen that can be loaded along a whole motion at once (the emulator's fast path)."""

    def evaluate_path(self, poses_lab_a: PoseBatch, poses_lab_b: PoseBatch, lab_dt_s: float,
                      advance: bool = True) -> ContactPath:
        """``evaluate`` (or ``peek`` if not ``advance``) at each row in turn, ``lab_dt_s`` apart."""
        ...


class NormalLaw(Protocol):
    """A force-penetration law with memory (N from m).

    ``delta_m <= 0`` is out of contact: the force is 0 and only lab time passes (creep recovers); the
    negative value itself carries no meaning, so the fast path may pass a bound of it. A law may also
    offer ``force_path(deltas_m, lab_dt_s) -> forces`` (``force`` at each in turn, ``lab_dt_s`` apart),
    which ``NormalContactSpecimen.evaluate_path`` then uses instead of calling ``force`` per cycle.
    """

    def force(self, delta_m: float, lab_dt_s: float = 0.0) -> float: ...

    def peek(self, delta_m: float) -> float: ...

    def state(self) -> dict[str, Any]: ...

    def restore(self, state: dict[str, Any]) -> None: ...


@dataclass
class LinearSpringLaw:
    """F = k * delta: rate-independent, no memory. The verification specimen with a closed-form answer."""

    stiffness_n_per_m: float = LinearSpringParams().stiffness_n_per_m  # declared with its bounds there

    def __post_init__(self) -> None:
        check_bounds(self, "linear spring", LinearSpringParams)

    def force(self, delta_m: float, lab_dt_s: float = 0.0) -> float:
        return self.stiffness_n_per_m * max(0.0, delta_m)

    def force_path(self, deltas_m: Sequence[float], lab_dt_s: float = 0.0) -> list[float]:
        """``force`` at each approach in turn (no memory, so all at once)."""
        # fmax, as max(0.0, d) does, gives 0 for a NaN approach.
        forces: list[float] = (self.stiffness_n_per_m * np.fmax(0.0, np.asarray(deltas_m, dtype=float))).tolist()
        return forces

    def peek(self, delta_m: float) -> float:
        return self.force(delta_m)

    def state(self) -> dict[str, Any]:
        return {}

    def restore(self, state: dict[str, Any]) -> None:
        return None


class NormalContactSpecimen:
    """Two parts whose approach ``delta`` (m) a ``NormalLaw`` resists, along the contact normal.

    ``delta`` is minus the signed gap of ``geometry.phase.proximity``: the overlap of rigid parts, or the
    compression of a compliant part (a ball squeezed between its base and the plate). The force acts on
    B along the normal from A to B, at the compliant part's load line (the ball's axis) or else at the
    witness midpoint.
    """

    def __init__(self, part_a: BodyGeometry, part_b: BodyGeometry, law: NormalLaw) -> None:
        self.part_a, self.part_b, self.law = part_a, part_b, law

    def _contact(self, pose_lab_a: Pose, pose_lab_b: Pose) -> tuple[float, np.ndarray, np.ndarray]:
        prox = proximity(self.part_a, pose_lab_a, self.part_b, pose_lab_b)
        point = prox.point_m
        if self.part_a.load_point_m is not None:
            # The ball's force acts on the line through its centre, where it touches B.
            centre = pose_lab_a.transform_point(self.part_a.load_point_m)
            point = centre + (0.5 * self.part_a.standoff_m + 0.5 * min(prox.gap_m, 0.0)) * prox.normal
        return -prox.gap_m, prox.normal, point

    def _wrench(self, force_n: float, normal: np.ndarray, point_lab: np.ndarray, pose_lab_b: Pose) -> Wrench:
        if force_n == 0.0:
            return Wrench.zero()
        R_t = pose_lab_b.rotation.T
        f_b = R_t @ (force_n * normal)
        r_b = R_t @ (point_lab - pose_lab_b.position_m)
        return Wrench(f_b, cross3(r_b, f_b))

    def evaluate(self, pose_lab_a: Pose, pose_lab_b: Pose, lab_dt_s: float) -> ContactSample:
        delta, normal, point = self._contact(pose_lab_a, pose_lab_b)
        force = self.law.force(delta, lab_dt_s)
        return ContactSample(self._wrench(force, normal, point, pose_lab_b), max(delta, 0.0))

    def peek(self, pose_lab_a: Pose, pose_lab_b: Pose) -> ContactSample:
        delta, normal, point = self._contact(pose_lab_a, pose_lab_b)
        return ContactSample(self._wrench(self.law.peek(delta), normal, point, pose_lab_b), max(delta, 0.0))

    def evaluate_path(self, poses_lab_a: PoseBatch, poses_lab_b: PoseBatch, lab_dt_s: float,
                      advance: bool = True) -> ContactPath:
        """``evaluate`` at every row in turn (or ``peek``), geometry and wrenches formed for all rows at once.

        The law still sees every row's approach in order, so its memory follows the whole path; rows where
        the bodies provably cannot touch (``proximity_path``) pass it a negative bound of ``delta``.
        """
        prox = proximity_path(self.part_a, poses_lab_a, self.part_b, poses_lab_b)
        delta = -prox.gap_m
        law = self.law
        force_path = getattr(law, "force_path", None)
        if advance and force_path is not None:
            force = np.array(force_path(delta.tolist(), lab_dt_s), dtype=float)
        elif advance:  # map over the bound method: the cheapest Python loop for 250 calls in order
            force = np.array(list(map(law.force, delta.tolist(), itertools.repeat(lab_dt_s, len(delta)))))
        else:
            force = np.array(list(map(law.peek, delta.tolist())))
        point, normal = prox.point_m, prox.normal
        load_point = self.part_a.load_point_m
        if load_point is not None:
            # The ball's centre moves with A: once for a specimen at rest, else row by row.
            centre = (poses_lab_a.rotation[0] @ load_point + poses_lab_a.position_m[0] if poses_lab_a.constant
                      else poses_lab_a.transform_points(load_point))
            lever = 0.5 * self.part_a.standoff_m + 0.5 * np.minimum(prox.gap_m, 0.0)
            point = centre + lever[:, None] * normal
        loaded = force != 0.0
        wrench = np.zeros((len(force), 6))
        if loaded.any():
            # As _wrench row by row: R_b^T (F n) and (R_b^T (point - p_b)) x f_b; rows without force stay 0.
            every = bool(loaded.all())  # in contact the whole motion: no row selection needed
            R = poses_lab_b.rotation if every else poses_lab_b.rotation[loaded]
            f_lab = force[:, None] * normal if every else force[loaded, None] * normal[loaded]
            arm = point - poses_lab_b.position_m if every else point[loaded] - poses_lab_b.position_m[loaded]
            f_b = np.einsum("kji,kj->ki", R, f_lab)
            r_b = np.einsum("kji,kj->ki", R, arm)
            if every:
                wrench[:, :3], wrench[:, 3:] = f_b, cross_rows(r_b, f_b)
            else:
                wrench[loaded, :3], wrench[loaded, 3:] = f_b, cross_rows(r_b, f_b)
        return ContactPath(wrench, np.maximum(delta, 0.0))

    def state(self) -> dict[str, Any]:
        return {"law": self.law.state()}

    def restore(self, state: dict[str, Any]) -> None:
        self.law.restore(state["law"])
