"""A live view of a running test: the run log's messages, as they are written, on foxglove-sdk's WebSocket
server (loopback only by default), so Foxglove can watch a lab test that takes hours.

Foxglove: *Open connection* -> *Foxglove WebSocket* -> ``ws://127.0.0.1:8765``. The messages are the same
bytes as in ``run.mcap`` (JSON topics and the protobuf scene), with the same log times.
"""

from __future__ import annotations

import warnings
from typing import Any

from rpsdt_cosim.errors import RecordingError
from rpsdt_cosim.recording.writer import Channel

DEFAULT_PORT = 8765


class LiveView:
    """A WebSocket server fed by :attr:`RunRecorder.tee`; ``port=0`` picks a free port."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", name: str = "rpsdt-cosim",
                 server_listener: Any = None) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            import foxglove
        self._fox = foxglove
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                                 server_listener=server_listener)
        except Exception as exc:  # the SDK raises its own error type for a port in use
            raise RecordingError(f"cannot start the live view on {host}:{port}: {exc}; choose another port "
                                 "(--live PORT)") from None
        self.host = host
        self.port: int = self._server.port
        self._channels: dict[int, Any] = {}

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def declare(self, channel: Channel) -> Any:
        """Advertise ``channel`` to clients now (a live run does it on its first message)."""
        out = self._channels.get(channel.id)
        if out is None:
            schema = self._fox.Schema(name=channel.schema_name, encoding=channel.schema_encoding,
                                      data=channel.schema_data)
            out = self._channels[channel.id] = self._fox.Channel(
                channel.topic, schema=schema, message_encoding=channel.message_encoding, context=self._context)
        return out

    def __call__(self, channel: Channel, log_time_ns: int, data: bytes) -> None:
        self.declare(channel).log(data, log_time=log_time_ns)

    def close(self) -> None:
        self._server.stop()
