"""Exact distance of two separated boxes wherever a face of one of them proves it, for many poses at once.

If every vertex of box B lies at height ``h > 0`` or more above the plane of a face of box A, and B's
lowest point projects onto that face (inside its rectangle), then the distance of the boxes is exactly
``h``: A lies wholly below the plane (the face is one of A's), B wholly at ``h`` or above it, and the
lowest point and its projection are two points, one of each box, ``h`` apart. The same holds with the
roles swapped. This face-vertex certificate covers a plate held over a base plate -- the drop test's
whole contact phase -- in a few array operations for all 251 cycles of a motion.

Where neither box certifies its distance (an edge-edge closest pair, an overlap) the row is marked
uncertified and the caller asks FCL. The certified rows are exact to rounding, where FCL's GJK distance
carries its solver tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rpsdt_cosim.spatial import Vector

Mask = NDArray[np.bool_]

@dataclass(frozen=True, eq=False)
class BoxGap:
    """Per row: the distance (m), the unit normal from A to B, the closest points of A and B (world frame).

    Only rows with ``certified`` set carry values; the others are zeros, to be measured otherwise.
    """

    distance_m: Vector
    normal: Vector
    point_a_m: Vector
    point_b_m: Vector
    certified: Mask


def _over_faces(rot_f: Vector, pos_f: Vector, half_f: Vector, rot_v: Vector, pos_v: Vector, half_v: Vector
                ) -> tuple[Vector, Vector, Vector, Mask]:
    """The faces of box F against box V: (height, F's outward face normal, V's lowest point, certified).

    V's lowest point over a face of F is its support point against the face normal: from V's centre,
    half an edge against the normal along each of V's axes (none along an axis parallel to the face,
    which gives the middle of V's lowest edge or face). The face is the one V stands highest above (the
    best separating face normal of F); no other face can certify a distance, since a certified height
    is the distance and every face's height is a lower bound of it.
    """
    rows = np.arange(len(pos_f))
    rel = np.swapaxes(rot_f, 1, 2) @ rot_v  # (m, 3, 3): V's axes (columns) in F's frame
    centre = ((pos_v - pos_f)[:, None, :] @ rot_f)[:, 0, :]  # V's centre in F's frame
    heights = np.abs(centre) - half_f - np.abs(rel) @ half_v  # (m, 3): over the face toward V, per axis
    axis = np.argmax(heights, axis=1)
    height = heights[rows, axis]
    side = np.where(centre[rows, axis] >= 0.0, 1.0, -1.0)
    step = -side[:, None] * np.sign(rel[rows, axis, :]) * half_v  # (m, 3) along V's axes
    lowest = centre + (rel @ step[:, :, None])[:, :, 0]
    inside = np.abs(lowest) <= half_f
    inside[rows, axis] = True
    certified = (height > 0.0) & np.all(inside, axis=1)
    normal = rot_f[rows, :, axis] * side[:, None]
    lowest_world = pos_f + (rot_f @ lowest[:, :, None])[:, :, 0]
    return height, normal, lowest_world, certified


def separated_box_distance(rot_a: Vector, pos_a: Vector, half_a: Vector, rot_b: Vector, pos_b: Vector,
                           half_b: Vector) -> BoxGap:
    """The face-vertex certified distance of boxes A and B at every row (see the module docstring).

    ``rot_*`` (m, 3, 3) and ``pos_*`` (m, 3) place each box's centre and axes in the world; ``half_*`` (3,)
    are its half edges (m). A's faces are tried first; B's only on the rows they leave uncertified.
    """
    half_a, half_b = np.asarray(half_a, dtype=float), np.asarray(half_b, dtype=float)
    distance, normal, point_b, certified = _over_faces(rot_a, pos_a, half_a, rot_b, pos_b, half_b)
    point_a = point_b - distance[:, None] * normal
    rest = np.flatnonzero(~certified)
    if rest.size:
        h_b, n_b, v_a, ok_b = _over_faces(rot_b[rest], pos_b[rest], half_b, rot_a[rest], pos_a[rest], half_a)
        # B's outward face normal points from B to A; A's lowest point over it is A's closest point.
        distance[rest], normal[rest], point_a[rest] = h_b, -n_b, v_a
        point_b[rest] = v_a - h_b[:, None] * n_b
        certified[rest] = ok_b
    if not certified.all():
        distance[~certified], normal[~certified], point_a[~certified], point_b[~certified] = 0.0, 0.0, 0.0, 0.0
    return BoxGap(distance, normal, point_a, point_b, certified)


def fixed_rotation_box_gap(rot_a: Vector, half_a: Vector, rot_b: Vector, half_b: Vector
                           ) -> Callable[[Sequence[float], Sequence[float]], float | None]:
    """:func:`separated_box_distance` for one pair of box centres, the rotations held fixed (the master's
    translating bodies): the same certificate with everything that depends on the rotations computed
    once, so a query is a few dozen float operations. Returns the distance, or None where uncertified."""
    sides = [_fixed_faces(np.asarray(rot_a, dtype=float), np.asarray(half_a, dtype=float),
                          np.asarray(rot_b, dtype=float), np.asarray(half_b, dtype=float), flip=False),
             _fixed_faces(np.asarray(rot_b, dtype=float), np.asarray(half_b, dtype=float),
                          np.asarray(rot_a, dtype=float), np.asarray(half_a, dtype=float), flip=True)]

    def gap(centre_a: Sequence[float], centre_b: Sequence[float]) -> float | None:
        for certify in sides:
            h = certify(centre_a, centre_b)
            if h is not None:
                return h
        return None

    return gap


def _fixed_faces(rot_f: Vector, half_f: Vector, rot_v: Vector, half_v: Vector, flip: bool
                 ) -> Callable[[Sequence[float], Sequence[float]], float | None]:
    """:func:`_over_faces` for one row with both rotations fixed; ``flip``: F is box B (called with A, B)."""
    rel = rot_f.T @ rot_v
    ext = np.abs(rel) @ half_v  # V's reach along each of F's axes
    # V's lowest point over F's face (axis k, side s), from V's centre in F's frame: fixed by the rotations.
    lowest = {(k, s): tuple(float(x) for x in rel @ (-s * np.sign(rel[k, :]) * half_v))
              for k in range(3) for s in (1.0, -1.0)}
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = (tuple(float(x) for x in row) for row in rot_f)
    hf = tuple(float(x) for x in half_f)
    e0, e1, e2 = (float(x) for x in ext)

    def certify(centre_a: Sequence[float], centre_b: Sequence[float]) -> float | None:
        f, v = (centre_b, centre_a) if flip else (centre_a, centre_b)
        dx, dy, dz = v[0] - f[0], v[1] - f[1], v[2] - f[2]
        # V's centre in F's frame (rot_f^T d), then the height over the face toward V along each axis.
        c = (r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz)
        heights = (abs(c[0]) - hf[0] - e0, abs(c[1]) - hf[1] - e1, abs(c[2]) - hf[2] - e2)
        k = 0 if heights[0] >= heights[1] and heights[0] >= heights[2] else (1 if heights[1] >= heights[2] else 2)
        h = heights[k]
        if not h > 0.0:
            return None
        off = lowest[(k, 1.0 if c[k] >= 0.0 else -1.0)]
        for j in range(3):
            if j != k and abs(c[j] + off[j]) > hf[j]:
                return None
        return h

    return certify
