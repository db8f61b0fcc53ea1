"""Exact overlap geometry of two :class:`.geometry.Part` s at many relative poses at once (the fast path).

:func:`.geometry.contacts_in_b` answers one pose with fcl, element pair by element pair; a 12 ms
controller cycle asks it ~250 times per pseudostep. :class:`BatchOverlaps` answers all rows of a motion
in a few numpy calls and gives, per pair of bodies and row, what ``contacts_in_b(..., margin_m=0)``
gives: the deepest overlapping element pair, its depth, unit normal (a -> b) and witness points
(``point_a - point_b = depth * normal``).

* Culling: every element bounding sphere of a, placed in b's frame for every row, against every
  element bounding box of b -- the bound of :func:`.geometry._gap_bounds`, as one matrix product.
* Closed forms (:mod:`.closed_forms`), exact to rounding, over the surviving (row, element pair) set: a
  sphere of a against a convex polytope of b (:class:`ConvexShape`: its face planes, face polygons and
  edges), against a finite solid cylinder of b or against a sphere of b (a latch roller), and a cylinder
  of a (the shaft) against a sphere of b (a roller, pressing on it while latched: fcl's depth there is
  the same closed form, its GJK witness points less exact, and it cost ~0.2 ms a call, hundreds of calls
  per docked pseudostep). fcl's GJK/EPA on a ``Convex`` is good to ~1e-7 m only, which a stiff contact
  (1e5 N/m) would turn into 0.01 N of jitter.
* Everything else (a shaft cylinder against a canopy panel or the coupling) goes to the same fcl
  calls as :func:`.geometry._body_pair`, for the flagged rows only, after a separating-plane test
  (the polytope's face planes and the cylinder's caps) has dismissed the pairs that provably do not touch.

fcl's ``Convex`` does not give its vertices back, so the polytopes are handed in (:func:`drogue_convex_shapes`
rebuilds the canopy panels and checks them against the part's elements); an element without one is an
"other" pair and goes to fcl.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry.closed_forms import (
    ConvexTables,
    cylinder_apart,
    cylinder_sphere,
    sphere_convex_at,
    sphere_cylinder,
    sphere_sphere,
)
from rpsdt_cosim.geometry.parts import (
    _HEX_FACES,
    _WITNESS_PULL_REL,
    Element,
    Part,
    _deepest_overlap,
    _overlap_witnesses,
    _unit,
    convex_element,
    convex_panel_vertices,
)
from rpsdt_cosim.kernels.overlap import cylinder_convex_apart, sphere_box_candidates
from rpsdt_cosim.kernels.overlap import sphere_convex_at as sphere_convex_kernel
from rpsdt_cosim.spatial import Pose, Vector

_SPHERE, _CYLINDER, _CONVEX, _OTHER = 0, 1, 2, 3
_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class ConvexShape:
    """A convex polytope as half-spaces, face polygons and edges, in its element's frame.

    Attributes
    ----------
    vertices
        (V, 3) vertices (m).
    normals, offsets
        (F, 3) outward unit face normals and (F,) offsets: the solid is ``normals @ x <= offsets``.
    faces
        (F, Q, 3) face polygons, counter-clockwise seen from outside; shorter faces repeat their last vertex.
    edges
        (E, 2, 3) the distinct edges' end points.
    """

    vertices: Vector
    normals: Vector
    offsets: Vector
    faces: Vector
    edges: Vector

    @staticmethod
    def from_faces(vertices_m: ArrayLike, faces: Sequence[Sequence[int]]) -> ConvexShape:
        """The polytope with ``vertices_m`` (V, 3) and planar polygonal ``faces`` (vertex indices, any winding)."""
        verts = np.asarray(vertices_m, dtype=float).reshape(-1, 3)
        centre = verts.mean(axis=0)
        q = max(len(f) for f in faces)
        normals, offsets, polys = [], [], []
        edges: dict[tuple[int, int], None] = {}
        for face in faces:
            idx = list(face)
            p0, p1, p2 = verts[idx[0]], verts[idx[1]], verts[idx[2]]
            n = np.cross(p1 - p0, p2 - p0)
            if float(np.dot(n, p0 - centre)) < 0.0:
                idx.reverse()
                n = -n
            n = n / np.linalg.norm(n)
            normals.append(n)
            offsets.append(float(np.mean(verts[idx] @ n)))
            polys.append(verts[idx + [idx[-1]] * (q - len(idx))])
            for u, v in zip(idx, idx[1:] + idx[:1], strict=True):
                edges[(min(u, v), max(u, v))] = None
        return ConvexShape(verts, np.array(normals), np.array(offsets), np.array(polys),
                           np.array([[verts[u], verts[v]] for u, v in edges]))

    def placed(self, pose: Pose) -> ConvexShape:
        """The same polytope with its vectors mapped by ``pose`` (element frame -> part frame)."""
        R, t = pose.rotation, pose.position_m
        normals = self.normals @ R.T
        return ConvexShape(self.vertices @ R.T + t, normals, self.offsets + normals @ t,
                           self.faces @ R.T + t, self.edges @ R.T + t)


def drogue_convex_shapes(part: Part, scale: float) -> dict[tuple[str, int], ConvexShape]:
    """The convex panels of a :func:`.geometry.drogue` at ``scale`` (canopy and coupling) as ``{(body, k): shape}``.

    Each panel is rebuilt from :func:`.geometry.convex_panel_vertices` and kept only if
    :func:`.geometry.convex_element` of it gives that element's pose and bounding volumes exactly, so a
    part built otherwise gets no shape (its panels then go to fcl) rather than a wrong one.
    """
    shapes: dict[tuple[str, int], ConvexShape] = {}
    for body in part.bodies:
        vertices = convex_panel_vertices(part.name, body.name, scale, len(body.elements))
        if vertices is None or len(vertices) != len(body.elements):
            continue
        for k, (element, verts) in enumerate(zip(body.elements, vertices, strict=True)):
            if _same_element(element, convex_element(verts, _HEX_FACES, element.pose_part_element)):
                shapes[(body.name, k)] = ConvexShape.from_faces(verts, _HEX_FACES)
    return shapes


def _same_element(e: Element, f: Element) -> bool:
    return (isinstance(e.geometry, fcl.Convex) and e.geometry.num_faces == f.geometry.num_faces
            and e.bound_centre_m == f.bound_centre_m and e.bound_radius_m == f.bound_radius_m
            and e.box_half_m == f.box_half_m and np.array_equal(e.box_pose.matrix(), f.box_pose.matrix()))


# ------------------------------------------------------------------------------------------- the batch


@dataclass(frozen=True, eq=False)
class PairOverlaps:
    """One pair of bodies along the rows: where they overlap and the deepest element pair's geometry.

    ``hit`` (m,) bool; ``depth_m`` (m,) (> 0 where hit, else 0); ``normal`` (m, 3) a -> b, ``point_a_m`` and
    ``point_b_m`` (m, 3) as in :class:`.geometry.ContactGeometry`; all in b's frame, zeros where not hit.
    """

    body_a: str
    body_b: str
    hit: Vector
    depth_m: Vector
    normal: Vector
    point_a_m: Vector
    point_b_m: Vector


def _kind(e: Element, has_shape: bool) -> int:
    if has_shape:
        return _CONVEX
    if isinstance(e.geometry, fcl.Sphere) and e.bound_centre_m == (0.0, 0.0, 0.0):
        return _SPHERE
    if isinstance(e.geometry, fcl.Cylinder):
        return _CYLINDER
    return _OTHER


class _Elements:
    """All elements of one part, flattened over its bodies, as arrays in the part frame."""

    def __init__(self, part: Part, shapes: Mapping[tuple[str, int], ConvexShape]) -> None:
        els = [(bi, body.name, k, e) for bi, body in enumerate(part.bodies) for k, e in enumerate(body.elements)]
        self.body = np.array([bi for bi, _, _, _ in els])
        poses = [e.pose_part_element for _, _, _, e in els]
        self.rot = np.array([p.rotation for p in poses])
        self.pos = np.array([p.position_m for p in poses])
        self.kind = np.array([_kind(e, (name, k) in shapes) for _, name, k, e in els])
        self.radius = np.array([float(e.geometry.radius) if self.kind[n] in (_SPHERE, _CYLINDER) else 0.0
                                for n, (_, _, _, e) in enumerate(els)])
        self.half_length = np.array([0.5 * float(e.geometry.lz) if self.kind[n] == _CYLINDER else 0.0
                                     for n, (_, _, _, e) in enumerate(els)])
        self.axis = self.rot[:, :, 2]
        self.sphere_c = np.array([p.transform_point(e.bound_centre_m) for p, (_, _, _, e) in zip(poses, els,
                                                                                                  strict=True)])
        self.sphere_r = np.array([e.bound_radius_m for _, _, _, e in els])
        boxes = [p @ e.box_pose for p, (_, _, _, e) in zip(poses, els, strict=True)]
        self.box_c = np.array([b.position_m for b in boxes])
        self.box_axes = np.array([b.rotation for b in boxes])
        self.box_half = np.array([e.box_half_m for _, _, _, e in els])
        # Polytopes in the part frame, padded to a common face, vertex and edge count (repeats are harmless).
        placed = [shapes[(name, k)].placed(e.pose_part_element) if (name, k) in shapes else None
                  for _, name, k, e in els]
        real = [s for s in placed if s is not None]
        self.convex_index = np.full(len(els), -1)
        self.normals = self.offsets = self.faces = self.edges = self.vertices = np.zeros((0, 0, 3))
        self.tables: ConvexTables | None = None  # sphere_convex's constants of the polytopes, if any
        if real:
            nf = max(len(s.normals) for s in real)
            nq = max(s.faces.shape[1] for s in real)
            ne = max(len(s.edges) for s in real)
            nv = max(len(s.vertices) for s in real)

            def pad(a: Vector, n: int) -> Vector:
                return np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])

            self.normals = np.array([pad(s.normals, nf) for s in real])
            self.offsets = np.array([pad(s.offsets, nf) for s in real])
            self.faces = np.array([pad(np.concatenate([s.faces, np.repeat(s.faces[:, -1:], nq - s.faces.shape[1],
                                                                          axis=1)], axis=1), nf) for s in real])
            self.edges = np.array([pad(s.edges, ne) for s in real])
            self.vertices = np.array([pad(s.vertices, nv) for s in real])
            self.convex_index[[n for n, s in enumerate(placed) if s is not None]] = np.arange(len(real))
            self.tables = ConvexTables.build(self.normals, self.offsets, self.faces, self.edges)


class BatchOverlaps:
    """The overlapping body pairs of part a and part b at many poses T_b_a, as :func:`.geometry.contacts_in_b`.

    Parameters
    ----------
    part_a, part_b
        The parts (a moves, vectors are in b's frame).
    convex_shapes
        Polytopes of b's convex elements, keyed ``(body name, element index)``, in the element frame.
    """

    def __init__(self, part_a: Part, part_b: Part, convex_shapes: Mapping[tuple[str, int], ConvexShape] | None = None
                 ) -> None:
        self.part_a, self.part_b = part_a, part_b
        self._a = _Elements(part_a, {})
        self._b = _Elements(part_b, convex_shapes or {})
        b = self._b
        # Culling, first along each box's thinnest axis alone (one matrix product for all rows): box-local
        # coordinates are x @ axes - box_c @ axes.
        thin = np.argmin(b.box_half, axis=1)
        cols = np.arange(len(thin))
        self._thin_axes = b.box_axes[cols, :, thin].T  # (3, nb)
        self._thin_c = np.einsum("jk,jk->j", b.box_c, b.box_axes[cols, :, thin])
        self._thin_half = b.box_half[cols, thin]
        self._slab_reach = self._thin_half[None, :] + self._a.sphere_r[:, None]  # (na, nb) slab half + sphere r
        self._sphere_c_t = np.ascontiguousarray(self._a.sphere_c.T)  # (3, na)
        self._moving = [fcl.CollisionObject(e.geometry, fcl.Transform()) for body in part_a.bodies
                        for e in body.elements]
        self._fixed = part_b.fcl_objects(Pose())
        nb = len(part_b.bodies)
        self._pairs = [(ia, ib) for ia in range(len(part_a.bodies)) for ib in range(nb)]
        self._pair_names = tuple((part_a.bodies[ia].name, part_b.bodies[ib].name) for ia, ib in self._pairs)
        # A sphere's or cylinder's bounding centre is its origin: then the culling's placed centres serve both.
        self._centres_are_origins = bool(np.array_equal(self._a.sphere_c, self._a.pos))
        self.n_fcl_calls = 0  # fcl collide calls made so far (diagnostics)

    def overlaps(self, rotation: Vector, position_m: Vector) -> tuple[PairOverlaps, ...]:
        """Every body pair (a's bodies outer, b's inner, as ``contacts_in_b``) at the m poses ``T_b_a``.

        ``rotation`` (m, 3, 3) and ``position_m`` (m, 3) are T_b_a row by row.
        """
        hit, depth, nrm, p_a, p_b = self.overlaps_stacked(rotation, position_m)
        return tuple(PairOverlaps(self.part_a.bodies[ib_a].name, self.part_b.bodies[ib_b].name, hit[p], depth[p],
                                  nrm[p], p_a[p], p_b[p]) for p, (ib_a, ib_b) in enumerate(self._pairs))

    @property
    def pair_names(self) -> tuple[tuple[str, str], ...]:
        """``(body_a, body_b)`` of each body pair, in the order of :meth:`overlaps`."""
        return self._pair_names

    def overlaps_stacked(self, rotation: Vector, position_m: Vector) -> tuple[Vector, Vector, Vector, Vector, Vector]:
        """:meth:`overlaps` as arrays with a leading body-pair axis (order of :attr:`pair_names`).

        ``hit`` (P, m) bool, ``depth_m`` (P, m), ``normal``, ``point_a_m``, ``point_b_m`` (P, m, 3): what the
        :class:`PairOverlaps` of :meth:`overlaps` hold, pair by pair (theirs are views of these).
        """
        a, b = self._a, self._b
        R, t = np.asarray(rotation, dtype=float), np.asarray(position_m, dtype=float)
        m, na = len(t), len(a.sphere_r)
        # (m, na, 3) a's bounding spheres in b; a batched matmul is several times faster than einsum here.
        sc = (R @ self._sphere_c_t).transpose(0, 2, 1) + t[:, None, :]
        flat = np.ascontiguousarray(sc.reshape(-1, 3))
        # Whole-motion pre-cull: a box around each sphere centre's path (half-diagonal `spread`) passes b's
        # slab wherever a row does (|x . axis - mid . axis| <= |x - mid|); a motion of one pseudostep
        # leaves a few of b's elements, and the rows are tested against those only. Conservative (the
        # margin covers rounding), and the survivors keep their (row, a element, b element) order.
        cols = np.zeros(0, dtype=np.intp)
        if m:
            lo, hi = sc.min(axis=0), sc.max(axis=0)
            mid, spread = 0.5 * (lo + hi), 0.5 * np.sqrt(np.einsum("ni,ni->n", hi - lo, hi - lo))
            margin = 1e-12 * (1.0 + float(np.abs(mid).max()) + float(np.abs(self._thin_c).max()))
            reach = np.abs(mid @ self._thin_axes - self._thin_c) <= self._slab_reach + (spread[:, None] + margin)
            cols = np.flatnonzero(reach.any(axis=0))
        if kernels.enabled():  # the same candidates in the same order, one compiled pass
            fa, jb = sphere_box_candidates(flat, na, a.sphere_r, self._thin_axes, self._thin_c, self._slab_reach,
                                           cols.astype(np.int64), b.box_c, b.box_axes, b.box_half)
            fk_near = np.take(flat, fa, axis=0)
        else:  # the numpy reference
            if len(cols):
                slab = flat @ self._thin_axes[:, cols]  # |x . axis - c| <= half + r, in place (few temporaries)
                slab -= self._thin_c[cols]
                np.abs(slab, out=slab)
                # Flat indices and divmod: np.nonzero of a 2-D mask is several times slower.
                fa, j_sub = np.divmod(np.flatnonzero(slab.reshape(m, na, -1) <= self._slab_reach[:, cols]), len(cols))
                jb = cols[j_sub]
            else:
                fa = jb = np.zeros(0, dtype=np.intp)
            # The bound of _gap_bounds on the survivors: sphere to box, <= 0 (compared squared). np.take gathers
            # faster than fancy indexing; the box-frame product is written out (einsum is slow on a 3-axis).
            fk = np.take(flat, fa, axis=0)
            rel = fk - np.take(b.box_c, jb, axis=0)
            ax = np.take(b.box_axes, jb, axis=0)
            local = rel[:, 0:1] * ax[:, 0] + rel[:, 1:2] * ax[:, 1] + rel[:, 2:3] * ax[:, 2]
            excess = np.abs(local, out=local)
            excess -= np.take(b.box_half, jb, axis=0)
            np.maximum(excess, 0.0, out=excess)
            near = np.einsum("kl,kl->k", excess, excess) <= np.take(np.tile(a.sphere_r, m), fa) ** 2
            fa, jb = fa[near], jb[near]
            fk_near = fk[near]
        rows, ia = np.divmod(fa, na)
        n_cand = len(rows)
        signed = np.full(n_cand, np.inf)
        normal = np.zeros((n_cand, 3))
        pa, pb = np.zeros((n_cand, 3)), np.zeros((n_cand, 3))
        fcl_pairs = np.zeros(n_cand, dtype=bool)
        ka, kb = a.kind[ia], b.kind[jb]
        # Element origins of a in b: the bounding-sphere centres already placed, when they are the origins.
        centre_a = (fk_near if self._centres_are_origins
                    else np.einsum("kij,kj->ki", R[rows], a.pos[ia]) + t[rows])
        sph = ka == _SPHERE
        for mask, fn in ((sph & (kb == _CONVEX), self._sphere_convex), (sph & (kb == _CYLINDER), self._sphere_cyl),
                         (sph & (kb == _SPHERE), self._sphere_sphere)):
            if mask.any():
                sel = np.flatnonzero(mask)
                signed[sel], normal[sel], pa[sel], pb[sel] = fn(centre_a[sel], a.radius[ia[sel]], jb[sel])
        rest = np.flatnonzero(~(sph & ((kb == _CONVEX) | (kb == _CYLINDER) | (kb == _SPHERE))))
        if len(rest):
            keep = np.ones(len(rest), dtype=bool)
            conv = (ka[rest] == _CYLINDER) & (kb[rest] == _CONVEX)
            if conv.any():
                r_sel = rest[conv]
                ci = b.convex_index[jb[r_sel]]
                axis = np.einsum("kij,kj->ki", R[rows[r_sel]], a.axis[ia[r_sel]])
                if kernels.enabled():
                    apart = cylinder_convex_apart(np.ascontiguousarray(centre_a[r_sel]), np.ascontiguousarray(axis),
                                                  a.radius[ia[r_sel]], a.half_length[ia[r_sel]], ci.astype(np.int64),
                                                  b.normals, b.offsets, b.vertices)
                else:
                    apart = cylinder_apart(centre_a[r_sel], axis, a.radius[ia[r_sel]], a.half_length[ia[r_sel]],
                                           b.normals[ci], b.offsets[ci], b.vertices[ci])
                keep[conv] = ~apart
            ball = (ka[rest] == _CYLINDER) & (kb[rest] == _SPHERE)  # a shaft past a latch roller
            if ball.any():
                r_sel = rest[ball]
                axis = np.einsum("kij,kj->ki", R[rows[r_sel]], a.axis[ia[r_sel]])
                # Closed form (fcl's answer to ~1e-12 in depth, its GJK witnesses less exactly): no fcl call.
                signed[r_sel], normal[r_sel], pa[r_sel], pb[r_sel] = cylinder_sphere(
                    centre_a[r_sel], axis, a.radius[ia[r_sel]], a.half_length[ia[r_sel]], b.pos[jb[r_sel]],
                    b.radius[jb[r_sel]])
                keep[ball] = False
            for k in rest[keep].tolist():
                found = self._fcl_depth(R[rows[k]], t[rows[k]], int(ia[k]), int(jb[k]))
                if found is not None:
                    signed[k], normal[k] = -found[0], found[1]
                    pa[k] = found[2]  # fcl's contact position until the witnesses are found
                    fcl_pairs[k] = True
        # Deepest overlapping element pair per (row, body pair); the first candidate wins a tie, as in _body_pair.
        n_b_bodies = len(self.part_b.bodies)
        pair = a.body[ia] * n_b_bodies + b.body[jb]
        over = np.flatnonzero(signed < 0.0)
        order = over[np.lexsort((over, signed[over], pair[over], rows[over]))]
        key = rows[order] * len(self._pairs) + pair[order]
        first = order[np.r_[True, key[1:] != key[:-1]]] if len(order) else order
        for k in first[fcl_pairs[first]].tolist():  # each winner's own, so their order does not matter
            normal[k], pa[k], pb[k] = self._fcl_witnesses(R[rows[k]], t[rows[k]], int(ia[k]), int(jb[k]),
                                                          float(-signed[k]), normal[k], pa[k])
        n_p = len(self._pairs)
        hit = np.zeros((n_p, m), dtype=bool)
        depth, nrm = np.zeros((n_p, m)), np.zeros((n_p, m, 3))
        p_a, p_b = np.zeros((n_p, m, 3)), np.zeros((n_p, m, 3))
        at = (pair[first], rows[first])  # one winner per (pair, row), so plain assignment
        hit[at], depth[at], nrm[at], p_a[at], p_b[at] = True, -signed[first], normal[first], pa[first], pb[first]
        return hit, depth, nrm, p_a, p_b

    def _sphere_convex(self, c: Vector, r: Vector, jb: NDArray[np.intp]) -> tuple[Vector, Vector, Vector, Vector]:
        b = self._b
        assert b.tables is not None  # jb are convex elements, so there are polytopes
        if kernels.enabled():
            t = b.tables
            n_p, n_f = t.normals.shape[:2]
            return sphere_convex_kernel(np.ascontiguousarray(c), np.ascontiguousarray(r),
                                        b.convex_index[jb].astype(np.int64), t.normals, t.offsets,
                                        t.faces_flat.reshape(n_p, n_f, *t.faces_flat.shape[1:]),
                                        t.out_dir_flat.reshape(n_p, n_f, *t.out_dir_flat.shape[1:]),
                                        t.out_lim, t.p0, t.d, t.dd, True)
        return sphere_convex_at(c, r, b.tables, b.convex_index[jb], overlaps_only=True)

    def _sphere_sphere(self, c: Vector, r: Vector, jb: NDArray[np.intp]) -> tuple[Vector, Vector, Vector, Vector]:
        b = self._b
        return sphere_sphere(c, r, b.pos[jb], b.radius[jb])

    def _sphere_cyl(self, c: Vector, r: Vector, jb: NDArray[np.intp]) -> tuple[Vector, Vector, Vector, Vector]:
        b = self._b
        return sphere_cylinder(c, r, b.pos[jb], b.axis[jb], b.radius[jb], b.half_length[jb])

    def _place(self, R: Vector, t: Vector, i: int) -> object:
        obj = self._moving[i]
        obj.setTransform(fcl.Transform(R @ self._a.rot[i], R @ self._a.pos[i] + t))
        return obj

    def _fcl_depth(self, R: Vector, t: Vector, i: int, j: int) -> tuple[float, Vector, Vector] | None:
        self.n_fcl_calls += 1
        return _deepest_overlap(self._place(R, t, i), self._fixed[j])

    def _fcl_witnesses(self, R: Vector, t: Vector, i: int, j: int, depth: float, normal: Vector, pos: Vector
                       ) -> tuple[Vector, Vector, Vector]:
        """Normal and witness points of an fcl overlap, exactly as :func:`.geometry._body_pair` forms them."""
        normal = _unit(normal, _Z)
        pull = _WITNESS_PULL_REL * float(self._a.sphere_r[i] + np.linalg.norm(self._b.box_half[j]))
        witnesses = _overlap_witnesses(self._place(R, t, i), self._fixed[j], depth, normal, pull)
        if witnesses is None:
            witnesses = (pos + 0.5 * depth * normal, pos - 0.5 * depth * normal)
        return normal, witnesses[0], witnesses[1]
