"""python-fcl geometry of the contacting parts, at lab or full scale, and their contact geometry.

A :class:`Part` is one rigid specimen with its own reference frame, made of named bodies (``ball``,
``canopy``), each a set of convex fcl primitives posed in the part frame. :func:`distance` and
:func:`contacts` give the signed distance (m, < 0 = penetration depth), the unit normal (from a to b)
and the witness points: ``fcl.distance`` while apart, ``fcl.collide`` with contact information while
overlapping (fcl's signed-distance mode carries a GJK tolerance too coarse for a stiff contact).

Parts and frames
----------------
* :func:`drop_test_plate` -- steel plate 0.2 x 0.2 x 0.02 m (6.3 kg; the paper's 6.5 kg with fittings),
  frame at the centre of its lower face, z up. Its collision box is 0.1 m deep, not 0.02 m: the ball is a
  rigid sphere whose overlap with the plate *is* its compression, and at 90 % compression (60 mm) a 20 mm
  box would be pushed out through its top face.
* :func:`tennis_ball_on_base` -- ball (D = 0.067 m, ITF 6.54-6.86 cm) on a 0.3 x 0.3 x 0.02 m base
  plate, frame on the base's top face below the ball's centre, z up: a plate face at height z touches
  the ball at z = D and the ball's compression is ``D - z``.
* :func:`probe_nozzle` -- tip sphere of 0.10 m diameter (0.02 m at the lab's 1/5) on a 0.08 m, 0.6 m
  long shaft; frame at the tip's foremost point, x forward along the probe, y right, z down.
* :func:`drogue` -- reception coupling (0.25 m outside diameter, 0.40 m long) with a receptacle bore,
  and the canopy, a hollow cone from the coupling's aft face (0.25 m) to the 0.61 m rim (the published
  Ro & Kamman 2010 parameter set),
  0.25 m deep (35.8 deg half-angle), 10 mm wall. Frame on the axis in the coupling's aft face, x forward
  (toward hose and tanker), y right, z down -- the tanker frame, whose tow point lies at z = +0.5 m below
  the CG -- so 12 o'clock is -z. The cone is a ring of 48 flat convex panels whose mid-lines lie on the
  true cone, one centred at 12 o'clock: a probe hitting just beneath the rim there sees the inclined
  surface, normal ``(sin a, 0, -cos a)`` with ``a`` the half-angle, and can slide down it.

  The coupling (bodies ``coupling``, ``seat``, ``latch1`` .. ``latch6``): bore, entry chamfer, seat and
  spring-loaded latch rollers, described in :mod:`.coupling`.

AAR parts are built at ``scale`` (lab/full length, :data:`AAR_LAB_SCALE` = 0.2 in the lab, 1.0 for the
master's simulated geometry). No public dimensions of the probe nozzle and reception coupling
(MIL-A-19736, STANAG 3447) could be read: everything beyond the published hose-drogue parameter set
(nozzle, shaft, coupling, bore, chamfer, seat, latch, canopy depth and wall, panel counts) is an assumption typical of
hose-and-drogue hardware, with the reasoning in docs/aar.md.

Limitations: one contact (the deepest element pair) is reported per pair of bodies -- right for the
nearly coplanar neighbouring panels, but two separate touching points on one body are merged (hence
the latch rollers and the seat are bodies of their own).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import fcl
import numpy as np
from numpy.typing import ArrayLike

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.geometry.coupling import (
    BORE_DIAMETER_M,
    COUPLING_DIAMETER_M,
    COUPLING_LENGTH_M,  # noqa: F401 (part of this module's dimensions, as before the coupling moved)
    COUPLING_PANELS,
    LATCH_ROLLER_DIAMETER_M,
    SEAT_THICKNESS_M,
    SEAT_X_M,
    _coupling_panel_vertices,
    _radial,
    latch_roller_centres,
)
from rpsdt_cosim.kernels.overlap import gap_bounds
from rpsdt_cosim.scenario.specimen_tables import AAR_LAB_SCALE as AAR_LAB_SCALE  # lab / full length (1/5)
from rpsdt_cosim.spatial import Pose, Vector

# Full-scale AAR dimensions (m); see the module docstring for sources and assumptions.
NOZZLE_TIP_DIAMETER_M = 0.10
NOZZLE_SHAFT_DIAMETER_M = 0.08
NOZZLE_SHAFT_LENGTH_M = 0.60
CANOPY_RIM_DIAMETER_M = 0.61
CANOPY_DEPTH_M = 0.25
CANOPY_WALL_M = 0.010
CANOPY_PANELS = 48

TENNIS_BALL_DIAMETER_M = 0.067

# Rotation taking an fcl cylinder's axis (z) onto x: +90 deg about y.
_R_Z_TO_X = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
# Extra separation (relative to the elements' size) when witness points are found by pulling apart.
_WITNESS_PULL_REL = 1e-4
_COLLIDE = fcl.CollisionRequest(num_max_contacts=4, enable_contact=True)
_DISTANCE = fcl.DistanceRequest(enable_nearest_points=True)


@dataclass(frozen=True)
class Element:
    """One convex fcl primitive (``geometry``) posed in the part frame (``pose_part_element``).

    Two bounding volumes in the element frame cull element pairs cheaply: a sphere (``bound_*``, used
    when the element's part is ``a``) and an oriented box (``box_pose``, half edges ``box_half_m``, as ``b``).
    """

    geometry: Any
    pose_part_element: Pose
    bound_centre_m: tuple[float, float, float]
    bound_radius_m: float
    box_pose: Pose
    box_half_m: tuple[float, float, float]


def sphere_element(radius_m: float, pose_part_element: Pose) -> Element:
    """A sphere of ``radius_m`` centred at the element frame's origin."""
    r = float(radius_m)
    return Element(fcl.Sphere(r), pose_part_element, (0.0, 0.0, 0.0), r, Pose(), (r, r, r))


def box_element(size_m: Sequence[float], pose_part_element: Pose) -> Element:
    """A box of edge lengths ``size_m`` (x, y, z) centred at the element frame's origin."""
    sx, sy, sz = (float(s) for s in size_m)
    return Element(fcl.Box(sx, sy, sz), pose_part_element, (0.0, 0.0, 0.0), 0.5 * math.hypot(sx, sy, sz),
                   Pose(), (0.5 * sx, 0.5 * sy, 0.5 * sz))


def cylinder_element(radius_m: float, length_m: float, pose_part_element: Pose) -> Element:
    """A cylinder along the element frame's z axis, centred at its origin."""
    r, h = float(radius_m), 0.5 * float(length_m)
    return Element(fcl.Cylinder(r, 2.0 * h), pose_part_element, (0.0, 0.0, 0.0), math.hypot(r, h),
                   Pose(), (r, r, h))


def convex_element(vertices_m: ArrayLike, faces: Sequence[Sequence[int]], pose_part_element: Pose) -> Element:
    """The convex polytope with ``vertices_m`` (n, 3) and polygonal ``faces`` (vertex indices, any winding).

    Faces are re-wound counter-clockwise seen from outside, as fcl expects; the bounding box is aligned
    with the vertices' principal axes (a thin panel gets a thin box).
    """
    verts = np.asarray(vertices_m, dtype=float).reshape(-1, 3)
    centre = verts.mean(axis=0)
    flat: list[int] = []
    for face in faces:
        idx = list(face)
        p0, p1, p2 = verts[idx[0]], verts[idx[1]], verts[idx[2]]
        if float(np.dot(np.cross(p1 - p0, p2 - p0), p0 - centre)) < 0.0:
            idx.reverse()
        flat += [len(idx), *idx]
    _, axes = np.linalg.eigh(np.cov((verts - centre).T))
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    local = (verts - centre) @ axes
    box_centre = centre + axes @ (0.5 * (local.max(axis=0) + local.min(axis=0)))
    half = 0.5 * (local.max(axis=0) - local.min(axis=0))
    radius = float(np.max(np.linalg.norm(verts - centre, axis=1)))
    geometry = fcl.Convex(verts, len(faces), np.asarray(flat, dtype=np.int64))
    return Element(geometry, pose_part_element, (float(centre[0]), float(centre[1]), float(centre[2])),
                   radius, Pose.from_rotation(box_centre, axes), (float(half[0]), float(half[1]), float(half[2])))


@dataclass(frozen=True)
class Body:
    """A named rigid piece of a part (``ball``, ``canopy``), one or more convex elements."""

    name: str
    elements: tuple[Element, ...]


def _fcl_transform(pose: Pose) -> Any:
    return fcl.Transform(pose.rotation, pose.position_m)


@dataclass
class _BodyCache:
    """Per-body arrays in the part frame, and the fcl objects, prepared once per part."""

    fixed: tuple[Any, ...]  # objects at the elements' part-frame poses (the part as ``b``)
    moving: tuple[Any, ...]  # objects the queries place in b's frame (the part as ``a``)
    rot: Vector  # (n, 3, 3) element rotations in the part frame
    pos: Vector  # (n, 3) element positions
    sphere_c: Vector  # (n, 3) bounding-sphere centres in the part frame
    sphere_r: Vector  # (n,)
    box_c: Vector  # (n, 3) bounding-box centres in the part frame
    box_axes: Vector  # (n, 3, 3) box axes (columns) in the part frame
    box_half: Vector  # (n, 3)
    sphere_c_in_b: Vector  # bounding-sphere centres in b's frame, set by the last query


def _body_cache(body: Body) -> _BodyCache:
    poses = [e.pose_part_element for e in body.elements]
    boxes = [p @ e.box_pose for p, e in zip(poses, body.elements, strict=True)]
    sphere_c = np.array([p.transform_point(e.bound_centre_m) for p, e in zip(poses, body.elements, strict=True)])
    fixed = tuple(fcl.CollisionObject(e.geometry, _fcl_transform(p)) for p, e in zip(poses, body.elements, strict=True))
    return _BodyCache(
        fixed=fixed,
        moving=tuple(fcl.CollisionObject(e.geometry, fcl.Transform()) for e in body.elements),
        rot=np.array([p.rotation for p in poses]), pos=np.array([p.position_m for p in poses]),
        sphere_c=sphere_c, sphere_r=np.array([e.bound_radius_m for e in body.elements]),
        box_c=np.array([b.position_m for b in boxes]), box_axes=np.array([b.rotation for b in boxes]),
        box_half=np.array([e.box_half_m for e in body.elements]), sphere_c_in_b=sphere_c.copy())


@dataclass(frozen=True, eq=False)
class Part:
    """One specimen: named bodies posed in the part's reference frame (documented by its builder).

    Queries move the part's own fcl objects, so one part must not be used by two threads at once.
    """

    name: str
    bodies: tuple[Body, ...]
    _cache: tuple[_BodyCache, ...] = field(init=False, repr=False)
    _offsets: Vector = field(init=False, repr=False)  # (bodies + 1,) first element of each body in the tables
    _boxes: tuple[Vector, Vector, Vector] = field(init=False, repr=False)  # all bounding boxes: centres, axes, halves
    _sphere_r: Vector = field(init=False, repr=False)  # all bounding spheres' radii

    def __post_init__(self) -> None:
        if not self.bodies or any(not b.elements for b in self.bodies):
            raise TransferError(f"part '{self.name}' needs at least one body, each with an element")
        cache = tuple(_body_cache(b) for b in self.bodies)
        object.__setattr__(self, "_cache", cache)
        # Every body's elements in one table, for the bounds of all body pairs at once (``_all_gap_bounds``).
        object.__setattr__(self, "_offsets", np.cumsum([0] + [len(c.sphere_r) for c in cache]))
        object.__setattr__(self, "_boxes", tuple(np.ascontiguousarray(np.concatenate([getattr(c, name) for c in cache]))
                                                 for name in ("box_c", "box_axes", "box_half")))
        object.__setattr__(self, "_sphere_r", np.concatenate([c.sphere_r for c in cache]))

    def reach_m(self) -> float:
        """The largest distance of a point of the part from its frame's origin (m), by the elements' spheres."""
        return max(float(np.linalg.norm(e.pose_part_element.transform_point(e.bound_centre_m))) + e.bound_radius_m
                   for body in self.bodies for e in body.elements)

    def fcl_objects(self, pose_lab_part: Pose) -> list[Any]:
        """New ``fcl.CollisionObject`` s of every element, placed with the part at ``pose_lab_part``."""
        return [fcl.CollisionObject(e.geometry, _fcl_transform(pose_lab_part @ e.pose_part_element))
                for body in self.bodies for e in body.elements]


@dataclass(frozen=True, eq=False)
class ContactGeometry:
    """Closest approach or deepest overlap of a body of part a and a body of part b.

    Vectors are in the frame the producing function names (lab, or part b's frame for ``*_in_b``).

    ``signed_distance_m`` is the separation (m, > 0) or minus the penetration depth (< 0); ``normal`` the
    unit normal from body a to body b; ``point_a_m``, ``point_b_m`` the witness points (m): apart, the
    closest points; overlapping, the point of a deepest in b and of b deepest in a, so that
    ``point_a - point_b = depth * normal``.
    """

    body_a: str
    body_b: str
    signed_distance_m: float
    normal: Vector
    point_a_m: Vector
    point_b_m: Vector

    @property
    def penetration_m(self) -> float:
        """Penetration depth (m, >= 0; 0 while apart)."""
        return max(0.0, -self.signed_distance_m)

    @property
    def in_contact(self) -> bool:
        return self.signed_distance_m < 0.0

    @property
    def contact_point_m(self) -> Vector:
        """Mid-point of the witness points, where a contact force acts (m)."""
        return 0.5 * (self.point_a_m + self.point_b_m)

    def transformed(self, pose_new_old: Pose) -> ContactGeometry:
        """The same contact with its vectors mapped by ``pose_new_old`` (T_new_old)."""
        R = pose_new_old.rotation
        return ContactGeometry(self.body_a, self.body_b, self.signed_distance_m, R @ self.normal,
                               pose_new_old.transform_point(self.point_a_m),
                               pose_new_old.transform_point(self.point_b_m))


def _unit(v: Vector, fallback: Vector) -> Vector:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-15 else fallback


def _deepest_overlap(obj_a: Any, obj_b: Any) -> tuple[float, Vector, Vector] | None:
    """``(depth, normal a->b, fcl contact position)`` of the deepest fcl contact, or None."""
    result = fcl.CollisionResult()
    fcl.collide(obj_a, obj_b, _COLLIDE, result)
    if not result.contacts:
        return None
    c = max(result.contacts, key=lambda k: k.penetration_depth)
    return float(c.penetration_depth), np.asarray(c.normal, dtype=float), np.asarray(c.pos, dtype=float)


def _closest(obj_a: Any, obj_b: Any) -> tuple[float, Vector, Vector]:
    result = fcl.DistanceResult()
    d = fcl.distance(obj_a, obj_b, _DISTANCE, result)
    return float(d), np.asarray(result.nearest_points[0], float), np.asarray(result.nearest_points[1], float)


def _overlap_witnesses(obj_a: Any, obj_b: Any, depth: float, normal: Vector, pull_m: float
                       ) -> tuple[Vector, Vector] | None:
    """Witness points of an overlap: pull a back along the normal until just apart, take closest points.

    fcl's own contact position is solver-dependent (mid-point for primitives, somewhere between the
    surfaces for EPA), and the moment of a stiff contact force needs the point to well under 1 mm.
    """
    t = np.array(obj_a.getTranslation(), dtype=float)
    back = depth + pull_m
    obj_a.setTranslation(t - back * normal)
    try:
        d, p_a, p_b = _closest(obj_a, obj_b)
    finally:
        obj_a.setTranslation(t)
    if d <= 0.0:
        return None
    return p_a + back * normal, p_b


def _gap_bounds(a: _BodyCache, b: _BodyCache) -> Vector:
    """(n_a, n_b) lower bounds of the element distances: a's bounding spheres to b's bounding boxes."""
    d = a.sphere_c_in_b[:, None, :] - b.box_c[None, :, :]
    local = np.einsum("mnk,nkl->mnl", d, b.box_axes)
    excess = np.maximum(np.abs(local) - b.box_half[None, :, :], 0.0)
    return np.asarray(np.sqrt(np.einsum("mnk,mnk->mn", excess, excess)) - a.sphere_r[:, None])


def _all_gap_bounds(part_a: Part, part_b: Part) -> Vector | None:
    """The element bounds of every body pair in one compiled call (a placed in b's frame), or None (numpy)."""
    if not kernels.enabled():
        return None
    centres = np.ascontiguousarray(np.concatenate([c.sphere_c_in_b for c in part_a._cache]))
    out: Vector = gap_bounds(centres, part_a._sphere_r, *part_b._boxes)
    return out


def _body_pair(part_a: Part, ia: int, part_b: Part, ib: int, cutoff_m: float, with_witnesses: bool = True,
               gap: Vector | None = None) -> ContactGeometry | None:
    """Contact geometry of body ``ia`` of a (already placed in b's frame) and body ``ib`` of b.

    None if the bodies are further apart than ``cutoff_m``. Without ``with_witnesses`` an overlap's points are
    fcl's contact position either side (no extra distance query): for callers that want the depth only.
    ``gap``: the pair's element bounds if already formed (:func:`_all_gap_bounds`).
    """
    a, b = part_a._cache[ia], part_b._cache[ib]
    names = (part_a.bodies[ia].name, part_b.bodies[ib].name)
    if gap is None:
        gap = _gap_bounds(a, b)
    if float(gap.min()) > cutoff_m:
        return None
    best: tuple[float, int, int, Vector, Vector] | None = None
    for i, j in zip(*np.nonzero(gap <= 0.0), strict=True):
        hit = _deepest_overlap(a.moving[i], b.fixed[j])
        if hit is not None and (best is None or hit[0] > best[0]):
            best = (hit[0], int(i), int(j), hit[1], hit[2])
    if best is not None:
        depth, i, j, normal, pos = best
        normal = _unit(normal, np.array([0.0, 0.0, 1.0]))
        pull = _WITNESS_PULL_REL * float(a.sphere_r[i] + np.linalg.norm(b.box_half[j]))
        witnesses = _overlap_witnesses(a.moving[i], b.fixed[j], depth, normal, pull) if with_witnesses else None
        if witnesses is None:
            witnesses = (pos + 0.5 * depth * normal, pos - 0.5 * depth * normal)
        return ContactGeometry(*names, -depth, normal, *witnesses)
    if cutoff_m <= 0.0:
        return None  # not overlapping, and only overlaps were asked for
    # Apart: branch and bound over element pairs in order of their distance bounds.
    best_d, best_pts = math.inf, None
    for flat in np.argsort(gap, axis=None):
        i, j = (int(k) for k in np.unravel_index(flat, gap.shape))
        if float(gap[i, j]) > min(best_d, cutoff_m):
            break
        d, p_a, p_b = _closest(a.moving[i], b.fixed[j])
        if d < best_d:
            best_d, best_pts = max(d, 0.0), (p_a, p_b, i, j)
    if best_pts is None or best_d > cutoff_m:
        return None
    p_a, p_b, i, j = best_pts
    fallback = _unit(b.box_c[j] - a.sphere_c_in_b[i], np.array([0.0, 0.0, 1.0]))
    return ContactGeometry(*names, best_d, _unit(p_b - p_a, fallback), p_a, p_b)


def _place_in_b(part_a: Part, pose_b_a: Pose) -> None:
    R, t = pose_b_a.rotation, pose_b_a.position_m
    for cache in part_a._cache:
        rots = R @ cache.rot
        poss = cache.pos @ R.T + t
        for obj, rot, pos in zip(cache.moving, rots, poss, strict=True):
            obj.setTransform(fcl.Transform(rot, pos))
        cache.sphere_c_in_b = cache.sphere_c @ R.T + t


def contacts_in_b(part_a: Part, pose_b_a: Pose, part_b: Part, margin_m: float = 0.0
                  ) -> tuple[ContactGeometry, ...]:
    """Every body pair of a and b with signed distance <= ``margin_m`` (m; 0: overlapping pairs only).

    ``pose_b_a`` is T_b_a, a's frame in b's; the vectors are in b's frame.
    """
    if part_a is part_b:
        raise TransferError(f"contacts of part '{part_a.name}' with itself are not defined")
    _place_in_b(part_a, pose_b_a)
    found = []
    for ia in range(len(part_a.bodies)):
        for ib in range(len(part_b.bodies)):
            c = _body_pair(part_a, ia, part_b, ib, margin_m)
            if c is not None and c.signed_distance_m <= margin_m:
                found.append(c)
    return tuple(found)


def distance_in_b(part_a: Part, pose_b_a: Pose, part_b: Part, with_witnesses: bool = True) -> ContactGeometry:
    """The closest (or most deeply overlapping) body pair of a and b, vectors in part b's frame.

    Without ``with_witnesses`` an overlap's points are only fcl's contact position (see :func:`_body_pair`).
    """
    if part_a is part_b:
        raise TransferError(f"the distance of part '{part_a.name}' to itself is not defined")
    _place_in_b(part_a, pose_b_a)
    bounds = _all_gap_bounds(part_a, part_b)
    oa, ob = part_a._offsets, part_b._offsets
    # (the pair's smallest element bound, its place in the a-outer, b-inner order, ia, ib, its bounds)
    pairs: list[tuple[float, int, int, int, Vector]] = []
    for ia in range(len(part_a.bodies)):
        for ib in range(len(part_b.bodies)):
            gap = (_gap_bounds(part_a._cache[ia], part_b._cache[ib]) if bounds is None
                   else bounds[oa[ia]:oa[ia + 1], ob[ib]:ob[ib + 1]])
            pairs.append((float(gap.min()), len(pairs), ia, ib, gap))
    # The pairs that may overlap first, then the nearest: an overlap found early spares every pair that is
    # provably apart its distance query. Every pair that may overlap is asked (its bound says nothing
    # about the depth); the answer is the smallest signed distance, the first pair in a-outer, b-inner
    # order on a tie, as a query in that order gives it.
    pairs.sort(key=lambda pair: (pair[0], pair[1]))
    best: ContactGeometry | None = None
    best_at = -1
    for lowest, at, ia, ib, gap in pairs:
        cutoff = math.inf if best is None else best.signed_distance_m
        if lowest > 0.0 and lowest > cutoff:
            break  # apart, and so is every pair after it: none can come nearer than the best
        c = _body_pair(part_a, ia, part_b, ib, cutoff if lowest > 0.0 else max(cutoff, 0.0), with_witnesses, gap)
        if c is not None and (best is None or (c.signed_distance_m, at) < (best.signed_distance_m, best_at)):
            best, best_at = c, at
    assert best is not None  # an infinite cutoff always yields a pair
    return best


def distance(part_a: Part, pose_lab_a: Pose, part_b: Part, pose_lab_b: Pose) -> ContactGeometry:
    """Signed distance, normal (a -> b) and witness points of two parts posed in the lab (T_lab_a, T_lab_b).

    The closest (or most deeply overlapping) pair of bodies; vectors in the lab frame.
    """
    c = distance_in_b(part_a, pose_lab_b.inverse() @ pose_lab_a, part_b)
    return c.transformed(pose_lab_b)


def contacts(part_a: Part, pose_lab_a: Pose, part_b: Part, pose_lab_b: Pose, margin_m: float = 0.0
             ) -> tuple[ContactGeometry, ...]:
    """:func:`contacts_in_b` with both parts posed in the lab; vectors in the lab frame."""
    found = contacts_in_b(part_a, pose_lab_b.inverse() @ pose_lab_a, part_b, margin_m)
    return tuple(c.transformed(pose_lab_b) for c in found)


# --------------------------------------------------------------------------------------------- builders


def drop_test_plate(scale: float = 1.0, size_m: Sequence[float] = (0.2, 0.2, 0.02)) -> Part:
    """The dropping plate; frame at the centre of its lower face, z up (see the module docstring)."""
    sx, sy, _ = (scale * float(s) for s in size_m)
    depth = 0.10 * scale  # deeper than the ball, so the rigid-sphere proxy always exits downward
    box = box_element((sx, sy, depth), Pose(np.array([0.0, 0.0, 0.5 * depth])))
    return Part("drop_test_plate", (Body("plate", (box,)),))


def tennis_ball_on_base(scale: float = 1.0, diameter_m: float = TENNIS_BALL_DIAMETER_M,
                        base_size_m: Sequence[float] = (0.3, 0.3, 0.02)) -> Part:
    """The ball on its base plate; frame on the base's top face below the ball's centre, z up."""
    r = 0.5 * scale * diameter_m
    bx, by, bz = (scale * float(s) for s in base_size_m)
    ball = sphere_element(r, Pose(np.array([0.0, 0.0, r])))
    base = box_element((bx, by, bz), Pose(np.array([0.0, 0.0, -0.5 * bz])))
    return Part("tennis_ball", (Body("ball", (ball,)), Body("base_plate", (base,))))


def _check_scale(scale: float) -> None:
    if not (scale > 0.0 and math.isfinite(scale)):
        raise TransferError(f"geometric scale must be a positive number, got {scale}")


def probe_nozzle(*, scale: float, shaft_segments: int = 4) -> Part:
    """The refuelling probe's nozzle at ``scale`` (lab/full, 0.2 in the lab); frame at the tip, x forward.

    The shaft is split into ``shaft_segments`` cylinders only so that their bounding spheres are tight.
    """
    _check_scale(scale)
    r_tip = 0.5 * NOZZLE_TIP_DIAMETER_M * scale
    r_shaft = 0.5 * NOZZLE_SHAFT_DIAMETER_M * scale
    seg = NOZZLE_SHAFT_LENGTH_M * scale / shaft_segments
    elements = [sphere_element(r_tip, Pose(np.array([-r_tip, 0.0, 0.0])))]
    elements += [cylinder_element(r_shaft, seg, Pose.from_rotation([-r_tip - (k + 0.5) * seg, 0.0, 0.0], _R_Z_TO_X))
                 for k in range(shaft_segments)]
    return Part("probe", (Body("nozzle", tuple(elements)),))


def canopy_half_angle_rad() -> float:
    """Half-angle of the canopy cone (rad), from the rim and coupling diameters and the canopy depth."""
    return math.atan2(0.5 * (CANOPY_RIM_DIAMETER_M - COUPLING_DIAMETER_M), CANOPY_DEPTH_M)


def _canopy_panel_vertices(scale: float, n_panels: int) -> list[Vector]:
    """(8, 3) vertex arrays of the canopy panels in the drogue frame: inner face first, then outer face."""
    r_throat, r_rim = 0.5 * COUPLING_DIAMETER_M * scale, 0.5 * CANOPY_RIM_DIAMETER_M * scale
    depth, wall = CANOPY_DEPTH_M * scale, CANOPY_WALL_M * scale
    half = math.pi / n_panels
    widen = 1.0 / math.cos(half)  # vertices outside the cone so each panel's mid-line lies on it
    alpha = canopy_half_angle_rad()
    rim = np.array([-depth, 0.0, 0.0])
    panels = []
    for k in range(n_panels):
        theta = 2.0 * half * k  # 0 = 12 o'clock (-z), increasing toward 3 o'clock (+y)
        r_lo, r_hi = _radial(theta - half), _radial(theta + half)
        inner = np.array([rim + r_rim * widen * r_lo, rim + r_rim * widen * r_hi,
                          r_throat * widen * r_hi, r_throat * widen * r_lo])
        outward = math.sin(alpha) * np.array([1.0, 0.0, 0.0]) + math.cos(alpha) * _radial(theta)
        panels.append(np.vstack([inner, inner + wall * outward]))
    return panels


def convex_panel_vertices(part_name: str, body: str, scale: float, n_elements: int) -> list[Vector] | None:
    """The vertex arrays :func:`drogue` builds a body's convex panels from (None if it builds none)."""
    if part_name != "drogue":
        return None
    if body == "canopy":
        return _canopy_panel_vertices(scale, n_elements)
    if body == "coupling":
        return _coupling_panel_vertices(scale)
    return None


_HEX_FACES = ((0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))


def drogue(*, scale: float, n_panels: int = CANOPY_PANELS) -> Part:
    """The drogue (coupling with bore, seat and latch rollers; canopy) at ``scale``; frame in the coupling's aft
    face, x forward, z down."""
    _check_scale(scale)
    if n_panels < 8:
        raise TransferError(f"the canopy needs at least 8 panels to look conical, got {n_panels}")
    coupling = tuple(convex_element(v, _HEX_FACES, Pose()) for v in _coupling_panel_vertices(scale))
    # The seat: a disc closing the bore, wide enough to reach the staves' corners.
    r_seat, t_seat = 0.5 * BORE_DIAMETER_M * scale / math.cos(math.pi / COUPLING_PANELS), SEAT_THICKNESS_M * scale
    seat = cylinder_element(r_seat, t_seat, Pose.from_rotation([SEAT_X_M * scale + 0.5 * t_seat, 0.0, 0.0],
                                                               _R_Z_TO_X))
    panels = tuple(convex_element(v, _HEX_FACES, Pose()) for v in _canopy_panel_vertices(scale, n_panels))
    rollers = tuple(Body(f"latch{k + 1}", (sphere_element(0.5 * LATCH_ROLLER_DIAMETER_M * scale, Pose(c)),))
                    for k, c in enumerate(latch_roller_centres(scale)))
    return Part("drogue", (Body("coupling", coupling), Body("seat", (seat,)), Body("canopy", panels), *rollers))

