#!/usr/bin/env python3
"""Generate the URDF files of the peg cell (xacro is not available here).

Writes, next to this script:
    * ``kr6r900sixx.urdf`` -- KUKA KR6 R900 sixx (joint table of
      interfaces.md) + ATI Gamma F/T sensor + Robotiq 2F-85 + ``ee`` and the
      peg point; root ``base_link``.
    * ``scene.urdf`` -- table, bar with 5 holes, peg rack; root ``world``.
    * ``peg_cell.urdf`` -- both, ``world -> base_link`` from the layout: this
      is the ``robot_description`` for robot_state_publisher and rviz.

Tool chain (all along tool0's z, identity rotations)::

    tool0 -> ft_sensor_link (ATI Gamma IP60 body, 0.0333 m thick)
          -> ft_frame        (+0.0333: tool-side face, the wrench frame)
          -> robotiq_arg2f_base_link (+0.011 coupling)
          -> ee              (+0.09, grasp centre between the finger pads)
          -> peg             (+0.105, the original's peg point)
          -> peg_tip         (identity: this project's peg frame, z out of
                              the gripper; the original wrote the peg axis
                              as -z of the peg frame, i.e. the same line
                              with the opposite direction sign)

Usage: ``python3 urdf/generate.py [layout.yaml]`` (default config/peg_layout.yaml).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

from etasl_ros_control.devices.peg_geometry import load_layout, matrix_to_rpy  # noqa: E402

# ATI Gamma IP60 body thickness [m] (chosen: 33.3 mm incl. adapter plates).
FT_THICKNESS = 0.0333
FT_RADIUS = 0.0377
COUPLING = 0.011
EE_OFFSET = 0.09
PEG_OFFSET = 0.105
FINGER_STROKE = 0.0425  # per finger [m]; finger_joint 0 = open (85 mm), 0.0425 = closed

# name, parent, child, xyz, axis, lower_deg, upper_deg, vmax_deg
KR6_JOINTS = [
    ("joint_a1", "base_link", "link_1", (0, 0, 0.400), (0, 0, -1), -170, 170, 360),
    ("joint_a2", "link_1", "link_2", (0.025, 0, 0), (0, 1, 0), -190, 45, 300),
    ("joint_a3", "link_2", "link_3", (0.455, 0, 0), (0, 1, 0), -120, 156, 360),
    ("joint_a4", "link_3", "link_4", (0, 0, 0.035), (-1, 0, 0), -185, 185, 381),
    ("joint_a5", "link_4", "link_5", (0.420, 0, 0), (0, 1, 0), -120, 120, 388),
    ("joint_a6", "link_5", "link_6", (0.080, 0, 0), (-1, 0, 0), -350, 350, 615),
]

MATERIALS = {
    "kuka_orange": (1.0, 0.43, 0.0, 1.0),
    "kuka_black": (0.1, 0.1, 0.1, 1.0),
    "ati_silver": (0.75, 0.75, 0.78, 1.0),
    "robotiq_grey": (0.25, 0.25, 0.28, 1.0),
    "table_grey": (0.55, 0.55, 0.5, 1.0),
    "steel": (0.45, 0.5, 0.6, 1.0),
    "hole_dark": (0.05, 0.05, 0.05, 1.0),
    "rack_wood": (0.6, 0.45, 0.25, 1.0),
}


def _f(v: float) -> str:
    s = f"{v:.12g}"
    return "0" if s in ("-0", "0") else s


def _v(vals) -> str:
    return " ".join(_f(float(x)) for x in vals)


def _origin(xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'


def _geom(kind: str, dims) -> str:
    if kind == "box":
        return f'<box size="{_v(dims)}"/>'
    if kind == "cylinder":
        return f'<cylinder radius="{_f(dims[0])}" length="{_f(dims[1])}"/>'
    return f'<sphere radius="{_f(dims[0])}"/>'


def link(name: str, shapes=(), mass: float | None = None) -> str:
    """A link with visual+collision primitives: shapes = [(kind, dims, xyz, rpy, material)]."""
    body = []
    for kind, dims, xyz, rpy, mat in shapes:
        g = _geom(kind, dims)
        body.append(f'    <visual>{_origin(xyz, rpy)}<geometry>{g}</geometry>'
                    f'<material name="{mat}"/></visual>')
        body.append(f'    <collision>{_origin(xyz, rpy)}<geometry>{g}</geometry></collision>')
    if mass is not None:
        body.append(f'    <inertial><mass value="{_f(mass)}"/>{_origin()}'
                    f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>')
    inner = "\n".join(body)
    return f'  <link name="{name}">\n{inner}\n  </link>' if body else f'  <link name="{name}"/>'


def fixed(name: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> str:
    return (f'  <joint name="{name}" type="fixed">{_origin(xyz, rpy)}'
            f'<parent link="{parent}"/><child link="{child}"/></joint>')


def materials() -> str:
    return "\n".join(f'  <material name="{n}"><color rgba="{_v(c)}"/></material>' for n, c in MATERIALS.items())


HALF_PI = math.pi / 2


def robot_body() -> list[str]:
    """Links and joints of arm + sensor + gripper (root base_link)."""
    o, b = "kuka_orange", "kuka_black"
    out = [
        link("base_link", [("cylinder", (0.11, 0.2), (0, 0, 0.1), (0, 0, 0), b)], 20.0),
        link("link_1", [("cylinder", (0.09, 0.2), (0, 0, -0.1), (0, 0, 0), o),
                        ("box", (0.16, 0.16, 0.08), (0.02, 0, 0), (0, 0, 0), o)], 8.0),
        link("link_2", [("box", (0.535, 0.09, 0.1), (0.2275, 0, 0), (0, 0, 0), o),
                        ("cylinder", (0.06, 0.14), (0, 0, 0), (HALF_PI, 0, 0), o)], 6.0),
        link("link_3", [("box", (0.12, 0.11, 0.09), (0, 0, 0.0175), (0, 0, 0), o)], 3.0),
        link("link_4", [("cylinder", (0.045, 0.38), (0.21, 0, 0), (0, HALF_PI, 0), o)], 2.5),
        link("link_5", [("cylinder", (0.04, 0.09), (0, 0, 0), (HALF_PI, 0, 0), o),
                        ("cylinder", (0.035, 0.06), (0.04, 0, 0), (0, HALF_PI, 0), o)], 1.0),
        link("link_6", [("cylinder", (0.032, 0.01), (-0.005, 0, 0), (0, HALF_PI, 0), b)], 0.2),
        link("flange"), link("tool0"),
    ]
    for name, parent, child, xyz, axis, lo, hi, vmax in KR6_JOINTS:
        out.append(
            f'  <joint name="{name}" type="revolute">{_origin(xyz)}<parent link="{parent}"/>'
            f'<child link="{child}"/><axis xyz="{_v(axis)}"/>'
            f'<limit lower="{_f(math.radians(lo))}" upper="{_f(math.radians(hi))}" effort="0" '
            f'velocity="{_f(math.radians(vmax))}"/></joint>')
    out.append(fixed("joint_a6-flange", "link_6", "flange"))
    out.append(fixed("flange-tool0", "flange", "tool0", rpy=(0, HALF_PI, 0)))
    # ATI Gamma IP60 F/T sensor on tool0; wrench frame on its tool-side face.
    out.append(link("ft_sensor_link", [("cylinder", (FT_RADIUS, FT_THICKNESS), (0, 0, FT_THICKNESS / 2),
                                        (0, 0, 0), "ati_silver")], 0.25))
    out.append(fixed("tool0-ft_sensor", "tool0", "ft_sensor_link"))
    out.append(link("ft_frame"))
    out.append(fixed("ft_sensor-ft_frame", "ft_sensor_link", "ft_frame", (0, 0, FT_THICKNESS)))
    # Robotiq 2F-85: coupling + body; ee at the grasp centre between the pads.
    g = "robotiq_grey"
    out.append(link("robotiq_arg2f_base_link", [
        ("cylinder", (0.0375, COUPLING), (0, 0, -COUPLING / 2), (0, 0, 0), b),
        ("box", (0.06, 0.13, 0.06), (0, 0, 0.03), (0, 0, 0), g)], 0.9))
    out.append(fixed("ft_frame-robotiq", "ft_frame", "robotiq_arg2f_base_link", (0, 0, COUPLING)))
    # Fingers: prismatic along the closing direction (robotiq y); finger_joint
    # 0 = open (inner pad faces 85 mm apart), FINGER_STROKE = closed.
    pad = (0.022, 0.01, 0.045)
    for side, sign, extra in (("left", 1.0, ""), ("right", -1.0, '<mimic joint="finger_joint" multiplier="1" offset="0"/>')):
        jname = "finger_joint" if side == "left" else "right_finger_joint"
        out.append(link(f"{side}_finger", [
            ("box", pad, (0, sign * pad[1] / 2, 0), (0, 0, 0), b),
            ("box", (0.022, 0.012, 0.05), (0, sign * 0.006, -0.045), (0, 0, 0), g)], 0.05))
        out.append(
            f'  <joint name="{jname}" type="prismatic">{_origin((0, sign * FINGER_STROKE, EE_OFFSET))}'
            f'<parent link="robotiq_arg2f_base_link"/><child link="{side}_finger"/>'
            f'<axis xyz="0 {_f(-sign)} 0"/><limit lower="0" upper="{_f(FINGER_STROKE)}" effort="235" '
            f'velocity="0.15"/>{extra}</joint>')
    out.append(link("ee"))
    out.append(fixed("robotiq-ee", "robotiq_arg2f_base_link", "ee", (0, 0, EE_OFFSET)))
    out.append(link("peg"))
    out.append(fixed("ee-peg", "ee", "peg", (0, 0, PEG_OFFSET)))
    out.append(link("peg_tip"))
    out.append(fixed("peg-peg_tip", "peg", "peg_tip"))
    return out


def scene_body(layout, T_world_base) -> list[str]:
    """Links and joints of table, bar (holes), rack (slots), all children of world."""
    out = [link("world")]

    def place(name: str, T_base_x, parent="world", T_parent=None) -> str:
        T = (T_world_base if T_parent is None else T_parent) @ T_base_x
        return fixed(f"{parent}-{name}", parent, name, T[:3, 3], matrix_to_rpy(T[:3, :3]))

    import numpy as np
    tx, ty, tz = layout.table_size
    T_table = np.eye(4)
    T_table[:3, 3] = (*layout.table_center_xy, layout.table_top_z)
    out.append(link("table", [("box", (tx, ty, tz), (0, 0, -tz / 2), (0, 0, 0), "table_grey")]))
    out.append(place("table", T_table))

    bl, bw, bh = layout.bar_size
    shapes = [("box", (bl, bw, bh), (bl / 2, 0, -bh / 2), (0, 0, 0), "steel")]
    d_hole = 0.5 * (layout.bands["hole"].min_m + layout.bands["hole"].max_m)
    inv_bar = np.linalg.inv(layout.T_base_bar)
    for T_h in layout.T_base_holes:
        p = (inv_bar @ T_h)[:3, 3]
        shapes.append(("cylinder", (d_hole / 2, 0.001), (p[0], p[1], 0.0005), (0, 0, 0), "hole_dark"))
    out.append(link("bar", shapes, 2.0))
    out.append(place("bar", layout.T_base_bar))
    for i, T_h in enumerate(layout.T_base_holes, start=1):
        out.append(link(f"hole_{i}"))
        out.append(place(f"hole_{i}", inv_bar @ T_h, parent="bar", T_parent=np.eye(4)))

    rl, rw, rh = layout.rack_size
    shapes = [("box", (rl, rw, rh), (rl / 2, 0, -rh / 2), (0, 0, 0), "rack_wood")]
    inv_rack = np.linalg.inv(layout.T_base_rack)
    for T_s in layout.T_base_slots:
        p = (inv_rack @ T_s)[:3, 3]
        shapes.append(("cylinder", (layout.slot_diameter / 2, 0.001), (p[0], p[1], 0.0005), (0, 0, 0), "hole_dark"))
    out.append(link("rack", shapes, 1.0))
    out.append(place("rack", layout.T_base_rack))
    for i, T_s in enumerate(layout.T_base_slots, start=1):
        out.append(link(f"slot_{i}"))
        out.append(place(f"slot_{i}", inv_rack @ T_s, parent="rack", T_parent=np.eye(4)))
    return out


def document(name: str, body: list[str]) -> str:
    head = ('<?xml version="1.0"?>\n<!-- GENERATED by urdf/generate.py from config/peg_layout.yaml: '
            'do not edit by hand. -->\n')
    return head + f'<robot name="{name}">\n' + materials() + "\n" + "\n".join(body) + "\n</robot>\n"


def generate(layout_path: str | None = None, out_dir: Path = HERE) -> dict[str, Path]:
    """Write the three URDF files; returns their paths by short name."""
    import numpy as np
    layout = load_layout(layout_path)
    robot = robot_body()
    scene = scene_body(layout, np.eye(4))
    cell = scene_body(layout, layout.T_world_base) + robot
    T = layout.T_world_base
    cell.append(fixed("world-base_link", "world", "base_link", T[:3, 3], matrix_to_rpy(T[:3, :3])))
    files = {"robot": out_dir / "kr6r900sixx.urdf", "scene": out_dir / "scene.urdf",
             "cell": out_dir / "peg_cell.urdf"}
    files["robot"].write_text(document("kuka_kr6r900sixx", robot))
    files["scene"].write_text(document("peg_scene", scene))
    files["cell"].write_text(document("peg_cell", cell))
    return files


if __name__ == "__main__":
    for p in generate(sys.argv[1] if len(sys.argv) > 1 else None).values():
        print(p)
