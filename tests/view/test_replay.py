"""Replaying a finished run over foxglove-sdk's WebSocket server on loopback: a client is advertised every
channel of run.mcap with its schema, subscribes, and receives the file's own messages at their log times."""

from __future__ import annotations

import json
import queue
import struct
import threading
from pathlib import Path

from ws_client import WsClient

from rpsdt_cosim.recording import read_run
from rpsdt_cosim.view.replay import Replayed, replay

#: Generous: the replay thread, the server and this client share a loaded 2-core machine.
TIMEOUT_S = 60.0


def test_replay_advertises_the_schemas_and_sends_the_file_s_messages(aar_run: Path) -> None:
    urls: queue.Queue[str] = queue.Queue()
    done: list[Replayed] = []
    thread = threading.Thread(target=lambda: done.append(replay(aar_run, rate=1.0, port=0, wait_s=TIMEOUT_S,
                                                                linger_s=3.0, on_ready=urls.put)), daemon=True)
    thread.start()
    url = urls.get(timeout=TIMEOUT_S)
    assert url.startswith("ws://127.0.0.1:")  # loopback only
    client = WsClient(int(url.rsplit(":", 1)[1]), TIMEOUT_S)
    try:
        assert "101" in client.status_line
        channels: dict[int, dict[str, object]] = {}
        while "/pseudostep" not in {c["topic"] for c in channels.values()}:
            op, payload = client.frame()
            if op == 0x1:
                msg = json.loads(payload)
                if msg.get("op") == "advertise":
                    channels.update({int(c["id"]): c for c in msg["channels"]})
        by_topic = {c["topic"]: (cid, c) for cid, c in channels.items()}
        assert by_topic["/foxglove/tf"][1]["schemaName"] == "foxglove.FrameTransforms"
        assert by_topic["/foxglove/scene"][1]["schemaName"] == "foxglove.SceneUpdate"
        assert by_topic["/lab/joints"][1]["schemaName"] == "rpsdt.LabJoints"
        assert "properties" in json.loads(str(by_topic["/pseudostep"][1]["schema"]))  # the JSON Schema itself
        client.send_json({"op": "subscribe", "subscriptions": [{"id": cid, "channelId": cid} for cid in channels]})
        thread.join(TIMEOUT_S * 3)
        frames = client.frames_for(3.0) if thread.is_alive() else client.frames_for(1.0)
    finally:
        client.close()
    assert done and done[0].subscribed and done[0].messages > 0
    got: dict[str, list[tuple[int, bytes]]] = {}
    for op, payload in frames:
        if op == 0x2 and payload[0] == 0x01:  # message data: subscription id, log time, the message
            sub, t_ns = struct.unpack("<IQ", payload[1:13])
            got.setdefault(str(channels[sub]["topic"]), []).append((t_ns, payload[13:]))
    log = read_run(aar_run / "run.mcap")
    assert len(got.get("/pseudostep", [])) > 10 and len(got.get("/foxglove/tf", [])) > 10
    for topic, received in got.items():  # the file's bytes at the file's log times, in order
        want = list(zip(log.log_times_ns(topic).tolist(), log.raw_messages(topic), strict=True))
        it = iter(want)  # an in-order subsequence of the file's (log time, bytes)
        assert all(any(m == w for w in it) for m in received), topic
