"""The closed-form distance of two boxes against closed forms of its own, FCL, and its certificate's limits."""

from __future__ import annotations

import math

import fcl
import numpy as np
import pytest

from rpsdt_cosim.geometry.box_distance import separated_box_distance
from rpsdt_cosim.geometry.phase import BodyGeometry, proximity, proximity_path
from rpsdt_cosim.spatial import Pose, PoseBatch, quat_from_axis_angle, quat_to_matrix

BASE_HALF = np.array([0.15, 0.15, 0.005])  # the drop test's base plate under the ball
PLATE_HALF = np.array([0.1, 0.1, 0.05])  # the plate's collision box


def _one(rot: np.ndarray) -> np.ndarray:
    return rot[None, :, :]


def test_a_tilted_plate_over_the_base_is_its_lowest_corner_height() -> None:
    # Plate tilted by 2 deg about x over the base: its lowest edge is 0.1 sin(2 deg) + 0.05 cos(2 deg) below
    # its centre, which is held 0.09 m above the base's top face.
    tilt = math.radians(2.0)
    rot_b = quat_to_matrix(quat_from_axis_angle([1.0, 0.0, 0.0], tilt))
    centre_z = BASE_HALF[2] + 0.09
    gap = separated_box_distance(_one(np.eye(3)), np.zeros((1, 3)), BASE_HALF, _one(rot_b),
                                 np.array([[0.01, -0.02, centre_z]]), PLATE_HALF)
    want = 0.09 - (0.1 * math.sin(tilt) + 0.05 * math.cos(tilt))
    assert bool(gap.certified[0])
    assert gap.distance_m[0] == pytest.approx(want, abs=1e-15)
    np.testing.assert_array_equal(gap.normal[0], [0.0, 0.0, 1.0])  # the base's top face normal, exactly
    assert gap.point_a_m[0, 2] == pytest.approx(BASE_HALF[2], abs=1e-15)  # on the base's top face
    np.testing.assert_allclose(gap.point_b_m[0] - gap.point_a_m[0], gap.distance_m[0] * gap.normal[0], atol=1e-16)


def test_parallel_faces_give_the_middle_of_the_lower_face_and_the_exact_height() -> None:
    # FCL's GJK distance is off by up to ~0.5 um on such near-parallel faces (measured on the drop test's
    # pseudosteps); the face-vertex certificate is exact.
    gap = separated_box_distance(_one(np.eye(3)), np.zeros((1, 3)), BASE_HALF, _one(np.eye(3)),
                                 np.array([[0.02, 0.01, 0.005 + 0.05 + 1.234e-3]]), PLATE_HALF)
    assert gap.distance_m[0] == pytest.approx(1.234e-3, abs=1e-17)
    np.testing.assert_allclose(gap.point_b_m[0], [0.02, 0.01, 0.005 + 1.234e-3], atol=1e-17)


def test_the_roles_swap_when_only_the_other_box_has_a_separating_face() -> None:
    # A small cube turned 45 deg about two axes sits with a corner toward the big flat box B below it:
    # none of A's faces separates as well as B's top face does, whose height certifies the gap.
    q = quat_from_axis_angle([1.0, 1.0, 0.0], math.radians(50.0))
    rot_a = quat_to_matrix(q)
    half_a = np.array([0.02, 0.02, 0.02])
    corner_drop = float(np.max(np.abs(rot_a[2, :]) @ half_a))  # A's extent below its centre
    pos_a = np.array([[0.0, 0.0, 0.01 + 0.003 + corner_drop]])  # 3 mm above B's top face (z = 0.01)
    gap = separated_box_distance(_one(rot_a), pos_a, half_a, _one(np.eye(3)), np.zeros((1, 3)),
                                 np.array([0.2, 0.2, 0.01]))
    assert bool(gap.certified[0])
    assert gap.distance_m[0] == pytest.approx(0.003, abs=1e-15)
    np.testing.assert_allclose(gap.normal[0], [0.0, 0.0, -1.0], atol=1e-15)  # from A (above) down to B
    np.testing.assert_allclose(gap.point_a_m[0] - gap.point_b_m[0], [0.0, 0.0, 0.003], atol=1e-15)


def test_random_separated_poses_agree_with_fcl_where_certified_and_never_certify_an_overlap() -> None:
    rng = np.random.default_rng(4)
    m = 600
    rot_a = np.array([quat_to_matrix(quat_from_axis_angle(rng.standard_normal(3), 0.3 * rng.random()))
                      for _ in range(m)])
    rot_b = np.array([quat_to_matrix(quat_from_axis_angle(rng.standard_normal(3), 1.5 * rng.random()))
                      for _ in range(m)])
    pos_a = 0.02 * rng.standard_normal((m, 3))
    pos_b = pos_a + np.column_stack([0.1 * rng.standard_normal((m, 2)), 0.04 + 0.12 * rng.random(m)])
    gap = separated_box_distance(rot_a, pos_a, BASE_HALF, rot_b, pos_b, PLATE_HALF)
    box_a, box_b = fcl.CollisionObject(fcl.Box(*(2 * BASE_HALF))), fcl.CollisionObject(fcl.Box(*(2 * PLATE_HALF)))
    n_certified = 0
    for k in range(m):
        box_a.setTransform(fcl.Transform(rot_a[k], pos_a[k]))
        box_b.setTransform(fcl.Transform(rot_b[k], pos_b[k]))
        d = fcl.distance(box_a, box_b, fcl.DistanceRequest(), fcl.DistanceResult())
        if gap.certified[k]:
            n_certified += 1
            assert d > 0.0, f"row {k}: certified a gap of {gap.distance_m[k]} where FCL finds an overlap"
            # Tilted boxes have a unique closest vertex, where GJK converges to rounding.
            assert gap.distance_m[k] == pytest.approx(d, abs=1e-9)
            assert float(np.linalg.norm(gap.normal[k])) == pytest.approx(1.0, abs=1e-14)
    assert n_certified > m // 10  # the test would prove nothing if hardly any row were certified


def test_overlapping_and_edge_to_edge_boxes_are_left_to_fcl() -> None:
    # Overlap: the plate's lower face 1 mm inside the base. Edge to edge: two cubes turned 45 deg about
    # crossed axes meet edge on edge, where no face of either separates at the distance.
    overlap = separated_box_distance(_one(np.eye(3)), np.zeros((1, 3)), BASE_HALF, _one(np.eye(3)),
                                     np.array([[0.0, 0.0, 0.005 + 0.05 - 1e-3]]), PLATE_HALF)
    rot_x = quat_to_matrix(quat_from_axis_angle([1.0, 0.0, 0.0], math.pi / 4))
    rot_y = quat_to_matrix(quat_from_axis_angle([0.0, 1.0, 0.0], math.pi / 4))
    cube = np.array([0.01, 0.01, 0.01])
    reach = 0.01 * math.sqrt(2.0)
    edges = separated_box_distance(_one(rot_x), np.zeros((1, 3)), cube, _one(rot_y),
                                   np.array([[0.0, 0.0, 2.0 * reach + 1e-3]]), cube)
    assert not overlap.certified[0] and not edges.certified[0]
    assert overlap.distance_m[0] == 0.0 and edges.distance_m[0] == 0.0


def test_proximity_and_proximity_path_use_the_closed_form_alike() -> None:
    ball = BodyGeometry("tennis_ball", [0.067], Pose())
    plate = BodyGeometry("plate", [0.2, 0.2, 0.02], Pose([0.0, 0.0, 0.01]))
    heights = np.linspace(0.07, 0.04, 25)
    tilt = quat_from_axis_angle([0.3, 1.0, 0.0], 1e-5)
    poses_b = PoseBatch(np.repeat(quat_to_matrix(tilt)[None], len(heights), axis=0),
                        np.column_stack([np.zeros((len(heights), 2)), heights]))
    poses_a = PoseBatch.repeat(Pose(), len(heights))
    path = proximity_path(ball, poses_a, plate, poses_b)
    assert path.exact.all()
    for k in range(len(heights)):
        one = proximity(ball, poses_a[k], plate, poses_b[k])
        assert path.gap_m[k] == one.gap_m
        np.testing.assert_array_equal(path.normal[k], one.normal)
    # The gap is the plate's lowest corner over the base, minus the ball's diameter.
    corner = 0.1 * float(np.sum(np.abs(quat_to_matrix(tilt)[2, :2])))  # below the lower face's centre
    np.testing.assert_allclose(path.gap_m, heights - corner - 0.067, atol=1e-15)


def test_the_fixed_rotation_query_is_the_batch_certificate_row_by_row() -> None:
    """The master's one-pair query (rotations held fixed) certifies the same rows with the same distance."""
    from rpsdt_cosim.geometry.box_distance import fixed_rotation_box_gap

    rng = np.random.default_rng(23)
    certified_rows = uncertified_rows = 0
    for case in range(40):
        angle = 0.0 if case < 10 else float(rng.uniform(0.0, 0.6))  # axis-aligned pairs first, as in the drop test
        rot_a = quat_to_matrix(quat_from_axis_angle(rng.standard_normal(3), angle))
        rot_b = quat_to_matrix(quat_from_axis_angle(rng.standard_normal(3), angle))
        query = fixed_rotation_box_gap(rot_a, BASE_HALF, rot_b, PLATE_HALF)
        pos_a = rng.normal(0.0, 0.05, (25, 3))
        pos_b = pos_a + rng.normal(0.0, 0.12, (25, 3))
        batch = separated_box_distance(np.repeat(_one(rot_a), 25, axis=0), pos_a, BASE_HALF,
                                       np.repeat(_one(rot_b), 25, axis=0), pos_b, PLATE_HALF)
        for i in range(25):
            got = query(tuple(pos_a[i]), tuple(pos_b[i]))
            assert (got is not None) == bool(batch.certified[i]), (case, i)
            if got is not None:
                assert got == pytest.approx(batch.distance_m[i], abs=1e-15)
                certified_rows += 1
            else:
                uncertified_rows += 1
    assert certified_rows > 200 and uncertified_rows > 100  # both branches exercised
