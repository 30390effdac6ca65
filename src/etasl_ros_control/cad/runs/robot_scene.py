"""A generated task in robot mode on any robot: the assembly's parts in front of it (``scene:=robot``).

``cad_assembly.launch scene:=robot`` (the default for an assembly other than the peg bar when a
``robot`` is named) runs the generated task in robot mode on that robot through the full stack
(control node, eTaSL controller, the cad sequence, the Robotiq gripper simulator and driver); this
module is the world it works in:

* the reference part stands at ``origin`` (base frame) turned by ``~origin_yaw`` about z (``auto``, the
  default: :func:`reachable_yaw`, no part inserted towards the robot), every moving part at a start pose
  0.2 m out along its removal direction with a seeded offset and tilt (as ``cad_to_task preview``);
* ``~scan`` plays the camera: the part poses (exact; the reference part's plus ``~camera_base_offset``
  [m], default 0: a calibration error, so a test can give the task a wrong goal) as PoseStamped on
  ``<camera_prefix>/<part>`` and, as the pose republisher would, as Pose on ``/<controller>/<part>_frame``;
* the gripper closes on a part when the tool link (forward kinematics of ``/joint_states``, by
  pinocchio on ``/robot_description``) is at that part's grasp frame (5 mm, 0.1 rad): the gripper
  simulator is told where the object is (``/robotiq_2f_simulator/object_position``); while held
  the part moves with the tool; opened, it stays where it was released;
* the judge: once every moving part is placed, the kinematic check of every mate from the
  released poses (1e-3 m / 1e-2 rad: the robot places, it does not measure), published in
  ``~state`` (latched JSON: parts with their world pose (``position_m``, ``quat_xyzw``), attached part,
  ``mates`` errors, ``ok``).

Units: m, rad.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from ...kinematics.pinocchio_fk import PinocchioFk
from ...rotations import matrix_to_quat
from ..model.geometry import check_assembly
from ..model.assembly import Assembly

__all__ = ["RobotScene", "reachable_yaw", "ToolFk"]

#: grasp capture: position [m] and angle [rad] of the tool from the part's grasp frame
GRASP_TOL = (0.005, 0.1)
#: placement goal of the judge: linear [m] and angular [rad] error of every mate
PLACE_TOL = (1e-3, 1e-2)


def _angle(R: np.ndarray) -> float:
    return float(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))


class RobotScene:
    """Part poses of an assembly in the robot's world, moved by the gripper.

    Args:
        asm: the assembly.
        poses: world pose (4x4) of every component: the reference part where it stands, the moving
            parts where they start.
    """

    def __init__(self, asm: Assembly, poses: dict[str, np.ndarray]):
        self.asm = asm
        self.poses = {n: np.asarray(T, float).copy() for n, T in poses.items()}
        self.attached: Optional[str] = None
        self._T_tool_part = np.eye(4)
        self.placed: list[str] = []
        self.closed = False
        self.events: list[str] = []

    def grasp_pose(self, part: str) -> np.ndarray:
        """World pose of ``part``'s grasp frame (where the tool goes to hold it)."""
        return self.poses[part] @ self.asm.components[part].T_comp_grasp

    def object_at(self, T_tool: np.ndarray) -> Optional[str]:
        """The moving part (not yet placed) whose grasp frame is at the tool, within GRASP_TOL."""
        for p in self.asm.moving():
            if p in self.placed:
                continue
            G = self.grasp_pose(p)
            if np.linalg.norm(G[:3, 3] - T_tool[:3, 3]) <= GRASP_TOL[0] and \
                    _angle(G[:3, :3].T @ T_tool[:3, :3]) <= GRASP_TOL[1]:
                return p
        return None

    def update(self, T_tool: np.ndarray, closed: bool) -> None:
        """Advance with the tool pose and the gripper state (closed: fingers stopped on an object)."""
        if closed and not self.closed and self.attached is None:
            p = self.object_at(T_tool)
            if p is not None:
                self.attached = p
                self._T_tool_part = np.linalg.inv(T_tool) @ self.poses[p]
                self.events.append(f"attach {p}")
        elif not closed and self.closed and self.attached is not None:
            self.poses[self.attached] = T_tool @ self._T_tool_part
            self.placed.append(self.attached)
            self.events.append(f"release {self.attached}")
            self.attached = None
        self.closed = closed
        if self.attached is not None:
            self.poses[self.attached] = T_tool @ self._T_tool_part

    def check(self) -> dict[str, dict[str, float]]:
        """Per mate ``{linear_m, angular_rad}`` from the current poses."""
        return {k: {"linear_m": lin, "angular_rad": ang} for k, (lin, ang) in check_assembly(self.asm, self.poses).items()}

    def state(self) -> dict:
        """JSON-able: parts (position, placed), attached part, and once all are placed the mates and ``ok``."""
        done = all(p in self.placed for p in self.asm.moving())
        out = {"assembly": self.asm.name, "attached": self.attached, "placed": list(self.placed),
               "completed": done, "events": list(self.events),
               "parts": {n: {"position_m": [float(v) for v in T[:3, 3]],
                             "quat_xyzw": list(matrix_to_quat(T[:3, :3]))} for n, T in self.poses.items()}}
        if done:
            m = self.check()
            out["mates"] = m
            out["ok"] = all(e["linear_m"] <= PLACE_TOL[0] and e["angular_rad"] <= PLACE_TOL[1] for e in m.values())
        return out


#: candidate yaws of the reference part about the robot's z [rad], in the order tried
_YAWS = (0.0, math.pi / 2, -math.pi / 2, math.pi)


def reachable_yaw(asm: Assembly, insertion: dict[str, np.ndarray], limit: float = -0.7) -> float:
    """Yaw [rad] of the reference part about the robot base's z (the first of 0, pi/2, -pi/2, pi that fits) so that
    no part is inserted towards the robot: x of every insertion direction (robot base frame) above ``limit`` (more
    than 45 deg towards the robot; box_corner's -(1, 1, 1)/sqrt 3 is not).

    ``insertion``: per moving part its insertion direction in the assembly frame. An arm pushing a part back towards
    its own base reaches past the part to the edge of its workspace (lug_hinge's pin along -x at yaw 0: the pin's pick
    approach timed out on the KR6 and the UR5e, one run each); turning the fixture is a cell layout choice.
    """
    R_base = asm.components[asm.base].T_asm_comp[:3, :3].T
    for yaw in _YAWS:
        c, s = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if all(float((Rz @ R_base @ np.asarray(d, float))[0]) > limit for d in insertion.values()):
            return yaw
    return 0.0


class ToolFk:
    """T_base_tool (4x4) of a URDF's ``tool_link`` from named joint positions (:class:`PinocchioFk`).

    Args:
        urdf_xml: the robot's URDF text.
        tool_link: the tool frame; raises FrameNotFound when the URDF has none of that name.
        base_link: the frame the pose is given in (default: the URDF's root).
    """

    def __init__(self, urdf_xml: str, tool_link: str, base_link: str = ""):
        self.fk = PinocchioFk(urdf_xml)
        self.fid = self.fk.frame_id(tool_link)
        self.base = self.fk.model.getFrameId(base_link) if base_link else None

    def __call__(self, names: Sequence[str], positions: Sequence[float]) -> np.ndarray:
        """T_base_tool for joint ``names`` at ``positions`` [rad, m]; joints the URDF lacks are skipped."""
        self.fk.set_positions(names, positions)
        self.fk.forward()
        T = self.fk.frame_pose(self.fid)
        if self.base is not None:
            T = np.linalg.inv(self.fk.frame_pose(self.base)) @ T
        return T
