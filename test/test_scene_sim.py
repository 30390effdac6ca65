"""Tests of the simulated scene: camera noise, grasp attach/detach, contact rule, forces."""
from __future__ import annotations

import math

import numpy as np
import pytest

from etasl_ros_control.devices.peg_geometry import ContactState, load_layout, make_transform
from etasl_ros_control.devices.scene_sim import SceneSim, gripper_closed, parse_camera_faults, rotation_from_vector
from etasl_ros_control.exceptions import InputError
from etasl_ros_control.launching import stop_process_group

TIP_TO_FT = 0.2393 - 0.0333   # ft_frame is this far behind peg_tip along the tool z [m]


def ft_of(T_tip):
    return T_tip @ make_transform((0, 0, -TIP_TO_FT))


def down_at(p, tilt=0.0):
    """Robot peg_tip pose at p with the tool z down, optionally tilted about base y [rad]."""
    T = make_transform(p, (math.pi, 0, 0))
    T[:3, :3] = rotation_from_vector(np.array([0, tilt, 0])) @ T[:3, :3]
    return T


def step(sim, T_tip, closed):
    return sim.update(T_tip, ft_of(T_tip), closed)


def grasp(sim, i, offset=(0.0, 0.0)):
    T = sim.layout.T_base_peg_in_slot(i).copy()
    T[:3, 3] += (*offset, 0.0)
    step(sim, T, False)
    step(sim, T, True)
    return T


def carry_to_hole(sim, i, lateral=(0.0, 0.0), tilt=0.0, height=0.03):
    """Move the robot (holding a peg) above hole i; returns the hole entry point."""
    p_h = sim.layout.T_base_holes[i][:3, 3]
    step(sim, down_at(p_h + (*lateral, height), tilt), True)
    return p_h


def descend(sim, p_h, depth, lateral=(0.0, 0.0), tilt=0.0, start=0.03, dz=0.5e-3):
    """Lower the robot's peg_tip from `start` above the entry to `depth` below it."""
    wrench = None
    for z in np.arange(start, -depth - 1e-12, -dz):
        wrench = step(sim, down_at(p_h + (*lateral, z), tilt), True)
    return wrench


@pytest.fixture
def layout():
    return load_layout()


def test_scan_seeded_and_noise_off(layout):
    a, b, c = SceneSim(layout, seed=3), SceneSim(layout, seed=3), SceneSim(layout, seed=4)
    sa, sb, sc = a.scan(), b.scan(), c.scan()
    assert set(sa) == {"peg_1", "peg_2", "peg_3", "peg_4", "peg_5", "bar"}
    assert all(np.array_equal(sa[k], sb[k]) for k in sa)
    assert not np.allclose(sa["peg_1"], sc["peg_1"])
    assert not np.allclose(a.scan()["peg_1"], sa["peg_1"])     # fresh noise per scan
    off = SceneSim(layout, noise=False).scan()
    T_cam_base = np.linalg.inv(layout.camera.T_base_camera)
    assert np.allclose(off["peg_2"], T_cam_base @ layout.T_base_peg_in_slot(1))
    assert np.allclose(layout.camera.T_base_camera @ off["bar"], layout.T_base_bar)


def test_scan_noise_statistics(layout):
    sim = SceneSim(layout, seed=11)
    T_true = sim.camera.T_camera_base @ sim.true_pose("peg_3")
    dp = np.array([sim.scan()["peg_3"][:3, 3] - T_true[:3, 3] for _ in range(1500)])
    assert np.allclose(dp.std(axis=0), 0.2e-3, rtol=0.1)
    assert np.allclose(dp.mean(axis=0), 0.0, atol=0.03e-3)


def test_missing_peg_is_not_seen_and_not_grasped(layout):
    sim = SceneSim(layout, seed=3, missing=[2])
    assert set(sim.scan()) == {"peg_1", "peg_3", "peg_4", "peg_5", "bar"}
    assert sim.state()["pegs"]["peg_2"]["state"] == "missing"
    grasp(sim, 1)                        # the gripper closes where peg 2 should be
    assert sim.attached is None and sim.state()["attached"] is None
    with pytest.raises(InputError, match="1..5"):
        SceneSim(layout, missing=[6])


def test_camera_faults_break_the_next_scans_of_one_part(layout):
    sim = SceneSim(layout, seed=3, noise=False)
    clean = sim.scan()
    sim.set_camera_faults(parse_camera_faults("jump:peg_1:2, nan:bar", sim.part_names()))
    for _ in range(2):
        s = sim.scan()
        assert np.allclose(s["peg_1"][:3, 3] - clean["peg_1"][:3, 3], (0.10, 0.0, 0.0))
        assert np.all(np.isnan(s["bar"][:3, :])) and np.allclose(s["peg_2"], clean["peg_2"])
    s = sim.scan()
    assert np.allclose(s["peg_1"], clean["peg_1"]) and np.all(np.isnan(s["bar"][:3, :]))
    assert sim.state()["camera_faults"] == [{"fault": "jump:peg_1:2", "applied": 2},
                                            {"fault": "nan:bar:0", "applied": 3}]
    assert parse_camera_faults("") == []
    for bad in ("blur:peg_1", "nan:peg_9", "jump:peg_1:x", "nan"):
        with pytest.raises(InputError):
            parse_camera_faults(bad, sim.part_names())


def test_gripper_closed_rule():
    assert gripper_closed(1, 255, 2, 128, False)
    assert gripper_closed(1, 255, 3, 128, False)
    assert not gripper_closed(1, 255, 0, 128, False)   # still moving: keep
    assert gripper_closed(1, 255, 0, 128, True)
    assert not gripper_closed(1, 0, 3, 128, True)      # opening request
    assert not gripper_closed(0, 255, 3, 128, True)    # not activated


def test_attach_centres_and_detach_in_rack(layout):
    sim = SceneSim(layout, seed=1)
    T = grasp(sim, 1, offset=(2e-3, -1.5e-3))
    assert sim.attached is sim.pegs[1] and sim.pegs[1].state == "grasped"
    # V-groove: the peg axis is now on the gripper axis within the residual.
    d = sim.pegs[1].T_base[:3, 3] - T[:3, 3]
    assert np.linalg.norm(d[:2]) < 0.3e-3
    step(sim, T, False)
    assert sim.attached is None and sim.pegs[1].state == "in_rack"


def test_no_attach_outside_grasp_tolerance(layout):
    sim = SceneSim(layout)
    grasp(sim, 0, offset=(8e-3, 0.0))
    assert sim.attached is None
    T = layout.T_base_peg_in_slot(0)
    step(sim, T, False)
    step(sim, T @ make_transform((0, 0, -0.02)), True)     # 20 mm axial offset
    assert sim.attached is None


def test_slides_in_and_passes(layout):
    sim = SceneSim(layout, seed=2, noise=False)
    grasp(sim, 0)
    p_h = carry_to_hole(sim, 0)
    descend(sim, p_h, layout.insertion.depth_target)
    assert sim.contact == ContactState.SLIDING
    peg = sim.pegs[0]
    assert peg.hole == "hole_1" and peg.lateral_at_entry < 0.3e-3
    step(sim, down_at(p_h + (0, 0, -layout.insertion.depth_target)), False)
    st = sim.state()["pegs"]["peg_1"]
    assert st["state"] == "inserted" and st["passed"]
    assert st["depth_error_m"] < layout.insertion.depth_tolerance
    assert 0.0 <= st["clearance_m"] <= 0.0325e-3 + 1e-12  # h6 in H9, radial


def test_collided_beside_hole_pushes_back(layout):
    sim = SceneSim(layout, seed=2)
    grasp(sim, 1)
    p_h = carry_to_hole(sim, 1, lateral=(1.0e-3, 0.0))
    w = descend(sim, p_h, 2e-3, lateral=(1.0e-3, 0.0))
    assert sim.contact == ContactState.COLLIDED
    assert sim.pegs[1].collisions == 1
    # The bar stops the peg at the entry; the force on the tool points up (base +z).
    assert sim.pegs[1].depth == pytest.approx(0.0, abs=1e-9)
    assert sim.wrench_base[2] == pytest.approx(layout.contact.stiffness * 2e-3, rel=0.05)
    assert np.linalg.norm(w[:3]) == pytest.approx(np.linalg.norm(sim.wrench_base[:3]))


def test_jam_is_recoverable(layout):
    sim = SceneSim(layout, seed=5)
    grasp(sim, 2)
    tilt = math.radians(1.0)
    p_h = carry_to_hole(sim, 2, tilt=tilt)
    descend(sim, p_h, 10e-3, tilt=tilt)
    assert sim.contact == ContactState.JAMMED and sim.pegs[2].jams == 1
    c = 0.5 * (sim.holes[2].diameter - sim.pegs[2].diameter)
    jam_depth = layout.insertion.chamfer + (c + layout.insertion.compliance_allowance) / tilt
    assert sim.pegs[2].depth == pytest.approx(jam_depth, abs=0.6e-3)
    assert sim.wrench_base[2] > 10.0             # robot pushes on a jammed peg
    # Retract above the entry, line up again, insert.
    step(sim, down_at(p_h + (0, 0, 0.01)), True)
    assert sim.contact == ContactState.FREE
    descend(sim, p_h, layout.insertion.depth_target, start=0.01)
    assert sim.contact == ContactState.SLIDING
    step(sim, down_at(p_h + (0, 0, -layout.insertion.depth_target)), False)
    assert sim.state()["pegs"]["peg_3"]["passed"]


def test_fit_friction_h6_vs_loose(layout):
    forces = {}
    for peg_set in ("h6", "loose"):
        L = load_layout(overrides={"peg_set": peg_set})
        sim = SceneSim(L, seed=9)
        grasp(sim, 3)
        p_h = carry_to_hole(sim, 3)
        descend(sim, p_h, 10e-3)
        assert sim.contact == ContactState.SLIDING
        forces[peg_set] = sim.wrench_base[2]
    assert forces["h6"] > 1.0                   # friction opposes insertion: on the tool, up
    assert forces["loose"] == pytest.approx(0.0, abs=1e-9)


def test_wrench_in_sensor_frame(layout):
    sim = SceneSim(layout, seed=2)
    grasp(sim, 4)
    p_h = carry_to_hole(sim, 4, lateral=(0.4e-3, 0.0))
    descend(sim, p_h, 8e-3, lateral=(0.4e-3, 0.0))
    T_tip = down_at(p_h + (0.4e-3, 0, -8e-3))
    T_ft = ft_of(T_tip)
    w = step(sim, T_tip, True)
    f_b, t_b = sim.wrench_base[:3], sim.wrench_base[3:]
    assert sim.contact == ContactState.SLIDING and f_b[0] < 0.0   # wall pushes back towards the axis
    assert np.allclose(T_ft[:3, :3] @ w[:3], f_b) and np.allclose(T_ft[:3, :3] @ w[3:], t_b)
    r = (T_tip @ sim._T_tip_peg)[:3, 3] - T_ft[:3, 3]
    assert np.allclose(np.cross(r, f_b), t_b)


def test_release_outside_hole_drops(layout):
    sim = SceneSim(layout)
    grasp(sim, 0)
    step(sim, down_at((0.55, 0.25, 0.2)), True)
    step(sim, down_at((0.55, 0.25, 0.2)), False)
    assert sim.pegs[0].state == "dropped" and sim.state()["attached"] is None


# --------------------------------------------------------------------------- ROS node
NODE_PROBE = r'''
import json, math, sys, time
import rospy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from etasl_ros_control.msg import Robotiq2FGripper_robot_input

args = json.loads(sys.argv[1])
sys.path.insert(0, sys.argv[2])
from probe_wait import wait_until
rospy.init_node("probe", disable_signals=True)
got = {"state": None, "status": None, "wrench": None, "scan": {}}
rospy.Subscriber("/scene_simulator/state", String, lambda m: got.__setitem__("state", json.loads(m.data)))
rospy.Subscriber("/scene_simulator/status", String, lambda m: got.__setitem__("status", m.data))
rospy.Subscriber("/scene_simulator/contact_wrench", WrenchStamped, lambda m: got.__setitem__("wrench", m))
for n in ["peg_1", "peg_2", "peg_3", "peg_4", "peg_5", "bar"]:
    rospy.Subscriber("/camera/parts/" + n, PoseStamped, lambda m, n=n: got["scan"].__setitem__(n, m))
pj = rospy.Publisher("/joint_states", JointState, queue_size=10)
pg = rospy.Publisher("/Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, queue_size=10)
out = {}

def wait(cond, what, timeout=15.0, q=None):
    wait_until(cond, what, timeout, tick=None if q is None else (lambda: joints(q)),
               detail=lambda: f"{got['status']} {got['state']}")

def joints(q):
    m = JointState()
    m.header.stamp = rospy.Time.now()
    m.name = ["joint_a%d" % i for i in range(1, 7)]
    m.position = q
    pj.publish(m)

def gripper(closed):
    m = Robotiq2FGripper_robot_input(gACT=1, gGTO=1, gSTA=3, gOBJ=2 if closed else 3,
                                     gPR=255 if closed else 0, gPO=200 if closed else 0)
    pg.publish(m)

q = args["q_pick"]
wait(lambda: got["status"] == "ok", "ok", q=q)
gripper(False)
wait(lambda: got["wrench"] is not None and got["wrench"].header.frame_id == "ft_frame", "wrench", q=q)
gripper(True)
wait(lambda: got["state"]["attached"] == "peg_1", "attach", q=q)
out["attached"] = got["state"]["attached"]
rospy.wait_for_service("/scene_simulator/scan", 10)
res = rospy.ServiceProxy("/scene_simulator/scan", Trigger)()
out["scan_ok"] = res.success
wait(lambda: len(got["scan"]) == 6, "scan", q=q)
out["scan_frames"] = sorted({m.header.frame_id for m in got["scan"].values()})
b = got["scan"]["bar"].pose.position
out["bar_cam"] = [b.x, b.y, b.z]
gripper(False)
wait(lambda: got["state"]["attached"] is None, "detach", q=q)
out["peg_1_state"] = got["state"]["pegs"]["peg_1"]["state"]
bad = [math.nan] * 6
wait(lambda: got["status"].startswith("error"), "error on NaN", q=bad)   # NaN until 25 in a row
out["error"] = got["status"]
out["restart"] = rospy.ServiceProxy("/scene_simulator/restart", Trigger)().success
wait(lambda: got["status"] == "ok", "ok after restart", q=q)
print("RESULT " + json.dumps(out))
'''


def test_scene_simulator_node(roscore, layout):
    from etasl_ros_control.devices.scene_sim import ToolKinematics
    q_pick, ok = ToolKinematics().ik(layout.T_base_peg_in_slot(0))
    assert ok
    out = _probe_scene_node(roscore, q_pick)
    assert out["attached"] == "peg_1" and out["scan_ok"]
    assert out["scan_frames"] == ["camera_frame"]
    bar_true = (np.linalg.inv(layout.camera.T_base_camera) @ layout.T_base_bar)[:3, 3]
    assert np.allclose(out["bar_cam"], bar_true, atol=2e-3)       # noisy (sigma 0.2 mm)
    assert not np.allclose(out["bar_cam"], bar_true, atol=1e-9)
    assert out["peg_1_state"] == "in_rack"
    assert out["error"].startswith("error: 25 consecutive bad /joint_states")
    assert out["restart"]


def _probe_scene_node(roscore, q_pick, *params: str) -> dict:
    """Run the scene_simulator node (seed 4, 50 Hz, ``params``) against NODE_PROBE; the probe's RESULT."""
    import json
    import subprocess
    import sys
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    node = subprocess.Popen([sys.executable, str(repo / "scripts" / "scene_simulator"), "__name:=scene_simulator",
                             "_seed:=4", "_rate_hz:=50", "_max_input_age:=2.0", *params],
                            env=roscore.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        res = subprocess.run([sys.executable, "-c", NODE_PROBE, json.dumps({"q_pick": list(q_pick)}), str(Path(__file__).parent)],
                             env=roscore.env, capture_output=True, text=True, timeout=55)
        line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")]
        assert line, res.stdout + res.stderr
        return json.loads(line[0][7:])
    finally:
        stop_process_group(node, 10.0)


def test_scene_simulator_node_with_the_engine(roscore, layout):
    """The same node run with ``~physics:=mujoco``: the engine grasps, judges and reports its world."""
    pytest.importorskip("mujoco")
    from etasl_ros_control.devices.peg_geometry import make_transform
    from etasl_ros_control.devices.scene_sim import ToolKinematics
    # fingers across the rack (closing along the rack line they would overlap the next peg)
    q_pick, ok = ToolKinematics().ik(layout.T_base_peg_in_slot(0) @ make_transform((0, 0, 0), (0, 0, math.pi / 2)))
    assert ok
    out = _probe_scene_node(roscore, q_pick, "_physics:=mujoco")
    assert out["attached"] == "peg_1" and out["scan_ok"]
    assert out["peg_1_state"] == "in_rack"
    assert out["error"].startswith("error: 25 consecutive bad /joint_states")
    assert out["restart"]
