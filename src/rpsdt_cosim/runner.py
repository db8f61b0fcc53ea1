"""Run one scenario end to end: validate, instantiate, run the master, and always leave readable outputs.

Whatever ends the run (completion, a safe stop, an FMU error, Ctrl-C or SIGTERM) the MCAP is closed
properly, ``summary.json`` says what happened (``status``, ``message``), and the exit code says it too.
"""

from __future__ import annotations

import argparse
import multiprocessing
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim import __version__
from rpsdt_cosim.errors import FmuTerminated, RecordingError, RpsdtError, SafetyStop, ScenarioError
from rpsdt_cosim.fmu.build import needs_build
from rpsdt_cosim.fmu.check import check_fmu_variables
from rpsdt_cosim.fmu.substructure import Substructure
from rpsdt_cosim.geometry.phase import BodyGeometry, GapBetween
from rpsdt_cosim.kernels import warmup
from rpsdt_cosim.kinds import RunResult, kind_for
from rpsdt_cosim.master.checkpoint import Checkpoint, read_checkpoint, write_checkpoint
from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.master.loop import Master, MasterState
from rpsdt_cosim.master.resume import history_from_log
from rpsdt_cosim.master.topics import declare_events, declare_run_topics
from rpsdt_cosim.outputs import (
    RECORDING_EXIT,
    RunFolderLock,
    check_run_folder,
    clear_previous_run,
    finalise_log,
    keep_summary,
    write_summary_safely,
)
from rpsdt_cosim.progress import RunProgress, announce
from rpsdt_cosim.recording.segments import SEGMENT_KEY, segment_path
from rpsdt_cosim.recording.writer import Channel, RunRecorder, install_signal_handlers
from rpsdt_cosim.report.html import write_report
from rpsdt_cosim.report.lab_errors import lab_error_figures, write_lab_error_log
from rpsdt_cosim.report.summary import common_summary
from rpsdt_cosim.resume_check import LogDigest, integrity, scenario_of, verify
from rpsdt_cosim.scenario import Scenario, load_scenario, ticks_to_seconds
from rpsdt_cosim.supervise import child_beacon
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.factory import build_transfer
from rpsdt_cosim.transfer.protocol import TransferSystem
from rpsdt_cosim.view.scene import SceneTap


@dataclass
class RunOutcome:
    status: str
    exit_code: int
    message: str
    summary: dict[str, Any]
    out_dir: Path
    history: RunHistory | None = None


def progress_bar(enabled: bool, sc: Scenario, resume: Checkpoint | None = None) -> RunProgress:
    """The run's progress bar over simulated time (rpsdt_cosim.progress), from the start or the checkpoint."""
    start = resume.ticks if resume is not None else sc.start_ticks
    return RunProgress(enabled, ticks_to_seconds(start), ticks_to_seconds(sc.stop_ticks), sc.name)


def load_checked(path: Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load a scenario for running: every key, the scenario kind, then the FMUs' variables (in that order,
    so a typo is reported before any FMU is opened)."""
    sc = load_scenario(path, overrides)
    kind_for(sc)
    # A first run (or changed model sources) compiles FMUs here, which takes seconds: say so.
    stale = [spec.fmu_path.name for spec in sc.substructures if needs_build(spec.fmu_path)]
    if stale:
        announce(f"building {', '.join(stale)} from models/ (first run or changed sources) ...")
    started = time.perf_counter()
    check_fmu_variables(sc)
    if stale:
        announce(f"built {', '.join(stale)} in {time.perf_counter() - started:.1f} s")
    return sc


def build_transfer_for(sc: Scenario) -> TransferSystem:
    """The scenario's transfer system: lab mode's network client, or the in-process ideal/emulated one."""
    if sc.transfer.kind == "lab":
        from rpsdt_cosim.lab.client import LabTransfer

        return LabTransfer(sc)
    return build_transfer(sc)


def _event_sink(recorder: RunRecorder, source: str, clock: Callable[[], int]) -> Callable[[str, str], None]:
    """FMU log messages go to the run log's /events topic, stamped with the master's time when it runs."""

    def sink(level: str, message: str) -> None:
        recorder.write("/events", clock(), {"source": source, "level": level, "message": message})

    return sink


def _gap_function(sc: Scenario) -> GapBetween:
    a, b = sc.bodies[sc.body_a], sc.bodies[sc.body_b]
    return GapBetween(BodyGeometry(a.shape, a.dimensions_m, a.geometry_offset),
                      BodyGeometry(b.shape, b.dimensions_m, b.geometry_offset))


def _check_checkpointable(sc: Scenario, subs: dict[str, Substructure]) -> None:
    unable = [f"{name} ({sub.fmu.info.path.name})" for name, sub in subs.items()
              if not (sub.fmu.info.can_get_and_set_state and sub.fmu.info.can_serialize_state)]
    if unable:
        raise ScenarioError(
            f"{sc.path}: run.checkpoint_every = {sc.checkpoint_every}, but these FMUs cannot serialize their "
            f"state, so checkpoints are refused: {', '.join(unable)}. Set run.checkpoint_every = 0."
        )


def _checkpoint_writer(sc: Scenario, out_dir: Path, segment: int, recorder: RunRecorder,
                       subs: dict[str, Substructure], transfer: TransferSystem) -> Callable[[Master], None]:
    log = LogDigest(recorder.path)

    def save(master: Master) -> None:
        recorder.flush()  # the log holds everything up to the checkpoint before the checkpoint exists
        states = {name: sub.fmu.serialize_state() for name, sub in subs.items()}
        manifest = {"scenario": str(sc.path), "overrides": list(sc.overrides), "ticks": master.state.ticks,
                    "n_pseudo_steps": master.state.n_pseudo_steps, "segment": segment + 1,
                    **integrity(sc.path, out_dir, {n: s.fmu.info.path for n, s in subs.items()}, states, log)}
        write_checkpoint(out_dir, manifest, master.snapshot(), transfer.state(), states)

    return save


def _restore(master: Master, subs: dict[str, Substructure], transfer: TransferSystem, cp: Checkpoint,
             out_dir: Path) -> None:
    for name, sub in subs.items():
        sub.fmu.deserialize_state(cp.fmu_states[name])
        sub.refresh()
    transfer.restore(cp.transfer)
    segments = int(cp.manifest["segment"])
    names = {n: s.recorded_names for n, s in subs.items()}
    master.restore(cp.master, history_from_log(out_dir, segments, names, cp.ticks))


def _start_reference(sc: Scenario) -> Any:
    """The drop-rig reference experiment of a drop-test scenario, started beside the run (None if none).

    It depends on the scenario alone, so a forked worker simulates it on the second core while the master
    runs; the run waits for it only at the end. Where a worker cannot be forked (no fork start method,
    inside a daemonic sweep worker, or the fork fails) it runs here, after the master, as ``result()``
    asks for it.
    """
    job = kind_for(sc).reference(sc)
    if job is None:
        return None
    if "fork" not in multiprocessing.get_all_start_methods() or multiprocessing.current_process().daemon:
        return _Lazy(job, sc)
    try:
        return _Forked(job, sc)
    except OSError:  # no process to spare (process or memory limits): run it here instead
        return _Lazy(job, sc)


class _Forked:
    """One job in a forked child, its result sent back through a pipe (no pool, no threads, no atexit
    hooks: a process pool's exit handler can race its own manager thread at interpreter shutdown)."""

    def __init__(self, function: Callable[[Scenario], Any], sc: Scenario) -> None:
        ctx = multiprocessing.get_context("fork")
        self._receive, send = ctx.Pipe(duplex=False)
        # Daemonic: should the run end without asking for the result, the child is ended with it.
        self._child = ctx.Process(target=_forked_job, args=(function, sc, send), daemon=True)
        self._child.start()
        send.close()  # the child holds the sending end now; EOF here means it ended without a result

    def result(self) -> Any:
        try:
            ok, value = self._receive.recv()
        except EOFError:
            raise RuntimeError(f"the worker ended without a result (exit code {self._child.exitcode})") from None
        finally:
            self._receive.close()
            self._child.join()
        if not ok:
            raise RuntimeError(value)
        return value


def _forked_job(function: Callable[[Scenario], Any], sc: Scenario, send: Any) -> None:
    """In the child: run the job and send ``(True, result)`` or ``(False, message)``."""
    _quiet_worker()
    try:
        send.send((True, function(sc)))
    except Exception as exc:  # the parent reports it as a warning; the run's own outcome stands
        send.send((False, f"{type(exc).__name__}: {exc}"))
    finally:
        send.close()


def _quiet_worker() -> None:
    """The forked worker leaves signals to the run: a Ctrl-C reaching the whole process group must not
    print the worker's traceback (it inherited the recorder's handlers), and SIGTERM just ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)


class _Lazy:
    """A job run on first ``result()``."""

    def __init__(self, function: Callable[[Scenario], Any], sc: Scenario) -> None:
        self.function, self.sc = function, sc

    def result(self) -> Any:
        return self.function(self.sc)


@dataclass
class _Run:
    """What one run holds while it goes: the log, the parts built so far, and how it ended."""

    recorder: RunRecorder
    subs: dict[str, Substructure] = field(default_factory=dict)
    transfer: TransferSystem | None = None
    master: Master | None = None
    scene: SceneTap | None = None
    status: str = "completed"
    code: int = 0
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)  # the realtime block of a real-time test


def _open_run(sc: Scenario, out_dir: Path, resume: Checkpoint | None) -> tuple[_Run, int]:
    """The run folder and its log segment (a fresh run replaces an old one's; a resumed run adds one)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"cannot create the run folder {out_dir}: {exc.strerror}; choose another --out.") \
            from exc
    metadata = {"scenario": sc.name, "scenario_file": str(sc.path), "rpsdt_cosim": __version__}
    segment = 0
    if resume is None:
        clear_previous_run(out_dir)  # a previous run's log and checkpoints; nothing else
    else:
        segment = int(resume.manifest["segment"])
        metadata[SEGMENT_KEY] = str(resume.ticks)
    recorder = RunRecorder(segment_path(out_dir, segment), metadata)
    declare_events(recorder)  # FMU log messages may come while the FMUs load
    return _Run(recorder), segment


def _build_and_run(run: _Run, sc: Scenario, out_dir: Path, segment: int, resume: Checkpoint | None,
                   report: Callable[[MasterState], None]) -> None:
    """Build the substructures, the transfer system and the master, then run; every ending becomes a status.

    The parts are kept on ``run`` as they are built, so whatever happens they are closed and summarised.
    """
    try:
        def clock() -> int:  # FMU messages while loading come at the start time, later ones at their step
            return run.master.state.ticks if run.master is not None else sc.start_ticks

        for spec in sc.substructures:
            run.subs[spec.name] = Substructure(spec, log_sink=_event_sink(run.recorder, spec.name, clock))
        recorded = {name: sub.recorded_names for name, sub in run.subs.items()}
        declare_run_topics(run.recorder, recorded)
        run.scene = log = SceneTap(run.recorder, sc, recorded)  # logs through to the recorder, draws the scene
        if sc.checkpoint_every:
            _check_checkpointable(sc, run.subs)
        run.transfer = transfer = build_transfer_for(sc)
        log.attach_lab(transfer)  # an emulated lab's robots in the scene, their joints on /lab/joints
        saver = (_checkpoint_writer(sc, out_dir, segment, run.recorder, run.subs, transfer)
                 if sc.checkpoint_every else None)
        run.master = master = Master(sc, run.subs, transfer, _gap_function(sc), log, report, saver)
        master.initialize()
        if resume is not None:
            _restore(master, run.subs, transfer, resume, out_dir)
        if sc.transfer.method == "realtime":
            _run_realtime(run, sc, master, transfer, report)
        else:
            master.run()
    except SafetyStop as exc:
        run.status, run.code, run.message = "safe_stop", exc.exit_code, str(exc)
    except KeyboardInterrupt:
        run.status, run.code, run.message = "interrupted", 130, "interrupted by SIGINT (Ctrl-C)"
    except SystemExit as exc:  # the recorder's handlers turn SIGTERM/SIGHUP into SystemExit(128 + n)
        run.code = exc.code if isinstance(exc.code, int) else 143
        run.status, run.message = "interrupted", f"interrupted by signal {run.code - 128}"
    except FmuTerminated as exc:  # the model reached its own end: completed there, and said so
        run.message = str(exc)
    except RpsdtError as exc:
        run.status, run.code, run.message = "error", exc.exit_code, str(exc)
    except Exception as exc:  # an unexpected failure still leaves readable outputs
        run.status, run.code, run.message = "error", 1, f"unexpected {type(exc).__name__}: {exc}"


def _run_realtime(run: _Run, sc: Scenario, master: Master, transfer: TransferSystem,
                  report: Callable[[MasterState], None]) -> None:
    """``transfer.method = "realtime"``: the real-time loop instead of the pseudostep one, filling the
    master's state and history so that summary and figures are the same (docs/realtime.md)."""
    from rpsdt_cosim.master.bodies import BodyPoseReader
    from rpsdt_cosim.master.history import PseudostepRecord
    from rpsdt_cosim.realtime import RealtimeLoop, realtime_lab

    if sc.checkpoint_every:
        raise ScenarioError(f"{sc.path}: run.checkpoint_every = {sc.checkpoint_every}: a real-time test cannot "
                            "be paused and resumed; set it to 0.")
    body_a = BodyPoseReader(sc.bodies[sc.body_a], run.subs)
    body_b = BodyPoseReader(sc.bodies[sc.body_b], run.subs)
    history = master.history
    loop = RealtimeLoop(sc, run.subs, realtime_lab(sc, transfer), lambda: (body_a.pose(), body_b.pose()),
                        master.gap, master.state, history.add_sample,
                        lambda record: history.pseudosteps.append(PseudostepRecord(**record)), run.recorder, report)
    try:
        loop.run()
    finally:
        run.extra = loop.summary()


def _close_parts(run: _Run) -> None:
    for sub in run.subs.values():
        sub.close()
    if run.transfer is not None:
        run.transfer.close()


def _summarise(run: _Run, sc: Scenario, wall: float, reference_job: Any) -> tuple[dict[str, Any], Any]:
    """``summary.json``'s content: the common keys, the kind's metrics and the reference's, if any."""
    master = run.master
    summary: dict[str, Any]
    if master is None:
        summary = {"scenario": sc.name, "status": run.status, "wall_time_s": wall}
    else:
        summary = common_summary(sc.name, run.status, master.state, wall, master.history)
        summary.update(kind_for(sc).metrics(sc, RunResult(master.history, master.final_pose_b_in_a())))
        if isinstance(run.transfer, EmulatedTransfer):  # the error budget's and joint loads' keys
            summary.update(run.transfer.lab_error_summary())
    reference = None
    if reference_job is not None:  # also when the run stopped before its master existed (an early Ctrl-C)
        try:
            reference, ref_metrics = reference_job.result()
        except Exception as exc:  # the reference never hides the run's own outcome (a Ctrl-C reaches it too)
            ref_metrics = {"error": f"{type(exc).__name__}: {exc}"}
            print(f"rpsdt-cosim: warning: reference (drop-rig model or measured trajectory) not read: {exc}",
                  file=sys.stderr)
        summary["reference"] = ref_metrics
    summary.update(run.extra)
    summary["message"] = run.message
    return summary, reference


def run_scenario(sc: Scenario, out_dir: Path, figures: bool = True, progress: bool = True,
                 on_progress: Callable[[MasterState], None] | None = None,
                 resume: Checkpoint | None = None,
                 tee: Callable[[Channel, int, bytes], None] | None = None) -> RunOutcome:
    """Run a validated scenario into ``out_dir`` (or continue it from ``resume``): build, run, summarise.

    ``on_progress`` is called with the master's state after every pseudostep (and every 2000 free
    steps); raising ``KeyboardInterrupt`` from it stops the run as Ctrl-C would. ``tee`` gets every
    logged message as it is written (a live view, :class:`rpsdt_cosim.view.live.LiveView`).
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"cannot create the run folder {out_dir}: {exc.strerror}; choose another --out.") \
            from exc
    lock = RunFolderLock(out_dir)  # one run at a time in a folder; released by the OS if this process dies
    try:
        return _run_locked(sc, out_dir, figures, progress, on_progress, resume, tee)
    finally:
        lock.release()


def _run_locked(sc: Scenario, out_dir: Path, figures: bool, progress: bool,
                on_progress: Callable[[MasterState], None] | None, resume: Checkpoint | None,
                tee: Callable[[Channel, int, bytes], None] | None) -> RunOutcome:
    started = time.perf_counter()
    if sc.transfer.kind == "emulated":  # a cold cache: a second process compiles the longest kernels meanwhile
        warmup.start(sc.transfer.specimen_kind)
    run, segment = _open_run(sc, out_dir, resume)
    run.recorder.tee = tee
    line = progress_bar(progress, sc, resume)

    def report(st: MasterState) -> None:
        line(st)
        if on_progress is not None:
            on_progress(st)

    restore_signals = install_signal_handlers()
    reference_job = _start_reference(sc)
    try:
        _build_and_run(run, sc, out_dir, segment, resume, report)
    finally:
        line.done(run.master.state if run.master is not None else None)
        restore_signals()
        _close_parts(run)
    summary, reference = _summarise(run, sc, time.perf_counter() - started, reference_job)
    master = run.master
    log_failure = finalise_log(run.recorder, master.state.ticks if master else 0, run.status, run.message,
                               run.scene)
    if log_failure and run.status == "completed":  # the run itself went through; its log did not
        run.status, run.code, run.message = "error", RECORDING_EXIT, log_failure
        summary.update(status=run.status, message=run.message)
    if not write_summary_safely(out_dir / "summary.json", summary) and run.code == 0:
        run.code = RECORDING_EXIT
    drawn: list[Path] = []
    notes: list[str] = []
    emulated = run.transfer if isinstance(run.transfer, EmulatedTransfer) else None
    if emulated is not None and master is not None:
        write_lab_error_log(out_dir, emulated.error_rows, emulated.joint_loads)
    if figures and master is not None and master.history.times:
        try:
            if emulated is not None and emulated.error_rows:
                drawn += lab_error_figures(emulated.error_rows, emulated.joint_loads, out_dir / "figures")
            drawn += kind_for(sc).figures(sc, master.history, out_dir / "figures", reference)
            from rpsdt_cosim.report.energy_figure import energy_figure

            energy = energy_figure(master.history, out_dir / "figures")  # the energy monitor's, every kind
            drawn += [energy] if energy is not None else []
        except Exception as exc:  # figures never hide the run's own outcome
            notes.append(f"figures not written: {exc}")
            print(f"rpsdt-cosim: warning: figures not written: {exc}", file=sys.stderr)
    try:
        write_report(out_dir / "report.html", summary, sc.name, sc.description, drawn, notes)
    except OSError as exc:  # nor does the report
        print(f"rpsdt-cosim: warning: report.html not written: {exc}", file=sys.stderr)
    return RunOutcome(run.status, run.code, run.message, summary, out_dir, master.history if master else None)


def _print_summary(outcome: RunOutcome) -> None:
    s = outcome.summary
    keys = ("status", "sim_time_s", "wall_time_s", "n_steps", "n_pseudo_steps", "n_contact_phases",
            "peak_contact_force_n", "estimated_lab_time_s", "max_tracking_error_m", "max_tracking_error_deg")
    for key in keys:
        if key in s:
            value = s[key]
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:<24} {text}")
    lab = s.get("estimated_lab_time_s")
    if isinstance(lab, float):
        print(f"  the same test in the lab would take about {lab / 3600:.2f} h")
    print(f"  outputs in {outcome.out_dir}/ (run.mcap, summary.json, report.html, figures/)")


def run_scenario_cli(args: argparse.Namespace) -> int:
    sc = load_checked(args.scenario, args.overrides)
    out_dir = args.out or Path("runs") / args.scenario.stem
    check_run_folder(out_dir, bool(getattr(args, "force", False)))
    print(f"rpsdt-cosim: running {sc.summary_line()}")
    live = None
    if getattr(args, "live", None) is not None:
        from rpsdt_cosim.view.live import LiveView

        live = LiveView(args.live)
        print(f"rpsdt-cosim: live view on {live.url} (Foxglove: Open connection, Foxglove WebSocket)")
    return _run_reported(lambda on_progress: run_scenario(sc, out_dir, figures=not args.no_figures,
                                                          progress=not args.quiet, tee=live, on_progress=on_progress),
                         live.close if live is not None else None)


def _run_reported(run: Callable[[Callable[[MasterState], None] | None], RunOutcome],
                  close: Callable[[], None] | None = None) -> int:
    """``run(on_progress)`` with a supervised child's beacon informed (supervise.py), then ``close()``; print
    the summary and return the exit code.  An error raised out of the run (the folder locked, say) has its
    own message."""
    beacon = child_beacon()
    if beacon is not None:
        beacon.start()
    try:
        outcome = run(beacon.progress if beacon else None)
    finally:
        if close is not None:
            close()
        if beacon is not None:
            beacon.done()
    _print_summary(outcome)
    if outcome.exit_code != 0:
        print(f"rpsdt-cosim: {outcome.status}: {outcome.message}", file=sys.stderr)
    return outcome.exit_code


def resume_run_cli(args: argparse.Namespace) -> int:
    """``rpsdt-cosim resume RUN_DIR``: continue a stopped run from its last checkpoint."""
    cp = read_checkpoint(args.run_dir)
    sc = load_checked(scenario_of(cp.manifest, args.run_dir), cp.manifest["overrides"])
    verify(cp.manifest, args.run_dir, sc.path, {s.name: s.fmu_path for s in sc.substructures}, cp.fmu_states)
    keep_summary(args.run_dir, int(cp.manifest["segment"]))
    print(f"rpsdt-cosim: resuming {sc.name} from t = {cp.ticks * 1e-9:.9g} s "
          f"(pseudostep {cp.manifest['n_pseudo_steps']})")
    return _run_reported(lambda on_progress: run_scenario(sc, args.run_dir, figures=not args.no_figures,
                                                          progress=not args.quiet, resume=cp, on_progress=on_progress))
