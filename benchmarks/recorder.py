"""CPU time the run log's recorder costs per record of the drop test's free phase.

One record is what ``Master._record`` writes per recorded step: ``/substructure/plate`` (t and five
outputs) and ``/contact`` (phase, gap, contact index, the zero wrench). ``RunRecorder`` writes N records
into a temporary file (encoding, chunks of 64 KB, compression, the summary at close); the cost is the
process CPU time per record (``time.process_time``, steadier than wall time on a shared machine), the
fastest of R runs; ``no recorder`` is the loop alone (the messages built and dropped), to subtract.
``--against PATH`` times another checkout's package the same way in a subprocess,
alternating with this tree's runs so that both see the same load, and gives the ratio.

    python3 benchmarks/recorder.py [--records N] [--repeats R] [--against PATH] [--out FILE]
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
NO_RECORDER = "no recorder"
COMPRESSIONS = ("zstd", "lz4", "none", NO_RECORDER)
NS_PER_TICK = 1000  # 1 us ticks; h_s = 10 us


class _NoRecorder:
    """The loop's own cost: the messages built as the master builds them, and dropped."""

    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        pass

    def __enter__(self) -> _NoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def _time_once(records: int, compression: str) -> float:
    """CPU microseconds per record, the file created, written and closed (``"no recorder"``: the loop)."""
    from rpsdt_cosim.recording.writer import RunRecorder

    names = ("z", "v", "a", "F_z", "E")
    with tempfile.TemporaryDirectory() as tmp:
        started = time.process_time()
        rec: Any = _NoRecorder() if compression == NO_RECORDER else \
            RunRecorder(Path(tmp) / "run.mcap", {"scenario": "bench"}, compression=compression)
        with rec:
            for i in range(records):
                t = i * 1e-4
                values = [0.205 - 4.905 * t * t, -9.81 * t, -9.81, 0.0, 6.5 * 9.81 * 0.205]
                msg: dict[str, Any] = {"t": t}
                msg.update(zip(names, values, strict=True))
                rec.write("/substructure/plate", i * 100 * NS_PER_TICK, msg)
                rec.write("/contact", i * 100 * NS_PER_TICK, {"t": t, "phase": "free", "gap_m": 0.05 - 1e-6 * i,
                                                              "contact_index": 0, "wrench_b_sim": [0.0] * 6})
        return 1e6 * (time.process_time() - started) / records


def _against(tree: Path, records: int, compression: str) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    proc = subprocess.run([sys.executable, __file__, "--emit", compression, "--records", str(records)],
                          capture_output=True, text=True, env=env, check=False)
    for line in proc.stdout.splitlines():
        if line.startswith("RECORDER "):
            return float(line.split()[1])
    raise SystemExit(f"--against {tree}: no result ({proc.stderr.strip().splitlines()[-1:]})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--records", type=int, default=20_000, help="records per run (default 20000)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per case; the fastest counts")
    parser.add_argument("--against", type=Path, default=None, help="another checkout, alternated with this one")
    parser.add_argument("--emit", choices=COMPRESSIONS, help=argparse.SUPPRESS)  # --against's subprocess
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "recorder.json")
    args = parser.parse_args(argv)
    if args.emit:
        print(f"RECORDER {_time_once(args.records, args.emit)}")
        return 0
    rows: dict[str, dict[str, float]] = {}
    for compression in COMPRESSIONS:
        here, there = [], []
        for _ in range(args.repeats):
            here.append(_time_once(args.records, compression))
            if args.against is not None and compression != NO_RECORDER:
                there.append(_against(args.against.resolve(), args.records, compression))
        row = {"this_us_per_record": min(here)}
        if there:
            row["against_us_per_record"] = min(there)
            row["ratio"] = min(there) / min(here)
        rows[compression] = row
    print(f"CPU per record (two messages), fastest of {args.repeats} runs of {args.records} records")
    print(f"  {'compression':<12} {'this us':>9}" + (f" {'against us':>11} {'ratio':>7}" if args.against else ""))
    for compression, row in rows.items():
        line = f"  {compression:<12} {row['this_us_per_record']:9.2f}"
        if "ratio" in row:
            line += f" {row['against_us_per_record']:11.2f} {row['ratio']:7.2f}"
        print(line)
    print()
    write_report(args.out, "recorder", records=args.records, repeats=args.repeats,
                 against=str(args.against) if args.against else None, per_record=rows)
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
