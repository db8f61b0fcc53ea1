"""Campaign results: the table of every case (CSV and Parquet), figures, and a ranked shortlist.

Outputs in the sweep folder: ``results.csv`` and ``results.parquet`` (one row per case: ``case``, the
parameters, ``status``, ``exit_code``, ``message``, and every scalar of its ``summary.json``, among them
``estimated_lab_time_s``), ``figures/metric_<metric>.png`` (a metric against each parameter),
``figures/clock_polar.png`` (clock sweeps: peak contact force and drogue pitch against hit position),
``spread.csv`` and ``spread.txt`` (each ``[results] metrics`` entry over the completed cases: count, min,
median, mean, standard deviation, max; a true/false metric as the share of cases where it is true), and
with ``--rank``: ``shortlist.csv`` and ``shortlist.txt``.

The spread is what a campaign over ``transfer.errors.seed`` is for: the emulated lab's drawn errors
make one run one sample, and the spread says what a lab day can expect.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario.schema import close_match_hint
from rpsdt_cosim.sweep.execute import CaseRecord

_NOT_METRICS = ("scenario", "status", "message")
#: Metrics drawn as radii against hit position: each is >= 0 by definition (a magnitude), as a radius must be.
POLAR_METRICS = (("peak_contact_force_n", "peak contact force (N)"),
                 ("drogue_max_abs_pitch_change_deg", "drogue max |pitch change| (deg)"))


def results_table(records: Sequence[CaseRecord], parameters: Sequence[str]) -> pd.DataFrame:
    """One row per case: id, parameter values, status, exit code, message, scalar summary metrics."""
    rows = []
    for rec in records:
        row: dict[str, Any] = {"case": rec.case.case_id}
        row.update({name: rec.case.parameters.get(name) for name in parameters})
        row.update({"status": rec.status, "exit_code": rec.exit_code, "message": rec.message})
        for key, value in rec.summary.items():
            if key not in _NOT_METRICS and isinstance(value, (int, float, bool, str)) and key not in row:
                row[key] = value
        rows.append(row)
    return pd.DataFrame(rows)


def write_table(table: pd.DataFrame, out_dir: Path) -> tuple[Path, Path]:
    """``results.csv`` and ``results.parquet`` (pyarrow) in ``out_dir``."""
    csv, parquet = out_dir / "results.csv", out_dir / "results.parquet"
    table.to_csv(csv, index=False)
    table.to_parquet(parquet, index=False)
    return csv, parquet


def shortlist(table: pd.DataFrame, metric: str, top: int, ascending: bool = False) -> pd.DataFrame:
    """The ``top`` completed cases by ``metric`` (highest first unless ``ascending``) that report it."""
    numeric = [c for c in table.columns if pd.api.types.is_numeric_dtype(table[c])]
    if metric not in numeric:
        raise ScenarioError(f"--rank {metric}: no numeric summary metric of that name in the results."
                            + close_match_hint(metric, numeric, "Metrics"))
    usable = table[(table["status"] == "completed") & table[metric].notna()]
    ranked = usable.sort_values(metric, ascending=ascending, kind="stable")
    return ranked.head(top)


def format_shortlist(short: pd.DataFrame, metric: str, parameters: Sequence[str]) -> str:
    """The shortlist as text, ending with the lab time it would take."""
    cols = ["case", *parameters, metric, "status"]
    if "estimated_lab_time_s" in short.columns:
        cols.append("estimated_lab_time_s")
    lines = [short[cols].to_string(index=False)]
    total = float(short["estimated_lab_time_s"].fillna(0.0).sum()) if "estimated_lab_time_s" in short else 0.0
    lines.append(f"total lab time of the {len(short)} shortlisted case(s): {total:.0f} s ({total / 3600:.2f} h)")
    return "\n".join(lines)


def write_shortlist(short: pd.DataFrame, text: str, out_dir: Path) -> None:
    short.to_csv(out_dir / "shortlist.csv", index=False)
    (out_dir / "shortlist.txt").write_text(text + "\n")


def spread_table(table: pd.DataFrame, metrics: Sequence[str]) -> pd.DataFrame:
    """Each metric over the completed cases that report it (one row per metric)."""
    done = table[table["status"] == "completed"] if "status" in table.columns else table
    rows = []
    for metric in metrics:
        if metric not in done.columns:
            continue
        values = done[metric].dropna()
        # A flag column with missing cases has the object dtype; 0/1 numbers are no flag (1.0 == True).
        if pd.api.types.is_bool_dtype(values) or (len(values) and all(isinstance(v, (bool, np.bool_)) for v in values)):
            rows.append({"metric": metric, "count": len(values), "share_true": float(values.astype(bool).mean())
                         if len(values) else None})
        elif pd.api.types.is_numeric_dtype(values) and len(values):
            v = values.astype(float)
            rows.append({"metric": metric, "count": len(v), "min": v.min(), "median": v.median(), "mean": v.mean(),
                         "std": v.std(ddof=1) if len(v) > 1 else 0.0, "max": v.max()})
    return pd.DataFrame(rows, columns=["metric", "count", "min", "median", "mean", "std", "max", "share_true"])


def write_spread(spread: pd.DataFrame, out_dir: Path) -> str:
    """``spread.csv`` and ``spread.txt``; returns the text."""
    spread.to_csv(out_dir / "spread.csv", index=False)
    text = str(spread.dropna(axis=1, how="all").to_string(index=False, float_format=lambda x: f"{x:.6g}"))
    (out_dir / "spread.txt").write_text(text + "\n")
    return text


def _numeric(table: pd.DataFrame, column: str) -> bool:
    return column in table.columns and pd.api.types.is_numeric_dtype(table[column]) \
        and not pd.api.types.is_bool_dtype(table[column])
