"""Rebuild a run's in-memory history from its MCAP segments, up to a checkpoint."""

from __future__ import annotations

from array import array
from pathlib import Path

from rpsdt_cosim.master.history import PseudostepRecord, RunHistory
from rpsdt_cosim.recording.segments import read_segments


def history_from_log(run_dir: Path, segments: int, output_names: dict[str, tuple[str, ...]],
                     upto_ns: int) -> RunHistory:
    """The ``RunHistory`` a run had at tick ``upto_ns``, read from its first ``segments`` MCAP segments."""
    log = read_segments(run_dir, upto=segments)
    history = RunHistory(output_names=dict(output_names))
    for msg in log.messages("/contact", upto_ns):
        history.times.append(float(msg["t"]))
        history.gap_m.append(float(msg["gap_m"]))
        history.force_b.append([float(v) for v in msg["wrench_b_sim"]])
        history.phase.append(str(msg["phase"]))
    for name, names in output_names.items():
        history.outputs[name] = [array("d", [float(msg[v]) for v in names])
                                 for msg in log.messages(f"/substructure/{name}", upto_ns)]
    history.pseudosteps = [PseudostepRecord(**msg) for msg in log.messages("/pseudostep", upto_ns)]
    return history
