#!/usr/bin/env python3
"""Write ``src/rpsdt_cosim/kernels/signatures.json``: the kernels each emulated specimen kind calls.

For each specimen kind, a short run of its scenarios (to past the first contact) in a fresh process with
an empty numba cache notes every kernel called from Python in the order of first calls, its first call's CPU time
(its compile, with
the kernels it calls that were not compiled before) and the argument types it was compiled for. The file
is what ``rpsdt_cosim.kernels.warmup`` hands to its worker on a cold start. Rerun it after changing a
kernel's arguments (``tests/kernels/test_warmup.py`` says when):

    python3 tools/kernel_signatures.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Per specimen kind, the scenarios whose first contact calls its kernels, and how far to run them (s).
CASES = {
    "tennis_ball": [("scenarios/droptest.toml", 0.25)],
    "probe_drogue": [("scenarios/aar_12oclock.toml", 0.5), ("scenarios/aar_12oclock_docking.toml", 0.5)],
}


def _child(scenario: str, stop_s: float) -> None:
    from rpsdt_cosim.cli import main
    from rpsdt_cosim.kernels.warmup import recorded_calls

    with tempfile.TemporaryDirectory() as folder, recorded_calls() as rows:
        main(["run", str(ROOT / scenario), "--set", f"run.stop_time_s={stop_s}", "--no-supervise", "--no-figures",
              "--quiet", "--out", str(Path(folder) / "run")])
    print("ROWS " + json.dumps(list(rows.values())))


def main() -> int:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        _child(sys.argv[2], float(sys.argv[3]))
        return 0
    out: dict[str, list[dict[str, object]]] = {}
    for kind, cases in CASES.items():
        merged: dict[str, dict[str, object]] = {}
        for scenario, stop_s in cases:
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, NUMBA_CACHE_DIR=cache, RPSDT_COSIM_WARMUP="0")
                done = subprocess.run([sys.executable, __file__, "--child", scenario, str(stop_s)], env=env,
                                      capture_output=True, text=True, check=True)
            rows = json.loads(done.stdout.split("ROWS ", 1)[1])
            for row in rows:
                known = merged.setdefault(row["kernel"], row)
                known["signatures"] = sorted(set(known["signatures"]) | set(row["signatures"]))  # type: ignore[call-overload]
        out[kind] = list(merged.values())  # first-call order (the worker's share depends on it)
        for row in out[kind]:
            print(f"{kind:13s} {row['kernel']:55s} {row['compile_s']:6.2f} s  {len(row['signatures'])} signature(s)")  # type: ignore[arg-type]
    target = ROOT / "src" / "rpsdt_cosim" / "kernels" / "signatures.json"
    target.write_text(json.dumps(out, indent=1) + "\n")
    print(f"written {target.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
