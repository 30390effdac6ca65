"""The peg SMACH machine against a fake controller/gripper/camera on a real roscore.

Neither this process nor the machine's node calls rospy.init_node in pytest:
both run as children (the node is scripts/peg_sequence, the fakes test/peg_fake_world.py).
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from etasl_ros_control.launching import stop_process_group

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable
FAKE = REPO / "test" / "peg_fake_world.py"
SEQ = REPO / "scripts" / "peg_sequence"
STOP_CMD = "-pickup* -lift* -insert* -retract* -home +global.hold"


def _clear_sequence_params(env: dict) -> None:
    """A case's ``_name:=value`` private params stay on the module's master: clear them first, as the launch's
    clear_params does (a ``~scan_source`` left by another case stopped the next sequence at its start)."""
    import xmlrpc.client
    master = xmlrpc.client.ServerProxy(env["ROS_MASTER_URI"])
    if master.hasParam("/test", "/peg_sequence")[2]:
        master.deleteParam("/test", "/peg_sequence")


def run_case(env: dict, opts: dict, *params: str, timeout_s: float = 50.0) -> dict:
    _clear_sequence_params(env)
    fake = subprocess.Popen([PY, str(FAKE), json.dumps(opts)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    seq = None
    try:
        assert fake.stdout.readline().strip() == "READY"
        seq = subprocess.Popen([PY, str(SEQ), "_n_pegs:=2", "_n_scans:=2", "_start_delay:=0.0",
                                "_exit_on_done:=true", "_scene_state_topic:=''", *params], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
        out, _ = fake.communicate(timeout=timeout_s)
        return json.loads(out.strip().splitlines()[-1])
    finally:
        for p in (seq, fake):
            if p is not None:
                stop_process_group(p, 10.0)


def test_two_pegs_succeed_and_the_machine_only_activates_around_gripper_actions(roscore):
    r = run_case(roscore.env, {"same_cycle": True})
    assert r["result"].get("outcome") == "succeeded", r
    assert r["commands"] == ["+global.pickup_lineup_1", "-global.hold +global.lift_1", "-global.hold +global.retract_1",
                             "-global.hold +global.lift_2", "-global.hold +global.retract_2",
                             "-global.pickup_lineup_3 +global.home"]
    assert [p["state"] for p in r["result"]["pegs"]] == ["placed", "placed"]


def test_a_controller_that_re_registers_its_service_is_reconnected_to(roscore):
    # after the 2nd activate_cmd the controller's service goes away and comes back (a reload): the
    # machine's kept connection is dead; the next activation reconnects and the run ends as asked
    r = run_case(roscore.env, {"reregister_after": 2})
    assert r["result"].get("outcome") == "succeeded", r
    assert r["commands"][2] == "-global.hold +global.retract_1", r["commands"]

def test_force_cap_once_retries_twice_aborts(roscore):
    r = run_case(roscore.env, {"capped": {"1": 1}})
    assert r["result"].get("outcome") == "succeeded", r
    assert r["result"]["pegs"][0]["retries"] == 1
    r = run_case(roscore.env, {"capped": {"2": 5}})
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert r["result"]["reason"] == "force cap exceeded 2 times on peg 2"
    assert r["commands"][-1] == STOP_CMD


def test_gripper_fault_and_missing_object_abort(roscore):
    r = run_case(roscore.env, {"gripper_fault": True})
    assert r["result"]["outcome"] == "aborted" and "gripper fault 0x07" in r["result"]["reason"]
    assert r["commands"][-1] == STOP_CMD
    r = run_case(roscore.env, {"no_object": True})
    assert r["result"]["outcome"] == "aborted" and "without an object" in r["result"]["reason"]


def test_event_timeout_aborts(roscore):
    r = run_case(roscore.env, {"silent": "insertion_lineup_1"}, "_stage_timeout:=1.0")
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert "e_event timeout" in r["result"]["reason"] and "insertion_lineup_1" in r["result"]["reason"]
    assert r["commands"][-1] == STOP_CMD


def test_stop_request_mid_insertion_aborts(roscore):
    r = run_case(roscore.env, {"stop_at": "insert_1"})
    assert r["result"]["outcome"] == "aborted" and r["result"]["reason"] == "stop requested"
    assert r["commands"][-1] == STOP_CMD


def test_controller_error_event_aborts(roscore):
    # e.g. the NetF/T went silent: the controller reports its stale input on e_event
    r = run_case(roscore.env, {"error_at": "insert_1"})
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert r["result"]["reason"].startswith("controller error: input 'netft_data' is stale")
    assert r["commands"][-1] == STOP_CMD


def test_controller_error_during_a_gripper_action_is_not_missed(roscore):
    r = run_case(roscore.env, {"error_on_release": True}, "_stage_timeout:=10.0")
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert r["result"]["reason"].startswith("controller error:"), r["result"]["reason"]


def test_transient_comm_fault_is_tolerated_and_a_lasting_one_aborts(roscore):
    r = run_case(roscore.env, {"comm_fault_s": 0.3})
    assert r["result"].get("outcome") == "succeeded", r
    r = run_case(roscore.env, {"comm_fault_s": 1e9})
    assert r["result"]["outcome"] == "aborted" and "0x09 (no communication)" in r["result"]["reason"]
    assert r["commands"][-1] == STOP_CMD


def test_no_robot_aborts_before_anything_moves_with_a_reason_naming_it(roscore):
    r = run_case(roscore.env, {"robot_after": None}, "_hardware_timeout:=1.5")
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert r["result"]["reason"] == "robot not connected: no RSI datagram on 0.0.0.0:49152 for 1.5 s"
    assert r["commands"] == [] and r["gripper_commands"] == 0     # nothing moved


def test_a_robot_that_connects_later_is_waited_for(roscore):
    r = run_case(roscore.env, {"robot_after": 1.0}, "_hardware_timeout:=10.0")
    assert r["result"].get("outcome") == "succeeded", r


def test_scan_filter_rejects_nan_and_outliers_by_the_median():
    import numpy as np

    from etasl_ros_control.sequence.pose_filter import filter_scan_poses
    rng = np.random.default_rng(5)
    P = np.array([0.5, 0.1, 0.02]) + rng.normal(0.0, 0.2e-3, (8, 3))
    Q = np.tile([0.0, 0.0, 0.0, 1.0], (8, 1)) + np.r_[rng.normal(0.0, 4e-4, (8, 3)).T, np.zeros((1, 8))].T
    P[1, 0] += 0.10                      # a 10 cm jump
    P[4] = np.nan                        # NaN pose
    Q[6] = [0.0, 0.0, np.sin(0.1), np.cos(0.1)]    # 0.2 rad turned
    good, nonfinite, outliers = filter_scan_poses(P, Q)
    assert (nonfinite, outliers) == (1, 2)
    assert good.tolist() == [True, False, True, True, False, True, False, True]
    # a majority of jumps moves the median: everything that disagrees with it is an outlier
    P2 = np.zeros((3, 3))
    P2[1:, 0] = 0.1
    assert filter_scan_poses(P2, np.tile([0.0, 0.0, 0.0, 1.0], (3, 1)))[0].tolist() == [False, True, True]
    assert filter_scan_poses(np.full((2, 3), np.nan), np.zeros((2, 4)))[1:] == (2, 0)


def test_fault_injector_helpers():
    from etasl_ros_control.nodes.fault_injector import camera_spec, state_reached
    assert camera_spec("camera_jump", "peg_2", 3) == "jump:peg_2:3"
    assert state_reached("INSERT_1", "INSERT_1") and not state_reached("INSERTION_LINEUP_1", "INSERT_1")
    assert state_reached("WAITING", "") and not state_reached("", "")


def test_camera_scan_source_averages_the_stream_without_a_scan_service(roscore):
    r = run_case(roscore.env, {"camera_stream_hz": 30, "no_scan_service": True}, "_scan_source:=camera")
    assert r["result"].get("outcome") == "succeeded", r
    assert r["scan_calls"] == 0
    for k, p in enumerate([f"peg_{i}" for i in range(1, 6)] + ["bar"]):
        frame, x, y, z = r["averaged"][p]
        assert frame == "camera_frame" and abs(x - 0.1 * k) < 1e-12 and y == 0.0 and z == 0.0, r["averaged"]


def test_fixed_scan_source_publishes_the_layout_poses_without_a_camera(roscore):
    from etasl_ros_control.sequence.scan_sources import layout_part_poses
    r = run_case(roscore.env, {"no_scan_service": True}, "_scan_source:=fixed")
    assert r["result"].get("outcome") == "succeeded", r
    poses, frame = layout_part_poses()
    assert frame == "base_link" and set(r["averaged"]) == set(poses)
    for p, (f, x, y, z) in r["averaged"].items():
        assert f == frame and max(abs(a - b) for a, b in zip((x, y, z), poses[p][:3, 3])) < 1e-12, p


def test_unknown_scan_source_stops_the_node_naming_the_choices(roscore):
    r = subprocess.run([PY, str(SEQ), "_scan_source:=lidar"], env=roscore.env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2
    assert "scan_source must be one of service, camera, fixed, got 'lidar'" in r.stdout + r.stderr


def test_average_pose_is_the_mean_position_and_the_principal_quaternion():
    import numpy as np

    from etasl_ros_control.sequence.pose_filter import average_pose
    P = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    s = np.sin(0.05)
    Q = np.array([[0.0, 0.0, s, np.cos(0.05)], [0.0, 0.0, -s, -np.cos(0.05)]])   # the same rotation, both signs
    p, q = average_pose(P, Q)
    assert np.allclose(p, [0.1, 0.0, 0.0]) and np.allclose(q, Q[0])


def test_the_controller_wait_covers_a_first_start_compiling_the_task(roscore):
    # the controller comes 4 s late, after the 1 s wait: while the control node says it compiles the
    # task, the sequence waits on (~compile_timeout) and then runs to the end
    r = run_case(roscore.env, {"controller_after": 4.0, "compiling": True}, "_wait_timeout:=1.0", "_n_pegs:=1")
    assert r["result"].get("outcome") == "succeeded", r
    # the compile said only by the control node's ~compiling parameter, set before the sequence waits
    # (its rosout line went out before the sequence subscribed): the wait covers it too
    r = run_case(roscore.env, {"controller_after": 4.0, "compiling_param": True}, "_wait_timeout:=1.0", "_n_pegs:=1")
    assert r["result"].get("outcome") == "succeeded", r
    # without a compile nothing excuses the late controller
    r = run_case(roscore.env, {"controller_after": 4.0}, "_wait_timeout:=1.0", "_n_pegs:=1")
    assert r.get("result", {}).get("outcome") == "aborted", r
    assert r["result"]["reason"] == "controller etasl_controller_cmd not available", r["result"]
    assert r["result"]["makespan_s"] is None and r["commands"] == []
