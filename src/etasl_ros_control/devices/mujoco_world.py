"""The peg cell as a MuJoCo world (ROS-free): bar with round bores, rack, pegs, fingers, F/T sensor.

Built from ``config/peg_layout.yaml`` (:class:`peg_geometry.PegLayout`) and the
diameters the scene draws (:class:`scene_sim.SceneSim`, same seed, same draws),
in the robot base frame (MuJoCo's world frame = ``base_link``):

* table: one box, top at ``table_top_z``.
* bar: static; each hole is a ring of ``ring_segments`` boxes whose inner faces
  are the tangent planes of the bore (diameter drawn in H9): the free bore is a
  regular polygon with the bore's diameter as its inscribed circle, so a peg
  pushed against a face meets it exactly at the drawn diameter (between two faces
  the polygon is wider by ``1/cos(pi/N) - 1``, 0.48 % of the clearance at N = 32).
  A 45 deg chamfer (``chamfer``) is a second ring of tilted boxes, a third ring
  is the bar's top face, a box closes the bottom at ``hole_depth``.
* rack: a ring per slot (``slot_diameter``, ``slot_depth``), pegs stand in them.
* pegs: free bodies (steel, ``PEG_DENSITY``), a primitive cylinder of the drawn
  diameter (exact, no facets) and a convex 128-facet frustum for the tip chamfer,
  2 um inside the cylinder so only the cylinder touches the bore wall.
* tool: a mocap body at the robot's ``ft_frame`` (the robot side's joint positions
  through forward kinematics, interpolated over the engine steps), a flange body
  welded to it, the tool on three slide springs (the layout's axial and lateral
  contact stiffness: the robot's and gripper's compliance), a 6-axis F/T sensor
  site at the tool's origin, the gripper body (mass ``GRIPPER_MASS_KG``) and two
  Robotiq 2F-85 fingers on slide joints driven by velocity servos (``FINGER_SPEED_M_S``,
  the 2F-85's top speed) limited to ``GRIP_FORCE_N``, coupled like the 2F-85's linkage
  (``finger_mimic``: the pads close symmetrically, which centres the peg), with V-groove
  fingertips (``PhysicsParams.fingertip``; or flat pads): the peg is held only by pad
  friction and may slip.

Units: m, kg, s, N, N*m; frames as in :mod:`peg_geometry` (peg frame: tip centre,
z along the peg towards the tip; hole frame: entry centre, z into the hole).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from .peg_geometry import PegLayout

__all__ = ["PhysicsParams", "MujocoWorld", "build_mjcf", "engine_version", "PEG_DENSITY",
           "GRIPPER_MASS_KG", "GRIP_FORCE_N", "FT_TO_TIP_M", "diametral_free_play"]

PEG_DENSITY = 7850.0          # [kg/m^3] steel
GRIPPER_MASS_KG = 0.9         # [kg] Robotiq 2F-85 + coupling below the sensor (task payload 1.2 kg with a peg)
GRIP_FORCE_N = 60.0           # [N] per finger (2F-85: 20..235 N)
FT_TO_TIP_M = 0.206           # [m] ft_frame -> peg_tip along the tool z (urdf: 0.011 + 0.09 + 0.105)
FT_TO_EE_M = 0.101            # [m] ft_frame -> ee (grasp centre) along the tool z
FINGER_STROKE_M = 0.0425      # [m] pad travel per finger, 0 = open (pads 85 mm apart)
BORE_UNDERCUT_M = 50e-6       # [m] bore boxes start this far below the chamfer (see ring_geoms)
FINGER_DAMPING = 20.0        # [N s/m] finger slide damping
FINGER_SPEED_M_S = 0.15       # [m/s] finger speed of the velocity servo (2F-85: 20..150 mm/s), force-limited
FINGER_SERVO_KV = 2000.0      # [N s/m] servo gain: saturates at GRIP_FORCE_N once the pads are blocked
PEG_RADIUS_NOMINAL_M = 0.010  # [m] the pegs' nominal radius (20 mm): the V-groove's reference
GROOVE_HALF_WIDTH_M = 0.013   # [m] the V-groove fingertip reaches +-13 mm across the groove (capture 5.9 mm at 45 deg)


def engine_version() -> str:
    """MuJoCo's version string (``mujoco.mj_versionString()``)."""
    import mujoco

    return str(mujoco.mj_versionString())


@dataclasses.dataclass(frozen=True)
class PhysicsParams:
    """Solver and contact settings of the world (docs/scene.md says why these values).

    Attributes:
        timestep: engine step [s] (<= 1 ms; the fidelity bench may use a finer one).
        ring_segments: boxes per bore / chamfer / top ring.
        hole_timeconst: solref time constant [s] of peg-bar contacts (>= 2 timesteps).
        hole_solimp: solimp (dmin, dmax, width [m]) of peg-bar contacts.
        friction_hole: Coulomb coefficient peg-bar [-] (layout's ``friction_coefficient``).
        friction_pad: Coulomb coefficient peg-finger pad [-].
        pad_timeconst: solref time constant [s] of pad contacts.
        impratio: frictional-to-normal impedance ratio (elliptic cone; less creep in the pads).
        noslip_iterations: noslip post-solver iterations (0: off).
        ccd_tolerance: convex collision tolerance [m] (cylinder-box, mesh-box are convex-convex).
        robot_timeconst: solref time constant [s] of the weld that makes the tool follow the
            robot's pose (its stiffness is the robot's + gripper's compliance).
        pad_solimp: solimp (dmin, dmax, width [m]) of pad contacts (the silicone pad's give).
        fingertip: "vgroove" (V-groove fingertips) or "flat" (the 2F-85's flat pads); docs/scene.md.
        groove_flank_deg: angle of the V-groove's flank normals from the closing axis [deg].
    """

    timestep: float = 1e-3
    ring_segments: int = 32
    hole_timeconst: float = 0.002
    hole_solimp: tuple = (0.99, 0.999, 1e-5)
    friction_hole: float = 0.2
    friction_pad: float = 1.0
    pad_timeconst: float = 0.004
    pad_solimp: tuple = (0.95, 0.99, 0.0005)
    impratio: float = 10.0
    noslip_iterations: int = 8
    ccd_tolerance: float = 1e-10
    robot_timeconst: float = 0.002
    fingertip: str = "vgroove"
    groove_flank_deg: float = 45.0


# --------------------------------------------------------------------------- MJCF
def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    return q


def _fmt(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _rot_z(th: float) -> np.ndarray:
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _box(name: str, pos, R, half, cls: str) -> str:
    return (f'<geom name="{name}" class="{cls}" type="box" pos="{_fmt(pos)}" quat="{_fmt(_quat(R))}" '
            f'size="{_fmt(half)}"/>')


def ring_geoms(prefix: str, center: Sequence[float], radius: float, depth: float, chamfer: float,
               outer: float, n: int, cls: str) -> list[str]:
    """Boxes of one round hole in a body whose z is up and whose top face is z = 0.

    Args:
        center: hole axis (x, y) in the body frame [m].
        radius: bore radius [m] (inscribed radius of the free polygon).
        depth: bore depth below z = 0 [m] (a box closes the bottom).
        chamfer: 45 deg chamfer size [m] (0: none).
        outer: outer radius of the rings [m] (the body's top face out to there).
        n: segments per ring; segment 0's face normal is the body's x axis.
    """
    cx, cy = float(center[0]), float(center[1])
    w = outer * math.tan(math.pi / n) * 1.05   # overlapping widths: every box stays outside the free polygon
    out = []
    s2 = math.sqrt(0.5)
    R_ch = np.array([[s2, 0.0, s2], [0.0, 1.0, 0.0], [-s2, 0.0, s2]])  # box x: outward-down, z: along the facet
    t_ch = 2e-3
    for k in range(n):
        Rz = _rot_z(2.0 * math.pi * k / n)
        u = Rz[:, 0]
        def at(rho, z):
            return (cx + rho * u[0], cy + rho * u[1], z)
        # the bore boxes start ``undercut`` below the chamfer: a bore box corner at the chamfer's
        # lower edge would meet a peg's rim with an axial contact normal (per-box contact) and stop
        # a peg that the chamfer is still pushing over; the chamfer boxes' bulk covers the gap but
        # for a 45 deg undercut of at most ``undercut`` just below the chamfer
        top = chamfer + (BORE_UNDERCUT_M if chamfer > 0.0 else 0.0)
        bore_len = depth - top
        out.append(_box(f"{prefix}_bore{k}", at(radius + 0.5 * (outer - radius), -top - 0.5 * bore_len), Rz,
                        (0.5 * (outer - radius), w, 0.5 * bore_len), cls))
        top_in = radius + chamfer
        out.append(_box(f"{prefix}_top{k}", at(top_in + 0.5 * (outer - top_in), -0.5 * max(chamfer, 1e-4)), Rz,
                        (0.5 * (outer - top_in), w, 0.5 * max(chamfer, 1e-4)), cls))
        if chamfer > 0.0:
            # facet midpoint (radius + ch/2, -ch/2), pushed back by half the thickness along (1, -1)/sqrt2
            rho = radius + 0.5 * chamfer + 0.5 * t_ch * s2
            z = -0.5 * chamfer - 0.5 * t_ch * s2
            out.append(_box(f"{prefix}_ch{k}", at(rho, z), Rz @ R_ch, (0.5 * t_ch, w, 0.5 * chamfer / s2), cls))
    out.append(_box(f"{prefix}_bottom", (cx, cy, -depth - 2e-3), np.eye(3), (outer, outer, 2e-3), cls))
    return out


def _frustum_mesh(name: str, r_tip: float, r_top: float, h: float, n: int = 128) -> str:
    """A convex frustum from z = 0 (radius r_tip) to z = -h (radius r_top), vertices inside both radii."""
    verts = []
    for z, r in ((0.0, r_tip), (-h, r_top)):
        for k in range(n):
            a = 2 * math.pi * (k + 0.5) / n
            verts += [r * math.cos(a), r * math.sin(a), z]
    return f'<mesh name="{name}" vertex="{_fmt(verts)}"/>'


def _peg_body(name: str, T: np.ndarray, d_peg: float, layout: PegLayout, joint: str = "free") -> str:
    """A peg body; body frame = peg frame (origin at the tip centre, z towards the tip).

    ``joint`` "free" (a free body) or "slide" (three slide joints along the base axes: translation
    only, for the clearance bench).
    """
    r, L, ch = 0.5 * d_peg, layout.peg_length, layout.insertion.chamfer
    if joint == "slide":
        jx = "".join(f'<joint name="{name}_{a}" type="slide" axis="{ax}"/>'
                     for a, ax in (("x", _fmt(T[0, :3])), ("y", _fmt(T[1, :3])), ("z", _fmt(T[2, :3]))))
    else:
        jx = "<freejoint/>"
    m = PEG_DENSITY * math.pi * r * r * L
    ixx = m * (3 * r * r + L * L) / 12.0
    return (f'<body name="{name}" pos="{_fmt(T[:3, 3])}" quat="{_fmt(_quat(T[:3, :3]))}">{jx}'
            f'<inertial pos="0 0 {-L / 2:.9g}" mass="{m:.9g}" diaginertia="{ixx:.9g} {ixx:.9g} {m * r * r / 2:.9g}"/>'
            f'<geom name="{name}_body" class="peg" type="cylinder" size="{r:.9g} {(L - ch) / 2:.9g}" '
            f'pos="0 0 {-(ch + (L - ch) / 2):.9g}"/>'
            f'<geom name="{name}_tip" class="peg" type="mesh" mesh="{name}_tip"/>'
            f'<site name="{name}_tip" size="0.001"/></body>')


def _vgroove_pads(side: str, sgn: float, params: "PhysicsParams") -> str:
    """The V-groove fingertip of one finger: per pad height two flank boxes whose faces form a
    groove along the tool z axis (opening angle ``180 - 2 * groove_flank_deg``).

    Finger body frame: the former flat pad face is the plane x = 0, the peg lies towards -sgn x.
    The groove's apex line lies ``a = r / cos(alpha) - r`` behind that plane (r the nominal 10 mm
    peg radius, alpha the flank normal's angle from the closing axis), so a nominal peg touches
    both flanks with the finger where a flat pad would touch it. Each flank's face passes through
    the apex line; its normal points into the groove: (-sgn cos(alpha), -sy sin(alpha), 0).
    """
    al = math.radians(params.groove_flank_deg)
    r = PEG_RADIUS_NOMINAL_M
    a = r / math.cos(al) - r
    apex = np.array([sgn * a, 0.0, 0.0])
    t = 0.002                                  # half thickness of a flank box [m]
    L = GROOVE_HALF_WIDTH_M / math.cos(al)     # flank length from the apex: reaches y = +-GROOVE_HALF_WIDTH_M
    out = []
    for j, z in enumerate((FT_TO_EE_M - 0.008, FT_TO_EE_M + 0.010)):
        for k, sy in enumerate((1.0, -1.0)):
            n = np.array([-sgn * math.cos(al), -sy * math.sin(al), 0.0])
            u = np.array([-n[1], n[0], 0.0])
            if u[1] * sy < 0.0:
                u = -u
            R = np.column_stack([n, u, np.cross(n, u)])
            if np.linalg.det(R) < 0.0:
                R[:, 2] = -R[:, 2]
            c = apex + u * (0.5 * L - 0.0005) - n * t + np.array([0.0, 0.0, z])
            out.append(_box(f"pad_{side}{j}{'ab'[k]}", c, R, (t, 0.5 * L + 0.0005, 0.006), "pad"))
    return "".join(out)


def _tool_body(layout: PegLayout, params: "PhysicsParams" = None) -> str:
    """Mocap target at ft_frame, flange, compliant tool with the F/T site, gripper, two fingers
    (two pad heights each: flat pads or V-groove fingertips, ``params.fingertip``)."""
    params = params or PhysicsParams()
    pads = []
    for side, sgn in (("l", -1.0), ("r", 1.0)):
        # finger joint q in [0, stroke]: (flat) pad inner face at x = sgn * (0.0425 - q)
        if params.fingertip == "vgroove":
            pad_geoms = _vgroove_pads(side, sgn, params)
        else:
            pad_geoms = "".join(
                f'<geom name="pad_{side}{j}" class="pad" type="box" size="0.004 0.011 0.006" '
                f'pos="{sgn * 0.004:.6g} 0 {z:.6g}"/>' for j, z in enumerate((FT_TO_EE_M - 0.008, FT_TO_EE_M + 0.010)))
        pads.append(f'<body name="finger_{side}" pos="{sgn * FINGER_STROKE_M:.6g} 0 0" gravcomp="1">'
                    f'<joint name="finger_{side}" type="slide" axis="{-sgn:.0f} 0 0" range="0 {FINGER_STROKE_M}" '
                    f'damping="{FINGER_DAMPING:.6g}" armature="0.05"/>'
                    f'<inertial pos="0 0 {FT_TO_EE_M}" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>{pad_geoms}</body>')
    # A mocap body has no velocity, so pads fixed to it would slide over the peg without friction:
    # the mocap body is the robot's commanded ft_frame, a free "flange" body follows it through a
    # stiff weld, and the tool hangs on the flange by three slide springs along the tool axes with
    # the layout's stiffnesses (axial, lateral: the compliance of robot and gripper). Gravity of
    # the tool is compensated on those springs (gravcomp, no sag), yet the sensor site in "tool"
    # reads what its parent exerts on it, weight included.
    ct, m = layout.contact, GRIPPER_MASS_KG + 0.3
    springs = "".join(
        f'<joint name="comply_{a}" type="slide" axis="{ax}" stiffness="{k:.6g}" damping="{1.4 * math.sqrt(k * m):.6g}"/>'
        for a, ax, k in (("x", "1 0 0", ct.lateral_stiffness), ("y", "0 1 0", ct.lateral_stiffness),
                         ("z", "0 0 1", ct.stiffness)))
    return (f'<body name="tool_target" mocap="true"/>'
            f'<body name="flange" gravcomp="1"><freejoint name="flange"/>'
            f'<inertial pos="0 0 0" mass="0.5" diaginertia="1e-3 1e-3 1e-3"/>'
            f'<body name="tool" gravcomp="1">{springs}<site name="ft_frame" size="0.002"/>'
            f'<site name="peg_tip" pos="0 0 {FT_TO_TIP_M}" size="0.001"/>'
            f'<geom name="gripper" class="tool" type="box" size="0.04 0.02 0.03" pos="0 0 0.04" '
            f'mass="{GRIPPER_MASS_KG - 0.1:.6g}"/>{"".join(pads)}</body></body>')


def build_mjcf(layout: PegLayout, d_holes: Sequence[float], d_pegs: Sequence[float],
               T_base_pegs: Sequence[np.ndarray], params: PhysicsParams = PhysicsParams(),
               present: Optional[Sequence[bool]] = None, peg_joint: str = "free") -> str:
    """The MJCF text of the cell (see the module docstring).

    Args:
        d_holes, d_pegs: drawn diameters [m] of holes 1..n and pegs 1..n.
        T_base_pegs: start pose of each peg frame in the base frame.
        present: pegs that exist (a missing peg gets no body).
        peg_joint: "free", or "slide" (translation only: the clearance bench).
    """
    p, ins = params, layout.insertion
    present = [True] * len(d_pegs) if present is None else list(present)
    hole_solref = f"{p.hole_timeconst:.6g} 1"
    bar_geoms, rack_geoms, meshes, pegs = [], [], [], []
    T_bar_inv = np.linalg.inv(layout.T_base_bar)
    for i, (T_h, d) in enumerate(zip(layout.T_base_holes, d_holes)):
        c = (T_bar_inv @ T_h)[:3, 3]
        bar_geoms += ring_geoms(f"hole{i + 1}", c[:2], 0.5 * d, ins.hole_depth, ins.chamfer,
                                0.5 * d + 0.014, p.ring_segments, "bar")
    T_rack_inv = np.linalg.inv(layout.T_base_rack)
    for i, T_s in enumerate(layout.T_base_slots):
        c = (T_rack_inv @ T_s)[:3, 3]
        rack_geoms += ring_geoms(f"slot{i + 1}", c[:2], 0.5 * layout.slot_diameter, layout.slot_depth, 0.0,
                                 0.5 * layout.slot_diameter + 0.012, 16, "rack")
    for i, (d, T) in enumerate(zip(d_pegs, T_base_pegs)):
        if present[i]:
            # 128 facets, top vertices 2 um inside the shank: the ledge where the chamfer meets the
            # shank is <= 2 + r (1 - cos(pi/128)) = 5 um, below the clearance it has to pass
            meshes.append(_frustum_mesh(f"peg_{i + 1}_tip", 0.5 * d - ins.chamfer, 0.5 * d - 2e-6, ins.chamfer))
            pegs.append(_peg_body(f"peg_{i + 1}", T, d, layout, peg_joint))
    tx, ty = layout.table_center_xy
    sx, sy, sz = layout.table_size
    Tb, Tr = layout.T_base_bar, layout.T_base_rack
    # sleeping islands: pegs at rest in the rack cost nothing until the fingers touch them
    flags = '<flag sleep="enable"/>'
    return f"""<mujoco model="peg_cell">
<compiler angle="radian"/>
<option timestep="{p.timestep:.9g}" integrator="implicitfast" cone="elliptic" impratio="{p.impratio:.6g}" noslip_iterations="{p.noslip_iterations}"
 ccd_tolerance="{p.ccd_tolerance:.3g}" ccd_iterations="200" iterations="100" tolerance="1e-10">{flags}</option>
<default>
 <geom contype="1" conaffinity="1" condim="3" solref="{hole_solref}" solimp="{_fmt(p.hole_solimp)} 0.5 2"/>
 <default class="bar"><geom friction="{p.friction_hole:.6g} 0.005 0.0001" rgba="0.6 0.6 0.65 1"/></default>
 <default class="rack"><geom friction="{p.friction_hole:.6g} 0.005 0.0001" rgba="0.5 0.4 0.3 1"/></default>
 <default class="peg"><geom conaffinity="3" friction="{p.friction_hole:.6g} 0.005 0.0001" rgba="0.8 0.8 0.2 1"/></default>
 <default class="pad"><geom friction="{p.friction_pad:.6g} 0.01 0.0001" condim="4" contype="2" conaffinity="1" solref="{p.pad_timeconst:.6g} 1"
   solimp="{_fmt(p.pad_solimp)} 0.5 2" priority="1" mass="0.02" rgba="0.2 0.2 0.2 1"/></default>
 <default class="tool"><geom contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/></default>
</default>
<asset>{"".join(meshes)}</asset>
<worldbody>
 <geom name="table" class="bar" type="box" pos="{tx:.9g} {ty:.9g} {layout.table_top_z - sz / 2:.9g}" size="{sx / 2:.9g} {sy / 2:.9g} {sz / 2:.9g}"/>
 <body name="bar" pos="{_fmt(Tb[:3, 3])}" quat="{_fmt(_quat(Tb[:3, :3]))}">{"".join(bar_geoms)}</body>
 <body name="rack" pos="{_fmt(Tr[:3, 3])}" quat="{_fmt(_quat(Tr[:3, :3]))}">{"".join(rack_geoms)}</body>
 {"".join(pegs)}
 {_tool_body(layout, p)}
</worldbody>
<actuator>
 <velocity name="finger_l" joint="finger_l" kv="{FINGER_SERVO_KV}" ctrlrange="{-FINGER_SPEED_M_S} {FINGER_SPEED_M_S}" forcelimited="true" forcerange="{-GRIP_FORCE_N} {GRIP_FORCE_N}"/>
 <velocity name="finger_r" joint="finger_r" kv="{FINGER_SERVO_KV}" ctrlrange="{-FINGER_SPEED_M_S} {FINGER_SPEED_M_S}" forcelimited="true" forcerange="{-GRIP_FORCE_N} {GRIP_FORCE_N}"/>
</actuator>
<equality><joint name="finger_mimic" joint1="finger_r" joint2="finger_l" polycoef="0 1 0 0 0" solref="0.002 1"/>
<weld name="robot" body1="flange" body2="tool_target" solref="{p.robot_timeconst:.6g} 1" solimp="0.99 0.999 0.001 0.5 2"/></equality>
<sensor><force name="ft_force" site="ft_frame"/><torque name="ft_torque" site="ft_frame"/></sensor>
</mujoco>"""


# --------------------------------------------------------------------------- world
class MujocoWorld:
    """The compiled cell and its engine state, with the accessors the scene needs.

    Args:
        layout: the cell layout.
        d_holes, d_pegs: drawn diameters [m].
        T_base_pegs: start poses of the peg frames.
        params: solver and contact settings.
        present: pegs that exist (missing pegs get no body).
        peg_joint: "free" or "slide" (see :func:`build_mjcf`).
    """

    def __init__(self, layout: PegLayout, d_holes: Sequence[float], d_pegs: Sequence[float],
                 T_base_pegs: Sequence[np.ndarray], params: PhysicsParams = PhysicsParams(),
                 present: Optional[Sequence[bool]] = None, peg_joint: str = "free"):
        import mujoco

        self._mj = mujoco
        self.params = params
        self.layout = layout
        self.xml = build_mjcf(layout, d_holes, d_pegs, T_base_pegs, params, present, peg_joint)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.n_pegs = len(d_pegs)
        self.peg_body = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"peg_{i + 1}") for i in range(self.n_pegs)]
        self._tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
        self._mocap = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool_target")])
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "flange")
        self._flange_q, self._flange_v = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
        self._tool_placed = False
        cj = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"comply_{a}") for a in "xyz"]
        self._comply_q = [int(m.jnt_qposadr[j]) for j in cj]
        self._comply_v = [int(m.jnt_dofadr[j]) for j in cj]
        sfx = [f"{j}{k}" for j in (0, 1) for k in "ab"] if params.fingertip == "vgroove" else ["0", "1"]
        self._pad_l = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"pad_l{x}") for x in sfx}
        self._pad_r = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"pad_r{x}") for x in sfx}
        self._peg_of_body = {int(b): i for i, b in enumerate(self.peg_body) if b >= 0}
        self._geom_body = np.asarray(m.geom_bodyid)
        self._bar = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "bar")
        self._ft_adr = int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_force")])
        self._tq_adr = int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ft_torque")])
        self._qadr = [int(m.jnt_qposadr[m.body_jntadr[b]]) if b >= 0 else -1 for b in self.peg_body]
        self._vadr = [int(m.jnt_dofadr[m.body_jntadr[b]]) if b >= 0 else -1 for b in self.peg_body]
        self.tool_mass = float(m.body_subtreemass[self._tool])
        self._cf = np.zeros(6)
        mujoco.mj_forward(m, self.data)

    @property
    def time(self) -> float:
        """Engine time [s]."""
        return float(self.data.time)

    # ------------------------------------------------------------------ tool
    def set_tool(self, T_base_ft: np.ndarray, teleport: bool = False) -> None:
        """Command the tool to ``T_base_ft`` (4x4) for the next step; the first command (or
        ``teleport``) puts the tool there at rest."""
        q = _quat(T_base_ft[:3, :3])
        self.data.mocap_pos[self._mocap] = T_base_ft[:3, 3]
        self.data.mocap_quat[self._mocap] = q
        if teleport or not self._tool_placed:
            a, v = self._flange_q, self._flange_v
            self.data.qpos[a:a + 3] = T_base_ft[:3, 3]
            self.data.qpos[a + 3:a + 7] = q
            self.data.qvel[v:v + 6] = 0.0
            self.data.qpos[self._comply_q] = 0.0
            self.data.qvel[self._comply_v] = 0.0
            self._tool_placed = True
            self._mj.mj_forward(self.model, self.data)

    def set_tool_pq(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """:meth:`set_tool` from a position [m] and a unit quaternion (w, x, y, z); the tool must be placed."""
        self.data.mocap_pos[self._mocap] = pos
        self.data.mocap_quat[self._mocap] = quat

    def set_grip(self, closed: bool) -> None:
        """Fingers closing (``FINGER_SPEED_M_S``, then pushing with ``GRIP_FORCE_N`` each) or opening."""
        self.data.ctrl[:] = FINGER_SPEED_M_S if closed else -FINGER_SPEED_M_S

    def step(self, n: int = 1) -> None:
        """``n`` engine steps."""
        self._mj.mj_step(self.model, self.data, nstep=int(n))

    # ------------------------------------------------------------------ read-outs
    def peg_pose(self, i: int) -> np.ndarray:
        """T_base_peg (4x4) of peg ``i`` (0-based) from the engine."""
        b = self.peg_body[i]
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[b].reshape(3, 3)
        T[:3, 3] = self.data.xpos[b]
        return T

    def set_peg_pose(self, i: int, T: np.ndarray) -> None:
        """Teleport peg ``i`` (0-based) to T_base_peg, at rest (tests and benches)."""
        a, v = self._qadr[i], self._vadr[i]
        self.data.qpos[a:a + 3] = T[:3, 3]
        self.data.qpos[a + 3:a + 7] = _quat(T[:3, :3])
        self.data.qvel[v:v + 6] = 0.0
        self._mj.mj_forward(self.model, self.data)

    def sensor_wrench(self) -> np.ndarray:
        """The F/T site's reading (force, torque the mount exerts on the tool) in ft_frame [N, N*m]."""
        d = self.data.sensordata
        return np.concatenate([d[self._ft_adr:self._ft_adr + 3], d[self._tq_adr:self._tq_adr + 3]])

    def tool_wrench_ft(self) -> np.ndarray:
        """Wrench the world exerts on the tool through its contacts (held peg included), in ft_frame.

        The sensor's reading with the tool's own weight taken out, as a sensor biased
        with the empty gripper in this orientation reads: contacts of pads and tool,
        so a held peg's weight is in it.
        """
        w = -self.sensor_wrench()
        R = self.data.xmat[self._tool].reshape(3, 3)
        m = self.model
        g_ft = R.T @ (self.tool_mass * m.opt.gravity)
        com_ft = R.T @ (self.data.subtree_com[self._tool] - self.data.xpos[self._tool])
        w[:3] -= g_ft
        w[3:] -= np.cross(com_ft, g_ft)
        return w

    def contacts(self) -> list[dict]:
        """Per peg (0-based): pad contacts per finger (``pad_l``, ``pad_r``), contacts with the bar
        (``bar``) and their summed normal force [N] (``bar_force_n``), contacts with anything else
        (``other``: table, rack, other pegs)."""
        out = [{"pad_l": 0, "pad_r": 0, "bar": 0, "bar_force_n": 0.0, "other": 0} for _ in range(self.n_pegs)]
        d = self.data
        for k in range(d.ncon):
            c = d.contact[k]
            for g, og in ((int(c.geom1), int(c.geom2)), (int(c.geom2), int(c.geom1))):
                i = self._peg_of_body.get(int(self._geom_body[g]))
                if i is None:
                    continue
                rec = out[i]
                if og in self._pad_l:
                    rec["pad_l"] += 1
                elif og in self._pad_r:
                    rec["pad_r"] += 1
                elif self._geom_body[og] == self._bar:
                    rec["bar"] += 1
                    self._mj.mj_contactForce(self.model, d, k, self._cf)
                    rec["bar_force_n"] += abs(float(self._cf[0]))
                else:
                    rec["other"] += 1
        return out

    def tool_pose(self) -> np.ndarray:
        """T_base_ft (4x4) of the tool as the engine has it."""
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self._tool].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self._tool]
        return T

    def finger_gap(self) -> float:
        """Distance between the pads' inner faces [m] (0.085 open)."""
        q = self.data.qpos
        m = self.model
        ql = q[m.jnt_qposadr[self._mj.mj_name2id(m, self._mj.mjtObj.mjOBJ_JOINT, "finger_l")]]
        qr = q[m.jnt_qposadr[self._mj.mj_name2id(m, self._mj.mjtObj.mjOBJ_JOINT, "finger_r")]]
        return float(2 * FINGER_STROKE_M - ql - qr)


def diametral_free_play(layout: PegLayout, d_hole: float, d_peg: float, params: PhysicsParams = PhysicsParams(),
                        angle: float = 0.0, force_n: float = 1.0, depth: float = 0.010,
                        settle_s: float = 0.4) -> tuple[float, float]:
    """Diametral free play [m] of a peg in hole 1, measured by pushing it in the engine.

    The peg (``d_peg``) stands ``depth`` [m] deep in hole 1 (``d_hole``) on three slide joints
    (translation only, gravity off, so the push cannot tilt it), is pushed with ``force_n`` [N]
    along the hole frame's x rotated by ``angle`` [rad] about the hole axis (0: a bore facet's
    normal; pi / ring_segments: half-way between two facets) until it rests, then the opposite
    way. Returns (distance between the two rest positions [m], deepest contact penetration [m]).

    Raises:
        RuntimeError: the peg still moves after ``settle_s`` of push.
    """
    T_hole = layout.T_base_holes[0]
    T_peg = T_hole.copy()
    T_peg[:3, 3] = T_hole[:3, 3] + depth * T_hole[:3, 2]
    n = layout.n_holes
    T_far = [np.eye(4) for _ in range(n)]
    w = MujocoWorld(layout, [d_hole] * n, [d_peg] * n, [T_peg] + T_far[1:], params,
                    present=[True] + [False] * (n - 1), peg_joint="slide")
    w.model.opt.gravity[:] = 0.0
    v0 = w._vadr[0]
    w.model.dof_damping[v0:v0 + 3] = 50.0
    u = math.cos(angle) * T_hole[:3, 0] + math.sin(angle) * T_hole[:3, 1]
    b = w.peg_body[0]
    rest, pen = [], 0.0
    for sign in (1.0, -1.0):
        for _ in range(int(round(settle_s / params.timestep))):
            w.data.xfrc_applied[b, :3] = sign * force_n * u
            w.step()
        speed = float(np.linalg.norm(w.data.qvel[v0:v0 + 3]))
        if speed > 1e-6:
            raise RuntimeError(f"peg still moving at {speed:.2e} m/s after {settle_s} s of push")
        pen = max([pen] + [-float(w.data.contact[k].dist) for k in range(w.data.ncon)])
        rest.append(float(np.dot(w.data.xpos[b], u)))
    return rest[0] - rest[1], pen
