"""The AAR's deflected motion in one compiled call (:mod:`rpsdt_cosim.kernels.deflected_probe`).

Where it applies -- two robots, one carrying the probe (A) and one the drogue (B), the probe-drogue
specimen, the kernels on, the specimen's memory advanced -- :func:`deflected_probe_path` gives the poses
and contact path of the pass solver of ``transfer.emulated_monitors`` (its reference), solved row by
row: the exact fixed point of "each cycle deflected by the wrench of the cycle before", where the passes
stop within 1e-9 N of it. A row whose geometry needs fcl (a shaft not proven apart from a polytope) ends
the call with None, every memory as it was, and the passes run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry.batch import BatchOverlaps
from rpsdt_cosim.kernels.deflected_probe import probe_drogue_rows
from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer.imperfections.fused_ball import robot_arrays
from rpsdt_cosim.transfer.imperfections.lab_model import LabImperfections, _Robot
from rpsdt_cosim.transfer.specimen.lab_specimen import ContactPath
from rpsdt_cosim.transfer.specimen.laws import ProbeDrogueSpecimen
from rpsdt_cosim.transfer.specimen.probe_drogue import (
    FrictionAnchor,
    ProbeDrogueContact,
    ProbeDrogueState,
)

Vector = np.ndarray
Arrays = tuple[Vector, ...]


def _carriers(imp: LabImperfections) -> tuple[_Robot, _Robot] | None:
    by = {r.station.carries: r for r in imp.robots}
    if len(imp.robots) != 2 or set(by) != {"a", "b"}:
        return None
    return by["a"], by["b"]


def applies(imp: LabImperfections, specimen: object) -> bool:
    """Whether :func:`deflected_probe_path` can solve this lab's motions."""
    if not kernels.enabled() or not isinstance(specimen, ProbeDrogueSpecimen):
        return False
    robots = _carriers(imp)
    return robots is not None and all(r.true_model._chain_arrays is not None for r in robots)


def _hull(centres: Vector, radii: Vector) -> Vector:
    """A sphere around all of a's bounding spheres (centre (3), radius, margin): the kernel's pre-cull."""
    lo, hi = (centres - radii[:, None]).min(axis=0), (centres + radii[:, None]).max(axis=0)
    mid = 0.5 * (lo + hi)
    radius = float(np.max(np.linalg.norm(centres - mid, axis=1) + radii))
    return np.array([*mid, radius, 1e-9])


def _geometry(batch: BatchOverlaps) -> tuple[Arrays, Arrays, Arrays]:
    """The element arrays of ``batch`` in the kernel's order (see :func:`probe_drogue_rows`)."""
    a, b = batch._a, batch._b
    c = np.ascontiguousarray
    ga = (c(a.kind, dtype=np.int64), c(a.body, dtype=np.int64), c(a.sphere_c), c(a.pos), c(a.axis), c(a.radius),
          c(a.half_length), c(a.sphere_r), _hull(a.sphere_c, a.sphere_r))
    gb = (c(b.kind, dtype=np.int64), c(b.body, dtype=np.int64), c(b.convex_index, dtype=np.int64),
          c(batch._thin_axes), c(batch._thin_c), c(batch._slab_reach), c(b.box_c), c(b.box_axes), c(b.box_half),
          c(b.pos), c(b.axis), c(b.radius), c(b.half_length), c(batch._thin_half),
          (a.sphere_r[:, None] + np.linalg.norm(b.box_half, axis=1)[None, :] + 1e-9) ** 2)
    t = b.tables
    if t is None:  # no polytopes: empty tables of the right rank (no element points at them)
        z3, z2 = np.zeros((0, 1, 3)), np.zeros((0, 1))
        tab: Arrays = (z3, z2, np.zeros((0, 1, 1, 3)), np.zeros((0, 1, 1, 3)), np.zeros((0, 1, 1)), z3, z3, z2, z3)
    else:
        n_p, n_f = t.normals.shape[:2]
        tab = (c(t.normals), c(t.offsets), c(t.faces_flat.reshape(n_p, n_f, *t.faces_flat.shape[1:])),
               c(t.out_dir_flat.reshape(n_p, n_f, *t.out_dir_flat.shape[1:])), c(t.out_lim), c(t.p0), c(t.d),
               c(t.dd), c(b.vertices))
    return ga, gb, tab


def _law(contact: ProbeDrogueContact) -> Vector:
    """(P, 2) per body pair: normal stiffness and friction coefficient, as ``evaluate_path`` uses them."""
    return np.column_stack(contact.pair_law())


def _constants(imp: LabImperfections, contact: ProbeDrogueContact) -> tuple[Any, ...]:
    """Everything the kernel takes that no motion changes, built once a lab (and specimen)."""
    cached = imp.fused_probe_cache
    if cached is not None and cached[0] is contact:
        return cached[1]
    robots = _carriers(imp)
    assert robots is not None
    batch = contact.batch_geometry()
    consts = (robot_arrays(robots[0], None), robot_arrays(robots[1], None), *_geometry(batch),
              len(batch.part_b.bodies), _law(contact))
    imp.fused_probe_cache = (contact, consts)
    return consts


def _anchors(contact: ProbeDrogueContact) -> tuple[Vector, Vector]:
    """The friction memory as arrays by body pair: (P, 6) drogue point, probe point; (P,) set or not."""
    return contact.anchor_arrays((a.body_pair, (*a.drogue_point_m, *a.probe_point_m))
                                 for a in contact.state().anchors)


def _new_state(contact: ProbeDrogueContact, anchors: Vector, valid: Vector, n_contact: int, lab_dt_s: float,
               R_last: Vector, t_last: Vector) -> ProbeDrogueState:
    """The memory after the motion, as ``evaluate_path`` leaves it (anchors in the pairs' order)."""
    names = contact.batch_geometry().pair_names
    rows = anchors.tolist()
    kept = tuple(FrictionAnchor(names[i], (rows[i][0], rows[i][1], rows[i][2]), (rows[i][3], rows[i][4], rows[i][5]))
                 for i in np.flatnonzero(valid).tolist())
    time = contact.state().contact_lab_time_s
    for _ in range(n_contact):  # summed as the calls one by one would
        time += lab_dt_s
    return ProbeDrogueState(kept, time, contact._latched(R_last, t_last))


def deflected_probe_path(imp: LabImperfections, specimen: ProbeDrogueSpecimen, q_rows: Vector, w0: Vector,
                         rel_a_b: Pose, lab_dt_s: float) -> tuple[PoseBatch, PoseBatch, ContactPath] | None:
    """Poses of probe and drogue and the contact path along motor rows ``q_rows`` (m, N), each row deflected
    by the wrench of the row before (``w0`` before the first; ``rel_a_b`` the motion's target T_A_B), the
    backlash and the friction memory advanced; None (every memory as it was) where a row needs fcl."""
    contact = specimen.contact
    if not (lab_dt_s >= 0.0 and math.isfinite(lab_dt_s)):
        return None  # the reference raises the error that names it
    robots = _carriers(imp)
    assert robots is not None
    rob_a, rob_b, ga, gb, tab, n_b_bodies, law = _constants(imp, contact)
    links = [r.backlash.state() if r.backlash is not None else None for r in robots]
    q = []
    for r in robots:
        qr = np.ascontiguousarray(q_rows[:, r.station.joints], dtype=float)
        q.append(np.ascontiguousarray(r.backlash.apply(qr, True)) if r.backlash is not None else qr)
    anchors, valid = _anchors(contact)
    per_motion = [(np.ascontiguousarray(r.jacobian), np.ascontiguousarray(r.R_base_tcp)) for r in robots]
    Ra, pa, Rb, pb, Rdp, tdp, wrench, pen, anchors, valid, n_contact, done = probe_drogue_rows(
        q[0], q[1], np.asarray(w0, dtype=float), (*per_motion[0], *rob_a), (*per_motion[1], *rob_b),
        np.ascontiguousarray(rel_a_b.rotation), np.ascontiguousarray(rel_a_b.position_m), ga, gb, tab,
        n_b_bodies, law, float(contact.params.tangential_stiffness_n_per_m), anchors, valid)
    m = q_rows.shape[0]
    if done < m:
        for r, link in zip(robots, links, strict=True):
            if r.backlash is not None and link is not None:
                r.backlash.restore(link)
        return None
    if m:
        contact.restore(_new_state(contact, anchors, valid, n_contact, lab_dt_s, Rdp[-1], tdp[-1]))
    return PoseBatch(Ra, pa), PoseBatch(Rb, pb), ContactPath(wrench, pen)

