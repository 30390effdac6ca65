"""Tests of the generated URDF files: check_urdf, tool chain, scene, reachability."""
from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.devices.peg_geometry import load_layout, make_transform
from etasl_ros_control.devices.scene_sim import ToolKinematics

URDF = Path(__file__).resolve().parents[1] / "urdf"
FILES = ["kr6r900sixx.urdf", "scene.urdf", "peg_cell.urdf"]


@pytest.mark.parametrize("name", FILES)
def test_check_urdf_passes(name):
    if shutil.which("check_urdf") is None:
        pytest.skip("check_urdf (liburdfdom-tools) not installed")
    out = subprocess.run(["check_urdf", str(URDF / name)], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Successfully Parsed XML" in out.stdout


def test_generated_files_up_to_date(tmp_path):
    import importlib.util
    spec = importlib.util.spec_from_file_location("gen_urdf", URDF / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.generate(out_dir=tmp_path)
    for name in FILES:
        assert (tmp_path / name).read_text() == (URDF / name).read_text(), f"{name}: rerun urdf/generate.py"


def test_joint_table():
    from urdf_parser_py.urdf import URDF as Parser
    robot = Parser.from_xml_string((URDF / "kr6r900sixx.urdf").read_bytes())
    j = {x.name: x for x in robot.joints}
    table = {"joint_a1": ((0, 0, 0.4), (0, 0, -1), -170, 170, 360),
             "joint_a2": ((0.025, 0, 0), (0, 1, 0), -190, 45, 300),
             "joint_a3": ((0.455, 0, 0), (0, 1, 0), -120, 156, 360),
             "joint_a4": ((0, 0, 0.035), (-1, 0, 0), -185, 185, 381),
             "joint_a5": ((0.42, 0, 0), (0, 1, 0), -120, 120, 388),
             "joint_a6": ((0.08, 0, 0), (-1, 0, 0), -350, 350, 615)}
    for name, (xyz, axis, lo, hi, v) in table.items():
        assert j[name].type == "revolute"
        assert np.allclose(j[name].origin.xyz, xyz) and np.allclose(j[name].origin.rpy, 0)
        assert np.allclose(j[name].axis, axis)
        assert j[name].limit.lower == pytest.approx(math.radians(lo))
        assert j[name].limit.upper == pytest.approx(math.radians(hi))
        assert j[name].limit.velocity == pytest.approx(math.radians(v))
    assert np.allclose(j["flange-tool0"].origin.rpy, (0, math.pi / 2, 0))
    assert j["finger_joint"].type in ("prismatic", "revolute")


def test_tool_chain_along_tool0_z():
    k = ToolKinematics()
    names = ["tool0", "ft_sensor_link", "ft_frame", "robotiq_arg2f_base_link", "ee", "peg", "peg_tip"]
    q = [0.1, -1.2, 1.4, 0.3, 0.9, -0.5]
    Ts = dict(zip(names, k.fk(q, names)))
    flange, = k.fk([0] * 6, ["flange"])
    assert np.allclose(flange[:3, 3], (0.98, 0, 0.435), atol=1e-9)
    inv = np.linalg.inv(Ts["tool0"])
    expect = {"ft_sensor_link": 0.0, "ft_frame": 0.0333, "robotiq_arg2f_base_link": 0.0443,
              "ee": 0.1343, "peg": 0.2393, "peg_tip": 0.2393}
    for n, z in expect.items():
        T = inv @ Ts[n]
        assert np.allclose(T[:3, 3], (0, 0, z), atol=1e-9), n
        assert np.allclose(T[:3, :3], np.eye(3), atol=1e-9), n


def test_scene_frames_match_layout():
    from urdf_parser_py.urdf import URDF as Parser
    robot = Parser.from_xml_string((URDF / "peg_cell.urdf").read_bytes())
    L = load_layout()
    j = {x.child: x for x in robot.joints}
    T_bar = make_transform(j["bar"].origin.xyz, j["bar"].origin.rpy)
    assert np.allclose(T_bar, L.T_world_base @ L.T_base_bar)
    holes = [T_bar @ make_transform(j[f"hole_{i}"].origin.xyz, j[f"hole_{i}"].origin.rpy) for i in range(1, 6)]
    for a, b in zip(holes, L.T_base_holes):
        assert np.allclose(a, b)
        assert np.allclose(a[:3, 2], (0, 0, -1), atol=1e-8)   # z into the hole
    spacing = [np.linalg.norm(holes[i + 1][:3, 3] - holes[i][:3, 3]) for i in range(4)]
    assert np.allclose(spacing, 0.05)


def test_pick_and_place_poses_reachable():
    """Every pick (slot), pre-grasp, line-up and insertion pose, tool pointing down."""
    L, k = load_layout(), ToolKinematics()
    lift = make_transform((0, 0, -0.05))       # 5 cm back along the peg axis (up)
    goals = []
    for i in range(L.n_holes):
        goals += [L.T_base_peg_in_slot(i), L.T_base_peg_in_slot(i) @ lift, L.T_base_holes[i] @ lift,
                  L.T_base_holes[i] @ make_transform((0, 0, L.insertion.depth_target))]
    for T in goals:
        assert T[2, 2] == pytest.approx(-1.0)   # tool (peg) axis down
        q, ok = k.ik(T)
        assert ok, f"unreachable {T[:3, 3]}"
        reached, = k.fk(q, ["peg_tip"])
        assert np.allclose(reached, T, atol=1e-5)
        # comfortable: a clear margin to every joint limit
        assert np.all(q - k.lower > math.radians(5)) and np.all(k.upper - q > math.radians(5))
