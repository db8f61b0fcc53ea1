"""Wall time of one emulated pseudostep against the lab time it stands for.

The drop test's emulated lab (``scenarios/droptest.toml``: the KUKA carrying the plate onto the tennis
ball, 12 ms RSI cycle, 120 ms dead time) runs a load-unload sequence of pseudosteps inside the ball with
``t_exc = 2 s`` and ``t_s = 1 s``, as the drop test's contact phases do: 0.2 mm steps down to 8 mm, and
back. Each path is timed over the same sequence from the same state:

* ``vectorised``: the default (each motion at once, batch IK planning);
* ``reference``: the cycle-by-cycle reference (per-cycle callback, per-cycle IK), the code as it was.

The baseline is the lab time itself, measured in the same run from the pseudosteps' own lab clocks: the
ratio ``lab time / wall time`` says how many times faster than the lab one pseudostep is emulated (the
project's target is >= 1000). Each pseudostep's CPU time (``time.process_time``) is reported beside its
wall time: steadier on a shared machine. ``--against PATH`` runs the same sequence with another
checkout's package and scenario (e.g. ``git worktree add /tmp/old 76724c2``) in a subprocess right after,
and gives the ratio of the medians. Prints a table and writes ``benchmarks/results/pseudostep.json``.

    python3 benchmarks/pseudostep.py [--steps N] [--repeats R] [--against PATH] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _report import write_report  # benchmarks/_report.py, beside this script

from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.protocol import TrialDemand

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "droptest.toml"
OVERRIDES = ["steps.t_exc_s=2.0", "steps.t_s_s=1.0"]  # the paper's pseudostep, whatever the scenario says
BALL_DIAMETER_M = 0.067
STEP_M = 2e-4


def _heights(n_steps: int) -> list[float]:
    """Plate heights (m): ``n_steps`` pseudosteps down into the ball by 0.2 mm and back up."""
    down = BALL_DIAMETER_M - STEP_M * np.arange(1, n_steps // 2 + 1)
    return [float(z) for z in np.concatenate([down, down[::-1]])][:n_steps]


def _transfer(reference: bool, scenario: Path = SCENARIO) -> EmulatedTransfer:
    transfer = build_transfer(load_scenario(scenario, OVERRIDES))
    if not isinstance(transfer, EmulatedTransfer):
        raise SystemExit(f"{SCENARIO} does not use the emulated transfer system")
    transfer.vectorised = not reference
    transfer.per_cycle_ik = reference
    transfer.setup()
    # Out of the timing: the approach from the free phase (a repositioning move, not a pseudostep).
    transfer.set_trial(TrialDemand(0, 0.0, Pose([0.0, 0.0, BALL_DIAMETER_M + 1e-4])))
    return transfer


def _time_path(reference: bool, heights: list[float], repeats: int, scenario: Path = SCENARIO) -> dict[str, Any]:
    """Wall, CPU and lab time per pseudostep over ``repeats`` runs of the sequence from a fresh lab each."""
    walls: list[float] = []
    cpus: list[float] = []
    labs: list[float] = []
    last_force_n = 0.0
    for _ in range(repeats):
        transfer = _transfer(reference, scenario)
        for i, z in enumerate(heights, start=1):
            demand = TrialDemand(i, 0.0, Pose([0.0, 0.0, z]))
            t0, c0 = time.perf_counter(), time.process_time()
            transfer.set_trial(demand)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            daq = transfer.get_daq()
            labs.append(daq.lab_time_s)
            last_force_n = float(daq.wrench_b_sim.force_n[2])
    median = statistics.median(walls)
    return {
        "path": "reference" if reference else "vectorised",
        "pseudosteps": len(walls),
        "wall_ms_min": 1e3 * min(walls),
        "wall_ms_median": 1e3 * median,
        "wall_ms_mean": 1e3 * statistics.fmean(walls),
        "cpu_ms_median": 1e3 * statistics.median(cpus),
        "cpu_ms_mean": 1e3 * statistics.fmean(cpus),
        "lab_s_per_pseudostep": statistics.fmean(labs),
        "lab_over_wall_median": statistics.fmean(labs) / median,
        "last_force_n": last_force_n,
    }


def _against(tree: Path, steps: int, repeats: int) -> dict[str, Any]:
    """This script's vectorised path with another checkout's package and scenario, in a subprocess."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    proc = subprocess.run([sys.executable, __file__, "--emit-json", "--tree", str(tree), "--steps", str(steps),
                           "--repeats", str(repeats)], capture_output=True, text=True, env=env, check=False)
    for line in proc.stdout.splitlines():
        if line.startswith("PSEUDOSTEP "):
            out: dict[str, Any] = json.loads(line[len("PSEUDOSTEP "):])
            out["path"] = f"against {tree}"
            return out
    raise SystemExit(f"--against {tree}: no result ({proc.stderr.strip().splitlines()[-1:]})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=80, help="pseudosteps per sequence (default 80)")
    parser.add_argument("--repeats", type=int, default=3, help="sequences per path (default 3)")
    parser.add_argument("--reference-repeats", type=int, default=1, help="sequences of the reference (default 1)")
    parser.add_argument("--against", type=Path, default=None, help="another checkout, run right after")
    parser.add_argument("--tree", type=Path, default=ROOT, help=argparse.SUPPRESS)
    parser.add_argument("--emit-json", action="store_true", help=argparse.SUPPRESS)  # --against's subprocess
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "pseudostep.json")
    args = parser.parse_args(argv)
    heights = _heights(args.steps)
    if args.emit_json:
        fast = _time_path(False, heights, args.repeats, args.tree.resolve() / "scenarios" / "droptest.toml")
        print("PSEUDOSTEP " + json.dumps(fast))
        return 0
    fast = _time_path(False, heights, args.repeats)
    rows = [fast]
    ref = None
    if args.reference_repeats > 0:
        ref = _time_path(True, heights, args.reference_repeats)
        rows.append(ref)
    other = _against(args.against.resolve(), args.steps, args.repeats) if args.against is not None else None
    if other is not None:
        rows.append(other)
    print(f"emulated pseudostep, t_exc = 2 s, t_s = 1 s, 12 ms cycle ({SCENARIO.name}, {len(heights)} steps)")
    print(f"{'path':<11} {'n':>5} {'wall min ms':>12} {'median ms':>10} {'mean ms':>9} {'cpu med ms':>11} "
          f"{'lab s':>7} {'lab/wall':>9}")
    for r in rows:
        print(f"{r['path'][:11]:<11} {r['pseudosteps']:>5} {r['wall_ms_min']:>12.3f} {r['wall_ms_median']:>10.3f} "
              f"{r['wall_ms_mean']:>9.3f} {r['cpu_ms_median']:>11.3f} {r['lab_s_per_pseudostep']:>7.3f} "
              f"{r['lab_over_wall_median']:>9.0f}")
    speedup = ref["wall_ms_median"] / fast["wall_ms_median"] if ref is not None else None
    if speedup is not None:
        print(f"vectorised is {speedup:.1f}x faster than the reference; target lab/wall >= 1000: "
              f"{'met' if fast['lab_over_wall_median'] >= 1000.0 else 'NOT met'}")
    cpu_ratio = other["cpu_ms_median"] / fast["cpu_ms_median"] if other is not None else None
    if other is not None:
        print(f"{other['path']}: median CPU per pseudostep {cpu_ratio:.2f}x this tree's, wall "
              f"{other['wall_ms_median'] / fast['wall_ms_median']:.2f}x (run right after, same machine)")
    write_report(args.out, "pseudostep", scenario=str(SCENARIO.relative_to(ROOT)), overrides=OVERRIDES,
                 results=rows, speedup_median=speedup, ratio_lab_over_wall=fast["lab_over_wall_median"],
                 cpu_ratio_against=cpu_ratio)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
