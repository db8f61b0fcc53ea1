"""Test campaigns: sweeps of a scenario's parameters, run on Dask locally or on a cluster.

``rpsdt-cosim sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--workers N] [--quick] [--rank METRIC
[--top K]]`` reads the sweep file (``spec``), expands it into cases and checks each with ``load_scenario``
(``expand``), runs the cases not yet done (``execute``), and writes the table, figures and shortlist
(``results``). See docs/sweeps.md.

Exit codes: 0 every case completed; 1 a case did not complete (it is in the table with its message);
2 a bad sweep file or a case that is not a valid scenario; 130 interrupted (rerun to resume).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import RpsdtError, ScenarioError
from rpsdt_cosim.sweep.execute import CaseRecord, ExecOptions, run_cases
from rpsdt_cosim.sweep.expand import Case, check_cases, clock_aim, design_points, expand
from rpsdt_cosim.sweep.spec import SweepSpec, load_sweep

__all__ = ["Case", "CaseRecord", "ExecOptions", "SweepSpec", "add_parser", "check_cases", "clock_aim",
           "design_points", "expand", "load_sweep", "run_cases", "run_sweep_cli"]


def add_parser(sub: Any) -> None:
    """The ``sweep`` subcommand's arguments (``sub`` is the CLI's subparsers object)."""
    p: argparse.ArgumentParser = sub.add_parser("sweep", help="run a test campaign: a sweep of scenario cases on Dask")
    p.add_argument("sweep", type=Path, help="sweep TOML file")
    p.add_argument("--out", type=Path, default=None, help="sweep folder (default runs/sweeps/<sweep name>/)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local cluster size (default: the machine's cores)")
    p.add_argument("--quick", action="store_true", help="add the sweep's quick overrides (a shortened variant)")
    p.add_argument("--rank", default=None, metavar="METRIC", help="shortlist the cases by this summary metric")
    p.add_argument("--top", type=int, default=None, metavar="K", help="shortlist length (default 10)")
    p.add_argument("--ascending", action="store_true", help="rank lowest first (default highest first)")
    p.add_argument("--retry-failed", action="store_true",
                   help="on resume, rerun cases that ended in error or safe stop")
    p.add_argument("--case-figures", action="store_true", help="also write each case's own figures")
    p.add_argument("--quiet", action="store_true", help="no progress display")


#: sweep.json lists the cases up to this many; a larger sweep's manifest gives their count (each case is
#: rebuilt from its index by the sweep file).
MANIFEST_CASES = 10_000
#: The most cases a sweep runs, unless RPSDT_COSIM_MAX_SWEEP_CASES says otherwise.
MAX_CASES = 1_000_000


def max_cases() -> int:
    text = os.environ.get("RPSDT_COSIM_MAX_SWEEP_CASES", "")
    return int(text) if text.isdigit() else MAX_CASES


def _write_manifest(spec: SweepSpec, cases: Sequence[Case], out_dir: Path, quick: bool) -> None:
    listed = len(cases) <= MANIFEST_CASES
    manifest = {"sweep": spec.name, "sweep_file": str(spec.path.resolve()), "base": str(spec.base),
                "design": spec.design, "seed": spec.seed, "quick": quick, "n_cases": len(cases),
                "cases": [c.as_dict() for c in cases] if listed else "not listed: more than "
                         f"{MANIFEST_CASES}; case_<i> is case i of the sweep file's plan"}
    (out_dir / "sweep.json").write_text(json.dumps(manifest, indent=2) + "\n")


def _report(spec: SweepSpec, records: list[CaseRecord], out_dir: Path, args: argparse.Namespace) -> None:
    from rpsdt_cosim.sweep import figures as sweep_figures
    from rpsdt_cosim.sweep import results

    names = [p.name for p in spec.parameters]
    table = results.results_table(records, names)
    csv, parquet = results.write_table(table, out_dir)
    metric = args.rank or spec.rank
    metrics = list(dict.fromkeys([*spec.metrics, *([metric] if metric else [])]))
    try:
        sweep_figures.write_figures(table, names, metrics, out_dir)
    except Exception as exc:  # figures never hide the campaign's table
        print(f"rpsdt-cosim: warning: sweep figures not written: {exc}", file=sys.stderr)
    print(f"  table: {csv} and {parquet.name}; figures in {out_dir / 'figures'}/")
    spread = results.spread_table(table, metrics)
    if len(spread):
        print("  spread over the completed cases (spread.txt):")
        print("    " + results.write_spread(spread, out_dir).replace("\n", "\n    "))
    if metric:
        short = results.shortlist(table, metric, args.top or spec.top, args.ascending)
        text = results.format_shortlist(short, metric, names)
        results.write_shortlist(short, text, out_dir)
        print(f"  shortlist by {metric} ({'lowest' if args.ascending else 'highest'} first):")
        print("    " + text.replace("\n", "\n    "))


def _check_extra() -> None:
    """The sweep's Dask cluster and tables are an optional extra: say how to install it, not a traceback."""
    import importlib.util

    missing = [name for name in ("dask", "distributed", "pandas", "pyarrow") if importlib.util.find_spec(name) is None]
    if missing:
        raise RpsdtError(f"sweep needs {', '.join(missing)}, the 'sweep' extra: pip install 'rpsdt-cosim[sweep]' "
                         "(in a checkout: pip install -e '.[sweep]')")


def run_sweep_cli(args: argparse.Namespace) -> int:
    """``rpsdt-cosim sweep``: validate, expand, run (resuming), tabulate; returns the exit code."""
    if args.top is not None and args.top < 1:
        raise ScenarioError(f"--top {args.top}: the shortlist needs at least 1 case.")
    _check_extra()
    if args.scheduler:  # before anything is written: a closed port is a typo, not a campaign
        from rpsdt_cosim.sweep.execute import check_scheduler

        check_scheduler(args.scheduler)
    spec = load_sweep(args.sweep)
    cases = expand(spec, quick=args.quick)
    limit = max_cases()
    if cases.n_cases > limit:
        hours = cases.n_cases * 2.0 / 3600.0  # at the ~2 s of the shortest shipped case, on one core
        raise ScenarioError(f"{spec.path}: key 'parameters': the sweep has {cases.n_cases:,} cases, more than the "
                            f"{limit:,} a sweep runs (at 2 s each, {hours:,.0f} core-hours). Vary fewer values, or "
                            "sample the space with design = \"lhs\" and samples = N; RPSDT_COSIM_MAX_SWEEP_CASES "
                            "raises the limit.")
    check_cases(spec, cases)
    out_dir = (args.out or Path("runs") / "sweeps" / (spec.name + ("-quick" if args.quick else ""))).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    _write_manifest(spec, cases, out_dir, args.quick)
    where = args.scheduler or f"a local Dask cluster ({args.workers or 'all'} workers)"
    print(f"rpsdt-cosim: sweep {spec.name}: {len(cases)} cases of {spec.base.name} ({spec.design}) on {where}")
    started = time.perf_counter()
    options = ExecOptions(args.scheduler, args.workers, args.case_figures, args.retry_failed, not args.quiet,
                          spec.name)
    records = run_cases(spec.base, cases, out_dir, options)
    wall = time.perf_counter() - started
    ran = sum(r.ran for r in records)
    failed = [r for r in records if r.status != "completed"]
    print(f"  {ran} ran, {len(records) - ran} already done, {len(failed)} not completed; wall time {wall:.1f} s")
    for rec in failed:
        print(f"  {rec.case.case_id} {rec.case.parameters}: {rec.status}: {rec.message}")
    _report(spec, records, out_dir, args)
    return 1 if failed else 0
