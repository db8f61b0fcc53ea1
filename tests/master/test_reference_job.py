"""The drop-rig model runs beside the master in a forked worker, or in-process: same result."""

from __future__ import annotations

import multiprocessing
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim import runner
from rpsdt_cosim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_the_forked_and_the_in_process_reference_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = load_scenario(ROOT / "scenarios" / "droptest.toml", ["run.stop_time_s=0.3"])
    forked = runner._start_reference(sc)
    assert isinstance(forked, runner._Forked)
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    here = runner._start_reference(sc)
    assert isinstance(here, runner._Lazy)
    (trace_f, metrics_f), (trace_h, metrics_h) = forked.result(), here.result()
    assert metrics_f == metrics_h and metrics_f["first_impact_time_s"] == pytest.approx(0.1716, abs=2e-3)
    np.testing.assert_array_equal(trace_f.force_n, trace_h.force_n)


def test_no_reference_job_for_a_scenario_without_one() -> None:
    sc = load_scenario(ROOT / "scenarios" / "droptest.toml", ["outputs.reference_experiment=false"])
    assert runner._start_reference(sc) is None


def test_ctrl_c_to_the_process_group_leaves_no_worker_traceback(tmp_path: Path, droptest_fmu: Path) -> None:
    # A terminal's Ctrl-C reaches the run and its forked reference worker alike; only the run answers it.
    import json
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "rpsdt_cosim", str(ROOT / "scenarios" / "droptest.toml"),
                             "--out", str(out), "--quiet", "--no-figures"], stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    # Into the run: the log has grown past what opening it wrote (the master's first chunk, ~1 s in), so the
    # reference worker, forked before the master starts, is running. Waiting for the file alone raced a
    # loaded machine: the interrupt then came before the fork and the summary rightly had no reference.
    log, deadline = out / "run.mcap", time.monotonic() + 60.0
    while not log.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    opened = log.stat().st_size if log.exists() else 0
    while log.exists() and log.stat().st_size <= opened and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert "first_impact_time_s" in summary["reference"]  # the worker finished its job


def test_a_failing_fork_leaves_the_reference_to_this_process(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_fork(*args: object, **kwargs: object) -> None:
        raise OSError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(runner, "_Forked", no_fork)
    sc = load_scenario(ROOT / "scenarios" / "droptest.toml", ["run.stop_time_s=0.25"])
    job = runner._start_reference(sc)
    assert isinstance(job, runner._Lazy)
    _, metrics = job.result()
    assert metrics["first_impact_time_s"] == pytest.approx(0.1716, abs=2e-3)
