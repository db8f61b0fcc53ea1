"""Write a run log as MCAP: JSON messages with JSON Schema, one channel per topic.

The file must stay readable whatever ends the run, hence three rules. (1) ``write()`` only encodes
and appends to a list, never touching the MCAP writer, so a signal's exception inside ``write()``
cannot leave that half-updated. (2) About every ``chunk_bytes`` (or ``flush_interval_s``) the list
goes to the MCAP writer as one chunk and straight to the OS (unbuffered file): ``kill -9`` loses at
most the chunk in progress. (3) If anything interrupts that commit or ``finish()`` (Ctrl-C, SIGTERM,
a full disk), ``close()`` stops trusting the MCAP writer, cuts the file back to the last complete
chunk and ends it itself: pending messages, status record, footer (an MCAP without summary).

File mechanics (unbuffered file, chunk commit, salvage, signals) live in :mod:`._mcapfile`, the MCAP
records and summary in :mod:`._mcapformat`; this module keeps the recorder and its checks.
"""

from __future__ import annotations

import json
import logging
import math
import operator
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
import orjson

from ..errors import RecordingError, SafetyStop
from . import _mcapfile
from ._mcapfile import Channel, Clock, Pending, install_signal_handlers

__all__ = [
    "RUN_METADATA",
    "RUN_STATUSES",
    "STATUS_METADATA",
    "STATUS_TOPIC",
    "Channel",
    "Clock",
    "RunRecorder",
    "install_signal_handlers",
    "json_schema_for",
]

_log = logging.getLogger(__name__)

STATUS_TOPIC = "/run/status"
"""Topic of the message ``close()`` writes last: ``{"status": ..., "n_messages": ...}``."""
RUN_METADATA = "rpsdt.run"
"""Name of the metadata record holding the ``metadata`` given to :class:`RunRecorder`."""
STATUS_METADATA = "rpsdt.status"
"""Name of the metadata record ``close()`` writes: ``{"status": ..., "n_messages": ...}``."""
RUN_STATUSES = ("completed", "safe_stop", "interrupted", "error")
"""The statuses ``close()`` accepts (those of ``summary.json``)."""

_MESSAGE_OVERHEAD = 31  # bytes a Message record adds: opcode, length, channel, sequence, two times
_MAX_LOG_TIME = 2**64 - 1
_STATUS_SCHEMA = {
    "type": "object",
    "title": STATUS_TOPIC,
    "properties": {"status": {"type": "string"}, "n_messages": {"type": "number"}},
}


def _numpy_to_json(obj: object) -> Any:
    """Let numpy scalars and arrays through json (called only for types json does not know)."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


# Messages are encoded by orjson: 6x (a few floats) to 16x (a hose's 150) faster than the standard
# library, which formats floats in Python-level repr. orjson writes NaN and infinities as null, as JSON
# needs (the token NaN is not JSON, and Foxglove cannot parse it), and takes numpy arrays and scalars.
_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY
# The standard library's compact encoder, for what orjson refuses (non-str keys, non-contiguous arrays).
# It refuses NaN, so a non-finite value takes _finite_or_none (null) first.
_encode = json.JSONEncoder(separators=(",", ":"), allow_nan=False, default=_numpy_to_json).encode


def _finite_or_none(value: Any) -> Any:
    """Replace non-finite floats by None (JSON null), recursively."""
    if isinstance(value, np.ndarray | np.generic):
        value = value.tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_none(v) for v in value]
    return value


def json_schema_for(value: Any, title: str | None = None) -> dict[str, Any]:
    """Derive a simple JSON Schema from one example message.

    Parameters
    ----------
    value
        An example message. Numbers (int or float) become ``"number"``, bools ``"boolean"``,
        strings ``"string"``, lists ``"array"`` typed by their first item, dicts nested
        ``"object"``; None and other values are left open.
    title
        Optional schema title.
    """
    schema: dict[str, Any]
    if isinstance(value, bool | np.bool_):
        schema = {"type": "boolean"}
    elif isinstance(value, int | float | np.number):
        schema = {"type": "number"}
    elif isinstance(value, str):
        schema = {"type": "string"}
    elif isinstance(value, Mapping):
        schema = {"type": "object", "properties": {str(k): json_schema_for(v) for k, v in value.items()}}
    elif isinstance(value, list | tuple | np.ndarray):
        schema = {"type": "array"}
        if len(value) > 0:
            schema["items"] = json_schema_for(value[0])
    else:
        schema = {}
    return schema if title is None else {"title": title, **schema}


class RunRecorder:
    """Write the MCAP log of one run, incrementally and always readable.

    Parameters
    ----------
    path
        The ``.mcap`` file (replaced if it exists); its folder is created if missing.
    metadata
        Run-level strings (scenario, versions, ...), written first as the metadata record
        ``"rpsdt.run"``, so they survive even a hard kill.
    chunk_bytes
        Uncompressed payload per chunk: what a hard kill can lose.
    flush_interval_s
        Wall-clock seconds after which pending messages are written even if the chunk is not full.
    min_free_bytes
        Refuse to start with less free space than this in the folder.
    compression
        Chunk compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    fsync
        Also ``fsync`` after each chunk, to survive power loss and not only process death.

    Raises
    ------
    RecordingError
        The folder cannot be created or written, has too little free space, or the file cannot be
        opened. The message names the path and what to do.

    Notes
    -----
    As a context manager, leaving the block closes the file with status ``"completed"``,
    ``"safe_stop"`` (:class:`~rpsdt_cosim.errors.SafetyStop`), ``"interrupted"``
    (``KeyboardInterrupt``, ``SystemExit``) or ``"error"`` (any other exception), unless
    :meth:`close` was called first with an explicit status. Write from one thread only.
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, str],
        *,
        chunk_bytes: int = 64 * 1024,
        flush_interval_s: float = 1.0,
        min_free_bytes: int = 50 * 1024**2,
        compression: Literal["zstd", "lz4", "none"] = "zstd",
        fsync: bool = False,
    ) -> None:
        self.path = Path(path)
        bad = [(k, v) for k, v in metadata.items() if not (isinstance(k, str) and isinstance(v, str))]
        if bad:
            raise RecordingError(
                f"run metadata for {self.path} must map str to str, but {bad[0][0]!r} -> {bad[0][1]!r} "
                "does not; convert the value with str()"
            )
        _mcapfile.check_folder(self.path, min_free_bytes)
        self._chunk_bytes = chunk_bytes
        self._flush_interval_s = flush_interval_s
        self._compression = _mcapfile.compression_type(compression)
        self._by_topic: dict[str, Channel] = {}
        self._declared: dict[str, tuple[str | None, Clock, int]] = {}  # schema from the first message
        self._channels: list[Channel] = []  # in id order: a channel's id is its place + 1
        self._lab_ids: set[int] = set()
        self._status_channel = self._new_channel(STATUS_TOPIC, "rpsdt.run.status", _STATUS_SCHEMA, "sim", 1)
        self._n_registered = 0  # channels already handed to the MCAP writer
        self._pending: list[Pending] = []  # (channel id, log time, data, sequence)
        self._pending_bytes = 0
        self._n_committed = 0
        self._last_sim_time_ns = 0  # latest simulation log time; the status message goes there
        self._dirty = False  # True while, or after a failure while, the MCAP writer is mid-update
        self._closed = False
        self._status_queued = False
        # _good_offset: the end of the last complete chunk
        self._file, self._writer, self._good_offset = _mcapfile.start_file(
            self.path, fsync, self._compression, RUN_METADATA, metadata
        )
        self._last_flush = time.monotonic()
        #: Called with (channel, log time, encoded message) for every message kept: a live view's feed.
        self.tee: Callable[[Channel, int, bytes], None] | None = None

    def _new_channel(
        self, topic: str, schema_name: str | None, schema: Mapping[str, Any], clock: Clock, every_n: int
    ) -> Channel:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            schema_name=schema_name or topic.strip("/").replace("/", "."),
            schema_data=json.dumps(schema, separators=(",", ":")).encode(),
            clock=clock,
            every_n=every_n,
        )
        self._channels.append(channel)
        if topic != STATUS_TOPIC:
            self._by_topic[topic] = channel
        if clock == "lab":
            self._lab_ids.add(channel.id)
        return channel

    def add_channel(
        self,
        topic: str,
        schema_name: str | None = None,
        json_schema: Mapping[str, Any] | None = None,
        *,
        every_n: int = 1,
        clock: Clock = "sim",
    ) -> None:
        """Declare a topic before its first message.

        Parameters
        ----------
        topic
            Topic name starting with ``/`` (``/substructure/plate``, ``/contact``, ...).
        schema_name
            Schema name; default the topic without the leading slash, dotted.
        json_schema
            JSON Schema of the messages, an ``"object"``; None derives one from the first message
            with :func:`json_schema_for`.
        every_n
            Decimation: keep the 1st, (n+1)-th, (2n+1)-th ... message written to this topic. A
            message's MCAP ``sequence`` is its index before decimation.
        clock
            What ``log_time_ns`` means on this topic: ``"sim"`` (simulation time) or ``"lab"``.

        Raises
        ------
        RecordingError
            The topic is malformed, reserved or already declared, or an argument is invalid.
        """
        self._check_new_topic(topic)
        if isinstance(every_n, bool) or not isinstance(every_n, int) or every_n < 1:
            raise RecordingError(f"every_n for topic {topic} must be an integer >= 1, but was {every_n!r}")
        if clock not in ("sim", "lab"):
            raise RecordingError(f"clock for topic {topic} must be 'sim' or 'lab', but was {clock!r}")
        if json_schema is None:
            self._declared[topic] = (schema_name, clock, every_n)
        elif json_schema.get("type") != "object":
            raise RecordingError(
                f"the JSON Schema of topic {topic} must have \"type\": \"object\", "
                f"but has {json_schema.get('type')!r}"
            )
        else:
            self._new_channel(topic, schema_name, json_schema, clock, every_n)

    def add_encoded_channel(
        self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes, message_encoding: str,
        *, clock: Clock = "sim",
    ) -> None:
        """Declare a topic whose messages are already encoded (e.g. Foxglove's protobuf schemas).

        Its messages go in with :meth:`write_encoded`; readers of this package leave them undecoded.
        """
        self._check_new_topic(topic)
        if clock not in ("sim", "lab"):
            raise RecordingError(f"clock for topic {topic} must be 'sim' or 'lab', but was {clock!r}")
        channel = Channel(id=len(self._channels) + 1, topic=topic, schema_name=schema_name,
                          schema_data=bytes(schema_data), clock=clock, every_n=1,
                          schema_encoding=schema_encoding, message_encoding=message_encoding)
        self._channels.append(channel)
        self._by_topic[topic] = channel
        if clock == "lab":
            self._lab_ids.add(channel.id)

    def write_encoded(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Record one message already encoded for a channel declared with :meth:`add_encoded_channel`."""
        if self._closed:
            raise RecordingError(f"the run log {self.path} is closed; nothing more can be written to it")
        channel = self._by_topic.get(topic)
        if channel is None or channel.message_encoding == "json":
            raise RecordingError(f"topic {topic} of {self.path} was not declared with add_encoded_channel")
        if type(log_time_ns) is not int or not 0 <= log_time_ns <= _MAX_LOG_TIME:
            log_time_ns = self._checked_time(topic, log_time_ns)
        n = channel.n_offered
        channel.n_offered = n + 1
        self._pending.append((channel.id, log_time_ns, data, n & 0xFFFFFFFF))
        self._pending_bytes += len(data) + _MESSAGE_OVERHEAD
        if self.tee is not None:
            self.tee(channel, log_time_ns, data)
        if self._pending_bytes >= self._chunk_bytes or time.monotonic() - self._last_flush >= self._flush_interval_s:
            self._commit()

    def _check_new_topic(self, topic: str) -> None:
        if self._closed:
            raise RecordingError(f"the run log {self.path} is closed; topic {topic} cannot be added")
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise RecordingError(f"topic names start with '/', but {topic!r} does not ({self.path})")
        if topic == STATUS_TOPIC:
            raise RecordingError(f"topic {STATUS_TOPIC} is reserved for the run status written by close()")
        if topic in self._by_topic or topic in self._declared:
            raise RecordingError(f"topic {topic} of {self.path} is already declared; declare it once")

    def _first_message(self, topic: str, message: Mapping[str, Any]) -> Channel:
        """Create the channel of a topic whose schema comes from its first message."""
        if not isinstance(message, Mapping):
            raise RecordingError(f"messages are dicts, but the first on {topic} is {type(message).__name__}")
        if topic in self._declared:
            schema_name, clock, every_n = self._declared.pop(topic)
        else:
            self._check_new_topic(topic)
            schema_name, clock, every_n = None, "sim", 1
        return self._new_channel(topic, schema_name, json_schema_for(message, title=topic), clock, every_n)

    def write(self, topic: str, log_time_ns: int, message: Mapping[str, Any]) -> None:
        """Record one message.

        Parameters
        ----------
        topic
            E.g. ``/substructure/plate``; created on first use, with a schema derived from this
            message, unless declared with :meth:`add_channel`.
        log_time_ns
            Integer nanoseconds >= 0 on the topic's clock (simulation time unless declared with
            ``clock="lab"``). Build it from integer ticks, never from a float sum.
        message
            JSON-serializable dict; numpy scalars and arrays are accepted, non-finite floats are
            stored as ``null``. By convention it carries ``"t"``, the same time in seconds.

        Raises
        ------
        RecordingError
            The recorder is closed, the time or message is invalid, or the file cannot be written
            (what was written before stays readable).
        """
        if self._closed:
            raise RecordingError(f"the run log {self.path} is closed; nothing more can be written to it")
        channel = self._by_topic.get(topic)
        if channel is None:
            channel = self._first_message(topic, message)
        n = channel.n_offered
        channel.n_offered = n + 1
        if n % channel.every_n:
            return
        if type(log_time_ns) is not int or not 0 <= log_time_ns <= _MAX_LOG_TIME:
            log_time_ns = self._checked_time(topic, log_time_ns)
        try:
            data = orjson.dumps(message, default=_numpy_to_json, option=_ORJSON_OPTIONS)
        except TypeError:  # orjson.JSONEncodeError: something only the standard library takes, or nothing
            data = self._encode_slowly(topic, log_time_ns, message)
        self._pending.append((channel.id, log_time_ns, data, n & 0xFFFFFFFF))
        self._pending_bytes += len(data) + _MESSAGE_OVERHEAD
        if self.tee is not None:
            self.tee(channel, log_time_ns, data)
        if (
            self._pending_bytes >= self._chunk_bytes
            or time.monotonic() - self._last_flush >= self._flush_interval_s
        ):
            self._commit()

    @staticmethod
    def _checked_time(topic: str, log_time_ns: Any) -> int:
        try:
            value = operator.index(log_time_ns)  # accepts numpy integers, refuses floats
        except TypeError:
            raise RecordingError(
                f"log_time_ns on {topic} must be an integer number of nanoseconds, but was "
                f"{log_time_ns!r} ({type(log_time_ns).__name__}); convert integer ticks, not float seconds"
            ) from None
        if not 0 <= value <= _MAX_LOG_TIME:
            raise RecordingError(f"log_time_ns on {topic} must be in [0, 2**64), but was {value}")
        return value

    @staticmethod
    def _encode_slowly(topic: str, log_time_ns: int, message: Mapping[str, Any]) -> bytes:
        try:
            return _encode(_finite_or_none(message)).encode()
        except (ValueError, TypeError, RecursionError) as exc:
            raise RecordingError(
                f"the message on {topic} at log time {log_time_ns} ns is not JSON-serializable: {exc}"
            ) from exc

    def flush(self) -> None:
        """Write the pending messages now as one chunk (e.g. at the end of a contact phase)."""
        if not self._closed and self._pending:
            self._commit()

    def _commit(self) -> None:
        """Hand the pending messages to the MCAP writer as one chunk, and the chunk to the file."""
        if self._dirty:
            raise RecordingError(
                f"an earlier write to {self.path} failed or was interrupted; close the recorder, "
                "the file keeps everything recorded before"
            )
        with _mcapfile.signals_deferred():
            self._dirty = True  # stays True if anything below raises; close() then salvages
            pending = self._pending
            try:
                offset = _mcapfile.commit_chunk(self._writer, self._file, self._channels[self._n_registered :], pending)
            except OSError as exc:
                raise self._write_error(exc) from exc
            last_sim_time = self._pending_sim_time()
            self._last_flush = time.monotonic()
            self._n_registered = len(self._channels)
            self._n_committed += len(pending)
            self._last_sim_time_ns = last_sim_time
            self._good_offset = offset
            self._pending = []
            self._pending_bytes = 0
            self._dirty = False

    def _pending_sim_time(self) -> int:
        """The latest simulation log time, committed or pending."""
        lab = self._lab_ids
        return max([self._last_sim_time_ns] + [item[1] for item in self._pending if item[0] not in lab])

    def _write_error(self, exc: OSError) -> RecordingError:
        return RecordingError(
            f"cannot write the run log {self.path}: {exc.strerror or exc}. The {self._n_committed} "
            f"messages written before (to simulation time {self._last_sim_time_ns} ns) stay readable; "
            "free disk space or choose another output folder (--out)"
        )

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    @property
    def n_messages(self) -> int:
        """Messages recorded so far (after decimation, without the status message)."""
        return self._n_committed + len(self._pending) - self._status_queued

    def close(self, status: str = "completed") -> None:
        """Finish the file: a ``/run/status`` message, a status metadata record, the summary.

        Only the first call does anything, so it is safe from ``finally`` and ``__exit__``.

        Parameters
        ----------
        status
            ``"completed"``, ``"safe_stop"``, ``"interrupted"`` or ``"error"``.

        Raises
        ------
        RecordingError
            The status is unknown, or the end of the file could not be written (the file still
            holds every complete chunk; ``read_run`` then reports it as truncated).
        """
        if self._closed:
            return
        if status not in RUN_STATUSES:
            raise RecordingError(f"run status must be one of {', '.join(RUN_STATUSES)}, but was {status!r}")
        self._closed = True
        try:
            with _mcapfile.signals_deferred():
                self._close(status)
        except OSError as exc:
            raise self._write_error(exc) from exc
        finally:
            self._file.close()

    def _close(self, status: str) -> None:
        if self._dirty:  # an earlier commit failed or was interrupted
            self._salvage(status)
            return
        try:
            self._finish(status)
        except BaseException:
            # Failed or interrupted inside the MCAP writer: end the file without it, and let the
            # original exception go on.
            self._salvage(status)
            raise

    def _queue_status(self, status: str) -> dict[str, str]:
        """Queue the ``/run/status`` message (once) and return the status metadata record."""
        if not self._status_queued:
            self._last_sim_time_ns = self._pending_sim_time()
            data = _encode({"status": status, "n_messages": self.n_messages}).encode()
            self._pending.append((self._status_channel.id, self._last_sim_time_ns, data, 0))
            self._status_queued = True
        return {"status": status, "n_messages": str(self.n_messages)}

    def _finish(self, status: str) -> None:
        record = self._queue_status(status)
        self._commit()
        self._dirty = True
        self._writer.add_metadata(STATUS_METADATA, record)
        self._writer.finish()
        self._dirty = False

    def _salvage(self, status: str) -> None:
        """End the file without the untrusted MCAP writer, keeping every message recorded."""
        record = self._queue_status(status)
        try:
            _mcapfile.salvage(
                self._file, self._good_offset, self._compression, self._channels, self._pending, STATUS_METADATA,
                record,
            )
        except OSError:
            # No room for the pending messages (disk full, file-size limit): the messages of the last
            # complete chunk are kept, and the file still ends properly, with its status.
            status_only = [item for item in self._pending if item[0] == self._status_channel.id]
            _mcapfile.salvage(
                self._file, self._good_offset, self._compression, self._channels, status_only, STATUS_METADATA,
                record,
            )
        self._pending = []

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            status = "completed"
        elif issubclass(exc_type, SafetyStop):
            status = "safe_stop"
        elif issubclass(exc_type, KeyboardInterrupt | SystemExit):
            status = "interrupted"
        else:
            status = "error"
        try:
            self.close(status)
        except RecordingError as close_exc:
            if exc_type is None:
                raise
            # Do not hide the exception that ended the run behind a failure to finish the log.
            _log.error("%s", close_exc)
