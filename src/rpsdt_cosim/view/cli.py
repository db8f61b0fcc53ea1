"""``rpsdt-cosim view RUN_DIR [--replay]`` and ``rpsdt-cosim animate RUN_DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import RecordingError
from rpsdt_cosim.view import LAYOUT
from rpsdt_cosim.view.live import DEFAULT_PORT


def add_parsers(sub: Any) -> None:
    view = sub.add_parser("view", help="open a finished run in Foxglove: the file and layout, or --replay it "
                          "over a WebSocket on loopback")
    view.add_argument("run_dir", type=Path, help="the run folder (with run.mcap)")
    view.add_argument("--replay", action="store_true", help="serve the run on ws://127.0.0.1:PORT")
    view.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT})")
    view.add_argument("--rate", type=float, default=1.0,
                      help="simulated seconds per wall second (default 1; 0: as fast as possible)")
    view.add_argument("--wait", type=float, default=600.0, metavar="SECONDS",
                      help="wait this long for a viewer to subscribe before replaying (default 600)")
    anim = sub.add_parser("animate", help="write a GIF (or MP4, with ffmpeg) of a finished run")
    anim.add_argument("run_dir", type=Path, help="the run folder (with run.mcap)")
    anim.add_argument("--format", choices=("gif", "mp4"), default="gif")
    anim.add_argument("--frames", type=int, default=100, help="frames, evenly spaced in simulated time")
    anim.add_argument("--fps", type=int, default=20, help="frames per second of the file")
    anim.add_argument("--out", type=Path, default=None, help="default RUN_DIR/animation.<format>")


def cmd_view(args: argparse.Namespace) -> int:
    mcap = args.run_dir / "run.mcap"
    if not mcap.is_file():
        raise RecordingError(f"{args.run_dir} has no run.mcap; pass a run folder")
    if not args.replay:
        print(f"Foxglove: Open local file -> {mcap.resolve()}\n"
              f"then Layout -> Import from file -> {LAYOUT}\n"
              f"or: rpsdt-cosim view {args.run_dir} --replay, then Open connection -> ws://127.0.0.1:{args.port}")
        return 0
    from rpsdt_cosim.view.replay import replay

    def ready(url: str) -> None:
        pace = f"at {args.rate:g}x simulated time" if args.rate > 0 else "as fast as it goes"
        wait = f"; waiting up to {args.wait:g} s for a viewer" if args.wait > 0 else ""
        print(f"rpsdt-cosim: replaying {mcap} on {url} {pace} (Foxglove: Open connection, Foxglove "
              f"WebSocket){wait} ...", flush=True)

    done = replay(args.run_dir, rate=args.rate, port=args.port, wait_s=args.wait, on_ready=ready)
    print(f"rpsdt-cosim: sent {done.messages} messages over {done.sim_span_s:.3f} s of simulated time in "
          f"{done.wall_s:.1f} s" + ("" if done.subscribed else " (no viewer subscribed)"))
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from rpsdt_cosim.view.animate import animate

    print(animate(args.run_dir, args.out, fmt=args.format, frames=args.frames, fps=args.fps))
    return 0
