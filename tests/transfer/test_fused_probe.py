"""The AAR's deflected motions solved row by row in one compiled call (``imperfections.fused_probe``) against
the Jacobi passes they replace, on the shipped AAR lab (two robots, the error budget on).

The passes stop once the wrenches that deflect and those that result agree to 1e-9 N; the fused sweep is
on the fixed point itself (each row has the exact wrench of the row before). So the wrenches agree to the
passes' 1e-9 N, and the poses to what 1e-9 N moves the robots (compliance ~1e-7 m/N: 1e-16 m) plus the
rounding of lab positions of ~1 m (2e-16 m a step): within 1e-14 m. The friction anchors are material
points of the same poses (1e-14 m); the latched flag and the rows in contact are the same.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry import parts as g
from rpsdt_cosim.geometry.coupling import SEAT_X_M
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer import emulated_monitors as em
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.imperfections import fused_probe
from rpsdt_cosim.transfer.protocol import TrialDemand
from rpsdt_cosim.transfer.specimen.laws import ProbeDrogueSpecimen
from rpsdt_cosim.transfer.specimen.probe_drogue import ProbeDrogueState

pytestmark = pytest.mark.skipif(not kernels.enabled(), reason="the fused solve is a compiled kernel")

AAR = Path(__file__).resolve().parents[2] / "scenarios" / "aar_12oclock.toml"
R_TIP = 0.5 * g.NOZZLE_TIP_DIAMETER_M  # full scale: the trials are simulation poses
ALPHA = g.canopy_half_angle_rad()
NORMAL_12 = np.array([math.sin(ALPHA), 0.0, -math.cos(ALPHA)])
TANGENT_12 = np.array([math.cos(ALPHA), 0.0, math.sin(ALPHA)])
WRENCH_TOL_N = 1e-9
POSE_TOL_M = 1e-14


def _canopy(pen_m: float, along_m: float) -> Pose:
    """T_probe_drogue (full scale) with the tip ``pen_m`` into the 12 o'clock canopy panel at 0.6 of its
    depth, moved ``along_m`` down the cone."""
    depth, r_c, r_rim = g.CANOPY_DEPTH_M, 0.5 * g.COUPLING_DIAMETER_M, 0.5 * g.CANOPY_RIM_DIAMETER_M
    surface = np.array([-0.6 * depth, 0.0, -(r_c + (r_rim - r_c) * 0.6)])
    centre = surface - (R_TIP - pen_m) * NORMAL_12 + along_m * TANGENT_12
    return (Pose(centre) @ Pose(np.array([R_TIP, 0.0, 0.0]))).inverse()


def _docked(tip_x_m: float, lateral_m: float = 0.0) -> Pose:
    """T_probe_drogue with the tip on the drogue's axis at ``tip_x_m`` (past the latch rollers, onto the seat)."""
    return Pose(np.array([tip_x_m, lateral_m, 0.0])).inverse()


CANOPY = [_canopy(-2e-3, 0.0), _canopy(1e-3, 0.0), _canopy(2e-3, 0.0), _canopy(2.5e-3, -2e-3),
          _canopy(2.5e-3, -6e-3), _canopy(2.5e-3, -12e-3), _canopy(2e-3, -10e-3)]
DOCKING = [_docked(0.05), _docked(0.095), _docked(0.12), _docked(0.16), _docked(SEAT_X_M + 2e-3),
           _docked(SEAT_X_M + 3e-3, 1e-3)]


@contextmanager
def _recording(fused: bool) -> Iterator[list[tuple[np.ndarray, ...]]]:
    """The monitors with the fused solve on or off; yields the list every motion's poses and contact go to."""
    before = em._BatchMonitor.fused, em._BatchMonitor._load_deflected
    rows: list[tuple[np.ndarray, ...]] = []
    load = em._BatchMonitor._load_deflected

    def recording(self: em._BatchMonitor, q: np.ndarray) -> Any:
        pa, pb, contact = load(self, q)
        rows.append((pa.rotation.copy(), pa.position_m.copy(), pb.rotation.copy(), pb.position_m.copy(),
                     contact.wrench_b.copy(), contact.penetration_m.copy()))
        return pa, pb, contact

    em._BatchMonitor.fused = fused
    em._BatchMonitor._load_deflected = recording  # type: ignore[method-assign,assignment]
    try:
        yield rows
    finally:
        em._BatchMonitor.fused, em._BatchMonitor._load_deflected = before  # type: ignore[method-assign]


def _lab() -> EmulatedTransfer:
    transfer = build_transfer(load_scenario(AAR, ["steps.t_exc_s=2.0", "steps.t_s_s=1.0"]))
    assert isinstance(transfer, EmulatedTransfer)
    transfer.setup()
    return transfer


def _run(trials: list[Pose], fused: bool) -> tuple[list[tuple[np.ndarray, ...]], ProbeDrogueState, tuple[int, ...]]:
    with _recording(fused) as rows:
        lab = _lab()
        em.DeflectionCounter.reset()
        for i, pose in enumerate(trials):
            lab.set_trial(TrialDemand(i, 0.0, pose))
        c = em.DeflectionCounter
        counts = (c.solves, c.passes, c.fused, c.fused_fallbacks)
    assert isinstance(lab.specimen, ProbeDrogueSpecimen)
    return rows, lab.specimen.contact.state(), counts


def _assert_same_motions(passes: list[tuple[np.ndarray, ...]], fused: list[tuple[np.ndarray, ...]]) -> None:
    assert len(passes) == len(fused)
    for a, b in zip(passes, fused, strict=True):
        for k in (0, 1, 2, 3, 5):  # rotations, positions, penetrations
            np.testing.assert_allclose(b[k], a[k], rtol=0.0, atol=POSE_TOL_M)
        np.testing.assert_allclose(b[4], a[4], rtol=0.0, atol=WRENCH_TOL_N)
        assert np.array_equal(a[5] > 0.0, b[5] > 0.0)  # the same rows in contact


def _assert_same_state(a: ProbeDrogueState, b: ProbeDrogueState) -> None:
    assert [x.body_pair for x in a.anchors] == [x.body_pair for x in b.anchors]
    for x, y in zip(a.anchors, b.anchors, strict=True):
        np.testing.assert_allclose(x.drogue_point_m, y.drogue_point_m, rtol=0.0, atol=POSE_TOL_M)
        np.testing.assert_allclose(x.probe_point_m, y.probe_point_m, rtol=0.0, atol=POSE_TOL_M)
    assert a.contact_lab_time_s == b.contact_lab_time_s and a.latched == b.latched


@pytest.mark.parametrize("name", ["canopy", "docking"])
def test_the_fused_aar_motions_are_the_passes_fixed_point(name: str) -> None:
    trials = CANOPY if name == "canopy" else DOCKING
    (ref, ref_state, ref_counts), (out, state, counts) = _run(trials, False), _run(trials, True)
    _assert_same_motions(ref, out)
    _assert_same_state(ref_state, state)
    assert ref_counts[2] == 0 and ref_counts[1] > ref_counts[0]  # the reference: passes only
    assert counts[1] == 0 and counts[2] == counts[0] == ref_counts[0] and counts[3] == 0  # every motion fused
    loaded = [float(np.max(np.abs(r[4]))) for r in ref]
    assert max(loaded) > 2.0  # the specimen is loaded (the comparison is not between empty answers)
    if name == "canopy":  # sticking and slipping on the panel: an anchor carried to the end
        assert [a.body_pair for a in state.anchors] == [("nozzle", "canopy")] and not state.latched
    else:  # past the rollers and home on the seat
        assert state.latched and ("nozzle", "seat") in [a.body_pair for a in state.anchors]


def test_a_row_that_needs_fcl_leaves_the_motion_and_every_memory_to_the_passes(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel stops at such a row; the glue returns None with the friction memory and both robots'
    backlash as they were, and the passes solve the motion exactly as if the kernel had not run."""
    kernel = fused_probe.probe_drogue_rows
    calls: list[tuple[Any, list[Any], ProbeDrogueState]] = []
    glue = fused_probe.deflected_probe_path

    def stops_halfway(q_a: np.ndarray, *args: Any) -> tuple[Any, ...]:
        out = kernel(q_a, *args)
        return (*out[:-1], q_a.shape[0] // 2)

    def watched(imp: Any, specimen: ProbeDrogueSpecimen, *args: Any) -> Any:
        before = ([r.backlash.state() for r in imp.robots], specimen.contact.state())
        solved = glue(imp, specimen, *args)
        calls.append((solved, [r.backlash.state() for r in imp.robots], specimen.contact.state()))
        assert calls[-1][1] == before[0] and calls[-1][2] is before[1]
        return solved

    trials = CANOPY[:4]
    ref, ref_state, _ = _run(trials, False)
    monkeypatch.setattr(fused_probe, "probe_drogue_rows", stops_halfway)
    monkeypatch.setattr(fused_probe, "deflected_probe_path", watched)
    out, state, counts = _run(trials, True)
    assert len(calls) == counts[0] and all(c[0] is None for c in calls)
    assert counts[2] == 0 and counts[3] == counts[0] and counts[1] > 0
    for a, b in zip(ref, out, strict=True):  # the passes alone: the same numbers to the bit
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
    assert state == ref_state


def test_a_real_motion_whose_shaft_needs_fcl_falls_back_with_every_memory_kept() -> None:
    """The ball pushed into the bore wall off the axis: the shaft's segments near the coupling's staves are
    not proven apart, so fcl must answer and the passes solve the motion; the glue hands them the
    friction memory and both backlash states exactly as they were."""
    glue, seen = fused_probe.deflected_probe_path, []

    def watched(imp: Any, specimen: ProbeDrogueSpecimen, *args: Any) -> Any:
        before = ([r.backlash.state() for r in imp.robots], specimen.contact.state())
        solved = glue(imp, specimen, *args)
        if solved is None:
            assert [r.backlash.state() for r in imp.robots] == before[0]
            assert specimen.contact.state() is before[1]
        seen.append(solved is None)
        return solved

    trials = [*DOCKING[:3], _docked(0.15, 0.02)]
    ref, ref_state, _ = _run(trials, False)
    fused_probe.deflected_probe_path = watched  # type: ignore[assignment]
    try:
        out, state, counts = _run(trials, True)
    finally:
        fused_probe.deflected_probe_path = glue  # type: ignore[assignment]
    assert counts[3] >= 1 and counts[2] == counts[0] - counts[3] and seen[-1]  # the last motion fell back
    _assert_same_motions(ref, out)
    _assert_same_state(ref_state, state)


def _row_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """T_drogue_probe (lab) around the canopy, funnel and bore, and home past the latch rollers with the
    shaft off the axis (rollers on the shaft, the seat, shafts across panels): touching and apart."""
    lab = g.AAR_LAB_SCALE
    r_tip, depth = R_TIP * lab, g.CANOPY_DEPTH_M * lab
    r_c, r_rim = 0.5 * g.COUPLING_DIAMETER_M * lab, 0.5 * g.CANOPY_RIM_DIAMETER_M * lab
    R, t = [], []
    for k in range(n):
        if k % 2:
            f = rng.uniform(-0.3, 1.0)
            radius = r_c + (r_rim - r_c) * max(f, 0.0) + rng.uniform(-2.0, 1.0) * r_tip
            phi = rng.uniform(0.0, 2.0 * np.pi)
            centre = np.array([-f * depth, radius * np.cos(phi), radius * np.sin(phi)])
            tilt = rng.normal(0.0, 0.3)
        else:
            # (beyond the seat too: the ball clear of the rollers, the shaft on them)
            centre = np.array([rng.uniform(0.09, SEAT_X_M + 0.1) * lab - r_tip, *rng.normal(0.0, 1e-2 * lab, 2)])
            tilt = rng.normal(0.0, 0.03)
        pose = Pose(centre, _quat(rng.normal(size=3), tilt)) @ Pose(np.array([r_tip, 0.0, 0.0]))
        R.append(pose.rotation)
        t.append(pose.position_m)
    return np.array(R), np.array(t)


def _quat(axis: np.ndarray, angle: float) -> np.ndarray:
    from rpsdt_cosim.spatial import quat_from_axis_angle

    return np.asarray(quat_from_axis_angle(axis, angle))


def test_the_kernels_row_geometry_is_overlaps_stacked_and_stops_where_fcl_is_needed() -> None:
    """Per row, the deepest element pair of every body pair as ``BatchOverlaps.overlaps_stacked`` finds it
    (its compiled path); a row the kernel refuses is one where the reference called fcl. The placements
    of a's elements differ in rounding (numpy's matrix product against the written-out sums): depths and
    points within 1e-15 m, normals within 1e-12 (an edge's normal is a difference over a distance that
    can be ~1e-3 m: the 1e-17 m of the placement becomes ~1e-14)."""
    from rpsdt_cosim.kernels.deflected_probe import _row_overlaps
    from rpsdt_cosim.transfer.specimen.probe_drogue import ProbeDrogueContact, ProbeDrogueParams

    contact = ProbeDrogueContact(ProbeDrogueParams())
    batch = contact.batch_geometry()
    ga, gb, tab = fused_probe._geometry(batch)
    n_pairs, n_b = len(batch.pair_names), len(batch.part_b.bodies)
    best, hit, out = np.zeros((n_pairs, 10)), np.zeros(n_pairs, dtype=bool), np.empty(10)
    R, t = _row_poses(np.random.default_rng(17), 600)
    refused = compared = shaft_on_roller = 0
    touched: set[tuple[str, str]] = set()
    for k in range(len(t)):
        calls = batch.n_fcl_calls
        h, depth, normal, p_a, p_b = batch.overlaps_stacked(R[k : k + 1], t[k : k + 1])
        if not _row_overlaps(R[k], t[k], ga, gb, tab, n_b, best, hit, out):
            assert batch.n_fcl_calls > calls  # the reference needed fcl here too
            refused += 1
            continue
        assert batch.n_fcl_calls == calls
        compared += 1
        assert np.array_equal(hit, h[:, 0])
        touched |= {batch.pair_names[p] for p in np.flatnonzero(hit)}
        for p in np.flatnonzero(hit):
            assert abs(-best[p, 0] - depth[p, 0]) <= 1e-15
            np.testing.assert_allclose(best[p, 1:4], normal[p, 0], rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(best[p, 4:7], p_a[p, 0], rtol=0.0, atol=1e-15)
            np.testing.assert_allclose(best[p, 7:10], p_b[p, 0], rtol=0.0, atol=1e-15)
            # a roller's winner on the shaft (behind the tip's ball): the cylinder-sphere closed form
            behind = float(R[k][:, 0] @ (best[p, 4:7] - t[k])) < -2.0 * R_TIP * g.AAR_LAB_SCALE
            shaft_on_roller += int(batch.pair_names[p][1].startswith("latch") and behind)
    assert refused > 10 and compared > 200 and shaft_on_roller > 0, (refused, compared, shaft_on_roller)
    assert {("nozzle", "canopy"), ("nozzle", "coupling"), ("nozzle", "seat"), ("nozzle", "latch1")} <= touched
