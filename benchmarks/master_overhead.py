"""Master overhead per communication step against fmpy's own ``simulate_fmu``, and adaptive free phases.

Case: ``scenarios/droptest_ideal_spring.toml`` (the droptest FMU, RK4, its internal step ``h`` set to
``h_s = 10 us``), free phase only: the plate falls from z0 = 0.205 m and the run stops at 0.16 s, just
before the first touch (about 0.168 s).

Table 1, cost per communication step of ``h_s``, each the marginal cost between two stop times (0.04 s
and 0.16 s), so FMU extraction and instantiation are left out on both sides, from the fastest of the
repeats and from their medians:

* ``fmpy.simulate_fmu``: the same FMU, start values and step, output every step (the baseline);
* ``master``: the whole master loop (gap from FCL, phase, recording through the real MCAP recorder into
  a temporary folder) with the scenario's ``record_every = 10``, and with ``record_every = 1``
  (every step recorded, as ``simulate_fmu`` does); ``null recorder``: the loop with recording off.

Table 2, wall time of the same free phase (0 to 0.16 s) with fixed steps of h_s against adaptive steps
(``steps.free_step_max_s = 0.05``), and the whole run to 0.6 s (two contacts) both ways.

Prints both tables and writes ``benchmarks/results/master_overhead.json``.

    python3 benchmarks/master_overhead.py [--repeats R] [--out FILE]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fmpy
from _report import write_report  # benchmarks/_report.py, beside this script

from rpsdt_cosim.fmu.substructure import Substructure
from rpsdt_cosim.master.loop import Master
from rpsdt_cosim.recording.writer import RunRecorder
from rpsdt_cosim.runner import _gap_function, load_checked
from rpsdt_cosim.transfer.factory import build_transfer

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "droptest_ideal_spring.toml"
FMU = ROOT / "fmus" / "droptest.fmu"
H_S = 1e-5
START = {"m": 6.5, "c": 5.18, "z0": 0.205, "h": H_S, "integrator": 1}  # as the scenario's [substructures.plate]
SHORT_S, LONG_S = 0.04, 0.16
ADAPTIVE = ["steps.free_step_max_s=0.05"]


class NullRecorder:
    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        pass


def _master_run(stop_s: float, overrides: list[str], recorder: str) -> tuple[float, int]:
    """Wall time (s) of ``Master.run`` alone and its number of communication steps."""
    sc = load_checked(SCENARIO, [f"run.stop_time_s={stop_s}", *overrides])
    subs = {s.name: Substructure(s) for s in sc.substructures}
    with tempfile.TemporaryDirectory() as tmp:
        rec: Any = RunRecorder(Path(tmp) / "run.mcap", {"scenario": sc.name}) if recorder == "mcap" \
            else NullRecorder()
        try:
            master = Master(sc, subs, build_transfer(sc), _gap_function(sc), rec)
            master.initialize()
            started = time.perf_counter()
            master.run()
            wall = time.perf_counter() - started
        finally:
            if isinstance(rec, RunRecorder):
                rec.close("completed")
            for sub in subs.values():
                sub.close()
    return wall, master.state.n_steps


def _fmpy_run(stop_s: float) -> tuple[float, int]:
    started = time.perf_counter()
    result = fmpy.simulate_fmu(str(FMU), stop_time=stop_s, step_size=H_S, output_interval=H_S,
                               start_values=dict(START))
    return time.perf_counter() - started, len(result) - 1


def _walls(run: Callable[[], tuple[float, int]], repeats: int) -> tuple[list[float], int]:
    walls, steps = [], 0
    for _ in range(repeats):
        wall, steps = run()
        walls.append(wall)
    return walls, steps


def _best(run: Callable[[], tuple[float, int]], repeats: int) -> tuple[float, int]:
    walls, steps = _walls(run, repeats)
    return min(walls), steps


def _per_step(run: Callable[[float], tuple[float, int]], repeats: int) -> dict[str, float]:
    """Marginal wall time per step between the short and the long stop time (setup cancels out): from the
    fastest run of each stop time, and from the median ones."""
    short, n_short = _walls(lambda: run(SHORT_S), repeats)
    long, n_long = _walls(lambda: run(LONG_S), repeats)
    return {"per_step_us": 1e6 * (min(long) - min(short)) / (n_long - n_short),
            "median_per_step_us": 1e6 * (statistics.median(long) - statistics.median(short)) / (n_long - n_short),
            "wall_long_s": min(long), "steps_long": n_long}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per case; the fastest counts")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "master_overhead.json")
    args = parser.parse_args(argv)
    r = args.repeats

    overhead = {
        "fmpy.simulate_fmu": _per_step(_fmpy_run, r),
        "master, record_every=10": _per_step(lambda s: _master_run(s, [], "mcap"), r),
        "master, record_every=1": _per_step(lambda s: _master_run(s, ["run.record_every=1"], "mcap"), r),
        "master, null recorder": _per_step(lambda s: _master_run(s, [], "null"), r),
    }
    base = overhead["fmpy.simulate_fmu"]["per_step_us"]
    print(f"Table 1: cost per communication step of h_s = {H_S * 1e6:g} us (droptest FMU, free phase)")
    median_base = overhead["fmpy.simulate_fmu"]["median_per_step_us"]
    print(f"  {'case':<28} {'us/step':>9} {'x fmpy':>8} {'median us':>10} {'x fmpy':>8}")
    for name, row in overhead.items():
        row["ratio_to_fmpy"] = row["per_step_us"] / base
        row["median_ratio_to_fmpy"] = row["median_per_step_us"] / median_base
        print(f"  {name:<28} {row['per_step_us']:9.2f} {row['ratio_to_fmpy']:8.2f} "
              f"{row['median_per_step_us']:10.2f} {row['median_ratio_to_fmpy']:8.2f}")

    free: dict[str, dict[str, float]] = {}
    for label, stop in (("free phase 0-0.16 s", LONG_S), ("whole run 0-0.6 s", 0.6)):
        fixed, n_fixed = _best(lambda stop=stop: _master_run(stop, [], "mcap"), r)  # type: ignore[misc]
        adapt, n_adapt = _best(lambda stop=stop: _master_run(stop, ADAPTIVE, "mcap"), r)  # type: ignore[misc]
        free[label] = {"fixed_wall_s": fixed, "fixed_steps": n_fixed, "adaptive_wall_s": adapt,
                       "adaptive_steps": n_adapt, "speedup": fixed / adapt}
    print("\nTable 2: wall time, fixed steps of h_s against adaptive free steps (free_step_max_s = 0.05)")
    print(f"  {'case':<22} {'fixed s':>9} {'steps':>7} {'adaptive s':>11} {'steps':>7} {'speedup':>8}")
    for label, row in free.items():
        print(f"  {label:<22} {row['fixed_wall_s']:9.4f} {row['fixed_steps']:7d} {row['adaptive_wall_s']:11.5f} "
              f"{row['adaptive_steps']:7d} {row['speedup']:8.1f}")

    print()
    write_report(args.out, "master_overhead", scenario=str(SCENARIO.relative_to(ROOT)), h_s=H_S,
                 fmpy=fmpy.__version__, repeats=r, per_step=overhead, free_phase=free)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
