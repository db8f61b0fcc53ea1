"""Wall time, lab time and peak memory of every scenario in ``scenarios/``, each run as the CLI runs it.

Each scenario runs in a fresh subprocess (``rpsdt-cosim SCENARIO --out DIR --no-figures --quiet``), so its
peak resident memory (``getrusage`` of that process) and its wall time include nothing of the others.
The baseline, measured in the same run, is the lab time the run stands for (``estimated_lab_time_s``
of its ``summary.json``): ``lab / wall`` says how many times faster than the lab the scenario ran. With
``--reference`` each scenario runs a second time on the emulator's cycle-by-cycle reference path
(``EmulatedTransfer.vectorised = False``, per-cycle IK), and the table adds the speed-up against it.

``--quick`` runs shortened variants (``run.stop_time_s`` cut to the first contact or so) and turns on
``--reference``; without it the scenarios run at full fidelity, as shipped. Campaign files (a
``[sweep]`` table) are not scenarios and are skipped. Prints a table, writes
``benchmarks/results/scenarios[_quick].json``.

    python3 benchmarks/scenarios.py [--quick] [--reference] [--only NAME ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _report import write_report  # benchmarks/_report.py, beside this script

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"

#: Stop times (s) of the ``--quick`` variants: into the first contact phase and a little beyond.
QUICK_STOP_S = {"droptest": 0.20, "droptest_ideal_spring": 0.30, "aar_12oclock": 0.30}
QUICK_FRACTION = 0.25  # of [run].stop_time_s, for a scenario not listed above

# Runs the CLI in this subprocess and reports its own peak memory; argv[1] says which transfer path.
_DRIVER = """
import json, resource, sys
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
if sys.argv[1] == "reference":
    EmulatedTransfer.vectorised = False
    EmulatedTransfer.per_cycle_ik = True
from rpsdt_cosim.cli import main
try:
    code = main(sys.argv[2:])
except SystemExit as exc:
    code = exc.code if isinstance(exc.code, int) else 1
print("BENCH " + json.dumps({"exit": code, "max_rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def _scenarios(only: list[str]) -> list[tuple[Path, dict[str, Any]]]:
    found = []
    for path in sorted(SCENARIOS.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        if "sweep" in data:  # a campaign over a base scenario, not a scenario
            continue
        if only and path.stem not in only:
            continue
        found.append((path, data))
    return found


def _run(path: Path, overrides: list[str], path_kind: str, out_dir: Path) -> dict[str, Any]:
    args = [str(path), "--out", str(out_dir), "--no-figures", "--quiet"]
    for item in overrides:
        args += ["--set", item]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _DRIVER, path_kind, *args], capture_output=True, text=True,
                          cwd=ROOT, check=False)
    wall = time.perf_counter() - t0
    report: dict[str, Any] = {"exit": proc.returncode, "max_rss_kb": None}
    for line in proc.stdout.splitlines():
        if line.startswith("BENCH "):
            report = json.loads(line[6:])
    summary_file = out_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    return {
        "path": path_kind,
        "exit": report["exit"],
        "status": summary.get("status", "no summary"),
        "process_wall_s": wall,
        "run_wall_s": summary.get("wall_time_s"),
        "sim_time_s": summary.get("sim_time_s"),
        "n_steps": summary.get("n_steps"),
        "n_pseudo_steps": summary.get("n_pseudo_steps"),
        "lab_time_s": summary.get("estimated_lab_time_s"),
        "peak_rss_mb": None if report["max_rss_kb"] is None else report["max_rss_kb"] / 1024.0,
        "stderr_tail": proc.stderr.strip().splitlines()[-3:] if proc.returncode else [],
    }


def _ratio(numerator: float | None, denominator: float | None) -> float | None:
    return None if not numerator or not denominator else numerator / denominator


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shortened variants (and --reference)")
    parser.add_argument("--reference", action="store_true", help="also time the cycle-by-cycle reference path")
    parser.add_argument("--only", nargs="*", default=[], metavar="NAME", help="scenario stems to run")
    parser.add_argument("--out", type=Path, default=None, help="JSON file (default benchmarks/results/...)")
    args = parser.parse_args(argv)
    reference = args.reference or args.quick
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="rpsdt-bench-") as tmp:
        for path, data in _scenarios(args.only):
            overrides: list[str] = []
            if args.quick:
                stop = QUICK_STOP_S.get(path.stem, QUICK_FRACTION * float(data.get("run", {}).get("stop_time_s", 1.0)))
                overrides.append(f"run.stop_time_s={stop}")
            row: dict[str, Any] = {"scenario": path.stem, "overrides": overrides}
            row["fast"] = _run(path, overrides, "vectorised", Path(tmp) / f"{path.stem}-fast")
            if reference:
                row["reference"] = _run(path, overrides, "reference", Path(tmp) / f"{path.stem}-ref")
            fast = row["fast"]
            row["lab_over_wall"] = _ratio(fast["lab_time_s"], fast["run_wall_s"])
            if reference:
                row["speedup_vs_reference"] = _ratio(row["reference"]["run_wall_s"], fast["run_wall_s"])
            rows.append(row)
            print(f"  {path.stem}: {fast['status']} in {fast['run_wall_s']} s", file=sys.stderr)
    mode = "quick" if args.quick else "full fidelity"
    print(f"scenarios ({mode}); wall = the run's own wall_time_s, process = with interpreter start-up")
    print(f"{'scenario':<24} {'status':<10} {'wall s':>8} {'process s':>9} {'pseudo':>7} {'lab s':>10} "
          f"{'lab/wall':>9} {'peak MB':>8} {'ref wall s':>10} {'speed-up':>8}")
    for row in rows:
        f = row["fast"]
        r = row.get("reference", {})

        def num(value: Any, fmt: str) -> str:
            return format(value, fmt) if isinstance(value, int | float) else "-"

        print(f"{row['scenario']:<24} {f['status']:<10} {num(f['run_wall_s'], '8.2f')} "
              f"{num(f['process_wall_s'], '9.2f')} {num(f['n_pseudo_steps'], '7d')} {num(f['lab_time_s'], '10.1f')} "
              f"{num(row['lab_over_wall'], '9.0f')} {num(f['peak_rss_mb'], '8.0f')} "
              f"{num(r.get('run_wall_s'), '10.2f')} {num(row.get('speedup_vs_reference'), '8.1f')}")
        for line in f["stderr_tail"]:
            print(f"    {line}")
    out = args.out or ROOT / "benchmarks" / "results" / f"scenarios{'_quick' if args.quick else ''}.json"
    write_report(out, "scenarios", mode=mode, results=rows)
    return 0 if all(row["fast"]["exit"] in (0, 5) for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
