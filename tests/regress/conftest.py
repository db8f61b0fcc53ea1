"""Helpers of the regression tests: run ``rpsdt-cosim regress`` in-process and read its table."""

from __future__ import annotations

import re
from pathlib import Path

from rpsdt_cosim.cli import main


def regress(*args: object) -> int:
    return main(["regress", *(str(a) for a in args)])


def results(table: Path) -> dict[str, str]:
    """metric name -> "pass" / "FAIL" from a written regress.txt."""
    rows = {}
    for line in table.read_text().splitlines()[2:]:
        cells = re.split(r"\s{2,}", line.strip())
        rows[cells[1]] = cells[-1]
    return rows
