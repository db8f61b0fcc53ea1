"""Where an emulated pseudostep's time goes: compiled kernels, numpy's noise draws, and the Python around them.

A scenario is run once (to ``--stop`` s, figures off) with the emulated lab's ``set_trial`` and
``end_contact_phase`` calls recorded: the trials the master really asked for. They are then replayed on a
fresh lab built from the same scenario, the first ``--skip`` of them (a contact phase's approach, the first
calls) untimed, the rest timed per ``set_trial`` (wall, ``time.perf_counter``), with every call of a
compiled kernel (``rpsdt_cosim.kernels``) and of the sensor's noise draws (``FtSensor.stream_inputs``)
timed inside it. What is left is the Python between them; the planning and the motion's execution are also
timed whole, with the Python inside each. The table is per ``set_trial``; the lab time a
pseudostep stands for comes from the replayed readings, so lab/wall is the emulation's speed-up over the lab.

    python3 benchmarks/pseudostep_split.py [--scenario scenarios/aar_12oclock.toml] [--stop 4.0] [--out FILE]

Run it with the kernels' cache warm (a run of the scenario beforehand), on a quiet machine.
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from _report import write_report  # benchmarks/_report.py, beside this script

from rpsdt_cosim.kernels import _jit
from rpsdt_cosim.runner import run_scenario
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.transfer.controller import RsiControllerEmulator
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.protocol import TrialDemand
from rpsdt_cosim.transfer.sensor import FtSensor

ROOT = Path(__file__).resolve().parents[1]
DRAWS = "noise draws (numpy)"


def _record(scenario: Path, overrides: list[str]) -> list[TrialDemand | None]:
    """The run's transfer calls in order: each trial demand, None for an end of a contact phase."""
    calls: list[TrialDemand | None] = []
    set_trial, end = EmulatedTransfer.set_trial, EmulatedTransfer.end_contact_phase

    def recording_set(self: EmulatedTransfer, demand: TrialDemand) -> None:
        calls.append(demand)
        set_trial(self, demand)

    def recording_end(self: EmulatedTransfer) -> float:
        calls.append(None)
        return end(self)

    EmulatedTransfer.set_trial = recording_set  # type: ignore[method-assign]
    EmulatedTransfer.end_contact_phase = recording_end  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as folder:
            run_scenario(load_scenario(scenario, overrides), Path(folder) / "run",
                         figures=False, progress=False)
    finally:
        EmulatedTransfer.set_trial, EmulatedTransfer.end_contact_phase = set_trial, end  # type: ignore[method-assign]
    return calls


class _Clock:
    """Time spent per kernel (or the draws), per stage of a pseudostep, and in those parts within each stage."""

    def __init__(self) -> None:
        self.spent: collections.Counter[str] = collections.Counter()
        self.counts: collections.Counter[str] = collections.Counter()
        self.stages: collections.Counter[str] = collections.Counter()
        self.inside: collections.Counter[str] = collections.Counter()  # kernels and draws within each stage
        self.stage = ""

    def clear(self) -> None:
        for counter in (self.spent, self.counts, self.stages, self.inside):
            counter.clear()

    def part(self, name_of: Callable[..., str], call: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any) -> Any:
            started = time.perf_counter()
            try:
                return call(*args)
            finally:
                name, took = name_of(*args), time.perf_counter() - started
                self.spent[name] += took
                self.counts[name] += 1
                if self.stage:
                    self.inside[self.stage] += took

        return timed

    def around(self, name: str, call: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            outer, self.stage = self.stage, name
            started = time.perf_counter()
            try:
                return call(*args, **kwargs)
            finally:
                self.stages[name] += time.perf_counter() - started
                self.stage = outer

        return timed


#: The stages timed whole: each robot's planning, and the motion's execution (controller, specimens, sensor,
#: SSLC check, joint loads), whose Python is what fusing its kernels into one could save.
STAGES = {"planning": (EmulatedTransfer, "_plan"), "execution": (RsiControllerEmulator, "execute_batch")}


def _replay(scenario: Path, calls: list[TrialDemand | None], skip: int) -> dict[str, Any]:
    transfer = build_transfer(load_scenario(scenario, []))
    if not isinstance(transfer, EmulatedTransfer):
        raise SystemExit(f"{scenario} does not use the emulated transfer system")
    transfer.setup()
    clock = _Clock()
    kernel_call, draws = _jit._LazyKernel.__call__, FtSensor.stream_inputs
    staged = {name: getattr(owner, attr) for name, (owner, attr) in STAGES.items()}
    _jit._LazyKernel.__call__ = clock.part(lambda k, *_: k._fn.__name__, kernel_call)  # type: ignore[method-assign]
    FtSensor.stream_inputs = clock.part(lambda *_: DRAWS, draws)  # type: ignore[method-assign]
    for name, (owner, attr) in STAGES.items():
        setattr(owner, attr, clock.around(name, staged[name]))
    total, lab_s, n = 0.0, 0.0, 0
    try:
        for i, demand in enumerate(calls):
            if demand is None:
                transfer.end_contact_phase()
                continue
            if i == skip:
                clock.clear()
            started = time.perf_counter()
            transfer.set_trial(demand)
            if i >= skip:
                total += time.perf_counter() - started
                lab_s += transfer.get_daq().lab_time_s
                n += 1
    finally:
        _jit._LazyKernel.__call__, FtSensor.stream_inputs = kernel_call, draws  # type: ignore[method-assign]
        for name, (owner, attr) in STAGES.items():
            setattr(owner, attr, staged[name])
    if n == 0:
        raise SystemExit(f"{scenario}: no pseudostep after the first {skip}; run longer (--stop) or skip fewer")
    parts = {name: {"ms": 1e3 * t / n, "calls_per_pseudostep": clock.counts[name] / n}
             for name, t in clock.spent.most_common()}
    stages = {name: {"ms": 1e3 * clock.stages[name] / n,
                     "python_ms": 1e3 * (clock.stages[name] - clock.inside[name]) / n} for name in STAGES}
    return {"scenario": scenario.name, "pseudosteps": n, "wall_ms": 1e3 * total / n, "lab_s": lab_s / n,
            "parts": parts, "python_ms": 1e3 * (total - sum(clock.spent.values())) / n, "stages": stages}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, nargs="+",
                        default=[ROOT / "scenarios" / "droptest.toml", ROOT / "scenarios" / "aar_12oclock.toml"])
    parser.add_argument("--stop", type=float, default=None, help="run to this time (s; default the scenario's)")
    parser.add_argument("--skip", type=int, default=50, help="untimed first trials (default 50)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "pseudostep_split.json")
    args = parser.parse_args(argv)
    rows = []
    for scenario in args.scenario:
        overrides = [f"run.stop_time_s={args.stop}"] if args.stop is not None else []
        rows.append(_replay(scenario, _record(scenario, overrides), args.skip))
    for r in rows:
        print(f"{r['scenario']}: {r['pseudosteps']} pseudosteps, {r['wall_ms']:.3f} ms each (wall), "
              f"lab/wall {r['lab_s'] / (1e-3 * r['wall_ms']):.0f}")
        for name, part in r["parts"].items():
            print(f"  {name:<28} {part['ms']:7.3f} ms  ({part['calls_per_pseudostep']:.2f} calls)")
        print(f"  {'Python between them':<28} {r['python_ms']:7.3f} ms")
        for name, stage in r["stages"].items():
            print(f"  stage {name:<22} {stage['ms']:7.3f} ms, of it Python {stage['python_ms']:.3f} ms")
    write_report(args.out, "pseudostep_split", rows=rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
