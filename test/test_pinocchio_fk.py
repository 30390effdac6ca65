"""kinematics/pinocchio_fk.py: the one pinocchio wrapper (frame poses from named joint positions)."""
import math

import numpy as np
import pytest

from etasl_ros_control.exceptions import FrameNotFound
from etasl_ros_control.kr6 import KR6_JOINTS, KR6_URDF_FILE

pytest.importorskip("pinocchio")
from etasl_ros_control.kinematics.pinocchio_fk import PinocchioFk  # noqa: E402


def _fk() -> PinocchioFk:
    with open(KR6_URDF_FILE) as f:
        return PinocchioFk(f.read())


def test_frame_pose_matches_the_scene_simulators_tool_kinematics():
    from etasl_ros_control.devices.scene_sim import ToolKinematics
    q = [0.1, -1.2, 1.4, 0.3, 1.1, -0.2]
    fk = _fk()
    fk.set_positions(KR6_JOINTS, q)
    fk.forward()
    T = fk.frame_pose(fk.frame_id("peg_tip"))
    assert np.allclose(T, ToolKinematics(KR6_URDF_FILE).fk(q, ("peg_tip",))[0], atol=1e-12)


def test_unknown_joint_names_are_skipped_and_the_rest_set():
    fk = _fk()
    fk.set_positions(["no_such_joint", KR6_JOINTS[0]], [5.0, 0.25])
    assert fk.q[fk.q_index[KR6_JOINTS[0]]] == 0.25
    assert "no_such_joint" not in fk.q_index


def test_the_base_rotates_the_tool_about_z():
    fk = _fk()
    fid = fk.frame_id("tool0")
    fk.forward()
    p0 = fk.frame_pose(fid)[:3, 3]
    fk.set_positions([KR6_JOINTS[0]], [math.pi / 2])
    fk.forward()
    p1 = fk.frame_pose(fid)[:3, 3]
    assert np.allclose([p1[0], p1[1]], [-p0[1], p0[0]], atol=1e-9) or np.allclose([p1[0], p1[1]], [p0[1], -p0[0]],
                                                                                  atol=1e-9)


def test_unknown_frame_and_joint_raise_frame_not_found_listing_valid_names():
    fk = _fk()
    with pytest.raises(FrameNotFound, match="tool9"):
        fk.frame_id("tool9")
    with pytest.raises(FrameNotFound, match="joint_z9"):
        fk.joint_index("joint_z9")
