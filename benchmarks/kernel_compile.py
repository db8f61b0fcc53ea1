"""What the first run on a machine pays to compile each numba kernel (the cold start of ``speed.py``, by kernel).

A short run of a scenario records the arguments of each kernel's first call; then each kernel is compiled
alone in a fresh process with an empty numba cache (``NUMBA_CACHE_DIR`` a new folder) and that first
call's CPU time is reported, after numba's own start-up (a trivial function compiled first). A kernel's
time includes the kernels it calls, so the column does not add up to a run's cold start; ``speed.py
--variants kernels cold`` gives that, as a ratio to the warm run in the same call. Baseline: the fastest
kernel in the same call.

    python3 benchmarks/kernel_compile.py [--scenario scenarios/droptest.toml] [--stop 0.25]
"""

from __future__ import annotations

import argparse
import importlib
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _report import write_report  # benchmarks/_report.py, beside this script

ROOT = Path(__file__).resolve().parents[1]


def _capture(scenario: Path, stop_s: float, out: Path) -> None:
    """Run the scenario to ``stop_s`` and pickle each kernel's first arguments to ``out``."""
    from rpsdt_cosim.cli import main
    from rpsdt_cosim.kernels import _jit

    captured: dict[str, bytes] = {}
    call = _jit._LazyKernel.__call__

    def recording(self: Any, *args: Any) -> Any:
        key = f"{self._fn.__module__}:{self._fn.__name__}"
        captured.setdefault(key, pickle.dumps(args))
        return call(self, *args)

    _jit._LazyKernel.__call__ = recording  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as folder:
        main(["run", str(scenario), "--set", f"run.stop_time_s={stop_s}", "--no-supervise", "--no-figures",
              "--quiet", "--out", str(Path(folder) / "run")])
    out.write_bytes(pickle.dumps(captured))


def _compile_one(args_file: Path, key: str) -> float:
    """CPU seconds of ``key``'s first call in this (fresh) process, after numba's own start-up."""
    import numba

    numba.njit(lambda x: x + 1)(1)
    args = pickle.loads(pickle.loads(args_file.read_bytes())[key])
    module, name = key.split(":")
    kernel = getattr(importlib.import_module(module), name)
    start = time.process_time()
    kernel(*args)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "droptest.toml")
    parser.add_argument("--stop", type=float, default=0.25, help="simulated seconds of the capturing run")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "kernel_compile.json")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--capture", nargs=3, help=argparse.SUPPRESS)
    opts = parser.parse_args()
    if opts.capture:
        _capture(Path(opts.capture[0]), float(opts.capture[1]), Path(opts.capture[2]))
        return
    if opts.child:
        print(f"{_compile_one(Path(opts.child[0]), opts.child[1]):.3f}")
        return
    with tempfile.TemporaryDirectory() as folder:
        args_file = Path(folder) / "args.pkl"
        # The capture in a process of its own, so this one never imports numba's compiled kernels.
        subprocess.run([sys.executable, __file__, "--capture", str(opts.scenario), str(opts.stop), str(args_file)],
                       check=True, capture_output=True)
        keys = list(pickle.loads(args_file.read_bytes()))
        rows = []
        for key in keys:
            with tempfile.TemporaryDirectory() as cache:
                done = subprocess.run([sys.executable, __file__, "--child", str(args_file), key],
                                      env=dict(os.environ, NUMBA_CACHE_DIR=cache), capture_output=True, text=True)
            seconds = float(done.stdout.split()[-1]) if done.returncode == 0 else float("nan")
            rows.append({"kernel": key.replace("rpsdt_cosim.kernels.", ""), "compile_cpu_s": seconds})
            print(f"  {rows[-1]['kernel']}: {seconds:.2f} s", flush=True)
    fastest = min(r["compile_cpu_s"] for r in rows)
    print(f"first-call compile of each kernel ({opts.scenario.name} to {opts.stop} s), fresh process and cache")
    print(f"{'kernel':48s} {'cpu s':>8s} {'x fastest':>10s}")
    for r in rows:
        print(f"{r['kernel']:48s} {r['compile_cpu_s']:8.2f} {r['compile_cpu_s'] / fastest:10.1f}")
    write_report(opts.out, "kernel_compile", scenario=str(opts.scenario), stop_s=opts.stop, kernels=rows)

if __name__ == "__main__":
    main()
