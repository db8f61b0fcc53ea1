"""The supervisory process's answers to the master's requests (one function per message type)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rpsdt_cosim.lab import parts as lab_parts
from rpsdt_cosim.lab.framing import Message
from rpsdt_cosim.spatial import Pose

if TYPE_CHECKING:
    from rpsdt_cosim.lab.supervisor import Supervisor


def handle(sup: Supervisor, msg: Message) -> None:
    """Answer ``msg``; every reply names the request in ``re``."""
    kind, re = msg["type"], msg["seq"]
    if kind == "hello":
        sup._send("hello", re=re, role="supervisor", configured=sup.ps is not None, **sup.ports)
        return
    if kind == "shutdown":
        sup._send("bye", re=re)
        sup.done = True
        return
    if kind == "configure":
        parts = lab_parts.build_parts_checked(msg)
        epoch = bytes.fromhex(str(msg["epoch"])) if msg.get("epoch") is not None else None
        sup.configure(parts, str(msg.get("clock", "stepped")), float(msg.get("silence_s", 0.5)), epoch)
        if msg.get("sensor_peer") is not None:  # a real cell: its controllers' and sensor's addresses
            _pin(sup, msg)
        sup._send("configured", re=re, **lab_parts.summary(parts), **sup.ports)
        return
    if kind == "pin":
        _pin(sup, msg)
        sup._send("pinned", re=re)
        return
    if kind == "status":
        sup._send("status", re=re, **sup.status())
        return
    if kind == "inject":
        for key in sup.faults:
            if key in msg:
                sup.faults[key] = type(sup.faults[key])(msg[key])
        sup._send("injected", re=re, **sup.faults)
        return
    ps = sup.ps
    if ps is None:
        sup._send("error", re=re, message=f"'{kind}' before 'configure'")
        return
    if kind in ("trial", "end_contact_phase"):
        _start(sup, msg)
        return
    if kind == "resume":
        job_id = int(msg["id"])
        if job_id in sup.results:
            sup.undelivered.add(job_id)
            sup._deliver(job_id)
        elif job_id == sup.job_id:
            sup._send("pending", re=re, id=job_id)
        else:
            sup._send("unknown", re=re, id=job_id)
        return
    if kind == "sslc_reset":
        ps.parts.sslc.reset(str(msg.get("by", "")), ps.lab_time_s)
        sup.stop_message = ""
        sup._send("reset", re=re, sslc_state=ps.parts.sslc.current.value)
        return
    if kind == "state":
        sup._send("state", re=re, state=ps.state())
        return
    if kind == "restore":
        ps.restore(msg["state"])
        sup._send("restored", re=re)
        return
    sup._send("error", re=re, message=f"unknown request '{kind}'")


def _start(sup: Supervisor, msg: Message) -> None:
    assert sup.ps is not None
    job_id, re = int(msg["id"]), msg["seq"]
    if job_id in sup.results:  # a repeat of a trial already done (the master lost our answer)
        sup.undelivered.add(job_id)
        sup._deliver(job_id)
        return
    if sup.job is not None:
        sup._send("error", re=re, id=job_id, kind="busy",
                  message=f"job {sup.job_id} is under way; resume it (id {sup.job_id}) before a new one")
        return
    if sup.stop_message:
        sup._send("error", re=re, id=job_id, kind="safety_stop",
                  message=f"SSLC is stopped ({sup.stop_message}); acknowledge with sslc_reset first")
        return
    job: Any = sup.ps.trial(Pose.from_list(msg["pose"])) if msg["type"] == "trial" else sup.ps.end_contact_phase()
    sup._send("accepted", re=re, id=job_id)
    sup.start_job(job_id, msg["type"], job)
    drops = sup.faults["drop_link_after_trials"]
    if drops > 0:  # fault injection: the master link breaks right after a trial was accepted
        sup.faults["drop_link_after_trials"] = drops - 1
        sup._drop_link()


def _pin(sup: Supervisor, msg: Message) -> None:
    rsi, egm = msg.get("rsi_peer"), msg.get("egm_peer")
    sup.pin(_addr(rsi) if rsi is not None else None, _addr(msg["sensor_peer"]),
            _addr(egm) if egm is not None else None)


def _addr(value: object) -> tuple[str, int]:
    """A ``[host, port]`` pair as the socket layer reports a datagram's source."""
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"an address must be [host, port], got {str(value)[:60]}")
    return str(value[0]), int(value[1])
