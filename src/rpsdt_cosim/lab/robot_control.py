"""The robot-controller emulator's control port: authenticated framed JSON requests, one thread each.

At most ``MAX_CONNECTIONS`` connections are served at once (more are closed at accept); each must
authenticate within ``HANDSHAKE_TIMEOUT_S``; the first ``master`` is the master and only its requests
change anything (configure, start, inject, rsi_restart, state, restore, shutdown); an observer may ask
``hello`` and ``status``.  ``configure`` builds the cycle (:mod:`robot_server`) of the scenario named.
"""

from __future__ import annotations

import socket
import threading
import time
from typing import Any

from rpsdt_cosim.lab import parts as lab_parts
from rpsdt_cosim.lab.robot_server import (
    HANDSHAKE_TIMEOUT_S,
    MAX_CONNECTIONS,
    OBSERVER_REQUESTS,
    RsiLoop,
    start_loop,
)


class ControlServer:
    """The emulator's control port: authenticated framed JSON requests, a bounded thread per connection."""

    def __init__(self, host: str, port: int, secret: bytes) -> None:
        self.host, self._secret = host, secret
        self.listener = socket.create_server((host, port))
        self.loop: RsiLoop | None = None
        self.done = threading.Event()
        self._slots = threading.BoundedSemaphore(MAX_CONNECTIONS)
        self._lock = threading.Lock()  # one request at a time, whichever connection it came on
        self.master: socket.socket | None = None
        self.refused = {"connections": 0, "auth": 0, "frames": 0, "takeover": 0, "not_master": 0}

    @property
    def port(self) -> int:
        return int(self.listener.getsockname()[1])

    def serve_forever(self) -> None:
        """Accept connections until ``shutdown``; then stop the cycle and close everything."""
        self.listener.settimeout(0.1)
        while not self.done.is_set():
            try:
                conn, _ = self.listener.accept()
            except TimeoutError:
                continue
            except OSError:
                self.refused["connections"] += 1
                continue
            if not self._slots.acquire(blocking=False):
                self.refused["connections"] += 1
                conn.close()
                continue
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()
        if self.loop is not None:
            self.loop.close()
        self.listener.close()

    def _serve(self, conn: socket.socket) -> None:
        try:
            with conn:
                self._converse(conn)
        finally:
            with self._lock:
                if self.master is conn:
                    self.master = None
            self._slots.release()

    def _converse(self, conn: socket.socket) -> None:
        from rpsdt_cosim.lab.framing import FrameDecoder, FrameEncoder, FramingError, ServerHandshake

        decoder, hs = FrameDecoder(), ServerHandshake(self._secret, "robot")
        tx: FrameEncoder | None = None
        role = "pending"
        deadline = time.monotonic() + HANDSHAKE_TIMEOUT_S
        try:
            conn.sendall(hs.challenge())
            while not self.done.is_set():
                conn.settimeout(max(deadline - time.monotonic(), 0.01) if tx is None else 0.5)
                try:
                    data = conn.recv(65536)
                except TimeoutError:
                    if tx is None:
                        self.refused["auth"] += 1  # too slow to authenticate: holds a slot no longer
                        return
                    continue
                if not data:
                    return
                decoder.push(data)
                while (msg := decoder.next()) is not None:
                    if tx is None:
                        role, c2s, s2c = hs.verify(msg)
                        decoder.set_key(c2s)
                        tx = FrameEncoder(s2c)
                        with self._lock:
                            if role == "master" and self.master is not None:
                                self.refused["takeover"] += 1
                                conn.sendall(tx.frame("refused", message="another master is connected"))
                                return
                            if role == "master":
                                self.master = conn
                        conn.sendall(tx.frame("welcome", role=role))
                        continue
                    kind, payload = self._answer(msg, role == "master")
                    conn.sendall(tx.frame(kind, **payload))
        except FramingError:  # a bad handshake or frame closes the connection, nothing else
            self.refused["auth" if tx is None else "frames"] += 1
        except OSError:
            return

    def _answer(self, msg: dict[str, Any], is_master: bool) -> tuple[str, dict[str, Any]]:
        if not is_master and msg["type"] not in OBSERVER_REQUESTS:
            self.refused["not_master"] += 1
            return "error", {"re": msg["seq"], "kind": "not_master",
                             "message": f"'{str(msg['type'])[:20]}' is the master's; this link is an observer"}
        try:
            with self._lock:
                kind, payload = self._handle(msg)
        except Exception as exc:  # a bad request never takes the emulator down
            kind, payload = "error", {"message": f"{type(exc).__name__}: {str(exc)[:300]}"}
        return kind, {"re": msg["seq"], **payload}

    def _handle(self, msg: dict[str, Any]) -> tuple[str, dict[str, Any]]:
        kind = msg["type"]
        if kind == "hello":
            return "hello", {"role": "robot", "configured": self.loop is not None}
        if kind == "configure":
            if self.loop is not None:
                self.loop.close()
                self.loop = None
            self.loop = start_loop(msg, self.host, self._secret, start=bool(msg.get("start", True)))
            return "configured", {**lab_parts.summary(self.loop.parts), **self.loop.sources()}
        if kind == "shutdown":
            self.done.set()
            return "bye", {}
        loop = self.loop
        if loop is None:
            raise RuntimeError(f"'{kind}' before 'configure'")
        if kind == "start":
            if not loop.is_alive() and not loop.quit.is_set():
                loop.start()
            return "started", {}
        if kind == "status":
            return "status", {**loop.status(), "refused": dict(self.refused),
                              "threads": threading.active_count()}
        if kind == "inject":
            f = loop.faults
            f.loss, f.reorder = float(msg.get("sensor_loss", f.loss)), float(msg.get("sensor_reorder", f.reorder))
            f.rng.seed(int(msg.get("seed", 0)))
            return "injected", {}
        if kind == "rsi_restart":
            loop.restart()
            return "restarted", {}
        if kind == "state":
            return "state", {"state": loop.state()}
        if kind == "restore":
            loop.restore(msg["state"])
            return "restored", {}
        raise RuntimeError(f"unknown request '{kind}'")
