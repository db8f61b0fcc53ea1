"""Each compiled kernel against its numpy reference on one motion's worth of work (251 controller cycles).

Both paths run in this process on the same inputs, the fastest of ``--repeats`` timings counting (the
minimum is the least disturbed by other load on the machine); the ratio is reference / kernel. The inputs:
the KUKA's and the IRB 120's forward kinematics at 251 configurations (the nominal chain, and the
calibrated "true" chain of the error budget, whose placements are all rotated), the backlash play
operator on 251 x 6 motor angles, the tennis ball's law along 251 compressions, and the probe-drogue
geometry of 251 poses with the tip on the canopy (the drop test's and the AAR's pseudostep inner loops);
a whole deflected drop-test motion 0.4 mm into the ball and a whole AAR motion with the probe's tip 0.5 mm
(lab) into the 12 o'clock canopy panel (``_BatchMonitor._load_deflected``): the fused row-by-row kernels
(``kernels.deflected_ball``, ``kernels.deflected_probe``) against the numpy passes they replace; the rest of a
drop-test pseudostep (the batch IK plan of a 0.2 mm step, the controller's motion and settling, the
F/T stream of 3012 samples) and one exact gap query of the AAR master.

    python3 benchmarks/kernels.py [--repeats N] [--out FILE]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _report import write_report  # benchmarks/_report.py, beside this script

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry import parts as g
from rpsdt_cosim.geometry.batch import BatchOverlaps, drogue_convex_shapes
from rpsdt_cosim.spatial import Pose, quat_from_axis_angle
from rpsdt_cosim.transfer.imperfections.calibration import perturbed_robot
from rpsdt_cosim.transfer.imperfections.joints import Backlash
from rpsdt_cosim.transfer.robot import kinematics_batch
from rpsdt_cosim.transfer.robot.kinematics import RobotModel
from rpsdt_cosim.transfer.specimen.tennis_ball import TennisBallLaw

ROOT = Path(__file__).resolve().parents[1]
CYCLES = 251


def _best(fn: Callable[[], object], repeats: int) -> float:
    fn()  # compiled (or cached) before timing
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _cases() -> dict[str, Callable[[], object]]:
    rng = np.random.default_rng(1)
    cases: dict[str, Callable[[], object]] = {}
    for name in ("kuka_kr5_sixx_r650", "abb_irb120"):
        robot = RobotModel.load(name)
        q = robot.q_home + rng.normal(0.0, 0.01, (CYCLES, robot.n_joints))
        cases[f"fk {name} nominal"] = lambda r=robot, q=q: kinematics_batch.fk_batch(r, q)
        true = perturbed_robot(robot, np.random.default_rng(2), 1e-4, 1e-4)
        cases[f"fk {name} calibrated"] = lambda r=true, q=q: kinematics_batch.fk_batch(r, q)
    motor = 2e-3 * np.sin(np.linspace(0.0, 6.0, CYCLES))[:, None] * np.ones(6)
    cases["backlash 6 joints"] = lambda: Backlash(np.full(6, 1e-3), motor[0]).apply(motor)
    deltas = (0.03 * np.sin(np.linspace(0.0, 3.0, CYCLES))).tolist()
    cases["tennis ball law"] = lambda: TennisBallLaw().force_path(deltas, 0.012)
    lab = g.AAR_LAB_SCALE
    probe, drogue = g.probe_nozzle(scale=lab), g.drogue(scale=lab)
    batch = BatchOverlaps(probe, drogue, drogue_convex_shapes(drogue, lab))
    alpha = g.canopy_half_angle_rad()
    normal = np.array([np.sin(alpha), 0.0, -np.cos(alpha)])
    r_tip = 0.5 * g.NOZZLE_TIP_DIAMETER_M * lab
    poses = []
    for k in range(CYCLES):
        f = 0.5 + 0.2 * k / CYCLES
        depth, r_c = g.CANOPY_DEPTH_M * lab, 0.5 * 0.25 * lab
        r_rim = 0.5 * g.CANOPY_RIM_DIAMETER_M * lab
        surface = np.array([-f * depth, 0.0, -(r_c + (r_rim - r_c) * f)])
        centre = surface - (r_tip - 5e-4) * normal
        poses.append(Pose(centre, quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.05)) @ Pose(
            np.array([r_tip, 0.0, 0.0])))
    R = np.array([p.rotation for p in poses])
    t = np.array([p.position_m for p in poses])
    cases["probe-drogue overlaps (canopy)"] = lambda: batch.overlaps_stacked(R, t)
    cases["deflected drop-test motion"] = _deflected_motion(
        "droptest", [Pose([0.0, 0.0, z]) for z in (0.0671, 0.0669, 0.0667, 0.0665)])
    cases["deflected AAR motion (canopy)"] = _deflected_motion("aar_12oclock", _canopy_trials())
    cases.update(_pseudostep_parts())
    return cases


def _pseudostep_parts() -> dict[str, Callable[[], object]]:
    """The rest of a drop-test pseudostep: planning (batch IK of a 0.2 mm Cartesian step), the controller's
    cycles of the motion and 1 s of settling, the F/T stream of 3012 samples; and the AAR master's exact
    gap of the full-scale probe and drogue (one query: the master asks every step)."""
    from rpsdt_cosim.geometry.phase import full_scale_part
    from rpsdt_cosim.transfer.controller import ControllerConfig, RsiControllerEmulator
    from rpsdt_cosim.transfer.robot import CartesianP2P, plan_joint_motion
    from rpsdt_cosim.transfer.sensor import FtSensor

    robot = RobotModel.load("kuka_kr5_sixx_r650", tool=Pose([0.0, 0.0, 0.06], [0.0, 1.0, 0.0, 0.0]))
    q0 = np.radians([0.0, -25.8923, 136.1849, 0.0, -20.2926, 0.0])
    start = robot.fk(q0)
    path = CartesianP2P(start, Pose(start.position_m + np.array([0.0, 0.0, -2e-4]), start.quat_wxyz), 2.0, "cubic")
    plan = plan_joint_motion(robot, path, q0, 0.012)
    controller = RsiControllerEmulator(ControllerConfig(), q0)
    sent, target = controller._check_plan_arrays(plan)
    n_settle = controller.config.cycles_for(1.0)

    sensor = FtSensor(seed=3)
    sensor.tare()
    true = np.tile([5.0, -3.0, 400.0, 0.1, 0.2, 0.0], (CYCLES, 1))
    probe, drogue = full_scale_part("probe"), full_scale_part("drogue")
    seated = Pose(np.array([0.05, 0.0, 0.0]))
    return {"plan: batch IK, 0.2 mm step": lambda: plan_joint_motion(robot, path, q0, 0.012),
            "controller: motion + 1 s settling": lambda: controller._simulate(sent, np.array(target), n_settle),
            "F/T stream, 3012 samples": lambda: sensor.sample_path(true, 12),
            "AAR master gap, one query": lambda: g.distance_in_b(probe, seated, drogue, with_witnesses=False)}


def _canopy_trials() -> list[Pose]:
    """T_probe_drogue (full scale) onto the 12 o'clock canopy panel at 0.6 of its depth, 1.5-2.5 mm in."""
    alpha = g.canopy_half_angle_rad()
    normal = np.array([np.sin(alpha), 0.0, -np.cos(alpha)])
    r_tip, r_c, r_rim = 0.5 * g.NOZZLE_TIP_DIAMETER_M, 0.5 * g.COUPLING_DIAMETER_M, 0.5 * g.CANOPY_RIM_DIAMETER_M
    surface = np.array([-0.6 * g.CANOPY_DEPTH_M, 0.0, -(r_c + (r_rim - r_c) * 0.6)])
    return [(Pose(surface - (r_tip - pen) * normal) @ Pose(np.array([r_tip, 0.0, 0.0]))).inverse()
            for pen in (-2e-3, 1.5e-3, 2e-3, 2.5e-3)]


def _deflected_motion(scenario_name: str, trials: list[Pose]) -> Callable[[], object]:
    """The last motion of ``trials`` in the scenario's lab, solved again from the same state per call."""
    from rpsdt_cosim.scenario import load_scenario
    from rpsdt_cosim.transfer import emulated_monitors as em
    from rpsdt_cosim.transfer.factory import build_transfer
    from rpsdt_cosim.transfer.protocol import TrialDemand

    captured: list[tuple[Any, np.ndarray, Any, Any, np.ndarray]] = []
    solve = em._BatchMonitor._load_deflected

    def capture(self: Any, q: np.ndarray) -> Any:
        o = self.o
        captured.append((self, q.copy(), o.specimen.state(), o._imp.state(), o._last_wrench_b.copy()))
        return solve(self, q)

    em._BatchMonitor._load_deflected = capture  # type: ignore[method-assign]
    try:
        scenario = load_scenario(ROOT / "scenarios" / f"{scenario_name}.toml", ["steps.t_exc_s=2.0", "steps.t_s_s=1.0"])
        lab = build_transfer(scenario)
        lab.setup()
        for i, pose in enumerate(trials):
            lab.set_trial(TrialDemand(i, 0.0, pose))
    finally:
        em._BatchMonitor._load_deflected = solve  # type: ignore[method-assign]
    monitor, q, spec_state, imp_state, w0 = captured[-1]

    def run() -> object:
        o = monitor.o
        o.specimen.restore(spec_state)
        o._imp.restore(imp_state)
        o._last_wrench_b = w0.copy()
        return solve(monitor, q)

    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "kernels.json")
    args = parser.parse_args(argv)
    if not kernels.enabled():
        raise SystemExit("the kernels are off (numba missing or RPSDT_COSIM_KERNELS=0): nothing to compare")
    rows: list[dict[str, Any]] = []
    for name, fn in _cases().items():
        fast = _best(fn, args.repeats)
        previous = kernels.set_enabled(False)
        try:
            ref = _best(fn, args.repeats)
        finally:
            kernels.set_enabled(previous)
        rows.append({"case": name, "kernel_us": 1e6 * fast, "numpy_us": 1e6 * ref, "speedup": ref / fast,
                     "kernel_us_per_cycle": 1e6 * fast / CYCLES})
    print(f"one motion of {CYCLES} cycles, fastest of {args.repeats}; speed-up = numpy / kernel")
    print(f"{'case':<36} {'kernel us':>10} {'numpy us':>10} {'speed-up':>9} {'us/cycle':>9}")
    for r in rows:
        print(f"{r['case']:<36} {r['kernel_us']:10.1f} {r['numpy_us']:10.1f} {r['speedup']:9.1f} "
              f"{r['kernel_us_per_cycle']:9.3f}")
    write_report(args.out, "kernels", cycles=CYCLES, repeats=args.repeats, results=rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
