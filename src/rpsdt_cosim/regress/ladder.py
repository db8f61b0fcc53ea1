"""Converge baselines: a baseline with a ``[converge]`` table reruns a ladder of contact steps.

Instead of one run it runs the scenario (with the baseline's overrides) at each ``h_c`` of the ladder, as
``rpsdt-cosim converge`` does, and compares the ladder's result flattened to dotted keys:

* ``converged`` (the verdict: the first rung against the finest within ``tolerance``), ``reasons.count``;
* per rung ``rows.<i>.``: ``status`` (a rung that does not complete fails here), ``h_c_ms``,
  ``n_contact_phases``, ``peak_contact_force_n``, ``peak_contact_phase``, ``docked_scatter_n``,
  ``early_peaks_n.<j>``, ``interface_energy_error_rel``, ``estimated_lab_time_h``, ``n_pseudo_steps``;
* ``richardson.peak_contact_force_n.limit`` / ``.order`` (and of the docked scatter, when every rung has one).

So a change that moves the verdict, a rung's contact count or its peak force beyond the stated tolerance is
a ``FAIL`` row, like any metric.
"""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr
from pathlib import Path
from typing import TextIO

from rpsdt_cosim.converge import ladder_overrides, ladder_result, report_text, run_ladder
from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.regress.baseline import ConvergeSpec
from rpsdt_cosim.regress.compare import Flat, flatten_summary

#: Keys of the result that are prose or repeat the baseline's own settings: not compared.
NOT_COMPARED = ("reasons", "tolerance")


def run_converge(where: Path, scenario: Path, overrides: list[str], spec: ConvergeSpec, out: Path,
                 stream: TextIO) -> Flat:
    """Run the ladder into ``out`` (one folder per rung, ``converge.txt``, ``converge.json``); its flat result."""
    shown = f" with {' '.join(overrides)}" if overrides else ""
    ladder = ", ".join(f"{h * 1e3:g}" for h in spec.h_c_s)
    stream.write(f"regress: {where.stem}: converge ladder of {scenario.name}{shown}, h_c = {ladder} ms, "
                 f"{spec.transfer} transfer\n")
    stream.flush()
    progress = io.StringIO()
    try:
        with redirect_stderr(progress):
            rows = run_ladder(scenario, list(spec.h_c_s), ladder_overrides(overrides, spec.transfer), out,
                              strict=False)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: its scenario is not valid for the ladder: {exc}") from exc
    result = ladder_result(rows, spec.tolerance)
    out.mkdir(parents=True, exist_ok=True)
    (out / "converge.txt").write_text(report_text(result) + "\n", encoding="utf-8")
    (out / "converge.json").write_text(json.dumps(result, indent=1, default=float), encoding="utf-8")
    verdict = "converged" if result["converged"] else "NOT converged"
    stream.write(f"regress: {where.stem}: ladder done, {verdict} (table in {out / 'converge.txt'})\n")
    flat = flatten_summary(result)
    flat["reasons.count"] = len(result["reasons"])
    return {k: v for k, v in flat.items()
            if k == "reasons.count" or not any(k == n or k.startswith(n + ".") for n in NOT_COMPARED)}
