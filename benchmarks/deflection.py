"""Passes of the error budget's deflection solve per pseudostep, and CPU time, for its three solvers.

Every motion of an emulated pseudostep is deflected cycle by cycle by the wrench of the cycle before
(robot compliance and backlash, ``LabImperfections.specimen_batches``); the monitor solves that fixed
point over the whole motion (``transfer.emulated_monitors._BatchMonitor._load_deflected``):

* ``jacobi``: plain passes until the wrenches agree to 1e-9 N (the reference);
* ``secant``: the same test, with Newton steps on the causal one-row-back model between the passes
  (``transfer.imperfections.deflection``);
* ``fused`` (the shipped setting): the drop test's and the AAR's motions row by row in one compiled call
  (``kernels.deflected_ball``, ``kernels.deflected_probe``), no passes; a motion the kernel cannot
  finish (an AAR row whose geometry needs fcl: ``fallbacks``) and other scenarios get the ``jacobi`` passes.

Each variant runs the CLI in its own process in the same call (``--no-figures --quiet``); the table gives
the deflection solves, passes per pseudostep, the process's CPU time and the largest relative difference
of the run's summary from the ``jacobi`` run's (they solve the same fixed point to 1e-9 N).

    python3 benchmarks/deflection.py [--only droptest aar_12oclock_docking] [--set run.stop_time_s=0.3]
                                     [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from _report import write_report  # benchmarks/_report.py, beside this script
from speed import _largest_relative_difference

ROOT = Path(__file__).resolve().parents[1]
#: Stop times (s) when no --set is given: into the first contact and a little beyond.
DEFAULT_STOP_S = {"droptest": 0.3, "aar_12oclock_docking": 0.5, "aar_12oclock": 0.5}

_DRIVER = """
import json, resource, sys, time
from rpsdt_cosim.transfer import emulated_monitors as em
em._BatchMonitor.deflection_secant = sys.argv[1] == "secant"
em._BatchMonitor.fused = sys.argv[1] == "fused"
solve, spent = em._BatchMonitor._load_deflected, [0.0]
def timed(self, q):
    t0 = time.process_time()
    try:
        return solve(self, q)
    finally:
        spent[0] += time.process_time() - t0
em._BatchMonitor._load_deflected = timed
from rpsdt_cosim.cli import main
try:
    code = main(sys.argv[2:])
except SystemExit as exc:
    code = exc.code if isinstance(exc.code, int) else 1
use = resource.getrusage(resource.RUSAGE_SELF)
c = em.DeflectionCounter
print("BENCH " + json.dumps({"exit": code, "cpu_s": use.ru_utime + use.ru_stime, "solves": c.solves,
                             "passes": c.passes, "fused": c.fused,
                             "fallbacks": c.fused_fallbacks, "deflection_cpu_s": spent[0]}))
"""

VARIANTS = ("jacobi", "secant", "fused")


def _run(scenario: str, variant: str, overrides: list[str], out_dir: Path) -> dict[str, Any]:
    args = [str(ROOT / "scenarios" / f"{scenario}.toml"), "--out", str(out_dir), "--no-figures", "--quiet",
            "--no-supervise"]
    for item in overrides:
        args += ["--set", item]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run([sys.executable, "-c", _DRIVER, variant, *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, check=False)
    report: dict[str, Any] = {"exit": proc.returncode}
    for line in proc.stdout.splitlines():
        if line.startswith("BENCH "):
            report = json.loads(line[6:])
    summary_file = out_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    n = summary.get("n_pseudo_steps") or 0
    report.update({"variant": variant, "pseudosteps": n, "status": summary.get("status", "no summary"),
                   "passes_per_pseudostep": report.get("passes", 0) / n if n else None,
                   "summary": {k: v for k, v in summary.items() if k != "wall_time_s"},
                   "stderr_tail": proc.stderr.strip().splitlines()[-3:] if proc.returncode else []})
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=["droptest", "aar_12oclock_docking"], metavar="NAME")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "deflection.json")
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="rpsdt-deflection-") as tmp:
        for scenario in args.only:
            overrides = args.overrides or [f"run.stop_time_s={DEFAULT_STOP_S.get(scenario, 0.3)}"]
            runs = {v: _run(scenario, v, overrides, Path(tmp) / f"{scenario}-{v}") for v in args.variants}
            for v, r in runs.items():
                r["summary_rel_diff_jacobi"] = (_largest_relative_difference(runs["jacobi"]["summary"], r["summary"])
                                                if "jacobi" in runs else None)
                print(f"  {scenario} {v}: {r['status']}, {r.get('cpu_s')} s CPU", file=sys.stderr)
            rows.append({"scenario": scenario, "overrides": overrides, "runs": list(runs.values())})
    print("cpu = the process's user + system time; passes = Jacobi/secant passes over a motion (0 when fused);")
    print("fallbk = fused solves left to the passes; solve ms = CPU in the deflection solve per pseudostep")
    print(f"{'scenario':<22} {'variant':<7} {'status':<10} {'pseudo':>6} {'solves':>6} {'fused':>6} "
          f"{'fallbk':>6} {'passes':>7} {'per step':>8} {'solve ms':>8} {'cpu s':>8} {'cpu x':>6} "
          f"{'summary vs jacobi':>18}")
    for row in rows:
        base = next((r["cpu_s"] for r in row["runs"] if r["variant"] == "jacobi" and r.get("cpu_s")), None)
        for r in row["runs"]:
            nan = float("nan")
            per = r["passes_per_pseudostep"] if r["passes_per_pseudostep"] is not None else nan
            ratio = r["cpu_s"] / base if base and r.get("cpu_s") else nan
            diff = r["summary_rel_diff_jacobi"] if r["summary_rel_diff_jacobi"] is not None else nan
            solve_ms = 1e3 * r.get("deflection_cpu_s", nan) / r["pseudosteps"] if r["pseudosteps"] else nan
            print(f"{row['scenario']:<22} {r['variant']:<7} {r['status']:<10} {r['pseudosteps']:>6} "
                  f"{r.get('solves', 0):>6} {r.get('fused', 0):>6} {r.get('fallbacks', 0):>6} "
                  f"{r.get('passes', 0):>7} {per:>8.2f} {solve_ms:>8.2f} {r.get('cpu_s') or nan:>8.2f} {ratio:>6.2f} "
                  f"{diff:>18.2e}")
            for line in r["stderr_tail"]:
                print(f"    {line}")
            r.pop("summary", None)
    write_report(args.out, "deflection", results=rows)
    return 0 if all(r["exit"] in (0, 5) for row in rows for r in row["runs"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
