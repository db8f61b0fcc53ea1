"""Write the visual geometry of the shipped robot URDFs from their kinematic chains (no meshes).

Each link gets cylinders along the axis-aligned legs (z, then x, then y) from its own origin to the origin
of its child joint, and a motor housing at that joint along the joint's axis; the base gets a plinth. Radii
are per robot and per link (below): rough sizes read off the makers' dimension drawings, for looking at a
test, not for collision checks. Run after editing a URDF's joints:

    python3 tools/urdf_visuals.py            # rewrites the <visual> blocks of both URDFs in place

The generated blocks sit between marker comments, so a second run replaces them and leaves the rest
(comments, inertias, limits) as it was.
"""

from __future__ import annotations

import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

URDF_DIR = Path(__file__).resolve().parents[1] / "src" / "rpsdt_cosim" / "transfer" / "robot" / "urdf"
BEGIN, END = "<!-- visual: begin (tools/urdf_visuals.py) -->", "<!-- visual: end -->"

#: Link radii (m) and the robot's colour: the KR 5 sixx is about 0.2 m across at A1, the IRB 120 0.16 m.
ROBOTS: dict[str, tuple[dict[str, float], str]] = {
    "kuka_kr5_sixx_r650": ({"base_link": 0.10, "link_1": 0.075, "link_2": 0.06, "link_3": 0.055, "link_4": 0.045,
                            "link_5": 0.038, "link_6": 0.032}, "0.96 0.5 0.05 1"),
    "abb_irb120": ({"base_link": 0.08, "link_1": 0.06, "link_2": 0.045, "link_3": 0.042, "link_4": 0.035,
                    "link_5": 0.03, "link_6": 0.022}, "0.92 0.92 0.9 1"),
}
#: rpy turning a cylinder's z axis onto +x, +y, +z (a cylinder is symmetric, so the sign of an axis is moot).
_RPY_ALONG = {0: (0.0, math.pi / 2, 0.0), 1: (-math.pi / 2, 0.0, 0.0), 2: (0.0, 0.0, 0.0)}


def _floats(text: str | None) -> list[float]:
    return [float(v) for v in (text or "0 0 0").split()]


def _visual(xyz: list[float], axis: int, radius: float, length: float, material: str) -> str:
    rpy = " ".join(f"{v:.10g}" for v in _RPY_ALONG[axis])
    return (f'    <visual>\n      <origin xyz="{" ".join(f"{v:.10g}" for v in xyz)}" rpy="{rpy}"/>\n'
            f'      <geometry><cylinder radius="{radius:.10g}" length="{length:.10g}"/></geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')


def link_visuals(root: ET.Element, radii: dict[str, float], material: str) -> dict[str, str]:
    """The ``<visual>`` XML of every link with a radius, from the origin and axis of its child joint."""
    child_joint = {j.find("parent").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]
    out: dict[str, str] = {}
    for link, r in radii.items():
        parts = []
        if link == "base_link":  # a plinth under axis 1, on the mounting surface
            parts.append(_visual([0.0, 0.0, 0.5 * r], 2, 1.2 * r, r, material))
        joint = child_joint.get(link)
        if joint is None:
            out[link] = "".join(parts)
            continue
        p = _floats(joint.find("origin").get("xyz"))  # type: ignore[union-attr]
        corner = [0.0, 0.0, 0.0]
        for axis in (2, 0, 1):  # legs along z, then x, then y
            if abs(p[axis]) > 1e-9:
                mid = list(corner)
                mid[axis] += 0.5 * p[axis]
                parts.append(_visual(mid, axis, r, abs(p[axis]), material))
                corner[axis] += p[axis]
        if joint.get("type") == "revolute" and link != "base_link":  # the next axis's motor housing (A1: the column)
            a = _floats(joint.find("axis").get("xyz"))  # type: ignore[union-attr]
            k = max(range(3), key=lambda i: abs(a[i]))
            parts.append(_visual(p, k, 1.15 * r, 2.4 * r, material))
        out[link] = "".join(parts)
    return out


def rewrite(path: Path, radii: dict[str, float], rgba: str) -> str:
    text = re.sub(rf"\n?[ ]*{re.escape(BEGIN)}.*?{re.escape(END)}\n", "\n", path.read_text(), flags=re.S)
    text = re.sub(r"[ ]*<material name=\"\w+\">\s*<color rgba=\"[^\"]*\"/>\s*</material>\n", "", text)
    root = ET.fromstring(text)
    material = f"{root.get('name')}_paint"
    visuals = link_visuals(root, radii, material)
    for link, xml in visuals.items():
        block = f"    {BEGIN}\n{xml}    {END}\n"
        line = f'  <link name="{link}">\n'
        n = text.count(line)
        text = text.replace(line, line + block, 1)
        if n != 1:
            raise SystemExit(f"{path}: no '<link name=\"{link}\">' line to put its visuals under")
    head = text.index(">", text.index("<robot ")) + 1
    return text[:head] + f'\n  <material name="{material}"><color rgba="{rgba}"/></material>' + text[head:]


def main() -> int:
    for name, (radii, rgba) in ROBOTS.items():
        path = URDF_DIR / f"{name}.urdf"
        path.write_text(rewrite(path, radii, rgba))
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
