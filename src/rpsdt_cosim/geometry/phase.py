"""The simulated contact geometry the master uses to find free, near-contact and contact phases.

Built with python-fcl from the scenario's body shapes (simulation scale). The signed distance is FCL's
exact separation distance while the bodies are apart, and minus FCL's penetration depth once they overlap
(FCL's own signed-distance mode carries a GJK tolerance of up to ~0.1 mm on these shapes, too coarse to
time a contact onset). Two separated boxes whose distance a face of one certifies (a plate over a base
plate) are measured in closed form instead, for all rows of a motion at once (:mod:`.box_distance`).

A compliant ball squeezed between two plates (``tennis_ball``) is modelled as its base plate plus a
standoff of one diameter: the gap is the plate-to-plate distance minus the diameter, so the compression
is right even at 90 % of the diameter, where a rigid sphere would already be pierced past its centre.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import fcl
import numpy as np

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.geometry.box_distance import BoxGap, fixed_rotation_box_gap, separated_box_distance
from rpsdt_cosim.spatial import Pose, PoseBatch

if TYPE_CHECKING:
    from rpsdt_cosim.geometry.parts import Part

#: Shapes that are whole AAR parts of ``geometry.parts`` rather than one primitive.
PART_SHAPES = ("probe", "drogue")

#: Gap (m) a bound must leave before ``proximity_path`` skips FCL: well above FCL's distance tolerance.
_OPEN_MARGIN_M = 1e-5
_NO_DISTANCE = float(np.finfo(float).max)
_NOWHERE = np.zeros(3)
Point = tuple[float, float, float]

#: The base plate under a ``tennis_ball`` body: its top face is the body frame's xy plane.
BALL_BASE_SIZE_M = 0.3
BALL_BASE_THICKNESS_M = 0.01


def fcl_geometry(shape: str, dimensions_m: Sequence[float]) -> fcl.CollisionGeometry:
    """An FCL geometry for a scenario shape (dimensions as ``scenario.load.SHAPE_DIMENSIONS`` says)."""
    dims = list(dimensions_m)
    if shape == "sphere":
        return fcl.Sphere(dims[0])
    if shape == "tennis_ball":
        return fcl.Box(BALL_BASE_SIZE_M, BALL_BASE_SIZE_M, BALL_BASE_THICKNESS_M)
    if shape in ("box", "plate"):
        return fcl.Box(*dims)
    if shape == "cylinder":
        return fcl.Cylinder(dims[0], dims[1])
    if shape in ("probe", "drogue"):
        from rpsdt_cosim.geometry import meshes

        return meshes.full_scale_geometry(shape)
    raise ScenarioError(f"unknown shape '{shape}'")


def _transform(pose: Pose) -> fcl.Transform:
    return fcl.Transform(pose.rotation, pose.position_m)


class BodyGeometry:
    """One body's collision object; ``place`` moves it to the body's current pose.

    ``standoff_m`` is the compliant part's free length that sits on the rigid geometry (a ball's diameter),
    ``load_point_m`` where its force acts, in the body frame (the ball's centre), or None.
    """

    def __init__(self, shape: str, dimensions_m: Sequence[float], geometry_offset: Pose) -> None:
        self.shape = shape
        self.offset = geometry_offset
        self.standoff_m = 0.0
        self.load_point_m: np.ndarray | None = None
        if shape == "tennis_ball":
            diameter = float(dimensions_m[0])
            self.standoff_m = diameter
            self.load_point_m = geometry_offset.transform_point([0.0, 0.0, diameter / 2.0])
            geometry_offset = geometry_offset @ Pose([0.0, 0.0, -BALL_BASE_THICKNESS_M / 2.0])
        self._shape_pose = geometry_offset
        self.geometry = fcl_geometry(shape, dimensions_m)
        self.obj = fcl.CollisionObject(self.geometry, fcl.Transform())
        #: Half edges (m) of the collision box, for the closed-form distance of two boxes; None if no box.
        self.box_half_m: np.ndarray | None = (0.5 * np.array(self.geometry.side, dtype=float)
                                              if isinstance(self.geometry, fcl.Box) else None)
        self.bounding_radius_m = _bounding_radius(shape, dimensions_m, geometry_offset)

    def place(self, pose_body: Pose) -> fcl.CollisionObject:
        self.obj.setTransform(_transform(pose_body @ self._shape_pose))
        return self.obj

    def shape_poses(self, poses_body: PoseBatch) -> PoseBatch:
        """Where :meth:`place` puts the collision shape, for many body poses at once."""
        return poses_body.postmultiplied(self._shape_pose)


def _bounding_radius(shape: str, dimensions_m: Sequence[float], shape_pose: Pose) -> float:
    """Largest distance (m) of a point of the collision shape from the body frame's origin; inf if not known.

    What a body's points can move by is bounded by it: the cheap test that a motion cannot close a gap.
    """
    dims = [float(d) for d in dimensions_m]
    if shape == "sphere":
        extent = dims[0]
    elif shape == "tennis_ball":
        extent = float(np.hypot(BALL_BASE_SIZE_M / 2.0 * np.sqrt(2.0), BALL_BASE_THICKNESS_M))
    elif shape in ("box", "plate"):
        extent = 0.5 * float(np.linalg.norm(dims))
    elif shape == "cylinder":
        extent = float(np.hypot(dims[0], dims[1] / 2.0))
    else:
        return float("inf")
    return float(np.linalg.norm(shape_pose.position_m)) + extent


@dataclass(frozen=True)
class Proximity:
    """Signed gap (m; < 0 when overlapping), the unit normal from A to B, and a point between them (lab)."""

    gap_m: float
    normal: np.ndarray
    point_m: np.ndarray


def _box_gaps(a: BodyGeometry, shape_a: PoseBatch, b: BodyGeometry, shape_b: PoseBatch) -> BoxGap | None:
    """The closed-form distance of two boxes at every row (collision-shape poses), or None if not boxes."""
    if a.box_half_m is None or b.box_half_m is None:
        return None
    return separated_box_distance(shape_a.rotation, shape_a.position_m, a.box_half_m,
                                  shape_b.rotation, shape_b.position_m, b.box_half_m)


def proximity(a: BodyGeometry, pose_a: Pose, b: BodyGeometry, pose_b: Pose) -> Proximity:
    """Gap, normal and witness midpoint of two bodies, standoffs of compliant parts included.

    Two separated boxes a face of one of them certifies are measured in closed form
    (:mod:`.box_distance`, as :func:`proximity_path` does); everything else by FCL.
    """
    standoff = a.standoff_m + b.standoff_m
    boxes = _box_gaps(a, a.shape_poses(PoseBatch.repeat(pose_a, 1)), b, b.shape_poses(PoseBatch.repeat(pose_b, 1)))
    if boxes is not None and bool(boxes.certified[0]):
        return Proximity(float(boxes.distance_m[0]) - standoff, boxes.normal[0],
                         0.5 * (boxes.point_a_m[0] + boxes.point_b_m[0]))
    oa, ob = a.place(pose_a), b.place(pose_b)
    result = fcl.DistanceResult()
    dist = fcl.distance(oa, ob, fcl.DistanceRequest(enable_nearest_points=True), result)
    if dist > 0.0:
        pa, pb = (np.asarray(p, dtype=float) for p in result.nearest_points)
        n = pb - pa
        return Proximity(float(dist) - standoff, n / np.linalg.norm(n), 0.5 * (pa + pb))
    contact = fcl.CollisionResult()
    fcl.collide(oa, ob, fcl.CollisionRequest(num_max_contacts=8, enable_contact=True), contact)
    if not contact.contacts:
        return Proximity(-standoff, np.array([0.0, 0.0, 1.0]), pose_b.position_m.copy())
    deepest = max(contact.contacts, key=lambda c: c.penetration_depth)
    n = np.asarray(deepest.normal, dtype=float)
    return Proximity(-float(deepest.penetration_depth) - standoff, n / np.linalg.norm(n),
                     np.asarray(deepest.pos, dtype=float))


@dataclass(frozen=True, eq=False)
class ProximityPath:
    """:class:`Proximity` along a motion, one row per pose pair (lab frame).

    ``exact`` marks the rows FCL measured; on the others the gap is only a lower bound, already > 0 (the
    bodies cannot touch there), and the normal and point are those of the last measured row.
    """

    gap_m: np.ndarray
    normal: np.ndarray
    point_m: np.ndarray
    exact: np.ndarray


def proximity_path(a: BodyGeometry, poses_a: PoseBatch, b: BodyGeometry, poses_b: PoseBatch) -> ProximityPath:
    """:func:`proximity` at every row of two pose batches (lab frame), standoffs included.

    FCL is only asked where contact is possible: after a row measured ``gap_r > 0``, a later row's gap is
    at least ``gap_r`` minus how far any point of B moved relative to A since, ``|dp| + |dR|_F r_B``
    (``r_B`` the bounding radius about B's origin); while that bound exceeds ``_OPEN_MARGIN_M`` the row
    is skipped. Where FCL is asked, the objects are placed straight from the batch's matrices and the
    normals and midpoints are formed for all rows at once: a row costs one FCL query, no Pose objects.
    """
    m = len(poses_b)
    if len(poses_a) != m:
        raise ValueError(f"proximity_path needs as many poses of A as of B, got {len(poses_a)} and {m}")
    shape_a, shape_b = a.shape_poses(poses_a), b.shape_poses(poses_b)
    standoff, radius = a.standoff_m + b.standoff_m, b.bounding_radius_m
    boxes = _box_gaps(a, shape_a, b, shape_b)
    if boxes is not None and bool(boxes.certified.all()):  # the drop test's plate over the ball's base
        return ProximityPath(boxes.distance_m - standoff, boxes.normal, 0.5 * (boxes.point_a_m + boxes.point_b_m),
                             np.ones(m, dtype=bool))
    open_distance = standoff + _OPEN_MARGIN_M  # an FCL distance above this: no contact, a bound may skip
    # Python lists per row, arrays once at the end: a numpy row assignment costs as much as the query.
    dist: list[float] = [0.0] * m
    near: list[tuple[np.ndarray, np.ndarray]] = [(_NOWHERE, _NOWHERE)] * m
    exact = [False] * m
    overlaps: dict[int, Proximity] = {}
    a_moves = not poses_a.constant
    tf_a, tf_b = fcl.Transform(), fcl.Transform()  # refilled per row: a new Transform costs twice as much
    tf_a.setRotation(shape_a.rotation[0])
    tf_a.setTranslation(shape_a.position_m[0])
    a.obj.setTransform(tf_a)
    rows_a = list(zip(shape_a.rotation, shape_a.position_m, strict=True)) if a_moves else []
    rows_b = list(zip(shape_b.rotation, shape_b.position_m, strict=True))
    request, result = fcl.DistanceRequest(enable_nearest_points=True), fcl.DistanceResult()
    obj_a, obj_b, distance = a.obj, b.obj, fcl.distance
    # Bound methods and constants as locals: the loop below runs once per controller cycle.
    set_rotation, set_translation, place_b = tf_b.setRotation, tf_b.setTranslation, obj_b.setTransform
    no_distance = _NO_DISTANCE
    rot_rel: np.ndarray | None = None
    pos_rel: np.ndarray | None = None
    # Rows where neither body moved since the row before (the robot waiting out its dead time) repeat
    # that row's answer: the same query, the same result.
    still = np.zeros(m, dtype=bool)
    still[1:] = np.all(shape_b.rotation[1:] == shape_b.rotation[:-1], axis=(1, 2)) & np.all(
        shape_b.position_m[1:] == shape_b.position_m[:-1], axis=1)
    if a_moves:
        still[1:] &= np.all(shape_a.rotation[1:] == shape_a.rotation[:-1], axis=(1, 2)) & np.all(
            shape_a.position_m[1:] == shape_a.position_m[:-1], axis=1)
    repeat = still.tolist()
    k = 0
    while k < m:
        for k in range(k, m):  # noqa: B020 - the outer loop resumes where this one stops
            if repeat[k] and exact[k - 1] and k - 1 not in overlaps:
                dist[k], exact[k], near[k] = dist[k - 1], True, near[k - 1]
                if dist[k] > open_distance:
                    break
                continue
            if a_moves:
                tf_a.setRotation(rows_a[k][0])
                tf_a.setTranslation(rows_a[k][1])
                obj_a.setTransform(tf_a)
            rotation, position = rows_b[k]
            set_rotation(rotation)
            set_translation(position)
            place_b(tf_b)
            result.min_distance = no_distance  # python-fcl only overwrites a result holding a larger one
            d = distance(obj_a, obj_b, request, result)
            dist[k], exact[k] = d, True
            if d > 0.0:
                near[k] = result.nearest_points  # fresh arrays from python-fcl each query
            else:  # overlapping: FCL's penetration query, as proximity() does it
                overlaps[k] = proximity(a, poses_a[k], b, poses_b[k])
            if d > open_distance:
                break
        k += 1
        if k < m and dist[k - 1] > open_distance and radius < _NO_DISTANCE:
            if rot_rel is None or pos_rel is None:  # B relative to A, what the bound needs (A may move too)
                rot_rel = np.swapaxes(poses_a.rotation, 1, 2) @ poses_b.rotation
                pos_rel = np.einsum("kji,kj->ki", poses_a.rotation, poses_b.position_m - poses_a.position_m)
            moved = (np.linalg.norm(pos_rel[k:] - pos_rel[k - 1], axis=1)
                     + np.linalg.norm(rot_rel[k:] - rot_rel[k - 1], axis=(1, 2)) * radius)
            bound = dist[k - 1] - moved
            closing = np.flatnonzero(bound <= open_distance)
            skip = int(closing[0]) if closing.size else m - k
            dist[k : k + skip] = bound[:skip].tolist()
            near[k : k + skip] = [near[k - 1]] * skip
            k += skip
    gap = np.array(dist) - standoff
    pa, pb = np.array([p[0] for p in near]), np.array([p[1] for p in near])
    normal = pb - pa
    with np.errstate(invalid="ignore", divide="ignore"):  # rows of overlap are filled in below
        normal /= np.sqrt(np.einsum("ij,ij->i", normal, normal))[:, None]
    point = 0.5 * (pa + pb)
    for k, prox in overlaps.items():
        gap[k], normal[k], point[k] = prox.gap_m, prox.normal, prox.point_m
    measured = np.array(exact)
    if boxes is not None:  # rows the closed form certified: its values, as proximity() gives them
        ok = boxes.certified
        gap[ok], normal[ok] = boxes.distance_m[ok] - standoff, boxes.normal[ok]
        point[ok], measured[ok] = 0.5 * (boxes.point_a_m[ok] + boxes.point_b_m[ok]), True
    return ProximityPath(gap, normal, point, measured)


def signed_distance(a: BodyGeometry, pose_a: Pose, b: BodyGeometry, pose_b: Pose) -> float:
    """The gap only (m), with the cheaper distance query while the bodies are far apart."""
    standoff = a.standoff_m + b.standoff_m
    dist = fcl.distance(a.place(pose_a), b.place(pose_b), fcl.DistanceRequest(), fcl.DistanceResult())
    if dist > 0.0:
        return float(dist) - standoff
    return proximity(a, pose_a, b, pose_b).gap_m


def full_scale_part(shape: str) -> Part:
    """The specimen layer's part for an AAR shape, at full (simulation) scale."""
    from rpsdt_cosim.geometry import parts as parts

    if shape == "probe":
        return parts.probe_nozzle(scale=1.0)
    if shape == "drogue":
        return parts.drogue(scale=1.0)
    raise ScenarioError(f"shape '{shape}' cannot be measured against an AAR part; use probe with drogue")


class GapBetween:
    """Callable ``(pose_a, pose_b) -> signed distance`` for the master.

    Bodies of the AAR part shapes (``probe``, ``drogue``) are measured with the specimen layer's convex
    parts at full scale, whose penetration depth is reliable (a triangle mesh's is not).
    """

    def __init__(self, body_a: BodyGeometry, body_b: BodyGeometry) -> None:
        self.a, self.b = body_a, body_b
        self._parts: tuple[Part, Part] | None = None
        if {body_a.shape, body_b.shape} & set(PART_SHAPES):
            self._parts = (full_scale_part(body_a.shape), full_scale_part(body_b.shape))

    def reach_m(self) -> tuple[float, float]:
        """How far a point of each body's geometry lies from its body frame's origin at most (m; inf if not
        known): a rotation by theta moves no point further than 2 reach sin(theta / 2)."""
        if self._parts is None:
            return self.a.bounding_radius_m, self.b.bounding_radius_m
        return (float(np.linalg.norm(self.a.offset.position_m)) + self._parts[0].reach_m(),
                float(np.linalg.norm(self.b.offset.position_m)) + self._parts[1].reach_m())

    def translating(self, rot_a: np.ndarray, rot_b: np.ndarray) -> Callable[[Point, Point], float] | None:
        """The gap of two bodies held at fixed rotations, from their origins alone (None for AAR parts).

        The master's exact query every few free steps: it moves the two FCL objects by their translations
        only (the rotations are set once), where a call with poses composes and converts two of them. The
        same FCL distance, so the same gap; an overlap goes the way of :meth:`__call__`.
        """
        if self._parts is not None:
            return None
        a, b = self.a, self.b
        # Each collision shape relative to its body's origin: fixed, as the rotation is.
        shape_a = Pose.from_rotation([0.0, 0.0, 0.0], rot_a) @ a._shape_pose
        shape_b = Pose.from_rotation([0.0, 0.0, 0.0], rot_b) @ b._shape_pose
        off_a, off_b = shape_a.position_m, shape_b.position_m
        obj_a = fcl.CollisionObject(a.geometry, fcl.Transform(shape_a.rotation, off_a))
        obj_b = fcl.CollisionObject(b.geometry, fcl.Transform(shape_b.rotation, off_b))
        request, result, distance = fcl.DistanceRequest(), fcl.DistanceResult(), fcl.distance
        standoff, no_distance = a.standoff_m + b.standoff_m, _NO_DISTANCE
        (ax, ay, az), (bx, by, bz) = (float(v) for v in off_a), (float(v) for v in off_b)

        at_a, at_b = np.empty(3), np.empty(3)  # refilled per call: python-fcl takes arrays only
        # Two boxes: the face-vertex certificate first (exact to rounding, ~1/5 of an FCL query), FCL where
        # it certifies nothing (an edge-edge closest pair, an overlap).
        boxes = (fixed_rotation_box_gap(shape_a.rotation, a.box_half_m, shape_b.rotation, b.box_half_m)
                 if a.box_half_m is not None and b.box_half_m is not None else None)

        def gap(origin_a: Point, origin_b: Point) -> float:
            centre_a = (origin_a[0] + ax, origin_a[1] + ay, origin_a[2] + az)
            centre_b = (origin_b[0] + bx, origin_b[1] + by, origin_b[2] + bz)
            if boxes is not None:
                certified = boxes(centre_a, centre_b)
                if certified is not None:
                    return certified - standoff
            at_a[0], at_a[1], at_a[2] = centre_a
            at_b[0], at_b[1], at_b[2] = centre_b
            obj_a.setTranslation(at_a)
            obj_b.setTranslation(at_b)
            result.min_distance = no_distance  # python-fcl only overwrites a result holding a larger one
            d = distance(obj_a, obj_b, request, result)
            if d > 0.0:
                return float(d) - standoff
            return self(Pose.from_rotation(origin_a, rot_a), Pose.from_rotation(origin_b, rot_b))

        return gap

    def __call__(self, pose_a: Pose, pose_b: Pose) -> float:
        if self._parts is not None:
            from rpsdt_cosim.geometry import parts as parts

            a, b = self._parts
            # Measured in b's frame, and only the distance: no witness query, no result mapped to the lab.
            pose_b_a = (pose_b @ self.b.offset).inverse() @ (pose_a @ self.a.offset)
            return float(parts.distance_in_b(a, pose_b_a, b, with_witnesses=False).signed_distance_m)
        return signed_distance(self.a, pose_a, self.b, pose_b)
