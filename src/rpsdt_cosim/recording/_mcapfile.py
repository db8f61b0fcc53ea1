"""File-level mechanics of the run log, for :mod:`rpsdt_cosim.recording.writer`.

- :class:`LogFile`: the output file, unbuffered, so a chunk reaches the OS as soon as it is written.
- :func:`new_writer`: the run log's own MCAP writer (:mod:`rpsdt_cosim.recording._mcapformat`);
  :func:`commit_chunk` hands it the pending messages as one chunk.
- :func:`salvage`: the fallback when the writer can no longer be trusted: cut the file back to the
  last complete chunk and end it by hand (pending messages, a metadata record, footer).
- :func:`signals_deferred`: hold back SIGINT/SIGTERM/SIGHUP while the writer is mid-update;
  :func:`install_signal_handlers` turns those signals into exceptions.
- :func:`start_file`: create the file, header and run metadata record first, so they survive a kill.
- :func:`check_folder`: refuse an output folder that cannot be created, written or has no room.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, Literal

from mcap.well_known import MessageEncoding, SchemaEncoding

from .. import __version__
from ..errors import RecordingError
from ._mcapformat import McapWriter, Pending, build_chunk, channel_record, schema_record, unindexed_end

__all__ = ["Pending"]

Clock = Literal["sim", "lab"]
SIGNALS = [getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)]


def install_signal_handlers() -> Callable[[], None]:
    """Turn SIGINT, SIGTERM and SIGHUP into exceptions, so that ``with RunRecorder(...)`` closes.

    SIGINT raises ``KeyboardInterrupt`` (Python's default); SIGTERM and SIGHUP raise
    ``SystemExit(128 + signal number)``. The stack unwinds, :meth:`RunRecorder.__exit__` closes the
    log with status ``"interrupted"``, and the process exits. Call it from the main thread.

    Returns
    -------
    Callable[[], None]
        Puts the previous handlers back: ``restore = install_signal_handlers()``, then
        ``try: with RunRecorder(...) as rec: ... finally: restore()``.
    """

    def _raise(signum: int, frame: FrameType | None) -> None:
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise SystemExit(128 + signum)

    previous = {sig: signal.signal(sig, _raise) for sig in SIGNALS}

    def restore() -> None:
        for sig, handler in previous.items():
            signal.signal(sig, handler)

    return restore


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold back Python's SIGINT/SIGTERM/SIGHUP handlers while the MCAP writer is being updated.

    Their exceptions would otherwise land mid-chunk about a third of the time (a commit is that share
    of the writing time), leaving only the salvage path. A held-back signal is raised again on
    leaving. Handlers only run in the main thread: elsewhere there is nothing to hold back.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous: dict[int, Any] = {}
    try:
        for sig in SIGNALS:
            handler = signal.getsignal(sig)
            if callable(handler):
                previous[sig] = handler  # noted before the swap, so the finally always restores it
                signal.signal(sig, lambda signum, frame: caught.append(signum))
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in caught:
            signal.raise_signal(sig)


def check_folder(path: Path, min_free_bytes: int) -> None:
    """Create the folder of ``path`` if missing; refuse it if not writable or short of space."""
    folder, name = path.parent, path.name
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(
            f"cannot create the output folder {folder} for {name}: {exc.strerror}; "
            "choose another output folder (--out)"
        ) from exc
    if not os.access(folder, os.W_OK | os.X_OK):
        raise RecordingError(
            f"the output folder {folder} is not writable (permission denied), so {name} cannot be "
            "written; fix its permissions or choose another output folder (--out)"
        )
    free = shutil.disk_usage(folder).free
    if free < min_free_bytes:
        raise RecordingError(
            f"only {free / 1e6:.1f} MB free in {folder}, less than the {min_free_bytes / 1e6:.1f} MB "
            f"required to start {name}; free some space or choose another output folder (--out)"
        )


class LogFile:
    """The output file as the MCAP writer sees it: unbuffered, so a chunk is in the OS at once."""

    def __init__(self, path: Path, fsync: bool) -> None:
        self._raw = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by RunRecorder.close()
        self._fsync = fsync

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:  # a raw write may take only part of the buffer
            view = view[self._raw.write(view) or 0 :]
        return len(data)

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        # The bytes are already in the OS, enough to survive kill -9; fsync is for power loss.
        if self._fsync:
            os.fsync(self._raw.fileno())

    def truncate_to(self, offset: int) -> None:
        self._raw.seek(offset)
        self._raw.truncate(offset)

    def close(self) -> None:
        self._raw.close()


@dataclass
class Channel:
    """One topic's channel: its id in the file (also its schema id), schema, clock and decimation."""

    id: int
    topic: str
    schema_name: str
    schema_data: bytes
    clock: Clock
    every_n: int
    n_offered: int = 0  # write() calls so far, including those dropped by decimation
    schema_encoding: str = SchemaEncoding.JSONSchema
    message_encoding: str = MessageEncoding.JSON


def compression_type(name: str) -> str:
    """The chunk compression as the file names it: ``"zstd"``, ``"lz4"`` or (anything else) none."""
    return name if name in ("zstd", "lz4") else ""


def new_writer(file: LogFile, compression: str) -> McapWriter:
    """Start the MCAP writer on ``file`` (magic and header written)."""
    return McapWriter(file, compression, library=f"rpsdt-cosim/{__version__}")


def start_file(
    path: Path, fsync: bool, compression: str, metadata_name: str, metadata: Mapping[str, str]
) -> tuple[LogFile, McapWriter, int]:
    """Create the file with its header and the metadata record ``metadata_name``, in the OS at once.

    Returns the file, its MCAP writer and the offset after the record (the first complete chunk end).
    """
    try:
        file = LogFile(path, fsync)
    except OSError as exc:
        raise RecordingError(
            f"cannot create the run log {path}: {exc.strerror}; choose another output folder"
        ) from exc
    try:
        writer = new_writer(file, compression)
        writer.add_metadata(metadata_name, dict(metadata))
        file.flush()
        return file, writer, file.tell()
    except OSError as exc:
        file.close()
        raise RecordingError(f"cannot write the run log {path}: {exc.strerror}") from exc


def _records(channel: Channel) -> tuple[bytes, bytes]:
    """The Schema and Channel records of ``channel`` (its schema id is its channel id)."""
    metadata = {"clock": channel.clock, "every_n": str(channel.every_n)}
    return (
        schema_record(channel.id, channel.schema_name, channel.schema_encoding, channel.schema_data),
        channel_record(channel.id, channel.id, channel.topic, channel.message_encoding, metadata),
    )


def commit_chunk(
    writer: McapWriter, file: LogFile, new_channels: Sequence[Channel], pending: Sequence[Pending]
) -> int:
    """Register ``new_channels``, write ``pending`` as one chunk; return the file offset after it."""
    for channel in new_channels:
        writer.register(*_records(channel))
    writer.add_chunk(pending)
    file.flush()
    return file.tell()


def salvage(
    file: LogFile,
    good_offset: int,
    compression: str,
    channels: Sequence[Channel],
    pending: Sequence[Pending],
    metadata_name: str,
    record: dict[str, str],
) -> None:
    """End the file without the untrusted writer, keeping ``pending`` and every complete chunk.

    Cuts the file back to ``good_offset`` (the end of the last complete chunk), then writes the
    pending messages as one chunk, the metadata record ``metadata_name`` and a footer without summary.
    """
    file.truncate_to(good_offset)
    # The chunk repeats every schema and channel record (identically, as MCAP allows): the writer's
    # own record of which ones reached the file is what cannot be trusted here.
    chunk = b""
    if pending:
        chunk = build_chunk(b"".join(b"".join(_records(c)) for c in channels), pending, compression).data
    file.write(chunk + unindexed_end(metadata_name, record))
    file.flush()
