"""Where the contact force acts, for the scene: a point of the simulated bodies' contact, in the sim frame.

* AAR parts (probe on drogue): the mid-point of the witness points of the deepest overlap (or the closest
  approach), as the specimen layer defines a contact point (``geometry.parts.ContactGeometry``).
* A compliant ball between plates (``tennis_ball``): the ball is a standoff on its base plate, so the rigid
  witness points lie on the base and on the other body; the force acts where the ball's axis along the
  contact normal meets the other body's surface, i.e. on that surface and on the squeezed ball's top.
* Other rigid primitives: the mid-point of FCL's witness points.

Within ``depth / 2`` of both surfaces where the bodies overlap by ``depth``; on the other body's surface
(to rounding) for the ball.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.geometry.phase import PART_SHAPES, BodyGeometry, full_scale_part, proximity
from rpsdt_cosim.scenario.model import BodySpec
from rpsdt_cosim.spatial import Pose


class ContactPoint:
    """``point(pose_a, pose_b)``: the contact point of bodies A and B (sim frame, m) and the signed gap."""

    def __init__(self, spec_a: BodySpec, spec_b: BodySpec) -> None:
        self._parts = None
        if spec_a.shape in PART_SHAPES and spec_b.shape in PART_SHAPES:
            self._parts = (full_scale_part(spec_a.shape), full_scale_part(spec_b.shape))
            self._offsets = (spec_a.geometry_offset, spec_b.geometry_offset)
        else:
            self._a = BodyGeometry(spec_a.shape, spec_a.dimensions_m, spec_a.geometry_offset)
            self._b = BodyGeometry(spec_b.shape, spec_b.dimensions_m, spec_b.geometry_offset)

    def point(self, pose_a: Pose, pose_b: Pose) -> tuple[np.ndarray, float]:
        if self._parts is not None:
            from rpsdt_cosim.geometry.parts import distance

            c = distance(self._parts[0], pose_a @ self._offsets[0], self._parts[1], pose_b @ self._offsets[1])
            return c.contact_point_m, c.signed_distance_m
        a, b = self._a, self._b
        prox = proximity(a, pose_a, b, pose_b)
        rigid_m = prox.gap_m + a.standoff_m + b.standoff_m  # distance of the rigid geometries
        for ball, pose, sign in ((a, pose_a, 1.0), (b, pose_b, -1.0)):
            if ball.load_point_m is not None:  # the ball's centre, half its free length above its base
                centre = pose.transform_point(ball.load_point_m)
                return centre + sign * prox.normal * (rigid_m - 0.5 * ball.standoff_m), prox.gap_m
        return prox.point_m, prox.gap_m
