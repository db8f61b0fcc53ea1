"""An animation of a finished run from its log: the plate and the ball (drop test) or the hose, drogue and
probe (AAR), side view (x-z of the simulation frame), with the measured contact force.

GIF through matplotlib's Pillow writer; MP4 only where ``ffmpeg`` is on the PATH (matplotlib's FFMpeg
writer needs the program). Frames are evenly spaced in simulated time over the run; each shows the last
logged sample at or before its time. The scenario file named in the log's metadata gives the bodies'
shapes (read without the run's ``--set`` overrides, which the log does not keep).
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rpsdt_cosim.errors import RecordingError
from rpsdt_cosim.recording import read_run
from rpsdt_cosim.report._mpl import pyplot
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.scenario.model import Scenario
from rpsdt_cosim.view.scene import _Body, _hose_lines

FORMATS = ("gif", "mp4")


class _Track:
    """One topic's messages, sampled at the latest message at or before a time."""

    def __init__(self, times_ns: np.ndarray, messages: list[dict[str, Any]]) -> None:
        self.t, self.m = times_ns, messages

    def at(self, t_ns: int) -> dict[str, Any]:
        return self.m[max(0, int(np.searchsorted(self.t, t_ns, side="right")) - 1)]


def _scenario(run_dir: Path, metadata: Mapping[str, str]) -> Scenario:
    name = metadata.get("scenario_file", "")
    for candidate in (Path(name), run_dir / name, Path.cwd() / name):
        if name and candidate.is_file():
            return load_scenario(candidate)
    raise RecordingError(f"{run_dir}/run.mcap names the scenario file '{name}', which is not found from here; run "
                         "the animation from the folder the run was started in")


def ffmpeg_available() -> bool:
    return shutil.which("ffmpeg") is not None


def animate(run_dir: Path, out: Path | None = None, *, fmt: str = "gif", frames: int = 100, fps: int = 20) -> Path:
    """Write ``RUN_DIR/animation.<fmt>`` (or ``out``) with ``frames`` frames; returns its path."""
    if fmt not in FORMATS:
        raise RecordingError(f"--format {fmt}: choose one of {', '.join(FORMATS)}")
    if fmt == "mp4" and not ffmpeg_available():
        raise RecordingError("--format mp4 needs ffmpeg on the PATH, which this machine does not have; "
                             "use --format gif (Pillow, always available)")
    if frames < 2:
        raise RecordingError(f"--frames {frames}: an animation needs at least 2 frames")
    run_dir = Path(run_dir)
    log = read_run(run_dir / "run.mcap")
    sc = _scenario(run_dir, log.metadata)
    tracks = {topic: _Track(log.log_times_ns(topic), log.messages(topic)) for topic in log.topics()
              if (topic.startswith("/substructure/") or topic == "/contact") and log.channel(topic).message_count}
    if "/contact" not in tracks:
        raise RecordingError(f"{run_dir}/run.mcap has no /contact messages to animate")
    t = tracks["/contact"].t
    times = np.linspace(int(t[0]), int(t[-1]), frames).astype(np.int64)
    plt = pyplot()
    from matplotlib import animation

    hoses = {sub: _hose_lines([k for k in tracks[f"/substructure/{sub}"].m[0] if k != "t"])
             for sub in (s.name for s in sc.substructures) if f"/substructure/{sub}" in tracks}
    hoses = {sub: lines for sub, lines in hoses.items() if lines}
    scene = _AarScene(sc, tracks, hoses, plt) if hoses else _DropScene(sc, tracks, plt)
    writer: Any = (animation.PillowWriter(fps=fps) if fmt == "gif" else animation.FFMpegWriter(fps=fps))
    path = out or run_dir / f"animation.{fmt}"
    try:
        with writer.saving(scene.fig, str(path), dpi=80):
            for t_ns in times:
                scene.draw(int(t_ns))
                writer.grab_frame()
    finally:
        plt.close(scene.fig)
    return path


def _force(contact: Mapping[str, Any]) -> np.ndarray:
    return np.array([float(v or 0.0) for v in contact["wrench_b_sim"][:3]])


class _DropScene:
    """The plate over the ball on its base plate; the ball drawn squeezed to the gap, its free width kept."""

    def __init__(self, sc: Scenario, tracks: Mapping[str, _Track], plt: Any) -> None:
        from matplotlib.patches import Ellipse, Rectangle

        self.tracks = tracks
        plate = sc.bodies[sc.body_b]
        outputs = {s.name: s.outputs for s in sc.substructures}
        self.body = _Body(plate, outputs.get(plate.substructure, {}))
        self.topic = f"/substructure/{plate.substructure}"
        ball = sc.bodies[sc.body_a]
        self.d = float(ball.dimensions_m[0]) if ball.dimensions_m else 0.067
        self.w, self.h = float(plate.dimensions_m[0]), float(plate.dimensions_m[2])
        z_max = max(float(self.body.pose(m).position_m[2]) for m in tracks[self.topic].m)  # type: ignore[union-attr]
        self.fig, self.ax = plt.subplots(figsize=(5, 5))
        ax = self.ax
        ax.add_patch(Rectangle((-0.15, -0.01), 0.3, 0.01, color="0.5"))
        self.ball = Ellipse((0.0, self.d / 2), self.d, self.d, color=(0.8, 0.9, 0.2))
        self.plate = Rectangle((-self.w / 2, 0.0), self.w, self.h, color=(0.25, 0.5, 0.9))
        ax.add_patch(self.ball)
        ax.add_patch(self.plate)
        self.text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", family="monospace", fontsize=8)
        ax.set_xlim(-0.15, 0.15)
        ax.set_ylim(-0.02, z_max + self.h + 0.02)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")

    def draw(self, t_ns: int) -> None:
        z = float(self.body.pose(self.tracks[self.topic].at(t_ns)).position_m[2])  # type: ignore[union-attr]
        height = min(z, self.d)
        self.ball.set_center((0.0, height / 2))
        self.ball.height = height
        self.plate.set_xy((-self.w / 2, z))
        c = self.tracks["/contact"].at(t_ns)
        self.text.set_text(f"t = {t_ns * 1e-9:7.4f} s  {c['phase']}\nz = {z * 1e3:6.2f} mm  "
                           f"F = {_force(c)[2]:7.1f} N")


class _AarScene:
    """The hose (whole, left; the drogue's surroundings, right), the drogue's and the probe's axes, the force."""

    def __init__(self, sc: Scenario, tracks: Mapping[str, _Track], hoses: Mapping[str, Any], plt: Any) -> None:
        self.tracks, self.hoses = tracks, hoses
        outputs = {s.name: s.outputs for s in sc.substructures}
        self.bodies = {name: (_Body(spec, outputs.get(spec.substructure, {})), f"/substructure/{spec.substructure}")
                       for name, spec in sc.bodies.items() if spec.substructure}
        self.b = sc.body_b
        self.fig, (self.full, self.zoom) = plt.subplots(1, 2, figsize=(10, 4.5))
        self.lines = {ax: [ax.plot([], [], "-", color="0.15", lw=1.5)[0] for _ in range(sum(map(len, hoses.values())))]
                      for ax in (self.full, self.zoom)}
        self.axes = {name: self.zoom.plot([], [], "-o", lw=2, ms=3, label=name)[0] for name in self.bodies}
        self.arrow: Any = None
        all_x, all_z = [], []
        for sub, lines in hoses.items():
            for m in tracks[f"/substructure/{sub}"].m:
                for xs, _ys, zs in lines:
                    all_x += [float(m[x]) for x in xs]
                    all_z += [float(m[z]) for z in zs]
        self.full.set_xlim(min(all_x) - 1, max(all_x) + 1)
        self.full.set_ylim(max(all_z) + 1, min(all_z) - 1)  # z down: the hose hangs below the tanker
        b_pos = np.array([self._pose(self.b, m).position_m for m in tracks[self.bodies[self.b][1]].m])
        lo, hi = b_pos.min(axis=0) - 1.2, b_pos.max(axis=0) + 1.2
        self.zoom.set_xlim(lo[0], hi[0])
        self.zoom.set_ylim(hi[2], lo[2])
        self.zoom.set_aspect("equal")  # the whole hose is 27 m long and ~6 m deep: not to scale
        for ax, title in ((self.full, "hose and drogue (not to scale)"), (self.zoom, "at the drogue (to scale)")):
            ax.set_xlabel("x (m)")
            ax.set_ylabel("z (m, down)")
            ax.set_title(title)
        self.zoom.legend(loc="lower right", fontsize=7)
        self.text = self.full.text(0.02, 0.97, "", transform=self.full.transAxes, va="top", family="monospace",
                                   fontsize=8)

    def _pose(self, name: str, msg: Mapping[str, Any]) -> Any:
        return self.bodies[name][0].pose(msg)

    def draw(self, t_ns: int) -> None:
        k = 0
        for sub, lines in self.hoses.items():
            m = self.tracks[f"/substructure/{sub}"].at(t_ns)
            for xs, _ys, zs in lines:
                px, pz = [float(m[x]) for x in xs], [float(m[z]) for z in zs]
                for ax in (self.full, self.zoom):
                    self.lines[ax][k].set_data(px, pz)
                k += 1
        for name, (_body, topic) in self.bodies.items():
            pose = self._pose(name, self.tracks[topic].at(t_ns))
            tip, back = pose.position_m, pose.transform_point([-0.6, 0.0, 0.0])  # the body's x axis, 0.6 m aft
            self.axes[name].set_data([back[0], tip[0]], [back[2], tip[2]])
        c = self.tracks["/contact"].at(t_ns)
        pose_b = self._pose(self.b, self.tracks[self.bodies[self.b][1]].at(t_ns))
        f = pose_b.rotation @ _force(c)
        if self.arrow is not None:
            self.arrow.remove()
        self.arrow = self.zoom.arrow(pose_b.position_m[0], pose_b.position_m[2], f[0] / 5e3, f[2] / 5e3,
                                     width=0.02, color="red")  # 5 kN per metre
        self.text.set_text(f"t = {t_ns * 1e-9:6.3f} s  {c['phase']}\n|F| = {np.linalg.norm(f):7.1f} N")
