"""The compiled kernels against the numpy reference paths they replace: the same bits.

Each kernel forms its numbers with the same products in the same order as the numpy path (numba without
fastmath keeps IEEE semantics, no fused multiply-adds), so the tests ask for equality, not a tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry import parts as g
from rpsdt_cosim.geometry.batch import BatchOverlaps, drogue_convex_shapes
from rpsdt_cosim.geometry.closed_forms import cylinder_apart, sphere_convex_at
from rpsdt_cosim.geometry.coupling import COUPLING_DIAMETER_M
from rpsdt_cosim.kernels.overlap import cylinder_convex_apart
from rpsdt_cosim.kernels.overlap import sphere_convex_at as sphere_convex_kernel
from rpsdt_cosim.spatial import Pose, Wrench, quat_from_axis_angle
from rpsdt_cosim.transfer.imperfections.joints import Backlash
from rpsdt_cosim.transfer.robot import kinematics_batch
from rpsdt_cosim.transfer.robot.kinematics import RobotModel
from rpsdt_cosim.transfer.specimen.tennis_ball import TennisBallLaw

T = TypeVar("T")
URDFS = sorted(p.stem for p in (Path(kinematics_batch.__file__).parent / "urdf").glob("*.urdf"))

pytestmark = pytest.mark.skipif(not kernels.enabled(), reason="numba is not importable or RPSDT_COSIM_KERNELS=0")


def both(fn: Callable[[], T]) -> tuple[T, T]:
    """``fn()`` with the kernels on, then with them off (the numpy reference)."""
    on = fn()
    previous = kernels.set_enabled(False)
    try:
        off = fn()
    finally:
        kernels.set_enabled(previous)
    return on, off


@pytest.mark.parametrize("name", URDFS)
def test_fk_kernel_gives_the_reference_bits_and_pinocchios_pose(name: str) -> None:
    robot = RobotModel.load(name)
    rng = np.random.default_rng(7)
    q = robot.q_home + rng.normal(0.0, 0.6, (251, robot.n_joints))
    on, off = both(lambda: kinematics_batch.fk_batch(robot, q))
    assert np.array_equal(on.rotation, off.rotation)
    assert np.array_equal(on.position_m, off.position_m)
    for k in (0, 100, 250):  # and both are Pinocchio's pose to rounding
        pose = robot.fk(q[k])
        np.testing.assert_allclose(on.position_m[k], pose.position_m, rtol=0.0, atol=1e-14)
        np.testing.assert_allclose(on.rotation[k], pose.rotation, rtol=0.0, atol=1e-14)


def test_backlash_kernel_is_the_play_operator_of_the_reference() -> None:
    rng = np.random.default_rng(3)
    width = np.array([1e-3, 2e-3, 5e-4, 0.0, 1e-3, 3e-3])
    t = np.linspace(0.0, 1.0, 400)[:, None]
    q = 4e-3 * np.sin(2.0 * np.pi * 3.0 * t + rng.uniform(0, 6, 6)) + rng.normal(0.0, 2e-4, (400, 6))

    def run() -> tuple[np.ndarray, np.ndarray]:
        b = Backlash(width, q[0])
        out = b.apply(q[:250])
        return np.vstack((out, b.apply(q[250:]))), b.link

    (on, link_on), (off, link_off) = both(run)
    assert np.array_equal(on, off) and np.array_equal(link_on, link_off)
    # The play operator: the link is never more than half the play from the motor, and a zero play follows it.
    assert float(np.max(np.abs(on - q) - width / 2.0)) <= 1e-18
    assert np.array_equal(on[:, 3], q[:, 3])
    # Without advance the memory is untouched.
    b = Backlash(width, q[0])
    b.apply(q[:100], advance=False)
    assert np.array_equal(b.link, q[0])


def _probe_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Probe poses in the drogue frame around the canopy, funnel and bore (touching and apart)."""
    lab = g.AAR_LAB_SCALE
    r_tip = 0.5 * g.NOZZLE_TIP_DIAMETER_M * lab
    depth = g.CANOPY_DEPTH_M * lab
    r_c, r_rim = 0.5 * COUPLING_DIAMETER_M * lab, 0.5 * g.CANOPY_RIM_DIAMETER_M * lab
    R, t = [], []
    for _ in range(n):
        f = rng.uniform(-0.3, 1.0)
        radius = r_c + (r_rim - r_c) * max(f, 0.0) + rng.uniform(-2.0, 1.0) * r_tip
        phi = rng.uniform(0.0, 2.0 * np.pi)
        centre = np.array([-f * depth, radius * np.cos(phi), radius * np.sin(phi)])
        pose = Pose(centre, quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.3))) @ Pose(
            np.array([r_tip, 0.0, 0.0]))
        R.append(pose.rotation)
        t.append(pose.position_m)
    return np.array(R), np.array(t)


def test_overlap_culling_kernel_gives_the_reference_contacts() -> None:
    lab = g.AAR_LAB_SCALE
    probe, drogue = g.probe_nozzle(scale=lab), g.drogue(scale=lab)
    batch = BatchOverlaps(probe, drogue, drogue_convex_shapes(drogue, lab))
    R, t = _probe_poses(np.random.default_rng(11), 400)
    on, off = both(lambda: batch.overlaps_stacked(R, t))
    for a, b in zip(on, off, strict=True):
        assert np.array_equal(a, b)
    assert int(on[0].sum()) > 50  # the poses do touch (the comparison is not between empty answers)


def test_cylinder_polytope_proofs_agree_with_the_reference() -> None:
    lab = g.AAR_LAB_SCALE
    drogue = g.drogue(scale=lab)
    batch = BatchOverlaps(g.probe_nozzle(scale=lab), drogue, drogue_convex_shapes(drogue, lab))
    tables = batch._b
    rng = np.random.default_rng(5)
    n = 4000
    ci = rng.integers(0, tables.normals.shape[0], n)
    centre = tables.vertices[ci].mean(axis=1) + rng.normal(0.0, 0.03, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    radius, half = rng.uniform(0.002, 0.01, n), rng.uniform(0.01, 0.05, n)
    fast = cylinder_convex_apart(centre, axis, radius, half, ci.astype(np.int64), tables.normals, tables.offsets,
                                 tables.vertices)
    ref = cylinder_apart(centre, axis, radius, half, tables.normals[ci], tables.offsets[ci], tables.vertices[ci])
    assert np.array_equal(fast, ref)
    assert 0.2 * n < int(fast.sum()) < 0.95 * n  # both verdicts occur


def test_sphere_polytope_kernel_gives_the_reference_bits() -> None:
    lab = g.AAR_LAB_SCALE
    drogue = g.drogue(scale=lab)
    batch = BatchOverlaps(g.probe_nozzle(scale=lab), drogue, drogue_convex_shapes(drogue, lab))
    tables = batch._b.tables
    assert tables is not None
    rng = np.random.default_rng(9)
    n = 20000
    ci = rng.integers(0, tables.normals.shape[0], n)
    # Around each polytope: inside, over a face, beside an edge or a vertex, and apart.
    verts = batch._b.vertices[ci]
    centre = verts[np.arange(n), rng.integers(0, verts.shape[1], n)] + rng.normal(0.0, 0.004, (n, 3))
    radius = rng.uniform(0.001, 0.012, n)
    for only in (True, False):
        fast = sphere_convex_kernel(centre, radius, ci.astype(np.int64), tables.normals, tables.offsets,
                                    tables.faces_flat.reshape(*tables.normals.shape[:2], -1, 3),
                                    tables.out_dir_flat.reshape(*tables.normals.shape[:2], -1, 3),
                                    tables.out_lim, tables.p0, tables.d, tables.dd, only)
        ref = sphere_convex_at(centre, radius, tables, ci, overlaps_only=only)
        for a, b in zip(fast, ref, strict=True):
            assert np.array_equal(a, b)
        assert 0.1 * n < int(np.count_nonzero(ref[0] < 0.0)) < 0.9 * n  # overlapping and apart both occur


@pytest.mark.parametrize("lab_dt_s", [0.0, 0.012, 3.0])
def test_tennis_ball_kernel_gives_the_reference_forces_and_memory(lab_dt_s: float) -> None:
    rng = np.random.default_rng(int(lab_dt_s * 1000))
    # Loading, unloading, reloading past the reversal, leaving contact and touching again, in pieces.
    t = np.linspace(0.0, 6.0 * np.pi, 1500)
    path = 0.03 * np.sin(t) + 0.02 * np.sin(2.7 * t) + rng.normal(0.0, 5e-4, t.size)
    pieces = np.split(path, [1, 251, 502, 900, 901, 1300])

    def run() -> tuple[list[float], list[dict[str, object]]]:
        law = TennisBallLaw()
        forces, states = [], []
        for piece in pieces:
            forces += law.force_path(piece.tolist(), lab_dt_s)
            states.append(law.state().to_dict())
        return forces, states

    (f_on, s_on), (f_off, s_off) = both(run)
    assert f_on == f_off and s_on == s_off
    assert max(f_on) > 100.0 and min(f_on) == 0.0  # contact and its loss both happened
    assert len({s["branch"] for s in s_on}) >= 2  # the pieces end on different curves of the law


@pytest.mark.parametrize("dead_time_s, quantum, resolution", [(0.12, 1e-6, 1e-6), (0.0, 1e-6, 0.0), (0.12, 0.0, 0.0)],
                         ids=["defaults", "no-dead-time", "unquantised"])
def test_controller_kernel_runs_the_cycle_by_cycle_reference_bit_for_bit(dead_time_s: float, quantum: float,
                                                                         resolution: float) -> None:
    from rpsdt_cosim.transfer.controller import ControllerConfig, RsiControllerEmulator

    config = ControllerConfig(dead_time_s=dead_time_s, command_quantum_rad_s=quantum,
                              encoder_resolution_rad=resolution, velocity_gain_error=(0.01, -0.02, 0.0, 0.0, 0.03, 0.0))
    q0 = np.radians([0.0, -25.9, 136.2, 0.0, -20.3, 0.0])
    ref, fast = RsiControllerEmulator(config, q0), RsiControllerEmulator(config, q0)
    for c in (ref, fast):  # commands left in the dead time's queue, the joints moving
        c.step(np.full(6, 2e-3))
        c.step(np.full(6, -1e-3))
    state = ref.state()
    pending = np.array(state["pending_commands_rad_s"], dtype=float).reshape(-1, 6)
    rest = ref.q_rad + config.tracking_time_constant_s * ref.v_rad_s + config.cycle_s * pending.sum(axis=0)
    n = 167  # a 2 s P2P at the 12 ms cycle
    tau = np.arange(n + 1) / n
    move = np.radians([0.4, -0.3, 0.5, -0.6, 0.3, 0.8])

    class Plan:
        cycle_s = config.cycle_s
        times_s = np.arange(n + 1) * config.cycle_s
        q_ref = rest + np.outer(3 * tau**2 - 2 * tau**3, move)
        v_ff = np.diff(q_ref, axis=0) / config.cycle_s

    a = ref.execute(Plan(), 1.0)
    b = fast.execute_batch(Plan(), 1.0)  # the kernel (this module runs with the kernels on)
    assert np.array_equal(a.q_history_rad, b.q_history_rad)
    assert np.array_equal(a.v_cmd_history_rad_s, b.v_cmd_history_rad_s)
    assert ref.state() == fast.state()
    # The numpy batch path (the lag's closed form) is the same motion to rounding.
    numpy_path = RsiControllerEmulator(config, q0)
    numpy_path.restore(state)
    previous = kernels.set_enabled(False)
    try:
        c = numpy_path.execute_batch(Plan(), 1.0)
    finally:
        kernels.set_enabled(previous)
    np.testing.assert_allclose(c.q_history_rad, a.q_history_rad, rtol=0.0, atol=1e-13)


@pytest.mark.parametrize(("shift_m", "turn_rad"), [(2e-4, 0.0), (2e-4, 1e-3), (5e-3, 0.02), (0.3, 0.0)],
                         ids=["pseudostep", "pseudostep-turning", "5mm", "declined"])
def test_ik_kernel_solves_the_motion_the_numpy_iterations_solve(shift_m: float, turn_rad: float) -> None:
    from rpsdt_cosim.spatial import quat_multiply
    from rpsdt_cosim.transfer.robot import CartesianP2P
    from rpsdt_cosim.transfer.robot.command import _invert_batch, _timing

    robot = RobotModel.load("kuka_kr5_sixx_r650", tool=Pose([0.0, 0.0, 0.06], [0.0, 1.0, 0.0, 0.0]))
    q0 = np.radians([0.0, -25.8923, 136.1849, 0.0, -20.2926, 0.0])
    start = robot.fk(q0)
    turn = quat_multiply(quat_from_axis_angle([0.2, 1.0, 0.3], turn_rad), start.quat_wxyz)
    path = CartesianP2P(start, Pose(start.position_m + shift_m * np.array([0.3, -0.5, -1.0]), turn), 2.0, "linear")
    _, profile = _timing(167, 0.012, 2.0, "linear")
    on, off = both(lambda: _invert_batch(robot, path, profile, q0))
    if shift_m > 0.1:  # one Jacobian cannot carry 30 cm: both decline, and the planner goes cycle by cycle
        assert on is None and off is None
        return
    assert on is not None and off is not None
    # The same solve: numpy forms the chord step through BLAS (its own order and fused multiply-adds) and
    # measures the fitted rows with Pinocchio, the kernel with the chain in a loop: rounding apart.
    np.testing.assert_allclose(on, off, rtol=0.0, atol=1e-14)
    reached = robot.fk_batch(on)
    positions, _ = path.sample_fractions(profile[:, 0], profile[:, 1])
    assert float(np.max(np.abs(reached.position_m - positions))) < 1e-9


@pytest.mark.parametrize("scale", [1.0, 30.0], ids=["within-range", "saturating"])
def test_sensor_kernel_gives_the_reference_stream_bit_for_bit(scale: float) -> None:
    from rpsdt_cosim.transfer.sensor import FtSensor

    true = np.random.default_rng(1).normal(size=(251, 6)) * np.array([40.0, 40.0, 40.0, 0.8, 0.8, 0.8]) * scale

    def run() -> tuple[np.ndarray, int, bool, np.ndarray]:
        sensor = FtSensor(seed=3)
        sensor.tare()
        first = sensor.sample_path(true, 12)
        return np.vstack((first, sensor.sample_path(true[:7], 12))), sensor.saturated_samples, sensor.saturated, \
            sensor.sample_block(Wrench.zero(), 3)

    on, off = both(run)
    assert np.array_equal(on[0], off[0]) and on[1:3] == off[1:3]
    assert np.array_equal(on[3], off[3])  # the generator moved on alike
    assert (on[1] > 0) == (scale > 1.0)  # 30 x 0.8 N m is beyond the 25 N m full scale


def test_gap_bounds_kernel_culls_as_the_reference_so_the_distances_are_the_same() -> None:
    from rpsdt_cosim.geometry.phase import full_scale_part
    from rpsdt_cosim.kernels.overlap import gap_bounds

    probe, drogue = full_scale_part("probe"), full_scale_part("drogue")
    rng = np.random.default_rng(2)
    for _ in range(40):  # apart and overlapping, at the drogue's mouth
        position = np.array([rng.uniform(-0.3, 0.2), rng.normal(0.0, 0.05), rng.normal(0.0, 0.05)])
        pose = Pose(position, quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.05)))
        on, off = both(lambda pose=pose: g.distance_in_b(probe, pose, drogue, with_witnesses=False))
        assert (on.body_a, on.body_b, on.signed_distance_m) == (off.body_a, off.body_b, off.signed_distance_m)
        assert np.array_equal(on.normal, off.normal)
        # The bounds themselves: the reference's per body pair, to rounding.
        all_bounds = gap_bounds(np.concatenate([c.sphere_c_in_b for c in probe._cache]), probe._sphere_r,
                                *drogue._boxes)
        for ia, a in enumerate(probe._cache):
            for ib, b in enumerate(drogue._cache):
                rows = slice(probe._offsets[ia], probe._offsets[ia + 1])
                block = all_bounds[rows, drogue._offsets[ib]:drogue._offsets[ib + 1]]
                np.testing.assert_allclose(block, g._gap_bounds(a, b), rtol=0.0, atol=1e-15)


def test_distance_in_b_is_the_nearest_body_pair_asked_one_by_one() -> None:
    """The query orders the body pairs (overlaps first) and skips those provably apart; its answer is the
    smallest signed distance over every pair asked alone, the first pair in order on a tie. (Before the
    ordering a deeper overlap behind a shallower one was skipped: pose 220 of this draw, 31 mm into the
    canopy while 24.5 mm into the coupling.)"""
    import math

    from rpsdt_cosim.geometry.phase import full_scale_part

    probe, drogue = full_scale_part("probe"), full_scale_part("drogue")
    rng = np.random.default_rng(2)
    for k in range(240):
        position = np.array([rng.uniform(-0.3, 0.25), rng.normal(0.0, 0.04), rng.normal(0.0, 0.04)])
        pose = Pose(position, quat_from_axis_angle(rng.normal(size=3), rng.normal(0.0, 0.05)))
        if k % 8 and k != 220:
            continue
        found = g.distance_in_b(probe, pose, drogue, with_witnesses=False)
        each = [g._body_pair(probe, ia, drogue, ib, math.inf, False) for ia in range(len(probe.bodies))
                for ib in range(len(drogue.bodies))]
        nearest = min((c for c in each if c is not None), key=lambda c: c.signed_distance_m)
        assert (found.body_a, found.body_b, found.signed_distance_m) == (
            nearest.body_a, nearest.body_b, nearest.signed_distance_m)
        if k == 220:
            assert (found.body_b, round(found.signed_distance_m, 5)) == ("canopy", -0.03116)


def test_the_kernel_cache_is_named_by_every_kernel_source(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """numba's cache checks a kernel's own file only; the folder named by all kernel sources makes an edit
    of a called kernel (another file) compile afresh instead of loading stale code."""
    from rpsdt_cosim.kernels import _jit

    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "b.py").write_text("y = 2\n")
    before = _jit.sources_digest(tmp_path)
    (tmp_path / "b.py").write_text("y = 3\n")
    assert _jit.sources_digest(tmp_path) != before
    (tmp_path / "b.py").write_text("y = 2\n")
    assert _jit.sources_digest(tmp_path) == before
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert _jit.cache_dir() == tmp_path / "cache" / f"numba-{_jit.sources_digest()}"
    assert _jit.cache_dir().is_dir()
