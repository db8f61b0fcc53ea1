"""The run fault corpus: an FMU that segfaults, aborts, exits or hangs, a file-size limit, SIGTERM to a
run stuck in an FMU. Each ends with a named cause and the right exit code, a readable log with the
run's status and a summary.json; never exit 0 without a summary."""

from __future__ import annotations

import json
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from rpsdt_cosim.recording import read_run

ROOT = Path(__file__).resolve().parents[2]
BASE = ROOT / "scenarios" / "droptest_ideal_spring.toml"
pytest.importorskip("pythonfmu")


@pytest.fixture(scope="module")
def crashing_fmu(tmp_path_factory: pytest.TempPathFactory, python_fmu_builder: Any) -> Path:
    work = tmp_path_factory.mktemp("crashing")
    return python_fmu_builder(ROOT / "tests" / "third_party" / "crashing_plate.py", work, "CrashingPlate")


@pytest.fixture()
def scenario_for(plate_scenario: Any, tmp_path: Path, crashing_fmu: Path) -> Any:
    """``scenario_for(mode)``: the ideal-spring drop test on the plate failing in ``mode`` at t = 0.02 s."""
    return lambda mode: plate_scenario(tmp_path, crashing_fmu, f"{{ fail_at = 0.02, mode = {mode} }}",
                                       f"crashing_{mode}")


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rpsdt_cosim", *args, "--quiet", "--no-figures"]


def _ended(out: Path) -> tuple[dict[str, Any], str]:
    summary = json.loads((out / "summary.json").read_text())
    return summary, read_run(out / "run.mcap").status


@pytest.mark.parametrize(("mode", "cause"), [
    (1, "killed by SIGSEGV inside an FMU call"),
    (2, "killed by SIGABRT inside an FMU call"),
    (3, "exited with code 0 in the middle of the run"),
    (4, "an FMU call did not return for 3 s"),
])
def test_an_fmu_that_dies_ends_the_run_with_exit_3_and_its_outputs(
        tmp_path: Path, scenario_for: Any, mode: int, cause: str) -> None:
    out = tmp_path / "run"
    proc = subprocess.run(_cli(str(scenario_for(mode)), "--out", str(out), "--watchdog", "3"),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr and cause in proc.stderr
    summary, status = _ended(out)
    assert summary["status"] == status == "error"
    assert cause in summary["message"] and "simulated time t = " in summary["message"]
    assert 0.0 <= summary["sim_time_s"] <= 0.02 + 2e-4  # a hung doStep reports the time it was called at
    if mode != 3:  # a signal or the watchdog: the child's Python stack names the FMU call
        assert "instance.py" in summary["message"]
    if mode == 4:  # the per-call watchdog names the call, the FMU and the simulated time of the call
        assert "fmi2DoStep of FMU 'plate' at simulated time t = 0.02" in summary["message"]


def test_a_get_call_that_never_returns_is_named_by_the_watchdog(tmp_path: Path, scenario_for: Any) -> None:
    """The watchdog times each FMI call: a hang in fmi2GetReal (after a step that reached t = 0.02 s) is
    reported with that call, its FMU and the simulated time, not as a gap between progress reports."""
    out = tmp_path / "run"
    proc = subprocess.run(_cli(str(scenario_for(5)), "--out", str(out), "--watchdog", "3"),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    summary, status = _ended(out)
    assert summary["status"] == status == "error"
    message = summary["message"]
    assert "an FMU call did not return for 3 s" in message and "fmi2GetReal of FMU 'plate'" in message, message
    assert summary["sim_time_s"] == pytest.approx(0.02, abs=2e-4)  # the end of the step that reached fail_at
    assert "Traceback" not in proc.stderr and "fmi2GetReal" in proc.stderr


def test_sigterm_to_a_run_stuck_in_an_fmu(tmp_path: Path, scenario_for: Any) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli(str(scenario_for(4)), "--out", str(out), "--watchdog", "0"),
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "run.mcap").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.0)  # into the hang (fail_at = 0.02 s of simulated time)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    summary, status = _ended(out)
    assert summary["status"] == status == "interrupted" and "SIGTERM" in summary["message"]


def test_file_size_limit_ends_with_the_real_cause(tmp_path: Path, droptest_fmu: Path) -> None:
    out = tmp_path / "run"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))

    proc = subprocess.run(_cli(str(BASE), "--out", str(out)), capture_output=True, text=True, timeout=300,
                          preexec_fn=limit)
    assert proc.returncode == 6, proc.stderr
    assert "File too large" in proc.stderr and "Traceback" not in proc.stderr
    summary, status = _ended(out)
    assert summary["status"] == status == "error" and "File too large" in summary["message"]
    assert (out / "run.mcap").stat().st_size <= 150_000
    assert read_run(out / "run.mcap").messages("/substructure/plate")  # what was written before stays
