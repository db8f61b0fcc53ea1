"""Closed forms of a sphere against a convex polytope and against a finite solid cylinder, vectorised.

Exact to rounding, for K sphere-shape pairs at once, all in one frame: the signed distance (negative:
the penetration depth), the unit normal from the sphere to the shape, and the witness points
(``point_a - point_b = depth * normal`` when overlapping). :class:`rpsdt_cosim.geometry.batch.BatchOverlaps` uses
them for the probe's tip sphere against the drogue's canopy and coupling panels, its seat and its latch
rollers; a separating-plane test of a cylinder against a polytope, and an axis-distance test of a cylinder
against a sphere, let it skip fcl for pairs that provably do not touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rpsdt_cosim.spatial import Vector


@dataclass(frozen=True, eq=False)
class ConvexTables:
    """Per-polytope constants of :func:`sphere_convex`, computed once (they depend on the shape only).

    ``normals`` (P, F, 3), ``offsets`` (P, F); ``p0``/``d`` (P, E, 3) the edges' start points and directions,
    ``dd`` (P, E) ``|d|^2``; per (polytope, face) row (P * F): ``normals_flat``, ``faces_flat`` (P * F, Q, 3)
    and ``out_dir_flat`` (P * F, Q, 3) the in-plane outward normals of the polygon's edges ((next vertex -
    vertex) x face normal, not unit); ``out_dir_fq`` (P, F * Q, 3) the same per polytope and ``out_lim``
    (P, F, Q) ``vertex . out_dir``: the polygons' edge half-planes are ``x . out_dir <= out_lim``.
    """

    normals: Vector
    offsets: Vector
    p0: Vector
    d: Vector
    dd: Vector
    normals_flat: Vector
    faces_flat: Vector
    out_dir_flat: Vector
    out_dir_fq: Vector
    out_lim: Vector

    @staticmethod
    def build(normals: Vector, offsets: Vector, faces: Vector, edges: Vector) -> ConvexTables:
        normals, faces, edges = np.asarray(normals, float), np.asarray(faces, float), np.asarray(edges, float)
        out_dir = np.cross(np.roll(faces, -1, axis=2) - faces, normals[:, :, None, :])
        p0 = np.ascontiguousarray(edges[:, :, 0])
        d = edges[:, :, 1] - p0
        return ConvexTables(normals, np.asarray(offsets, float), p0, d, np.einsum("kei,kei->ke", d, d),
                             normals.reshape(-1, 3), faces.reshape(-1, *faces.shape[2:]),
                             out_dir.reshape(-1, *out_dir.shape[2:]), out_dir.reshape(len(out_dir), -1, 3),
                             np.einsum("kfqi,kfqi->kfq", faces, out_dir))


def sphere_convex(centre: Vector, radius: Vector, normals: Vector, offsets: Vector, faces: Vector,
                  edges: Vector, overlaps_only: bool = False) -> tuple[Vector, Vector, Vector, Vector]:
    """Signed distance, normal (sphere -> polytope) and witness points of K spheres and K polytopes.

    ``centre`` (K, 3), ``radius`` (K,) and the :class:`ConvexShape` arrays with a leading K axis, all in
    one frame. Centre inside: the depth is ``r - max_f s_f`` (``s_f`` the signed distances to the face
    planes, the nearest face's projection being the deepest point of the polytope's boundary); outside:
    the exact closest point over the face polygons (projection inside the polygon) and the edges.
    With ``overlaps_only`` a sphere beyond a face plane (``s_max >= r``) gets the positive lower bound
    ``s_max - r`` and no closest point, which a search for overlaps does not need.
    """
    centre = np.asarray(centre, dtype=float)
    tables = ConvexTables.build(normals, offsets, faces, edges)
    return sphere_convex_at(centre, np.asarray(radius, dtype=float), tables, np.arange(len(centre)), overlaps_only)


def sphere_convex_at(centre: Vector, radius: Vector, tab: ConvexTables, ci: NDArray[np.intp],
                      overlaps_only: bool) -> tuple[Vector, Vector, Vector, Vector]:
    """:func:`sphere_convex` of sphere k against polytope ``ci[k]`` of ``tab`` (the shapes gathered only as needed)."""
    nf = tab.normals.shape[1]
    # np.take rather than fancy indexing throughout: the same copies, several times faster.
    s = np.einsum("kfi,ki->kf", np.take(tab.normals, ci, axis=0), centre) - np.take(tab.offsets, ci, axis=0)
    f = np.argmax(s, axis=1)
    s_max = s.max(axis=1)  # = s[rows, f]
    fi = ci * nf + f  # (polytope, face) row of the *_flat tables
    n_f = np.take(tab.normals_flat, fi, axis=0)
    # Inside (s_max <= 0): leave through the nearest face; the normal a -> b points back into b.
    normal = -n_f
    point_b = centre - s_max[:, None] * n_f
    signed = s_max - radius
    outside = np.flatnonzero((s_max > 0.0) & (s_max < radius) if overlaps_only else s_max > 0.0)
    if len(outside):
        # Outside, but over the nearest plane's face: its projection is the closest point (no point of the
        # polytope is nearer than a plane that bounds it), as set above. Only the others need the full search.
        fo = np.take(fi, outside)
        fc = np.take(tab.faces_flat, fo, axis=0)
        over_face = np.all(np.einsum("kqi,kqi->kq", np.take(point_b, outside, axis=0)[:, None, :] - fc,
                                     np.take(tab.out_dir_flat, fo, axis=0)) <= 0.0, axis=1)
        outside = outside[~over_face]
    if len(outside):
        c, s_o, co = np.take(centre, outside, axis=0), np.take(s, outside, axis=0), np.take(ci, outside)
        proj = c[:, None, :] - s_o[:, :, None] * np.take(tab.normals, co, axis=0)  # (k, F, 3) on each face plane
        # The projection is inside face f's polygon where (proj - vertex_q) . out_dir_q <= 0 for every edge q;
        # out_dir lies in the face plane, so proj . out_dir = c . out_dir (to rounding) and the vertex term is
        # a constant of the shape: one (k, F*Q, 3) @ (k, 3, 1) product instead of (k, F, Q, 3) differences.
        in_poly = np.all((np.take(tab.out_dir_fq, co, axis=0) @ c[:, :, None]).reshape((*s_o.shape, -1))
                         <= np.take(tab.out_lim, co, axis=0), axis=2)
        face_d = np.where(in_poly, np.abs(s_o), np.inf)
        p0, d = np.take(tab.p0, co, axis=0), np.take(tab.d, co, axis=0)
        u = np.clip(np.einsum("kei,kei->ke", c[:, None, :] - p0, d) / np.take(tab.dd, co, axis=0), 0.0, 1.0)
        q_e = p0 + u[:, :, None] * d
        gap = q_e - c[:, None, :]
        edge_d2 = np.einsum("kei,kei->ke", gap, gap)  # squared: only the nearest edge's root is needed
        idx = np.arange(len(c))
        fb, eb = np.argmin(face_d, axis=1), np.argmin(edge_d2, axis=1)
        best_face, best_edge = face_d[idx, fb], np.sqrt(edge_d2[idx, eb])
        use_face = best_face <= best_edge
        q = np.where(use_face[:, None], proj[idx, fb], q_e[idx, eb])
        dist = np.where(use_face, best_face, best_edge)
        point_b[outside] = q
        normal[outside] = (q - c) / dist[:, None]
        signed[outside] = dist - radius[outside]
    return signed, normal, centre + radius[:, None] * normal, point_b


def sphere_cylinder(centre: Vector, radius: Vector, axis_centre: Vector, axis: Vector, cyl_radius: Vector,
                    half_length: Vector) -> tuple[Vector, Vector, Vector, Vector]:
    """Signed distance, normal (sphere -> cylinder) and witness points of K spheres and K solid cylinders.

    The cylinders have centre ``axis_centre`` (K, 3), unit ``axis`` (K, 3), radius and half-length (K,).
    Centre inside: leave through the nearer of side and cap; outside: the exact closest point (radial part
    clamped to the radius, axial part to the caps).
    """
    d = centre - axis_centre
    z = np.einsum("ki,ki->k", d, axis)
    w = d - z[:, None] * axis
    rho = np.linalg.norm(w, axis=1)
    # Radial unit vector; on the axis any perpendicular will do (the cylinder's own x, from the axis), formed
    # only for the rows that need it (rarely any).
    radial_ok = rho > 0.0
    w_hat = w / np.where(radial_ok, rho, 1.0)[:, None]
    if not radial_ok.all():
        on = np.flatnonzero(~radial_ok)
        ax_on = axis[on]
        perp = np.cross(ax_on, np.where(np.abs(ax_on[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]))
        w_hat[on] = perp / np.linalg.norm(perp, axis=1)[:, None]
    inside = (rho <= cyl_radius) & (np.abs(z) <= half_length)
    side_gap, cap_gap = cyl_radius - rho, half_length - np.abs(z)
    through_side = side_gap < cap_gap
    cap_dir = np.where((z >= 0.0)[:, None], axis, -axis)
    out_n = np.where(through_side[:, None], w_hat, cap_dir)  # outward normal of the nearer surface
    s_in = -np.minimum(side_gap, cap_gap)
    # Outside: closest point of the solid.
    radial = np.where((rho <= cyl_radius)[:, None], w, cyl_radius[:, None] * w_hat)
    q = axis_centre + np.clip(z, -half_length, half_length)[:, None] * axis + radial
    gap = q - centre
    dist = np.linalg.norm(gap, axis=1)
    safe = np.where(inside, 1.0, dist)
    normal = np.where(inside[:, None], -out_n, gap / safe[:, None])
    point_b = np.where(inside[:, None], centre - s_in[:, None] * out_n, q)
    signed = np.where(inside, s_in, dist) - radius
    return signed, normal, centre + radius[:, None] * normal, point_b


def cylinder_apart(centre: Vector, axis: Vector, cyl_radius: Vector, half_length: Vector, normals: Vector,
                    offsets: Vector, vertices: Vector) -> NDArray[np.bool_]:
    """(K,) True where a face plane of the polytope, a cap plane of the cylinder or the direction across the
    cylinder's axis toward the polytope separates them (proof of no overlap; False says nothing)."""
    c_n = np.einsum("kfi,ki->kf", normals, centre)
    a_n = np.einsum("kfi,ki->kf", normals, axis)
    lowest = c_n - half_length[:, None] * np.abs(a_n) - cyl_radius[:, None] * np.sqrt(np.maximum(1.0 - a_n**2, 0.0))
    rel = vertices - centre[:, None, :]
    along = np.einsum("kvi,ki->kv", rel, axis)
    caps = (along.min(axis=1) > half_length) | (along.max(axis=1) < -half_length)
    # Across the axis, toward the polytope's centroid (the cylinder reaches cyl_radius along any direction
    # normal to its axis): a shaft inside a ring of panels (the bore, the funnel) is apart from each.
    toward = rel.mean(axis=1)
    toward -= np.einsum("ki,ki->k", toward, axis)[:, None] * axis
    norm = np.linalg.norm(toward, axis=1)
    radial = (np.einsum("kvi,ki->kv", rel, toward).min(axis=1) > cyl_radius * norm) & (norm > 0.0)
    return np.asarray(np.any(lowest > offsets, axis=1) | caps | radial)


def sphere_sphere(centre: Vector, radius: Vector, centre_b: Vector, radius_b: Vector
                  ) -> tuple[Vector, Vector, Vector, Vector]:
    """Signed distance, normal (sphere a -> sphere b) and witness points of K sphere pairs (concentric: +x)."""
    d = centre_b - centre
    dist = np.linalg.norm(d, axis=1)
    normal = np.where((dist > 0.0)[:, None], d / np.where(dist > 0.0, dist, 1.0)[:, None], [[1.0, 0.0, 0.0]])
    return (dist - radius - radius_b, normal, centre + radius[:, None] * normal,
            centre_b - radius_b[:, None] * normal)


def cylinder_sphere(centre: Vector, axis: Vector, cyl_radius: Vector, half_length: Vector, sphere_centre: Vector,
                    sphere_radius: Vector) -> tuple[Vector, Vector, Vector, Vector]:
    """Signed distance, normal (cylinder -> sphere) and witness points (cylinder's, sphere's) of K solid
    cylinders and K spheres: :func:`sphere_cylinder` seen from the cylinder (a shaft against a latch roller)."""
    signed, normal_sc, point_s, point_c = sphere_cylinder(sphere_centre, sphere_radius, centre, axis, cyl_radius,
                                                          half_length)
    return signed, -normal_sc, point_c, point_s
