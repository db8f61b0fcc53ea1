"""What every benchmark script writes besides its table: the JSON report, with the machine it ran on."""

from __future__ import annotations

import json
import platform
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def write_report(path: Path, benchmark: str, **fields: Any) -> None:
    """Write ``{"benchmark", "python", "machine", **fields}`` as JSON to ``path`` and say where."""
    report = {"benchmark": benchmark, "python": sys.version.split()[0], "machine": platform.machine(), **fields}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n")
    print(f"written {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
