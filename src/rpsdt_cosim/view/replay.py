"""Replay a finished run to Foxglove: ``run.mcap`` (and its resumed segments) served on foxglove-sdk's
WebSocket server on loopback, at ``rate`` times simulated time, as the live view serves a running test.

Every channel is advertised before the first message, the replay waits for a client to subscribe (so a
viewer that connects a moment later still sees the start), then sends each message at its log time. The
bytes are the file's: JSON topics and the protobuf scene, with the file's log times.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import RecordingError
from rpsdt_cosim.recording import read_run
from rpsdt_cosim.recording.segments import segment_paths
from rpsdt_cosim.recording.writer import Channel
from rpsdt_cosim.view.live import DEFAULT_PORT, LiveView

LOOPBACK = "127.0.0.1"


@dataclass(frozen=True)
class Replayed:
    messages: int
    sim_span_s: float
    wall_s: float
    subscribed: bool


def _first_subscriber() -> Any:
    """A foxglove-sdk server listener whose ``event`` is set by the first subscription."""
    from foxglove.websocket import ServerListener

    class FirstSubscriber(ServerListener):
        def __init__(self) -> None:
            self.event = threading.Event()

        def on_subscribe(self, client: Any, channel: Any) -> None:
            self.event.set()

    return FirstSubscriber()


def run_messages(run_dir: Path) -> tuple[list[Channel], list[tuple[int, int, bytes]]]:
    """The run's channels and its messages ``(log time ns, channel index, bytes)`` in log-time order."""
    paths = segment_paths(run_dir)
    if not paths:
        raise RecordingError(f"{run_dir} has no run.mcap; pass a run folder (rpsdt-cosim SCENARIO --out DIR)")
    channels: dict[str, Channel] = {}
    messages: list[tuple[int, int, bytes]] = []
    for path in paths:
        log = read_run(path)
        for topic in log.topics():
            info = log.channel(topic)
            if topic not in channels:
                channels[topic] = Channel(len(channels), topic, info.schema_name, info.schema_data, "sim",
                                          info.every_n, schema_encoding=info.schema_encoding,
                                          message_encoding=info.message_encoding)
            cid = channels[topic].id
            messages += [(int(t), cid, data) for t, data in zip(log.log_times_ns(topic), log.raw_messages(topic),
                                                                strict=True)]
    messages.sort(key=lambda m: m[0])  # stable: each topic keeps its own order at equal times
    return list(channels.values()), messages


def replay(run_dir: Path, *, rate: float = 1.0, port: int = DEFAULT_PORT, wait_s: float = 60.0,
           linger_s: float = 2.0, on_ready: Callable[[str], None] | None = None) -> Replayed:
    """Serve ``run_dir`` once; ``rate`` = simulated seconds per wall second (0: as fast as possible).

    Waits up to ``wait_s`` for a client's first subscription (0: do not wait); ``on_ready`` gets the URL once
    every channel is advertised; the server stays up ``linger_s`` after the last message so clients get it.
    """
    if rate < 0:
        raise RecordingError(f"--rate {rate}: the replay rate must be >= 0 (0: as fast as possible)")
    channels, messages = run_messages(Path(run_dir))
    listener = _first_subscriber()
    live = LiveView(port, LOOPBACK, name=f"rpsdt-cosim replay of {Path(run_dir).name}", server_listener=listener)
    try:
        for ch in channels:
            live.declare(ch)
        if on_ready is not None:
            on_ready(live.url)
        subscribed = listener.event.wait(wait_s) if wait_s > 0 else listener.event.is_set()
        start = time.monotonic()
        t0 = messages[0][0] if messages else 0
        for t_ns, cid, data in messages:
            if rate > 0:
                delay = start + (t_ns - t0) * 1e-9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            live(channels[cid], t_ns, data)
        span = (messages[-1][0] - t0) * 1e-9 if messages else 0.0
        wall = time.monotonic() - start
        time.sleep(linger_s)
        return Replayed(len(messages), span, wall, subscribed)
    finally:
        live.close()
