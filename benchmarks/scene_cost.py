"""What the Foxglove scene costs a run: the same scenario with the scene on and off, side by side.

"Off" runs the same code with ``SceneTap`` passing messages on without drawing (no frames, entities, robots,
joint log). Runs alternate on/off, each in this process after one warm-up, so the machine's drift hits both
alike. Prints wall time per run, the median difference as a share of the scene-off wall time, the log sizes,
and checks that the summaries agree to the bit (the scene only reads). On a shared machine the wall times
drift by more than the scene costs, so each scene-on run also times the scene's own work directly (all of
it happens in ``SceneTap._observe``) and prints it as a share of that run's wall time.

    python3 benchmarks/scene_cost.py SCENARIO [--set key=value ...] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from rpsdt_cosim.runner import load_checked, run_scenario
from rpsdt_cosim.view.scene import SceneTap

_ORIGINAL = (SceneTap._observe, SceneTap.attach_lab)
_SPENT = [0.0]
_CPU: dict[bool, list[float]] = {True: [], False: []}


def _timed_observe(self: SceneTap, topic: str, t_ns: int, msg: Any) -> None:
    t0 = time.perf_counter()
    try:
        _ORIGINAL[0](self, topic, t_ns, msg)
    finally:
        _SPENT[0] += time.perf_counter() - t0


def _scene(on: bool) -> None:
    if on:
        SceneTap._observe, SceneTap.attach_lab = _timed_observe, _ORIGINAL[1]  # type: ignore[method-assign]
    else:
        SceneTap._observe = lambda self, topic, t_ns, msg: None  # type: ignore[method-assign,assignment]
        SceneTap.attach_lab = lambda self, transfer: None  # type: ignore[method-assign,assignment]


def _run(scenario: Path, overrides: list[str], out: Path, on: bool) -> tuple[float, dict[str, Any], int]:
    _scene(on)
    _SPENT[0] = 0.0
    sc = load_checked(scenario, overrides)
    t0, c0 = time.perf_counter(), time.process_time()
    outcome = run_scenario(sc, out, figures=False, progress=False)
    wall = time.perf_counter() - t0
    _CPU[on].append(time.process_time() - c0)
    summary = {k: v for k, v in outcome.summary.items() if k != "wall_time_s"}
    return wall, summary, (out / "run.mcap").stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    walls: dict[bool, list[float]] = {True: [], False: []}
    with tempfile.TemporaryDirectory() as tmp:
        _run(args.scenario, args.overrides, Path(tmp) / "warm", True)
        summaries, sizes = {}, {}
        for k in range(args.repeat):
            for on in (k % 2 == 0, k % 2 != 0):  # alternate which goes first
                wall, summaries[on], sizes[on] = _run(args.scenario, args.overrides, Path(tmp) / f"{on}{k}", on)
                walls[on].append(wall)
                inside = f", {_SPENT[0]:.2f} s in the scene ({100 * _SPENT[0] / wall:.1f} %)" if on else ""
                print(f"run {k} scene {'on ' if on else 'off'}: {wall:.2f} s wall, {_CPU[on][-1]:.2f} s CPU{inside}, "
                      f"run.mcap {sizes[on] / 1e6:.2f} MB", flush=True)
    on, off = statistics.median(walls[True]), statistics.median(walls[False])
    same = json.dumps(summaries[True], sort_keys=True) == json.dumps(summaries[False], sort_keys=True)
    cpu_on, cpu_off = statistics.median(_CPU[True][1:]), statistics.median(_CPU[False])  # [0]: the warm-up
    print(f"median CPU: scene on {cpu_on:.2f} s, off {cpu_off:.2f} s ({100 * (cpu_on - cpu_off) / cpu_off:+.1f} %)")
    print(f"median wall: scene on {on:.2f} s, off {off:.2f} s: the scene costs {on - off:+.2f} s "
          f"({100 * (on - off) / off:+.1f} % of the scene-off run); log {sizes[True] / 1e6:.2f} MB against "
          f"{sizes[False] / 1e6:.2f} MB; summaries identical: {same}")


if __name__ == "__main__":
    main()
