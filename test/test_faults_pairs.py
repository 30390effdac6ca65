"""Faults two at a time (issue 27 item 3, ``bench/faults.py --pairs``).

ROS-free: the pair expansion (each link fault with each device fault), the expected end of a pair from the two
singles' rules and which fault decides it, the row judge on reports shaped as the stack writes them, and the
robot's counters over its RSI sessions (``kuka_rsi_simulator ~restart``). One pair end to end (markers ros, slow):
a whole ``smach_peg.launch`` with the robot lost and restarted while the F/T sensor falls silent.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE

from etasl_ros_control.nodes.kuka_rsi_simulator import merge_session_counters

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import faults  # noqa: E402


# --------------------------------------------------------------------------- expansion and expected ends
def test_the_nine_pairs_are_each_link_fault_with_each_device_fault():
    assert len(faults.PAIRS) == 9 and len(set(faults.PAIRS)) == 9
    assert {tuple(n.split("+")) for n in faults.PAIRS} == \
        {(link, dev) for link in ("rsi_burst", "rsi_robot_restart", "rsi_stray_datagrams")
         for dev in ("camera_jump", "netft_silent", "gripper_down")}
    assert faults.expand_pairs([], set()) == list(faults.PAIRS)
    assert faults.expand_pairs(["rsi_stray_datagrams+gripper_down", "rsi_burst+camera_jump"], set()) == \
        ["rsi_burst+camera_jump", "rsi_stray_datagrams+gripper_down"]          # PAIRS order
    assert "rsi_burst+netft_silent" not in faults.expand_pairs([], {"rsi_burst+netft_silent"})
    for bad in (["rsi_burst"], ["camera_jump+rsi_burst"], ["rsi_burst+camera_nan"]):
        with pytest.raises(ValueError, match="unknown pair"):
            faults.expand_pairs(bad, set())


def test_a_link_fault_the_sequence_absorbs_leaves_the_end_to_the_device_fault():
    for link in ("rsi_burst", "rsi_stray_datagrams"):
        for dev in faults.DEVICE_FAULTS:
            p = faults.pair_plan(f"{link}+{dev}")
            assert p.decides == dev and p.expected == faults.SINGLE_RULES[dev], p
    assert faults.pair_plan("rsi_burst+gripper_down").expected.outcome == "aborted"
    assert faults.pair_plan("rsi_burst+camera_jump").expected.outcome == "succeeded"
    # the stray datagrams hit at the device fault's state; the bursts run all along
    assert faults.pair_plan("rsi_stray_datagrams+netft_silent").link_at == "INSERTION_LINEUP_1"
    assert faults.pair_plan("rsi_stray_datagrams+camera_jump").link_at == "SCAN_1"
    assert faults.pair_plan("rsi_burst+netft_silent").link_at == "launch"


def test_a_lost_robot_decides_over_an_absorbed_camera_and_follows_an_aborting_device():
    p = faults.pair_plan("rsi_robot_restart+camera_jump")
    assert p.decides == "rsi_robot_restart" and p.expected.outcome == "aborted"
    assert p.expected.matches("controller error: hardware: no RSI datagram for 1.00 s (limit 1.00 s)")
    assert not p.expected.matches("controller error: input 'netft_data' stale")
    assert p.link_at == "PICKUP_LINEUP_1"       # a motion after the jumped scans
    for dev in ("netft_silent", "gripper_down"):  # both abort: the device goes first, the robot is lost after
        p = faults.pair_plan(f"rsi_robot_restart+{dev}")
        assert p.decides == dev and p.link_at == "abort" and p.expected == faults.SINGLE_RULES[dev]
        assert "both abort" in p.why


def test_a_pair_launches_the_device_faults_single_args_and_only_bursts_add_args():
    for name in faults.PAIRS:
        p = faults.pair_plan(name)
        faults_args = [a for a in p.launch_args if a.startswith("fault:=")]
        assert faults_args == [f"fault:={p.device}"], p.launch_args
        assert list(p.launch_args[:len(faults.DEVICE_FAULTS[p.device][0])]) == faults.DEVICE_FAULTS[p.device][0]
        assert any(a.startswith("rsi_burst_length:=") for a in p.launch_args) == (p.link == "rsi_burst")


# --------------------------------------------------------------------------- the row judge
def _report(outcome="aborted", reason="controller error: input 'netft_data' stale (1.02 s)", fault="netft_silent",
            cmd=0, miss=0):
    return {"outcome": outcome, "reason": reason, "faults_injected": [{"fault": fault, "action": "published"}],
            "robot_stopped": True, "final_joint_speed_max": 1e-5, "limit_violations_by_kind": {"position": 0},
            "robot_limit_violations_by_cause": {"command": cmd, "missing_reply": miss}, "inserted": 0,
            "pegs_asked": 2}


def _robot(cmd=0, miss=0, sessions=1, dropped=0):
    return {"limit_violations_by_cause": {"command": cmd, "missing_reply": miss},
            "limit_violations_by_kind": {"position": 0, "velocity": miss, "acceleration": 0},
            "sessions": sessions, "dropped": dropped}


def _stray_side(replies=0, foreign=150, cmd=0):
    return {"stray_sent": 150, "stray_replies": replies, "robot": _robot(cmd),
            "host": {"hw_counters": {"foreign_datagrams": foreign}}}


def test_a_pair_that_ends_as_its_deciding_fault_says_is_handled_with_the_robots_counts():
    p = faults.pair_plan("rsi_stray_datagrams+netft_silent")
    r = faults.judge_pair(p, _report(), _stray_side())
    assert r["handled"] and r["robot_stopped_within_limits"], r["detail"]
    assert (r["robot_limit_violations"], r["missing_reply_limit_violations"]) == (0, 0)
    assert r["name"] == "rsi_stray_datagrams+netft_silent" and r["decided_by"] == "netft_silent"
    assert r["sequence_outcome"] == "aborted" and r["reason"].startswith("controller error: input 'netft_data'")
    for k in ("handled", "outcome", "sequence_outcome", "reason", "robot_stopped_within_limits",
              "robot_limit_violations", "missing_reply_limit_violations", "detail"):
        assert k in r


def test_a_pair_is_not_handled_when_the_end_or_the_link_evidence_is_wrong():
    p = faults.pair_plan("rsi_stray_datagrams+netft_silent")
    assert not faults.judge_pair(p, _report(outcome="succeeded", reason=""), _stray_side())["handled"]
    assert not faults.judge_pair(p, _report(reason="gripper fault 0x09 (no communication)"), _stray_side())["handled"]
    assert not faults.judge_pair(p, _report(), _stray_side(replies=3))["handled"]        # the host answered a stray
    assert not faults.judge_pair(p, _report(), _stray_side(foreign=12))["handled"]       # not all dropped as foreign
    assert not faults.judge_pair(p, _report(fault="camera_jump"), _stray_side())["handled"]   # the wrong device
    r = faults.judge_pair(p, _report(), dict(_stray_side(cmd=4)))
    assert r["robot_limit_violations"] == 4                  # the robot side's count, not the host's view
    r = faults.judge_pair(p, None, {"error": "the link side printed no result"})
    assert not r["handled"] and r["outcome"] == "no report" and r["robot_limit_violations"] is None


def test_a_burst_pair_needs_dropped_datagrams_and_a_restart_pair_a_robot_that_stays_stopped():
    p = faults.pair_plan("rsi_burst+gripper_down")
    rep = _report(reason="CLOSE_1: gripper fault 0x09 (no communication)", fault="gripper_down")
    assert faults.judge_pair(p, rep, {"robot": _robot(miss=2, dropped=40)})["handled"]
    assert not faults.judge_pair(p, rep, {"robot": _robot(dropped=0)})["handled"]    # the bursts never hit
    p = faults.pair_plan("rsi_robot_restart+gripper_down")
    side = {"lost_event": "error: hardware: no RSI datagram for 1.00 s", "reconnected_event": "hardware: reconnected",
            "controllers_after_restart": {"joint_state_controller": "aborted", "etasl_controller_cmd": "aborted"},
            "speed_after_restart": 0.0, "host": {"hw_counters": {}}, "robot": _robot(sessions=2)}
    r = faults.judge_pair(p, rep, side)
    assert r["handled"] and r["robot_stopped_within_limits"], r["detail"]
    lost_in_motion = dict(rep, robot_stopped=None, final_joint_speed_max=None,
                          unmeasured={"final_joint_speed_max": "no /joint_states for the last 4.2 s of the run"})
    r = faults.judge_pair(p, lost_in_motion, side)          # the host could not see the end: the robot side judges
    assert r["handled"] and r["robot_stopped_within_limits"], r["detail"]
    r = faults.judge_pair(p, dict(rep, robot_stopped=False, final_joint_speed_max=0.25), side)
    assert not r["robot_stopped_within_limits"]            # the host saw it move at the end
    moving = dict(side, speed_after_restart=0.05)
    r = faults.judge_pair(p, rep, moving)
    assert not r["handled"] and not r["robot_stopped_within_limits"]
    running = dict(side, controllers_after_restart={"etasl_controller_cmd": "running"})
    assert not faults.judge_pair(p, rep, running)["handled"]          # restart is explicit
    assert not faults.judge_pair(p, rep, dict(side, host=None))["handled"]    # services keep answering


def test_the_summary_counts_violations_only_where_every_row_measured_them():
    p = faults.pair_plan("rsi_stray_datagrams+netft_silent")
    ok = faults.judge_pair(p, _report(), _stray_side())
    gone = faults.judge_pair(p, None, {})
    s = faults.pair_summary([ok, ok])
    assert s["all_handled"] and s["robot_limit_violations"] == 0 and s["pairs_handled"] == 2
    s = faults.pair_summary([ok, gone])
    assert not s["all_handled"] and s["robot_limit_violations"] is None and s["pairs_run"] == 2
    assert faults.pair_summary([])["all_handled"] is False


def test_pairs_cli_lists_the_pairs_and_refuses_unknown_names(capsys):
    assert faults.main(["--pairs", "--list"]) == 0
    assert capsys.readouterr().out.split() == list(faults.PAIRS)
    assert faults.main(["--pairs", "--only", "rsi_burst"]) == 2
    assert "unknown pair" in capsys.readouterr().err


# --------------------------------------------------------------------------- the robot's sessions
def test_the_robots_counts_cover_every_session_and_stay_null_where_unmeasured():
    a = {"sent": 10, "dropped": 2, "stopped": False, "ipoc": 4000, "limit_violations": 1,
         "limit_violations_by_cause": {"command": 0, "missing_reply": 1},
         "limit_violations_by_joint": {"A1": 1}, "freeze_credit": True, "rt_policies": {"x": 1}}
    b = {"sent": 5, "dropped": 0, "stopped": True, "ipoc": 4400, "limit_violations": 2,
         "limit_violations_by_cause": {"command": 2, "missing_reply": 0},
         "limit_violations_by_joint": {"A2": 2}, "freeze_credit": False, "rt_policies": {"x": 2}}
    m = merge_session_counters([a, b])
    assert m["sessions"] == 2 and m["sent"] == 15 and m["dropped"] == 2 and m["limit_violations"] == 3
    assert m["limit_violations_by_cause"] == {"command": 2, "missing_reply": 1}
    assert m["limit_violations_by_joint"] == {"A1": 1, "A2": 2}
    assert m["ipoc"] == 4400 and m["stopped"] is True and m["freeze_credit"] is False and m["rt_policies"] == {"x": 2}
    assert merge_session_counters([b]) == dict(b, sessions=1)
    unjudged = dict(a, limit_violations=None, limit_violations_by_cause=None)
    m = merge_session_counters([unjudged, b])
    assert m["limit_violations"] is None and m["limit_violations_by_cause"] is None


# --------------------------------------------------------------------------- what the pairs found
def test_the_simulated_world_waits_for_joint_states_longer_than_the_host_waits_for_the_robot():
    """rsi_robot_restart+camera_jump: a silent robot stops the host's /joint_states. With the world's input age
    (0.5 s) under the host's RSI silence timeout (1.0 s, the launch leaves the driver's default) the scene
    simulator stopped first and the run aborted naming the scene ('scene simulator stopped: error: /joint_states
    older than 0.500 s'), not the lost robot."""
    import inspect
    import xml.etree.ElementTree as ET

    from etasl_ros_control.hardware.kuka_rsi.rsi_hw import KukaRsiHW
    rsi_timeout = inspect.signature(KukaRsiHW.__init__).parameters["timeout"].default
    root = ET.parse(REPO / "launch" / "smach_peg.launch").getroot()
    args = {a.get("name"): a for a in root.iter("arg")}
    rsi = next(r.text for r in root.iter("rosparam") if r.get("param") == "rsi")
    assert "timeout" not in rsi                  # the driver's default is the host's silence timeout
    assert float(args["scene_max_input_age"].get("default")) >= rsi_timeout + 0.5


# --------------------------------------------------------------------------- one pair end to end
@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")
@pytest.mark.parametrize("pair, reason", [
    # the F/T input goes stale and aborts; the robot is lost while the stack brakes: named on e_event
    # ('hardware: lost: ...' to the aborted controller), new session taken, the stack stays stopped
    ("rsi_robot_restart+netft_silent", "controller error: input 'netft_data' stale"),
    # the jumped scans are rejected; the robot lost in the next motion is what the run names (not the world)
    ("rsi_robot_restart+camera_jump", "controller error: hardware: no RSI datagram for"),
])
def test_a_robot_lost_and_restarted_with_a_device_fault_ends_as_the_fault_rule_says(pair, reason):
    r = faults.pair_fault(pair)
    assert r["handled"], r["detail"]
    assert r["sequence_outcome"] == "aborted" and r["reason"].startswith(reason), r["reason"]
    assert r["robot_stopped_within_limits"], r["detail"]
    assert r["robot_limit_violations"] == 0, r["detail"]
