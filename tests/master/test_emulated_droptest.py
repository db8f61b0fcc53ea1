"""The drop test end to end on the emulated KUKA: agreement with the monolithic simulation, and outputs
that survive a safe stop or Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.cli import main
from rpsdt_cosim.recording import read_run
from rpsdt_cosim.runner import load_checked, run_scenario
from rpsdt_cosim.transfer.specimen.tennis_ball import TennisBallParams
from rpsdt_cosim.validation.drop_rig import DropRig
from rpsdt_cosim.validation.monolithic import simulate_monolithic

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "droptest.toml"
# The first contact only, with 1 ms pseudosteps (a fifth of the paper's) to keep the test short.
SHORT = ["run.stop_time_s=0.32", "steps.h_c=1e-3", "transfer.specimen.creep=false"]
# The ideal robot for the comparison with the monolithic simulation (the error budget is tested on its own).
IDEAL = ["transfer.errors.enabled=false"]


def test_rpsdt_matches_the_monolithic_simulation_on_a_rate_independent_ball(
    tmp_path: Path, droptest_fmu: Path
) -> None:
    sc = load_checked(SCENARIO, SHORT + IDEAL)
    outcome = run_scenario(sc, tmp_path, figures=False, progress=False)
    assert outcome.status == "completed", outcome.message
    s = outcome.summary
    ball = TennisBallParams().without_creep()
    mono = simulate_monolithic(DropRig(rate_dependent=False), ball, 0.32)
    d_mono = ball.diameter_m - mono.z_m
    touch = np.flatnonzero(d_mono > 0)
    leave = touch[np.flatnonzero(np.diff(touch) > 1)[0]] if np.any(np.diff(touch) > 1) else touch[-1]
    first = s["contact_shapes"][0]
    # Touch is found at the first communication point inside the ball: within one 1 ms pseudostep.
    assert first["start_s"] == pytest.approx(mono.t_s[touch[0]], abs=1.0e-3 + 1e-9)
    assert first["duration_s"] == pytest.approx(mono.t_s[leave] - mono.t_s[touch[0]], rel=0.03)
    # Explicit Euler with the force held over 1 ms steps adds a little energy: in the stiffening range
    # beyond 0.035 m that shows more in the peak force than in the deformation.
    assert first["peak_force_n"] == pytest.approx(mono.force_n.max(), rel=0.08)
    assert first["max_deformation_m"] == pytest.approx(d_mono.max(), rel=0.02)
    # The trajectories agree through the contact; afterwards the small energy error of 1 ms explicit
    # Euler steps grows with the rebound (the paper's trajectories diverge after impact too).
    assert outcome.history is not None
    t = outcome.history.time_array()
    error = np.abs(outcome.history.series("plate", "z") - np.interp(t, mono.t_s, mono.z_m))
    assert np.max(error[t <= first["end_s"]]) < 3e-3
    assert np.max(error) < 6e-3
    # The emulated robot tracked as the paper's did.
    assert s["max_tracking_error_m"] < 50e-6 and s["max_tracking_error_deg"] < 0.015
    assert s["estimated_lab_time_s"] >= 3.0 * s["n_pseudo_steps"]


def test_a_safe_stop_leaves_a_readable_log_and_says_so(tmp_path: Path, droptest_fmu: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main([str(SCENARIO), "--out", str(out), "--quiet", "--no-figures",
                 "--set", "transfer.sslc.max_force_n=120", *[arg for o in SHORT for arg in ("--set", o)]])
    assert code == 5
    err = capsys.readouterr().err
    assert "safe_stop" in err and "force magnitude" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "safe_stop" and "force magnitude" in summary["message"]
    log = read_run(out / "run.mcap")
    assert log.status == "safe_stop" and not log.truncated
    steps = log.messages("/pseudostep")
    assert steps and max(abs(m["wrench_b_sim"][2]) for m in steps) < 120.0


def test_ctrl_c_leaves_a_readable_log_and_an_interrupted_summary(tmp_path: Path, droptest_fmu: Path) -> None:
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "rpsdt_cosim", str(SCENARIO), "--out", str(out), "--quiet", "--no-figures"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Interrupt once the run is stepping: the log has grown by committed chunks (one at least every second
    # of wall time, or 64 kB) past what setup writes. A fixed wait after the file appears is not enough on
    # a loaded machine, where setup alone can take longer. The whole run takes minutes.
    log_path, deadline = out / "run.mcap", time.monotonic() + 120
    while not log_path.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    start_size = log_path.stat().st_size if log_path.exists() else 0
    while (not log_path.exists() or log_path.stat().st_size < start_size + 20_000) and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    log = read_run(out / "run.mcap")
    assert log.status == "interrupted"
    assert len(log.messages("/substructure/plate")) > 10
