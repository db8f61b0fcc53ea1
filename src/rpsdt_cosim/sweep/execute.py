"""Run a sweep's cases on Dask: a local cluster by default, or an existing one at ``--scheduler``.

Each case is one Dask task that launches ``python -m rpsdt_cosim run BASE --out CASE_DIR --set ...`` in a
subprocess, so FMU instances, their shared libraries and the run's signal handlers stay per process and a
crashing FMU takes down one case, not the worker. The case writes its own run folder
``<sweep out>/<case id>/`` (``case.json`` with its parameters and overrides, then the run's ``run.mcap``
and ``summary.json``). A failed case is recorded with its message and the sweep goes on.

Shared-path requirement: workers of an existing cluster read the base scenario and its FMUs, and write the
case folders, at the same absolute paths as the machine that starts the sweep (a shared file system), and
run the same Python environment with rpsdt-cosim installed. Nothing is shipped to the workers.
"""

from __future__ import annotations

import importlib
import json
import logging
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.sweep.expand import Case

FINAL = ("completed", "safe_stop", "error")
"""Statuses a rerun would only repeat: a resumed sweep skips these (``interrupted`` and crashes rerun)."""


@dataclass
class CaseRecord:
    """What became of one case (``ran`` is False when a resumed sweep found it already done)."""

    case: Case
    status: str
    exit_code: int
    message: str
    summary: dict[str, Any] = field(default_factory=dict)
    ran: bool = True


@dataclass(frozen=True)
class ExecOptions:
    """How the cases run: ``scheduler`` address (None: a LocalCluster of ``workers`` processes).

    ``label`` names the sweep on the progress line (default: the sweep folder's name).
    """

    scheduler: str | None = None
    workers: int | None = None
    figures: bool = False
    retry_failed: bool = False
    progress: bool = True
    label: str = ""


def case_command(base: Path, case: Case, case_dir: Path, figures: bool) -> list[str]:
    """The command line that runs one case in its own process."""
    cmd = [sys.executable, "-m", "rpsdt_cosim", "run", str(base), "--out", str(case_dir), "--quiet"]
    if not figures:
        cmd.append("--no-figures")
    for item in case.overrides:
        cmd += ["--set", item]
    return cmd


def _read_summary(case_dir: Path) -> dict[str, Any] | None:
    try:
        data = json.loads((case_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def run_case(base: Path, case: Case, case_dir: Path, figures: bool = False) -> CaseRecord:
    """Run one case in a subprocess (this is the Dask task); never raises for a failing case."""
    case_dir.mkdir(parents=True, exist_ok=True)
    (case_dir / "summary.json").unlink(missing_ok=True)  # a stale summary must not speak for this run
    (case_dir / "case.json").write_text(json.dumps(case.as_dict(), indent=2) + "\n")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run(case_command(base, case, case_dir, figures), capture_output=True, text=True, env=env,
                          check=False)
    summary = _read_summary(case_dir)
    if summary is None:  # the process died before writing its summary, or the scenario was refused
        tail = " ".join((proc.stderr or proc.stdout).strip().splitlines()[-3:])
        return CaseRecord(case, "error", proc.returncode or 1, tail or f"exit code {proc.returncode}, no summary")
    message = str(summary.get("message", ""))
    return CaseRecord(case, str(summary.get("status", "error")), proc.returncode, message, summary)


def previous_record(case: Case, case_dir: Path, retry_failed: bool) -> CaseRecord | None:
    """The record of an already finished case (same overrides, final status), or None to run it."""
    path = case_dir / "case.json"
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):  # none yet, or cut short by an interrupted run: the case runs again
        return None
    if not isinstance(stored, dict):
        raise ScenarioError(f"{path}: expected a JSON object {{\"case\", \"parameters\", \"overrides\"}} as a sweep "
                            f"writes it, got a {type(stored).__name__}; this folder's case.json was not written by "
                            f"rpsdt-cosim sweep. Delete {case_dir} to run the case again, or give the sweep "
                            "another --out.")
    summary = _read_summary(case_dir)
    if summary is None or stored.get("overrides") != list(case.overrides):
        return None
    status = str(summary.get("status", ""))
    if status not in (("completed",) if retry_failed else FINAL):
        return None
    code = 0 if status == "completed" else 5 if status == "safe_stop" else 1
    return CaseRecord(case, status, code, str(summary.get("message", "")), summary, ran=False)


def _clock(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600:d}h{s % 3600 // 60:02d}m{s % 60:02d}s" if s >= 3600 else f"{s // 60:d}m{s % 60:02d}s"


class SweepProgress:
    """``cases done, failed, remaining, time left`` on one self-rewriting line; silent when not a terminal."""

    def __init__(self, name: str, total: int, skipped: int, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.name, self.total, self.done, self.failed = name, total, skipped, 0
        self._ran = 0
        self._start = time.monotonic()
        self.show()

    def skip(self) -> None:
        """A case already finished (resume): counted done, not timed."""
        self.done += 1
        self.show()

    def update(self, record: CaseRecord) -> None:
        self.done += 1
        self._ran += 1
        self.failed += record.status != "completed"
        self.show()

    def show(self) -> None:
        if not self.enabled:
            return
        remaining = self.total - self.done
        elapsed = time.monotonic() - self._start
        eta = _clock(elapsed / self._ran * remaining) if self._ran else "?"
        sys.stderr.write(f"\r  sweep {self.name}: {self.done}/{self.total} done, {self.failed} failed, "
                         f"{remaining} remaining, about {eta} left   ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _distributed() -> Any:
    """``dask.distributed``, imported when a sweep runs (it ships without type hints)."""
    return importlib.import_module("dask.distributed")


#: How long a sweep waits for an existing scheduler to answer (s) before it says so.
SCHEDULER_TIMEOUT_S = 10.0


def _scheduler_error(address: str, why: str) -> ScenarioError:
    return ScenarioError(f"--scheduler {address}: no Dask scheduler answers there ({why}). Start one with "
                         "'dask scheduler' and its workers with 'dask worker <address>', check the address and "
                         "port, or leave --scheduler out to run on a local cluster.")


def check_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """Refuse at once a ``tcp://host:port`` (or ``host:port``) where nothing listens, before Dask's retries."""
    rest = address.split("://", 1)[1] if "://" in address else address
    if "://" in address and not address.startswith("tcp://"):
        return  # tls://, ucx://, ...: left to Dask's own connect
    host, sep, port = rest.rstrip("/").rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise ScenarioError(f"--scheduler {address}: expected tcp://HOST:PORT, for example tcp://10.0.0.5:8786.")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise _scheduler_error(address, exc.strerror or type(exc).__name__) from None


def _client(options: ExecOptions) -> Any:
    distributed = _distributed()
    if options.scheduler:
        check_scheduler(options.scheduler)
        try:
            return distributed.Client(options.scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except Exception as exc:  # something listens there, but not a scheduler (Dask may misread its bytes)
            raise _scheduler_error(options.scheduler, f"something answers, but not as a Dask scheduler: "
                                   f"{type(exc).__name__}: {str(exc)[:160]}") from None
    n = options.workers or os.cpu_count() or 1
    cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return distributed.Client(cluster)


#: Cases submitted to Dask at once per worker: enough to keep every worker busy, while the plan is read
#: lazily (a sweep never holds more futures than this, whatever its size).
IN_FLIGHT_PER_WORKER = 4


def run_cases(base: Path, cases: Sequence[Case], out_dir: Path, options: ExecOptions,
              on_record: Callable[[CaseRecord], None] | None = None) -> list[CaseRecord]:
    """Run every case not already finished in ``out_dir``; return a record per case, in case order.

    The cases are read from ``cases`` one at a time and at most ``IN_FLIGHT_PER_WORKER`` per worker are
    submitted at once, so a lazy plan (:class:`~rpsdt_cosim.sweep.expand.CasePlan`) stays lazy.
    """
    as_completed = _distributed().as_completed
    out_dir = out_dir.resolve()  # workers see the same absolute paths (the shared-path requirement)
    records: dict[str, CaseRecord] = {}
    progress = SweepProgress(options.label or out_dir.name, len(cases), 0, options.progress)
    client: Any = None
    pending: Any = None
    futures: dict[Any, Case] = {}

    def collect(future: Any) -> None:
        case = futures.pop(future)
        try:
            record: CaseRecord = future.result()
        except Exception as exc:  # the worker itself failed; the case reruns on resume
            record = CaseRecord(case, "error", 1, f"Dask task failed: {type(exc).__name__}: {exc}")
        records[case.case_id] = record
        progress.update(record)
        if on_record is not None:
            on_record(record)

    try:
        for case in cases:
            prev = previous_record(case, out_dir / case.case_id, options.retry_failed)
            if prev is not None:
                records[case.case_id] = prev
                progress.skip()
                continue
            if client is None:
                client = _client(options)
                window = IN_FLIGHT_PER_WORKER * max(1, len(client.scheduler_info().get("workers", {})) or 1)
            future = client.submit(run_case, base, case, out_dir / case.case_id, options.figures, pure=False)
            futures[future] = case
            if pending is None:
                pending = as_completed([future])
            else:
                pending.add(future)
            while len(futures) >= window:
                collect(next(pending))
        while futures:
            collect(next(pending))
    finally:
        progress.close()
        if client is not None:
            cluster = None if options.scheduler else client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
    return [records[k] for k in sorted(records)]  # ids are zero-padded: this is case order
