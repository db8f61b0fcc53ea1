"""The master's "cannot have closed" bound for bodies that rotate, so free steps skip the exact gap query.

After a step, every point of a body has moved by at most its origin's displacement plus the chord of its
rotation at the body's reach (the largest distance of its geometry from its origin): ``|dp| + 2 r sin(theta
/ 2)``, theta the angle of the rotation since, ``cos(theta / 2) = |q . q_then|``. The distance between the
two bodies' point sets cannot shrink by more than the two movements together, so the gap measured then,
less both, is a lower bound of the gap now. The master uses it only to skip queries in free flight, above
the near-contact band; records and the phase's edges are measured exactly.
"""

from __future__ import annotations

import math

from rpsdt_cosim.master.state import GapFunction
from rpsdt_cosim.spatial import Pose


class RotatingGapBound:
    """The last exact gap with both poses, and the bound it gives for new poses."""

    def __init__(self, reach_a_m: float, reach_b_m: float) -> None:
        self.reach_m = (reach_a_m, reach_b_m)
        self._query: tuple[float, Pose, Pose] | None = None

    @staticmethod
    def for_gap(gap: GapFunction) -> RotatingGapBound | None:
        """The bound for the master's gap function, if it says how far its bodies reach (finitely)."""
        reach = getattr(gap, "reach_m", None)
        if reach is None:
            return None
        reach_a, reach_b = reach()
        return RotatingGapBound(reach_a, reach_b) if math.isfinite(reach_a) and math.isfinite(reach_b) else None

    def remember(self, gap_m: float, pose_a: Pose, pose_b: Pose) -> None:
        self._query = (gap_m, pose_a, pose_b)

    def forget(self) -> None:
        self._query = None

    def bound(self, pose_a: Pose, pose_b: Pose) -> float:
        """A lower bound of the gap at these poses (-inf before any exact gap)."""
        if self._query is None:
            return -math.inf
        gap_m, then_a, then_b = self._query
        return gap_m - _moved(then_a, pose_a, self.reach_m[0]) - _moved(then_b, pose_b, self.reach_m[1])


def _moved(then: Pose, now: Pose, reach_m: float) -> float:
    """The furthest any point of the body (within ``reach_m`` of its origin) has moved from ``then``."""
    (x0, y0, z0), (x1, y1, z1) = then.position_m, now.position_m
    q0, q1 = then.quat_wxyz, now.quat_wxyz
    cos_half = min(1.0, abs(float(q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3])))
    chord = 2.0 * reach_m * math.sqrt(max(0.0, 1.0 - cos_half * cos_half))
    return math.sqrt(float((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)) + chord
