"""Test robots as URDF text: the KR6 R900 sixx (interfaces.md table), a UR-style
arm with offsets and rotated origins, and an arm with a prismatic joint."""
from __future__ import annotations

import math

import numpy as np

KR6_JOINTS = [f"joint_a{i}" for i in range(1, 7)]
# joint: xyz, axis, limits [deg], vmax [deg/s]  (interfaces.md)
KR6_TABLE = [((0, 0, 0.400), (0, 0, -1), (-170, 170), 360),
             ((0.025, 0, 0), (0, 1, 0), (-190, 45), 300),
             ((0.455, 0, 0), (0, 1, 0), (-120, 156), 360),
             ((0, 0, 0.035), (-1, 0, 0), (-185, 185), 381),
             ((0.420, 0, 0), (0, 1, 0), (-120, 120), 388),
             ((0.080, 0, 0), (-1, 0, 0), (-350, 350), 615)]
# thesis Listing 7.1
KR6_VMAX = np.array([0.6283185307179586, 0.5235987755982989, 0.6283185307179586, 0.6649704450098396,
                     0.6771877497737998, 1.0733774899765127])
KR6_AMAX = np.full(6, 10.0)
KR6_HOME = np.radians([0, -90, 90, 0, 90, 0])


def _joint(name, jtype, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(1, 0, 0), limit=None):
    s = f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>' \
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
    if jtype != "fixed":
        s += f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
    if limit:
        s += f'<limit lower="{limit[0]}" upper="{limit[1]}" velocity="{limit[2]}" effort="0"/>'
    return s + "</joint>"


def kr6_urdf(tcp: float | None = None) -> str:
    """KR6 R900 sixx; ``tcp`` adds a link ``tcp`` that far along tool0's z [m]."""
    links = ["base_link"] + [f"link_{i}" for i in range(1, 7)] + ["flange", "tool0"] + (["tcp"] if tcp else [])
    x = '<robot name="kr6r900sixx">' + "".join(f'<link name="{l}"/>' for l in links)
    for i, (xyz, axis, (lo, hi), v) in enumerate(KR6_TABLE):
        x += _joint(KR6_JOINTS[i], "revolute", links[i], links[i + 1], xyz, axis=axis,
                    limit=(math.radians(lo), math.radians(hi), math.radians(v)))
    x += _joint("joint_a6-flange", "fixed", "link_6", "flange")
    x += _joint("flange-tool0", "fixed", "flange", "tool0", rpy=(0, math.pi / 2, 0))
    if tcp:
        x += _joint("tool0-tcp", "fixed", "tool0", "tcp", xyz=(0, 0, tcp))
    return x + "</robot>"


def ur_like_urdf() -> str:
    """A UR-style 6R arm: offsets, rotated joint origins, a continuous wrist joint."""
    L = ["base", "shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3", "tool"]
    x = '<robot name="urlike">' + "".join(f'<link name="{l}"/>' for l in L)
    spec = [("revolute", (0, 0, 0.1625), (0, 0, 0), (0, 0, 1)),
            ("revolute", (0, 0.138, 0), (0, math.pi / 2, 0), (0, 1, 0)),
            ("revolute", (0, -0.131, 0.425), (0, 0, 0), (0, 1, 0)),
            ("revolute", (0, 0, 0.3922), (0, math.pi / 2, 0), (0, 1, 0)),
            ("revolute", (0, 0.127, 0), (0, 0, 0), (0, 0, 1)),
            ("continuous", (0, 0, 0.1), (0.3, -0.2, 0.1), (0, 1, 0))]
    for i, (t, xyz, rpy, ax) in enumerate(spec):
        lim = None if t == "continuous" else (-6.28, 6.28, 3.14)
        x += _joint(f"j{i + 1}", t, L[i], L[i + 1], xyz, rpy, ax, lim)
    x += _joint("tool_fixed", "fixed", "wrist_3", "tool", (0.01, 0.02, 0.1), (0.1, 0.2, 0.3))
    return x + "</robot>"


def prismatic_urdf() -> str:
    """R-P-R arm with a skewed prismatic axis."""
    L = ["base", "l1", "l2", "l3", "tip"]
    x = '<robot name="prism">' + "".join(f'<link name="{l}"/>' for l in L)
    x += _joint("r1", "revolute", "base", "l1", (0, 0, 0.3), (0, 0, 0.2), (0, 0, 1), (-3, 3, 2))
    x += _joint("p1", "prismatic", "l1", "l2", (0.1, 0, 0), (0.3, 0, 0), (1, 1, 0), (-0.2, 0.5, 0.5))
    x += _joint("r2", "revolute", "l2", "l3", (0, 0.05, 0.2), (0, -0.4, 0), (1, 0, 0), (-3, 3, 2))
    x += _joint("tipj", "fixed", "l3", "tip", (0.05, 0, 0.1))
    return x + "</robot>"
