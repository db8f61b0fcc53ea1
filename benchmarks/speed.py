"""Side-by-side wall time of scenarios: compiled kernels, their numpy reference, a cold start, another tree.

Every variant runs the CLI in its own process (``--no-figures --quiet --no-supervise``) in the same call
of this script, so the ratios compare runs on the same machine under the same load:

* ``kernels``: this tree as shipped, with the numba cache as it is: run each scenario once beforehand (to its
  first contact is enough) so that it is warm, or this variant pays the compile too;
* ``numpy``: this tree with ``RPSDT_COSIM_KERNELS=0`` (the numpy reference paths the kernels are tested
  against); its summary is the kernels' to rounding (the table gives the largest relative difference:
  the controller kernel runs the cycle-by-cycle recursion where numpy uses its closed form, the IK kernel
  forms the chord step without BLAS; ~1e-10 on the drop test, the passes' 1e-9 N tolerance amplified);
* ``cold``: this tree with an empty numba cache (``NUMBA_CACHE_DIR`` a fresh folder): the first run after
  install, which compiles the kernels, the longest in a worker process beside the run
  (``rpsdt_cosim.kernels.warmup``; its CPU and memory are the "child" columns, with the drop test's
  forked reference experiment);
* ``cold_serial``: the same with ``RPSDT_COSIM_WARMUP=0``: every kernel compiled in the run's process;
* ``plain``: this tree, warm, with the ``--plain KEY=VALUE`` overrides on top (e.g. the error budget off and
  the hold coupling, to come closer to what an older tree computes);
* ``against``: another checkout (``--against PATH``, e.g. ``git worktree add /tmp/old 003d360``), running
  *its own* copy of the scenario with its own package and FMUs. Its physics may differ from this tree's:
  the table shows its pseudosteps and lab time beside the wall time.

    python3 benchmarks/speed.py [--only droptest aar_12oclock] [--set run.stop_time_s=1.2] [--against PATH]
                                [--variants kernels numpy cold cold_serial plain against]
                                [--plain KEY=VALUE ...] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _report import write_report  # benchmarks/_report.py, beside this script

ROOT = Path(__file__).resolve().parents[1]

_DRIVER = """
import json, resource, sys
from rpsdt_cosim.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code if isinstance(exc.code, int) else 1
use, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
print("BENCH " + json.dumps({"exit": code, "max_rss_kb": use.ru_maxrss, "cpu_s": use.ru_utime + use.ru_stime,
                             "children_cpu_s": kids.ru_utime + kids.ru_stime, "children_max_rss_kb": kids.ru_maxrss}))
"""


def _run(tree: Path, scenario: str, overrides: list[str], out_dir: Path, env_extra: dict[str, str]) -> dict[str, Any]:
    args = [str(tree / "scenarios" / f"{scenario}.toml"), "--out", str(out_dir), "--no-figures", "--quiet"]
    if (tree / "src" / "rpsdt_cosim" / "supervise.py").exists():
        args.append("--no-supervise")
    for item in overrides:
        args += ["--set", item]
    env = {**os.environ, "PYTHONPATH": str(tree / "src"), **env_extra}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _DRIVER, *args], capture_output=True, text=True, cwd=tree,
                          env=env, check=False)
    wall = time.perf_counter() - t0
    report: dict[str, Any] = {"exit": proc.returncode, "max_rss_kb": None, "cpu_s": None, "children_cpu_s": None,
                              "children_max_rss_kb": None}
    for line in proc.stdout.splitlines():
        if line.startswith("BENCH "):
            report = json.loads(line[6:])
    summary_file = out_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else {}
    return {"exit": report["exit"], "status": summary.get("status", "no summary"), "process_wall_s": wall,
            "run_wall_s": summary.get("wall_time_s"), "process_cpu_s": report["cpu_s"],
            "children_cpu_s": report["children_cpu_s"],
            "children_peak_rss_mb": None if report["children_max_rss_kb"] is None
            else report["children_max_rss_kb"] / 1024.0,
            "n_pseudo_steps": summary.get("n_pseudo_steps"),
            "lab_time_s": summary.get("estimated_lab_time_s"),
            "peak_rss_mb": None if report["max_rss_kb"] is None else report["max_rss_kb"] / 1024.0,
            "summary": {k: v for k, v in summary.items() if k != "wall_time_s"},
            "stderr_tail": proc.stderr.strip().splitlines()[-3:] if proc.returncode else []}


def _largest_relative_difference(a: dict[str, Any], b: dict[str, Any]) -> float | None:
    """The largest |a - b| / max(|a|, |b|) over the numeric leaves both summaries have (0 for equal ones)."""
    if not a or not b:
        return None
    worst = 0.0

    def walk(x: Any, y: Any) -> None:
        nonlocal worst
        if isinstance(x, dict) and isinstance(y, dict):
            for key in x.keys() & y.keys():
                walk(x[key], y[key])
        elif isinstance(x, list) and isinstance(y, list) and len(x) == len(y):
            for u, v in zip(x, y, strict=True):
                walk(u, v)
        elif isinstance(x, int | float) and isinstance(y, int | float) and x != y:
            worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
        elif x != y:
            worst = max(worst, 1.0)

    walk(a, b)
    return worst


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=["droptest", "aar_12oclock"], metavar="NAME")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="applied to every variant (e.g. run.stop_time_s=1.2)")
    parser.add_argument("--against", type=Path, default=None, help="another checkout (its own scenarios)")
    parser.add_argument("--variants", nargs="*", default=["kernels", "numpy", "cold", "against"],
                        choices=["kernels", "numpy", "cold", "cold_serial", "plain", "against"])
    parser.add_argument("--plain", action="append", default=[], metavar="KEY=VALUE",
                        help="the plain variant's own overrides (this tree only)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "speed.json")
    args = parser.parse_args(argv)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="rpsdt-speed-") as tmp:
        for scenario in args.only:
            row: dict[str, Any] = {"scenario": scenario, "overrides": args.overrides}
            for variant in args.variants:
                if variant == "against" and args.against is None:
                    continue
                overrides = args.overrides + (args.plain if variant == "plain" else [])
                tree = args.against.resolve() if variant == "against" else ROOT
                env: dict[str, str] = {}
                if variant == "numpy":
                    env["RPSDT_COSIM_KERNELS"] = "0"
                if variant in ("cold", "cold_serial"):
                    env["NUMBA_CACHE_DIR"] = str(Path(tmp) / f"numba-cache-{scenario}-{variant}")
                if variant == "cold_serial":  # every kernel compiled in the run's own process, one by one
                    env["RPSDT_COSIM_WARMUP"] = "0"
                row[variant] = _run(tree, scenario, overrides, Path(tmp) / f"{scenario}-{variant}", env)
                print(f"  {scenario} {variant}: {row[variant]['status']} in {row[variant]['run_wall_s']} s",
                      file=sys.stderr)
            for key, name in (("run_wall_s", "ratio_to_kernels"), ("process_cpu_s", "cpu_ratio_to_kernels")):
                base = row.get("kernels", {}).get(key)
                for variant in args.variants:
                    other = row.get(variant, {}).get(key)
                    row.setdefault(name, {})[variant] = other / base if base and other else None
            for other in ("numpy", "against"):  # against: meaningful where the other tree has the same physics
                if "kernels" in row and other in row:
                    row[f"summary_rel_diff_{other}"] = _largest_relative_difference(row["kernels"]["summary"],
                                                                                    row[other]["summary"])
            rows.append(row)
    print("wall = the run's own wall_time_s; cpu = the process's user + system time (steadier on a shared "
          "machine); ratios = variant / kernels, same machine, same call")
    print(f"{'scenario':<22} {'variant':<8} {'status':<10} {'wall s':>8} {'cpu s':>8} {'pseudo':>7} "
          f"{'lab/wall':>9} {'peak MB':>8} {'wall x':>7} {'cpu x':>7} {'child cpu s':>11} {'child MB':>8}")

    def num(value: Any, fmt: str) -> str:
        return format(value, fmt) if isinstance(value, int | float) else "-"

    for row in rows:
        for variant in args.variants:
            r = row.get(variant)
            if r is None:
                continue
            lab_wall = r["lab_time_s"] / r["run_wall_s"] if r["lab_time_s"] and r["run_wall_s"] else None
            print(f"{row['scenario']:<22} {variant:<8} {r['status']:<10} {num(r['run_wall_s'], '8.2f')} "
                  f"{num(r['process_cpu_s'], '8.2f')} {num(r['n_pseudo_steps'], '7d')} {num(lab_wall, '9.0f')} "
                  f"{num(r['peak_rss_mb'], '8.0f')} {num(row['ratio_to_kernels'].get(variant), '7.2f')} "
                  f"{num(row['cpu_ratio_to_kernels'].get(variant), '7.2f')} {num(r['children_cpu_s'], '11.2f')} "
                  f"{num(r['children_peak_rss_mb'], '8.0f')}")
            for line in r["stderr_tail"]:
                print(f"    {line}")
        for other in ("numpy", "against"):
            if f"summary_rel_diff_{other}" in row:
                print(f"{row['scenario']:<22} summaries kernels vs {other}: largest relative difference "
                      f"{row[f'summary_rel_diff_{other}']}")
    for row in rows:
        for variant in args.variants:
            row.get(variant, {}).pop("summary", None)
    write_report(args.out, "speed", results=rows)
    return 0 if all(row[v]["exit"] in (0, 5) for row in rows for v in args.variants if v in row) else 1


if __name__ == "__main__":
    raise SystemExit(main())
