"""The run report's recorder (sequence/run_recorder.py) driven with synthetic messages, no ROS."""
from __future__ import annotations

import json

import numpy as np
import pytest

from etasl_ros_control.kr6 import KR6_JOINTS, KR6_LIMITS_FILE
from etasl_ros_control.limits import JointLimitsArrays, load_joint_limits
from etasl_ros_control.report import validate_report
from etasl_ros_control.report.plots import insert_spans
from etasl_ros_control.sequence.run_recorder import RecorderConfig, RunRecorder, progress_line

JOINTS = list(KR6_JOINTS)
DT = 0.004


def recorder(harness: str = "integrator") -> RunRecorder:
    lim = JointLimitsArrays.from_limits(load_joint_limits(JOINTS, KR6_LIMITS_FILE))
    return RunRecorder(RecorderConfig(joints=JOINTS, limits=lim, harness=harness))


def feed_motion(rec: RunRecorder, n: int = 600, speed: float = 0.2, stop_at: int = 400) -> None:
    """Joint 1 moves at ``speed`` [rad/s] until sample ``stop_at`` (ramped within the limits), then stands."""
    q = np.zeros(6)
    rec.on_active_groups(0.0, "global global.pickup_lineup_1")
    for k in range(n):
        v = np.zeros(6)
        v[0] = speed * min(1.0, k / 50) if k < stop_at else max(0.0, speed * (1 - (k - stop_at) / 50))
        q = q + v * DT
        # names in another order than the limits': the recorder maps them
        rec.on_joint_state(k * DT, list(reversed(JOINTS)), list(reversed(q)), list(reversed(v)))
    rec.on_active_groups(n * DT, "global global.hold")


def test_records_and_builds_a_report_from_messages():
    rec = recorder()
    feed_motion(rec)
    rec.on_event(0.5, "exit")
    rec.on_sequence_state(0.1, "PICKUP_LINEUP_1")
    rec.on_scene_state(json.dumps({"peg_set": "h6", "pegs": {"peg_1": {"passed": True, "state": "inserted",
                                                                        "lateral_error_at_entry_m": 2e-6,
                                                                        "depth_error_m": 3e-6}}}))
    rec.on_result(json.dumps({"outcome": "succeeded", "makespan_s": 2.0,
                              "pegs": [{"peg": 1, "state": "placed", "time_s": 2.0, "retries": 0}]}))
    assert rec.done.is_set()
    ctl = {"saturation_events": 0, "guard_events": 0, "hw_counters": {"limit_violations": 0,
                                                                     "limit_violations_by_cause": {"command": 0},
                                                                     "limit_violations_by_joint": [0] * 6},
           "controller_stats": {"etasl": {"solver_failures": 0, "relaxed": 0}}}
    rep, samples = rec.build(ctl, "", None, "", {})
    assert rep["outcome"] == "succeeded" and rep["inserted"] == 1
    assert rep["pegs"][0]["lateral_error_mm"] == pytest.approx(2e-3)
    assert rep["limit_violations"] == 0 and rep["robot_limit_violations"] == 0
    assert rep["lower_bound_s"] is not None and rep["lower_bound_s"] > 0
    assert rep["unmeasured"].get("saturation_events") is None
    # joint 1 of the limits' order moved (the message had the names reversed)
    assert samples.q[-1, 0] > 0.05 and np.allclose(samples.q[-1, 1:], 0.0)
    assert rec.stopped()


def test_a_missing_control_report_is_unmeasured_and_fails_validation():
    rec = recorder()
    feed_motion(rec)
    rec.on_result(json.dumps({"outcome": "succeeded", "pegs": []}))
    rep, _ = rec.build(None, "service /etasl_control_node/report unavailable", None, "", {})
    assert rep["saturation_events"] is None
    assert "control report unavailable" in rep["unmeasured"]["saturation_events"]
    assert any("saturation_events" in p for p in validate_report(rep))


def test_a_sequence_that_never_started_has_no_makespan():
    rec = recorder()
    feed_motion(rec, n=100)                       # the robot's joint states still span 0.4 s
    rec.on_result(json.dumps({"outcome": "aborted", "reason": "controller not available", "pegs": [],
                              "makespan_s": None}))
    rep, _ = rec.build(None, "not fetched", None, "", {})
    assert rep["makespan_s"] is None and rep["lb_ratio"] is None
    assert rep["unmeasured"]["makespan_s"] == "the sequence did not start: controller not available"


def test_joint_samples_that_ended_in_motion_long_before_the_report_leave_the_final_speed_unmeasured():
    """A lost robot (bench/faults.py --pairs, rsi_robot_restart): the host publishes no /joint_states from the loss
    on, so the last samples are motion the stream stopped in. Judged as the end they read 'robot_stopped: false'
    at a speed nobody measured at the end; now both are null with the reason (the robot side judges)."""
    rec = recorder()
    feed_motion(rec, n=300, stop_at=1000)                # still at 0.2 rad/s when the samples end at 1.2 s
    rec.on_result(json.dumps({"outcome": "aborted", "reason": "controller error: hardware: no RSI datagram",
                              "pegs": []}))
    rep, _ = rec.build(None, "not fetched", None, "", {}, t_end=300 * DT + 4.0)
    assert rep["final_joint_speed_max"] is None and rep["robot_stopped"] is None
    assert "no /joint_states for the last 4.0 s" in rep["unmeasured"]["final_joint_speed_max"]
    rep, _ = rec.build(None, "not fetched", None, "", {}, t_end=300 * DT + 0.1)   # samples up to the end
    assert rep["final_joint_speed_max"] == pytest.approx(0.2) and rep["robot_stopped"] is False
    assert "final_joint_speed_max" not in rep["unmeasured"]


def test_a_speeding_joint_is_a_host_limit_violation():
    rec = recorder()
    lim = rec.cfg.limits
    feed_motion(rec, speed=float(lim.max_velocity[0]) * 1.5)
    rep, _ = rec.build(None, "not fetched", None, "", {})
    assert rep["limit_violations"] > 0


def test_samples_without_every_arm_joint_and_unreadable_json_are_ignored():
    rec = recorder()
    rec.on_joint_state(0.0, ["finger_joint"], [0.1], [0.0])
    rec.on_scene_state("{not json")
    rec.on_pose_status("[1, 2]")
    rec.on_result("garbage")
    assert rec.js_t == [] and rec.scene == {} and rec.pose_status == {}
    assert rec.result == {"outcome": "aborted", "reason": "unreadable sequence result"}
    assert np.isnan(rec.final_speed())


def test_insert_spans_and_progress_line():
    g = [(0.0, "lift_1"), (1.0, "insert_1"), (2.0, "retract_1"), (3.0, "insert_1"), (3.5, "")]
    assert insert_spans(g, 9.0, peg=1) == [(1.0, 2.0), (3.0, 3.5)]
    assert insert_spans(g + [(4.0, "global.insert_2")], 9.0) == [(1.0, 2.0), (3.0, 3.5), (4.0, 9.0)]
    assert progress_line(json.dumps({"progress": {"peg": 2, "time_s": 4.25, "retries": 1}})) == \
        "[peg 2] placed in 4.25 s, retries 1"
    assert progress_line("nope") is None
