"""cad.runs.robot_scene: a part is caught only at its grasp frame, moves with the tool while held, stays where
it is released, and the mates judge the placement (ROS-free)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from etasl_ros_control.cad.analysis.directions import assembly_directions
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.runs.preview import start_poses
from etasl_ros_control.cad.runs.robot_scene import RobotScene

BOX = Path(__file__).resolve().parents[1] / "config" / "cad" / "box_corner.mates.yaml"


def _scene():
    asm = read_mates(str(BOX))
    W = np.eye(4)
    W[:3, 3] = [0.45, 0.0, 0.05]
    poses = {"corner": W.copy(), **start_poses(asm, assembly_directions(asm)[0], W, 1)}
    return asm, W, RobotScene(asm, poses)


def test_the_part_is_caught_only_at_its_grasp_frame_and_follows_the_tool():
    asm, W, sc = _scene()
    G = sc.grasp_pose("box")
    off = G.copy()
    off[:3, 3] += [0.01, 0, 0]                    # 10 mm off: the fingers close on nothing
    sc.update(off, True)
    assert sc.attached is None and sc.object_at(off) is None
    sc.update(off, False)
    sc.update(G, True)                            # at the grasp: caught
    assert sc.attached == "box"
    T_tool = G.copy()
    T_tool[:3, 3] += [0.1, 0.2, 0.3]
    sc.update(T_tool, True)
    assert np.allclose(sc.grasp_pose("box"), T_tool)            # held: moves with the tool
    assert "mates" not in sc.state() and not sc.state()["completed"]


def test_release_at_the_assembled_pose_passes_the_mates_and_elsewhere_fails():
    asm, W, sc = _scene()
    sc.update(sc.grasp_pose("box"), True)
    assembled = W @ asm.components["box"].T_asm_comp            # the corner's frame is the assembly frame
    T_place = assembled @ asm.components["box"].T_comp_grasp
    sc.update(T_place, True)
    sc.update(T_place, False)                                   # released: placed
    st = sc.state()
    assert st["completed"] and st["ok"] and st["events"] == ["attach box", "release box"]
    assert max(e["linear_m"] for e in st["mates"].values()) < 1e-12
    sc.update(np.eye(4), False)                                 # the tool leaves: the part stays
    assert np.allclose(sc.poses["box"], assembled)
    asm, W, sc2 = _scene()
    sc2.update(sc2.grasp_pose("box"), True)
    T_high = T_place.copy()
    T_high[2, 3] += 0.002                                       # 2 mm above the floor
    sc2.update(T_high, True)
    sc2.update(T_high, False)
    assert sc2.state()["completed"] and not sc2.state()["ok"]


def test_camera_base_offset_is_validated():
    """~camera_base_offset (a calibration error on the base part, for the judge's tests): [dx, dy, dz] m or a clear
    error naming the launch arg."""
    import pytest

    from etasl_ros_control.nodes.cad_robot_scene import _camera_base_offset

    class Params:                                   # the one rospy call the function makes
        def __init__(self, v):
            self.v = v

        def get_param(self, name, default):
            assert name == "~camera_base_offset"
            return default if self.v is None else self.v
    assert np.array_equal(_camera_base_offset(Params(None)), np.zeros(3))
    assert np.allclose(_camera_base_offset(Params([0.002, 0, "0"])), [0.002, 0, 0])
    for bad in ([0.1, 0.1, 0.0], [1.0, 2.0], "x", [float("nan"), 0, 0], {"dx": 0.002}, 0.002):
        with pytest.raises(ValueError, match="launch arg camera_base_offset"):
            _camera_base_offset(Params(bad))


def test_the_fixture_is_turned_so_no_part_goes_in_towards_the_robot():
    """origin_yaw auto: lug_hinge's pin (inserted along -x, towards the robot at yaw 0) gets pi/2; assemblies put
    together from above, and box_corner's diagonal, keep 0."""
    import math

    from etasl_ros_control.cad.analysis.pipeline import import_assembly
    from etasl_ros_control.cad.runs.robot_scene import reachable_yaw
    cad = BOX.parent
    for name, want in (("lug_hinge.step", math.pi / 2), ("pins_lid.step", 0.0), ("box_corner.mates.yaml", 0.0)):
        im = import_assembly(str(cad / name))
        assert reachable_yaw(im.asm, {p: d.insertion for p, d in im.directions.items()}) == want, name
