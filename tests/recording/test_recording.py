"""The run log: round trip, standard MCAP readers, and readability after every way a run can end."""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, SeekingReader, make_reader

import rpsdt_cosim
from rpsdt_cosim.errors import RecordingError, SafetyStop
from rpsdt_cosim.recording import STATUS_TOPIC, RunRecorder, read_run

NS_PER_TICK = 10_000  # 10 µs simulation ticks, the free-phase step of the drop test

POSE_SCHEMA = {
    "type": "object",
    "properties": {
        "index": {"type": "number"},
        "t": {"type": "number"},
        "pose_demanded": {"type": "array", "items": {"type": "number"}},
        "wrench": {"type": "object"},
    },
}


def plate(i: int) -> dict[str, Any]:
    """A deterministic /substructure message for step i."""
    return {"t": i * 1e-5, "z": 0.205 - 1e-6 * i, "v": -0.01 * i, "i": i}


def write_sample_run(path: Path, n: int = 600, **options: Any) -> None:
    """A run with declared, derived, lab-clock and decimated topics."""
    with RunRecorder(path, {"scenario": "sample", "seed": "7"}, **options) as rec:
        rec.add_channel("/pseudostep", "rpsdt.Pseudostep", POSE_SCHEMA)
        rec.add_channel("/transfer/kuka", clock="lab")
        rec.add_channel("/contact", every_n=4)
        for i in range(n):
            t_ns = i * NS_PER_TICK
            rec.write("/substructure/plate", t_ns, plate(i))
            rec.write("/contact", t_ns, {"t": i * 1e-5, "phase": "free", "distance_m": 0.1 - 1e-4 * i})
            if i % 10 == 0:
                rec.write(
                    "/pseudostep",
                    t_ns,
                    {
                        "index": i // 10,
                        "t": i * 1e-5,
                        "pose_demanded": [0.0, 0.0, 0.1 * i, 0.0, 0.0, 0.0],
                        "wrench": {"force_n": [0.0, 0.0, float(i)], "ok": True},
                    },
                )
                lab_ns = (i // 10) * 12_000_000  # one 12 ms controller cycle per pseudostep
                rec.write("/transfer/kuka", lab_ns, {"t": lab_ns * 1e-9, "q": np.ones(6) * i})


def test_round_trip_of_several_topics(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_sample_run(path, chunk_bytes=1024)
    log = read_run(path)

    assert (log.status, log.truncated, log.truncation_reason) == ("completed", False, None)
    assert log.metadata == {"scenario": "sample", "seed": "7"}
    assert set(log.topics()) == {
        STATUS_TOPIC,
        "/pseudostep",
        "/transfer/kuka",
        "/contact",
        "/substructure/plate",
    }
    assert log.messages("/substructure/plate") == [plate(i) for i in range(600)]
    np.testing.assert_array_equal(log.log_times_ns("/substructure/plate"), np.arange(600) * NS_PER_TICK)
    assert log.messages(STATUS_TOPIC) == [{"status": "completed", "n_messages": 600 + 150 + 60 + 60}]

    declared = log.channel("/pseudostep")
    assert (declared.schema_name, declared.json_schema, declared.message_count) == (
        "rpsdt.Pseudostep",
        POSE_SCHEMA,
        60,
    )
    derived = log.channel("/contact")
    assert derived.every_n == 4
    assert derived.json_schema["properties"] == {
        "t": {"type": "number"},
        "phase": {"type": "string"},
        "distance_m": {"type": "number"},
    }
    contact_t = log.channel_arrays("/contact", ["t"])["t"]
    np.testing.assert_allclose(contact_t, np.arange(0, 600, 4) * 1e-5)  # every 4th kept

    kuka = log.channel("/transfer/kuka")
    assert kuka.clock == "lab"
    assert kuka.json_schema["properties"]["q"] == {"type": "array", "items": {"type": "number"}}
    columns = log.channel_arrays("/transfer/kuka")
    assert columns["q"].shape == (60, 6)
    np.testing.assert_array_equal(log.log_times_ns("/transfer/kuka"), np.arange(60) * 12_000_000)

    steps = log.channel_arrays("/pseudostep", ["index", "pose_demanded", "wrench.force_n", "wrench.ok"])
    assert steps["pose_demanded"].shape == (60, 6)
    np.testing.assert_allclose(steps["wrench.force_n"][:, 2], np.arange(0, 600, 10))
    assert steps["wrench.ok"].dtype == bool
    with pytest.raises(KeyError, match="no topic '/nope'"):
        log.messages("/nope")
    with pytest.raises(KeyError, match="'missing' is missing"):
        log.channel_arrays("/contact", ["missing"])


def test_numpy_values_and_non_finite_numbers(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with RunRecorder(path, {}) as rec:
        rec.write("/events", np.int64(5), {"x": np.float32(0.5), "n": np.int64(3), "v": np.array([1.0, 2.0])})
        rec.write("/events", 6, {"x": math.nan, "n": 4, "v": np.array([math.inf, 2.0])})
    log = read_run(path)
    assert log.messages("/events") == [
        {"x": 0.5, "n": 3, "v": [1.0, 2.0]},
        {"x": None, "n": 4, "v": [None, 2.0]},  # JSON has no NaN or infinity
    ]
    x = log.channel_arrays("/events", ["x"])["x"]
    assert x[0] == 0.5 and math.isnan(x[1])
    raw = path.read_bytes()
    assert b"NaN" not in raw and b"Infinity" not in raw  # only valid JSON in the file


def test_closed_file_reads_in_the_standard_mcap_readers(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_sample_run(path, chunk_bytes=2048)
    expected = {topic: read_run(path).messages(topic) for topic in read_run(path).topics()}

    with open(path, "rb") as f:
        reader = make_reader(f)
        assert isinstance(reader, SeekingReader)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == sum(len(m) for m in expected.values())
        assert len(summary.chunk_indexes) > 3
        got: dict[str, list[Any]] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            json.loads(schema.data)
            got.setdefault(channel.topic, []).append(json.loads(message.data))
        assert got == expected
        names = [m.name for m in reader.iter_metadata()]
        assert names == ["rpsdt.run", "rpsdt.status"]
    with open(path, "rb") as f:  # the non-seeking reader, checking every CRC
        n_messages = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    assert n_messages == sum(len(m) for m in expected.values())


def test_file_cut_at_any_offset_reads_a_prefix(tmp_path: Path) -> None:
    full_path = tmp_path / "full.mcap"
    write_sample_run(full_path, n=120, chunk_bytes=256)
    data = full_path.read_bytes()
    full = read_run(full_path)
    full_messages = {topic: full.messages(topic) for topic in full.topics()}
    size = len(data)
    with open(full_path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunk_ends = [c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes]
    offsets = sorted(
        {
            *range(0, 120),  # magic, header, run metadata
            *range(120, size - 400, 41),  # inside chunks and message indexes
            *(end + d for end in chunk_ends for d in (-1, 0, 1)),  # a chunk just (in)complete
            *range(size - 400, size + 1, 3),  # status record, summary, footer, magic
        }
    )

    cut = tmp_path / "cut.mcap"
    previous = -1
    for offset in offsets:
        cut.write_bytes(data[:offset])
        log = read_run(cut)
        assert log.truncated == (offset < size), offset
        if log.status != "completed":  # cut before the status record
            assert log.status == "truncated", offset
        n_total = 0
        for topic in log.topics():
            got = log.messages(topic)
            assert got == full_messages[topic][: len(got)], (offset, topic)
            n_total += len(got)
        assert n_total >= previous, offset  # a longer prefix never reads fewer messages
        previous = n_total
    assert previous == sum(len(m) for m in full_messages.values())


def test_file_is_readable_while_the_run_goes_on(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with RunRecorder(path, {"scenario": "live"}) as rec:
        for i in range(100):
            rec.write("/substructure/plate", i * NS_PER_TICK, plate(i))
        rec.flush()
        live = read_run(path)
        assert (live.truncated, live.status, live.metadata) == (True, "truncated", {"scenario": "live"})
        assert live.messages("/substructure/plate") == [plate(i) for i in range(100)]
    assert read_run(path).status == "completed"


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    path.write_text("hello")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        read_run(path)
    path.write_bytes(b"")  # killed before the magic: an empty, truncated run
    assert (read_run(path).status, read_run(path).topics()) == ("truncated", [])


@pytest.mark.parametrize(
    ("error", "status"),
    [(None, "completed"), (SafetyStop("force limit"), "safe_stop"), (RuntimeError("x"), "error")],
)
def test_status_follows_how_the_block_ends(tmp_path: Path, error: Exception | None, status: str) -> None:
    path = tmp_path / "run.mcap"
    expected = pytest.raises(type(error)) if error else contextlib.nullcontext()
    with expected, RunRecorder(path, {}) as rec:
        rec.write("/events", 0, {"what": "start"})
        if error:
            raise error
    log = read_run(path)
    assert (log.status, log.truncated) == (status, False)


def test_close_is_idempotent_and_write_after_close_fails(tmp_path: Path) -> None:
    rec = RunRecorder(tmp_path / "run.mcap", {})
    rec.write("/events", 0, {"what": "start"})
    rec.close("safe_stop")
    rec.close("completed")  # ignored
    rec.__exit__(None, None, None)  # as a with-block around it would
    assert read_run(rec.path).status == "safe_stop"
    with pytest.raises(RecordingError, match="is closed"):
        rec.write("/events", 1, {"what": "late"})


def test_bad_input_is_refused_with_a_clear_message(tmp_path: Path) -> None:
    with RunRecorder(tmp_path / "run.mcap", {}) as rec:
        with pytest.raises(RecordingError, match=r"integer number of nanoseconds.*\(float\)"):
            rec.write("/events", 0.5, {"a": 1})  # type: ignore[arg-type]
        with pytest.raises(RecordingError, match=r"\[0, 2\*\*64\)"):
            rec.write("/events", -1, {"a": 1})
        with pytest.raises(RecordingError, match="start with '/'"):
            rec.write("events", 0, {"a": 1})
        with pytest.raises(RecordingError, match="reserved"):
            rec.write(STATUS_TOPIC, 0, {"a": 1})
        with pytest.raises(RecordingError, match="not JSON-serializable"):
            rec.write("/events", 0, {"a": object()})
        with pytest.raises(RecordingError, match="already declared"):
            rec.add_channel("/events")
        with pytest.raises(RecordingError, match="every_n"):
            rec.add_channel("/sslc", every_n=0)
    with pytest.raises(RecordingError, match="must map str to str"):
        RunRecorder(tmp_path / "x.mcap", {"n_steps": 3})  # type: ignore[dict-item]
    rec = RunRecorder(tmp_path / "y.mcap", {})
    with pytest.raises(RecordingError, match="run status must be one of"):
        rec.close("done")
    rec.close("completed")  # the refused call changed nothing
    assert read_run(rec.path).status == "completed"


# -- disk and permissions -------------------------------------------------------------------------


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(RecordingError, match=rf"{folder} is not writable"):
            RunRecorder(folder / "run.mcap", {})
    finally:
        folder.chmod(0o755)


def test_unwritable_folder_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "access", lambda *args, **kwargs: False)  # as for a non-root user
    with pytest.raises(RecordingError, match=rf"{tmp_path} is not writable.*choose another output folder"):
        RunRecorder(tmp_path / "run.mcap", {})


def test_folder_that_cannot_be_created_is_refused(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(RecordingError, match=r"cannot create the output folder .*file/runs"):
        RunRecorder(tmp_path / "file" / "runs" / "run.mcap", {})


def test_too_little_free_space_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match=rf"MB free in {tmp_path}, less than"):
        RunRecorder(tmp_path / "run.mcap", {}, min_free_bytes=2**62)
    assert not (tmp_path / "run.mcap").exists()


def _fill_disk_after(
    rec: RunRecorder, monkeypatch: pytest.MonkeyPatch, budget: int, transient: bool
) -> dict[str, bool]:
    """Make the log's file behave like a disk that fills up after ``budget`` more bytes.

    A transient full disk fails one write, then has room again (another process freed space).
    """
    real_write = rec._file.write
    state = {"full": False}

    def write(data: bytes | bytearray | memoryview) -> int:
        nonlocal budget
        if transient and state["full"]:
            return real_write(data)
        if len(data) > budget:
            real_write(bytes(data)[:budget])  # a partial chunk reaches the disk, as with ENOSPC
            budget = 0
            state["full"] = True
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        budget -= len(data)
        return real_write(data)

    monkeypatch.setattr(rec._file, "write", write)
    return state


@pytest.mark.parametrize("transient", [False, True])
def test_disk_full_mid_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, transient: bool) -> None:
    path = tmp_path / "run.mcap"
    written = 0
    recorder = RunRecorder(path, {"scenario": "full disk"}, chunk_bytes=1024)
    state = _fill_disk_after(recorder, monkeypatch, budget=5000, transient=transient)
    with pytest.raises(RecordingError) as error, recorder as rec:
        for i in range(10_000):
            written = i
            rec.write("/substructure/plate", i * NS_PER_TICK, plate(i))
    assert state["full"]
    assert str(path) in str(error.value) and "No space left on device" in str(error.value)
    assert "stay readable" in str(error.value)
    log = read_run(path)
    got = log.messages("/substructure/plate")
    assert got == [plate(i) for i in range(len(got))]
    assert log.metadata == {"scenario": "full disk"}
    if transient:  # close() found room again: nothing lost, the failed chunk is rewritten
        assert (log.status, log.truncated, len(got)) == ("error", False, written + 1)
    else:
        assert (log.status, log.truncated) == ("truncated", True)
        assert len(got) > 50


def test_interrupt_inside_the_mcap_writer_is_salvaged(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An exception raised inside the MCAP writer mid-chunk (no signal handler to hold back) is salvaged."""
    path = tmp_path / "run.mcap"
    recorder = RunRecorder(path, {}, chunk_bytes=1024)
    real_write = recorder._file.write
    calls = 0

    def write(data: bytes) -> int:
        nonlocal calls
        calls += 1
        if calls == 10:  # as if Ctrl-C landed inside the writer, half of a chunk in the file
            real_write(data[: len(data) // 2])
            raise KeyboardInterrupt
        return real_write(data)

    monkeypatch.setattr(recorder._file, "write", write)
    with pytest.raises(KeyboardInterrupt), recorder as rec:
        for i in range(1000):
            rec.write("/substructure/plate", i * NS_PER_TICK, plate(i))
    log = read_run(path)
    assert (log.status, log.truncated) == ("interrupted", False)
    got = log.messages("/substructure/plate")
    assert got == [plate(i) for i in range(len(got))] and len(got) > 100  # nothing lost
    with open(path, "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(got) + 1


# -- a writer process that is killed or interrupted -----------------------------------------------

CHILD = """
import sys, time
from pathlib import Path
from rpsdt_cosim.recording import RunRecorder, install_signal_handlers

install_signal_handlers()
with RunRecorder(Path(sys.argv[1]), {"scenario": "child"}, chunk_bytes=4096) as rec:
    i = 0
    while True:
        rec.write("/substructure/plate", i * 10_000, {"t": i * 1e-5, "z": 0.205 - 1e-6 * i, "i": i})
        i += 1
        if i == 3000:
            rec.flush()
            print("ready", flush=True)
"""


def _start_child(path: Path) -> subprocess.Popen[str]:
    src = str(Path(rpsdt_cosim.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert child.stdout is not None
    line = child.stdout.readline()  # blocks until the child has flushed 3000 messages
    assert line.strip() == "ready", child.communicate(timeout=10)
    time.sleep(0.2)  # let it write on, so that the signal lands mid-chunk
    return child


def test_writer_killed_with_sigkill_leaves_a_readable_prefix(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    child = _start_child(path)
    child.send_signal(signal.SIGKILL)
    child.communicate(timeout=10)
    assert child.returncode == -signal.SIGKILL
    log = read_run(path)
    assert (log.status, log.truncated, log.metadata) == ("truncated", True, {"scenario": "child"})
    got = log.messages("/substructure/plate")
    assert len(got) >= 3000
    assert [m["i"] for m in got] == list(range(len(got)))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_writer_stopped_by_signal_finishes_the_file(tmp_path: Path, sig: signal.Signals) -> None:
    path = tmp_path / "run.mcap"
    child = _start_child(path)
    child.send_signal(sig)
    child.communicate(timeout=10)
    if sig == signal.SIGTERM:
        assert child.returncode == 128 + signal.SIGTERM
    log = read_run(path)
    assert (log.status, log.truncated) == ("interrupted", False)
    got = log.messages("/substructure/plate")
    assert len(got) >= 3000
    assert [m["i"] for m in got] == list(range(len(got)))
    assert log.messages(STATUS_TOPIC) == [{"status": "interrupted", "n_messages": len(got)}]
    with open(path, "rb") as f:  # the signal was held back until the chunk was complete
        assert make_reader(f).get_summary() is not None
