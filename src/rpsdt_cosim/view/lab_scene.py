"""The emulated lab in the Foxglove scene: both robots' links from Pinocchio's forward kinematics of the
logged joint angles, drawn with the URDFs' own visuals, the specimens they carry, and the F/T sensor.

Frames (all in lab metres, the lab drawn at its own size):

``sim`` -> ``lab`` (the robots' shared lab frame) -> ``lab/<robot>/base`` -> ``lab/<robot>/<URDF link>``,
``lab/<robot>/flange``, ``lab/<robot>/tcp`` (the specimen frame it carries), ``lab/<robot>/sensor`` (on the
robot that carries body B); ``lab`` -> ``lab/fixed/<body>`` for a specimen that stays still.

Where the lab sits in the simulation frame: fixed at the first sample, such that the lab's meeting frame
(``transfer.sim_frame_in_lab``: body A's specimen frame for ``split = "b_moves"``, B's for ``"a_moves"``,
half-way for ``"both"``) coincides with that frame of the simulated bodies. At ``geometric_scale = 1`` the
specimens the robots carry then cover the simulated bodies (the drop test: the KUKA's plate on the
plate); at any other scale the lab stands :data:`LAB_BESIDE_M` to the side (+y of the simulation frame), so
a 1/5-scale lab does not sit inside the full-scale drogue.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np

from rpsdt_cosim.master.bodies import euler_zyx_quat
from rpsdt_cosim.recording.foxglove import ROOT_FRAME, Entity, Frame, Shape
from rpsdt_cosim.scenario.model import Scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.robot.kinematics import RobotModel, urdf_path

LAB_FRAME = "lab"
#: How far beside the simulated bodies (m, along the simulation frame's +y) a lab at another scale stands.
LAB_BESIDE_M = 3.0
JOINTS_TOPIC = "/lab/joints"
COLOR_SENSOR = (0.2, 0.2, 0.22, 1.0)
COLOR_SPECIMEN = (0.55, 0.35, 0.85, 0.6)
#: The F/T sensor drawn as a disc between the flange and its measuring origin (radius, m).
SENSOR_RADIUS_M = 0.035


def _frame(parent: str, child: str, pose: Pose) -> Frame:
    return Frame(parent, child, pose.position_m.tolist(), pose.quat_wxyz.tolist())


def urdf_link_shapes(robot: str) -> dict[str, list[Shape]]:
    """The ``<visual>`` primitives of each link of a shipped URDF, in that link's frame."""
    root = ET.parse(urdf_path(robot)).getroot()
    colors = {}
    for m in root.iter("material"):
        c = m.find("color")
        if c is not None:
            colors[m.get("name")] = tuple(float(v) for v in (c.get("rgba") or "0.6 0.6 0.6 1").split())
    out: dict[str, list[Shape]] = {}
    for link in root.findall("link"):
        shapes = []
        for vis in link.findall("visual"):
            origin = vis.find("origin")
            xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            quat = euler_zyx_quat(*rpy).tolist()  # URDF rpy: R = Rz(y) Ry(p) Rx(r)
            mat = vis.find("material")
            rgba: Any = colors.get(mat.get("name") if mat is not None else None, (0.6, 0.6, 0.6, 1.0))
            geom = vis.find("geometry")
            for g in list(geom) if geom is not None else []:
                if g.tag == "cylinder":
                    r, length = float(g.get("radius", 0)), float(g.get("length", 0))
                    shapes.append(Shape("cylinder", xyz, quat, (2 * r, 2 * r, length), rgba))
                elif g.tag == "box":
                    shapes.append(Shape("cube", xyz, quat, [float(v) for v in g.get("size", "0 0 0").split()], rgba))
                elif g.tag == "sphere":
                    shapes.append(Shape("sphere", xyz, quat, (2 * float(g.get("radius", 0)),) * 3, rgba))
        out[str(link.get("name"))] = shapes
    return out


def _scaled(shapes: list[Shape], scale: float, color: tuple[float, float, float, float]) -> list[Shape]:
    return [Shape(s.kind, [scale * v for v in s.position], s.quat_wxyz, [scale * v for v in s.size], color,
                  [[scale * v for v in p] for p in s.points], s.text, s.top_scale) for s in shapes]


@dataclass
class _Robot:
    name: str
    model: RobotModel  # our own instance: the transfer's Data buffer is never touched
    base_lab: Pose
    carries: str
    joints: slice
    links: dict[str, list[Shape]]


class LabScene:
    """Frames and entities of the lab, from an emulated transfer system's robots and joint angles."""

    def __init__(self, sc: Scenario, transfer: EmulatedTransfer, body_shapes: dict[str, list[Shape]]) -> None:
        self.sc, self.transfer = sc, transfer
        self.robots = [_Robot(r.name, RobotModel.load(r.model.name, tool=r.model.tool), r.base_lab, r.carries,
                              r.joints, urdf_link_shapes(r.model.name)) for r in transfer.robots]
        setup = transfer.setup_map
        self.scale, self.split, self.meeting_lab = setup.geometric_scale, setup.split, setup.meeting_frame_lab
        self.pose_flange_sensor = transfer.sensor.pose_flange_sensor
        self.body_of = {"a": sc.body_a, "b": sc.body_b}
        self._specimens = {key: _scaled(body_shapes[name], self.scale, COLOR_SPECIMEN)
                           for key, name in self.body_of.items()}
        self.sim_lab: Pose | None = None

    def joint_angles(self) -> dict[str, list[float]]:
        """Each robot's axis angles now (rad): the controller's joint positions after the last motion."""
        q = self.transfer.controller.q_rad
        return {r.name: q[r.joints].tolist() for r in self.robots}

    def place(self, pose_a_sim: Pose, pose_b_sim: Pose) -> Pose:
        """``T_sim_lab``, fixed on the first call (see the module docstring)."""
        if self.sim_lab is None:
            setup = self.transfer.setup_map  # body A's specimen where the lab would put it for this pose
            lab_a, _ = setup.specimen_poses(setup.relative_to_lab(pose_a_sim.inverse() @ pose_b_sim))
            beside = Pose([0.0, LAB_BESIDE_M, 0.0]) if self.scale != 1.0 else Pose()
            self.sim_lab = beside @ pose_a_sim @ lab_a.inverse()
        return self.sim_lab

    def frames(self, joints: dict[str, list[float]]) -> list[Frame]:
        """The lab's frames at these joint angles (``sim_lab`` must be placed)."""
        assert self.sim_lab is not None
        frames = [_frame(ROOT_FRAME, LAB_FRAME, self.sim_lab)]
        fixed = {"b_moves": "a", "a_moves": "b"}.get(self.split)
        if fixed is not None:
            name = self.body_of[fixed]
            frames.append(_frame(LAB_FRAME, f"lab/fixed/{name}", self.meeting_lab))
            frames.append(_frame(f"lab/fixed/{name}", f"lab/fixed/{name}/geometry", self._offset(name)))
        for r in self.robots:
            base = f"lab/{r.name}/base"
            q = np.asarray(joints[r.name], dtype=float)
            frames.append(_frame(LAB_FRAME, base, r.base_lab))
            frames += [_frame(base, f"lab/{r.name}/{link}", pose) for link, pose in r.model.link_poses(q).items()]
            tcp = r.model.fk(q)
            flange = tcp @ r.model.tool.inverse()
            frames += [_frame(base, f"lab/{r.name}/flange", flange), _frame(base, f"lab/{r.name}/tcp", tcp),
                       _frame(f"lab/{r.name}/tcp", f"lab/{r.name}/tcp/geometry", self._offset(self.body_of[r.carries]))]
            if r.carries == "b":
                frames.append(_frame(base, f"lab/{r.name}/sensor", flange @ self.pose_flange_sensor))
        return frames

    def _offset(self, body: str) -> Pose:
        off = self.sc.bodies[body].geometry_offset
        return Pose(off.position_m * self.scale, off.quat_wxyz)

    def entities(self) -> list[Entity]:
        """The robots' links, the specimens at lab scale and the sensor, each locked to its frame."""
        out = []
        for r in self.robots:
            out += [Entity(f"lab/{r.name}/{link}", f"lab/{r.name}/{link}", shapes)
                    for link, shapes in r.links.items() if shapes and link != "base_link"]
            if r.links.get("base_link"):
                out.append(Entity(f"lab/{r.name}/base_link", f"lab/{r.name}/base", r.links["base_link"]))
            out.append(Entity(f"lab/{r.name}/specimen", f"lab/{r.name}/tcp/geometry", self._specimens[r.carries],
                              metadata={"body": self.body_of[r.carries], "scale": repr(self.scale)}))
            if r.carries == "b":
                h = float(self.pose_flange_sensor.position_m[2])
                out.append(Entity(f"lab/{r.name}/sensor", f"lab/{r.name}/sensor", [Shape(
                    "cylinder", (0.0, 0.0, -h / 2), size=(2 * SENSOR_RADIUS_M, 2 * SENSOR_RADIUS_M, h),
                    color=COLOR_SENSOR)]))
        fixed = {"b_moves": "a", "a_moves": "b"}.get(self.split)
        if fixed is not None:
            name = self.body_of[fixed]
            out.append(Entity(f"lab/fixed/{name}", f"lab/fixed/{name}/geometry", self._specimens[fixed]))
        return out


def joints_schema(sc: Scenario, robots: list[tuple[str, tuple[str, ...]]]) -> dict[str, Any]:
    """``/lab/joints``: every robot's axis angles (rad) after each pseudostep, and the lab time."""
    props: dict[str, Any] = {"t": {"type": "number", "description": "simulated time (s)"},
                             "lab_time_total_s": {"type": "number", "description": "lab time so far (s)"}}
    for name, joints in robots:
        props[name] = {"type": "array", "items": {"type": "number"}, "minItems": len(joints),
                       "maxItems": len(joints), "description": f"axis angles (rad): {', '.join(joints)}"}
    return {"title": JOINTS_TOPIC, "type": "object", "properties": props, "required": list(props)}
