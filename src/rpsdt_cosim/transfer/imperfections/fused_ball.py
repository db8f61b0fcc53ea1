"""The drop test's deflected motion in one compiled call (:mod:`rpsdt_cosim.kernels.deflected_ball`).

Where it applies -- one robot carrying the plate (B) over a tennis ball (A) that stands still, the two
collision shapes boxes, the kernels on, the specimen's memory advanced -- :func:`deflected_ball_path` gives
the same poses and contact path as the pass solver of ``transfer.emulated_monitors`` (its reference), but
solved row by row: the exact fixed point of "each cycle deflected by the wrench of the cycle before",
where the passes stop within 1e-9 N of it. Elsewhere it returns None and the passes run.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.kernels.deflected_ball import ball_plate_rows
from rpsdt_cosim.kernels.tennis_ball import law_memory
from rpsdt_cosim.spatial import Pose, PoseBatch
from rpsdt_cosim.transfer.imperfections.lab_model import LabImperfections, _Robot
from rpsdt_cosim.transfer.specimen.lab_specimen import ContactPath, NormalContactSpecimen
from rpsdt_cosim.transfer.specimen.laws import TennisBallNormalLaw

Vector = np.ndarray


def _homogeneous(pose: Pose) -> Vector:
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = pose.rotation, pose.position_m
    return out


def applies(imp: LabImperfections, specimen: object, fixed: dict[str, Pose]) -> bool:
    """Whether :func:`deflected_ball_path` can solve this lab's motions."""
    if not kernels.enabled() or len(imp.robots) != 1 or "a" not in fixed:
        return False
    r = imp.robots[0]
    if r.station.carries != "b" or r.true_model._chain_arrays is None:
        return False
    if not isinstance(specimen, NormalContactSpecimen) or not isinstance(specimen.law, TennisBallNormalLaw):
        return False
    a, b = specimen.part_a, specimen.part_b
    return a.box_half_m is not None and b.box_half_m is not None and a.load_point_m is not None


def robot_arrays(r: _Robot, shape_pose: Pose | None) -> tuple[Vector, ...]:
    """What of one robot no motion changes, as the deflection kernels take it: joint stiffness (inf where
    rigid), axis signs, the true chain's four arrays, and the frames (4, 4, 4): true base, tool error, the
    carried specimen's collision shape (zeros if none given), and the lab offset in ``[3, 3, :3]``."""
    chain = r.true_model._chain_arrays
    assert chain is not None  # the fused paths' applies() said so
    stiffness = (np.asarray(r.stiffness, dtype=float) if r.stiffness is not None
                 else np.full(r.true_model.n_joints, np.inf))
    frames = np.zeros((4, 4, 4))
    frames[0] = _homogeneous(r.base_true)
    frames[1] = _homogeneous(r.tool_error)
    if shape_pose is not None:
        frames[2] = _homogeneous(shape_pose)
    frames[3, 3, :3] = r.offset_lab
    return (stiffness, r.true_model._axis_signs.astype(float), chain[0], chain[1], chain[2], chain[3], frames)


def _ball(specimen: NormalContactSpecimen, pose_a: Pose) -> Vector:
    a, b = specimen.part_a, specimen.part_b
    assert a.box_half_m is not None and b.box_half_m is not None and a.load_point_m is not None
    ball = np.zeros((4, 4, 4))
    shape_a = PoseBatch.repeat(pose_a, 1).postmultiplied(a._shape_pose)  # as proximity_path places it
    ball[0, :3, :3], ball[0, :3, 3] = shape_a.rotation[0], shape_a.position_m[0]
    ball[1, 0, :3], ball[2, 0, :3] = a.box_half_m, b.box_half_m
    ball[3, 0, 0], ball[3, 0, 1] = a.standoff_m + b.standoff_m, 0.5 * a.standoff_m
    ball[3, 1, :3] = pose_a.rotation @ a.load_point_m + pose_a.position_m
    return ball


_Constants = tuple[Vector, Vector, Vector, Vector, Vector, Vector, Vector, Vector]


def _constants(imp: LabImperfections, specimen: NormalContactSpecimen, pose_a: Pose) -> _Constants:
    """What the kernel takes that no motion changes (stiffness, chain, frames, the ball), built once a lab."""
    cached = imp.fused_cache
    if cached is not None and cached[0] is specimen and cached[1] is pose_a:
        return cast(_Constants, cached[2])
    consts = cast(_Constants, (*robot_arrays(imp.robots[0], specimen.part_b._shape_pose), _ball(specimen, pose_a)))
    imp.fused_cache = (specimen, pose_a, consts)
    return consts


def deflected_ball_path(imp: LabImperfections, specimen: NormalContactSpecimen, q_rows: Vector, w0: Vector,
                        fixed: dict[str, Pose], lab_dt_s: float) -> tuple[PoseBatch, PoseBatch, ContactPath] | None:
    """Poses of A and B and the contact path along motor rows ``q_rows`` (m, N), each row deflected by the
    wrench of the row before (``w0`` before the first), the backlash and the ball's memory advanced; None
    (and both memories as they were) where a row's distance needs FCL."""
    r = imp.robots[0]
    ball_law = cast(TennisBallNormalLaw, specimen.law).law
    consts = _constants(imp, specimen, fixed["a"])
    law_state, link = ball_law.state(), r.backlash.state() if r.backlash is not None else None
    q = np.ascontiguousarray(q_rows[:, r.station.joints], dtype=float)
    if r.backlash is not None:
        q = np.ascontiguousarray(r.backlash.apply(q, True))
    law, creeping, phi_inf, decay, decay_recovery, memory, phi = ball_law.kernel_inputs(lab_dt_s)
    mem = law_memory(memory, phi)
    phi = phi.copy()
    Rb, pb, wrench, pen, done = ball_plate_rows(
        q, np.asarray(w0, dtype=float), np.ascontiguousarray(r.jacobian), np.ascontiguousarray(r.R_base_tcp),
        *consts, law, creeping, phi_inf, decay, decay_recovery, mem, phi)
    if done < q.shape[0]:
        ball_law.restore(law_state)
        if r.backlash is not None and link is not None:
            r.backlash.restore(link)
        return None
    ball_law.set_kernel_state(mem[:9], phi)
    m = q.shape[0]
    return PoseBatch.repeat(fixed["a"], m), PoseBatch(Rb, pb), ContactPath(wrench, pen)
