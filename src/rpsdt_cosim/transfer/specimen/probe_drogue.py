"""Stiff elastic contact of the scaled probe nozzle with the scaled drogue, with stick/slip friction.

Per pair of touching bodies (nozzle on canopy, nozzle on coupling) the geometry of
:mod:`.geometry` gives the penetration ``p`` and the normal ``n`` (from the probe into the drogue).

* Normal force on the drogue: ``F_n = k_n p`` along ``n`` (linear: the drogue's structure and the
  nozzle are steel and aluminium; the compliance is the specimens' and their mounts').
* Latch rollers (bodies ``latch1`` ..): ``F = k_latch p`` along ``n``, no friction (they roll). ``k_latch``
  follows from ``latch_force_n``, the largest axial force the rollers put on a nozzle pushed in along the
  axis (:func:`.geometry.coupling.latch_peak_force_per_stiffness`): the latching force. ``latched`` is true
  while the nozzle ball's centre is past the rollers' plane inside the bore, where they hold it on the seat.
* Tangential force (canopy, coupling, seat): an elastic spring ``k_t`` between a material point of the nozzle
  and an anchor point carried in the drogue frame, both set where the bodies first touch. While ``|k_t u_t| <=
  mu F_n`` (``u_t`` the spring's tangential stretch) the contact sticks; beyond, it slips at ``mu F_n`` and
  the anchors are carried along so that the spring stays on the friction cone. The anchor history is what
  makes the friction path-dependent, and a probe pushing along the drogue axis on the inclined canopy slips
  toward the centre whenever the cone's half-angle ``a`` satisfies ``tan a < 1 / mu``.

Default lab-scale values (1/5): ``k_n`` = 1e5 N/m (0.3 mm of penetration gives 30 N, which the x300
force scale makes 9 kN at full scale), ``k_t`` = 0.8 ``k_n`` (the Mindlin ratio for Poisson's ratio 0.3),
``mu`` = 0.3 (steel nozzle on the coated canopy and coupling), ``latch_force_n`` = 4 N (1.2 kN at full
scale with the x300 force scale: an assumption, see docs/aar.md).

The law is rate- and time-independent; ``lab_dt_s`` only accumulates the lab time in contact, so callers
can advance every specimen alike. Frames: the drogue frame is :func:`.geometry.drogue`'s (x forward, z
down, origin in the coupling's aft face); the returned wrench is the one the probe exerts *on the
drogue*, in the drogue frame, about its origin (the F/T sensor between drogue and flange sees its
reaction, plus the drogue's weight).

:meth:`ProbeDrogueContact.evaluate_path` loads a whole motion at once (the emulator's fast path): the
geometry of every row from :mod:`rpsdt_cosim.geometry.batch` (closed forms for the tip sphere on the panels and the
coupling, fcl for the shaft), then the friction recursion of :meth:`ProbeDrogueContact.wrench_on_drogue`
row by row. The per-call path uses the same geometry for its one row, so both give the same answer;
fcl's own EPA answer on the panels (:meth:`ProbeDrogueContact.fcl_contacts`) differs from it by up to
~1e-6 m in depth and ~3e-4 m in the witness points.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.errors import TransferError
from rpsdt_cosim.geometry.batch import BatchOverlaps, drogue_convex_shapes
from rpsdt_cosim.geometry.coupling import BORE_DIAMETER_M, LATCH_X_M, latch_peak_force_per_stiffness
from rpsdt_cosim.geometry.parts import (
    NOZZLE_TIP_DIAMETER_M,
    ContactGeometry,
    Part,
    contacts_in_b,
    drogue,
    probe_nozzle,
)
from rpsdt_cosim.kernels.friction import stick_slip
from rpsdt_cosim.scenario.specimen_tables import ProbeDrogueParams as ProbeDrogueParams  # [transfer.specimen.params]
from rpsdt_cosim.spatial import Pose, PoseBatch, Vector, Wrench

Point = tuple[float, float, float]
_Anchor = tuple[float, float, float, float, float, float]  # drogue point, probe point: one flat tuple


def latch_stiffness_n_per_m(params: ProbeDrogueParams) -> float:
    """Radial stiffness of each latch roller that gives ``params.latch_force_n`` (N/m)."""
    return params.latch_force_n / latch_peak_force_per_stiffness(params.scale, NOZZLE_TIP_DIAMETER_M)


@dataclass(frozen=True)
class FrictionAnchor:
    """The sticking spring of one touching body pair: its two ends, set where the bodies first touched.

    ``drogue_point_m`` is in the drogue frame, ``probe_point_m`` in the probe frame (m).
    """

    body_pair: tuple[str, str]
    drogue_point_m: Point
    probe_point_m: Point


@dataclass(frozen=True)
class ProbeDrogueState:
    """The contact's memory: one friction anchor per touching body pair, the lab time in contact, and
    whether the nozzle is latched (after the last pose)."""

    anchors: tuple[FrictionAnchor, ...] = ()
    contact_lab_time_s: float = 0.0
    latched: bool = False

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values, for checkpoints (``asdict``'s layout, built directly: it deep-copies, and
        the emulator saves this memory before every motion)."""
        return {"anchors": tuple({"body_pair": a.body_pair, "drogue_point_m": a.drogue_point_m,
                                  "probe_point_m": a.probe_point_m} for a in self.anchors),
                "contact_lab_time_s": self.contact_lab_time_s, "latched": self.latched}

    @staticmethod
    def from_dict(data: dict[str, Any]) -> ProbeDrogueState:
        """The state :meth:`to_dict` wrote."""
        anchors = tuple(FrictionAnchor(tuple(a["body_pair"]), tuple(a["drogue_point_m"]),
                                       tuple(a["probe_point_m"])) for a in data["anchors"])
        return ProbeDrogueState(anchors, float(data["contact_lab_time_s"]), bool(data.get("latched", False)))


@dataclass(frozen=True, eq=False)
class ContactResult:
    """What the probe does to the drogue at one pose pair.

    Attributes
    ----------
    wrench_drogue
        Wrench on the drogue, in the drogue frame about its origin (N, N m); zero out of contact.
    penetration_m
        Deepest penetration over the touching body pairs (m, 0 out of contact).
    normal_drogue
        Unit normal of the deepest contact (probe -> drogue, drogue frame), zeros out of contact.
    sticking
        True if in contact and every contact sticks; False out of contact or if any slips.
    contacts
        The contact geometry of every touching body pair (drogue frame).
    latched
        The nozzle is held by the latch rollers (its ball's centre past their plane, inside the bore).
    """

    wrench_drogue: Wrench
    penetration_m: float
    normal_drogue: Vector
    sticking: bool
    contacts: tuple[ContactGeometry, ...] = field(default=())
    latched: bool = False

    @property
    def in_contact(self) -> bool:
        return bool(self.contacts)


def _is_roller(body_pair: tuple[str, str]) -> bool:
    """The drogue body of the pair is a latch roller (``latch1`` ..)."""
    return body_pair[1].startswith("latch")


def _pt(v: Vector) -> Point:
    return (float(v[0]), float(v[1]), float(v[2]))


class ProbeDrogueContact:
    """The probe-drogue specimen pair with its friction memory.

    Parameters
    ----------
    params
        Stiffnesses, friction coefficient and the scale of the default specimens.
    probe, drogue_part
        The parts; default :func:`.geometry.probe_nozzle` and :func:`.geometry.drogue` at ``params.scale``.
    """

    def __init__(self, params: ProbeDrogueParams | None = None, probe: Part | None = None,
                 drogue_part: Part | None = None) -> None:
        self.params = params if params is not None else ProbeDrogueParams()
        self.probe = probe if probe is not None else probe_nozzle(scale=self.params.scale)
        self.drogue = drogue_part if drogue_part is not None else drogue(scale=self.params.scale)
        self._state = ProbeDrogueState()
        self._batch: BatchOverlaps | None = None  # built on the first evaluate_path

    def wrench_on_drogue(self, pose_lab_probe: Pose, pose_lab_drogue: Pose, lab_dt_s: float = 0.0
                         ) -> ContactResult:
        """Advance the contact to the given poses and return the wrench on the drogue.

        Parameters
        ----------
        pose_lab_probe, pose_lab_drogue
            Lab poses of the probe and drogue reference frames (T_lab_probe, T_lab_drogue).
        lab_dt_s
            Lab time (s) since the previous call (recorded only; the contact is time-independent).
        """
        self._state, result = self._evaluate(pose_lab_probe, pose_lab_drogue, lab_dt_s)
        return result

    def peek(self, pose_lab_probe: Pose, pose_lab_drogue: Pose) -> ContactResult:
        """The result :meth:`wrench_on_drogue` would give, without changing the friction memory."""
        return self._evaluate(pose_lab_probe, pose_lab_drogue, 0.0)[1]

    def state(self) -> ProbeDrogueState:
        """The friction memory (immutable; give it back to :meth:`restore`)."""
        return self._state

    def restore(self, state: ProbeDrogueState | dict[str, Any]) -> None:
        """Continue from ``state`` (or its :meth:`ProbeDrogueState.to_dict`)."""
        self._state = ProbeDrogueState.from_dict(state) if isinstance(state, dict) else state

    def _evaluate(self, pose_lab_probe: Pose, pose_lab_drogue: Pose, lab_dt_s: float
                  ) -> tuple[ProbeDrogueState, ContactResult]:
        if not (lab_dt_s >= 0.0 and math.isfinite(lab_dt_s)):
            raise TransferError(f"probe-drogue contact needs lab_dt_s >= 0, got {lab_dt_s}")
        pose_d_p = pose_lab_drogue.inverse() @ pose_lab_probe
        found = [c for c in self._contacts(pose_d_p) if c.in_contact]
        latched = self._latched(pose_d_p.rotation, pose_d_p.position_m)
        if not found:
            return ProbeDrogueState((), self._state.contact_lab_time_s, latched), ContactResult(
                Wrench.zero(), 0.0, np.zeros(3), False, (), latched)
        old = {a.body_pair: a for a in self._state.anchors}
        pose_p_d = pose_d_p.inverse()
        force, torque = np.zeros(3), np.zeros(3)
        anchors, sticking = [], True
        for c in found:
            f_drogue, anchor, sticks = self._one_contact(c, old.get((c.body_a, c.body_b)), pose_d_p, pose_p_d)
            force += f_drogue
            torque += np.cross(c.contact_point_m, f_drogue)
            anchors.append(anchor)
            sticking = sticking and sticks
        deepest = max(found, key=lambda c: c.penetration_m)
        state = ProbeDrogueState(tuple(anchors), self._state.contact_lab_time_s + lab_dt_s, latched)
        return state, ContactResult(Wrench(force, torque), deepest.penetration_m, deepest.normal.copy(),
                                    sticking, tuple(found), latched)

    def _latched(self, rotation: Vector, position_m: Vector) -> bool:
        """The nozzle ball's centre is past the latch rollers' plane and inside the bore (drogue frame)."""
        scale = self.params.scale
        centre = position_m - 0.5 * NOZZLE_TIP_DIAMETER_M * scale * rotation[:, 0]
        return bool(centre[0] > LATCH_X_M * scale and math.hypot(centre[1], centre[2]) < 0.5 * BORE_DIAMETER_M * scale)

    def _contacts(self, pose_d_p: Pose) -> tuple[ContactGeometry, ...]:
        """The overlapping body pairs at T_drogue_probe (drogue frame), as :meth:`evaluate_path` finds them.

        The closed forms of :mod:`rpsdt_cosim.geometry.batch` (fcl where they have none) for this one row, so that the
        per-call and the path answers are the same: fcl's own EPA depth on the canopy panels is off by up to
        ~1e-6 m (22 N at full scale in the AAR scenario), its witness points by ~3e-4 m sideways.
        """
        found = self.batch_geometry().overlaps(pose_d_p.rotation[None], pose_d_p.position_m[None])
        return tuple(ContactGeometry(p.body_a, p.body_b, -float(p.depth_m[0]), p.normal[0].copy(),
                                     p.point_a_m[0].copy(), p.point_b_m[0].copy()) for p in found if p.hit[0])

    def fcl_contacts(self, pose_d_p: Pose) -> tuple[ContactGeometry, ...]:
        """The touching body pairs at T_drogue_probe by fcl alone (:func:`.geometry.contacts_in_b`)."""
        return contacts_in_b(self.probe, pose_d_p, self.drogue)

    def batch_geometry(self) -> BatchOverlaps:
        """The vectorised overlap geometry of :meth:`evaluate_path` (closed forms where it has them)."""
        if self._batch is None:
            self._batch = BatchOverlaps(self.probe, self.drogue, drogue_convex_shapes(self.drogue, self.params.scale))
        return self._batch

    def pair_law(self) -> tuple[Vector, Vector]:
        """Normal stiffness (N/m) and friction coefficient of each body pair of :meth:`batch_geometry`: the
        latch rollers' own stiffness and no friction (they roll)."""
        p = self.params
        roller = np.array([_is_roller(name) for name in self.batch_geometry().pair_names])
        return (np.where(roller, latch_stiffness_n_per_m(p), p.normal_stiffness_n_per_m),
                np.where(roller, 0.0, p.friction_coefficient))

    def evaluate_path(self, poses_lab_probe: PoseBatch, poses_lab_drogue: PoseBatch, lab_dt_s: float,
                      advance: bool = True) -> tuple[Vector, Vector]:
        """:meth:`wrench_on_drogue` at every row in turn (or :meth:`peek` at each if not ``advance``).

        Returns the wrenches on the drogue (m, 6) ``[f, torque about the drogue origin]`` in the drogue frame
        and the penetrations (m,). The geometry of all rows comes from :meth:`batch_geometry` at once; the
        stick/slip recursion is sequential by nature and runs in plain floats over the rows in contact,
        step for step as :meth:`_one_contact` (a row out of contact drops every anchor). With ``advance`` the
        memory ends as m calls of :meth:`wrench_on_drogue` leave it; without, it is untouched.
        """
        if not (lab_dt_s >= 0.0 and math.isfinite(lab_dt_s)):
            raise TransferError(f"probe-drogue contact needs lab_dt_s >= 0, got {lab_dt_s}")
        m = len(poses_lab_probe)
        wrench, penetration = np.zeros((m, 6)), np.zeros(m)
        if m == 0:
            return wrench, penetration
        # T_drogue_probe row by row: R_d^T R_p and R_d^T (p_p - p_d).
        Rd, Rp = poses_lab_drogue.rotation, poses_lab_probe.rotation
        dp = poses_lab_probe.position_m - poses_lab_drogue.position_m
        if poses_lab_drogue.constant:
            R = np.einsum("ji,mjk->mik", Rd[0], Rp)
            t = dp @ Rd[0]
        else:
            R = np.einsum("mji,mjk->mik", Rd, Rp)
            t = np.einsum("mji,mj->mi", Rd, dp)
        batch = self.batch_geometry()
        hit, depth_all, normal_all, point_a_all, point_b_all = batch.overlaps_stacked(R, t)  # (n_pairs, m, ...)
        # The contacts in order (row, then body pair as _evaluate lists them), with all they need that does
        # not depend on the friction memory: T_drogue_probe, normal, contact point (drogue and probe frame).
        # (m, n_pairs) -> row-major order; flat indices and divmod, as np.nonzero of a 2-D mask is slow.
        n_pairs = len(hit)
        row, which = np.divmod(np.flatnonzero(hit.T), n_pairs)
        start: dict[tuple[str, str], _Anchor] = {a.body_pair: (*a.drogue_point_m, *a.probe_point_m)
                                                 for a in self._state.anchors}
        contact_time = self._state.contact_lab_time_s
        final: dict[tuple[str, str], _Anchor] = {}
        if len(row):
            at = which * m + row  # (pair, row) as a flat index: np.take gathers faster than fancy indexing
            depth = np.take(depth_all.reshape(-1), at)
            normal = np.take(normal_all.reshape(-1, 3), at, axis=0)
            point = 0.5 * (np.take(point_a_all.reshape(-1, 3), at, axis=0)
                           + np.take(point_b_all.reshape(-1, 3), at, axis=0))
            Rc, tc = np.take(R, row, axis=0), np.take(t, row, axis=0)
            # T_probe_drogue applied to the point, as Pose.inverse and transform_point form it: R^T c - R^T t.
            point_p = np.einsum("kji,kj->ki", Rc, point) - np.einsum("kji,kj->ki", Rc, tc)
            p = self.params
            k_t = p.tangential_stiffness_n_per_m
            pair_names = batch.pair_names
            k_pair, mu_pair = self.pair_law()
            f_n = np.take(k_pair, which) * depth
            limit = np.take(mu_pair, which) * f_n
            if kernels.enabled():  # the same recursion, compiled, with the anchors in arrays by pair
                friction_rows, final = self._stick_slip(row, which, Rc, tc, normal, point, point_p, limit, k_t,
                                                        start, advance, m)
            else:  # the reference
                data = np.hstack((row[:, None], Rc.reshape(-1, 9), tc, normal, point, point_p,
                                  limit[:, None])).tolist()
                names = [pair_names[w] for w in which.tolist()]  # each contact's body pair, looked up once
                anchors: dict[tuple[str, str], _Anchor] = start
                new = start
                friction: list[tuple[float, float, float]] = []
                current = -1.0
                for (k, r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz, nx, ny, nz, cx, cy, cz,
                     qx, qy, qz, lim), name in zip(data, names, strict=True):
                    if k != current:  # a new row: the previous row's anchors, unless one out of contact came between
                        anchors = start if not advance else new if k == current + 1.0 else {}
                        new, current = {}, k
                    anchor = anchors.get(name)
                    if anchor is None:  # first touch: the spring starts unstretched
                        anchor = (cx, cy, cz, qx, qy, qz)
                    ax, ay, az, px, py, pz = anchor
                    # Stretch of the spring: the nozzle's material point now, relative to its drogue anchor.
                    sx = r00 * px + r01 * py + r02 * pz + tx - ax
                    sy = r10 * px + r11 * py + r12 * pz + ty - ay
                    sz = r20 * px + r21 * py + r22 * pz + tz - az
                    sn = sx * nx + sy * ny + sz * nz
                    gx, gy, gz = -k_t * (sx - sn * nx), -k_t * (sy - sn * ny), -k_t * (sz - sn * nz)
                    magnitude = math.sqrt(gx * gx + gy * gy + gz * gz)
                    if not magnitude <= lim:  # slip: re-anchor with the spring on the friction cone
                        s = lim / magnitude
                        gx, gy, gz = gx * s, gy * s, gz * s
                        anchor = (cx + gx / k_t, cy + gy / k_t, cz + gz / k_t, qx, qy, qz)
                    new[name] = anchor
                    friction.append((gx, gy, gz))
                friction_rows = np.array(friction)
                final = new if current == m - 1 else {}
            # Forces and moments of all contacts at once, summed per row in the contacts' order.
            f = f_n[:, None] * normal - friction_rows
            # point x f written out (np.cross's own formula, without its axis handling overhead).
            (px_, py_, pz_), (fx_, fy_, fz_) = point.T, f.T
            torque = np.column_stack((py_ * fz_ - pz_ * fy_, pz_ * fx_ - px_ * fz_, px_ * fy_ - py_ * fx_))
            np.add.at(wrench, row, np.hstack((f, torque)))
            np.maximum.at(penetration, row, depth)
            n_rows = 1 + int(np.count_nonzero(row[1:] != row[:-1]))  # rows in contact (row is sorted)
            for _ in range(n_rows):  # summed as the calls one by one would
                contact_time += lab_dt_s
        if advance:
            self._state = ProbeDrogueState(tuple(FrictionAnchor(name, (a[0], a[1], a[2]), (a[3], a[4], a[5]))
                                                 for name, a in final.items()), contact_time,
                                           self._latched(R[-1], t[-1]))
        return wrench, penetration

    def anchor_arrays(self, anchors: Iterable[tuple[tuple[str, str], Sequence[float]]]) -> tuple[Vector, Vector]:
        """Friction anchors given by body pair, as the kernels take them in the pairs' order: (P, 6) drogue
        point and probe point, (P,) whether the pair has one."""
        index = {name: i for i, name in enumerate(self.batch_geometry().pair_names)}
        out, valid = np.zeros((len(index), 6)), np.zeros(len(index), dtype=bool)
        for name, six in anchors:
            out[index[name]], valid[index[name]] = six, True
        return out, valid

    def _stick_slip(self, row: Vector, which: Vector, Rc: Vector, tc: Vector, normal: Vector, point: Vector,
                    point_p: Vector, limit: Vector, k_t: float, start: dict[tuple[str, str], _Anchor], advance: bool,
                    m: int) -> tuple[Vector, dict[tuple[str, str], _Anchor]]:
        """The reference's stick/slip loop as :func:`rpsdt_cosim.kernels.friction.stick_slip`: the friction
        rows (n, 3) and the anchors after the motion (empty unless its last row is in contact)."""
        names = self.batch_geometry().pair_names
        anchors, valid = self.anchor_arrays(start.items())
        friction, new, new_valid, last = stick_slip(
            row.astype(np.int64), which.astype(np.int64), np.ascontiguousarray(Rc.reshape(-1, 9)),
            np.ascontiguousarray(tc), np.ascontiguousarray(normal), np.ascontiguousarray(point),
            np.ascontiguousarray(point_p), np.ascontiguousarray(limit), float(k_t), anchors, valid, bool(advance))
        if last != m - 1:
            return friction, {}
        rows = new.tolist()
        return friction, {names[i]: tuple(rows[i]) for i in np.flatnonzero(new_valid).tolist()}

    def _one_contact(self, c: ContactGeometry, anchor: FrictionAnchor | None, pose_d_p: Pose,
                     pose_p_d: Pose) -> tuple[Vector, FrictionAnchor, bool]:
        """Force on the drogue (drogue frame) of one touching pair, its new anchor, and whether it sticks."""
        p = self.params
        n, point = c.normal, c.contact_point_m
        roller = _is_roller((c.body_a, c.body_b))
        f_n = (latch_stiffness_n_per_m(p) if roller else p.normal_stiffness_n_per_m) * c.penetration_m
        if anchor is None:  # first touch: the spring starts unstretched
            anchor = FrictionAnchor((c.body_a, c.body_b), _pt(point), _pt(pose_p_d.transform_point(point)))
        # Stretch of the spring: where the nozzle's material point is now, relative to its drogue anchor.
        stretch = pose_d_p.transform_point(anchor.probe_point_m) - np.asarray(anchor.drogue_point_m)
        stretch_t = stretch - float(np.dot(stretch, n)) * n
        f_t_probe = -p.tangential_stiffness_n_per_m * stretch_t  # friction on the probe opposes its slip
        limit = 0.0 if roller else p.friction_coefficient * f_n
        magnitude = float(np.linalg.norm(f_t_probe))
        sticks = magnitude <= limit
        if not sticks:
            f_t_probe *= limit / magnitude
            # Slip: re-anchor at the current contact point, the spring stretched to the friction limit.
            anchor = FrictionAnchor(anchor.body_pair,
                                    _pt(point + f_t_probe / p.tangential_stiffness_n_per_m),
                                    _pt(pose_p_d.transform_point(point)))
        return f_n * n - f_t_probe, anchor, sticks
