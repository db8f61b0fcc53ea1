"""Ending an MCAP log whose writer died before closing it (the supervisor does this for a dead run)."""

from __future__ import annotations

import sys
from pathlib import Path

from rpsdt_cosim.recording._mcapformat import MAGIC, OP_DATA_END, unindexed_end
from rpsdt_cosim.recording.writer import STATUS_METADATA

_RECORD_HEAD = 9  # opcode u8, length u64 (little-endian)


def end_unfinished_log(path: Path, status: str) -> bool:
    """End an MCAP file its writer never closed: cut after its last complete record, add the status
    record, a data end and a footer.  False if the file is missing, not MCAP or was already closed."""
    try:
        with open(path, "r+b") as f:
            data = f.read()
            if not data.startswith(MAGIC):
                return False
            pos = good = len(MAGIC)
            while pos + _RECORD_HEAD <= len(data):
                op = data[pos]
                end = pos + _RECORD_HEAD + int.from_bytes(data[pos + 1 : pos + _RECORD_HEAD], "little")
                if end > len(data):
                    break
                if op == OP_DATA_END:
                    return False  # closed by its writer after all
                pos = good = end
            f.seek(good)
            f.truncate()
            f.write(unindexed_end(STATUS_METADATA, {"status": status, "n_messages": "unknown"}))
    except OSError as exc:
        print(f"rpsdt-cosim: warning: cannot end the log {path}: {exc.strerror or exc}", file=sys.stderr)
        return False
    return True
