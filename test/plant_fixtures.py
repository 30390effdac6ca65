"""Fixtures of the scene plant's tests: the KR6 tool kinematics, the peg layout, the joint
positions [rad] that put the peg tip on peg 1 in its rack slot (imported by the test modules)."""
from __future__ import annotations

import pytest

from etasl_ros_control.devices.peg_geometry import load_layout
from etasl_ros_control.devices.scene_sim import ToolKinematics


@pytest.fixture(scope="module")
def kin():
    return ToolKinematics()


@pytest.fixture(scope="module")
def layout():
    return load_layout()


@pytest.fixture(scope="module")
def q_pick(kin, layout):
    q, ok = kin.ik(layout.T_base_peg_in_slot(0))
    assert ok
    return list(q)
