"""The 3D scene of a run, drawn from the messages the master logs, in Foxglove's well-known schemas.

:class:`SceneTap` stands between the master and the run log: it passes every message on unchanged and,
from the same messages, writes the frame tree, the bodies' geometry, the hose, the wrench arrow, the
pose the robots reached and the events (see :mod:`rpsdt_cosim.recording.foxglove` for the topics and
the time base). The scene is built from the logged data alone, so what a viewer shows is what the log
holds.

Frames: ``sim`` (the root) -> ``body/<name>`` (each body's frame) -> ``body/<name>/geometry`` (its
collision geometry); ``body/<A>`` -> ``reached/<B>`` (body B where the transfer system put it, from the
last pseudostep's achieved pose); ``sim`` -> ``lab`` -> the robots' links, tool and sensor frames for an
emulated lab (:mod:`.lab_scene`, from the joint angles logged on ``/lab/joints``). The ``contact`` entity
marks the contact point (:mod:`.contact_point`) and the ``wrench`` arrow starts there.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

from rpsdt_cosim.geometry.phase import BALL_BASE_SIZE_M, BALL_BASE_THICKNESS_M, full_scale_part
from rpsdt_cosim.master.bodies import euler_zyx_quat
from rpsdt_cosim.recording.foxglove import (
    BODIES_TOPIC,
    ROOT_FRAME,
    SCENE_TOPIC,
    Entity,
    FoxgloveTopics,
    Frame,
    Shape,
)
from rpsdt_cosim.recording.writer import RunRecorder
from rpsdt_cosim.scenario.model import BodySpec, Scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.view.contact_point import ContactPoint
from rpsdt_cosim.view.lab_scene import JOINTS_TOPIC, LabScene, joints_schema

#: Body colours: A (the moving specimen, e.g. probe or plate) orange, B blue, others grey.
COLOR_A = (0.95, 0.55, 0.15, 1.0)
COLOR_B = (0.25, 0.5, 0.9, 1.0)
COLOR_REACHED = (0.25, 0.9, 0.5, 0.35)
COLOR_HOSE = (0.15, 0.15, 0.15, 1.0)
COLOR_WRENCH = (0.9, 0.1, 0.1, 1.0)
COLOR_CONTACT = (1.0, 0.9, 0.1, 1.0)
#: The bodies' geometry is sent again after this much simulated time (ns), for viewers that seek.
BODIES_EVERY_NS = 1_000_000_000
#: The scene is drawn at most once per this much simulated time (ns), and at every change of phase: 500 Hz
#: shows a drop test's 80 ms contact in 40 frames, where drawing every pseudostep (20 us apart) would cost
#: more than the rest of the log.
SCENE_EVERY_NS = 2_000_000
_HOSE_VAR = re.compile(r"^(?P<name>\w+)_x\[(?P<i>\d+)\]$")


def _frame(parent: str, child: str, pose: Pose) -> Frame:
    return Frame(parent, child, pose.position_m.tolist(), pose.quat_wxyz.tolist())


def body_frame(name: str) -> str:
    return f"body/{name}"


def _geometry_shapes(spec: BodySpec, color: tuple[float, float, float, float]) -> list[Shape]:
    """The body's collision geometry as primitives in its geometry frame (the body frame @ geometry_offset)."""
    dims = [float(d) for d in spec.dimensions_m]
    shape = spec.shape
    if shape == "sphere":
        return [Shape("sphere", size=(2 * dims[0],) * 3, color=color)]
    if shape in ("box", "plate"):
        return [Shape("cube", size=dims[:3], color=color)]
    if shape == "cylinder":
        return [Shape("cylinder", size=(2 * dims[0], 2 * dims[0], dims[1]), color=color)]
    if shape == "tennis_ball":  # the ball on its base plate, frame on the base's top face (geometry/parts.py)
        d = dims[0]
        return [Shape("sphere", position=(0.0, 0.0, d / 2), size=(d, d, d), color=(0.8, 0.9, 0.2, 1.0)),
                Shape("cube", position=(0.0, 0.0, -BALL_BASE_THICKNESS_M / 2),
                      size=(BALL_BASE_SIZE_M, BALL_BASE_SIZE_M, BALL_BASE_THICKNESS_M), color=color)]
    return _part_shapes(shape, color)


def _part_shapes(shape: str, color: tuple[float, float, float, float]) -> list[Shape]:
    """An AAR part's elements: spheres and cylinders as they are, convex panels as their bounding boxes."""
    shapes = []
    for body in full_scale_part(shape).bodies:
        for el in body.elements:
            geom = el.geometry
            kind = type(geom).__name__
            if kind == "Sphere":
                pose, size = el.pose_part_element, (2 * geom.radius,) * 3
                shapes.append(Shape("sphere", pose.position_m.tolist(), pose.quat_wxyz.tolist(), size, color))
            elif kind == "Cylinder":
                pose, r = el.pose_part_element, geom.radius
                shapes.append(Shape("cylinder", pose.position_m.tolist(), pose.quat_wxyz.tolist(),
                                    (2 * r, 2 * r, geom.lz), color))
            else:  # a convex polytope (a canopy panel): its oriented bounding box
                pose = el.pose_part_element @ el.box_pose
                shapes.append(Shape("cube", pose.position_m.tolist(), pose.quat_wxyz.tolist(),
                                    [2 * h for h in el.box_half_m], color))
    return shapes


def _extent_m(shapes: list[Shape]) -> float:
    """A rough size of a body (m): the largest distance of a shape's far corner from the frame origin."""
    return max((float(np.linalg.norm(s.position)) + 0.5 * max(s.size) for s in shapes), default=0.1)


class _Body:
    """How one body's pose is read from its substructure's logged outputs (as ``master.bodies`` does)."""

    def __init__(self, spec: BodySpec, outputs: Mapping[str, str]) -> None:
        self.spec = spec
        self.pos = [outputs.get(r) for r in ("x", "y", "z")]
        quat = [outputs.get(r, "") for r in ("qw", "qx", "qy", "qz")]
        self.quat: list[str] | None = quat if all(quat) else None
        self.euler = [outputs.get(r) for r in ("roll", "pitch", "yaw")]
        off = spec.frame_offset
        self.offset = None if (not off.position_m.any() and off.quat_wxyz[0] == 1.0) else off

    def pose(self, msg: Mapping[str, Any] | None) -> Pose | None:
        if not self.spec.substructure:
            return self.spec.fixed_pose
        if msg is None:
            return None
        position = [float(msg[v]) if v else 0.0 for v in self.pos]
        if self.quat is not None:
            q = np.array([float(msg[v]) for v in self.quat])
        elif any(self.euler):
            q = euler_zyx_quat(*(float(msg[v]) if v else 0.0 for v in self.euler))
        else:
            q = np.array([1.0, 0.0, 0.0, 0.0])
        pose = Pose(position, q)
        return pose if self.offset is None else pose @ self.offset


def _hose_lines(variables: list[str]) -> list[tuple[list[str], list[str], list[str]]]:
    """Node arrays ``<name>_x[i]``, ``_y[i]``, ``_z[i]`` among a substructure's recorded variables."""
    found: dict[str, int] = {}
    for v in variables:
        m = _HOSE_VAR.match(v)
        if m:
            found[m["name"]] = max(found.get(m["name"], 0), int(m["i"]))
    lines = []
    names = set(variables)
    for name, n in found.items():
        cols = [[f"{name}_{axis}[{i}]" for i in range(1, n + 1)] for axis in "xyz"]
        if all(c in names for col in cols for c in col):
            lines.append((cols[0], cols[1], cols[2]))
    return lines


class SceneTap:
    """The master's recorder: logs every message to ``recorder`` and draws the Foxglove scene from it.

    A failure while drawing never touches the run: the scene stops, with one warning.
    """

    def __init__(self, recorder: RunRecorder, sc: Scenario, recorded: Mapping[str, tuple[str, ...]]) -> None:
        self.recorder = recorder
        self.fox = FoxgloveTopics(recorder)
        self.sc = sc
        outputs = {s.name: s.outputs for s in sc.substructures}
        self._bodies = {name: _Body(spec, outputs.get(spec.substructure, {})) for name, spec in sc.bodies.items()}
        self._shapes = {}
        for name, spec in sc.bodies.items():
            color = COLOR_A if name == sc.body_a else COLOR_B if name == sc.body_b else (0.6, 0.6, 0.6, 1.0)
            self._shapes[name] = _geometry_shapes(spec, color)
        self._hoses = {sub: _hose_lines(list(names)) for sub, names in recorded.items()}
        size_b = _extent_m(self._shapes[sc.body_b])
        self._arrow_m_per_n = size_b / 500.0  # 500 N: the body's size
        self._text_m = 0.2 * size_b
        self._point_size_m = 0.05 * size_b  # the contact point's sphere (the AAR's shapes: 2.5 % of a pseudostep)
        self._latest: dict[str, Mapping[str, Any]] = {}
        self._last_bodies_ns: int | None = None
        self._reached_shown = False
        self._reached_pose: Pose | None = None
        self._last_draw_ns: int | None = None
        self._last_phase = ""
        self._sslc = ""
        self._lab_time_s = 0.0
        self._contact = ContactPoint(sc.bodies[sc.body_a], sc.bodies[sc.body_b])
        self._point_b: list[float] | None = None  # the contact point in B's frame at the last draw
        self.lab: LabScene | None = None
        self._last_lab_ns: int | None = None
        self.enabled = True

    def attach_lab(self, transfer: object) -> None:
        """Draw the robots of an emulated lab and log their joint angles on ``/lab/joints``."""
        if not isinstance(transfer, EmulatedTransfer) or not transfer.robots:
            return
        self.lab = LabScene(self.sc, transfer, self._shapes)
        robots = [(r.name, r.model.joint_names) for r in self.lab.robots]
        self.recorder.add_channel(JOINTS_TOPIC, "rpsdt.LabJoints", joints_schema(self.sc, robots))

    # The recorder's side: pass on, then draw.
    def write(self, topic: str, log_time_ns: int, message: dict[str, Any]) -> None:
        self.recorder.write(topic, log_time_ns, message)
        if not self.enabled:
            return
        try:
            self._observe(topic, log_time_ns, message)
        except Exception as exc:  # the scene is for viewers; the run and its own log go on without it
            self.enabled = False
            print(f"rpsdt-cosim: warning: Foxglove scene stopped at {log_time_ns * 1e-9:.6f} s: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)

    def _observe(self, topic: str, t_ns: int, msg: Mapping[str, Any]) -> None:
        if topic.startswith("/substructure/"):
            self._latest[topic[len("/substructure/"):]] = msg
        elif topic == "/contact":
            self._draw(t_ns, msg)
        elif topic == "/pseudostep":
            self._reached(t_ns, msg)
        elif topic == "/events":
            self.fox.log(t_ns, str(msg.get("level", "")), str(msg.get("source", "")), str(msg.get("message", "")))

    def _body_frames(self) -> list[Frame]:
        frames = []
        for name, body in self._bodies.items():
            pose = body.pose(self._latest.get(body.spec.substructure))
            if pose is None:
                continue
            frames.append(_frame(ROOT_FRAME, body_frame(name), pose))
            frames.append(_frame(body_frame(name), f"{body_frame(name)}/geometry", body.spec.geometry_offset))
        return frames

    def _draw(self, t_ns: int, contact: Mapping[str, Any]) -> None:
        phase = str(contact.get("phase", ""))
        if (self._last_draw_ns is not None and t_ns - self._last_draw_ns < SCENE_EVERY_NS
                and phase == self._last_phase):
            return
        self._last_draw_ns, self._last_phase = t_ns, phase
        frames = self._body_frames()
        poses = self._body_poses()
        if self.lab is not None and self.lab.sim_lab is None and poses is not None:
            self.lab.place(*poses)
            self._lab_frames(t_ns)
        if self._reached_pose is not None:
            a, b = self.sc.body_a, self.sc.body_b
            frames += [_frame(body_frame(a), f"reached/{b}", self._reached_pose),
                       _frame(f"reached/{b}", f"reached/{b}/geometry", self.sc.bodies[b].geometry_offset)]
        self.fox.transforms(t_ns, frames)
        if self._last_bodies_ns is None or t_ns - self._last_bodies_ns >= BODIES_EVERY_NS:
            self._last_bodies_ns = t_ns
            bodies = [Entity(f"body/{n}", f"{body_frame(n)}/geometry", shapes,
                             metadata={"shape": self.sc.bodies[n].shape}) for n, shapes in self._shapes.items()]
            self.fox.scene(BODIES_TOPIC, t_ns, bodies + (self.lab.entities() if self.lab is not None else []))
        point = self._contact_point(phase, poses)
        deleted = []
        entities = [self._wrench_arrow(contact), self._label(t_ns, contact)]
        if point is not None:
            entities.append(point)
        elif self._point_b is not None:
            deleted.append("contact")
            self._point_b = None
        entities += self._hose_entities()
        if phase == "free" and self._reached_shown:
            deleted.append("reached")
            self._reached_shown = False
        elif phase != "free" and self._reached_pose is not None and not self._reached_shown:
            b = self.sc.body_b
            ghost = [Shape(s.kind, s.position, s.quat_wxyz, s.size, COLOR_REACHED, s.points, s.text, s.top_scale)
                     for s in self._shapes[b]]
            entities.append(Entity("reached", f"reached/{b}/geometry", ghost))
            self._reached_shown = True
        self.fox.scene(SCENE_TOPIC, t_ns, entities, deleted)

    def _body_poses(self) -> tuple[Pose, Pose] | None:
        a = self._bodies[self.sc.body_a].pose(self._latest.get(self.sc.bodies[self.sc.body_a].substructure))
        b = self._bodies[self.sc.body_b].pose(self._latest.get(self.sc.bodies[self.sc.body_b].substructure))
        return None if a is None or b is None else (a, b)

    def _contact_point(self, phase: str, poses: tuple[Pose, Pose] | None) -> Entity | None:
        """The contact point of the simulated bodies (in B's frame), outside free flight."""
        if phase == "free" or poses is None:
            return None
        p_sim, gap = self._contact.point(*poses)
        p_b = poses[1].inverse().transform_point(p_sim)
        self._point_b = p_b.tolist()
        size = self._point_size_m
        return Entity("contact", body_frame(self.sc.body_b), [Shape("sphere", self._point_b, size=(size,) * 3,
                                                                    color=COLOR_CONTACT)],
                      metadata={"gap_m": repr(gap), "point_sim_m": repr(p_sim.tolist())})

    def _lab_frames(self, t_ns: int) -> None:
        """The lab's frames at the robots' joint angles now, and those angles on ``/lab/joints``."""
        assert self.lab is not None
        joints = self.lab.joint_angles()
        self._last_lab_ns = t_ns
        self.fox.transforms(t_ns, self.lab.frames(joints))
        self.recorder.write(JOINTS_TOPIC, t_ns, {"t": t_ns * 1e-9, "lab_time_total_s": self._lab_time_s, **joints})

    def _wrench_arrow(self, contact: Mapping[str, Any]) -> Entity:
        """The wrench on body B (its frame) as an arrow along the force from the contact point (B's origin in
        free flight), 500 N = B's size."""
        force = np.array([float(v or 0.0) for v in contact["wrench_b_sim"][:3]])
        magnitude = float(np.linalg.norm(force))
        shapes = []
        if magnitude > 0.0:
            length = magnitude * self._arrow_m_per_n
            shapes.append(Shape("arrow", position=self._point_b or (0.0, 0.0, 0.0),
                                quat_wxyz=_quat_x_to(force / magnitude),
                                size=(length, 0.03 * length + 1e-3, 0.08 * length + 2e-3), color=COLOR_WRENCH))
        return Entity("wrench", body_frame(self.sc.body_b), shapes,
                      metadata={"force_n": repr(magnitude), "m_per_N": repr(self._arrow_m_per_n)})

    def _label(self, t_ns: int, contact: Mapping[str, Any]) -> Entity:
        lab = int(self._lab_time_s)
        text = (f"t = {t_ns * 1e-9:.4f} s  {contact.get('phase', '')}  lab time "
                f"{lab // 3600:d}h{lab % 3600 // 60:02d}m{lab % 60:02d}s  {self._sslc}")
        size = self._text_m
        return Entity("status", body_frame(self.sc.body_b), [Shape("text", position=(0.0, 0.0, -4 * size),
                                                                   size=(size, size, size), text=text,
                                                                   color=(1.0, 1.0, 1.0, 1.0))],
                      metadata={"lab_time_s": f"{self._lab_time_s:.6f}", "sslc": self._sslc})

    def _hose_entities(self) -> list[Entity]:
        entities = []
        for sub, lines in self._hoses.items():
            msg = self._latest.get(sub)
            if msg is None:
                continue
            for k, (xs, ys, zs) in enumerate(lines):
                points: list[tuple[float, float, float]] = []
                for x, y, z in zip(xs, ys, zs, strict=True):
                    p = (float(msg[x]), float(msg[y]), float(msg[z]))
                    if not points or p != points[-1]:  # unused nodes repeat the last one
                        points.append(p)
                entities.append(Entity(f"line/{sub}/{k}", ROOT_FRAME,
                                       [Shape("line", size=(0.03, 0, 0), points=points, color=COLOR_HOSE)]))
        return entities

    def _reached(self, t_ns: int, step: Mapping[str, Any]) -> None:
        """Body B where the transfer system put it (achieved pose of B in A, drawn with the next sample),
        the lab time so far, and the SSLC's state changes."""
        self._lab_time_s = float(step.get("lab_time_total_s") or 0.0)
        sslc = str(step.get("sslc_state", ""))
        if sslc != self._sslc:  # the SSLC's state after each pseudostep: log the changes
            self.fox.log(t_ns, "error" if sslc == "safe_stop" else "info", "sslc",
                         f"SSLC state {self._sslc or '-'} -> {sslc}")
            self._sslc = sslc
        self._reached_pose = Pose.from_list(step["achieved"])
        if self.lab is not None and self.lab.sim_lab is not None:
            if self._last_lab_ns is not None and t_ns - self._last_lab_ns < SCENE_EVERY_NS:
                joints = self.lab.joint_angles()  # every pseudostep's joints; the frames at the scene's rate
                self.recorder.write(JOINTS_TOPIC, t_ns, {"t": t_ns * 1e-9, "lab_time_total_s": self._lab_time_s,
                                                         **joints})
            else:
                self._lab_frames(t_ns)


def _quat_x_to(direction: np.ndarray) -> list[float]:
    """The shortest rotation (w, x, y, z) taking the x axis onto the unit vector ``direction``."""
    dx, dy, dz = (float(v) for v in direction)
    if dx < -1.0 + 1e-12:
        return [0.0, 0.0, 0.0, 1.0]  # half a turn about z
    # q = (1 + x.d, x cross d), normalised; x cross d = (0, -dz, dy)
    w, qy, qz = 1.0 + dx, -dz, dy
    n = math.sqrt(w * w + qy * qy + qz * qz)
    return [w / n, 0.0, qy / n, qz / n]
