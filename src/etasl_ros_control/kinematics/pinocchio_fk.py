"""Numeric forward kinematics of a URDF robot with pinocchio: frame poses from named joint positions.

The one pinocchio wrapper of the package: the scene simulator's :class:`~etasl_ros_control.devices.
scene_sim.ToolKinematics` (the KR6's peg tip and F/T frame, its IK) and the CAD robot scene's tool pose
(:class:`~etasl_ros_control.cad.runs.robot_scene.ToolFk`) both compute ``T_root_frame`` here. Poses are
4x4 homogeneous matrices in the URDF's root frame; positions in [rad] (revolute) or [m] (prismatic).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..exceptions import FrameNotFound

__all__ = ["PinocchioFk"]


class PinocchioFk:
    """A pinocchio model of a URDF, its joint configuration ``q`` and frame poses ``T_root_frame``.

    Args:
        urdf_xml: the URDF text.

    Attributes:
        model, data: pinocchio's model and data (for callers that go further, e.g. Jacobians).
        q: the configuration (pinocchio's neutral at the start), set by :meth:`set_positions`.
        q_index: joint name -> its index in ``q`` (every joint of the model but the universe).
    """

    def __init__(self, urdf_xml: str):
        import pinocchio as pin
        self.pin = pin
        self.model = pin.buildModelFromXML(urdf_xml)
        self.data = self.model.createData()
        self.q = pin.neutral(self.model)
        self.q_index = {self.model.names[j]: self.model.joints[j].idx_q for j in range(1, self.model.njoints)}

    def frame_id(self, frame: str) -> int:
        """Pinocchio id of a URDF link/frame; raises FrameNotFound (listing the model's frames)."""
        fid = self.model.getFrameId(frame)
        if fid >= len(self.model.frames):
            raise FrameNotFound(frame, [f.name for f in self.model.frames])
        return fid

    def joint_index(self, joint: str) -> int:
        """Index of ``joint`` in ``q``; raises FrameNotFound (listing the model's joints)."""
        jid = self.model.getJointId(joint)
        if jid >= self.model.njoints:
            raise FrameNotFound(joint, list(self.model.names))
        return self.model.joints[jid].idx_q

    def set_positions(self, names: Sequence[str], positions: Sequence[float]) -> None:
        """Set the named joints' positions in ``q``; names the model does not have are skipped."""
        for name, value in zip(names, positions):
            i = self.q_index.get(name)
            if i is not None:
                self.q[i] = value

    def forward(self) -> None:
        """Forward kinematics of the current ``q`` (joint placements; frames on demand)."""
        self.pin.forwardKinematics(self.model, self.data, self.q)

    def frame_pose(self, fid: int) -> np.ndarray:
        """T_root_frame (4x4, a copy) of frame ``fid`` after :meth:`forward`."""
        return self.pin.updateFramePlacement(self.model, self.data, fid).homogeneous.copy()
