"""The vectorised overlap geometry (``geometry.batch``) against exact references and against fcl.

Closed forms are held to rounding on poses whose answer is known by construction: a sphere centre put at
``q + d u``, with ``q`` on a face, an edge or a vertex of a canopy panel (or on the side, rim or cap of
the coupling's seat disc) and ``u`` in the outward normal cone there, has its closest point at ``q`` and the
distance ``d``, whatever the polytope's other faces do (it is convex).

Against fcl (``contacts_in_b``) the tolerance is fcl's own. Its sphere-cylinder and sphere-sphere collisions
are closed forms, so on the seat and the latch rollers the two agree to 1e-12. A canopy or coupling panel is
an ``fcl.Convex``, which fcl treats with libccd's GJK/EPA: near the 12 o'clock contact its depths are good to
~1e-6 m (7e-7 m seen), its normals to ~3e-4 and its witness points -- found by GJK after pulling the bodies
apart -- to ~3e-4 m sideways (GJK stops once the distance is within its tolerance, and a sphere on a face
changes its distance only quadratically with a sideways shift). Those are the bounds asserted there. Deeper
than the panel's 2 mm wall fcl's EPA can return a depth that is not the minimum at all, so the deep case is
checked against sampling instead.

"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rpsdt_cosim.geometry import parts as g
from rpsdt_cosim.geometry.batch import BatchOverlaps, ConvexShape, drogue_convex_shapes
from rpsdt_cosim.geometry.closed_forms import (
    cylinder_apart,
    cylinder_sphere,
    sphere_convex,
    sphere_cylinder,
    sphere_sphere,
)
from rpsdt_cosim.geometry.coupling import CHAMFER_DEPTH_M, LATCH_ROLLERS, SEAT_X_M
from rpsdt_cosim.spatial import Pose, quat_from_axis_angle

LAB = g.AAR_LAB_SCALE
R_TIP = 0.5 * g.NOZZLE_TIP_DIAMETER_M * LAB
ALPHA = g.canopy_half_angle_rad()
NORMAL_12 = np.array([math.sin(ALPHA), 0.0, -math.cos(ALPHA)])
TANGENT_12 = np.array([math.cos(ALPHA), 0.0, math.sin(ALPHA)])
PROBE, DROGUE = g.probe_nozzle(scale=LAB), g.drogue(scale=LAB)
SHAPES = drogue_convex_shapes(DROGUE, LAB)


def _surface_12(fraction: float) -> np.ndarray:
    depth = g.CANOPY_DEPTH_M * LAB
    r_t, r_rim = 0.5 * g.COUPLING_DIAMETER_M * LAB, 0.5 * g.CANOPY_RIM_DIAMETER_M * LAB
    return np.array([-fraction * depth, 0.0, -(r_t + (r_rim - r_t) * fraction)])


def _funnel_12(fraction: float) -> np.ndarray:
    """A point of the coupling's entry chamfer at 12 o'clock: it continues the canopy's cone into the bore."""
    depth, r_t = CHAMFER_DEPTH_M * LAB, 0.5 * g.COUPLING_DIAMETER_M * LAB
    return np.array([fraction * depth, 0.0, -(r_t - math.tan(ALPHA) * depth * fraction)])


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v / np.linalg.norm(v))


def test_every_canopy_panel_gets_its_polytope_and_other_parts_none() -> None:
    assert sorted(SHAPES) == sorted([("canopy", k) for k in range(g.CANOPY_PANELS)]
                                    + [("coupling", k) for k in range(2 * g.COUPLING_PANELS)])
    panel = DROGUE.bodies[2].elements[0]
    shape = SHAPES[("canopy", 0)]
    # The half-spaces hold every vertex, and the 12 o'clock panel's inner face has the cone's normal.
    assert float((shape.vertices @ shape.normals.T - shape.offsets).max()) < 1e-15
    inner = int(np.argmin(shape.normals @ NORMAL_12))
    np.testing.assert_allclose(shape.normals[inner], -NORMAL_12, atol=1e-12)
    assert panel.bound_radius_m > 0.0
    assert drogue_convex_shapes(DROGUE, 1.0) == {}  # built at another scale: not these panels
    assert drogue_convex_shapes(PROBE, LAB) == {}


def _features(vertices: np.ndarray, faces: tuple[tuple[int, ...], ...]) -> tuple[np.ndarray, list[list[int]]]:
    """Outward face normals (independently of ConvexShape) and the faces meeting at each vertex."""
    centre = vertices.mean(axis=0)
    normals = []
    for f in faces:
        n = _unit(np.cross(vertices[f[1]] - vertices[f[0]], vertices[f[2]] - vertices[f[0]]))
        normals.append(n if float(np.dot(n, vertices[f[0]] - centre)) > 0.0 else -n)
    at_vertex = [[k for k, f in enumerate(faces) if v in f] for v in range(len(vertices))]
    return np.array(normals), at_vertex


def _constructed_cases(rng: np.random.Generator, panel: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(centre, closest point q, signed distance of the centre to the polytope) with known answers."""
    verts = g._canopy_panel_vertices(LAB, g.CANOPY_PANELS)[panel]
    normals, at_vertex = _features(verts, g._HEX_FACES)
    cases = []
    for fi, face in enumerate(g._HEX_FACES):  # face interiors, from outside and (shallow) from inside
        corners = verts[list(face)]
        for _ in range(6):
            w = rng.uniform(0.3, 1.0, 4)
            q = (w / w.sum()) @ corners
            d = rng.uniform(1e-6, 3e-3)
            cases.append((q + d * normals[fi], q, d))
        if fi == 0:  # the inner face: its centre region is >= 1 mm from every other face
            for d in (1e-6, 2e-4, 5e-4):
                q = corners.mean(axis=0)
                cases.append((q - d * normals[fi], q, -d))
    for u_idx, v_idx in {(min(a, b), max(a, b)) for f in g._HEX_FACES for a, b in zip(f, f[1:] + f[:1], strict=True)}:
        shared = sorted(set(at_vertex[u_idx]) & set(at_vertex[v_idx]))
        for _ in range(3):  # edges: a positive mix of the two faces' normals
            q = verts[u_idx] + rng.uniform(0.05, 0.95) * (verts[v_idx] - verts[u_idx])
            u = _unit(rng.uniform(0.1, 1.0) * normals[shared[0]] + rng.uniform(0.1, 1.0) * normals[shared[1]])
            d = rng.uniform(1e-6, 3e-3)
            cases.append((q + d * u, q, d))
    for v, fs in enumerate(at_vertex):  # vertices: a positive mix of the three faces' normals
        u = _unit(rng.uniform(0.1, 1.0, 3) @ normals[fs])
        d = rng.uniform(1e-6, 3e-3)
        cases.append((verts[v] + d * u, verts[v], d))
    return cases


@pytest.mark.parametrize("panel", [0, 1, 13, 47])
def test_sphere_on_a_panel_meets_the_constructed_closest_point(panel: int) -> None:
    rng = np.random.default_rng(panel)
    cases = _constructed_cases(rng, panel)
    centre = np.array([c for c, _, _ in cases])
    q = np.array([p for _, p, _ in cases])
    dist = np.array([d for _, _, d in cases])
    radius = np.full(len(cases), R_TIP)
    s = SHAPES[("canopy", panel)]
    k = len(cases)
    signed, normal, point_a, point_b = sphere_convex(
        centre, radius, np.broadcast_to(s.normals, (k, *s.normals.shape)), np.broadcast_to(s.offsets, (k, 6)),
        np.broadcast_to(s.faces, (k, *s.faces.shape)), np.broadcast_to(s.edges, (k, *s.edges.shape)))
    np.testing.assert_allclose(signed, dist - R_TIP, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(point_b, q, rtol=0.0, atol=1e-12)
    outside = dist > 0.0
    np.testing.assert_allclose(normal[outside], (q - centre)[outside] / dist[outside, None], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(point_a, centre + R_TIP * normal, rtol=0.0, atol=1e-15)
    # Overlapping: point_a - point_b = depth * normal, as ContactGeometry has it.
    over = signed < 0.0
    np.testing.assert_allclose((point_a - point_b)[over], (-signed[over])[:, None] * normal[over], atol=1e-12)


@pytest.mark.parametrize("offset", [1.2e-3, 2.5e-3])
def test_deep_in_a_thin_panel_the_depth_is_the_minimal_translation(offset: float) -> None:
    # The tip sphere 1.2 mm into the 2 mm wall (centre inside) and right through it (centre 0.5 mm beyond
    # the outer face): the depth is r plus, or minus, the centre's distance to the panel's boundary. Dense
    # sampling of the faces bounds that distance from above (sampling misses the true minimum).
    shape = SHAPES[("canopy", 0)]
    centre = _surface_12(0.5) + np.array([0.0, 1.5e-3, 0.0]) + offset * NORMAL_12
    signed, _, _, point_b = sphere_convex(centre[None], np.array([R_TIP]), shape.normals[None], shape.offsets[None],
                                          shape.faces[None], shape.edges[None])
    u, v = np.meshgrid(np.linspace(0.0, 1.0, 601), np.linspace(0.0, 1.0, 601))
    best = math.inf
    for a, b, c, d in shape.faces:
        pts = (((1 - u) * (1 - v))[..., None] * a + (u * (1 - v))[..., None] * b + (u * v)[..., None] * c
               + ((1 - u) * v)[..., None] * d)
        best = min(best, float(np.linalg.norm(pts - centre, axis=-1).min()))
    distance = abs(float(signed[0]) + R_TIP)  # the centre's distance to the boundary
    assert -signed[0] > 1e-3  # deeper than half the wall
    assert distance <= best + 1e-15
    assert best - distance < 1e-6
    assert float(np.linalg.norm(point_b[0] - centre)) == pytest.approx(distance, abs=1e-15)


def test_sphere_on_the_seat_meets_the_constructed_closest_point() -> None:
    coupling = DROGUE.bodies[1].elements[0]  # the seat disc: a solid cylinder
    c0, axis = coupling.pose_part_element.position_m, coupling.pose_part_element.rotation[:, 2]
    radius, half = float(coupling.geometry.radius), 0.5 * float(coupling.geometry.lz)
    e1 = _unit(np.cross(axis, [0.0, 0.0, 1.0]))
    e2 = np.cross(axis, e1)
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(20):
        phi = rng.uniform(0.0, 2.0 * math.pi)
        radial = math.cos(phi) * e1 + math.sin(phi) * e2
        z = rng.uniform(-0.9, 0.9) * half
        d = rng.uniform(1e-6, 3e-3)
        side = c0 + z * axis + radius * radial
        cases.append((side + d * radial, side, d))  # side
        rim = c0 + half * axis + radius * radial
        u = _unit(rng.uniform(0.1, 1.0) * radial + rng.uniform(0.1, 1.0) * axis)
        cases.append((rim + d * u, rim, d))  # rim
        cap = c0 - half * axis + rng.uniform(0.0, 0.9) * radius * radial
        cases.append((cap - d * axis, cap, d))  # aft cap (the face the probe meets)
        cases.append((cap + 1e-4 * axis, cap, -1e-4))  # just inside, nearest the cap
        inner = c0 + z * axis + (radius - 1e-4) * radial
        cases.append((inner, side, -1e-4))  # just inside, nearest the side
    centre = np.array([c for c, _, _ in cases])
    q = np.array([p for _, p, _ in cases])
    dist = np.array([d for _, _, d in cases])
    k = len(cases)
    signed, normal, point_a, point_b = sphere_cylinder(centre, np.full(k, R_TIP), np.tile(c0, (k, 1)),
                                                       np.tile(axis, (k, 1)), np.full(k, radius), np.full(k, half))
    np.testing.assert_allclose(signed, dist - R_TIP, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(point_b, q, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(normal, (q - centre) / dist[:, None], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(point_a, centre + R_TIP * normal, rtol=0.0, atol=1e-15)


def _poses(rng: np.random.Generator, kind: str, n: int) -> list[Pose]:
    out = []
    for _ in range(n):
        tilt = quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.1))
        if kind == "canopy":  # the tip on the 12 o'clock panel, up to 1 mm deep, slid along and across it
            f = rng.uniform(0.25, 0.9)
            centre = (_surface_12(f) - (R_TIP - rng.uniform(1e-5, 1e-3)) * NORMAL_12
                      + rng.uniform(-3e-3, 3e-3) * TANGENT_12 + np.array([0.0, rng.uniform(-1e-3, 1e-3), 0.0]))
        elif kind == "seat":  # home: on the seat, inside the bore, the latch rollers pressing on the ball
            tilt = quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.01))
            centre = np.array([SEAT_X_M * LAB + rng.uniform(1e-5, 1e-4) - R_TIP, rng.normal(0.0, 2e-5),
                               rng.normal(0.0, 2e-5)])
        elif kind == "funnel":  # on the entry chamfer at 12 o'clock, slid along and across it
            f = rng.uniform(0.2, 0.6)
            centre = (_funnel_12(f) - (R_TIP - rng.uniform(1e-5, 1e-3)) * NORMAL_12
                      + np.array([0.0, rng.uniform(-1e-3, 1e-3), 0.0]))
            tilt = quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.02))
        else:  # apart from the canopy by 10 um to 3 mm
            f = rng.uniform(0.25, 0.9)
            centre = _surface_12(f) - (R_TIP + rng.uniform(1e-5, 3e-3)) * NORMAL_12
            tilt = np.array([1.0, 0.0, 0.0, 0.0])
        out.append(Pose(centre, tilt) @ Pose(np.array([R_TIP, 0.0, 0.0])))  # probe frame at the tip's front
    return out


def _compare(poses: list[Pose], tol: dict[str, dict[str, float]]) -> tuple[int, int]:
    batch = BatchOverlaps(PROBE, DROGUE, SHAPES)
    found = batch.overlaps(np.array([p.rotation for p in poses]), np.array([p.position_m for p in poses]))
    n_hits = 0
    for k, pose in enumerate(poses):
        ref = {(c.body_a, c.body_b): c for c in g.contacts_in_b(PROBE, pose, DROGUE) if c.in_contact}
        for pair in found:
            name = (pair.body_a, pair.body_b)
            assert bool(pair.hit[k]) == (name in ref), (k, name)
            if not pair.hit[k]:
                assert pair.depth_m[k] == 0.0
                continue
            n_hits += 1
            c, t = ref[name], tol[pair.body_b]
            assert pair.depth_m[k] == pytest.approx(-c.signed_distance_m, abs=t["depth"])
            np.testing.assert_allclose(pair.normal[k], c.normal, rtol=0.0, atol=t["normal"])
            np.testing.assert_allclose(pair.point_a_m[k], c.point_a_m, rtol=0.0, atol=t["point"])
            np.testing.assert_allclose(pair.point_b_m[k], c.point_b_m, rtol=0.0, atol=t["point"])
    return n_hits, batch.n_fcl_calls


FCL_EXACT = {"depth": 1e-12, "normal": 1e-12, "point": 1e-12}  # fcl's sphere-cylinder is closed form too
FCL_EPA = {"depth": 2e-6, "normal": 1e-3, "point": 5e-4}  # libccd's GJK/EPA on the Convex panels
TOLERANCES = {"coupling": FCL_EPA, "seat": FCL_EXACT, "canopy": FCL_EPA,
              **{f"latch{k + 1}": FCL_EXACT for k in range(LATCH_ROLLERS)}}


@pytest.mark.parametrize("kind", ["canopy", "seat", "funnel", "apart"])
def test_batch_overlaps_are_contacts_in_b_to_fcls_own_tolerance(kind: str) -> None:
    poses = _poses(np.random.default_rng(len(kind)), kind, 150)
    n_hits, n_fcl = _compare(poses, TOLERANCES)
    # Home on the seat, all six rollers press on the ball too (they hold it there).
    expected = {"canopy": 150, "seat": 150 * (1 + LATCH_ROLLERS), "funnel": 150, "apart": 0}[kind]
    assert n_hits == expected
    assert n_fcl == 0  # the tip alone touches: no element pair needed fcl


def test_sphere_sphere_and_the_shaft_roller_bound() -> None:
    c = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 2.0, 2.0]])
    cb = np.array([[0.3, 0.4, 0.0], [0.0, 0.0, 0.0], [1.0, 2.0, 2.5]])
    r, rb = np.array([0.2, 0.1, 0.3]), np.array([0.2, 0.1, 0.1])
    signed, normal, pa, pb = sphere_sphere(c, r, cb, rb)
    np.testing.assert_allclose(signed, [0.1, -0.2, 0.1], atol=1e-15)
    np.testing.assert_allclose(normal[0], [0.6, 0.8, 0.0], atol=1e-15)
    np.testing.assert_allclose(pa[0], [0.12, 0.16, 0.0], atol=1e-15)
    np.testing.assert_allclose(pb[0], [0.18, 0.24, 0.0], atol=1e-15)
    # A cylinder of radius 0.1 and half-length 1 along x: a ball beside its side, past its end, touching it.
    axis = np.tile([1.0, 0.0, 0.0], (3, 1))
    balls = np.array([[0.5, 0.25, 0.0], [1.25, 0.0, 0.0], [0.5, 0.0, 0.19]])
    signed, normal, pa, pb = cylinder_sphere(np.zeros((3, 3)), axis, np.full(3, 0.1), np.ones(3), balls,
                                             np.full(3, 0.1))
    np.testing.assert_allclose(signed, [0.05, 0.15, -0.01], atol=1e-15)
    np.testing.assert_allclose(normal, [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(pa, [[0.5, 0.1, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 0.1]], atol=1e-15)
    np.testing.assert_allclose(pb, [[0.5, 0.15, 0.0], [1.15, 0.0, 0.0], [0.5, 0.0, 0.09]], atol=1e-15)
    np.testing.assert_allclose(pa - pb, -signed[:, None] * normal, atol=1e-15)  # depth * normal when touching


# Latched poses (tip centre in the drogue frame, orientation wxyz) where the shaft's first segment, not the
# tip, is the deepest on a roller (found by a random search over the bore; rounded, still touching).
SHAFT_ON_ROLLER = (([0.025213, -2.3e-05, -0.002971], [0.983867, -0.04381, 0.015455, 0.172762], "latch5"),
                   ([0.025972, 0.003266, -0.003409], [0.985105, 0.048026, -0.120786, 0.112576], "latch6"),
                   ([0.02575, 0.000217, 3.8e-05], [0.985266, 0.010246, -0.164706, 0.044913], "latch6"))


def test_a_shaft_on_a_latch_roller_is_fcls_contact_without_fcl() -> None:
    batch = BatchOverlaps(PROBE, DROGUE, SHAPES)
    for centre, quat, roller in SHAFT_ON_ROLLER:
        q = np.array(quat)
        pose = Pose(np.array(centre), q / np.linalg.norm(q)) @ Pose(np.array([R_TIP, 0.0, 0.0]))
        found = {p.body_b: p for p in batch.overlaps(pose.rotation[None], pose.position_m[None])}
        ref = {c.body_b: c for c in g.contacts_in_b(PROBE, pose, DROGUE) if c.in_contact}
        shaft = found[roller]
        assert shaft.hit[0] and np.linalg.norm(shaft.point_a_m[0] - centre) > R_TIP + 1e-4  # on the shaft
        for name, pair in found.items():
            if not name.startswith("latch"):
                continue
            assert bool(pair.hit[0]) == (name in ref), name
            if pair.hit[0]:
                c = ref[name]
                assert pair.depth_m[0] == pytest.approx(-c.signed_distance_m, abs=1e-12)
                np.testing.assert_allclose(pair.normal[0], c.normal, atol=1e-6)
                np.testing.assert_allclose(pair.point_a_m[0], c.point_a_m, atol=1e-6)
                np.testing.assert_allclose(pair.point_b_m[0], c.point_b_m, atol=1e-6)


def test_the_canopy_contact_is_tighter_than_fcl_on_the_exact_cone() -> None:
    # On the 12 o'clock panel's mid-line the surface is the true cone: closed forms hit it to rounding.
    batch = BatchOverlaps(PROBE, DROGUE, SHAPES)
    pens = np.array([1e-5, 1e-4, 3e-4, 1e-3])
    fracs = np.array([0.3, 0.6, 0.85])
    centres = np.array([_surface_12(f) - (R_TIP - p) * NORMAL_12 for f in fracs for p in pens])
    found = batch.overlaps(np.broadcast_to(np.eye(3), (len(centres), 3, 3)), centres + np.array([R_TIP, 0.0, 0.0]))[2]
    assert found.body_b == "canopy" and found.hit.all()
    np.testing.assert_allclose(found.depth_m, np.tile(pens, len(fracs)), rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(found.normal, np.broadcast_to(NORMAL_12, centres.shape), rtol=0.0, atol=1e-15)
    surface = np.repeat([_surface_12(f) for f in fracs], len(pens), axis=0)
    np.testing.assert_allclose(found.point_b_m, surface, rtol=0.0, atol=1e-15)


def test_a_shaft_on_the_rim_goes_to_fcl_and_agrees_with_contacts_in_b() -> None:
    # The probe steeply pitched with its tip near the axis: a shaft segment crosses the canopy wall; or
    # with the tip 1 mm off the panel, a shaft segment just touching it (0.3 mm and 2 mm deep).
    poses = [Pose(np.array([-0.03, 0.0, 0.0]), quat_from_axis_angle([0.0, 1.0, 0.0], a))
             @ Pose(np.array([R_TIP, 0.0, 0.0])) for a in (-1.3, -1.2, 1.2, 1.3)]
    poses += [Pose(_surface_12(f) - (R_TIP + 1e-3) * NORMAL_12, quat_from_axis_angle([0.0, 1.0, 0.0], a))
              @ Pose(np.array([R_TIP, 0.0, 0.0])) for f, a in ((0.3, -0.7), (0.5, -0.75))]
    batch = BatchOverlaps(PROBE, DROGUE, SHAPES)
    shallow = batch.overlaps(poses[4].rotation[None], poses[4].position_m[None])[2]
    assert shallow.hit[0] and 2e-4 < shallow.depth_m[0] < 4e-4
    # The same fcl calls on the same objects: equal up to fcl's response to a last-bit change of its input.
    n_hits, n_fcl = _compare(poses, {**TOLERANCES, "canopy": {"depth": 1e-12, "normal": 1e-9, "point": 1e-9}})
    assert n_hits == 6 and n_fcl > 0


def test_separating_planes_spare_fcl_for_a_shaft_that_only_nears_a_panel() -> None:
    # Tip on the panel, probe pitched 0.3 rad toward the wall: the culling bound flags shaft-panel pairs,
    # the face planes prove them apart, and fcl is never called.
    pose = (Pose(_surface_12(0.6) - (R_TIP - 3e-4) * NORMAL_12, quat_from_axis_angle([0.0, 1.0, 0.0], -0.3))
            @ Pose(np.array([R_TIP, 0.0, 0.0])))
    g._place_in_b(PROBE, pose)
    bound = g._gap_bounds(PROBE._cache[0], DROGUE._cache[2])  # (tip + 4 shaft segments, 48 panels)
    assert float(bound[1:].min()) <= 0.0
    batch = BatchOverlaps(PROBE, DROGUE, SHAPES)
    found = batch.overlaps(pose.rotation[None], pose.position_m[None])
    assert found[2].hit[0] and batch.n_fcl_calls == 0
    assert found[2].depth_m[0] == pytest.approx(3e-4, abs=1e-15)


def test_the_separating_planes_never_dismiss_an_overlapping_shaft() -> None:
    # A shaft segment put within +-0.5 mm of touching the 12 o'clock panel's inner face, at random tilts:
    # whatever fcl finds overlapping (by > 1e-6 m, its tolerance) must not be called apart, and most of the
    # clear cases must be (~70 %: face planes alone miss the separations across the panel's edges).
    import fcl

    shaft = PROBE.bodies[0].elements[1]
    radius, half = float(shaft.geometry.radius), 0.5 * float(shaft.geometry.lz)
    shape = SHAPES[("canopy", 0)]
    n_out = -NORMAL_12  # the inner face's outward normal
    panel = fcl.CollisionObject(DROGUE.bodies[2].elements[0].geometry, fcl.Transform())
    rng = np.random.default_rng(11)
    k = 400
    centres, axes, depths = np.zeros((k, 3)), np.zeros((k, 3)), np.zeros(k)
    for n in range(k):
        if n % 2:
            rot = Pose(np.zeros(3), quat_from_axis_angle(rng.normal(size=3), rng.uniform(0.0, math.pi))).rotation
        else:  # a cap facing the panel: the cap planes must not be trusted beyond their exact reach
            axis = _unit(n_out * rng.choice([-1.0, 1.0]) + 0.002 * rng.normal(size=3))
            e1 = _unit(np.cross(axis, [0.0, 1.0, 0.0]))
            rot = np.column_stack([e1, np.cross(axis, e1), axis])
        axis = rot[:, 2]
        a_n = float(axis @ n_out)
        reach = half * abs(a_n) + radius * math.sqrt(max(0.0, 1.0 - a_n * a_n))
        centre = _surface_12(rng.uniform(0.3, 0.7)) + (reach + rng.uniform(-5e-4, 5e-4)) * n_out
        result = fcl.CollisionResult()
        fcl.collide(fcl.CollisionObject(shaft.geometry, fcl.Transform(rot, centre)), panel,
                    fcl.CollisionRequest(num_max_contacts=4, enable_contact=True), result)
        depths[n] = max((c.penetration_depth for c in result.contacts), default=0.0)
        centres[n], axes[n] = centre, axis
    apart = cylinder_apart(centres, axes, np.full(k, radius), np.full(k, half),
                            np.broadcast_to(shape.normals, (k, 6, 3)), np.broadcast_to(shape.offsets, (k, 6)),
                            np.broadcast_to(shape.vertices, (k, 8, 3)))
    overlapping = depths > 1e-6
    assert 100 < int(overlapping.sum()) < 300
    assert not apart[overlapping].any()
    assert apart[depths == 0.0].mean() > 0.5


def test_convex_shape_placed_moves_its_half_spaces() -> None:
    shape = ConvexShape.from_faces(g._canopy_panel_vertices(LAB, 48)[0], g._HEX_FACES)
    pose = Pose(np.array([0.1, -0.2, 0.3]), quat_from_axis_angle([1.0, 2.0, 3.0], 0.4))
    moved = shape.placed(pose)
    np.testing.assert_allclose(moved.vertices @ moved.normals.T - moved.offsets,
                               shape.vertices @ shape.normals.T - shape.offsets, atol=1e-15)
