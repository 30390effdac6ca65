#!/usr/bin/env python3
"""Make the example STEP assemblies of config/cad/ (docs/cad_import.md "STEP assemblies").

    .venv/bin/python config/cad/make_step.py [--out DIR] [NAME ...]

Written against Open CASCADE (cadquery-ocp, the runtime dependency) directly:
cadquery 2.8 pins cadquery-ocp 7.9 and numpy 2, so it cannot share the
runtime venv, and this way the tests can build variants of the same parts.
All sizes in millimetres; each part is modelled in its own part frame and
placed by its instance's transform, as a CAD system exports it. Running it
again gives the same assemblies (fixed header timestamp; Open CASCADE may
order the colour entities differently: test/test_cad_step.py compares what
the files say, not their bytes).

Assemblies (the mates they should give are in docs/cad_import.md):

* ``pegbar``: the bar ``block`` (250 x 40 x 40, five 20 mm H-holes, 20 deep)
  and five instances ``peg1``..``peg5`` of the part ``peg`` (19.99 mm, h6,
  120 long; frame at the tip, z out of the tip), tips 15 mm deep (5 mm above
  the hole bottom, as config/cad/pegbar_calc.txt); face labels ``top``,
  ``hole<i>_wall``, ``hole<i>_bottom`` (block), ``tip``, ``side`` (peg).
* ``shaft_key_hub``: a hub (bore 20, keyway 4 wide) and a shaft with a collar
  and a key (4 wide) seated in it.
* ``box_corner``: a 100 x 80 x 60 box set into a corner (floor and two walls).
* ``plate_two_pins``: a plate with two 10.1 mm holes on two 10 mm pins.
* ``hinge``: a lift-off hinge: the frame's knuckle with a pintle, the door's
  knuckle (bore 8.1) on it, opened 30 deg: one rotational DOF left.
* ``ball_socket``: a ball (20 mm, with a stem) in a spherical seat: three
  rotational DOF left.
* ``lug_hinge``: base with two lugs, a leaf between them, a headless pin through all three (issue 25).
* ``shaft_rings``: a shaft with a shoulder carrying three stacked rings.
* ``pins_lid``: a base with two pins and a lid located by them.
* ``bracket_cover``: a bracket on a plate held by two headed pins, a cover on the pin heads.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "src"))

from etasl_ros_control.cad.generation.step_writer import InstanceSpec, PartSpec, write_step  # noqa: E402

GREY, STEEL, ORANGE, BLUE = (0.55, 0.57, 0.62), (0.75, 0.76, 0.8), (0.9, 0.5, 0.1), (0.2, 0.45, 0.8)


# ------------------------------------------------------------------ solids (mm, part frame)
def box(lo, hi):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Pnt
    return BRepPrimAPI_MakeBox(gp_Pnt(*map(float, lo)), gp_Pnt(*map(float, hi))).Shape()


def cyl(r, z0, z1, x=0.0, y=0.0):
    """Cylinder of radius r along z from z0 to z1, axis through (x, y)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    return BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(float(x), float(y), float(z0)), gp_Dir(0, 0, 1)), float(r),
                                    float(z1 - z0)).Shape()


def cone(r0, r1, z0, z1, x=0.0, y=0.0):
    """Cone (frustum) along z from radius r0 at z0 to r1 at z1, axis through (x, y)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCone
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    return BRepPrimAPI_MakeCone(gp_Ax2(gp_Pnt(float(x), float(y), float(z0)), gp_Dir(0, 0, 1)), float(r0), float(r1),
                                float(z1 - z0)).Shape()


def sphere(r, c=(0.0, 0.0, 0.0)):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere
    from OCP.gp import gp_Pnt
    return BRepPrimAPI_MakeSphere(gp_Pnt(*map(float, c)), float(r)).Shape()


def cut(a, *bs):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    for b in bs:
        a = BRepAlgoAPI_Cut(a, b).Shape()
    return _clean(a)


def fuse(a, *bs):
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
    for b in bs:
        a = BRepAlgoAPI_Fuse(a, b).Shape()
    return _clean(a)


def _clean(s):
    """Merge faces that lie on one surface (a fused solid keeps one face per surface)."""
    from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
    u = ShapeUpgrade_UnifySameDomain(s, True, True, True)
    u.Build()
    return u.Shape()


# ------------------------------------------------------------------ face predicates (for labels)
def _surface(face):
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    return BRepAdaptor_Surface(face)


def plane_at(axis: int, value: float, near=None):
    """The planar face normal to ``axis`` (0 x, 1 y, 2 z) at ``value``; ``near`` (x, y, z) picks one of several."""
    from OCP.GeomAbs import GeomAbs_Plane

    def pred(face) -> bool:
        s = _surface(face)
        if s.GetType() != GeomAbs_Plane:
            return False
        pl = s.Plane()
        n = pl.Axis().Direction()
        nv = np.array([n.X(), n.Y(), n.Z()])
        if abs(abs(nv[axis]) - 1) > 1e-9:
            return False
        o = pl.Location()
        if abs([o.X(), o.Y(), o.Z()][axis] - value) > 1e-6:
            return False
        if near is None:
            return True
        from OCP.BRepGProp import BRepGProp
        from OCP.GProp import GProp_GProps
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, g)
        c = g.CentreOfMass()
        return float(np.hypot(c.X() - near[0], c.Y() - near[1])) < 1e-3 if axis == 2 else \
            float(np.linalg.norm(np.array([c.X(), c.Y(), c.Z()]) - np.asarray(near))) < 1e-3
    return pred


def cylinder_of(r: float, x: float = 0.0, y: float = 0.0):
    """The cylindrical face of radius r whose axis (along z) passes through (x, y)."""
    from OCP.GeomAbs import GeomAbs_Cylinder

    def pred(face) -> bool:
        s = _surface(face)
        if s.GetType() != GeomAbs_Cylinder:
            return False
        c = s.Cylinder()
        o = c.Location()
        return abs(c.Radius() - r) < 1e-6 and math.hypot(o.X() - x, o.Y() - y) < 1e-6
    return pred


def pose(rpy_deg=(0.0, 0.0, 0.0), xyz=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 transform: fixed-axis roll/pitch/yaw [deg] then translation [mm]."""
    r, p, y = np.radians(rpy_deg)
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = xyz
    return T


# ------------------------------------------------------------------ the assemblies
HOLE_X = [25.0 + 50.0 * i for i in range(5)]     # hole i+1 centre along the bar [mm]


def pegbar(hole_r: float = 10.0, peg_r: float = 9.995, depth: float = 15.0, hole_shift: dict | None = None,
           peg_offsets: dict | None = None):
    """The peg bar. ``hole_shift`` {i: (dx, dy)} moves hole i (1-based) [mm]; ``peg_offsets`` {i: (dx, dy, dz)}
    moves peg i's CAD pose (variants for the tests)."""
    hole_shift, peg_offsets = hole_shift or {}, peg_offsets or {}
    centres = [(x + hole_shift.get(i + 1, (0, 0))[0], hole_shift.get(i + 1, (0, 0))[1]) for i, x in enumerate(HOLE_X)]
    block = cut(box((0, -20, -40), (250, 20, 0)), *[cyl(hole_r, -20, 1, x, y) for x, y in centres])
    labels = {"top": plane_at(2, 0.0)}
    for i, (x, y) in enumerate(centres, start=1):
        labels[f"hole{i}_wall"] = cylinder_of(hole_r, x, y)
        labels[f"hole{i}_bottom"] = plane_at(2, -20.0, near=(x, y, -20.0))
    peg = cyl(peg_r, -120, 0)
    parts = [PartSpec("block", block, GREY, labels),
             PartSpec("peg", peg, ORANGE, {"tip": plane_at(2, 0.0), "side": cylinder_of(peg_r)})]
    inst = [InstanceSpec("block", "block", np.eye(4))]
    for i, (x, y) in enumerate(centres, start=1):
        d = peg_offsets.get(i, (0, 0, 0))
        inst.append(InstanceSpec(f"peg{i}", "peg", pose((180, 0, 0), (x + d[0], y + d[1], -depth + d[2]))))
    return parts, inst


def shaft_key_hub():
    hub = cut(cyl(30, 0, 20), cyl(10, -1, 21), box((9, -2, -1), (13, 2, 21)))
    shaft = fuse(cyl(9.99, -60, 0), cyl(15, 0, 10), box((8, -2, -20), (12.5, 2, 0)))
    return ([PartSpec("hub", hub, GREY, {"top": plane_at(2, 20.0)}),
             PartSpec("shaft", shaft, BLUE, {"collar_bottom": plane_at(2, 0.0)})],
            [InstanceSpec("hub", "hub", np.eye(4)), InstanceSpec("shaft", "shaft", pose(xyz=(0, 0, 20)))])


def box_corner():
    corner = fuse(box((-20, -20, -20), (200, 200, 0)), box((-20, -20, 0), (0, 200, 120)),
                  box((-20, -20, 0), (200, 0, 120)))
    part = box((0, 0, 0), (100, 80, 60))
    return ([PartSpec("corner", corner, GREY), PartSpec("box", part, ORANGE)],
            [InstanceSpec("corner", "corner", np.eye(4)), InstanceSpec("box", "box", np.eye(4))])


def plate_two_pins():
    base = fuse(box((-20, -50, -20), (180, 50, 0)), cyl(5, -1, 20, 30, 0), cyl(5, -1, 20, 130, 0))
    plate = cut(box((-80, -30, 0), (80, 30, 10)), cyl(5.05, -1, 11, -50, 0), cyl(5.05, -1, 11, 50, 0))
    return ([PartSpec("base", base, GREY), PartSpec("plate", plate, BLUE)],
            [InstanceSpec("base", "base", np.eye(4)), InstanceSpec("plate", "plate", pose(xyz=(80, 0, 0)))])


def hinge(opening_deg: float = 30.0):
    frame = fuse(cyl(10, 0, 20), cyl(4, 19, 40), box((-60, -2, 0), (-8, 2, 20)))
    door = cut(fuse(cyl(10, 0, 20), box((8, -2, 0), (70, 2, 20))), cyl(4.05, -1, 21))
    return ([PartSpec("frame", frame, GREY), PartSpec("door", door, ORANGE)],
            [InstanceSpec("frame", "frame", np.eye(4)),
             InstanceSpec("door", "door", pose((0, 0, opening_deg), (0, 0, 20)))])


def ball_socket():
    socket = cut(box((-20, -20, -25), (20, 20, 0)), sphere(10.05))
    ball = fuse(sphere(10.0), cyl(3, 5, 50))
    return ([PartSpec("socket", socket, GREY), PartSpec("ball", ball, STEEL)],
            [InstanceSpec("socket", "socket", np.eye(4)), InstanceSpec("ball", "ball", np.eye(4))])


def cyl_along(r, t0, t1, axis="x", at=(0.0, 0.0)):
    """Cylinder of radius r along the x or y axis from t0 to t1, axis through ``at`` (the other two coordinates)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    p, d = ((t0, at[0], at[1]), (1, 0, 0)) if axis == "x" else ((at[0], t0, at[1]), (0, 1, 0))
    return BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(*map(float, p)), gp_Dir(*d)), float(r), float(t1 - t0)).Shape()


def lug_hinge(pin_out_mm: float = 0.0):
    """The issue's hinge: a base with two lugs, a leaf between them, a pin through all three (axis x at z = 15).

    The pin (headless, 8 mm in 8.1 mm bores) is modelled along its part z; ``pin_out_mm`` moves its CAD pose
    out along the axis (a variant: its axial DOF is free, the goal keeps it where the CAD puts it)."""
    base = cut(fuse(box((-30, -20, -10), (30, 20, 0)), box((-20, -8, 0), (-10, 8, 25)), box((10, -8, 0), (20, 8, 25))),
               cyl_along(4.05, -21, 21, "x", (0, 15)))
    leaf = cut(fuse(cyl_along(8, -10, 10, "x", (0, 15)), box((-10, 0, 11), (10, 60, 19))),
               cyl_along(4.05, -11, 11, "x", (0, 15)))
    pin = cyl(4.0, -20, 20)
    return ([PartSpec("base", base, GREY), PartSpec("leaf", leaf, ORANGE), PartSpec("pin", pin, STEEL)],
            [InstanceSpec("base", "base", np.eye(4)), InstanceSpec("leaf", "leaf", np.eye(4)),
             InstanceSpec("pin", "pin", pose((0, 90, 0), (pin_out_mm, 0, 15)))])


def shaft_rings():
    """A shaft with a shoulder carrying three stacked rings (bore 20.1 on 20, each 10 high); ring frames at
    their bottom face."""
    shaft = fuse(cyl(20, -15, 0), cyl(10, 0, 50))
    ring = cut(cyl(18, 0, 10), cyl(10.05, -1, 11))
    return ([PartSpec("shaft", shaft, GREY), PartSpec("ring", ring, BLUE)],
            [InstanceSpec("shaft", "shaft", np.eye(4))]
            + [InstanceSpec(f"ring{i}", "ring", pose((0, 0, 20 * i), (0, 0, 10 * (i - 1)))) for i in (1, 2, 3)])


def pins_lid():
    """A base with two 6 mm pins in blind holes (pin tips on the hole bottoms) and a lid located by the pins
    (blind 6.1 mm holes from below, 1 mm above the pin tops), resting on the base."""
    base = cut(box((-40, -25, -20), (40, 25, 0)), cyl(3.0, -10, 1, -25, 0), cyl(3.0, -10, 1, 25, 0))
    pin = cyl(3.0, 0, 14)
    lid = cut(box((-40, -25, 0), (40, 25, 8)), cyl(3.05, -1, 5, -25, 0), cyl(3.05, -1, 5, 25, 0))
    return ([PartSpec("base", base, GREY), PartSpec("pin", pin, STEEL), PartSpec("lid", lid, ORANGE)],
            [InstanceSpec("base", "base", np.eye(4)), InstanceSpec("pin1", "pin", pose(xyz=(-25, 0, -10))),
             InstanceSpec("pin2", "pin", pose(xyz=(25, 0, -10))), InstanceSpec("lid", "lid", np.eye(4))])


def bracket_cover():
    """An L bracket on a plate, held by two headed pins through its foot into the plate, and a cover resting on
    the pin heads (frames: pins at their head's underside, z along the pin)."""
    plate = cut(box((-20, -30, -15), (90, 30, 0)), cyl(3.0, -12, 1, 30, 0), cyl(3.0, -12, 1, 50, 0))
    bracket = cut(fuse(box((0, -20, 0), (60, 20, 8)), box((0, -20, 8), (8, 20, 60))),
                  cyl(3.05, -1, 9, 30, 0), cyl(3.05, -1, 9, 50, 0))
    pin = fuse(cyl(3.0, -18, 0), cyl(5.0, 0, 3))
    cover = box((12, -20, 0), (60, 20, 5))
    return ([PartSpec("plate", plate, GREY), PartSpec("bracket", bracket, BLUE), PartSpec("pin", pin, STEEL),
             PartSpec("cover", cover, ORANGE)],
            [InstanceSpec("plate", "plate", np.eye(4)), InstanceSpec("bracket", "bracket", np.eye(4)),
             InstanceSpec("pin1", "pin", pose(xyz=(30, 0, 8))), InstanceSpec("pin2", "pin", pose(xyz=(50, 0, 8))),
             InstanceSpec("cover", "cover", pose(xyz=(0, 0, 11)))])


ASSEMBLIES = {"pegbar": pegbar, "shaft_key_hub": shaft_key_hub, "box_corner": box_corner,
              "plate_two_pins": plate_two_pins, "hinge": hinge, "ball_socket": ball_socket,
              "lug_hinge": lug_hinge, "shaft_rings": shaft_rings, "pins_lid": pins_lid, "bracket_cover": bracket_cover}


def make(name: str, out_dir: str | Path = HERE, file_name: str | None = None, unit: str = "MM", **kw) -> Path:
    """Write ``<out_dir>/<name>.step`` (keyword arguments: the builder's variant parameters)."""
    parts, inst = ASSEMBLIES[name](**kw)
    path = Path(out_dir) / (file_name or f"{name}.step")
    write_step(path, name, parts, inst, unit=unit)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"assemblies (default all: {', '.join(ASSEMBLIES)})")
    ap.add_argument("--out", default=str(HERE), help="output folder (default config/cad)")
    a = ap.parse_args(argv)
    for n in a.names or ASSEMBLIES:
        if n not in ASSEMBLIES:
            ap.error(f"unknown assembly '{n}'")
        print(make(n, a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
